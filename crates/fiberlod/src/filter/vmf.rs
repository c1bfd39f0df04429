//! `vmf`: the project's method (MATH.md §5.2–5.4) — adaptive clusters with
//! covariance, band-aware widening, R's slow factors at the tilted point,
//! TT and D at three nodes along each cluster's major axis — and its
//! ablation variants.

use super::*;

/// How `vmf` estimates the spread of θh inside one cluster.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Spread {
    /// Isotropic vMF: per-axis tangent-plane variance `A(κ)/κ`.
    Isotropic,
    /// The cluster's stored second moment: `σh² = gᵀ M₂ g` (g ⊥ μ).
    Covariance,
}

/// The parts of `vmf` that the ablation switches.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct VmfOptions {
    /// How a cluster's spread is estimated.
    pub spread: Spread,
    /// Average θh's mean and variance and the slow factors over five sigma
    /// points of each cluster (needs covariance), instead of at μ alone.
    pub sigma_points: bool,
    /// Widen the longitudinal lobes by the cluster's θh variance at all.
    pub widen: bool,
    /// Which lobes evaluate their slow factors where the lobe's weight sits
    /// in the cluster (see `tilted`) rather than at μ.
    pub tilt: Tilt,
    /// Average TT and D over three nodes along the cluster's major axis
    /// (see [`tt_d_at_nodes`]) instead of evaluating them at μ (needs
    /// covariance; takes precedence over tilting TT).
    pub tt_nodes: bool,
}

/// See [`VmfOptions::tilt`]. Tilting TT as well is an ablation only: at B4
/// its `N_TT(φ)` changes too fast across a cluster for a first-order shift
/// (`fiberlod ablate`, column `vmf+tilt-tt`; docs/DESIGN.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Tilt {
    /// Slow factors at μ.
    None,
    /// R's slow factors at the tilted point.
    R,
    /// R's and TT's slow factors at their tilted points.
    RAndTT,
}

impl Default for VmfOptions {
    fn default() -> Self {
        VmfOptions { spread: Spread::Covariance, sigma_points: false, widen: true, tilt: Tilt::R, tt_nodes: true }
    }
}

/// `vmf`: the project's method (MATH.md §5, band-aware R/TT [ours]). Each
/// cluster's longitudinal Gaussians are widened by the variance of θh over
/// the cluster, `g(√(β² + σh²); θh(μ) − α)`, with `σh² = gᵀ Σ g` along the
/// exact gradient `g = ∇θh` (length `cos(φ/2)`), so forward scattering is
/// not over-widened. Slow factors at μ, or at sigma points (ablation).
pub struct Vmf {
    /// The material.
    pub params: Params,
    /// Which parts are on.
    pub options: VmfOptions,
}

impl Vmf {
    /// `Σ g` in the plane ⊥ μ: the cluster's covariance applied to `∇θh`.
    fn spread_times_grad(&self, s: &Stats, j: usize, g: &ClusterGeom) -> Vec3 {
        match (self.options.spread, s.cluster_m2.get(j)) {
            (Spread::Covariance, Some(m)) => {
                let v = sym3_mul(m, g.grad) / g.weight;
                v - g.mu * v.dot(g.mu)
            }
            _ => g.grad * isotropic_axis_var(g.kappa),
        }
    }

    /// Tangent-plane covariance of cluster `j` about μ, as a symmetric
    /// second moment (valid for vectors ⊥ μ); isotropic from κ otherwise.
    fn spread_var(&self, s: &Stats, j: usize, g: &ClusterGeom) -> f32 {
        match (self.options.spread, s.cluster_m2.get(j)) {
            (Spread::Covariance, Some(m)) => sym3_quad_f64(&m.map(|x| x / g.weight), g.grad),
            _ => g.grad.length_squared() * isotropic_axis_var(g.kappa),
        }
    }
}

