//! The per-texel far-field fiber BCSDF with R, TT and D lobes (MATH.md §2).
//!
//! Everything is `f32`, as on the GPU, and every function is pure. Angles in
//! [`Params`] are radians; the presets are written in degrees.

use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::f32::consts::PI;

mod presets;
pub use presets::Preset;

/// Floor on `cos²θd`. Marschner's `1/cos²θd` is singular only when `wi` and
/// `wo` point along opposite ends of the fiber, where `cos θi` already
/// vanishes; the floor keeps `S` finite there and changes nothing elsewhere
/// (`cos²θd < 1e-4` means `|θd| > 89.4°`).
pub const COS2_THETA_D_MIN: f32 = 1e-4;

/// `1/√(2π)`, the normal density's constant.
pub const INV_SQRT_2PI: f32 = 0.398_942_3;

/// Below this product `cos θi · cos θo`, one of the projections that define
/// φ has vanished, and φ is taken as 0 ([`Azimuth`]).
pub const AZIMUTH_DEN_MIN: f32 = 1e-6;

/// RGB albedo.
pub type Rgb = Vec3;

/// Material parameters of the three-lobe BCSDF. Angles in radians.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// Longitudinal width of R, β_R.
    pub beta_r: f32,
    /// Longitudinal shift (tilt) of R, α_R.
    pub alpha_r: f32,
    /// Longitudinal width of TT, β_TT.
    pub beta_tt: f32,
    /// Longitudinal shift of TT, α_TT.
    pub alpha_tt: f32,
    /// Azimuthal width of TT, γ_TT.
    pub gamma_tt: f32,
    /// Albedo of R.
    pub a_r: Rgb,
    /// Albedo of TT.
    pub a_tt: Rgb,
    /// Albedo of D.
    pub a_d: Rgb,
}

impl Default for Params {
    /// The demo material of EVALUATION.md.
    fn default() -> Self {
        Params {
            beta_r: 6f32.to_radians(),
            alpha_r: (-3f32).to_radians(),
            beta_tt: 10f32.to_radians(),
            alpha_tt: 0.0,
            gamma_tt: 25f32.to_radians(),
            a_r: Vec3::splat(0.3),
            a_tt: Vec3::splat(0.7),
            a_d: Vec3::splat(0.05),
        }
    }
}

/// The lobe widths (β_R, β_TT, γ_TT) a material given by a user (a scene
/// file, the Python package) may take, in degrees.
pub const WIDTH_RANGE_DEG: std::ops::RangeInclusive<f32> = 0.5..=90.0;

/// The largest tilt |α_R|, |α_TT| a material given by a user may take, in
/// degrees.
pub const TILT_MAX_DEG: f32 = 30.0;

/// A lobe width given in degrees by the user, as radians, or why not:
/// `"{name} = {v} must be within 0.5..=90 degrees"` ([`WIDTH_RANGE_DEG`]).
/// The scene files and the Python package check their materials with it.
pub fn width_from_deg(name: &str, v: f32) -> Result<f32, String> {
    if v.is_finite() && WIDTH_RANGE_DEG.contains(&v) {
        Ok(v.to_radians())
    } else {
        Err(format!("{name} = {v} must be within 0.5..=90 degrees"))
    }
}

/// A tilt given in degrees by the user, as radians, or why not:
/// `"{name} = {v} must be within -30..=30 degrees"` ([`TILT_MAX_DEG`]).
pub fn tilt_from_deg(name: &str, v: f32) -> Result<f32, String> {
    if v.is_finite() && v.abs() <= TILT_MAX_DEG {
        Ok(v.to_radians())
    } else {
        Err(format!("{name} = {v} must be within -30..=30 degrees"))
    }
}

/// An albedo given by the user, or why not: `"{name} = {c} must be finite
/// and non-negative"`.
pub fn check_albedo(name: &str, c: Rgb) -> Result<Rgb, String> {
    if c.is_finite() && c.min_element() >= 0.0 {
        Ok(c)
    } else {
        Err(format!("{name} = {c} must be finite and non-negative"))
    }
}

