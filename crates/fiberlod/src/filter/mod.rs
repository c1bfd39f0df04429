//! Filters: estimates of the footprint's effective BCSDF `f_eff` from its
//! baked linear statistics alone (MATH.md §3, §5, §6). Each filter is a value
//! with one method, [`Filter::eval`]; all return radiance under unit
//! irradiance, like [`bsdf::response`] averaged over the footprint.

mod lanes;
mod moments;
mod naive;
mod separate;
mod toksvig;
mod vmf;
mod vmf_paper;

pub use lanes::{simd, Simd};
pub use moments::Moments;
pub use naive::Naive;
pub use separate::Separate;
pub use toksvig::Toksvig;
pub use vmf::{
    conditioned_lobes, conditioned_nodes, gauss_hermite, near_swing_at, principal_axes, ClusterPlane, Nodes, Spread,
    Tilt, Vmf, VmfOptions, HERMITE_MAX, HEX_RULE, NODE_VAR_FLOOR, SWING_SIGMAS, TILT_MAX_SIGMA,
};
pub use vmf_paper::{sg_longitudinal, VmfPaper};

use crate::bake::{sym3_mul, sym3_quad, sym3_quad_f64, Channels, Stats};
use crate::bsdf::{self, gaussian, n_r, n_tt, Angles, Params, Rgb};
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::f32::consts::PI;

/// An estimate of a footprint's effective BCSDF from its baked statistics.
pub trait Filter: Sync {
    /// `wi`, `wo`: unit directions in the tangent map's (T, B, N) frame.
    fn eval(&self, stats: &Stats, wi: Vec3, wo: Vec3) -> Rgb;

    /// The statistics `eval` reads; renderers sample only these. The mean
    /// and moment pyramids are always sampled.
    fn channels(&self) -> Channels {
        Channels::ALL
    }
}

/// Every filter method, by its CLI id.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Shade once at the normalised mean tangent.
    Naive,
    /// Toksvig's widening of the mean tangent's lobes.
    Toksvig,
    /// LEAN / Zirr–Kaplanyan moments adapted to tangents.
    Moments,
    /// The paper as published: fixed clusters, spherical-Gaussian lobes.
    VmfPaper,
    /// The project's method: adaptive clusters with covariance.
    Vmf,
}

impl Method {
    /// Every method, in id order.
    pub const ALL: [Method; 5] = [Method::Naive, Method::Toksvig, Method::Moments, Method::VmfPaper, Method::Vmf];

    /// The position in [`Method::ALL`]: the method id the shaders switch on.
    pub fn index(self) -> usize {
        Method::ALL.iter().position(|m| *m == self).expect("every method is in ALL")
    }

    /// The method's CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Naive => "naive",
            Method::Toksvig => "toksvig",
            Method::Moments => "moments",
            Method::VmfPaper => "vmf-paper",
            Method::Vmf => "vmf",
        }
    }

    /// The bake the method is defined on, at `k` clusters and k-means seed
    /// `seed`: fixed clusters without covariance for `vmf-paper` (as in the
    /// paper), adaptive clusters with covariance for `vmf`. The baselines
    /// read only the mean and moment pyramids, which every bake has, so
    /// they share `vmf`'s.
    pub fn bake_options(self, k: usize, seed: u64) -> crate::bake::BakeOptions {
        use crate::bake::{BakeOptions, ClusterMode};
        match self {
            Method::VmfPaper => BakeOptions { k, mode: ClusterMode::Fixed, covariance: false, seed },
            _ => BakeOptions { k, mode: ClusterMode::Adaptive, covariance: true, seed },
        }
    }

    /// The filter with the project's default settings.
    pub fn filter(self, params: Params) -> Box<dyn Filter> {
        match self {
            Method::Naive => Box::new(Naive(params)),
            Method::Toksvig => Box::new(Toksvig(params)),
            Method::Moments => Box::new(Moments(params)),
            Method::VmfPaper => Box::new(VmfPaper(params)),
            Method::Vmf => Box::new(Vmf { params, options: VmfOptions::default() }),
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Method::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| {
            let names: Vec<_> = Method::ALL.iter().map(|m| m.name()).collect();
            format!("unknown method '{s}' (expected one of {})", names.join(", "))
        })
    }
}