/// Where a lobe's weight sits inside a cluster. With θh linear in the
/// tangent-plane offset δ (`θh ≈ θh(μ) + g·δ`) and δ ~ N(0, Σ), the product
/// `g(β; θh − α)·N(δ; 0, Σ)` is a Gaussian in δ centred at `−Σg·x/v`
/// (`x = θh(μ) − α`, `v = β² + gᵀΣg`): evaluating the slow factors there
/// captures, to first order, their correlation with the lobe. A real
/// cluster has bounded support, so the offset's Mahalanobis length
/// `|x/v|·√(gᵀΣg)` is capped at [`TILT_MAX_SIGMA`].
fn tilted(mu: Vec3, sigma_g: Vec3, x_over_v: f32, var: f32) -> Vec3 {
    let m = x_over_v.abs() * var.sqrt();
    let k = if m > TILT_MAX_SIGMA { x_over_v * (TILT_MAX_SIGMA / m) } else { x_over_v };
    exp_map(mu, sigma_g * -k)
}

/// The cap on the tilt, in cluster standard deviations.
pub const TILT_MAX_SIGMA: f32 = 1.0;

/// Per-axis tangent-plane variance of `vMF(κ)`: `(1 − E[(μ·t)²])/2 = A(κ)/κ`.
#[inline]
fn isotropic_axis_var(kappa: f32) -> f32 {
    if kappa < 1e-3 {
        1.0 / 3.0
    } else {
        crate::vmf::mean_resultant_length(kappa) / kappa
    }
}

impl Filter for Vmf {
    fn channels(&self) -> Channels {
        Channels { clusters: true, cluster_m2: self.options.spread == Spread::Covariance || self.options.sigma_points }
    }

    fn eval(&self, s: &Stats, wi: Vec3, wo: Vec3) -> Rgb {
        if self.options == VmfOptions::default() && !s.cluster_m2.is_empty() {
            return lanes::eval_covariance(&self.params, s, wi, wo);
        }
        self.eval_scalar(s, wi, wo)
    }
}

impl Vmf {
    /// The readable one-cluster-at-a-time evaluation; every option goes
    /// through here, and the default one also has a vectorised twin.
    pub fn eval_scalar(&self, s: &Stats, wi: Vec3, wo: Vec3) -> Rgb {
        let p = &self.params;
        let d = bsdf::eval_d(p);
        let (br2, btt2) = (p.beta_r * p.beta_r, p.beta_tt * p.beta_tt);
        let mut sum = Rgb::ZERO;
        for (j, cl) in s.clusters.iter().enumerate() {
            let Some(g) = cluster_geom(cl, wi, wo) else { continue };
            let lobe = if self.options.sigma_points && !s.cluster_m2.is_empty() {
                sigma_point_lobes(p, &s.cluster_m2[j], &g, wi, wo)
            } else {
                let var = if self.options.widen { self.spread_var(s, j, &g) } else { 0.0 };
                let (vr, vtt) = (br2 + var, btt2 + var);
                let (xr, xtt) = (g.a.theta_h - p.alpha_r, g.a.theta_h - p.alpha_tt);
                let (mut sr, mut stt, ci) = slow_factors(p, &g.a);
                if self.options.tilt != Tilt::None {
                    let sg = self.spread_times_grad(s, j, &g);
                    sr = slow_factors(p, &Angles::new(tilted(g.mu, sg, xr / vr, var), wi, wo)).0;
                    if self.options.tilt == Tilt::RAndTT {
                        stt = slow_factors(p, &Angles::new(tilted(g.mu, sg, xtt / vtt, var), wi, wo)).1;
                    }
                }
                let r = 0.5 * gaussian(vr.sqrt(), xr) * sr;
                match s.cluster_m2.get(j) {
                    Some(m2) if self.options.tt_nodes && self.options.widen => {
                        let (tt, d) = tt_d_at_nodes(p, m2, &g, wi, wo);
                        [r, tt, d]
                    }
                    _ => [r, 0.5 * gaussian(vtt.sqrt(), xtt) * stt, ci],
                }
            };
            sum += (p.a_r * lobe[0] + p.a_tt * lobe[1] + d * lobe[2]) * g.weight;
        }
        sum
    }
}

