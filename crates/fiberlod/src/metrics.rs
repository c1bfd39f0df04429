//! Image metrics on linear radiance (MATH.md §8): MSE, relative MSE, and the
//! one exposure of a comparison. ꟻLIP lives in `fiberlod-eval`, which binds
//! NVIDIA's implementation; this crate has no C++ dependency.
//!
//! Every method in one comparison must be tonemapped with one exposure,
//! taken from the reference with [`exposure_for`].

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::image::Image;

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

/// Both images well formed, non-empty and of one size.
pub fn check_pair(test: &Image, reference: &Image) -> Result<()> {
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

    use crate::rng::SplitMix64 as Rng;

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
        let broken = Image { width: 4, height: 4, data: vec![Vec3::ZERO; 3] };
        assert!(matches!(mse(&broken, &a), Err(Error::Param { .. })));
        let empty = Image::new(0, 0);
        assert!(matches!(mse(&empty, &empty), Err(Error::Param { .. })));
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
}