/// A filter by name: a [`Method`] id, the baseline [`SEPARATE`], or one of `vmf`'s ablation variants:
/// `vmf:none` (no widening, no tilt), `vmf:iso` (isotropic vMF spread),
/// `vmf:sigma` (sigma points), `vmf:no-tilt`, `vmf:tilt-tt` (tilt R and TT),
/// `vmf:tt-mu` (R tilted, TT and D at μ): vmf's earlier stages, as the
/// ablation lists them; and two later ones, `vmf:near` (R and TT at seven
/// lobe-conditioned nodes for the clusters near the azimuth's swing, D at
/// μ; on the GPU `render.swing_nodes`) and `vmf:hex7` (the seven nodes for
/// every cluster; CPU only); and `vmf:gh2` … `vmf:gh40`, the seven nodes'
/// convergence study (n × n Gauss–Hermite nodes, [`Nodes::Hermite`]).
///
/// [`Error::Param`](crate::Error::Param) named `method` for any other name,
/// listing the valid ones.
pub fn by_name(name: &str, params: Params) -> crate::Result<Box<dyn Filter>> {
    let variant = |spread, sigma_points, widen, tilt, nodes| -> Box<dyn Filter> {
        Box::new(Vmf { params, options: VmfOptions { spread, sigma_points, widen, tilt, nodes, node_floor: 0.0 } })
    };
    let vmf = |spread, sigma_points, widen, tilt| variant(spread, sigma_points, widen, tilt, Nodes::None);
    if let Some(n) = hermite_order(name) {
        return Ok(variant(Spread::Covariance, false, true, Tilt::R, Nodes::Hermite(n)));
    }
    Ok(match name {
        "vmf:none" => vmf(Spread::Covariance, false, false, Tilt::None),
        "vmf:iso" => vmf(Spread::Isotropic, false, true, Tilt::None),
        "vmf:sigma" => vmf(Spread::Covariance, true, true, Tilt::None),
        "vmf:no-tilt" => vmf(Spread::Covariance, false, true, Tilt::None),
        "vmf:tilt-tt" => vmf(Spread::Covariance, false, true, Tilt::RAndTT),
        "vmf:tt-mu" => vmf(Spread::Covariance, false, true, Tilt::R),
        "vmf:hex7" => variant(Spread::Covariance, false, true, Tilt::R, Nodes::Conditioned),
        "vmf:near" => variant(Spread::Covariance, false, true, Tilt::R, Nodes::NearSwing),
        SEPARATE => Box::new(Separate(Vmf { params, options: VmfOptions::default() })),
        _ => name
            .parse::<Method>()
            .map_err(|e| {
                crate::Error::param(
                    "method",
                    format!(
                        "{e}, the baseline {SEPARATE}, or a variant vmf:none, vmf:iso, vmf:sigma, vmf:no-tilt, vmf:tilt-tt, vmf:tt-mu, vmf:near, vmf:hex7, vmf:gh2 … vmf:gh{HERMITE_MAX}"
                    ),
                )
            })?
            .filter(params),
    })
}

/// The name of the [`Separate`] baseline (MATH.md §6.1): a filter name, not
/// a [`Method`], since the GPU renderer runs it as `vmf` with its colour
/// flattened.
pub const SEPARATE: &str = "separate";

/// n of a name `vmf:gh<n>` with 2 ≤ n ≤ [`HERMITE_MAX`].
fn hermite_order(name: &str) -> Option<u8> {
    let n: u8 = name.strip_prefix("vmf:gh")?.parse().ok()?;
    (2..=HERMITE_MAX).contains(&n).then_some(n)
}

/// Shading the BCSDF at a single tangent with (possibly widened) longitudinal
/// widths: `c · S · cos θi`, the shared core of the three baselines, with
/// TT and D coloured by the footprint's `tint = mean(c·rgb)` (MATH.md §2.6).
#[allow(clippy::too_many_arguments)]
fn shade_single(p: &Params, c: f32, tint: Rgb, t: Vec3, wi: Vec3, wo: Vec3, beta_r: f32, beta_tt: f32) -> Rgb {
    let q = Params { beta_r, beta_tt, ..*p };
    let a = Angles::new(t, wi, wo);
    (bsdf::eval_r(&q, &a) * c + (bsdf::eval_tt(&q, &a) + bsdf::eval_d(&q)) * tint) * a.cos_theta_i
}

