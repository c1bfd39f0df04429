//! `vmf`: the project's method (MATH.md §5.2–5.4) — adaptive clusters with
//! covariance, band-aware widening, R's slow factors at the tilted point,
//! TT and D at three nodes along each cluster's major axis — and its
//! ablation variants, among them R and TT at seven lobe-conditioned nodes
//! (MATH.md §5.6).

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
    /// Where the slow factors are evaluated inside a cluster (needs
    /// covariance and widening; takes precedence over `tilt` for the lobes
    /// it covers).
    pub nodes: Nodes,
    /// The tangent-plane variance (rad², per principal axis) that the nodes
    /// leave to the Gaussian's widening instead of spreading over: the
    /// rounding noise of the stored second moments. 0 for `f32` statistics
    /// (the CPU); [`NODE_VAR_FLOOR`] for `f16` textures.
    #[serde(default)]
    pub node_floor: f32,
}

/// See [`VmfOptions::nodes`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Nodes {
    /// Slow factors at μ, or at the tilted point (`tilt`).
    None,
    /// TT and D at three Gauss–Hermite nodes along the major axis
    /// ([`tt_d_at_nodes`]); R as `tilt` says. The default.
    TtAxis,
    /// R and TT each at seven nodes of the cluster conditioned on the lobe
    /// ([`conditioned_nodes`], MATH.md §5.6); D at μ. For every cluster it
    /// doubles vmf's frame on lavapipe (`vmf:hex7`, CPU only).
    Conditioned,
    /// [`Nodes::Conditioned`] for the clusters that reach where the azimuth
    /// swings ([`near_swing_at`]), [`Nodes::TtAxis`] for the rest
    /// (`vmf:near`; on the GPU `render.swing_nodes`). Not the default: on
    /// lavapipe its code costs vmf's frame about +65 % (docs/DESIGN.md).
    NearSwing,
    /// [`Nodes::Conditioned`] with the n × n tensor Gauss–Hermite rule
    /// ([`gauss_hermite`]) in place of the seven nodes, for every cluster
    /// (`vmf:gh<n>`, 2 ≤ n ≤ [`HERMITE_MAX`]): how far the lobe-conditioned
    /// model goes as its quadrature converges (docs/DESIGN.md, "How many
    /// nodes B3 needs"). A study, CPU only: n² slow-factor evaluations per
    /// lobe and cluster.
    Hermite(u8),
}

/// The largest n of [`Nodes::Hermite`].
pub const HERMITE_MAX: u8 = 40;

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
        VmfOptions {
            spread: Spread::Covariance,
            sigma_points: false,
            widen: true,
            tilt: Tilt::R,
            nodes: Nodes::TtAxis,
            node_floor: 0.0,
        }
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
        let default = VmfOptions { node_floor: self.options.node_floor, ..VmfOptions::default() };
        if self.options == default && !s.cluster_m2.is_empty() {
            return lanes::eval_covariance(&self.params, s, wi, wo, self.options.node_floor);
        }
        self.eval_scalar(s, wi, wo)
    }
}

impl Vmf {
    /// The readable one-cluster-at-a-time evaluation; every option goes
    /// through here, and the default one also has a vectorised twin.
    pub fn eval_scalar(&self, s: &Stats, wi: Vec3, wo: Vec3) -> Rgb {
        let p = &self.params;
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
                let floor = self.options.node_floor;
                match (s.cluster_m2.get(j), self.options.nodes) {
                    (Some(m2), nodes) if nodes != Nodes::None && self.options.widen => {
                        let axes = principal_axes(m2, g.weight, g.mu);
                        let co = (1.0 - g.mu.dot(wo).powi(2)).max(0.0).sqrt();
                        let rule = match nodes {
                            Nodes::Conditioned => Some(&HEX_RULE[..]),
                            Nodes::NearSwing if near_swing_at(ci, co, axes.1) => Some(&HEX_RULE[..]),
                            Nodes::Hermite(n) => Some(hermite_rule(n)),
                            _ => None,
                        };
                        if let Some(rule) = rule {
                            let (u1, l1, u2, l2) = axes;
                            let plane = ClusterPlane::from_axes(u1, l1, u2, l2, g.grad, floor);
                            let at = |d: Vec3| {
                                let (sr, stt, _) = slow_factors(p, &Angles::new(exp_map(g.mu, d), wi, wo));
                                (sr, stt)
                            };
                            let (r, tt) = conditioned_lobes_by(p, &plane, g.a.theta_h, rule, at);
                            [r, tt, ci]
                        } else {
                            let (tt, d) = tt_d_at_nodes(p, axes, &g, wi, wo, floor);
                            [r, tt, d]
                        }
                    }
                    _ => [r, 0.5 * gaussian(vtt.sqrt(), xtt) * stt, ci],
                }
            };
            sum += super::coloured_lobes(p, lobe[0], lobe[1], lobe[2], g.weight, s.cluster_tint(j));
        }
        sum
    }
}

