//! The footprint a MIP-mapped lookup integrates over (MATH.md §3 with the
//! texture filter's kernel in place of the pixel's box; §9).
//!
//! A trilinear lookup at `(uv, lod)` is a weighted sum of level-0 texels:
//! each of the two levels' four bilinear taps stands for the box average of
//! the `2^l × 2^l` texels below it. The effective BCSDF of *that* weighted
//! footprint is what every MIP-based method estimates; the functions here
//! compute it exactly ([`MipPyramid`]) or draw texels from it
//! ([`mip_kernel_texel`]) for the GPU's Monte Carlo reference, whose WGSL
//! twin is `footprint.wgsl` beside this file.

use glam::{DVec3, Vec2};

/// The isotropic LoD whose trilinear kernel has the pixel box's variance
/// (MATH.md §9.1; §3: the filters estimate `f_eff` over the pixel's box). The box
/// spanned by the texel-space derivatives `dx`, `dy` has covariance
/// `(dx dxᵀ + dy dyᵀ)/12`; a lookup at texel size `h = 2^lod` weights texels
/// by a box of `h` convolved with the bilinear tent of `h`, variance `h²/4`
/// per axis. Equal traces give `h² = (|dx|² + |dy|²)/6`. The Vulkan/WebGPU
/// rule `h = max(|dx|, |dy|)` is √3 wider on a square footprint, and blurs
/// away what the pixel resolves (docs/DESIGN.md has the measurement).
/// Clamped to the pyramid `0 ..= log2(size)`; a zero footprint gives LoD 0.
pub fn lod_from_derivatives(dx: Vec2, dy: Vec2, size: u32) -> f32 {
    let lod = 0.5 * ((dx.length_squared() + dy.length_squared()) / 6.0).log2();
    clamp_lod(lod, size)
}

/// Tap `s` of `n` (1 or 4) over a pixel whose UV derivatives are `dx`, `dy`
/// (MATH.md §9.3; §3: the filters estimate `f_eff` over the pixel's box): `n = 1`
/// is the pixel itself; `n = 4` splits it into its 2×2 quarters, each looked
/// up at its centre with half the derivatives, one LoD finer. The mean of
/// four such lookups weights the box more evenly than one lookup's smooth
/// kernel does. Returns `(uv, lod)`; the WGSL twin is `footprint_tap`.
pub fn tap(uv: Vec2, dx: Vec2, dy: Vec2, lod: f32, s: u32, n: u32) -> (Vec2, f32) {
    if n <= 1 {
        return (uv, lod);
    }
    let ox = if s & 1 == 1 { 0.25 } else { -0.25 };
    let oy = if s & 2 == 2 { 0.25 } else { -0.25 };
    (uv + dx * ox + dy * oy, (lod - 1.0).max(0.0))
}

/// The principal axes of a pixel's footprint whose UV derivatives are
/// `dx`, `dy` (MATH.md §9.4): the eigenvalues `(λ₁, λ₂)`, λ₁ ≥ λ₂, of
/// `dx dxᵀ + dy dyᵀ` (twelve times the box's covariance) and the unit
/// eigenvector of λ₁. λ₂ is taken as `det / λ₁`, the Gram determinant
/// `(dx × dy)²` over λ₁, which keeps its precision where the footprint is
/// long and thin (the difference `mean − d` cancels there). A round or
/// empty footprint has the axis `(1, 0)`.
pub fn footprint_axes(dx: Vec2, dy: Vec2) -> (f32, f32, Vec2) {
    let a = dx.x * dx.x + dy.x * dy.x;
    let b = dx.x * dx.y + dy.x * dy.y;
    let c = dx.y * dx.y + dy.y * dy.y;
    let half = 0.5 * (a - c);
    let l1 = 0.5 * (a + c) + (half * half + b * b).sqrt();
    let cross = dx.x * dy.y - dx.y * dy.x;
    let l2 = if l1 > 0.0 { (cross * cross / l1).min(l1) } else { 0.0 };
    let v = if a >= c { Vec2::new(l1 - c, b) } else { Vec2::new(b, l1 - a) };
    let len = v.length();
    let axis = if len > 0.0 && len.is_finite() { v / len } else { Vec2::X };
    (l1, l2, axis)
}

