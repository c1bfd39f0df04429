//! `vmf-paper`: the paper as published — fixed clusters, one vMF lobe each,
//! the spherical-Gaussian closed form for R and TT, slow factors at μ
//! (MATH.md §5.1).

use super::*;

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
        let mut sum = Rgb::ZERO;
        for (j, cl) in s.clusters.iter().enumerate() {
            let Some(g) = cluster_geom(cl, wi, wo) else { continue };
            let gl = g.a.cos_half_phi;
            let (sr, stt, ci) = slow_factors(p, &g.a);
            let mr = sg_longitudinal(p.beta_r, p.alpha_r, g.a.theta_h, gl, g.kappa);
            let mtt = sg_longitudinal(p.beta_tt, p.alpha_tt, g.a.theta_h, gl, g.kappa);
            sum += super::coloured_lobes(p, 0.5 * mr * sr, 0.5 * mtt * stt, ci, g.weight, s.cluster_tint(j));
        }
        sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
