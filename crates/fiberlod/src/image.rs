//! Linear RGB float images, their EXR/PNG files, and the one tonemap that
//! turns linear radiance into display values (MATH.md §8, EVALUATION.md
//! "Outputs").
//!
//! # The tonemap
//!
//! [`tonemap`] is deliberately the plainest one there is: multiply by the
//! exposure, clamp to `[0, 1]`, apply the sRGB OETF. No filmic curve, no
//! white point: ꟻLIP's LDR mode expects exactly such "exposure and clamp"
//! images, and every method in a comparison is shown with the same exposure
//! (taken from the reference, see [`crate::metrics::exposure_for`]), so any
//! curve would only hide differences. NaN maps to 0 and `+inf` to 1, so a
//! broken pixel is visible but cannot poison the 8-bit output.

use std::path::Path;

use glam::Vec3;
use image::codecs::openexr::OpenExrEncoder;
use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, ImageEncoder, ImageError, ImageFormat, ImageReader};
use rayon::prelude::*;

use crate::error::{Error, Result};

/// Pad colour of [`tile_rgb8`] sheets: white, so that it stays distinct
/// from the black backgrounds of renders.
pub const TILE_PAD_RGB8: [u8; 3] = [255, 255, 255];

/// A linear RGB image: row-major, top row first, one [`Vec3`] of linear
/// radiance per pixel.
///
/// The fields are public; functions that read the pixels as a whole check
/// that `data.len() == width * height` and return [`Error::Param`] if not.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width·height` pixels, row-major, top row first.
    pub data: Vec<Vec3>,
}

impl Image {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Self {
        Image { width, height, data: vec![Vec3::ZERO; pixel_count(width, height)] }
    }

    /// An image whose pixel `(x, y)` is `f(x, y)`; rows are computed in
    /// parallel.
    pub fn from_fn(width: u32, height: u32, f: impl Fn(u32, u32) -> Vec3 + Sync) -> Self {
        let mut img = Image::new(width, height);
        if width > 0 {
            img.data.par_chunks_mut(width as usize).enumerate().for_each(|(y, row)| {
                for (x, px) in row.iter_mut().enumerate() {
                    // x < width and y < height, both of which are u32.
                    *px = f(x as u32, y as u32);
                }
            });
        }
        img
    }