/// A cluster's Gaussian in the plane ⊥ μ (MATH.md §5.6), split for the
/// nodes: principal axes `u1, u2`, the variances `a1, a2` the nodes spread
/// over (each axis's λ less the floor), `widen` = the floored rest along
/// ∇θh (added to every lobe's variance), and `g1, g2` = ∇θh's components.
#[derive(Clone, Copy, Debug)]
pub struct ClusterPlane {
    /// The major principal axis (⊥ μ).
    pub u1: Vec3,
    /// The minor principal axis (⊥ μ, u1).
    pub u2: Vec3,
    /// The variance along `u1` the nodes spread over (rad²).
    pub a1: f32,
    /// The variance along `u2` the nodes spread over (rad²).
    pub a2: f32,
    /// The floored variance along ∇θh, added to every lobe's variance.
    pub widen: f32,
    /// `∇θh · u1`.
    pub g1: f32,
    /// `∇θh · u2`.
    pub g2: f32,
}

impl ClusterPlane {
    /// From principal axes `(u1, λ1, u2, λ2)` and `∇θh` at μ.
    pub fn from_axes(u1: Vec3, l1: f32, u2: Vec3, l2: f32, grad: Vec3, floor: f32) -> ClusterPlane {
        let (g1, g2) = (grad.dot(u1), grad.dot(u2));
        let widen = l1.min(floor) * g1 * g1 + l2.min(floor) * g2 * g2;
        ClusterPlane { u1, u2, a1: (l1 - floor).max(0.0), a2: (l2 - floor).max(0.0), widen, g1, g2 }
    }
}

/// The degree-5 rule for the standard bivariate normal with seven nodes
/// (Stroud 1971, rule S2:5-1 scaled to unit variance): the origin, weight
/// 1/2, and a regular hexagon of radius 2 with a vertex on the first axis,
/// weight 1/12 each. Exact for every polynomial of degree ≤ 5.
pub const HEX_RULE: [(f32, f32, f32); 7] = [
    (0.0, 0.0, 0.5),
    (2.0, 0.0, 1.0 / 12.0),
    (1.0, 1.732_050_8, 1.0 / 12.0),
    (-1.0, 1.732_050_8, 1.0 / 12.0),
    (-2.0, 0.0, 1.0 / 12.0),
    (-1.0, -1.732_050_8, 1.0 / 12.0),
    (1.0, -1.732_050_8, 1.0 / 12.0),
];

/// One longitudinal lobe `g(β; θh − α)` of a cluster, conditioned on the
/// lobe (MATH.md §5.6): with θh linear in the offset δ and δ ~ N(0, Σ),
/// `g(β; x + ∇θh·δ) N(δ; 0, Σ) = g(√v; x) N(δ; m, Σ′)` with
/// `v = β² + gᵀΣg`, `m = −Σg x/v` (capped at [`TILT_MAX_SIGMA`] cluster
/// deviations, as the tilt is) and `Σ′ = Σ − Σg gᵀΣ / v`. Returns `v` and
/// the seven offsets (⊥ μ, at most π/2 long) of [`HEX_RULE`] over
/// `N(m, Σ′)`, a vertex on Σ′'s major axis; the lobe is then `g(√v; x)`
/// times the [`HEX_RULE`]-weighted mean of the slow factors there. Exact
/// when θh is linear and the slow factors are quintic in δ; what it cannot
/// do is follow a slow factor that turns within a node spacing (B3's φ
/// swing in a wide cluster) or a cluster that is not Gaussian.
pub fn conditioned_nodes(pl: &ClusterPlane, beta: f32, x: f32) -> (f32, [Vec3; 7]) {
    let (v, frame) = conditioned_frame(pl, beta, x);
    (v, HEX_RULE.map(|(c, s, _)| frame.offset(pl, c, s)))
}

