//! von Mises–Fisher lobes on S² (MATH.md §4–5).

use glam::{DVec3, Vec3};
use std::f64::consts::PI;

/// `r` is clamped to `[0, 1 − R_EPS]` before inversion, so `κ ≤ κ(1 − R_EPS) ≈ 1e5`.
/// A texel's own Dirac lobe (`r = 1`) becomes a vMF of angular spread
/// `1/√κ ≈ 0.18°`, far below any fiber lobe width we support (β ≥ 1°),
/// while `1 − r` stays resolvable in `f32` (its ulp near 1 is 6e-8).
pub const R_EPS: f32 = 1e-5;

/// vMF density `κ/(4π sinh κ) exp(κ μ·t)`, in the stable form
/// `κ/(2π(1−e^{−2κ})) exp(κ(μ·t − 1))`; the uniform density at `κ → 0`.
pub fn pdf(t: Vec3, mu: Vec3, kappa: f32) -> f32 {
    if kappa < 1e-4 {
        return (1.0 / (4.0 * PI)) as f32 * (1.0 + kappa * (mu.dot(t)));
    }
    kappa / (2.0 * std::f32::consts::PI * (-(-2.0 * kappa).exp_m1())) * (kappa * (mu.dot(t) - 1.0)).exp()
}

/// Mean resultant length `A(κ) = coth κ − 1/κ`.
pub fn mean_resultant_length(kappa: f32) -> f32 {
    let k = kappa as f64;
    if k < 1e-3 {
        // Series κ/3 − κ³/45: the closed form cancels catastrophically here.
        return (k / 3.0 - k * k * k / 45.0) as f32;
    }
    let coth = (1.0 + (-2.0 * k).exp()) / (-(-2.0 * k).exp_m1());
    (coth - 1.0 / k) as f32
}

/// Banerjee's inverse `κ ≈ (3r − r³)/(1 − r²)` with `r` clamped to
/// `[0, 1 − R_EPS]`; NaN maps to 0 (uniform) rather than propagating.
/// `1 − r²` is formed as `(1 − r)(1 + r)`: `1 − r` is exact in `f32` near 1.
pub fn kappa_from_r(r: f32) -> f32 {
    let r = if r.is_nan() { 0.0 } else { r.clamp(0.0, 1.0 - R_EPS) };
    (3.0 * r - r * r * r) / ((1.0 - r) * (1.0 + r))
}

/// `(μ, κ)` of the vMF whose mean vector is `r̄` (any length ≤ 1).
pub fn from_mean(rbar: Vec3) -> (Vec3, f32) {
    let len = rbar.length();
    if len <= 1e-12 || !len.is_finite() {
        return (Vec3::Z, 0.0);
    }
    (rbar / len, kappa_from_r(len))
}

/// An orthonormal pair perpendicular to unit `n` (Duff et al. 2017).
pub fn basis(n: Vec3) -> (Vec3, Vec3) {
    let s = 1f32.copysign(n.z);
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    (Vec3::new(1.0 + s * n.x * n.x * a, s * b, -s * n.x), Vec3::new(b, s + n.y * n.y * a, -n.y))
}

/// Maps `(u1, u2) ∈ [0,1)²` to a vMF sample by inverting the CDF of
/// `w = μ·t` (the 3-D case of Wood 1994, which needs no rejection).
pub fn sample(mu: Vec3, kappa: f32, u1: f32, u2: f32) -> Vec3 {
    let (mu, kappa, u1, u2) = (mu.as_dvec3(), kappa as f64, u1 as f64, u2 as f64);
    let w = if kappa < 1e-6 {
        1.0 - 2.0 * u1
    } else {
        // w = 1 + ln(u + (1−u) e^{−2κ}) / κ, written to stay exact as κ grows.
        (1.0 + (u1 + (1.0 - u1) * (-2.0 * kappa).exp()).ln() / kappa).clamp(-1.0, 1.0)
    };
    let (e1, e2) = basis(mu.as_vec3());
    let s = (1.0 - w * w).max(0.0).sqrt();
    let psi = 2.0 * PI * u2;
    let d: DVec3 = mu * w + (e1.as_dvec3() * psi.cos() + e2.as_dvec3() * psi.sin()) * s;
    d.normalize().as_vec3()
}