/// One cluster's lobes put together with its yarn's colour (MATH.md §2.6):
/// `r`, `tt`, `d` are the unit-albedo R, TT and D integrals; R, reflected
/// at the fibre's surface, is weighed by the cluster's weight `w`, and TT
/// and D, which cross the fibre, by its `tint = w·colour`.
#[inline]
fn coloured_lobes(p: &Params, r: f32, tt: f32, d: f32, w: f32, tint: Rgb) -> Rgb {
    p.a_r * (r * w) + (p.a_tt * tt + bsdf::eval_d(p) * d) * tint
}

/// Normalised mean tangent and its coverage-normalised length `|t̄|`.
/// A footprint whose tangents cancel exactly shades the surface normal.
fn mean_tangent(s: &Stats) -> (Vec3, f32) {
    let c = s.mean[3];
    let ct = Vec3::new(s.mean[0], s.mean[1], s.mean[2]);
    let len = ct.length();
    if c <= 0.0 || len <= 1e-9 * c {
        return (Vec3::Z, 0.0);
    }
    (ct / len, (len / c).min(1.0))
}

/// `∇_t θh` at unit `t`, in the plane ⊥ t: `(P_t wi / cos θi + P_t wo / cos θo)/2`.
/// Its length is `cos(φ/2)` (MATH.md §5).
#[inline]
pub fn grad_theta_h(t: Vec3, wi: Vec3, wo: Vec3) -> Vec3 {
    let unit_perp = |w: Vec3| {
        let p = w - t * w.dot(t);
        let l = p.length();
        if l > 1e-6 {
            p / l
        } else {
            Vec3::ZERO
        }
    };
    0.5 * (unit_perp(wi) + unit_perp(wo))
}

/// A cluster's vMF and the fiber-frame geometry at its mean direction.
struct ClusterGeom {
    weight: f32,
    mu: Vec3,
    kappa: f32,
    a: Angles,
    /// `∇θh` at μ (⊥ μ, length `cos(φ/2)`).
    grad: Vec3,
}

#[inline]
fn cluster_geom(cl: &[f32; 4], wi: Vec3, wo: Vec3) -> Option<ClusterGeom> {
    let weight = cl[3];
    if weight <= 0.0 {
        return None;
    }
    let (mu, kappa) = crate::vmf::from_mean(Vec3::new(cl[0], cl[1], cl[2]) / weight);
    Some(ClusterGeom { weight, mu, kappa, a: Angles::new(mu, wi, wo), grad: grad_theta_h(mu, wi, wo) })
}

/// The slowly varying factors common to every lobe at one direction:
/// `cos θi / cos²θd`, times each lobe's azimuthal term.
#[inline]
fn slow_factors(p: &Params, a: &Angles) -> (f32, f32, f32) {
    let s = a.cos_theta_i / a.cos2_theta_d;
    (s * n_r(a.cos_half_phi), s * n_tt(p.gamma_tt, a.phi), a.cos_theta_i)
}

/// The point at geodesic offset `d` (⊥ μ) from μ.
#[inline]
fn exp_map(mu: Vec3, d: Vec3) -> Vec3 {
    let l = d.length();
    if l < 1e-9 {
        return mu;
    }
    (mu * l.cos() + d * (l.sin() / l)).normalize()
}

/// What the filter tests share: a seeded generator and random directions.
#[cfg(test)]
pub(crate) mod test_util {
    use glam::Vec3;

    pub fn rng(seed: u64) -> impl FnMut() -> f32 {
        let mut r = crate::rng::SplitMix64::new(seed);
        move || r.next_f32()
    }

    pub fn dir(u: &mut impl FnMut() -> f32) -> Vec3 {
        crate::vmf::sample(Vec3::Z, 0.0, u(), u())
    }
}

#[cfg(test)]
mod tests {
    use super::test_util::*;
    use super::*;
    use crate::bake::{sym3_outer, Bake, BakeOptions, ClusterMode};
    use crate::bsdf::response;
    use crate::texture::{generate, Pattern, PatternParams};