/// The cluster conditioned on one lobe, `N(m, Σ′)` of [`conditioned_nodes`]
/// in Σ′'s principal frame: a rule's standard-normal node `(c, s)` is the
/// offset `m + c·σ1′ e1′ + s·σ2′ e2′` ([`ConditionedFrame::offset`]).
#[derive(Clone, Copy, Debug)]
struct ConditionedFrame {
    m: (f32, f32),
    e: (f32, f32),
    r: (f32, f32),
}

impl ConditionedFrame {
    /// The tangent-plane offset (⊥ μ, at most π/2 long) of the standard
    /// node `(c, s)`.
    fn offset(&self, pl: &ClusterPlane, c: f32, s: f32) -> Vec3 {
        let ((m1, m2), (ex, ey)) = (self.m, self.e);
        let (a, b) = (c * self.r.0, s * self.r.1);
        let d = pl.u1 * (m1 + a * ex - b * ey) + pl.u2 * (m2 + a * ey + b * ex);
        let l = d.length();
        if l > PI / 2.0 {
            d * (PI / 2.0 / l)
        } else {
            d
        }
    }
}

/// `v` and the conditioned cluster's frame: see [`conditioned_nodes`].
fn conditioned_frame(pl: &ClusterPlane, beta: f32, x: f32) -> (f32, ConditionedFrame) {
    let (s1, s2) = (pl.a1 * pl.g1, pl.a2 * pl.g2);
    let spread = s1 * pl.g1 + s2 * pl.g2;
    let v = beta * beta + pl.widen + spread;
    let mut k = x / v;
    let mahal = k.abs() * spread.sqrt();
    if mahal > TILT_MAX_SIGMA {
        k *= TILT_MAX_SIGMA / mahal;
    }
    let (m1, m2) = (-s1 * k, -s2 * k);
    // Σ′'s principal frame and deviations.
    let (p11, p12, p22) = ((pl.a1 - s1 * s1 / v).max(0.0), -s1 * s2 / v, (pl.a2 - s2 * s2 / v).max(0.0));
    let (e, q1, q2) = sym2_eigen(p11, p22, p12);
    (v, ConditionedFrame { m: (m1, m2), e, r: (q1.sqrt(), q2.sqrt()) })
}

/// R and TT of one cluster (without `A_R`, `A_TT`) by [`conditioned_nodes`]:
/// `at(δ)` gives `(S_R, S_TT)`, the slow factors at `exp_μ(δ)`.
pub fn conditioned_lobes(p: &Params, pl: &ClusterPlane, theta_h: f32, at: impl Fn(Vec3) -> (f32, f32)) -> (f32, f32) {
    conditioned_lobes_by(p, pl, theta_h, &HEX_RULE, at)
}

/// [`conditioned_lobes`] by any rule for the standard bivariate normal,
/// `(x, y, weight)` triples.
fn conditioned_lobes_by(
    p: &Params,
    pl: &ClusterPlane,
    theta_h: f32,
    rule: &[(f32, f32, f32)],
    at: impl Fn(Vec3) -> (f32, f32),
) -> (f32, f32) {
    let lobe = |beta: f32, alpha: f32, pick: fn((f32, f32)) -> f32| {
        let x = theta_h - alpha;
        let (v, frame) = conditioned_frame(pl, beta, x);
        let mean: f32 = rule.iter().map(|&(c, s, w)| w * pick(at(frame.offset(pl, c, s)))).sum();
        0.5 * gaussian(v.sqrt(), x) * mean
    };
    (lobe(p.beta_r, p.alpha_r, |f| f.0), lobe(p.beta_tt, p.alpha_tt, |f| f.1))
}