    /// The pixel at `(x, y)`.
    ///
    /// # Panics
    ///
    /// If `(x, y)` lies outside the image.
    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.data[self.index(x, y)]
    }

    /// Sets the pixel at `(x, y)`.
    ///
    /// # Panics
    ///
    /// If `(x, y)` lies outside the image.
    pub fn set(&mut self, x: u32, y: u32, v: Vec3) {
        let i = self.index(x, y);
        self.data[i] = v;
    }

    fn index(&self, x: u32, y: u32) -> usize {
        assert!(x < self.width && y < self.height, "pixel ({x}, {y}) outside a {}x{} image", self.width, self.height);
        y as usize * self.width as usize + x as usize
    }

    /// The `factor`× smaller image whose pixel `(x, y)` is the mean of the
    /// `factor × factor` block of pixels it covers: supersampling's box
    /// resolve, the CPU twin of `fiberlod-wgpu`'s `ssaa.wgsl`, summing in
    /// the same order (rows, then columns, in `f32`). The size must divide.
    pub fn downsample(&self, factor: u32) -> Result<Image> {
        self.check_layout("image")?;
        if factor == 0 || !self.width.is_multiple_of(factor) || !self.height.is_multiple_of(factor) {
            return Err(Error::param(
                "factor",
                format!("{factor} must be positive and divide the {}x{} image", self.width, self.height),
            ));
        }
        let (w, f) = (self.width as usize, factor as usize);
        Ok(Image::from_fn(self.width / factor, self.height / factor, |x, y| {
            let mut sum = Vec3::ZERO;
            for j in 0..f {
                let row = (y as usize * f + j) * w + x as usize * f;
                for v in &self.data[row..row + f] {
                    sum += *v;
                }
            }
            sum / (f * f) as f32
        }))
    }

    /// Mean over all pixels, accumulated in `f64`; zero for an empty image.
    pub fn mean(&self) -> Vec3 {
        if self.data.is_empty() {
            return Vec3::ZERO;
        }
        let mut sum = [0.0f64; 3];
        for v in &self.data {
            sum[0] += f64::from(v.x);
            sum[1] += f64::from(v.y);
            sum[2] += f64::from(v.z);
        }
        let n = self.data.len() as f64;
        Vec3::new((sum[0] / n) as f32, (sum[1] / n) as f32, (sum[2] / n) as f32)
    }

    /// Checks that `data` holds exactly `width * height` pixels.
    pub(crate) fn check_layout(&self, name: &str) -> Result<()> {
        let expected = pixel_count(self.width, self.height);
        if self.data.len() != expected {
            return Err(Error::param(
                name,
                format!(
                    "image data holds {} pixels, but {}x{} needs {expected}",
                    self.data.len(),
                    self.width,
                    self.height
                ),
            ));
        }
        Ok(())
    }

    /// The first pixel (in row order) with a NaN or infinite channel, as
    /// `(x, y, "NaN" | "infinite")`.
    pub fn first_non_finite(&self) -> Option<(u32, u32, &'static str)> {
        let i = self.data.iter().position(|v| !v.is_finite())?;
        let w = self.width.max(1) as usize;
        Some(((i % w) as u32, (i / w) as u32, if self.data[i].is_nan() { "NaN" } else { "infinite" }))
    }

    /// Writes a linear 32-bit float RGB OpenEXR file (no alpha), whole or
    /// not at all ([`crate::fs::write_atomic`]). Does not create missing
    /// directories.
    pub fn save_exr(&self, path: &Path) -> Result<()> {
        crate::fs::write_atomic(path, &self.encode_exr(path)?)
    }

    /// The image as the bytes of a linear 32-bit float RGB OpenEXR file;
    /// `path` only names it in errors.
    pub fn encode_exr(&self, path: &Path) -> Result<Vec<u8>> {
        self.check_layout("image")?;
        check_nonempty(path, self.width, self.height)?;
        let bytes: Vec<u8> = self
            .data
            .iter()
            .flat_map(|v| v.to_array())
            // The encoder reads the buffer as native-endian f32s.
            .flat_map(f32::to_ne_bytes)
            .collect();
        let mut out = std::io::Cursor::new(Vec::new());
        OpenExrEncoder::new(&mut out)
            .write_image(&bytes, self.width, self.height, ExtendedColorType::Rgb32F)
            .map_err(|e| Error::format(path, format!("cannot encode the EXR: {e}")))?;
        Ok(out.into_inner())
    }

    /// Reads an OpenEXR file's RGB channels as linear floats; an alpha
    /// channel, if present, is dropped.
    pub fn load_exr(path: &Path) -> Result<Self> {
        let bytes = crate::fs::read_regular(path, crate::fs::MAX_INPUT)?;
        let mut reader = ImageReader::new(std::io::Cursor::new(bytes));
        reader.set_format(ImageFormat::OpenExr);
        let rgb = reader.decode().map_err(|e| image_error(path, e))?.into_rgb32f();
        let (width, height) = rgb.dimensions();
        let data = rgb.as_raw().chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
        let img = Image { width, height, data };
        img.check_layout("image").map_err(|e| Error::format(path, e.to_string()))?;
        Ok(img)
    }

    /// Writes the image tonemapped with [`tonemap`] as an 8-bit sRGB PNG.
    /// `exposure` must be finite and positive. Does not create missing
    /// directories.
    pub fn save_png(&self, path: &Path, exposure: f32) -> Result<()> {
        crate::fs::write_atomic(path, &self.encode_png(path, exposure)?)
    }

    /// The bytes of [`Image::save_png`]'s file; `path` only names it in errors.
    pub fn encode_png(&self, path: &Path, exposure: f32) -> Result<Vec<u8>> {
        self.check_layout("image")?;
        check_exposure(exposure)?;
        encode_rgb8_png(path, self.width, self.height, &self.to_srgb8(exposure))
    }

    /// The image tonemapped with [`tonemap`] and quantised to 8 bits
    /// (rounded to nearest): 3 bytes per pixel, row-major, top row first.
    pub fn to_srgb8(&self, exposure: f32) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.data.len() * 3);
        for &v in &self.data {
            let t = tonemap(v, exposure);
            out.extend(t.to_array().map(quantise8));
        }
        out
    }
}

