//! ꟻLIP (MATH.md §8): NVIDIA's FLIP on LDR images tonemapped from the linear
//! ones, through the `nv-flip` crate (NVIDIA's C++ ꟻLIP, LDR mode), and the
//! ꟻLIP floor of a noisy reference. MSE, relative MSE and the exposure rule
//! are the library's ([`fiberlod::metrics`]), re-exported here.
//!
//! [`flip`] takes the comparison's exposure as an argument rather than
//! choosing one per image. It takes the pixels per degree of visual angle as
//! a real argument; [`DEFAULT_PPD`] is ꟻLIP's default of 67 (a 0.7 m wide 4K
//! monitor seen from 0.7 m). Reports must state the value used.

use std::path::Path;

use fiberlod::image::{check_exposure, save_rgb8_png, Image};
pub use fiberlod::metrics::{check_pair, exposure_for, mean_square, mse, rel_mse, EXPOSURE_WHITE};
use fiberlod::rng::SplitMix64;
use fiberlod::{Error, Result};

/// ꟻLIP's default pixels per degree of visual angle.
pub const DEFAULT_PPD: f32 = 67.0;

/// The viewing conditions ꟻLIP is evaluated at: from a phone at arm's
/// length (about 1 pixel per degree is far below any display) to a print
/// under a loupe. Outside it ꟻLIP's filters degenerate (NaN below 1e-3).
pub const PPD_RANGE: std::ops::RangeInclusive<f32> = 1.0..=1000.0;

// Keep ours in step with the library's.
const _: () = assert!(DEFAULT_PPD == nv_flip::DEFAULT_PIXELS_PER_DEGREE);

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
/// Both images are tonemapped with [`fiberlod::image::tonemap`] at the same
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
    if !PPD_RANGE.contains(&ppd) {
        return Err(Error::param("ppd", format!("pixels per degree must be within {PPD_RANGE:?}, got {ppd}")));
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
    let mut rng = SplitMix64::new(seed);
    let mut noisy = reference.clone();
    for (p, se) in noisy.data.iter_mut().zip(&stderr.data) {
        let z = glam::Vec3::new(rng.normal(), rng.normal(), rng.normal());
        *p = (*p + *se * z).max(glam::Vec3::ZERO);
    }
    let f = flip(&noisy, reference, exposure, ppd)?;
    Ok(f.mean_over(&covered(&noisy, reference)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use std::path::PathBuf;

    use fiberlod::rng::SplitMix64 as Rng;

    fn scene(w: u32, h: u32) -> Image {
        Image::from_fn(w, h, |x, y| {
            let u = x as f32 / w as f32;
            let v = y as f32 / h as f32;
            let stripes = 0.5 + 0.5 * (40.0 * u + 7.0 * v).sin();
            Vec3::new(0.8 * u, 0.3 + 0.4 * v, 0.1) * (0.2 + stripes)
        })
    }

    fn add_noise(img: &Image, sigma: f32, seed: u64) -> Image {
        let mut rng = Rng::new(seed);
        let mut out = img.clone();
        for v in &mut out.data {
            *v += Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)) * sigma;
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
    fn flip_refuses_mismatched_and_empty_images() {
        let (a, b) = (Image::new(4, 4), Image::new(4, 5));
        assert!(matches!(flip(&a, &b, 1.0, DEFAULT_PPD), Err(Error::Param { .. })));
        let empty = Image::new(0, 0);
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