/// `ln(sinh x / x)` for `x ≥ 0`, stable at both ends.
fn ln_sinhc(x: f64) -> f64 {
    if x < 1e-3 {
        x * x / 6.0
    } else {
        x - (2.0 * x).ln() + (-(-2.0 * x).exp()).ln_1p()
    }
}

/// Exact `∫ vMF(t; μ, κ) exp(λ(v·t − 1)) dt` (vMF × spherical Gaussian):
/// `κ sinh|κμ + λv| / (sinh κ · |κμ + λv|) · e^{−λ}`.
/// μ and v are renormalised in `f64`: at `κ = 1e5` an `f32` length error of
/// 6e-8 would otherwise shift the exponent by 0.6%.
pub fn sg_integral(mu: Vec3, kappa: f32, v: Vec3, lambda: f32) -> f32 {
    let (k, l) = (kappa.max(0.0) as f64, lambda.max(0.0) as f64);
    let r = (mu.as_dvec3().normalize() * k + v.as_dvec3().normalize() * l).length();
    (ln_sinhc(r) - ln_sinhc(k) - l).exp() as f32
}

/// Exponentially scaled modified Bessel function `e^{−x} I₀(x)`, `x ≥ 0`
/// (Abramowitz & Stegun 9.8.1–9.8.2, relative error < 2e-7).
pub fn bessel_i0e(x: f64) -> f64 {
    if x < 3.75 {
        let y = (x / 3.75).powi(2);
        let i0 = 1.0
            + y * (3.5156229 + y * (3.0899424 + y * (1.2067492 + y * (0.2659732 + y * (0.0360768 + y * 0.0045813)))));
        i0 * (-x).exp()
    } else {
        let y = 3.75 / x;
        let p = 0.39894228
            + y * (0.01328592
                + y * (0.00225319
                    + y * (-0.00157565
                        + y * (0.00916281
                            + y * (-0.02057706 + y * (0.02635537 + y * (-0.01647633 + y * 0.00392377)))))));
        p / x.sqrt()
    }
}

