//! Linear images: MSE and relative MSE (`fiberlod::metrics`), ꟻLIP (as
//! `fiberlod_eval::metrics::flip` computes it, through the same `nv-flip`
//! crate), the exposure rule, the tonemap, and EXR/PNG files — what
//! `fiberlod diff` and `fiberlod render-ortho` print and write.

use std::path::PathBuf;

use fiberlod::metrics;
use fiberlod::Image;
use numpy::PyArrayDyn;
use pyo3::prelude::*;
use pyo3::IntoPyObjectExt;

use crate::args::{image_arg, image_to_numpy, to_numpy};
use crate::errors::{value_err, OrPy};

/// ꟻLIP's default pixels per degree (`fiberlod_eval::metrics::DEFAULT_PPD`,
/// `nv_flip::DEFAULT_PIXELS_PER_DEGREE`).
pub const DEFAULT_PPD: f32 = 67.0;
const _: () = assert!(DEFAULT_PPD == nv_flip::DEFAULT_PIXELS_PER_DEGREE);

/// The viewing conditions ꟻLIP is evaluated at
/// (`fiberlod_eval::metrics::PPD_RANGE`).
pub const PPD_RANGE: std::ops::RangeInclusive<f32> = 1.0..=1000.0;

/// The two images of a comparison, checked as `fiberlod diff` checks its
/// two EXRs (finite pixels, one size), naming the arguments.
fn pair(test: &Bound<'_, PyAny>, reference: &Bound<'_, PyAny>) -> PyResult<(Image, Image)> {
    let t = image_arg(test, "test", true)?;
    let r = image_arg(reference, "reference", true)?;
    if (t.width, t.height) != (r.width, r.height) {
        return Err(value_err(format!(
            "test is {}×{} but the reference is {}×{}",
            t.width, t.height, r.width, r.height
        )));
    }
    Ok((t, r))
}

/// Relative MSE on linear radiance, ``MSE / mean(reference²)`` over pixels
/// and RGB, summed in f64 (``fiberlod.metrics::rel_mse``; the plain MSE if
/// the reference is black): ``fiberlod diff``'s "relative MSE". Both are
/// (H, W, 3) arrays of finite values and one size.
#[pyfunction]
pub fn rel_mse(py: Python<'_>, test: &Bound<'_, PyAny>, reference: &Bound<'_, PyAny>) -> PyResult<f64> {
    let (t, r) = pair(test, reference)?;
    py.detach(|| metrics::rel_mse(&t, &r)).py()
}

/// Mean squared error on linear radiance over pixels and RGB, in f64
/// (``fiberlod.metrics::mse``): ``fiberlod diff``'s "MSE".
#[pyfunction]
pub fn mse(py: Python<'_>, test: &Bound<'_, PyAny>, reference: &Bound<'_, PyAny>) -> PyResult<f64> {
    let (t, r) = pair(test, reference)?;
    py.detach(|| metrics::mse(&t, &r)).py()
}

/// The exposure of a comparison, from its reference
/// (``fiberlod.metrics::exposure_for``): the one that maps the reference's
/// 99th-percentile luminance to 0.7. Every image of one comparison is
/// tonemapped with it; ``flip`` and ``save_image`` use it by default.
#[pyfunction]
pub fn exposure_for(reference: &Bound<'_, PyAny>) -> PyResult<f32> {
    Ok(metrics::exposure_for(&image_arg(reference, "reference", true)?))
}

fn exposure_arg(exposure: Option<f32>, reference: &Image) -> PyResult<f32> {
    let e = exposure.unwrap_or_else(|| metrics::exposure_for(reference));
    fiberlod::image::check_exposure(e).py()?;
    Ok(e)
}