impl Params {
    /// A one-line description in degrees, for reports.
    pub fn describe(&self) -> String {
        let rgb = |v: Rgb| {
            if v.x == v.y && v.y == v.z {
                format!("{:.3}", v.x)
            } else {
                format!("({:.3}, {:.3}, {:.3})", v.x, v.y, v.z)
            }
        };
        format!(
            "β_R {:.1}°, α_R {:.1}°, β_TT {:.1}°, α_TT {:.1}°, γ_TT {:.1}°, A_R {}, A_TT {}, A_D {}",
            self.beta_r.to_degrees(),
            self.alpha_r.to_degrees(),
            self.beta_tt.to_degrees(),
            self.alpha_tt.to_degrees(),
            self.gamma_tt.to_degrees(),
            rgb(self.a_r),
            rgb(self.a_tt),
            rgb(self.a_d)
        )
    }
}

/// The fiber-frame angles of one `(t, wi, wo)` triple (MATH.md §2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Angles {
    /// `sin θi = wi·t`.
    pub sin_theta_i: f32,
    /// `cos θi`, the length of `wi`'s projection onto the plane ⊥ t.
    pub cos_theta_i: f32,
    /// `θh = (θi + θo)/2`.
    pub theta_h: f32,
    /// `cos²θd`, floored at [`COS2_THETA_D_MIN`].
    pub cos2_theta_d: f32,
    /// Relative azimuth `φ ∈ [0, π]`.
    pub phi: f32,
    /// `cos(φ/2) = |P_t ∇_t θh|`: the rate at which θh moves with `t`.
    pub cos_half_phi: f32,
}

impl Angles {
    /// `t`, `wi` and `wo` must be unit vectors.
    pub fn new(t: Vec3, wi: Vec3, wo: Vec3) -> Angles {
        let (si, ui) = project(wi, t);
        let (so, uo) = project(wo, t);
        let ci = ui.length().min(1.0);
        let co = uo.length().min(1.0);
        // θi + θo and θo − θi from one atan2 and one sqrt, without two asin.
        let theta_h = 0.5 * (si * co + ci * so).atan2(ci * co - si * so);
        let cos2_theta_d = cos2_half_difference(si, so, ci, co);
        let az = Azimuth::new(ui, uo, ci, co);
        Angles {
            sin_theta_i: si,
            cos_theta_i: ci,
            theta_h,
            cos2_theta_d,
            phi: az.sin.atan2(az.cos),
            cos_half_phi: az.cos_half,
        }
    }
}

/// `(w·t, w − (w·t) t)`: the sine of `w`'s angle to the normal plane of
/// unit `t`, and `w`'s projection onto that plane, whose length is the
/// cosine (MATH.md §2.1). The projection is formed from the chord
/// `δ = w ∓ t` (toward the nearer of ±t) as `δ − (t·δ) t`: `δ` is exact
/// when `w` is close to ±t, so the projection keeps its relative precision
/// where `√(1 − sin²θ)` or `|w × t|` would keep only its absolute one.
#[inline]
pub fn project(w: Vec3, t: Vec3) -> (f32, Vec3) {
    let s = w.dot(t).clamp(-1.0, 1.0);
    let d = if s >= 0.0 { w - t } else { w + t };
    (s, d - t * t.dot(d))
}

/// `cos²θd = ½ (1 + cos(θo − θi))`, floored at [`COS2_THETA_D_MIN`],
/// without cancellation: where `cos(θo − θi) < 0` it is formed as
/// `½ sin²(θo − θi) / (1 − cos(θo − θi))`, whose terms do not cancel when
/// `wi` and `wo` point along opposite ends of the fiber (MATH.md §2.1).
#[inline]
pub fn cos2_half_difference(si: f32, so: f32, ci: f32, co: f32) -> f32 {
    let cos_diff = co * ci + so * si;
    let v = if cos_diff >= 0.0 {
        0.5 * (1.0 + cos_diff)
    } else {
        let sin_diff = so * ci - co * si;
        0.5 * sin_diff * sin_diff / (1.0 - cos_diff)
    };
    v.max(COS2_THETA_D_MIN)
}