/// Linear radiance to a display value in `[0, 1]`: `x * exposure`, clamped
/// to `[0, 1]`, then the sRGB OETF ([`linear_to_srgb`]), per channel. NaN
/// becomes 0. See the module documentation for why it is this plain.
pub fn tonemap(v: Vec3, exposure: f32) -> Vec3 {
    let map = |x: f32| {
        let y = x * exposure;
        if y.is_nan() {
            0.0
        } else {
            linear_to_srgb(y.clamp(0.0, 1.0))
        }
    };
    Vec3::new(map(v.x), map(v.y), map(v.z))
}

/// The sRGB OETF (IEC 61966-2-1) for `x` in `[0, 1]`; exactly 1 at 1 (the
/// formula gives 1 - 6e-8 in `f32`).
pub fn linear_to_srgb(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else if x == 1.0 {
        1.0
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// The inverse of [`linear_to_srgb`].
pub fn srgb_to_linear(x: f32) -> f32 {
    if x <= 0.040_45 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

/// Lays RGB8 images (`(width, height, bytes)`) out in a grid of `columns`
/// columns, left to right then top to bottom, for figure sheets. Every cell
/// is as large as the largest image; each image sits in the top-left corner
/// of its cell; `pad` pixels of [`TILE_PAD_RGB8`] separate the cells and
/// surround the sheet. `columns == 0` puts all images in one row (an
/// hstack). No images give an empty `0 x 0` sheet.
///
/// Returns `(width, height, bytes)`; [`Error::Param`] if an image's byte
/// count is not `3 * width * height` or the sheet would be too large.
pub fn tile_rgb8(images: &[(u32, u32, Vec<u8>)], columns: u32, pad: u32) -> Result<(u32, u32, Vec<u8>)> {
    if images.is_empty() {
        return Ok((0, 0, Vec::new()));
    }
    for (i, (w, h, bytes)) in images.iter().enumerate() {
        let expected = pixel_count(*w, *h).checked_mul(3);
        if expected != Some(bytes.len()) {
            return Err(Error::param(
                format!("images[{i}]"),
                format!("{} bytes, but RGB8 {w}x{h} needs 3*{w}*{h}", bytes.len()),
            ));
        }
    }
    let n = images.len();
    let cols = if columns == 0 { n } else { (columns as usize).min(n) };
    let rows = n.div_ceil(cols);
    let cell_w = images.iter().map(|i| i.0 as usize).max().unwrap_or(0);
    let cell_h = images.iter().map(|i| i.1 as usize).max().unwrap_or(0);
    let pad = pad as usize;
    let too_large = || Error::param("tile_rgb8", "the sheet would be too large");
    let extent = |cells: usize, cell: usize| -> Option<u32> {
        let total = cells.checked_mul(cell)?.checked_add((cells + 1).checked_mul(pad)?)?;
        u32::try_from(total).ok()
    };
    let width = extent(cols, cell_w).ok_or_else(too_large)?;
    let height = extent(rows, cell_h).ok_or_else(too_large)?;
    let len = pixel_count(width, height).checked_mul(3).ok_or_else(too_large)?;
    let mut out: Vec<u8> = TILE_PAD_RGB8.iter().copied().cycle().take(len).collect();
    let stride = width as usize * 3;
    for (i, (w, _, bytes)) in images.iter().enumerate() {
        let x0 = pad + (i % cols) * (cell_w + pad);
        let y0 = pad + (i / cols) * (cell_h + pad);
        let row_bytes = *w as usize * 3;
        if row_bytes == 0 {
            continue;
        }
        for (y, src) in bytes.chunks_exact(row_bytes).enumerate() {
            let start = (y0 + y) * stride + x0 * 3;
            out[start..start + row_bytes].copy_from_slice(src);
        }
    }
    Ok((width, height, out))
}

/// Writes tightly packed RGB8 bytes (row-major, top row first) as a PNG.
/// Does not create missing directories.
pub fn save_rgb8_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<()> {
    crate::fs::write_atomic(path, &encode_rgb8_png(path, width, height, rgb)?)
}

/// The bytes of [`save_rgb8_png`]'s file; `path` only names it in errors.
pub fn encode_rgb8_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>> {
    let expected = pixel_count(width, height).checked_mul(3);
    if expected != Some(rgb.len()) {
        return Err(Error::param(
            "rgb",
            format!("{} bytes, but RGB8 {width}x{height} needs 3*{width}*{height}", rgb.len()),
        ));
    }
    check_nonempty(path, width, height)?;
    let mut out = std::io::Cursor::new(Vec::new());
    PngEncoder::new(&mut out)
        .write_image(rgb, width, height, ExtendedColorType::Rgb8)
        .map_err(|e| Error::format(path, format!("cannot encode the PNG: {e}")))?;
    Ok(out.into_inner())
}

/// Number of pixels of a `width x height` image.
pub(crate) fn pixel_count(width: u32, height: u32) -> usize {
    width as usize * height as usize
}

/// Exposures must be finite and positive.
pub fn check_exposure(exposure: f32) -> Result<()> {
    if !(exposure.is_finite() && exposure > 0.0) {
        return Err(Error::param("exposure", format!("must be finite and positive, got {exposure}")));
    }
    Ok(())
}

/// Image files cannot be empty.
fn check_nonempty(path: &Path, width: u32, height: u32) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::param(path.display().to_string(), format!("cannot write an empty {width}x{height} image")));
    }
    Ok(())
}

