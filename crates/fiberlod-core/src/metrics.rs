//! Image metrics (MATH.md §8): MSE and relative MSE on linear radiance, and
//! NVIDIA ꟻLIP on LDR images tonemapped from the linear ones.
//!
//! Every method in one comparison must be tonemapped with one exposure,
//! taken from the reference with [`exposure_for`]; [`flip`] takes that
//! exposure as an argument rather than choosing one per image.
//!
//! ꟻLIP is computed by the `nv-flip` crate, which binds NVIDIA's C++ ꟻLIP
//! (LDR mode). It does take the pixels per degree of visual angle as a real
//! argument; [`DEFAULT_PPD`] is ꟻLIP's default of 67 (a 0.7 m wide 4K
//! monitor seen from 0.7 m). Reports must state the value used.

use std::path::Path;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::raster::{check_exposure, save_rgb8_png, Image};

/// ꟻLIP's default pixels per degree of visual angle.
pub const DEFAULT_PPD: f32 = 67.0;

// Keep ours in step with the library's.
const _: () = assert!(DEFAULT_PPD == nv_flip::DEFAULT_PIXELS_PER_DEGREE);

/// Pixels per chunk of the parallel sums: fixed, so the order of the `f64`
/// additions (and hence the result) does not depend on the thread count.
const SUM_CHUNK: usize = 4096;

/// Mean squared error on linear radiance: the mean over all pixels and all
/// three channels of `(test - reference)²`, accumulated in `f64`.
///
/// [`Error::Param`] if the sizes differ or the images are empty. Non-finite
/// pixels are not filtered: they make the result non-finite, as they should.
pub fn mse(test: &Image, reference: &Image) -> Result<f64> {
    check_pair(test, reference)?;
    let sum = chunked_sum(&test.data, &reference.data, |t, r| {
        let d = t.as_dvec3() - r.as_dvec3();
        d.dot(d)
    });
    Ok(sum / (3 * test.data.len()) as f64)
}

/// [`mse`] relative to the reference's mean square, `mse / mean(ref²)`
/// (mean over pixels and RGB), so that scenes of different brightness
/// compare. If the reference is all black (`mean(ref²) == 0`) the plain
/// [`mse`] is returned instead, which is 0 when the test image is black too.
pub fn rel_mse(test: &Image, reference: &Image) -> Result<f64> {
    let err = mse(test, reference)?;
    let ref_sq = mean_square(reference);
    if ref_sq == 0.0 {
        Ok(err)
    } else {
        Ok(err / ref_sq)
    }
}

/// `mean(img²)` over pixels and RGB: [`rel_mse`]'s normaliser.
pub fn mean_square(img: &Image) -> f64 {
    let sum = chunked_sum(&img.data, &img.data, |r, _| {
        let r = r.as_dvec3();
        r.dot(r)
    });
    sum / (3 * img.data.len().max(1)) as f64
}

/// The exposure of one comparison, taken from its reference: the one that
/// maps the 99th percentile of the reference's luminance to
/// [`EXPOSURE_WHITE`]. The headroom above it matters: mapping it to 1.0 would
/// clip any method that over-estimates a flat, bright reference (a coarse
/// LoD, back-lit) and make its ꟻLIP error vanish.
///
/// - Luminance is Rec. 709 / sRGB `Y = 0.2126 R + 0.7152 G + 0.0722 B` on the
///   linear values; negative values count as 0 and non-finite pixels are
///   ignored.
/// - The percentile is the nearest-rank one: the `ceil(0.99 n)`-th smallest
///   of the `n` values.
/// - If that percentile is 0 (more than 99 % of the pixels are black, e.g. a
///   thin object on black), the maximum luminance is used instead.
/// - If that is 0 too (an all-black or empty reference), or the exposure
///   would not be finite, the exposure is 1.
///
/// The result is always finite and positive.
pub fn exposure_for(reference: &Image) -> f32 {
    exposure_for_white(reference).map_or(1.0, |e| e * EXPOSURE_WHITE)
}

/// Where the reference's 99th-percentile luminance lands after tonemapping:
/// over-estimates of up to `1/0.7 − 1 ≈ 43%` stay unclipped.
pub const EXPOSURE_WHITE: f32 = 0.7;