/// The azimuth φ between `wi` and `wo` about the fiber, from their
/// projections `ui`, `uo` onto the plane ⊥ t ([`project`]; lengths `ci`,
/// `co`): its
/// cosine and sine from their dot and cross products, and `cos(φ/2)` as
/// half the length of the sum of their directions, none of which cancels
/// near φ = 0 or π (MATH.md §2.1). φ = 0 when either projection vanishes
/// (`ci·co ≤` [`AZIMUTH_DEN_MIN`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Azimuth {
    /// `cos φ`.
    pub cos: f32,
    /// `sin φ ≥ 0`.
    pub sin: f32,
    /// `cos(φ/2) = |P_t ∇_t θh|`.
    pub cos_half: f32,
}

impl Azimuth {
    /// See the type.
    #[inline]
    pub fn new(ui: Vec3, uo: Vec3, ci: f32, co: f32) -> Azimuth {
        let den = ci * co;
        if den > AZIMUTH_DEN_MIN {
            let inv = 1.0 / den;
            Azimuth {
                cos: (ui.dot(uo) * inv).clamp(-1.0, 1.0),
                sin: (ui.cross(uo).length() * inv).min(1.0),
                cos_half: (0.5 * (ui / ci + uo / co).length()).min(1.0),
            }
        } else {
            Azimuth { cos: 1.0, sin: 0.0, cos_half: 1.0 }
        }
    }
}

/// Normalised Gaussian `g(β; x)`.
#[inline]
pub fn gaussian(beta: f32, x: f32) -> f32 {
    INV_SQRT_2PI / beta * (-0.5 * x * x / (beta * beta)).exp()
}

/// Gaussian wrapped onto the circle, summed over the three nearest images.
/// For `x ∈ [−π, π]` and `γ ≤ 60°` the next images are below `e^{−40}` of the peak.
#[inline]
pub fn wrapped_gaussian(gamma: f32, x: f32) -> f32 {
    gaussian(gamma, x) + gaussian(gamma, x - 2.0 * PI) + gaussian(gamma, x + 2.0 * PI)
}

/// Azimuthal term of R: `N_R(φ) = ¼ cos(φ/2)`.
#[inline]
pub fn n_r(cos_half_phi: f32) -> f32 {
    0.25 * cos_half_phi
}

/// Azimuthal term of TT: `N_TT(φ) = g_wrapped(γ_TT; π − φ)`.
#[inline]
pub fn n_tt(gamma_tt: f32, phi: f32) -> f32 {
    wrapped_gaussian(gamma_tt, PI - phi)
}

/// R lobe `S_R` (without the texel's `cos θi`).
pub fn eval_r(p: &Params, a: &Angles) -> Rgb {
    p.a_r * (0.5 * gaussian(p.beta_r, a.theta_h - p.alpha_r) * n_r(a.cos_half_phi) / a.cos2_theta_d)
}

/// TT lobe `S_TT`.
pub fn eval_tt(p: &Params, a: &Angles) -> Rgb {
    p.a_tt * (0.5 * gaussian(p.beta_tt, a.theta_h - p.alpha_tt) * n_tt(p.gamma_tt, a.phi) / a.cos2_theta_d)
}

/// D lobe `S_D = A_D / π²`.
pub fn eval_d(p: &Params) -> Rgb {
    p.a_d / (PI * PI)
}

/// The BCSDF `S(t; wi, wo) = S_R + S_TT + S_D`.
pub fn eval(p: &Params, t: Vec3, wi: Vec3, wo: Vec3) -> Rgb {
    let a = Angles::new(t, wi, wo);
    eval_r(p, &a) + eval_tt(p, &a) + eval_d(p)
}

