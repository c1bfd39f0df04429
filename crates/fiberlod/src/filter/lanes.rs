//! `vmf`'s default evaluation, eight clusters at a time.
//!
//! The same arithmetic as [`super::Vmf`]'s scalar path, laid out as
//! structure-of-arrays lanes so the compiler vectorises the cluster loop:
//! the per-pixel work (`wi`, `wo`, `wi·wo`, the lobe constants) is shared,
//! and each lane runs branch-free polynomial `exp2` and `atan` (fitted here
//! by least squares on Chebyshev nodes: relative error 2e-9 and absolute
//! error 4e-8 rad on their reduced ranges, far below `f32` shading noise).

use crate::bake::{sym3_quad_f64, Stats};
use crate::bsdf::{cos2_half_difference, project, Azimuth, Params, Rgb};
use glam::Vec3;
use std::f32::consts::{FRAC_PI_2, PI};

/// The lanes of one pass on SSE2 and AVX2; partial sums are always taken
/// over groups of this many lanes, so that every build adds in one order.
pub const LANES: usize = 8;

#[inline(always)]
fn exp2_poly(f: f32) -> f32 {
    #[allow(clippy::excessive_precision)] // the fitted values, as printed by the fit
    const C: [f32; 7] = [
        1.000_000_001,
        0.693_147_205_6,
        0.240_226_466_1,
        0.055_503_289_98,
        0.009_618_519_534,
        0.001_339_986_036,
        0.000_153_375_768_3,
    ];
    C[0] + f * (C[1] + f * (C[2] + f * (C[3] + f * (C[4] + f * (C[5] + f * C[6])))))
}

/// `e^x` for `x ≤ 0` (all the lobes need), flushing to 0 below −87.
/// Cody–Waite reduction `x = n ln2 + r` with a two-part `ln2`, so the
/// error does not grow with `|x|`.
#[inline(always)]
pub fn exp_neg(x: f32) -> f32 {
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // Round to nearest by the 1.5·2²³ trick: `f32::round` is a libm call
    // without SSE4.1, which would stop the loop from vectorising.
    const MAGIC: f32 = 12_582_912.0;
    let xc = x.max(-87.5);
    let big = xc * std::f32::consts::LOG2_E + MAGIC;
    let n = big - MAGIC;
    let r = (xc - n * LN2_HI) - n * LN2_LO;
    // 2ⁿ from the integer n that the trick left in `big`'s low mantissa
    // bits (two's complement): integer lane arithmetic, where `n as i32`'s
    // saturating conversion would be done one lane at a time.
    let n_int = big.to_bits().wrapping_sub(MAGIC.to_bits());
    let scale = f32::from_bits(n_int.wrapping_add(127) << 23);
    let v = exp2_poly(r * std::f32::consts::LOG2_E) * scale;
    if x < -87.0 {
        0.0
    } else {
        v
    }
}

/// `atan2(y, x)` in `(−π, π]`; `atan2(0, 0) = 0`.
#[inline(always)]
pub fn atan2(y: f32, x: f32) -> f32 {
    #[allow(clippy::excessive_precision)] // the fitted values, as printed by the fit
    const C: [f32; 8] = [
        0.999_999_436_8,
        -0.333_301_066_8,
        0.199_485_089_9,
        -0.139_158_022_6,
        0.096_562_564_7,
        -0.056_063_176_73,
        0.021_946_611_03,
        -0.004_073_309_464,
    ];
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = (ax.min(ay), ax.max(ay));
    let a = if hi > 0.0 { lo / hi } else { 0.0 };
    let s = a * a;
    let p = C[0] + s * (C[1] + s * (C[2] + s * (C[3] + s * (C[4] + s * (C[5] + s * (C[6] + s * C[7]))))));
    let mut r = a * p;
    r = if ay > ax { FRAC_PI_2 - r } else { r };
    r = if x < 0.0 { PI - r } else { r };
    if y < 0.0 {
        -r
    } else {
        r
    }
}