/// The principal axes of a cluster's tangent-plane covariance `M₂/W`
/// (valid ⊥ μ): `(u1, λ1, u2, λ2)` with `λ1 ≥ λ2 ≥ 0`, `u1 ⊥ u2 ⊥ μ`. The
/// eigenvector comes from the better-conditioned row of `A − λ1 I`, so no
/// angle is needed (the lanes and the WGSL twin do the same).
pub fn principal_axes(m2: &[f32; 6], w: f32, mu: Vec3) -> (Vec3, f32, Vec3, f32) {
    let (e1, e2) = crate::vmf::basis(mu);
    let (a, b, c) = (sym3_quad(m2, e1) / w, sym3_quad(m2, e2) / w, sym3_mul(m2, e2).dot(e1) / w);
    let (mid, half) = (0.5 * (a + b), 0.5 * (a - b));
    let disc = (half * half + c * c).sqrt();
    let (x, y) = if half >= 0.0 { (half + disc, c) } else { (c, disc - half) };
    let n = (x * x + y * y).sqrt();
    let (x, y) = if n > 1e-30 { (x / n, y / n) } else { (1.0, 0.0) };
    (e1 * x + e2 * y, (mid + disc).max(0.0), e2 * x - e1 * y, (mid - disc).max(0.0))
}

/// TT and D of one cluster (MATH.md §5, TT [ours]) by the three-node
/// Gauss–Hermite rule along the cluster's major axis `u1`: nodes μ and
/// `μ ⊕ ±√(3λ1) u1` (weights 2/3, 1/6, 1/6; exact for quintics along the
/// axis), each evaluating the whole TT integrand — Gaussian, `N_TT`,
/// `cos θi / cos²θd` — with the Gaussian widened only by the minor axis's
/// θh variance `λ2 (∇θh·u2)²`. TT's slow factors are not slow in forward
/// scattering: `cos θi / cos²θd` tends to `1/cos θi`, sharply peaked where
/// tangents approach `wi`, and `N_TT(φ)` turns fast there, so their value
/// at μ misses the cluster's mean (B3, B4). The nodes step at most 90°, and
/// by `λ1` less [`NODE_VAR_FLOOR`].
fn tt_d_at_nodes(p: &Params, m2: &[f32; 6], g: &ClusterGeom, wi: Vec3, wo: Vec3) -> (f32, f32) {
    let (u1, l1, u2, l2) = principal_axes(m2, g.weight, g.mu);
    let vtt = p.beta_tt * p.beta_tt + l2 * g.grad.dot(u2).powi(2);
    let step = u1 * (3.0 * (l1 - NODE_VAR_FLOOR).max(0.0)).sqrt().min(PI / 2.0);
    let node = |a: &Angles| (gaussian(vtt.sqrt(), a.theta_h - p.alpha_tt) * slow_factors(p, a).1, a.cos_theta_i);
    let (t0, d0) = node(&g.a);
    let (tp, dp) = node(&Angles::new(exp_map(g.mu, step), wi, wo));
    let (tm, dm) = node(&Angles::new(exp_map(g.mu, -step), wi, wo));
    (0.5 * ((2.0 / 3.0) * t0 + (1.0 / 6.0) * (tp + tm)), (2.0 / 3.0) * d0 + (1.0 / 6.0) * (dp + dm))
}

/// The major-axis variance (rad²) subtracted before TT's nodes are placed.
/// The GPU stores second moments in f16 by default, whose rounding (half an
/// ulp, 2⁻¹² of each channel) fakes tangent-plane variances of this size in
/// a one-texel cluster: ±1.6° nodes, enough to move B3's sharp TT peak
/// (`fiberlod eval --scenes plane-ortho --configs B3 --lods 0`: 8e-5 without
/// the floor, 7e-7 with it). A larger floor gives back part of the nodes'
/// gain at LoD 1, where real clusters are that tight.
pub const NODE_VAR_FLOOR: f32 = 2.5e-4;