    /// `by_name` takes every method and variant it lists, `vmf:gh<n>` for
    /// n in 2..=HERMITE_MAX only, and refuses anything else naming the
    /// field and the valid names; a one-texel footprint, where every node
    /// rule collapses onto the texel, gives the texel's response for every
    /// variant with nodes (the rule's weights sum to 1).
    #[test]
    fn filters_by_name() {
        let p = Params::default();
        for name in ["vmf", "moments", "vmf:near", "vmf:hex7", "vmf:gh2", "vmf:gh17", "vmf:gh40"] {
            assert!(by_name(name, p).is_ok(), "{name}");
        }
        for name in ["vmf:gh1", "vmf:gh41", "vmf:gh", "vmf:ghx", "vmf:hex", "vmf:gh-3"] {
            let e = by_name(name, p).err().map(|e| e.to_string()).unwrap_or_default();
            assert!(e.contains("method") && e.contains("vmf:gh2 … vmf:gh40") && e.contains(name), "{name}: {e}");
        }
        let (t, wi, wo, c) = (Vec3::new(0.6, 0.0, 0.8), Vec3::new(0.0, 0.6, -0.8), Vec3::new(0.0, -0.85, 0.53), 0.7);
        let ct = t * c;
        let s = Stats {
            mean: [ct.x, ct.y, ct.z, c],
            m2: sym3_outer(t, c),
            clusters: vec![[ct.x, ct.y, ct.z, c]],
            cluster_m2: vec![sym3_outer(t, c)],
            colour: None,
        };
        let want = response(&p, t, c, wi, wo.normalize());
        for name in ["vmf:hex7", "vmf:gh3", "vmf:gh12"] {
            let got = by_name(name, p).unwrap().eval(&s, wi, wo.normalize());
            assert!((got - want).abs().max_element() <= 2e-4 * want.max_element(), "{name}: {got} vs {want}");
        }
    }

    /// A footprint of one texel: every method but vmf-paper is exact, and
    /// vmf-paper's SG is exact in the limit up to κ_max's spread (1e-3).
    /// With a yarn colour, TT and D take it and R does not, in every method
    /// and in `separate` (MATH.md §2.6).
    #[test]
    fn one_texel_footprints_reproduce_the_texel() {
        let p = Params::default();
        let mut u = rng(5);
        for _ in 0..5000 {
            let (t, wi, wo, c) = (dir(&mut u), dir(&mut u), dir(&mut u), 0.2 + 0.8 * u());
            let ct = t * c;
            let mut s = Stats { mean: [ct.x, ct.y, ct.z, c], m2: sym3_outer(t, c), ..Stats::default() };
            s.clusters = vec![[0.0; 4]; 3];
            s.clusters[1] = s.mean;
            s.cluster_m2 = vec![[0.0; 6]; 3];
            s.cluster_m2[1] = s.m2;
            let want = response(&p, t, c, wi, wo);
            let scale = want.max_element().max(1e-3);
            for m in Method::ALL {
                let got = m.filter(p).eval(&s, wi, wo);
                let tol = if m == Method::VmfPaper { 2e-3 } else { 2e-4 };
                assert!(
                    (got - want).abs().max_element() <= tol * scale,
                    "{m}: {got} vs {want} (t={t} wi={wi} wo={wo})"
                );
            }
            let rgb = Vec3::new(u(), u(), u());
            let tint = (rgb * c).to_array();
            s.colour = Some(crate::bake::Colours { mean: tint, clusters: vec![[0.0; 3], tint, [0.0; 3]] });
            let want = crate::bsdf::response_coloured(&p, t, c, rgb, wi, wo);
            let scale = want.max_element().max(1e-3);
            for name in Method::ALL.iter().map(|m| m.name()).chain([SEPARATE]) {
                let got = by_name(name, p).unwrap().eval(&s, wi, wo);
                let tol = if name == "vmf-paper" { 2e-3 } else { 2e-4 };
                assert!((got - want).abs().max_element() <= tol * scale, "{name}, coloured: {got} vs {want}");
            }
        }
    }