#[inline(always)]
fn gauss(inv_beta2_half: f32, norm: f32, x: f32) -> f32 {
    norm * exp_neg(-x * x * inv_beta2_half)
}

/// `exp_map(μ, d)` for `|d| ≤ π/2`: `cos|d|` and `sin|d|/|d|` by their
/// Taylor series, then renormalised.
#[inline(always)]
fn exp_map_taylor(m: (f32, f32, f32), d: (f32, f32, f32)) -> (f32, f32, f32) {
    let d2 = d.0 * d.0 + d.1 * d.1 + d.2 * d.2;
    let cosd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0 - d2 * (1.0 / 40320.0))));
    let sincd = 1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0 - d2 * (1.0 / 362880.0))));
    let (tx, ty, tz) = (m.0 * cosd + d.0 * sincd, m.1 * cosd + d.1 * sincd, m.2 * cosd + d.2 * sincd);
    let inv = 1.0 / (tx * tx + ty * ty + tz * tz).sqrt();
    (tx * inv, ty * inv, tz * inv)
}

/// The fiber angles of unit `t` that the lobes need:
/// `(sin θi, sin θo, cos θi, cos θo, cos²θd, cos φ, sin φ, cos(φ/2))`,
/// formed as [`crate::bsdf::Angles::new`] forms them.
#[inline(always)]
fn cosines(wi: Vec3, wo: Vec3, t: (f32, f32, f32)) -> [f32; 8] {
    let t = Vec3::new(t.0, t.1, t.2);
    let (si, ui) = project(wi, t);
    let (so, uo) = project(wo, t);
    let ci = ui.length().min(1.0);
    let co = uo.length().min(1.0);
    let cos2d = cos2_half_difference(si, so, ci, co);
    let az = Azimuth::new(ui, uo, ci, co);
    [si, so, ci, co, cos2d, az.cos, az.sin, az.cos_half]
}

/// `θh = (θi + θo)/2` from [`cosines`]' values.
#[inline(always)]
fn theta_h(c: &[f32; 8]) -> f32 {
    let [si, so, ci, co, ..] = *c;
    0.5 * atan2(si * co + ci * so, ci * co - si * so)
}

/// TT's integrand at one node (its [`cosines`] and [`theta_h`]) without
/// `A_TT/2`: `g(√vtt; θh − α) · N_TT(φ) · cos θi / cos²θd`, and `cos θi`
/// for D.
#[inline(always)]
fn tt_at(p: &Params, c: &[f32; 8], theta_h: f32, vtt: f32, inv_g2h: f32, ntt_norm: f32) -> (f32, f32) {
    let [_, _, ci, _, cos2d, cos_phi, sin_phi, _] = *c;
    let xt = PI - atan2(sin_phi, cos_phi);
    let ntt = ntt_norm
        * (exp_neg(-xt * xt * inv_g2h)
            + exp_neg(-(xt - 2.0 * PI) * (xt - 2.0 * PI) * inv_g2h)
            + exp_neg(-(xt + 2.0 * PI) * (xt + 2.0 * PI) * inv_g2h));
    let mtt = gauss(0.5 / vtt, crate::bsdf::INV_SQRT_2PI / vtt.sqrt(), theta_h - p.alpha_tt);
    (mtt * ntt * ci / cos2d, ci)
}

/// Evaluates every occupied cluster of `s` (which must carry per-cluster
/// second moments) with covariance widening, R's slow factors at its tilted
/// point, and TT and D at three nodes along the cluster's major axis, the
/// major-axis variance less `floor`: [`super::VmfOptions::default`] with
/// any `node_floor`.
///
/// On x86-64 the same code is also compiled for AVX2 (eight lanes per
/// instruction instead of SSE2's four) and for AVX-512 (sixteen lanes, one
/// pass for K = 16), and the widest build the CPU runs is chosen once at
/// run time. Rust never fuses a multiply and an add on its own, and the
/// partial sums are taken over the same groups of [`LANES`] in every
/// build, so every build returns the SSE2 build's result bit for bit (test
/// `every_simd_build_is_the_sse2_build_bit_for_bit`).
pub fn eval_covariance(p: &Params, s: &Stats, wi: Vec3, wo: Vec3, floor: f32) -> Rgb {
    eval_covariance_with(simd(), p, s, wi, wo, floor)
}