/// The n-point Gauss–Hermite rule for the standard normal: nodes `x_i` and
/// weights `w_i` with `Σ w_i f(x_i) = E[f(X)]`, `X ~ N(0, 1)`, exactly for
/// polynomials of degree ≤ 2n − 1. The nodes are the roots of the
/// probabilists' Hermite polynomial `He_n`, each bracketed by a sign change
/// on a grid finer than their spacing and polished by Newton's method, in
/// `f64`; `w_i = n! / (n He_{n−1}(x_i))²`.
pub fn gauss_hermite(n: usize) -> Vec<(f64, f64)> {
    // (He_n(x), He_{n−1}(x)) by the three-term recurrence.
    let he = |x: f64| {
        let (mut prev, mut cur) = (1.0f64, x);
        for k in 1..n {
            (prev, cur) = (cur, x * cur - k as f64 * prev);
        }
        if n == 0 {
            (1.0, 0.0)
        } else {
            (cur, prev)
        }
    };
    // Every root lies within ±√(4n + 2) and adjacent roots are at least
    // π / √(4n + 2) apart, so a grid of 8n cells per unit isolates each.
    let bound = (4.0 * n as f64 + 2.0).sqrt();
    let cells = (2.0 * bound * 8.0 * n as f64).ceil() as usize;
    let mut roots = Vec::with_capacity(n);
    let mut lo = -bound;
    for i in 1..=cells {
        let hi = -bound + 2.0 * bound * i as f64 / cells as f64;
        if he(lo).0 * he(hi).0 <= 0.0 && roots.len() < n {
            let mut x = 0.5 * (lo + hi);
            for _ in 0..60 {
                let (f, fm1) = he(x);
                // He_n' = n He_{n−1}.
                let step = f / (n as f64 * fm1);
                x = (x - step).clamp(lo, hi);
                if step.abs() < 1e-15 {
                    break;
                }
            }
            if roots.last().is_none_or(|&r: &f64| (x - r).abs() > 1e-9) {
                roots.push(x);
            }
        }
        lo = hi;
    }
    let factorial: f64 = (1..=n).map(|k| k as f64).product();
    roots
        .into_iter()
        .map(|x| {
            let d = n as f64 * he(x).1;
            (x, factorial / (d * d))
        })
        .collect()
}

/// The n × n tensor rule of [`gauss_hermite`] for the standard bivariate
/// normal, `(x, y, weight)`, built once per n.
fn hermite_rule(n: u8) -> &'static [(f32, f32, f32)] {
    static RULES: std::sync::OnceLock<Vec<Vec<(f32, f32, f32)>>> = std::sync::OnceLock::new();
    let rules = RULES.get_or_init(|| {
        (0..=HERMITE_MAX as usize)
            .map(|n| {
                let g = gauss_hermite(n);
                g.iter()
                    .flat_map(|&(x, wx)| g.iter().map(move |&(y, wy)| (x as f32, y as f32, (wx * wy) as f32)))
                    .collect()
            })
            .collect()
    });
    &rules[n.min(HERMITE_MAX) as usize]
}

/// Whether a cluster reaches where the fibre azimuth swings (MATH.md
/// §5.6): `±wi` or `±wo` within [`SWING_SIGMAS`] of its major standard
/// deviation `√λ1`; the angle from μ to `±wi` is about `cos θi(μ)` there.
pub fn near_swing_at(ci: f32, co: f32, l1: f32) -> bool {
    ci.min(co) < SWING_SIGMAS * l1.sqrt()
}

/// See [`near_swing_at`]. At 3 the knit's B3 gets all of the seven nodes'
/// gain (`fiberlod ablate`, `vmf+swing-nodes` against `vmf+seven-nodes`);
/// at 2 it keeps 95 % of it.
pub const SWING_SIGMAS: f32 = 3.0;

/// [`principal_axes`]' result: `(u1, λ1, u2, λ2)`.
type Axes = (Vec3, f32, Vec3, f32);