/// Mean ꟻLIP (NVIDIA's FLIP, LDR mode) of ``test`` against ``reference``,
/// as ``fiberlod diff`` and ``render-ortho`` score (``fiberlod_eval::metrics::flip``):
/// both images tonemapped with one ``exposure`` (default: ``exposure_for(reference)``),
/// quantised to sRGB 8 bits, compared at ``ppd`` pixels per degree
/// (1..=1000; 67 is ꟻLIP's default). Returns the mean (0 = identical), or
/// ``(mean, error_map)`` with the (H, W) float32 per-pixel error in [0, 1]
/// when ``return_map=True``.
#[pyfunction]
#[pyo3(signature = (test, reference, exposure = None, ppd = DEFAULT_PPD, *, return_map = false))]
#[pyo3(text_signature = "(test, reference, exposure=None, ppd=67.0, *, return_map=False)")]
pub fn flip<'py>(
    py: Python<'py>,
    test: &Bound<'py, PyAny>,
    reference: &Bound<'py, PyAny>,
    exposure: Option<f32>,
    ppd: f32,
    return_map: bool,
) -> PyResult<Bound<'py, PyAny>> {
    // `fiberlod diff` checks --ppd first.
    if !PPD_RANGE.contains(&ppd) {
        return Err(value_err(format!("ppd {ppd}: must be within {PPD_RANGE:?} pixels per degree")));
    }
    let (t, r) = pair(test, reference)?;
    let exposure = exposure_arg(exposure, &r)?;
    let (width, height) = (r.width, r.height);
    // nv-flip computes `width * height * 3` in u32.
    if width.checked_mul(height).and_then(|n| n.checked_mul(3)).is_none() {
        return Err(value_err(format!("test: {width}x{height} is too large for FLIP")));
    }
    // The body of `fiberlod_eval::metrics::flip` (that crate pulls in wgpu).
    let (mean, map) = py.detach(|| {
        let (ref8, test8) = (r.to_srgb8(exposure), t.to_srgb8(exposure));
        let ref_img = nv_flip::FlipImageRgb8::with_data(width, height, &ref8);
        let test_img = nv_flip::FlipImageRgb8::with_data(width, height, &test8);
        let map = nv_flip::flip(ref_img, test_img, ppd).to_vec();
        let mean = (map.iter().map(|&e| f64::from(e)).sum::<f64>() / map.len() as f64) as f32;
        (mean, map)
    });
    if return_map {
        let map = to_numpy(py, map, &[height as usize, width as usize])?;
        (mean, map).into_bound_py_any(py)
    } else {
        mean.into_bound_py_any(py)
    }
}

/// The image as it is shown and saved: ``x · exposure``, clamped to
/// [0, 1], the sRGB curve, 8 bits (``fiberlod.image::tonemap``). The
/// exposure defaults to ``exposure_for(image)``; NaN shows as 0. Returns
/// (H, W, 3) uint8.
#[pyfunction]
#[pyo3(signature = (image, exposure = None))]
pub fn to_srgb8<'py>(
    py: Python<'py>,
    image: &Bound<'py, PyAny>,
    exposure: Option<f32>,
) -> PyResult<Bound<'py, PyArrayDyn<u8>>> {
    let img = image_arg(image, "image", false)?;
    let e = exposure_arg(exposure, &img)?;
    to_numpy(py, img.to_srgb8(e), &[img.height as usize, img.width as usize, 3])
}

/// Writes an (H, W, 3) linear image by extension, whole or not at all:
/// .exr as linear float RGB (``Image::save_exr``), .png as 8-bit sRGB
/// tonemapped at ``exposure`` (default ``exposure_for(image)``;
/// ``Image::save_png``) — the two files ``fiberlod render-ortho`` writes
/// (it takes the PNG's exposure from the reference: pass
/// ``exposure_for(reference)`` to match). Values are written as they are,
/// NaN and infinities included (the tonemap shows NaN as 0). Folders are
/// not created.
#[pyfunction]
#[pyo3(signature = (path, image, exposure = None))]
pub fn save_image(py: Python<'_>, path: PathBuf, image: &Bound<'_, PyAny>, exposure: Option<f32>) -> PyResult<()> {
    let img = image_arg(image, "image", false)?;
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    match ext.as_str() {
        "exr" => py.detach(|| img.save_exr(&path)).py(),
        "png" => {
            let e = exposure_arg(exposure, &img)?;
            py.detach(|| img.save_png(&path, e)).py()
        }
        _ => Err(value_err(format!(
            "{}: unknown image extension{} (expected .exr or .png)",
            path.display(),
            if ext.is_empty() { String::new() } else { format!(" '.{ext}'") }
        ))),
    }
}

/// Reads a linear OpenEXR image's RGB channels (``Image::load_exr``; alpha
/// is dropped), e.g. what ``fiberlod render-ortho`` or ``render`` wrote.
/// Returns (H, W, 3) float32.
#[pyfunction]
pub fn load_image(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyArrayDyn<f32>>> {
    let img = py.detach(|| Image::load_exr(&path)).py()?;
    image_to_numpy(py, &img)
}