/// How many of at most `max` lookups [`aniso_tap`] spreads along the
/// footprint's major axis: its length over its width, `√(λ₁/λ₂)`,
/// rounded to the nearest integer (so below the cap each lookup's own piece
/// is 0.75–1.5 times as long as it is wide, and a footprint up to 1.5 times
/// as long as it is wide keeps one lookup), clamped to `1 ..= max`. A needle, with
/// λ₂ = 0, takes `max`; an empty footprint or NaN derivatives take 1. The
/// WGSL twin is `aniso_taps`.
pub fn aniso_taps(dx: Vec2, dy: Vec2, max: u32) -> u32 {
    aniso_count(footprint_axes(dx, dy), max)
}

/// [`aniso_taps`] of a footprint whose [`footprint_axes`] are known. The
/// WGSL twin is `aniso_count`.
pub fn aniso_count(axes: (f32, f32, Vec2), max: u32) -> u32 {
    let (l1, l2, _) = axes;
    let max = max.max(1);
    if l1.is_nan() || l1 <= 0.0 {
        return 1;
    }
    let ratio = ((l1 / l2).sqrt() + 0.5).floor();
    if ratio.is_nan() || ratio >= max as f32 {
        max
    } else {
        (ratio as u32).max(1)
    }
}

/// How much coarser than the variance-matched LoD [`aniso_tap`] looks up:
/// the offset at which the lookups' kernels come closest, in L², to the
/// pixel's box, when that box is cut into near-square pieces. A trilinear
/// kernel is a quadratic B-spline of texel size `h`; against a square box
/// its L² optimum is 0.17 LoD above the variance match, and for a row of
/// 2–8 of them 0.21–0.25 (`the_lod_bias_is_near_the_l2_optimum`
/// recomputes these). The isotropic rule keeps no offset: one lookup over a
/// long footprint is already too wide across it.
pub const ANISO_LOD_BIAS: f32 = 0.2;

/// [`ANISO_LOD_BIAS`] for the 2 × 2 sub-boxes per piece of
/// `render.taps = 4`: a grid two lookups wide has its L² optimum further
/// from the variance match, 0.26–0.32 LoD for rows of 1–8 pieces.
pub const GRID_LOD_BIAS: f32 = 0.28;

/// Lookup `s` of `n·m²` over the footprint whose UV derivatives on a
/// `size`² map are `dx`, `dy` (MATH.md §9.4, the GPU's anisotropic filtering
/// done in the shader, so that the `mip` reference can share it): the major
/// axis's box of length `√λ₁` is cut into `n` equal pieces
/// ([`aniso_taps`]), and each piece into `m × m` (`m` = 1, or 2 with
/// `render.taps = 4`) equal sub-boxes along the two axes. Each is looked up
/// at its centre at the LoD of its own box,
/// `h² = (λ₁/(n·m)² + λ₂/m²)/6` texels² as in [`lod_from_derivatives`],
/// plus [`ANISO_LOD_BIAS`] (`m = 1`) or [`GRID_LOD_BIAS`] (`m = 2`).
/// Lookup `s` is piece `s / m²`, and within it sub-box `j = s mod m²` at
/// `(j mod m, j / m)` along and across the major axis. Finer pieces weight the box more evenly, as [`tap`] does for the
/// isotropic rule. Returns `(uv, lod)`; the WGSL twin is `aniso_tap`.
pub fn aniso_tap(uv: Vec2, dx: Vec2, dy: Vec2, size: u32, s: u32, n: u32, m: u32) -> (Vec2, f32) {
    let scale = size as f32;
    aniso_lookup(uv, footprint_axes(dx * scale, dy * scale), size, s, n, m)
}