fn exposure_for_white(reference: &Image) -> Option<f32> {
    let mut lum: Vec<f32> = reference
        .data
        .iter()
        .map(|v| 0.2126 * v.x + 0.7152 * v.y + 0.0722 * v.z)
        .filter(|y| y.is_finite())
        .map(|y| y.max(0.0))
        .collect();
    if lum.is_empty() {
        return None;
    }
    let n = lum.len();
    let rank = ((0.99 * n as f64).ceil() as usize).clamp(1, n);
    let (_, p99, _) = lum.select_nth_unstable_by(rank - 1, f32::total_cmp);
    let mut white = *p99;
    if white <= 0.0 {
        white = lum.iter().copied().fold(0.0, f32::max);
    }
    let exposure = 1.0 / white;
    (white > 0.0 && exposure.is_finite()).then_some(exposure)
}

/// A ꟻLIP comparison: the mean error and the per-pixel error map.
#[derive(Clone, Debug, PartialEq)]
pub struct FlipResult {
    /// Mean of `error_map` (ꟻLIP's recommended single number), computed in
    /// `f64`; the same value as the ꟻLIP tool's pooled mean.
    pub mean: f32,
    /// Per-pixel ꟻLIP error in `[0, 1]`, row-major, top row first.
    pub error_map: Vec<f32>,
    pub width: u32,
    pub height: u32,
}

impl FlipResult {
    /// The error map in ꟻLIP's magma colour map (the LUT shipped with ꟻLIP,
    /// via `nv_flip::magma_lut`), RGB8. Values are clamped to `[0, 1]` first:
    /// the LUT index wraps modulo 256, so out-of-range values must not reach it.
    pub fn error_map_rgb8(&self) -> Vec<u8> {
        let clamped: Vec<f32> =
            self.error_map.iter().map(|&e| if e.is_nan() { 1.0 } else { e.clamp(0.0, 1.0) }).collect();
        let map = nv_flip::FlipImageFloat::with_data(self.width, self.height, &clamped);
        map.apply_color_lut(&nv_flip::magma_lut()).to_vec()
    }

    /// Writes [`FlipResult::error_map_rgb8`] as an 8-bit PNG. Does not create
    /// missing directories.
    pub fn save_error_map_png(&self, path: &Path) -> Result<()> {
        let n = self.width as usize * self.height as usize;
        if self.error_map.len() != n {
            return Err(Error::param(
                "error_map",
                format!("holds {} values, but {}x{} needs {n}", self.error_map.len(), self.width, self.height),
            ));
        }
        if n == 0 || n.checked_mul(3).and_then(|b| u32::try_from(b).ok()).is_none() {
            return Err(Error::param("error_map", format!("cannot colour a {}x{} map", self.width, self.height)));
        }
        save_rgb8_png(path, self.width, self.height, &self.error_map_rgb8())
    }

    /// The mean error over the pixels where `mask` is set (0 when none is):
    /// with [`covered`], over the cloth rather than the whole frame.
    pub fn mean_over(&self, mask: &[bool]) -> f32 {
        let (s, n) = self
            .error_map
            .iter()
            .zip(mask)
            .filter(|(_, &k)| k)
            .fold((0.0f64, 0usize), |(s, n), (&v, _)| (s + f64::from(v), n + 1));
        if n == 0 {
            0.0
        } else {
            (s / n as f64) as f32
        }
    }
}

/// The pixels where either image has light: on a mesh scene, the cloth
/// rather than its black background.
pub fn covered(a: &Image, b: &Image) -> Vec<bool> {
    a.data.iter().zip(&b.data).map(|(x, y)| x.max_element() > 0.0 || y.max_element() > 0.0).collect()
}