/// [`eval_covariance`] by the build `simd`, which the CPU must have
/// (`simd` ≤ [`widest_simd`]; a wider one falls back to SSE2).
fn eval_covariance_with(simd: Simd, p: &Params, s: &Stats, wi: Vec3, wo: Vec3, floor: f32) -> Rgb {
    #[cfg(target_arch = "x86_64")]
    match (simd, widest_simd()) {
        // SAFETY: the CPU has AVX-512F (checked at run time by `widest_simd`).
        (Simd::Avx512, Simd::Avx512) => return unsafe { eval_covariance_avx512(p, s, wi, wo, floor) },
        // SAFETY: the CPU has AVX2 (`widest_simd` checks it for both).
        (Simd::Avx2, Simd::Avx2 | Simd::Avx512) => return unsafe { eval_covariance_avx2(p, s, wi, wo, floor) },
        _ => {}
    }
    let _ = simd;
    eval_covariance_body::<LANES>(p, s, wi, wo, floor)
}

/// The instruction sets [`eval_covariance`] is compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Simd {
    /// x86-64's baseline, and every other architecture: [`LANES`] lanes.
    Sse2,
    /// [`LANES`] lanes, one AVX2 instruction each.
    Avx2,
    /// Twice [`LANES`] lanes, one AVX-512 instruction each.
    Avx512,
}

impl Simd {
    /// Its name, as `FIBERLOD_SIMD` takes it.
    pub fn name(self) -> &'static str {
        match self {
            Simd::Sse2 => "sse2",
            Simd::Avx2 => "avx2",
            Simd::Avx512 => "avx512",
        }
    }
}

/// The build [`eval_covariance`] runs on this CPU: the widest it has, or
/// narrower where the environment variable `FIBERLOD_SIMD` is `sse2` or
/// `avx2` (to compare the builds' speed; their results are the same).
pub fn simd() -> Simd {
    static SIMD: std::sync::OnceLock<Simd> = std::sync::OnceLock::new();
    *SIMD.get_or_init(|| {
        let cap = std::env::var("FIBERLOD_SIMD").unwrap_or_default();
        let widest = widest_simd();
        match cap.as_str() {
            "sse2" => Simd::Sse2,
            "avx2" if widest == Simd::Avx512 => Simd::Avx2,
            _ => widest,
        }
    })
}

/// The widest build this CPU can run.
fn widest_simd() -> Simd {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx2") {
            return Simd::Avx512;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return Simd::Avx2;
        }
    }
    Simd::Sse2
}

/// [`eval_covariance_body`] compiled for AVX-512, sixteen lanes a pass.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn eval_covariance_avx512(p: &Params, s: &Stats, wi: Vec3, wo: Vec3, floor: f32) -> Rgb {
    eval_covariance_body::<{ 2 * LANES }>(p, s, wi, wo, floor)
}

/// [`eval_covariance_body`] compiled for AVX2, eight lanes a pass.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn eval_covariance_avx2(p: &Params, s: &Stats, wi: Vec3, wo: Vec3, floor: f32) -> Rgb {
    eval_covariance_body::<LANES>(p, s, wi, wo, floor)
}