    #[test]
    fn filters_are_finite_and_nonnegative_on_arbitrary_statistics() {
        let p = Params::default();
        let mut u = rng(9);
        for i in 0..3000 {
            let k = 4;
            let mut s = Stats::default();
            let mut total = [0.0f32; 4];
            let mut m2 = [0.0f32; 6];
            s.clusters = vec![[0.0; 4]; k];
            s.cluster_m2 = vec![[0.0; 6]; k];
            for j in 0..k {
                // Random mixtures of a few unit tangents, some cancelling.
                for _ in 0..(i % 4) {
                    let (t, c) = (dir(&mut u), u());
                    let o = sym3_outer(t, c);
                    for c2 in 0..6 {
                        s.cluster_m2[j][c2] += o[c2];
                        m2[c2] += o[c2];
                    }
                    for (a, b) in s.clusters[j].iter_mut().zip([t.x * c, t.y * c, t.z * c, c]) {
                        *a += b;
                    }
                }
                for (t, v) in total.iter_mut().zip(s.clusters[j]) {
                    *t += v;
                }
            }
            s.mean = total;
            s.m2 = m2;
            if i % 7 == 0 {
                s.mean = [0.0, 0.0, 0.0, 0.5]; // tangents that cancel exactly
            }
            let (wi, wo) = (dir(&mut u), dir(&mut u));
            for m in Method::ALL {
                let v = m.filter(p).eval(&s, wi, wo);
                assert!(v.is_finite() && v.min_element() >= 0.0, "{m}: {v}");
            }
            let sp = Vmf {
                params: p,
                options: VmfOptions {
                    spread: Spread::Covariance,
                    sigma_points: true,
                    widen: true,
                    tilt: Tilt::None,
                    nodes: Nodes::None,
                    node_floor: 0.0,
                },
            };
            let v = sp.eval(&s, wi, wo);
            assert!(v.is_finite() && v.min_element() >= 0.0, "sigma points: {v}");
        }
    }

    /// The gradient identity of MATH.md §5: `|P_t ∇θh| = cos(φ/2)`, and it
    /// predicts θh's change under a small rotation of t.
    #[test]
    fn grad_theta_h_matches_finite_differences() {
        let mut u = rng(13);
        for _ in 0..2000 {
            let (t, wi, wo) = (dir(&mut u), dir(&mut u), dir(&mut u));
            let a = Angles::new(t, wi, wo);
            if a.cos_theta_i < 0.05 || wo.dot(t).abs() > 0.99 {
                continue;
            }
            let g = grad_theta_h(t, wi, wo);
            assert!((g.length() - a.cos_half_phi).abs() < 1e-3, "{} vs {}", g.length(), a.cos_half_phi);
            let (e1, _) = crate::vmf::basis(t);
            let h = 1e-3;
            let t2 = (t + e1 * h).normalize();
            let fd = (Angles::new(t2, wi, wo).theta_h - a.theta_h) / h;
            assert!((fd - g.dot(e1)).abs() < 2e-2, "{fd} vs {}", g.dot(e1));
        }
    }

    /// On a knit at a coarse LoD, the joint filters beat tangent filtering
    /// (a plane-ortho smoke test; the full sweep is `fiberlod compare`).
    #[test]
    fn vmf_beats_baselines_on_a_coarse_knit_footprint() {
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let bake =
            Bake::new(&map, BakeOptions { k: 16, mode: ClusterMode::Adaptive, covariance: true, seed: 1 }).unwrap();
        let p = Params::default();
        let mut s = Stats::default();
        bake.sample(0.5, 0.5, bake.max_lod(), Channels::ALL, &mut s);
        for cfg in crate::ortho::CONFIGS {
            let (wi, wo) = (cfg.wi(), cfg.wo());
            let want: Vec3 =
                map.texels().iter().map(|x| response(&p, x.t, x.c, wi, wo)).sum::<Vec3>() / map.texels().len() as f32;
            let err = |m: Method| ((m.filter(p).eval(&s, wi, wo) - want).length() / want.length()) as f64;
            let (v, t, mo) = (err(Method::Vmf), err(Method::Toksvig), err(Method::Moments));
            assert!(v < 0.05, "{}: vmf relative error {v}", cfg.id);
            assert!(v < t && v < mo, "{}: vmf {v}, toksvig {t}, moments {mo}", cfg.id);
        }
    }
}