/// Texel response `ρ = c · S · cos θi` under unit irradiance (MATH.md §2).
pub fn response(p: &Params, t: Vec3, c: f32, wi: Vec3, wo: Vec3) -> Rgb {
    let a = Angles::new(t, wi, wo);
    (eval_r(p, &a) + eval_tt(p, &a) + eval_d(p)) * (c * a.cos_theta_i)
}

/// The texel response of yarn of linear colour `rgb` (MATH.md §2.6):
/// `c · (S_R + rgb ⊙ (S_TT + S_D)) · cos θi`. R is reflected at the fibre's
/// surface and stays white; TT and D cross the fibre and take its colour.
/// `rgb = 1` is [`response`].
pub fn response_coloured(p: &Params, t: Vec3, c: f32, rgb: Rgb, wi: Vec3, wo: Vec3) -> Rgb {
    let a = Angles::new(t, wi, wo);
    (eval_r(p, &a) + (eval_tt(p, &a) + eval_d(p)) * rgb) * (c * a.cos_theta_i)
}

/// Direction from (θ from the normal, φ azimuth), degrees, in a frame with
/// `z` the normal (EVALUATION.md's convention).
pub fn dir_from_deg(theta: f32, phi: f32) -> Vec3 {
    let (st, ct) = theta.to_radians().sin_cos();
    let (sp, cp) = phi.to_radians().sin_cos();
    Vec3::new(st * cp, st * sp, ct)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The user-facing material checks: the edges of each range pass (as
    /// radians), anything outside or not finite is refused naming the field
    /// and the range.
    #[test]
    fn material_checks_name_the_field_and_the_range() {
        assert_eq!(width_from_deg("beta_r", 0.5), Ok(0.5f32.to_radians()));
        assert_eq!(width_from_deg("beta_r", 90.0), Ok(90f32.to_radians()));
        for v in [0.49, 90.5, f32::NAN, -1.0] {
            assert_eq!(width_from_deg("beta_r", v), Err(format!("beta_r = {v} must be within 0.5..=90 degrees")));
        }
        assert_eq!(tilt_from_deg("alpha_tt", -30.0), Ok((-30f32).to_radians()));
        for v in [30.5, -31.0, f32::INFINITY] {
            assert_eq!(tilt_from_deg("alpha_tt", v), Err(format!("alpha_tt = {v} must be within -30..=30 degrees")));
        }
        assert_eq!(check_albedo("a_d", Vec3::ZERO), Ok(Vec3::ZERO));
        let bad = Vec3::new(0.1, -0.1, 0.0);
        assert_eq!(check_albedo("a_d", bad), Err(format!("a_d = {bad} must be finite and non-negative")));
    }

    use crate::rng::SplitMix64 as Rng;

    fn finite_nonneg(v: Rgb) -> bool {
        v.is_finite() && v.min_element() >= 0.0
    }

    #[test]
    fn reciprocity() {
        let p = Params::default();
        let mut rng = Rng::new(1);
        for _ in 0..10_000 {
            let (t, wi, wo) = (rng.unit_vector(), rng.unit_vector(), rng.unit_vector());
            let a = eval(&p, t, wi, wo);
            let b = eval(&p, t, wo, wi);
            // θh, cos²θd and φ are symmetric in (wi, wo); only rounding differs.
            assert!((a - b).abs().max_element() <= 1e-4 * a.max_element().max(1e-3), "{a} vs {b}");
        }
    }

    #[test]
    fn finite_and_nonnegative_on_random_and_degenerate_inputs() {
        let mut rng = Rng::new(2);
        for preset in Preset::ALL {
            let p = preset.params();
            for _ in 0..2000 {
                let (t, wi, wo) = (rng.unit_vector(), rng.unit_vector(), rng.unit_vector());
                let grazing = (wi - t * wi.dot(t)).normalize_or(Vec3::X);
                let cases = [
                    (t, wi, wo),
                    (t, t, wo),
                    (t, -t, wo),
                    (t, wi, t),
                    (t, t, -t),
                    (t, -t, t),
                    (t, t, t),
                    (t, wi, wi),
                    (t, wi, -wi),
                    (t, grazing, wo),
                    (t, grazing, -grazing),
                    (t, Vec3::Z, -Vec3::Z),
                ];
                for (t, wi, wo) in cases {
                    let s = eval(&p, t, wi, wo);
                    assert!(finite_nonneg(s), "{preset:?} t={t} wi={wi} wo={wo}: {s}");
                    assert!(finite_nonneg(response(&p, t, 1.0, wi, wo)));
                }
            }
        }
    }

    #[test]
    fn sign_symmetry_without_tilts() {
        let p = Params { alpha_r: 0.0, alpha_tt: 0.0, ..Params::default() };
        let mut rng = Rng::new(3);
        for _ in 0..10_000 {
            let (t, wi, wo) = (rng.unit_vector(), rng.unit_vector(), rng.unit_vector());
            let a = eval(&p, t, wi, wo);
            let b = eval(&p, -t, wi, wo);
            assert!((a - b).abs().max_element() <= 1e-4 * a.max_element().max(1e-3));
        }
        // With a tilt, t and −t differ (MATH.md §1).
        let p = Params::default();
        let (t, wi, wo) = (Vec3::X, dir_from_deg(60.0, 0.0), dir_from_deg(30.0, 180.0));
        assert!((eval(&p, t, wi, wo) - eval(&p, -t, wi, wo)).abs().max_element() > 1e-3);
    }

    /// `∫ S cos θo dωo` with `dω = cos θ dθ dφ`, by the midpoint rule on a
    /// 1024 × 1024 (θo, φo) grid in the fiber frame.
    fn furnace(p: &Params, theta_i: f32) -> f32 {
        let t = Vec3::X;
        let wi = Vec3::new(theta_i.sin(), theta_i.cos(), 0.0);
        let n = 1024;
        let mut sum = 0.0f64;
        for a in 0..n {
            let th = -PI / 2.0 + PI * (a as f32 + 0.5) / n as f32;
            for b in 0..n {
                let ph = 2.0 * PI * (b as f32 + 0.5) / n as f32;
                let wo = Vec3::new(th.sin(), th.cos() * ph.cos(), th.cos() * ph.sin());
                let s = eval(p, t, wi, wo).x;
                sum += (s * th.cos() * th.cos()) as f64;
            }
        }
        (sum * (PI as f64 / n as f64) * (2.0 * PI as f64 / n as f64)) as f32
    }

    /// White furnace per lobe (MATH.md §2). D is exact up to quadrature
    /// (±0.2%). R and TT equal 1 only for narrow lobes: the `cos²θo/cos²θd`
    /// ratio departs from 1 in second order of the lobe width, and the lobe
    /// is cut off at `θo = ±90°`. For `β ≤ 15°` and `θi ≤ 40°` that makes
    /// ≈ 6% at most, so the bound is 8%; and each lobe must also never
    /// exceed 1 by more than quadrature error where the light is not grazing.
    /// The longitudinal half of the furnace alone, as a 1-D integral over θo
    /// (the azimuthal terms each integrate to 1 over the circle).
    fn longitudinal_furnace(beta: f32, alpha: f32, theta_i: f32) -> f32 {
        let n = 200_000;
        let mut sum = 0.0f64;
        for k in 0..n {
            let to = -PI / 2.0 + PI * (k as f32 + 0.5) / n as f32;
            let cd = (0.5 * (to - theta_i)).cos();
            let m = 0.5 * gaussian(beta, 0.5 * (to + theta_i) - alpha);
            sum += (m * to.cos().powi(2) / (cd * cd).max(COS2_THETA_D_MIN)) as f64;
        }
        (sum * PI as f64 / n as f64) as f32
    }

    /// White furnace per lobe (MATH.md §2).
    ///
    /// - D integrates to `A_D` exactly; the 1024² midpoint rule is good to 2e-3.
    /// - R and TT: the sphere integral must equal the 1-D longitudinal
    ///   integral (so `N_R` and `N_TT` are normalised and the lobes are
    ///   assembled right) to the same 2e-3 quadrature bound.
    /// - The model itself is only *near* 1: `cos²θo/cos²θd` departs from 1 by
    ///   about `3β²` (0.967 at β = 6°, 0.91 at 10°, 0.61 at 27°) and a tilt
    ///   shifts the lobe by `2α` in θo, costing `~4α·tan θi` more. So the
    ///   "≈ 1" claim is checked only where it is meant to hold: α = 0,
    ///   β ≤ 6°, θi ≤ 40°, within 4.5% (`3β²` plus the θi dependence).
    #[test]
    fn white_furnace_per_lobe() {
        let zero = Vec3::ZERO;
        let d = Params { a_r: zero, a_tt: zero, a_d: Vec3::ONE, ..Params::default() };
        for th in [0.0f32, 30.0, 60.0] {
            let e = furnace(&d, th.to_radians());
            assert!((e - 1.0).abs() < 2e-3, "D furnace at θi={th}: {e}");
        }
        for alpha in [0.0f32, -3.0] {
            for beta in [1.0f32, 2.0, 6.0, 10.0, 15.0, 27.0] {
                for th in [0.0f32, 20.0, 40.0, 60.0] {
                    let (b, a) = (beta.to_radians(), alpha.to_radians());
                    let r =
                        Params { a_r: Vec3::ONE, a_tt: zero, a_d: zero, beta_r: b, alpha_r: a, ..Params::default() };
                    let tt =
                        Params { a_r: zero, a_tt: Vec3::ONE, a_d: zero, beta_tt: b, alpha_tt: a, ..Params::default() };
                    let want = longitudinal_furnace(b, a, th.to_radians());
                    for (name, p) in [("R", r), ("TT", tt)] {
                        let e = furnace(&p, th.to_radians());
                        assert!((e - want).abs() < 2e-3, "{name} α={alpha}° β={beta}° θi={th}°: {e} vs 1-D {want}");
                        if alpha == 0.0 && beta <= 6.0 && th <= 40.0 {
                            assert!((e - 1.0).abs() < 0.045, "{name} β={beta}° θi={th}°: {e}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn presets_conserve_energy_and_parse() {
        for p in Preset::ALL {
            let q = p.params();
            assert!((q.a_r + q.a_tt + q.a_d).max_element() <= 1.05 + 1e-6, "{p:?}");
            assert_eq!(p.name().parse::<Preset>().unwrap(), p);
        }
        assert!("velvet".parse::<Preset>().unwrap_err().contains("velvet"));
    }

    #[test]
    fn angles_match_definitions() {
        let mut rng = Rng::new(4);
        for _ in 0..1000 {
            let (t, wi, wo) = (rng.unit_vector(), rng.unit_vector(), rng.unit_vector());
            let a = Angles::new(t, wi, wo);
            let (ti, to) = (wi.dot(t).asin(), wo.dot(t).asin());
            assert!((a.theta_h - 0.5 * (ti + to)).abs() < 1e-4);
            let cd = (0.5 * (to - ti)).cos();
            assert!((a.cos2_theta_d - (cd * cd).max(COS2_THETA_D_MIN)).abs() < 1e-4);
            let pi = (wi - t * wi.dot(t)).normalize();
            let po = (wo - t * wo.dot(t)).normalize();
            assert!((a.phi - pi.dot(po).clamp(-1.0, 1.0).acos()).abs() < 2e-3);
        }
    }
}