/// [`eval_covariance`] in passes of `N` clusters (a multiple of [`LANES`]).
#[inline(always)]
fn eval_covariance_body<const N: usize>(p: &Params, s: &Stats, wi: Vec3, wo: Vec3, floor: f32) -> Rgb {
    // Indices of the occupied clusters; lanes past the end get W = 0.
    let mut idx = [0u8; 64];
    let mut n = 0;
    for (j, cl) in s.clusters.iter().enumerate().take(64) {
        if cl[3] > 0.0 {
            idx[n] = j as u8;
            n += 1;
        }
    }
    let (br2, btt2) = (p.beta_r * p.beta_r, p.beta_tt * p.beta_tt);
    let inv_g2h = 0.5 / (p.gamma_tt * p.gamma_tt);
    let ntt_norm = crate::bsdf::INV_SQRT_2PI / p.gamma_tt;
    let (mut sum_r, mut sum_tt, mut sum_d) = (0.0f32, 0.0f32, 0.0f32);
    // With yarn colour, TT and D are weighed by each cluster's tint
    // (MATH.md §2.6) instead of summed in lanes.
    let colour = s.colour.as_ref().filter(|c| !c.clusters.is_empty());
    let (mut tint_tt, mut tint_d) = (Vec3::ZERO, Vec3::ZERO);
    for chunk in idx[..n].chunks(N) {
        // Gather r̄ = c·t/W and M₂/W of this chunk into lane arrays.
        let (mut rx, mut ry, mut rz, mut w) = ([0.0f32; N], [0.0f32; N], [0.0f32; N], [0.0f32; N]);
        let mut m = [[0.0f32; N]; 6];
        for (l, &j) in chunk.iter().enumerate() {
            let cl = s.clusters[j as usize];
            let inv = 1.0 / cl[3];
            (rx[l], ry[l], rz[l], w[l]) = (cl[0] * inv, cl[1] * inv, cl[2] * inv, cl[3]);
            let cm = &s.cluster_m2[j as usize];
            for c in 0..6 {
                m[c][l] = cm[c] * inv;
            }
        }
        let (mut lr, mut ltt, mut ld) = ([0.0f32; N], [0.0f32; N], [0.0f32; N]);
        for l in 0..N {
            let (x, y, z) = (rx[l], ry[l], rz[l]);
            let len2 = x * x + y * y + z * z;
            let inv_len = if len2 > 1e-24 { 1.0 / len2.sqrt() } else { 0.0 };
            let (mx, my, mz) = if inv_len > 0.0 { (x * inv_len, y * inv_len, z * inv_len) } else { (0.0, 0.0, 1.0) };
            let c0 = cosines(wi, wo, (mx, my, mz));
            let [si, so, ci, co, ..] = c0;
            let th0 = theta_h(&c0);
            // ∇θh = ((wi − μ si)/ci + (wo − μ so)/co) / 2.
            let (ii, io) = (if ci > 1e-6 { 0.5 / ci } else { 0.0 }, if co > 1e-6 { 0.5 / co } else { 0.0 });
            let gx = (wi.x - mx * si) * ii + (wo.x - mx * so) * io;
            let gy = (wi.y - my * si) * ii + (wo.y - my * so) * io;
            let gz = (wi.z - mz * si) * ii + (wo.z - mz * so) * io;
            let quad = |ux: f32, uy: f32, uz: f32, vx: f32, vy: f32, vz: f32| {
                m[0][l] * ux * vx
                    + m[1][l] * uy * vy
                    + m[2][l] * uz * vz
                    + m[3][l] * (ux * vy + uy * vx)
                    + m[4][l] * (ux * vz + uz * vx)
                    + m[5][l] * (uy * vz + uz * vy)
            };
            let var = sym3_quad_f64(&[m[0][l], m[1][l], m[2][l], m[3][l], m[4][l], m[5][l]], Vec3::new(gx, gy, gz));
            let vr = br2 + var;
            let xr = th0 - p.alpha_r;
            // R's slow factors at the tilted point μ ⊕ (−Σg·k), k = x/v capped
            // at one cluster σ (see `super::tilted`).
            let (sgx, sgy, sgz) = (
                m[0][l] * gx + m[3][l] * gy + m[4][l] * gz,
                m[3][l] * gx + m[1][l] * gy + m[5][l] * gz,
                m[4][l] * gx + m[5][l] * gy + m[2][l] * gz,
            );
            let along = sgx * mx + sgy * my + sgz * mz;
            let (sgx, sgy, sgz) = (sgx - mx * along, sgy - my * along, sgz - mz * along);
            let kr = xr / vr;
            let mahal = kr.abs() * var.sqrt();
            let kr = if mahal > super::TILT_MAX_SIGMA { kr * (super::TILT_MAX_SIGMA / mahal) } else { kr };
            let ct = cosines(wi, wo, exp_map_taylor((mx, my, mz), (-sgx * kr, -sgy * kr, -sgz * kr)));
            let slow_r = ct[2] / ct[4] * 0.25 * ct[7];
            let mr = gauss(0.5 / vr, crate::bsdf::INV_SQRT_2PI / vr.sqrt(), xr);
            // TT and D at three nodes along the major axis (`super::tt_d_at_nodes`):
            // the tangent-plane covariance in Duff et al.'s basis of μ.
            let sgn = 1f32.copysign(mz);
            let ba = -1.0 / (sgn + mz);
            let bb = mx * my * ba;
            let (e1x, e1y, e1z) = (1.0 + sgn * mx * mx * ba, sgn * bb, -sgn * mx);
            let (e2x, e2y, e2z) = (bb, sgn + my * my * ba, -my);
            let qa = quad(e1x, e1y, e1z, e1x, e1y, e1z);
            let qb = quad(e2x, e2y, e2z, e2x, e2y, e2z);
            let qc = quad(e1x, e1y, e1z, e2x, e2y, e2z);
            let (mid, half) = (0.5 * (qa + qb), 0.5 * (qa - qb));
            let disc = (half * half + qc * qc).sqrt();
            let (ex, ey) = if half >= 0.0 { (half + disc, qc) } else { (qc, disc - half) };
            let en = (ex * ex + ey * ey).sqrt();
            let (ex, ey) = if en > 1e-30 { (ex / en, ey / en) } else { (1.0, 0.0) };
            let (l1, l2) = ((mid + disc).max(0.0), (mid - disc).max(0.0));
            let (u2x, u2y, u2z) = (e2x * ex - e1x * ey, e2y * ex - e1y * ey, e2z * ex - e1z * ey);
            let g2 = gx * u2x + gy * u2y + gz * u2z;
            let vtt = btt2 + l2 * g2 * g2;
            let step = (3.0 * (l1 - floor).max(0.0)).sqrt().min(FRAC_PI_2);
            let (dx, dy, dz) =
                ((e1x * ex + e2x * ey) * step, (e1y * ex + e2y * ey) * step, (e1z * ex + e2z * ey) * step);
            let cp = cosines(wi, wo, exp_map_taylor((mx, my, mz), (dx, dy, dz)));
            let cm = cosines(wi, wo, exp_map_taylor((mx, my, mz), (-dx, -dy, -dz)));
            let (t0, d0) = tt_at(p, &c0, th0, vtt, inv_g2h, ntt_norm);
            let (tp, dp) = tt_at(p, &cp, theta_h(&cp), vtt, inv_g2h, ntt_norm);
            let (tm, dm) = tt_at(p, &cm, theta_h(&cm), vtt, inv_g2h, ntt_norm);
            lr[l] = w[l] * 0.5 * mr * slow_r;
            ltt[l] = 0.5 * ((2.0 / 3.0) * t0 + (1.0 / 6.0) * (tp + tm));
            ld[l] = (2.0 / 3.0) * d0 + (1.0 / 6.0) * (dp + dm);
        }
        if let Some(c) = colour {
            for (l, &j) in chunk.iter().enumerate() {
                let tint = Vec3::from(c.clusters[j as usize]);
                tint_tt += tint * ltt[l];
                tint_d += tint * ld[l];
            }
            ltt = [0.0; N];
            ld = [0.0; N];
        } else {
            for l in 0..N {
                ltt[l] *= w[l];
                ld[l] *= w[l];
            }
        }
        for g in 0..N / LANES {
            let group = g * LANES..(g + 1) * LANES;
            sum_r += lr[group.clone()].iter().sum::<f32>();
            sum_tt += ltt[group.clone()].iter().sum::<f32>();
            sum_d += ld[group].iter().sum::<f32>();
        }
    }
    p.a_r * sum_r + p.a_tt * (tint_tt + Vec3::splat(sum_tt)) + crate::bsdf::eval_d(p) * (tint_d + Vec3::splat(sum_d))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every build this CPU can run returns the SSE2 build's radiance bit
    /// for bit, on random footprints of a 64² knit (1 to 16 occupied
    /// clusters, so partial and whole passes), random directions and every
    /// preset. On a CPU without AVX2 or AVX-512 there is nothing to compare,
    /// and the test says so.
    #[test]
    fn every_simd_build_is_the_sse2_build_bit_for_bit() {
        use crate::bake::{Bake, BakeOptions, Channels, ClusterMode};
        use crate::filter::test_util::{dir, rng};
        use crate::texture::{generate, Pattern, PatternParams};
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let bake =
            Bake::new(&map, BakeOptions { k: 16, mode: ClusterMode::Adaptive, covariance: true, seed: 1 }).unwrap();
        let builds = match widest_simd() {
            Simd::Sse2 => vec![],
            Simd::Avx2 => vec![Simd::Avx2],
            Simd::Avx512 => vec![Simd::Avx2, Simd::Avx512],
        };
        if builds.is_empty() {
            eprintln!("this CPU runs only the SSE2 build: nothing to compare");
            return;
        }
        let mut u = rng(31);
        let mut st = Stats::default();
        let mut compared = 0;
        for preset in crate::bsdf::Preset::ALL {
            let p = preset.params();
            for _ in 0..500 {
                bake.sample(u(), u(), u() * bake.max_lod(), Channels::ALL, &mut st);
                let (wi, wo) = (dir(&mut u), dir(&mut u));
                let floor = if u() < 0.5 { 0.0 } else { crate::filter::NODE_VAR_FLOOR };
                let base = eval_covariance_with(Simd::Sse2, &p, &st, wi, wo, floor);
                for &b in &builds {
                    let got = eval_covariance_with(b, &p, &st, wi, wo, floor);
                    assert_eq!(
                        got.to_array().map(f32::to_bits),
                        base.to_array().map(f32::to_bits),
                        "{b:?}: {got} vs {base}"
                    );
                    compared += 1;
                }
            }
        }
        assert!(compared >= 3000);
    }

    #[test]
    fn fast_functions_match_std() {
        let mut worst_exp = 0.0f32;
        for i in 0..200_000 {
            let x = -90.0 * i as f32 / 200_000.0;
            let (a, b) = (exp_neg(x), x.exp());
            if b > 1e-30 {
                worst_exp = worst_exp.max((a / b - 1.0).abs());
            }
        }
        // f32 rounding of the argument reduction dominates: a few ulps.
        assert!(worst_exp < 1e-6, "exp: {worst_exp}");
        assert_eq!(exp_neg(-100.0), 0.0);
        let mut worst_atan = 0.0f32;
        for i in 0..2000 {
            for j in 0..50 {
                let a = 2.0 * PI * i as f32 / 2000.0;
                let r = 0.01 + j as f32;
                let (y, x) = (r * a.sin(), r * a.cos());
                let d = (atan2(y, x) - y.atan2(x)).abs();
                worst_atan = worst_atan.max(d.min(2.0 * PI - d));
            }
        }
        assert!(worst_atan < 5e-7, "atan2: {worst_atan}");
        assert_eq!(atan2(0.0, 0.0), 0.0);
        assert!((atan2(0.0, -1.0) - PI).abs() < 1e-6);
    }
}
