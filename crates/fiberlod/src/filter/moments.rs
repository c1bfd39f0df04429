//! `moments`: LEAN / Zirr–Kaplanyan adapted to tangents, the longitudinal
//! widths widened by the second moments along ∇θh (MATH.md §6).

use super::*;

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
        shade_single(p, c, s.tint(), t, wi, wo, br, btt)
    }
}
