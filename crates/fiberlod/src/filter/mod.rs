//! Filters: estimates of the footprint's effective BCSDF `f_eff` from its
//! baked linear statistics alone (MATH.md §3, §5, §6). Each filter is a value
//! with one method, [`Filter::eval`]; all return radiance under unit
//! irradiance, like [`bsdf::response`] averaged over the footprint.

mod lanes;

use crate::bake::{sym3_mul, sym3_quad, sym3_quad_f64, Channels, Stats};
use crate::bsdf::{self, gaussian, n_r, n_tt, Angles, Params, Rgb};
use crate::vmf;
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::f32::consts::PI;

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
    Naive,
    Toksvig,
    Moments,
    VmfPaper,
    Vmf,
}

impl Method {
    pub const ALL: [Method; 5] = [Method::Naive, Method::Toksvig, Method::Moments, Method::VmfPaper, Method::Vmf];

    /// The position in [`Method::ALL`]: the method id the shaders switch on.
    pub fn index(self) -> usize {
        Method::ALL.iter().position(|m| *m == self).expect("every method is in ALL")
    }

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

/// A filter by name: a [`Method`] id, or one of `vmf`'s ablation variants:
/// `vmf:none` (no widening, no tilt), `vmf:iso` (isotropic vMF spread),
/// `vmf:sigma` (sigma points), `vmf:no-tilt`, `vmf:tilt-tt` (tilt R and TT)
/// and `vmf:tt-mu` (TT and D at μ instead of at three nodes). None of the
/// variants takes TT at nodes: they are vmf's earlier stages, as the
/// ablation lists them.
pub fn by_name(name: &str, params: Params) -> Result<Box<dyn Filter>, String> {
    let vmf = |spread, sigma_points, widen, tilt| -> Box<dyn Filter> {
        Box::new(Vmf { params, options: VmfOptions { spread, sigma_points, widen, tilt, tt_nodes: false } })
    };
    Ok(match name {
        "vmf:none" => vmf(Spread::Covariance, false, false, Tilt::None),
        "vmf:iso" => vmf(Spread::Isotropic, false, true, Tilt::None),
        "vmf:sigma" => vmf(Spread::Covariance, true, true, Tilt::None),
        "vmf:no-tilt" => vmf(Spread::Covariance, false, true, Tilt::None),
        "vmf:tilt-tt" => vmf(Spread::Covariance, false, true, Tilt::RAndTT),
        "vmf:tt-mu" => vmf(Spread::Covariance, false, true, Tilt::R),
        _ => name
            .parse::<Method>()
            .map_err(|e| {
                format!("{e}, or a variant vmf:none, vmf:iso, vmf:sigma, vmf:no-tilt, vmf:tilt-tt, vmf:tt-mu")
            })?
            .filter(params),
    })
}

/// Shading the BCSDF at a single tangent with (possibly widened) longitudinal
/// widths: `c · S · cos θi`, the shared core of the three baselines.
fn shade_single(p: &Params, c: f32, t: Vec3, wi: Vec3, wo: Vec3, beta_r: f32, beta_tt: f32) -> Rgb {
    let q = Params { beta_r, beta_tt, ..*p };
    let a = Angles::new(t, wi, wo);
    (bsdf::eval_r(&q, &a) + bsdf::eval_tt(&q, &a) + bsdf::eval_d(&q)) * (c * a.cos_theta_i)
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

/// `naive`: shade once at the normalised mipmapped mean tangent (MATH.md §6).
pub struct Naive(pub Params);

impl Filter for Naive {
    fn channels(&self) -> Channels {
        Channels::MEAN_ONLY
    }

    fn eval(&self, s: &Stats, wi: Vec3, wo: Vec3) -> Rgb {
        let (t, _) = mean_tangent(s);
        shade_single(&self.0, s.mean[3], t, wi, wo, self.0.beta_r, self.0.beta_tt)
    }
}

/// `toksvig`: widen both longitudinal lobes by `σ² = (1−|t̄|)/|t̄|` (MATH.md §6).
pub struct Toksvig(pub Params);

impl Filter for Toksvig {
    fn channels(&self) -> Channels {
        Channels::MEAN_ONLY
    }

    fn eval(&self, s: &Stats, wi: Vec3, wo: Vec3) -> Rgb {
        let (t, len) = mean_tangent(s);
        let var = if len > 0.0 { (1.0 - len) / len } else { 1e4 };
        let p = &self.0;
        let (br, btt) = ((p.beta_r * p.beta_r + var).sqrt(), (p.beta_tt * p.beta_tt + var).sqrt());
        shade_single(p, s.mean[3], t, wi, wo, br, btt)
    }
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

/// `moments`: LEAN / Zirr–Kaplanyan-style covariance widening adapted to
/// tangents (MATH.md §6): both longitudinal widths grow by `gᵀ Cov g` with
/// `g = ∇θh` at the normalised mean.
pub struct Moments(pub Params);

impl Filter for Moments {
    fn channels(&self) -> Channels {
        Channels::MEAN_ONLY
    }

    fn eval(&self, s: &Stats, wi: Vec3, wo: Vec3) -> Rgb {
        let c = s.mean[3];
        if c <= 0.0 {
            return Rgb::ZERO;
        }
        let (t, _) = mean_tangent(s);
        let e = Vec3::new(s.mean[0], s.mean[1], s.mean[2]) / c;
        let g = grad_theta_h(t, wi, wo);
        let second = s.m2.map(|x| x / c);
        let var = (sym3_quad(&second, g) - e.dot(g).powi(2)).max(0.0);
        let p = &self.0;
        let (br, btt) = ((p.beta_r * p.beta_r + var).sqrt(), (p.beta_tt * p.beta_tt + var).sqrt());
        shade_single(p, c, t, wi, wo, br, btt)
    }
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
    let (mu, kappa) = vmf::from_mean(Vec3::new(cl[0], cl[1], cl[2]) / weight);
    Some(ClusterGeom { weight, mu, kappa, a: Angles::new(mu, wi, wo), grad: grad_theta_h(mu, wi, wo) })
}

/// The slowly varying factors common to every lobe at one direction:
/// `cos θi / cos²θd`, times each lobe's azimuthal term.
#[inline]
fn slow_factors(p: &Params, a: &Angles) -> (f32, f32, f32) {
    let s = a.cos_theta_i / a.cos2_theta_d;
    (s * n_r(a.cos_half_phi), s * n_tt(p.gamma_tt, a.phi), a.cos_theta_i)
}

/// The paper's spherical-Gaussian longitudinal term, convolved with
/// `vMF(μ, κ)` by the classic closed form (MATH.md §5, R lobe).
///
/// `M(t) = g(β; θh(t) − α)` is written as `a·exp(λ(v·t − 1))` with
/// `λ = |∇θh|²/β²`: the paper's λ "approximated from β and" the view
/// geometry, i.e. the SG's curvature matches the Gaussian's along the
/// direction in which θh moves. `v` lies on the great circle from μ along
/// `∇θh`, at the first-order distance `δ = (α − θh(μ))/|∇θh|` to the
/// highlight band (clamped to 90°), and `a` makes the SG equal `M` at μ. So
/// the result is exact as `κ → ∞`, and tends to the constant `M(μ)` as
/// `∇θh → 0` (forward scattering), where a fixed `λ = 1/β²` would fail.
pub fn sg_longitudinal(beta: f32, alpha: f32, theta_h: f32, grad_len: f32, kappa: f32) -> f32 {
    let lambda = grad_len * grad_len / (beta * beta);
    let delta = if grad_len > 1e-6 { ((alpha - theta_h) / grad_len).clamp(-PI / 2.0, PI / 2.0) } else { 0.0 };
    let one_minus_cos = 2.0 * (0.5 * delta).sin().powi(2);
    // a·κ/(κ+λ)·exp(λ'(cos δ − 1)) with a = M(μ)·exp(λ(1 − cos δ)) and
    // λ' = κλ/(κ+λ), combined in one exponent so neither factor overflows.
    let x = theta_h - alpha;
    let denom = (kappa + lambda).max(1e-20);
    let exponent = -0.5 * x * x / (beta * beta) + lambda * lambda / denom * one_minus_cos;
    crate::bsdf::INV_SQRT_2PI / beta * kappa / denom * exponent.exp()
}

/// `vmf-paper`: K fixed clusters (the bake's), the SG closed form for R and
/// TT's longitudinal term, and every slow factor (`N_R`, `N_TT`, `1/cos²θd`,
/// `cos θi`) at the cluster centre μ, as in the paper's CCV base term.
pub struct VmfPaper(pub Params);

impl Filter for VmfPaper {
    fn channels(&self) -> Channels {
        Channels { clusters: true, cluster_m2: false }
    }

    fn eval(&self, s: &Stats, wi: Vec3, wo: Vec3) -> Rgb {
        let p = &self.0;
        let d = bsdf::eval_d(p);
        let mut sum = Rgb::ZERO;
        for cl in &s.clusters {
            let Some(g) = cluster_geom(cl, wi, wo) else { continue };
            let gl = g.a.cos_half_phi;
            let (sr, stt, ci) = slow_factors(p, &g.a);
            let mr = sg_longitudinal(p.beta_r, p.alpha_r, g.a.theta_h, gl, g.kappa);
            let mtt = sg_longitudinal(p.beta_tt, p.alpha_tt, g.a.theta_h, gl, g.kappa);
            sum += (p.a_r * (0.5 * mr * sr) + p.a_tt * (0.5 * mtt * stt) + d * ci) * g.weight;
        }
        sum
    }
}

/// How `vmf` estimates the spread of θh inside one cluster.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Spread {
    /// Isotropic vMF: per-axis tangent-plane variance `A(κ)/κ`.
    Isotropic,
    /// The cluster's stored second moment: `σh² = gᵀ M₂ g` (g ⊥ μ).
    Covariance,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct VmfOptions {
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

/// See [`VmfOptions::tilt`]. Tilting TT as well was measured to hurt: at
/// B4 its `N_TT(φ)` changes too fast across a cluster for a first-order
/// shift (`fiberlod ablate`, column `vmf+tilt-tt`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Tilt {
    None,
    R,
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
    pub params: Params,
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
        vmf::mean_resultant_length(kappa) / kappa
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
    let (e1, e2) = vmf::basis(mu);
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

/// The point at geodesic offset `d` (⊥ μ) from μ.
#[inline]
fn exp_map(mu: Vec3, d: Vec3) -> Vec3 {
    let l = d.length();
    if l < 1e-9 {
        return mu;
    }
    (mu * l.cos() + d * (l.sin() / l)).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::{sym3_outer, Bake, BakeOptions, ClusterMode};
    use crate::bsdf::response;
    use crate::texture::{generate, Pattern, PatternParams};

    fn rng(seed: u64) -> impl FnMut() -> f32 {
        let mut r = crate::rng::SplitMix64::new(seed);
        move || r.next_f32()
    }

    fn dir(u: &mut impl FnMut() -> f32) -> Vec3 {
        vmf::sample(Vec3::Z, 0.0, u(), u())
    }

    /// A footprint of one texel: every method but vmf-paper is exact, and
    /// vmf-paper's SG is exact in the limit up to κ_max's spread (1e-3).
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
        }
    }

    #[test]
    fn sg_longitudinal_is_exact_in_the_limit_and_tends_to_constant() {
        let (beta, alpha) = (6f32.to_radians(), (-3f32).to_radians());
        for th in [-0.3f32, -0.05, 0.0, 0.1, 0.4] {
            for grad in [1.0f32, 0.5, 0.1, 1e-4, 0.0] {
                let got = sg_longitudinal(beta, alpha, th, grad, 1e9);
                let want = gaussian(beta, th - alpha);
                assert!((got - want).abs() <= 1e-4 * want.max(1e-6), "θh={th} |g|={grad}: {got} vs {want}");
            }
        }
        // A wide vMF spreads the lobe: the peak value drops.
        assert!(sg_longitudinal(beta, alpha, alpha, 1.0, 50.0) < 0.9 * gaussian(beta, 0.0));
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
                    tt_nodes: false,
                },
            };
            let v = sp.eval(&s, wi, wo);
            assert!(v.is_finite() && v.min_element() >= 0.0, "sigma points: {v}");
        }
    }

    /// The axes solve the 2×2 eigenproblem of the tangent-plane covariance:
    /// orthonormal, ⊥ μ, and `u1ᵀ Σ u1 = λ1`, `u2ᵀ Σ u2 = λ2`, `u1ᵀ Σ u2 = 0`
    /// (f32 arithmetic on O(1) entries: 1e-5).
    #[test]
    fn principal_axes_diagonalise_the_tangent_plane_covariance() {
        let mut u = rng(11);
        for _ in 0..1000 {
            let mu = dir(&mut u);
            let (e1, e2) = vmf::basis(mu);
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
            let (e1, _) = vmf::basis(t);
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