/// [`aniso_tap`] of a footprint whose [`footprint_axes`] in texels (of the
/// derivatives times `size`) are known, so that a pixel computes them once
/// for all its lookups. The WGSL twin is `aniso_lookup`.
pub fn aniso_lookup(uv: Vec2, axes: (f32, f32, Vec2), size: u32, s: u32, n: u32, m: u32) -> (Vec2, f32) {
    let scale = size as f32;
    let (l1, l2, axis) = axes;
    let m = m.max(1);
    let (piece, j) = (s / (m * m), s % (m * m));
    let along = (n.max(1) * m) as f32;
    let offset = (((piece * m + j % m) as f32 + 0.5) / along - 0.5) * l1.sqrt() / scale;
    let mut at = uv + axis * offset;
    if m > 1 {
        let across = (((j / m) as f32 + 0.5) / m as f32 - 0.5) * l2.sqrt() / scale;
        at += axis.perp() * across;
    }
    let bias = if m > 1 { GRID_LOD_BIAS } else { ANISO_LOD_BIAS };
    let lod = 0.5 * ((l1 / (along * along) + l2 / (m * m) as f32) / 6.0).log2() + bias;
    (at, clamp_lod(lod, size))
}

/// `lod` clamped to the pyramid of a `size`² map (NaN counts as 0).
pub fn clamp_lod(lod: f32, size: u32) -> f32 {
    let max = (size.max(1) as f32).log2();
    if lod.is_nan() {
        0.0
    } else {
        lod.clamp(0.0, max)
    }
}

/// One axis of [`mip_kernel_texel`]: the level-0 texel index, of a level
/// whose `size_l` texels each cover `block` level-0 texels, that the
/// uniform number `xi ∈ [0, 1)` picks by inverting the bilinear tent's CDF
/// (the tap of weight 1 − f, then the one of weight f), then the texel
/// within the tap's block uniformly. The map is monotone in `xi`, so
/// stratified `xi` stay stratified.
fn kernel_axis(coord: f32, size_l: u32, block: u32, xi: f32) -> u32 {
    let x = coord * size_l as f32 - 0.5;
    let x0 = x.floor();
    let f = x - x0;
    let (tap, v) = if xi < 1.0 - f { (x0, xi / (1.0 - f)) } else { (x0 + 1.0, (xi - (1.0 - f)) / f) };
    let tap = (tap as i64).rem_euclid(size_l as i64) as u32;
    let sub = ((v * block as f32) as u32).min(block - 1);
    tap * block + sub
}

/// The level-0 texel `(x, y)` of a `size`² map (a power of two) that
/// `xi ∈ [0, 1)³` draws from the trilinear kernel at `(uv, lod)` with
/// repeat addressing: `xi[2]` picks the level (the finer one with weight
/// 1 − fract(lod)), `xi[0]` and `xi[1]` the texel along u and v. Each texel
/// is drawn with exactly its weight in the lookup.
pub fn mip_kernel_texel(uv: Vec2, lod: f32, size: u32, xi: [f32; 3]) -> (u32, u32) {
    let lod = clamp_lod(lod, size);
    let mut level = lod.floor();
    if xi[2] < lod - level {
        level += 1.0;
    }
    let size_l = (size >> level as u32).max(1);
    let block = size / size_l;
    (kernel_axis(uv.x, size_l, block, xi[0]), kernel_axis(uv.y, size_l, block, xi[1]))
}

/// A box-filtered pyramid of per-texel values (`f64`), sampled exactly as a
/// trilinear, repeating GPU sampler would: the kernel-weighted mean of the
/// level-0 values that [`mip_kernel_texel`] draws from.
pub struct MipPyramid {
    levels: Vec<(usize, Vec<DVec3>)>,
}

impl MipPyramid {
    /// `values` row-major over a `size`² map, `size` a power of two.
    pub fn new(size: usize, values: Vec<DVec3>) -> MipPyramid {
        assert!(size.is_power_of_two() && values.len() == size * size, "a square power-of-two map");
        let mut levels = vec![(size, values)];
        while levels.last().is_some_and(|(n, _)| *n > 1) {
            let (n, v) = levels.last().expect("non-empty");
            let m = n / 2;
            let next = (0..m * m)
                .map(|i| {
                    let (x, y) = (2 * (i % m), 2 * (i / m));
                    0.25 * (v[y * n + x] + v[y * n + x + 1] + v[(y + 1) * n + x] + v[(y + 1) * n + x + 1])
                })
                .collect();
            levels.push((m, next));
        }
        MipPyramid { levels }
    }