/// I/O failures stay I/O errors; anything else the codec says is a format
/// error. Both name the path.
fn image_error(path: &Path, e: ImageError) -> Error {
    match e {
        ImageError::IoError(io) => Error::io(path, io),
        other => Error::format(path, other.to_string()),
    }
}

/// `[0, 1]` to 8 bits, rounded to nearest.
fn quantise8(x: f32) -> u8 {
    // `as` saturates, and NaN (which tonemap never returns) would give 0.
    (x * 255.0).round() as u8
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("fiberlod-raster-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("create temp dir");
        dir
    }

    #[test]
    fn downsample_averages_blocks() {
        let img = gradient(6, 4);
        let d = img.downsample(2).unwrap();
        assert_eq!((d.width, d.height), (3, 2));
        let want = (img.get(4, 2) + img.get(5, 2) + img.get(4, 3) + img.get(5, 3)) / 4.0;
        assert_eq!(d.get(2, 1), want);
        assert_eq!(img.downsample(1).unwrap(), img);
        for bad in [0, 4] {
            let e = img.downsample(bad).unwrap_err().to_string();
            assert!(e.contains("factor") && e.contains("6x4"), "{e}");
        }
    }

    fn gradient(w: u32, h: u32) -> Image {
        Image::from_fn(w, h, |x, y| Vec3::new(x as f32 * 0.37, y as f32 * 1.5e-3, (x * y) as f32 + 1e-7))
    }

    #[test]
    fn new_from_fn_get_set() {
        let img = Image::new(3, 2);
        assert_eq!(img.data.len(), 6);
        assert!(img.data.iter().all(|v| *v == Vec3::ZERO));

        let mut img = Image::from_fn(4, 3, |x, y| Vec3::new(x as f32, y as f32, 0.0));
        assert_eq!(img.get(3, 2), Vec3::new(3.0, 2.0, 0.0));
        assert_eq!(img.data[2 * 4 + 3], Vec3::new(3.0, 2.0, 0.0));
        img.set(1, 2, Vec3::ONE);
        assert_eq!(img.get(1, 2), Vec3::ONE);

        assert!(Image::from_fn(0, 5, |_, _| Vec3::ONE).data.is_empty());
        assert!(Image::from_fn(5, 0, |_, _| Vec3::ONE).data.is_empty());
    }

    #[test]
    fn mean_is_the_pixel_average() {
        let img = Image::from_fn(2, 2, |x, y| Vec3::new((x + 2 * y) as f32, 1.0, -1.0));
        assert_eq!(img.mean(), Vec3::new(1.5, 1.0, -1.0));
        assert_eq!(Image::new(0, 0).mean(), Vec3::ZERO);
    }

    #[test]
    fn exr_round_trip_is_exact() {
        let dir = temp_dir("exr");
        let path = dir.join("gradient.exr");
        let mut img = gradient(7, 5);
        img.set(0, 0, Vec3::new(1e-30, 65504.0 * 3.0, f32::MIN_POSITIVE));
        img.save_exr(&path).expect("save exr");
        let back = Image::load_exr(&path).expect("load exr");
        assert_eq!(back, img);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn load_exr_errors_name_the_path() {
        let dir = temp_dir("badexr");
        let missing = dir.join("missing.exr");
        let err = Image::load_exr(&missing).unwrap_err();
        assert!(matches!(err, Error::Io { .. }));
        assert!(err.to_string().contains("missing.exr"), "{err}");

        let garbage = dir.join("garbage.exr");
        std::fs::write(&garbage, b"not an exr file at all").expect("write");
        let err = Image::load_exr(&garbage).unwrap_err();
        assert!(matches!(err, Error::Format { .. }), "{err:?}");
        assert!(err.to_string().contains("garbage.exr"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn writing_into_a_missing_directory_names_the_path() {
        let base = temp_dir("missing");
        let dir = base.join("no-such-dir");
        let img = gradient(2, 2);
        for (name, res) in [
            ("a.exr", img.save_exr(&dir.join("a.exr"))),
            ("a.png", img.save_png(&dir.join("a.png"), 1.0)),
            ("b.png", save_rgb8_png(&dir.join("b.png"), 1, 1, &[1, 2, 3])),
        ] {
            let err = res.unwrap_err();
            assert!(matches!(err, Error::Io { .. }), "{err:?}");
            let msg = err.to_string();
            assert!(msg.contains("no-such-dir") && msg.contains(name), "{msg}");
        }
        assert!(!dir.exists(), "must not create the directory");
        std::fs::remove_dir_all(&base).ok();
    }

    #[test]
    fn tonemap_known_values() {
        assert_eq!(tonemap(Vec3::ZERO, 1.0), Vec3::ZERO);
        assert_eq!(tonemap(Vec3::splat(-3.0), 1.0), Vec3::ZERO);
        assert_eq!(tonemap(Vec3::splat(f32::NAN), 1.0), Vec3::ZERO);
        assert_eq!(tonemap(Vec3::splat(f32::INFINITY), 1.0), Vec3::ONE);
        // Above 1/exposure saturates.
        assert_eq!(tonemap(Vec3::splat(0.26), 4.0), Vec3::ONE);

        let img = Image::from_fn(4, 1, |x, _| match x {
            0 => Vec3::ZERO,
            1 => Vec3::splat(0.18),
            2 => Vec3::splat(0.5 + 1e-3), // above 1/exposure at exposure 2
            _ => Vec3::new(0.25, 1e6, f32::NAN),
        });
        let px = img.to_srgb8(1.0);
        assert_eq!(px.len(), 12);
        assert_eq!(&px[0..3], &[0, 0, 0]);
        for &c in &px[3..6] {
            assert!(c.abs_diff(118) <= 1, "mid grey gave {c}");
        }
        let px2 = img.to_srgb8(2.0);
        assert_eq!(&px2[6..9], &[255, 255, 255]);
        // 0.25 -> sRGB 0.537 -> 137; 1e6 saturates; NaN -> 0.
        assert_eq!(&px[9..12], &[137, 255, 0]);
    }

    #[test]
    fn srgb_curves_invert() {
        for i in 0..=100 {
            let x = i as f32 / 100.0;
            assert!((srgb_to_linear(linear_to_srgb(x)) - x).abs() < 1e-5);
        }
        assert_eq!(linear_to_srgb(1.0), 1.0);
        assert!((linear_to_srgb(0.18) - 0.4614).abs() < 1e-3);
    }

    #[test]
    fn png_writes_and_reads_back() {
        let dir = temp_dir("png");
        let path = dir.join("grey.png");
        let img = Image::from_fn(3, 2, |x, _| Vec3::splat(0.18 * x as f32));
        img.save_png(&path, 1.0).expect("save png");
        let back = image::open(&path).expect("open png").into_rgb8();
        assert_eq!(back.dimensions(), (3, 2));
        assert_eq!(back.as_raw(), &img.to_srgb8(1.0));
        assert!(img.save_png(&path, 0.0).is_err());
        assert!(img.save_png(&path, f32::NAN).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn layout_and_size_checks() {
        let dir = temp_dir("layout");
        let bad = Image { width: 3, height: 3, data: vec![Vec3::ZERO; 4] };
        assert!(matches!(bad.save_exr(&dir.join("bad.exr")), Err(Error::Param { .. })));
        assert!(matches!(save_rgb8_png(&dir.join("bad.png"), 2, 2, &[0; 11]), Err(Error::Param { .. })));
        assert!(matches!(Image::new(0, 4).save_exr(&dir.join("empty.exr")), Err(Error::Param { .. })));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn tiles_lay_out_a_grid() {
        let a = (1, 1, vec![10, 11, 12]);
        let b = (2, 1, vec![20, 21, 22, 23, 24, 25]);
        let c = (1, 2, vec![30, 31, 32, 33, 34, 35]);
        let (w, h, px) = tile_rgb8(&[a.clone(), b.clone(), c.clone()], 2, 1).expect("tile");
        // Cells are 2x2; 2 columns, 2 rows, 1 pixel of pad around and between.
        assert_eq!((w, h), (2 * 2 + 3, 2 * 2 + 3));
        assert_eq!(px.len(), (w * h * 3) as usize);
        let at = |x: u32, y: u32| {
            let i = ((y * w + x) * 3) as usize;
            [px[i], px[i + 1], px[i + 2]]
        };
        assert_eq!(at(0, 0), TILE_PAD_RGB8);
        assert_eq!(at(1, 1), [10, 11, 12]);
        assert_eq!(at(2, 1), TILE_PAD_RGB8); // a is narrower than its cell
        assert_eq!(at(4, 1), [20, 21, 22]);
        assert_eq!(at(5, 1), [23, 24, 25]);
        assert_eq!(at(1, 4), [30, 31, 32]);
        assert_eq!(at(1, 5), [33, 34, 35]);
        assert_eq!(at(4, 4), TILE_PAD_RGB8); // empty last cell

        // columns == 0: one row.
        let (w, h, _) = tile_rgb8(&[a.clone(), b, c], 0, 0).expect("hstack");
        assert_eq!((w, h), (6, 2));
        assert_eq!(tile_rgb8(&[], 3, 2).expect("empty"), (0, 0, Vec::new()));
        assert!(matches!(tile_rgb8(&[(2, 2, vec![0; 3])], 1, 0), Err(Error::Param { .. })));
    }
}