/// ꟻLIP (LDR) of `test` against `reference`.
///
/// Both images are tonemapped with [`crate::raster::tonemap`] at the same
/// `exposure` (take it from the reference with [`exposure_for`]) and
/// quantised to sRGB 8 bits, exactly as their PNGs are written; ꟻLIP then
/// compares them at `ppd` pixels per degree ([`DEFAULT_PPD`] unless the
/// viewing set-up is known).
///
/// [`Error::Param`] if the sizes differ, the images are empty or too large
/// for ꟻLIP (more than `u32::MAX / 3` pixels), or `exposure` or `ppd` is not
/// finite and positive.
pub fn flip(test: &Image, reference: &Image, exposure: f32, ppd: f32) -> Result<FlipResult> {
    check_pair(test, reference)?;
    check_exposure(exposure)?;
    if !(ppd.is_finite() && ppd > 0.0) {
        return Err(Error::param("ppd", format!("pixels per degree must be finite and positive, got {ppd}")));
    }
    let (width, height) = (reference.width, reference.height);
    // nv-flip computes `width * height * 3` in u32.
    let fits = width.checked_mul(height).and_then(|n| n.checked_mul(3)).is_some();
    if !fits {
        return Err(Error::param("image", format!("{width}x{height} is too large for FLIP")));
    }
    let (ref8, test8) = rayon::join(|| reference.to_srgb8(exposure), || test.to_srgb8(exposure));
    let ref_img = nv_flip::FlipImageRgb8::with_data(width, height, &ref8);
    let test_img = nv_flip::FlipImageRgb8::with_data(width, height, &test8);
    let error_map = nv_flip::flip(ref_img, test_img, ppd).to_vec();
    let mean = (error_map.iter().map(|&e| f64::from(e)).sum::<f64>() / error_map.len() as f64) as f32;
    Ok(FlipResult { mean, error_map, width, height })
}

/// The ꟻLIP that a method exact up to the reference's noise would score:
/// `reference + stderr·z` (z ~ N(0, 1) per pixel and channel, drawn from
/// `seed`, floored at 0) against `reference`, averaged over [`covered`]
/// pixels. Its difference from the reference has the spread an exact
/// image's has from a Monte Carlo reference with that standard error, so a
/// ꟻLIP below this floor cannot be told from zero at this sample count.
///
/// [`Error::Param`] as [`flip`], or if `stderr` is not the reference's size.
pub fn noise_flip_floor(reference: &Image, stderr: &Image, exposure: f32, ppd: f32, seed: u64) -> Result<f32> {
    check_pair(stderr, reference)?;
    let mut state = seed;
    let mut noisy = reference.clone();
    for (p, se) in noisy.data.iter_mut().zip(&stderr.data) {
        let z = glam::Vec3::new(normal(&mut state), normal(&mut state), normal(&mut state));
        *p = (*p + *se * z).max(glam::Vec3::ZERO);
    }
    let f = flip(&noisy, reference, exposure, ppd)?;
    Ok(f.mean_over(&covered(&noisy, reference)))
}