    /// The trilinear lookup at `(uv, lod)`.
    pub fn sample(&self, uv: Vec2, lod: f32) -> DVec3 {
        let size = self.levels[0].0 as u32;
        let lod = clamp_lod(lod, size) as f64;
        let l0 = lod.floor() as usize;
        let f = lod - l0 as f64;
        let mut s = self.bilinear(l0, uv) * (1.0 - f);
        if f > 0.0 {
            s += self.bilinear(l0 + 1, uv) * f;
        }
        s
    }

    fn bilinear(&self, li: usize, uv: Vec2) -> DVec3 {
        let (n, v) = &self.levels[li];
        let n = *n as i64;
        let (x, y) = (uv.x as f64 * n as f64 - 0.5, uv.y as f64 * n as f64 - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let at = |dx: i64, dy: i64| {
            let tx = (x0 as i64 + dx).rem_euclid(n);
            let ty = (y0 as i64 + dy).rem_euclid(n);
            v[(ty * n + tx) as usize]
        };
        (at(0, 0) * (1.0 - fx) + at(1, 0) * fx) * (1.0 - fy) + (at(0, 1) * (1.0 - fx) + at(1, 1) * fx) * fy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::rng::SplitMix64;

    /// The texel a uniform `xi` draws has exactly the kernel's weight: the
    /// histogram of a regular `n × n` grid of `xi` (which inverts the CDF
    /// exactly, up to the grid's spacing) equals the pyramid's lookup of
    /// each texel's indicator. Along one axis a texel of probability p gets
    /// p·n ± 1 grid points, so in 2-D the error is at most 2/n + 1/n² of
    /// the level's weight; the bound is 3/n.
    #[test]
    fn kernel_samples_have_the_lookups_weights() {
        let size = 16u32;
        let n = 512;
        let mut rng = SplitMix64::new(3);
        for _ in 0..20 {
            let uv = Vec2::new(rng.next_f32() * 3.0 - 1.0, rng.next_f32() * 3.0 - 1.0);
            let lod = rng.next_f32() * 3.0;
            let f = lod - lod.floor();
            let mut hist = vec![0.0f64; (size * size) as usize];
            // xi[2] ≥ f keeps the finer level, xi[2] < f takes the coarser.
            for (level_xi, level_w) in [(0.5 * (1.0 + f), 1.0 - f), (0.5 * f, f)] {
                if level_w == 0.0 {
                    continue;
                }
                for j in 0..n {
                    for i in 0..n {
                        let xi = [(i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32, level_xi];
                        let (x, y) = mip_kernel_texel(uv, lod, size, xi);
                        hist[(y * size + x) as usize] += level_w as f64 / (n * n) as f64;
                    }
                }
            }
            for t in 0..(size * size) as usize {
                let mut ind = vec![DVec3::ZERO; (size * size) as usize];
                ind[t] = DVec3::ONE;
                let want = MipPyramid::new(size as usize, ind).sample(uv, lod).x;
                assert!((hist[t] - want).abs() <= 3.0 / n as f64, "uv {uv} lod {lod} texel {t}: {} vs {want}", hist[t]);
            }
        }
    }

    /// Random draws average to the exact lookup: 4·10⁴ draws of values in
    /// [0, 1) have a standard error below 0.5/√(4·10⁴) = 2.5e-3; the bound
    /// is four of them.
    #[test]
    fn kernel_draws_average_to_the_lookup() {
        let size = 32usize;
        let vals: Vec<DVec3> = (0..size * size).map(|i| DVec3::splat(((i * 7919) % 101) as f64 / 101.0)).collect();
        let pyr = MipPyramid::new(size, vals.clone());
        let mut rng = SplitMix64::new(11);
        for (uv, lod) in [(Vec2::new(0.3, 0.71), 2.4), (Vec2::new(-1.2, 5.05), 0.0), (Vec2::new(0.5, 0.5), 9.0)] {
            let n = 40_000;
            let mut s = 0.0;
            for _ in 0..n {
                let xi = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
                let (x, y) = mip_kernel_texel(uv, lod, size as u32, xi);
                s += vals[y as usize * size + x as usize].x;
            }
            let (got, want) = (s / n as f64, pyr.sample(uv, lod).x);
            assert!((got - want).abs() < 1e-2, "uv {uv} lod {lod}: {got} vs {want}");
        }
    }

    #[test]
    fn lod_matches_the_box_variance_and_is_clamped() {
        let s3 = 3f32.sqrt();
        assert!((lod_from_derivatives(Vec2::new(4.0 * s3, 0.0), Vec2::new(0.0, 4.0 * s3), 256) - 2.0).abs() < 1e-6);
        // A 6 × 0 footprint: (36 + 0)/6 = 6 = h².
        assert!((lod_from_derivatives(Vec2::new(6.0, 0.0), Vec2::ZERO, 256) - 0.5 * 6f32.log2()).abs() < 1e-6);
        assert_eq!(lod_from_derivatives(Vec2::ZERO, Vec2::ZERO, 256), 0.0);
        assert_eq!(lod_from_derivatives(Vec2::new(1e6, 0.0), Vec2::ZERO, 256), 8.0);
        assert_eq!(clamp_lod(f32::NAN, 256), 0.0);
    }

    /// The kernel drawn at the chosen LoD has the box's variance: a square
    /// pixel of `8√3` texels (box variance 16 per axis) gives LoD 3, whose
    /// kernel, averaged over random sub-texel positions, has variance
    /// `8²/12 + 8²/6 = 16`. 2·10⁵ draws estimate a variance to ~0.3 %
    /// (relative standard error √(2/n)·(kurtosis term ≈ 1)); 2 % allows for it.
    #[test]
    fn kernel_at_the_chosen_lod_has_the_box_variance() {
        let side = 8.0 * 3f32.sqrt();
        let lod = lod_from_derivatives(Vec2::new(side, 0.0), Vec2::new(0.0, side), 256);
        assert!((lod - 3.0).abs() < 1e-5, "{lod}");
        let mut r = SplitMix64::new(7);
        let n = 200_000;
        let mut sq = 0.0f64;
        for _ in 0..n {
            let uv = Vec2::new(r.next_f32(), r.next_f32());
            let xi = [r.next_f32(), r.next_f32(), r.next_f32()];
            let (tx, _) = mip_kernel_texel(uv, lod, 256, xi);
            let mut d = tx as f64 + 0.5 - uv.x as f64 * 256.0;
            d -= 256.0 * (d / 256.0).round();
            sq += d * d;
        }
        let var = sq / n as f64;
        // Level-0 texel centres add the 1/12 of a texel's own box.
        assert!((var - (16.0 + 1.0 / 12.0)).abs() < 0.02 * 16.0, "variance {var}");
    }

    /// One anisotropic tap is the pixel's own lookup, ANISO_LOD_BIAS
    /// coarser; a round footprint, an empty one, or NaN derivatives take one.
    #[test]
    fn one_anisotropic_tap_is_the_isotropic_lookup() {
        let mut r = SplitMix64::new(5);
        for _ in 0..200 {
            let mut d = || (r.next_f32() * 2.0 - 1.0) * 0.05;
            let (dx, dy) = (Vec2::new(d(), d()), Vec2::new(d(), d()));
            let uv = Vec2::new(0.3, -0.7);
            let (at, lod) = aniso_tap(uv, dx, dy, 256, 0, 1, 1);
            assert_eq!(at, uv);
            let (tx, ty) = (dx * 256.0, dy * 256.0);
            let want =
                clamp_lod(0.5 * ((tx.length_squared() + ty.length_squared()) / 6.0).log2() + ANISO_LOD_BIAS, 256);
            assert!((lod - want).abs() < 1e-4, "{lod} vs {want}");
        }
        let round = Vec2::new(0.6, 0.8) * 0.01;
        assert_eq!(aniso_taps(round, round.perp(), 16), 1);
        assert_eq!(aniso_taps(Vec2::ZERO, Vec2::ZERO, 16), 1);
        assert_eq!(aniso_taps(Vec2::NAN, Vec2::X, 16), 1);
        assert_eq!(aniso_taps(Vec2::X, Vec2::X * 2.0, 16), 16, "a line footprint takes every tap");
    }

    /// A footprint `n` times as long as it is wide, at any angle, takes `n`
    /// lookups (clamped to the maximum) spaced evenly along its long side,
    /// centred on the pixel; and, without ANISO_LOD_BIAS, together they
    /// have the box's covariance: along the axis, their spread plus each
    /// kernel's `h²/4` is the box's `λ₁/12`, and across it `h²/4` is
    /// `λ₂/12`. Only rounding separates them (1e-3 relative).
    #[test]
    fn anisotropic_taps_have_the_boxs_covariance() {
        for (ratio, angle) in [(3.0f32, 0.0f32), (6.0, 0.7), (11.0, 2.2), (16.0, -1.3)] {
            let (axis, across) = (Vec2::from_angle(angle), Vec2::from_angle(angle).perp());
            // Six texels wide: LoD 1.8, above the clamp at 0.
            let width = 6.0 / 256.0;
            // dx along the axis, dy across it.
            let (dx, dy) = (axis * ratio * width, across * width);
            let n = aniso_taps(dx, dy, 16);
            assert_eq!(n, ratio as u32, "ratio {ratio}");
            assert_eq!(aniso_taps(dx, dy, 4), 4.min(n));
            let uv = Vec2::new(0.25, 0.5);
            let taps: Vec<(Vec2, f32)> = (0..n).map(|s| aniso_tap(uv, dx, dy, 256, s, n, 1)).collect();
            let mean = taps.iter().map(|t| t.0).sum::<Vec2>() / n as f32;
            assert!((mean - uv).length() < 1e-6, "{mean}");
            let h2 = 4f32.powf(taps[0].1 - ANISO_LOD_BIAS);
            assert!(taps.iter().all(|t| t.1 == taps[0].1));
            let (l1, l2) = ((ratio * width * 256.0).powi(2), (width * 256.0).powi(2));
            let spread = taps.iter().map(|t| ((t.0 - uv) * 256.0).dot(axis).powi(2)).sum::<f32>() / n as f32;
            let off_axis = taps.iter().map(|t| ((t.0 - uv) * 256.0).dot(across).abs()).fold(0.0, f32::max);
            assert!(off_axis < 1e-3, "{off_axis}");
            assert!(((spread + h2 / 4.0) / (l1 / 12.0) - 1.0).abs() < 1e-3, "ratio {ratio}: along");
            assert!(((h2 / 4.0) / (l2 / 12.0) - 1.0).abs() < 1e-3, "ratio {ratio}: across");
            let gaps: Vec<f32> = taps.windows(2).map(|w| (w[1].0 - w[0].0).length()).collect();
            assert!(gaps.iter().all(|g| (g - ratio * width / n as f32).abs() < 1e-6), "{gaps:?}");
        }
    }

    /// With `render.taps = 4` each piece is cut into 2 × 2 sub-boxes: the
    /// `4n` lookups are centred on the pixel, and, without GRID_LOD_BIAS,
    /// have the box's covariance along and across the axis (their spread
    /// plus each kernel's `h²/4`), to rounding (1e-3 relative). The
    /// footprints are whole multiples of their width, so the sub-boxes are
    /// square, as in the row test above.
    #[test]
    fn sub_boxes_have_the_boxs_covariance() {
        for (ratio, angle) in [(1.0f32, 0.3f32), (3.0, 0.0), (6.0, 0.7), (16.0, -1.3)] {
            let (axis, across) = (Vec2::from_angle(angle), Vec2::from_angle(angle).perp());
            // Twelve texels wide: each sub-box's LoD stays above the clamp.
            let width = 12.0 / 256.0;
            let (dx, dy) = (axis * ratio * width, across * width);
            let n = aniso_taps(dx, dy, 16);
            let uv = Vec2::new(0.25, 0.5);
            let taps: Vec<(Vec2, f32)> = (0..4 * n).map(|s| aniso_tap(uv, dx, dy, 256, s, n, 2)).collect();
            let mean = taps.iter().map(|t| t.0).sum::<Vec2>() / taps.len() as f32;
            assert!((mean - uv).length() < 1e-6, "{mean}");
            assert!(taps.iter().all(|t| t.1 == taps[0].1));
            let h2 = 4f32.powf(taps[0].1 - GRID_LOD_BIAS);
            let (l1, l2) = ((ratio * width * 256.0).powi(2), (width * 256.0).powi(2));
            let spread =
                |d: Vec2| taps.iter().map(|t| ((t.0 - uv) * 256.0).dot(d).powi(2)).sum::<f32>() / taps.len() as f32;
            assert!(((spread(axis) + h2 / 4.0) / (l1 / 12.0) - 1.0).abs() < 1e-3, "ratio {ratio}: along");
            assert!(((spread(across) + h2 / 4.0) / (l2 / 12.0) - 1.0).abs() < 1e-3, "ratio {ratio}: across");
        }
    }

    /// The L² distance between a grid of `along × across` lookups' kernels
    /// and the box they cover, over its minimum: each lookup's kernel is
    /// the quadratic B-spline of texel size `h` (a box of `h` convolved with
    /// the bilinear tent), separable, spaced `1` apart over a box of
    /// `along × across` texels. Returns the best `log2(h / h_var)`, `h_var`
    /// the variance-matched size `1/√3`, by a scan of 0.005 LoD steps; the
    /// integrals are Riemann sums over 4·10⁴ points per axis.
    fn l2_optimal_lod_offset(along: usize, across: usize) -> f64 {
        fn bspline(x: f64, h: f64) -> f64 {
            let t = x.abs() / h;
            let y = if t < 0.5 {
                0.75 - t * t
            } else if t < 1.5 {
                0.5 * (1.5 - t) * (1.5 - t)
            } else {
                0.0
            };
            y / h
        }
        // One axis: ‖R‖² and ⟨R, B⟩ of a row of n kernels R against the
        // box B of length n (‖B‖² = 1/n).
        let axis = |n: usize, h: f64| {
            let len = n as f64;
            let (lo, hi, m) = (-len / 2.0 - 2.0, len / 2.0 + 2.0, 40_000);
            let dx = (hi - lo) / m as f64;
            let (mut rr, mut rb) = (0.0, 0.0);
            for i in 0..m {
                let x = lo + (i as f64 + 0.5) * dx;
                let r = (0..n).map(|k| bspline(x - (k as f64 + 0.5 - len / 2.0), h)).sum::<f64>() / len;
                rr += r * r * dx;
                if x.abs() < len / 2.0 {
                    rb += r / len * dx;
                }
            }
            (rr, rb, 1.0 / len)
        };
        // ‖K − B‖² of the separable products.
        let distance = |h: f64| {
            let ((ra, ba, bba), (rc, bc, bbc)) = (axis(along, h), axis(across, h));
            ra * rc - 2.0 * ba * bc + bba * bbc
        };
        let h_var = 1.0 / 3f64.sqrt();
        (0..=120)
            .map(|i| -0.1 + 0.005 * i as f64)
            .min_by(|a, b| distance(h_var * a.exp2()).total_cmp(&distance(h_var * b.exp2())))
            .expect("a non-empty scan")
    }

    /// ANISO_LOD_BIAS is within 0.06 LoD of the L² optimum for one lookup
    /// (0.17) and for rows of 2, 4 and 8 (0.21–0.25), and GRID_LOD_BIAS is
    /// within 0.04 of it for the 2 × 2 grids per piece of
    /// `render.taps = 4` (rows of 1, 2, 4 and 8 pieces, two across:
    /// 0.26–0.32): so that one constant serves every count the footprint's
    /// shape gives.
    #[test]
    fn the_lod_bias_is_near_the_l2_optimum() {
        let rows = [(1, 1), (2, 1), (4, 1), (8, 1)].map(|(a, c)| (a, c, ANISO_LOD_BIAS, 0.06));
        let grids = [(2, 2), (4, 2), (8, 2), (16, 2)].map(|(a, c)| (a, c, GRID_LOD_BIAS, 0.04));
        for (along, across, bias, tol) in rows.into_iter().chain(grids) {
            let best = l2_optimal_lod_offset(along, across);
            eprintln!("{along} × {across} lookups: L² optimum {best:+.3} LoD from the variance match");
            assert!((best - bias as f64).abs() <= tol, "{along} × {across}: {best}");
            assert!(best > 0.1, "{along} × {across}: the optimum is coarser than the variance match: {best}");
        }
    }
}