/// Unscented transform over the cluster's tangent-plane covariance: sigma
/// points `μ ± √(3λ_k) e_k` (weights 1/6) and μ (weight 1/3), mapped onto the
/// sphere. θh's mean and variance over them set the widened Gaussian; the slow
/// factors are averaged over them.
fn sigma_point_lobes(p: &Params, m2: &[f32; 6], g: &ClusterGeom, wi: Vec3, wo: Vec3) -> [f32; 3] {
    let (u1, l1, u2, l2) = principal_axes(m2, g.weight, g.mu);
    let pts = [
        (g.mu, 1.0 / 3.0),
        (exp_map(g.mu, u1 * (3.0 * l1).sqrt()), 1.0 / 6.0),
        (exp_map(g.mu, -u1 * (3.0 * l1).sqrt()), 1.0 / 6.0),
        (exp_map(g.mu, u2 * (3.0 * l2).sqrt()), 1.0 / 6.0),
        (exp_map(g.mu, -u2 * (3.0 * l2).sqrt()), 1.0 / 6.0),
    ];
    let (mut mean, mut sq, mut slow) = (0.0, 0.0, [0.0f32; 3]);
    for (t, wt) in pts {
        let an = Angles::new(t, wi, wo);
        mean += wt * an.theta_h;
        sq += wt * an.theta_h * an.theta_h;
        let f = slow_factors(p, &an);
        slow[0] += wt * f.0;
        slow[1] += wt * f.1;
        slow[2] += wt * f.2;
    }
    let var = (sq - mean * mean).max(0.0);
    let mr = gaussian((p.beta_r * p.beta_r + var).sqrt(), mean - p.alpha_r);
    let mtt = gaussian((p.beta_tt * p.beta_tt + var).sqrt(), mean - p.alpha_tt);
    [0.5 * mr * slow[0], 0.5 * mtt * slow[1], slow[2]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::{Bake, BakeOptions, ClusterMode};
    use crate::filter::test_util::*;
    use crate::texture::{generate, Pattern, PatternParams};

    /// The axes solve the 2×2 eigenproblem of the tangent-plane covariance:
    /// orthonormal, ⊥ μ, and `u1ᵀ Σ u1 = λ1`, `u2ᵀ Σ u2 = λ2`, `u1ᵀ Σ u2 = 0`
    /// (f32 arithmetic on O(1) entries: 1e-5).
    #[test]
    fn principal_axes_diagonalise_the_tangent_plane_covariance() {
        let mut u = rng(11);
        for _ in 0..1000 {
            let mu = dir(&mut u);
            let (e1, e2) = crate::vmf::basis(mu);
            let w = 0.5 + u();
            // A random tangent-plane covariance (plus a μ μᵀ part it must ignore) times w.
            let (a, b) = (e1 * (0.1 + u()) + e2 * (u() - 0.5), e2 * (0.1 * u()));
            let mut m = [0.0f32; 6];
            for v in [a, b, mu] {
                let o = crate::bake::sym3_outer(v, w);
                for (x, y) in m.iter_mut().zip(o) {
                    *x += y;
                }
            }
            let (u1, l1, u2, l2) = principal_axes(&m, w, mu);
            let q = |x: Vec3, y: Vec3| sym3_mul(&m, y).dot(x) / w;
            assert!((u1.length() - 1.0).abs() < 1e-5 && (u2.length() - 1.0).abs() < 1e-5);
            assert!(u1.dot(mu).abs() < 1e-5 && u2.dot(mu).abs() < 1e-5 && u1.dot(u2).abs() < 1e-5);
            assert!(l1 >= l2 && l2 >= 0.0, "{l1} {l2}");
            assert!((q(u1, u1) - l1).abs() < 1e-5 && (q(u2, u2) - l2).abs() < 1e-5, "{l1} {l2}");
            assert!(q(u1, u2).abs() < 1e-5, "{}", q(u1, u2));
        }
    }

    /// The vectorised default path is the scalar path, to f32 rounding: 1e-4
    /// of the pixel, the worst case being a cluster with `wi` within 1° of ±μ,
    /// where `cos θi` and `∇θh` are ill-conditioned in either form.
    #[test]
    fn vectorised_vmf_matches_scalar_vmf() {
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let bake =
            Bake::new(&map, BakeOptions { k: 16, mode: ClusterMode::Adaptive, covariance: true, seed: 1 }).unwrap();
        let mut u = rng(21);
        let mut s = Stats::default();
        for preset in crate::bsdf::Preset::ALL {
            let f = Vmf { params: preset.params(), options: VmfOptions::default() };
            for _ in 0..2000 {
                bake.sample(u(), u(), u() * bake.max_lod(), Channels::ALL, &mut s);
                let (wi, wo) = (dir(&mut u), dir(&mut u));
                let (a, b) = (f.eval(&s, wi, wo), f.eval_scalar(&s, wi, wo));
                assert!((a - b).abs().max_element() <= 1e-4 * b.max_element() + 1e-7, "{preset:?}: {a} vs {b}");
            }
        }
    }
}