/// The principal axes of a cluster's tangent-plane covariance `M₂/W`
/// (valid ⊥ μ): `(u1, λ1, u2, λ2)` with `λ1 ≥ λ2 ≥ 0`, `u1 ⊥ u2 ⊥ μ`. The
/// eigenvector comes from the better-conditioned row of `A − λ1 I`, so no
/// angle is needed (the lanes and the WGSL twin do the same).
pub fn principal_axes(m2: &[f32; 6], w: f32, mu: Vec3) -> (Vec3, f32, Vec3, f32) {
    let (e1, e2) = crate::vmf::basis(mu);
    let ((x, y), l1, l2) = sym2_eigen(sym3_quad(m2, e1) / w, sym3_quad(m2, e2) / w, sym3_mul(m2, e2).dot(e1) / w);
    (e1 * x + e2 * y, l1, e2 * x - e1 * y, l2)
}

/// The eigen-decomposition of the symmetric 2×2 matrix `[[a, c], [c, b]]`:
/// the unit eigenvector `(x, y)` of the larger eigenvalue, from the
/// better-conditioned row of `A − λ1 I` (no angle, so the scalar path and
/// the WGSL twin agree), and `λ1 ≥ λ2`, each floored at 0.
fn sym2_eigen(a: f32, b: f32, c: f32) -> ((f32, f32), f32, f32) {
    let (mid, half) = (0.5 * (a + b), 0.5 * (a - b));
    let disc = (half * half + c * c).sqrt();
    let (x, y) = if half >= 0.0 { (half + disc, c) } else { (c, disc - half) };
    let n = (x * x + y * y).sqrt();
    let e = if n > 1e-30 { (x / n, y / n) } else { (1.0, 0.0) };
    (e, (mid + disc).max(0.0), (mid - disc).max(0.0))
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
fn tt_d_at_nodes(p: &Params, axes: Axes, g: &ClusterGeom, wi: Vec3, wo: Vec3, floor: f32) -> (f32, f32) {
    let (u1, l1, u2, l2) = axes;
    let vtt = p.beta_tt * p.beta_tt + l2 * g.grad.dot(u2).powi(2);
    let step = u1 * (3.0 * (l1 - floor).max(0.0)).sqrt().min(PI / 2.0);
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

    /// [`HEX_RULE`] is Stroud's degree-5 rule for the standard bivariate
    /// normal: weights sum to 1 and every monomial `xᵃ yᵇ` with `a + b ≤ 5`
    /// has its exact mean (`(a−1)!! (b−1)!!` for even a, b; 0 otherwise), to
    /// f32 rounding of the nodes (1e-5).
    #[test]
    fn hex_rule_is_exact_to_degree_five() {
        let double_factorial = |n: i32| (1..=n).rev().step_by(2).product::<i32>() as f32;
        for a in 0..=5 {
            for b in 0..=(5 - a) {
                let got: f32 = HEX_RULE.iter().map(|&(x, y, w)| w * x.powi(a) * y.powi(b)).sum();
                let want =
                    if a % 2 == 0 && b % 2 == 0 { double_factorial(a - 1) * double_factorial(b - 1) } else { 0.0 };
                assert!((got - want).abs() < 1e-5, "x^{a} y^{b}: {got} vs {want}");
            }
        }
    }

    /// [`gauss_hermite`] is the Gauss–Hermite rule: n distinct nodes,
    /// weights summing to 1, and every moment `E[Xᵏ]` of the standard normal
    /// (`(k−1)!!` for even k, 0 for odd) exact for k ≤ 2n − 1, to 1e-9 of
    /// `Σ wᵢ |xᵢ|ᵏ` (f64 rounding of a sum whose terms grow to 1e60 at
    /// n = 40); and the degree-2n moment misses by exactly n!, as a rule
    /// whose nodes are He_n's roots must.
    #[test]
    fn gauss_hermite_is_exact_to_degree_2n_minus_1() {
        let moment = |k: usize| if k % 2 == 1 { 0.0 } else { (1..k).step_by(2).map(|j| j as f64).product() };
        for n in 1..=HERMITE_MAX as usize {
            let rule = gauss_hermite(n);
            assert_eq!(rule.len(), n, "n = {n}");
            for k in 0..=2 * n {
                let got: f64 = rule.iter().map(|&(x, w)| w * x.powi(k as i32)).sum();
                // The scale of the sum's rounding: Σ w |x|ᵏ (the even moment itself).
                let scale: f64 = rule.iter().map(|&(x, w)| w * x.abs().powi(k as i32)).sum();
                let want = moment(k);
                let err = (got - want).abs();
                if k < 2 * n {
                    assert!(err <= 1e-9 * scale.max(1.0), "n = {n}, E[X^{k}]: {got} vs {want}");
                } else {
                    // x²ⁿ = He_n² + lower terms, He_n vanishes at the nodes and E[He_n²] = n!.
                    let defect: f64 = (1..=n).map(|j| j as f64).product();
                    assert!((want - got - defect).abs() <= 1e-9 * scale, "n = {n}: E[X^{k}] − rule {}", want - got);
                }
            }
        }
    }

    /// The conditioned nodes are the exact product of a lobe and a cluster
    /// when θh is linear in the offset: over a dense 64 × 64 grid of the
    /// tangent plane (out to ±6σ per axis), `g(β; x + g·δ)·N(δ; 0, Σ)` has the
    /// mean `m` and covariance `Σ′` of [`conditioned_nodes`] (the nodes'
    /// rule-weighted mean and spread; the rule is exact to degree 2), to 1e-3
    /// of σ1 and σ1² (the grid is spectrally accurate; this is f32 room), for
    /// random covariances, gradients and lobes that the tilt cap does not
    /// reach.
    #[test]
    fn conditioned_nodes_are_the_lobe_times_the_cluster() {
        let mut u = rng(5);
        let mut checked = 0;
        for _ in 0..300 {
            let (s1, s2) = (0.01 + 0.1 * u(), 0.01 + 0.05 * u());
            let (g1, g2) = (u() - 0.5, u() - 0.5);
            let beta = 0.02 + 0.2 * u();
            let x = (u() - 0.5) * 0.2;
            let pl = ClusterPlane { u1: Vec3::X, u2: Vec3::Y, a1: s1 * s1, a2: s2 * s2, widen: 0.0, g1, g2 };
            let spread = pl.a1 * g1 * g1 + pl.a2 * g2 * g2;
            let v = beta * beta + spread;
            if (x / v).abs() * spread.sqrt() > TILT_MAX_SIGMA {
                continue;
            }
            let (vn, nodes) = conditioned_nodes(&pl, beta, x);
            assert!((vn - v).abs() < 1e-6 * v);
            // Dense product on the grid, in f64.
            let n = 64;
            let (mut tot, mut m, mut c) = (0.0f64, [0.0f64; 2], [0.0f64; 3]);
            for i in 0..n {
                for j in 0..n {
                    let d1 = (i as f64 + 0.5) / n as f64 * 12.0 - 6.0;
                    let d2 = (j as f64 + 0.5) / n as f64 * 12.0 - 6.0;
                    let (a, b) = (d1 * s1 as f64, d2 * s2 as f64);
                    let lobe =
                        (-(x as f64 + g1 as f64 * a + g2 as f64 * b).powi(2) / (2.0 * (beta as f64).powi(2))).exp();
                    let w = lobe * (-(d1 * d1 + d2 * d2) / 2.0).exp();
                    tot += w;
                    m = [m[0] + w * a, m[1] + w * b];
                    c = [c[0] + w * a * a, c[1] + w * a * b, c[2] + w * b * b];
                }
            }
            let (m0, m1) = (m[0] / tot, m[1] / tot);
            let cov = [c[0] / tot - m0 * m0, c[1] / tot - m0 * m1, c[2] / tot - m1 * m1];
            // The nodes' weighted mean and covariance (degree 2 is exact).
            let (mut nm, mut nc) = ([0.0f64; 2], [0.0f64; 3]);
            for (d, (_, _, w)) in nodes.iter().zip(HEX_RULE) {
                let (a, b, w) = (d.x as f64, d.y as f64, w as f64);
                nm = [nm[0] + w * a, nm[1] + w * b];
                nc = [nc[0] + w * a * a, nc[1] + w * a * b, nc[2] + w * b * b];
            }
            let ncov = [nc[0] - nm[0] * nm[0], nc[1] - nm[0] * nm[1], nc[2] - nm[1] * nm[1]];
            let s1 = s1 as f64;
            for (p, q) in [(m0, nm[0]), (m1, nm[1])] {
                assert!((p - q).abs() < 1e-3 * s1, "mean {p} vs {q} (σ1 {s1})");
            }
            for (p, q) in cov.into_iter().zip(ncov) {
                assert!((p - q).abs() < 1e-3 * s1 * s1, "covariance {p} vs {q} (σ1 {s1})");
            }
            checked += 1;
        }
        assert!(checked > 100, "only {checked} cases inside the cap");
    }

    /// At grazing back light on the knit (B3, where the fibre azimuth swings
    /// through 180° inside a cluster), against the exact reference at
    /// integer LoDs on a whole tile (`cargo run --release -p fiberlod
    /// --example moment_floor` prints vmf's beside the per-cluster Gaussian
    /// model's exact answer). Measured at LoD 1–3: vmf (three TT nodes)
    /// 4.4e-3, 9.7e-3, 5.5e-3; seven conditioned nodes for every cluster
    /// (`vmf:hex7`) 2.7e-3, 5.5e-3, 2.3e-3; `vmf:near`, with the seven only
    /// near the swing, the same as `vmf:hex7` to 1 %. Each held to 1.25× its
    /// measured value (room for platform `libm`, not for a regression), and
    /// `vmf:near` within 5 % of `vmf:hex7`; at LoD 3, the lobe-conditioned
    /// model by 30 × 30 Gauss–Hermite nodes (`vmf:gh30`) likewise, and below
    /// a third of the seven nodes' error.
    #[test]
    fn grazing_back_light_on_the_knit() {
        use crate::ortho::{self, OrthoView};
        let map = generate(Pattern::Knit, &PatternParams::default_for(Pattern::Knit)).unwrap();
        let bake = Bake::new(&map, BakeOptions::default()).unwrap();
        let cfg = ortho::config("B3").unwrap();
        let p = Params::default();
        let filter = |name: &str| crate::filter::by_name(name, p).unwrap();
        let (three, near, seven) = (filter("vmf"), filter("vmf:near"), filter("vmf:hex7"));
        for (lod, three_at, seven_at) in [(1u32, 4.38e-3, 2.66e-3), (2, 9.71e-3, 5.45e-3), (3, 5.46e-3, 2.34e-3)] {
            let side = map.width() >> lod;
            let view = OrthoView { width: side, height: side, lod: lod as f32, offset: (0.0, 0.0) };
            let exact = crate::reference::render(&map, &p, &view, cfg.wi(), cfg.wo());
            let err = |f: &dyn Filter| {
                crate::metrics::rel_mse(&ortho::render(&bake, f, &view, cfg.wi(), cfg.wo()).unwrap(), &exact).unwrap()
            };
            let (a, b, c) = (err(three.as_ref()), err(seven.as_ref()), err(near.as_ref()));
            assert!(a < 1.25 * three_at, "LoD {lod}: vmf {a:.2e}, measured {three_at:.2e}");
            assert!(b < 1.25 * seven_at, "LoD {lod}: vmf:hex7 {b:.2e}, measured {seven_at:.2e}");
            assert!(c < 1.05 * b, "LoD {lod}: vmf:near {c:.2e} against vmf:hex7 {b:.2e}");
            if lod == 3 {
                // The same model by 30 × 30 nodes instead of 7 (`--example
                // node_convergence`: 6.90e-4), below the exact Gaussian
                // model's 7.21e-4 and a third of the seven nodes' error.
                let d = err(filter("vmf:gh30").as_ref());
                assert!(d < 1.25 * 6.90e-4 && d < b / 3.0, "LoD 3: vmf:gh30 {d:.2e} against vmf:hex7 {b:.2e}");
            }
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