/// Exact integral of a zonal kernel `K(u·t)` against `vMF(μ, κ)` (MATH.md §5):
/// `κ/(2 sinh κ) ∫₋₁¹ K(x) e^{κcx} I₀(κ√(1−c²)√(1−x²)) dx`, `c = u·μ`.
/// Composite Gauss–Legendre (4 points per panel), `panels` panels on each
/// side of `x = c`, graded cubically towards c where a concentrated lobe
/// puts its mass.
pub fn zonal_integral(k: impl Fn(f64) -> f64, u: Vec3, mu: Vec3, kappa: f32, panels: usize) -> f64 {
    // c and √(1−c²) in f64 from renormalised inputs: near c = 1 the sine
    // would otherwise carry f32 rounding (√(2·6e-8) ≈ 3e-4) times κ.
    let (u, mu) = (u.as_dvec3().normalize(), mu.as_dvec3().normalize());
    let c = u.dot(mu).clamp(-1.0, 1.0);
    let s = u.cross(mu).length().min(1.0);
    let kap = kappa as f64;
    // κ/(2 sinh κ) e^{κcx} I₀(z) = κ/(1−e^{−2κ}) e^{κ(cx−1) + z} I0e(z)
    let pre = if kap < 1e-8 { 0.5 } else { kap / (-(-2.0 * kap).exp_m1()) };
    let integrand = |x: f64| {
        let sx = (1.0 - x * x).max(0.0).sqrt();
        let z = kap * s * sx;
        if kap < 1e-8 {
            return 0.5 * k(x);
        }
        k(x) * pre * (kap * (c * x - 1.0) + z).exp() * bessel_i0e(z)
    };
    // Split at c and grade the panels of each side cubically towards c.
    const GX: [f64; 4] =
        [-0.861_136_311_594_052_6, -0.339_981_043_584_856_3, 0.339_981_043_584_856_3, 0.861_136_311_594_052_6];
    const GW: [f64; 4] =
        [0.347_854_845_137_453_9, 0.652_145_154_862_546_1, 0.652_145_154_862_546_1, 0.347_854_845_137_453_9];
    let mut total = 0.0;
    for (lo, hi) in [(-1.0, c), (c, 1.0)] {
        let len = hi - lo;
        if len <= 0.0 {
            continue;
        }
        let n = panels.max(1);
        for i in 0..n {
            let (f0, f1) = ((i as f64 / n as f64).powi(3), ((i + 1) as f64 / n as f64).powi(3));
            let (a, b) = if hi == c { (c - len * f1, c - len * f0) } else { (c + len * f0, c + len * f1) };
            let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
            for (gx, gw) in GX.iter().zip(GW) {
                total += gw * half * integrand(mid + half * gx);
            }
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rng_dirs(n: usize, seed: u64) -> Vec<Vec3> {
        let mut rng = crate::rng::SplitMix64::new(seed);
        (0..n).map(|_| rng.unit_vector()).collect()
    }

    /// Integral of f over S² by a 2048 × 4096 midpoint grid in (z, azimuth).
    fn sphere_quadrature(f: impl Fn(Vec3) -> f64) -> f64 {
        let (nz, na) = (2048, 4096);
        let mut s = 0.0;
        for i in 0..nz {
            let z = -1.0 + 2.0 * (i as f64 + 0.5) / nz as f64;
            let r = (1.0 - z * z).sqrt();
            for j in 0..na {
                let a = 2.0 * PI * (j as f64 + 0.5) / na as f64;
                s += f(DVec3::new(r * a.cos(), r * a.sin(), z).as_vec3());
            }
        }
        s * (2.0 / nz as f64) * (2.0 * PI / na as f64)
    }

    #[test]
    fn pdf_normalises_and_is_stable() {
        let mu = Vec3::new(0.3, -0.4, 0.5).normalize();
        // Midpoint quadrature error grows with κ; 2048 z-cells resolve κ ≤ 200 to 1e-4.
        for kappa in [0.0f32, 1e-3, 1.0, 10.0, 200.0] {
            let total = sphere_quadrature(|t| pdf(t, mu, kappa) as f64);
            assert!((total - 1.0).abs() < 1e-4, "κ={kappa}: {total}");
        }
        for kappa in [1e3f32, 1e5, 1e7] {
            let p = pdf(mu, mu, kappa);
            assert!(p.is_finite() && (p / (kappa / (2.0 * std::f32::consts::PI)) - 1.0).abs() < 1e-5);
            assert!(pdf(-mu, mu, kappa) == 0.0);
        }
    }

    #[test]
    fn mean_resultant_length_and_inverse() {
        for kappa in [1e-4f32, 1e-2, 0.5, 2.0, 10.0, 100.0, 1e4] {
            let a = mean_resultant_length(kappa);
            let exact = 1.0 / (kappa as f64).tanh() - 1.0 / kappa as f64;
            assert!((a as f64 - exact).abs() < 1e-6 * exact, "κ={kappa}: {a} vs {exact}");
            // Banerjee's approximation: within 5% for 3-D (it is exact at both ends).
            let k2 = kappa_from_r(a);
            assert!((k2 / kappa - 1.0).abs() < 0.05 || kappa < 1e-3, "κ={kappa}: {k2}");
        }
        assert_eq!(kappa_from_r(0.0), 0.0);
        assert_eq!(kappa_from_r(f32::NAN), 0.0);
        // The clamp: κ_max ≈ 1/R_EPS, reached for r ≥ 1 − R_EPS, never infinite.
        let kmax = kappa_from_r(1.0);
        assert!((kmax * R_EPS - 1.0).abs() < 5e-3, "{kmax}");
        assert_eq!(kappa_from_r(1.5), kmax);
        assert!(kappa_from_r(1.0 - 2.0 * R_EPS) < kmax);
        assert!(kappa_from_r(1.0 - 1e-7).is_finite());
        let (mu, k) = from_mean(Vec3::ZERO);
        assert!(mu.is_normalized() && k == 0.0);
    }

    /// Sample statistics: the mean of μ·t must be A(κ). With N = 20000 the
    /// standard error is σ/√N ≤ 0.58/141 ≈ 0.004, so 4σ bounds are 0.017.
    #[test]
    fn sampling_matches_moments() {
        let mu = Vec3::new(-0.2, 0.9, 0.1).normalize();
        for kappa in [0.0f32, 0.5, 3.0, 30.0, 3000.0] {
            let n = 20_000;
            let mut mean = DVec3::ZERO;
            for i in 0..n {
                let u1 = (i as f32 + 0.5) / n as f32;
                let u2 = ((i as f64 * 0.618_033_988_749_895) % 1.0) as f32;
                let t = sample(mu, kappa, u1, u2);
                assert!((t.length() - 1.0).abs() < 1e-5);
                mean += t.as_dvec3();
            }
            let mean = (mean / n as f64).as_vec3();
            let a = mean_resultant_length(kappa);
            assert!((mean.dot(mu) - a).abs() < 0.017, "κ={kappa}: {} vs {a}", mean.dot(mu));
            assert!((mean - mu * mean.dot(mu)).length() < 0.017);
        }
    }

    /// The closed form against sphere quadrature. 2e-4 relative is the
    /// quadrature's own error at the sharpest product here (κ + λ = 300),
    /// see `pdf_normalises_and_is_stable`.
    #[test]
    fn sg_integral_matches_quadrature() {
        let mu = Vec3::new(0.1, 0.2, 0.97).normalize();
        for v in rng_dirs(3, 7).into_iter().chain([mu]) {
            for (kappa, lambda) in [(0.0f32, 5.0f32), (3.0, 10.0), (50.0, 20.0), (100.0, 0.0), (150.0, 150.0)] {
                let q = sphere_quadrature(|t| pdf(t, mu, kappa) as f64 * ((lambda * (v.dot(t) - 1.0)) as f64).exp());
                let e = sg_integral(mu, kappa, v, lambda) as f64;
                assert!((e - q).abs() <= 2e-4 * q.max(1e-6) + 1e-9, "κ={kappa} λ={lambda}: {e} vs {q}");
            }
        }
        // Large arguments must not overflow.
        let e = sg_integral(mu, 1e5, mu, 1e4);
        assert!(e.is_finite() && (e - 1e5 / 1.1e5).abs() < 1e-5, "{e}");
    }

    /// The 1-D zonal form against sphere quadrature (2e-4, the quadrature's
    /// error as above) and against the exact SG closed form, where both are
    /// exact and only the 1-D rule's error (< 1e-5 at 64 panels) remains.
    #[test]
    fn zonal_integral_matches_quadrature_and_sg() {
        let mu = Vec3::new(0.5, -0.1, 0.8).normalize();
        for u in rng_dirs(3, 11) {
            for kappa in [0.0f32, 2.0, 40.0, 150.0] {
                let kernel = |x: f64| (-(x - 0.3).powi(2) * 20.0).exp();
                let q = sphere_quadrature(|t| pdf(t, mu, kappa) as f64 * kernel(u.dot(t) as f64));
                let z = zonal_integral(kernel, u, mu, kappa, 64);
                assert!((z - q).abs() <= 2e-4 * q.max(1e-6) + 1e-9, "κ={kappa}: {z} vs {q}");
                // An SG is a zonal kernel: both exact forms must agree closely.
                let lambda = 30.0;
                let zs = zonal_integral(|x| (lambda * (x - 1.0)).exp(), u, mu, kappa, 64);
                let s = sg_integral(mu, kappa, u, lambda as f32) as f64;
                assert!((zs - s).abs() <= 1e-5 * s.max(1e-6) + 1e-9, "κ={kappa}: {zs} vs {s}");
            }
        }
        // Very concentrated: still exact at κ = 1e5.
        let s = sg_integral(mu, 1e5, mu, 50.0) as f64;
        let zs = zonal_integral(|x| (50.0 * (x - 1.0)).exp(), mu, mu, 1e5, 512);
        assert!((zs - s).abs() < 1e-4 * s, "{zs} vs {s}");
    }
}