/// A standard normal deviate (Box–Muller on two splitmix64 uniforms).
fn normal(state: &mut u64) -> f32 {
    let mut uniform = || ((crate::bake::splitmix(state) >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    let (u1, u2) = (uniform(), uniform());
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

/// Both images well formed, non-empty and of one size.
fn check_pair(test: &Image, reference: &Image) -> Result<()> {
    test.check_layout("test")?;
    reference.check_layout("reference")?;
    if (test.width, test.height) != (reference.width, reference.height) {
        return Err(Error::param(
            "test",
            format!(
                "size {}x{} differs from the reference's {}x{}",
                test.width, test.height, reference.width, reference.height
            ),
        ));
    }
    if test.data.is_empty() {
        return Err(Error::param("reference", format!("empty {}x{} image", reference.width, reference.height)));
    }
    Ok(())
}

/// `sum_i f(a_i, b_i)` in `f64`, in parallel over fixed chunks and then
/// summed in chunk order, so the result is deterministic.
fn chunked_sum(a: &[glam::Vec3], b: &[glam::Vec3], f: impl Fn(glam::Vec3, glam::Vec3) -> f64 + Sync) -> f64 {
    let partial: Vec<f64> = a
        .par_chunks(SUM_CHUNK)
        .zip(b.par_chunks(SUM_CHUNK))
        .map(|(ca, cb)| ca.iter().zip(cb).map(|(&x, &y)| f(x, y)).sum::<f64>())
        .collect();
    partial.iter().sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use std::path::PathBuf;

    /// xorshift64*: a tiny deterministic generator for test noise.
    struct Rng(u64);
    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
        }
        /// Uniform in [-1, 1).
        fn signed(&mut self) -> f32 {
            ((self.next_u64() >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        }
    }

    fn scene(w: u32, h: u32) -> Image {
        Image::from_fn(w, h, |x, y| {
            let u = x as f32 / w as f32;
            let v = y as f32 / h as f32;
            let stripes = 0.5 + 0.5 * (40.0 * u + 7.0 * v).sin();
            Vec3::new(0.8 * u, 0.3 + 0.4 * v, 0.1) * (0.2 + stripes)
        })
    }

    fn add_noise(img: &Image, sigma: f32, seed: u64) -> Image {
        let mut rng = Rng(seed);
        let mut out = img.clone();
        for v in &mut out.data {
            *v += Vec3::new(rng.signed(), rng.signed(), rng.signed()) * sigma;
            *v = v.max(Vec3::ZERO);
        }
        out
    }

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("fiberlod-metrics-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("create temp dir");
        dir
    }

    #[test]
    fn mse_of_identical_images_is_zero() {
        let a = scene(17, 9);
        assert_eq!(mse(&a, &a).expect("mse"), 0.0);
        assert_eq!(rel_mse(&a, &a).expect("rel_mse"), 0.0);
    }

    #[test]
    fn mse_matches_a_hand_value() {
        // 2x1 image; differences (1, 0, 0) and (0, 2, -3):
        // (1 + 0 + 0 + 0 + 4 + 9) / 6 = 14 / 6.
        let r = Image::from_fn(2, 1, |x, _| Vec3::splat(x as f32));
        let mut t = r.clone();
        t.data[0] += Vec3::new(1.0, 0.0, 0.0);
        t.data[1] += Vec3::new(0.0, 2.0, -3.0);
        let m = mse(&t, &r).expect("mse");
        assert!((m - 14.0 / 6.0).abs() < 1e-12, "{m}");
        // mean(ref²) = (0 + 0 + 0 + 1 + 1 + 1) / 6 = 0.5.
        let rel = rel_mse(&t, &r).expect("rel_mse");
        assert!((rel - 14.0 / 3.0).abs() < 1e-12, "{rel}");
    }

    #[test]
    fn mse_is_deterministic_on_large_images() {
        let a = scene(300, 200);
        let b = add_noise(&a, 0.1, 7);
        let m = mse(&b, &a).expect("mse");
        let serial: f64 =
            a.data.iter().zip(&b.data).map(|(x, y)| (x.as_dvec3() - y.as_dvec3()).length_squared()).sum::<f64>()
                / (3 * a.data.len()) as f64;
        assert!((m - serial).abs() <= 1e-12 * serial, "{m} vs {serial}");
        assert_eq!(m, mse(&b, &a).expect("mse again"));
    }

    #[test]
    fn rel_mse_is_scale_invariant() {
        let r = scene(32, 16);
        let t = add_noise(&r, 0.05, 3);
        let base = rel_mse(&t, &r).expect("rel_mse");
        assert!(base > 0.0);
        for s in [1e-3f32, 0.5, 4.0, 1e3] {
            let scale = |img: &Image| Image { data: img.data.iter().map(|v| *v * s).collect(), ..img.clone() };
            let scaled = rel_mse(&scale(&t), &scale(&r)).expect("rel_mse");
            assert!(((scaled - base) / base).abs() < 1e-5, "s = {s}: {scaled} vs {base}");
        }
    }

    #[test]
    fn rel_mse_against_black_is_mse() {
        let black = Image::new(4, 4);
        let t = Image::from_fn(4, 4, |_, _| Vec3::splat(0.5));
        assert_eq!(rel_mse(&t, &black).expect("rel"), 0.25);
        assert_eq!(rel_mse(&black, &black).expect("rel"), 0.0);
    }

    #[test]
    fn size_mismatch_errors() {
        let a = Image::new(4, 4);
        let b = Image::new(4, 5);
        for res in [mse(&a, &b), rel_mse(&a, &b)] {
            assert!(matches!(res, Err(Error::Param { .. })), "{res:?}");
        }
        assert!(matches!(flip(&a, &b, 1.0, DEFAULT_PPD), Err(Error::Param { .. })));
        let broken = Image { width: 4, height: 4, data: vec![Vec3::ZERO; 3] };
        assert!(matches!(mse(&broken, &a), Err(Error::Param { .. })));
        let empty = Image::new(0, 0);
        assert!(matches!(mse(&empty, &empty), Err(Error::Param { .. })));
        assert!(matches!(flip(&empty, &empty, 1.0, DEFAULT_PPD), Err(Error::Param { .. })));
    }

    #[test]
    fn flip_rejects_bad_parameters() {
        let a = scene(8, 8);
        for (e, p) in [(0.0, 67.0), (f32::NAN, 67.0), (1.0, 0.0), (1.0, f32::INFINITY)] {
            assert!(matches!(flip(&a, &a, e, p), Err(Error::Param { .. })));
        }
    }

    #[test]
    fn exposure_rules() {
        let black = Image::new(8, 8);
        let e = exposure_for(&black);
        assert_eq!(e, 1.0);
        assert!(e.is_finite());
        assert_eq!(exposure_for(&Image::new(0, 0)), 1.0);

        // 100 grey pixels of luminance 1..=100: the 99th percentile is 99.
        let ramp = Image::from_fn(10, 10, |x, y| Vec3::splat((y * 10 + x + 1) as f32));
        assert!((exposure_for(&ramp) - EXPOSURE_WHITE / 99.0).abs() < 1e-7);

        // One lit pixel on black: fall back to the maximum.
        let mut dot = Image::new(20, 20);
        dot.set(3, 4, Vec3::new(0.0, 2.0, 0.0));
        assert!((exposure_for(&dot) - EXPOSURE_WHITE / (0.7152 * 2.0)).abs() < 1e-5);

        // Non-finite and negative pixels are ignored.
        let mut odd = Image::from_fn(10, 10, |_, _| Vec3::splat(0.5));
        odd.set(0, 0, Vec3::splat(f32::NAN));
        odd.set(1, 0, Vec3::splat(f32::INFINITY));
        odd.set(2, 0, Vec3::splat(-5.0));
        assert!((exposure_for(&odd) - 2.0 * EXPOSURE_WHITE).abs() < 1e-5);
        let mut denormal = Image::new(4, 4);
        denormal.data.fill(Vec3::splat(1e-45));
        assert!(exposure_for(&denormal).is_finite());
    }

    #[test]
    fn flip_of_identical_images_is_zero() {
        let a = scene(64, 48);
        let r = flip(&a, &a, exposure_for(&a), DEFAULT_PPD).expect("flip");
        assert!(r.mean < 1e-6, "{}", r.mean);
        assert!(r.error_map.iter().all(|&e| e.abs() < 1e-6));
    }

    #[test]
    fn flip_mean_over_the_covered_pixels() {
        let mut r = Image::new(3, 1);
        r.data[0] = Vec3::splat(2.0);
        let mut t = Image::new(3, 1);
        t.data[1] = Vec3::new(0.0, 0.5, 0.0);
        let mask = covered(&t, &r);
        assert_eq!(mask, vec![true, true, false]);
        let f = FlipResult { mean: 0.3, error_map: vec![0.5, 0.3, 0.1], width: 3, height: 1 };
        assert!((f.mean_over(&mask) - 0.4).abs() < 1e-6);
        assert_eq!(f.mean_over(&[false; 3]), 0.0);
    }

    /// The floor is 0 without noise, grows with the standard error, and
    /// repeats for one seed. Its draws are standard normal: mean within
    /// 4σ/√n = 0.009 of 0 and variance within 0.03 of 1 over 2·10⁵ draws
    /// (the variance of a sample variance is 2/n, so 0.03 is 10σ).
    #[test]
    fn noise_flip_floor_grows_with_the_standard_error() {
        let r = scene(64, 48);
        let ex = exposure_for(&r);
        let zero = Image::new(64, 48);
        assert_eq!(noise_flip_floor(&r, &zero, ex, DEFAULT_PPD, 1).expect("floor"), 0.0);
        let se = |k: f32| {
            let mut s = r.clone();
            s.data.iter_mut().for_each(|p| *p *= k);
            s
        };
        let small = noise_flip_floor(&r, &se(0.02), ex, DEFAULT_PPD, 1).expect("floor");
        let large = noise_flip_floor(&r, &se(0.2), ex, DEFAULT_PPD, 1).expect("floor");
        assert!(0.0 < small && small < large, "{small} {large}");
        assert_eq!(large, noise_flip_floor(&r, &se(0.2), ex, DEFAULT_PPD, 1).expect("floor"));
        assert!(noise_flip_floor(&r, &Image::new(8, 8), ex, DEFAULT_PPD, 1).is_err());
        let mut state = 7;
        let z: Vec<f64> = (0..200_000).map(|_| f64::from(normal(&mut state))).collect();
        let mean = z.iter().sum::<f64>() / z.len() as f64;
        let var = z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / z.len() as f64;
        assert!(mean.abs() < 0.009 && (var - 1.0).abs() < 0.03, "{mean} {var}");
    }

    #[test]
    fn flip_grows_with_noise() {
        let reference = scene(96, 64);
        let exposure = exposure_for(&reference);
        let mut last = 0.0;
        for (i, sigma) in [0.01, 0.05, 0.2].into_iter().enumerate() {
            let test = add_noise(&reference, sigma, 0x9E37_79B9 + i as u64);
            let r = flip(&test, &reference, exposure, DEFAULT_PPD).expect("flip");
            assert!(r.mean > last, "sigma {sigma}: {} after {last}", r.mean);
            assert_eq!((r.width, r.height), (96, 64));
            assert_eq!(r.error_map.len(), 96 * 64);
            assert!(r.error_map.iter().all(|e| (0.0..=1.0).contains(e)));
            let mean = r.error_map.iter().map(|&e| f64::from(e)).sum::<f64>() / r.error_map.len() as f64;
            assert!((f64::from(r.mean) - mean).abs() < 1e-6);
            last = r.mean;
        }
    }

    #[test]
    fn flip_uses_pixels_per_degree() {
        // Fine noise is less visible from further away (fewer degrees per
        // pixel, i.e. more pixels per degree).
        let reference = scene(64, 64);
        let test = add_noise(&reference, 0.1, 11);
        let e = exposure_for(&reference);
        let near = flip(&test, &reference, e, 10.0).expect("flip");
        let far = flip(&test, &reference, e, 200.0).expect("flip");
        assert!(near.mean != far.mean);
        assert!(far.mean < near.mean, "{} vs {}", far.mean, near.mean);
    }

    #[test]
    fn flip_handles_tiny_images() {
        let a = Image::from_fn(1, 1, |_, _| Vec3::splat(0.5));
        let b = Image::from_fn(1, 1, |_, _| Vec3::splat(0.1));
        let r = flip(&a, &b, 1.0, DEFAULT_PPD).expect("flip");
        assert_eq!(r.error_map.len(), 1);
        assert!((0.0..=1.0).contains(&r.mean) && r.mean > 0.0, "{}", r.mean);
    }

    #[test]
    fn error_map_png() {
        let dir = temp_dir("errmap");
        let reference = scene(16, 8);
        let test = add_noise(&reference, 0.2, 5);
        let r = flip(&test, &reference, 1.0, DEFAULT_PPD).expect("flip");
        let path = dir.join("err.png");
        r.save_error_map_png(&path).expect("save");
        let png = image::open(&path).expect("open").into_rgb8();
        assert_eq!(png.dimensions(), (16, 8));

        // Magma: 0 is near black, 1 is a light yellow-white.
        let ends = FlipResult { mean: 0.5, error_map: vec![0.0, 1.0, 7.0], width: 3, height: 1 };
        ends.save_error_map_png(&path).expect("save");
        let png = image::open(&path).expect("open").into_rgb8();
        let lo = png.get_pixel(0, 0).0;
        let hi = png.get_pixel(1, 0).0;
        assert!(lo.iter().all(|&c| c < 20), "{lo:?}");
        assert!(hi[0] > 230 && hi[1] > 200, "{hi:?}");
        assert_eq!(png.get_pixel(2, 0).0, hi, "values above 1 clamp");

        let missing = dir.join("no-such-dir").join("err.png");
        let err = r.save_error_map_png(&missing).unwrap_err();
        assert!(matches!(err, Error::Io { .. }));
        assert!(err.to_string().contains("no-such-dir"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
