//! PNG and EXR files of tangent maps (see the module docs of
//! [`crate::texture`]), and the false-colour preview.

use super::map::TangentMap;
use super::validate::{check_all, LoadReport, RawTexel, LOAD_LENGTH_TOLERANCE};
use crate::error::{Error, Result};
use glam::{DVec3, Vec3};
use image::{ImageBuffer, ImageFormat, ImageReader, Rgb, Rgba};
use std::io::Cursor;
use std::path::Path;

/// The file formats, chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FileKind {
    Png,
    Exr,
}

fn file_kind(path: &Path) -> Result<FileKind> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png") => Ok(FileKind::Png),
        Some("exr") => Ok(FileKind::Exr),
        Some(other) => {
            Err(Error::format(path, format!("unknown tangent map extension '.{other}' (expected .png or .exr)")))
        }
        None => Err(Error::format(path, "tangent map has no extension (expected .png or .exr)")),
    }
}

/// Tangent component → PNG value in `[0, max]`.
fn snorm_to_unorm(t: f32, max: f32) -> f32 {
    (((t + 1.0) * 0.5).clamp(0.0, 1.0) * max).round()
}

/// Encodes an image in memory, so that I/O and encoding errors are told
/// apart and the file can be written whole.
fn encode_image<P, C>(path: &Path, img: &ImageBuffer<P, C>, format: ImageFormat) -> Result<Vec<u8>>
where
    P: image::Pixel + image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    let mut bytes = Cursor::new(Vec::new());
    img.write_to(&mut bytes, format).map_err(|e| Error::format(path, format!("cannot encode {format:?}: {e}")))?;
    Ok(bytes.into_inner())
}

fn require_png(path: &Path) -> Result<()> {
    match file_kind(path) {
        Ok(FileKind::Png) => Ok(()),
        _ => Err(Error::format(path, "this output is always PNG; name it *.png")),
    }
}

impl TangentMap {
    /// Loads a PNG or EXR tangent map (see the module docs for the policy).
    pub fn load(path: &Path) -> Result<Self> {
        Self::load_with_report(path).map(|(map, _)| map)
    }

    /// Like [`TangentMap::load`], and also says how many tangents were
    /// renormalised.
    pub fn load_with_report(path: &Path) -> Result<(Self, LoadReport)> {
        let kind = file_kind(path)?;
        let bytes = crate::fs::read_regular(path, crate::fs::MAX_INPUT)?;
        let format = match kind {
            FileKind::Png => ImageFormat::Png,
            FileKind::Exr => ImageFormat::OpenExr,
        };
        // The decoded image (8 bytes a texel for 16-bit PNG, 16 for float
        // EXR) and two texel arrays (16 bytes each) are held at once, with
        // the file: refused up front when that does not fit, not aborted.
        let (w, h) = ImageReader::with_format(Cursor::new(&bytes), format)
            .into_dimensions()
            .map_err(|e| Error::format(path, format!("cannot decode {format:?}: {e}")))?;
        let per_texel = match kind {
            FileKind::Png => 8 + 32,
            FileKind::Exr => 16 + 32,
        };
        let need = bytes.len() as u64 + u64::from(w) * u64::from(h) * per_texel;
        let what = format!("decoding a {w}×{h} map");
        crate::bake::memory::check_need(&what, need, &crate::bake::memory::limits())
            .map_err(|e| Error::format(path, e))?;
        let img = ImageReader::with_format(Cursor::new(bytes), format)
            .decode()
            .map_err(|e| Error::format(path, format!("cannot decode {format:?}: {e}")))?;
        let (width, height) = (img.width(), img.height());
        if width == 0 || height == 0 {
            return Err(Error::format(path, "the image is empty"));
        }
        let raw = decode_texels(path, img)?;
        let (texels, report) = check_all(path, width, &raw, LOAD_LENGTH_TOLERANCE)?;
        Ok((Self { width, height, texels, colour: Vec::new() }, report))
    }

    /// Saves by extension, whole or not at all: `.png` as 16-bit RGBA,
    /// `.exr` as float RGBA.
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::fs::write_atomic(path, &self.encode(path)?)
    }

    /// The bytes of [`TangentMap::save`]'s file for `path`'s extension.
    pub fn encode(&self, path: &Path) -> Result<Vec<u8>> {
        match file_kind(path)? {
            FileKind::Png => {
                let img = self.to_rgba::<u16>(f32::from(u16::MAX));
                encode_image(path, &img, ImageFormat::Png)
            }
            FileKind::Exr => {
                let data = self.texels.iter().flat_map(|t| [t.t.x, t.t.y, t.t.z, t.c]).collect();
                let img = ImageBuffer::<Rgba<f32>, Vec<f32>>::from_raw(self.width, self.height, data)
                    .ok_or_else(|| Error::format(path, "texel buffer does not match the size"))?;
                encode_image(path, &img, ImageFormat::OpenExr)
            }
        }
    }

    /// Saves as 8-bit RGBA PNG (the path must end in `.png`).
    pub fn save_png8(&self, path: &Path) -> Result<()> {
        require_png(path)?;
        let img = self.to_rgba::<u8>(f32::from(u8::MAX));
        crate::fs::write_atomic(path, &encode_image(path, &img, ImageFormat::Png)?)
    }

    /// Saves a false-colour 8-bit sRGB PNG for looking at (the path must end
    /// in `.png`): the hue is the in-plane angle `atan2(t.y, t.x)` over the
    /// full 360° (so `t` and `-t` get opposite hues), the brightness is
    /// `1 − 0.75·|t.z|` (darker where the fiber leaves the plane), scaled by
    /// the coverage (black in gaps).
    pub fn save_preview(&self, path: &Path) -> Result<()> {
        crate::fs::write_atomic(path, &self.encode_preview(path)?)
    }

    /// The bytes of [`TangentMap::save_preview`]'s file.
    pub fn encode_preview(&self, path: &Path) -> Result<Vec<u8>> {
        require_png(path)?;
        let data = self
            .texels
            .iter()
            .flat_map(|t| {
                let hue = t.t.y.atan2(t.t.x).to_degrees().rem_euclid(360.0);
                let value = (1.0 - 0.75 * t.t.z.abs()) * t.c.clamp(0.0, 1.0);
                hsv_to_rgb8(hue, 0.85, value)
            })
            .collect();
        let img = ImageBuffer::<Rgb<u8>, Vec<u8>>::from_raw(self.width, self.height, data)
            .ok_or_else(|| Error::format(path, "texel buffer does not match the size"))?;
        encode_image(path, &img, ImageFormat::Png)
    }

    /// RGBA with `rgb = (t + 1)/2` and `a = c`, quantised to `[0, max]`.
    fn to_rgba<S>(&self, max: f32) -> ImageBuffer<Rgba<S>, Vec<S>>
    where
        S: image::Primitive + FromF32,
        Rgba<S>: image::Pixel<Subpixel = S>,
    {
        ImageBuffer::from_fn(self.width, self.height, |x, y| {
            let t = &self.texels[y as usize * self.width as usize + x as usize];
            Rgba([
                S::from_f32(snorm_to_unorm(t.t.x, max)),
                S::from_f32(snorm_to_unorm(t.t.y, max)),
                S::from_f32(snorm_to_unorm(t.t.z, max)),
                S::from_f32((t.c.clamp(0.0, 1.0) * max).round()),
            ])
        })
    }
}

/// Conversion from an already rounded, in-range f32 sample.
trait FromF32 {
    fn from_f32(v: f32) -> Self;
}

impl FromF32 for u8 {
    fn from_f32(v: f32) -> Self {
        v as u8
    }
}

impl FromF32 for u16 {
    fn from_f32(v: f32) -> Self {
        v as u16
    }
}

/// Decoded image → texels (not yet validated).
fn decode_texels(path: &Path, img: image::DynamicImage) -> Result<Vec<RawTexel>> {
    use image::DynamicImage as D;
    // t = 2·v − 1 with v = value / max, in f64: one rounding, in `unit64`.
    fn from_unorm<const N: usize>(px: &[f64; N], max: f64) -> RawTexel {
        let snorm = |v: f64| 2.0 * v / max - 1.0;
        let t = DVec3::new(snorm(px[0]), snorm(px[1]), snorm(px[2]));
        let c = if N == 4 { (px[N - 1] / max) as f32 } else { 1.0 };
        RawTexel { t, c }
    }
    let float = |t: [f32; 3], c: f32| RawTexel { t: Vec3::from_array(t).as_dvec3(), c };
    let wrong = |what: &str| Error::format(path, format!("expected RGB or RGBA tangent map, got {what}"));
    let texels = match img {
        D::ImageLuma8(_) | D::ImageLuma16(_) => return Err(wrong("1 channel (grey)")),
        D::ImageLumaA8(_) | D::ImageLumaA16(_) => return Err(wrong("2 channels (grey + alpha)")),
        D::ImageRgb8(im) => im.pixels().map(|p| from_unorm(&p.0.map(f64::from), 255.0)).collect(),
        D::ImageRgba8(im) => im.pixels().map(|p| from_unorm(&p.0.map(f64::from), 255.0)).collect(),
        D::ImageRgb16(im) => im.pixels().map(|p| from_unorm(&p.0.map(f64::from), 65535.0)).collect(),
        D::ImageRgba16(im) => im.pixels().map(|p| from_unorm(&p.0.map(f64::from), 65535.0)).collect(),
        D::ImageRgb32F(im) => im.pixels().map(|p| float(p.0, 1.0)).collect(),
        D::ImageRgba32F(im) => im.pixels().map(|p| float([p.0[0], p.0[1], p.0[2]], p.0[3])).collect(),
        other => return Err(Error::format(path, format!("unsupported pixel layout {:?}", other.color()))),
    };
    Ok(texels)
}

/// HSV (hue in degrees) → 8-bit RGB, treated directly as sRGB.
fn hsv_to_rgb8(hue: f32, sat: f32, value: f32) -> [u8; 3] {
    let h = hue / 60.0;
    let c = value * sat;
    let x = c * (1.0 - (h.rem_euclid(2.0) - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = value - c;
    [r, g, b].map(|v| ((v + m).clamp(0.0, 1.0) * 255.0).round() as u8)
}

// ---------------------------------------------------------------------------
// Patterns
// ---------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::test_util::*;
    use crate::texture::Pattern;

    #[test]
    fn png16_round_trip() {
        let m = gen(Pattern::Twill);
        let path = temp_path("rt16.png");
        m.save(&path).unwrap();
        let (back, report) = TangentMap::load_with_report(&path).unwrap();
        std::fs::remove_file(&path).ok();
        assert_eq!((back.width(), back.height()), (m.width(), m.height()));
        let tol = 2.0 / 65535.0 * 2.0;
        for (a, b) in m.texels().iter().zip(back.texels()) {
            assert!((a.t - b.t).abs().max_element() <= tol, "{:?} vs {:?}", a.t, b.t);
            assert!((b.t.length() - 1.0).abs() <= 1e-5);
            assert_eq!(a.c, b.c);
        }
        assert!(report.max_length_error < 1e-4, "{report:?}");
    }
    #[test]
    fn png8_round_trip() {
        let m = gen(Pattern::Knit);
        let path = temp_path("rt8.png");
        m.save_png8(&path).unwrap();
        let (back, report) = TangentMap::load_with_report(&path).unwrap();
        std::fs::remove_file(&path).ok();
        // Half a quantisation step, plus what renormalisation moves.
        let tol = 3.0 / 255.0;
        for (a, b) in m.texels().iter().zip(back.texels()) {
            assert!((a.t - b.t).abs().max_element() <= tol, "{:?} vs {:?}", a.t, b.t);
            assert_eq!(a.c, b.c);
        }
        assert!(report.renormalised > 0);
        assert!(report.max_length_error < 0.02, "{report:?}");
    }
    #[test]
    fn exr_round_trip_is_exact() {
        let m = gen(Pattern::Satin);
        // Upper-case extensions work too.
        let path = temp_path("rt.EXR");
        m.save(&path).unwrap();
        let (back, report) = TangentMap::load_with_report(&path).unwrap();
        std::fs::remove_file(&path).ok();
        assert_eq!(report.renormalised, 0);
        for (a, b) in m.texels().iter().zip(back.texels()) {
            assert_eq!(a.t.to_array().map(f32::to_bits), b.t.to_array().map(f32::to_bits));
            assert_eq!(a.c.to_bits(), b.c.to_bits());
        }
    }
    #[test]
    fn rgb_png_has_full_coverage() {
        let path = temp_path("rgb.png");
        // (0, 0, 1) in 8 bits: rgb = (0.5, 0.5, 1).
        image::RgbImage::from_pixel(4, 3, Rgb([128, 128, 255])).save(&path).unwrap();
        let m = TangentMap::load(&path).unwrap();
        std::fs::remove_file(&path).ok();
        assert_eq!((m.width(), m.height()), (4, 3));
        assert!(m.require_pow2_square(&path).is_err());
        for t in m.texels() {
            assert_eq!(t.c, 1.0);
            assert!((t.t - Vec3::Z).length() < 0.01);
        }
        assert_eq!(m.coverage_mean(), 1.0);
    }
    #[test]
    fn missing_file_is_io_error() {
        let path = temp_path("does-not-exist.png");
        match TangentMap::load(&path) {
            Err(Error::Io { path: p, source }) => {
                assert_eq!(p, path);
                assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
            }
            other => panic!("expected Error::Io, got {other:?}"),
        }
    }
    #[test]
    fn unknown_extension_is_format_error() {
        let path = temp_path("map.tga");
        std::fs::write(&path, b"whatever").unwrap();
        let (p, msg) = format_error(TangentMap::load(&path).unwrap_err());
        std::fs::remove_file(&path).ok();
        assert_eq!(p, path);
        assert!(msg.contains(".tga"), "{msg}");
        let e = TangentMap::load(Path::new("no-extension")).unwrap_err();
        assert!(e.to_string().starts_with("no-extension:"), "{e}");
        let m = gen(Pattern::Plain);
        format_error(m.save(&temp_path("out.jpg")).unwrap_err());
        format_error(m.save_png8(&temp_path("out.exr")).unwrap_err());
        format_error(m.save_preview(&temp_path("out.exr")).unwrap_err());
    }
    #[test]
    fn corrupt_files_are_format_errors() {
        for (name, bytes) in
            [("garbage.png", b"definitely not a png".to_vec()), ("garbage.exr", b"definitely not an exr".to_vec())]
        {
            let path = temp_path(name);
            std::fs::write(&path, bytes).unwrap();
            let (p, _) = format_error(TangentMap::load(&path).unwrap_err());
            std::fs::remove_file(&path).ok();
            assert_eq!(p, path);
        }
        // A truncated PNG.
        let path = temp_path("truncated.png");
        gen(Pattern::Plain).save(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        format_error(TangentMap::load(&path).unwrap_err());
        std::fs::remove_file(&path).ok();
    }
    #[test]
    fn grey_png_is_refused() {
        let path = temp_path("grey.png");
        image::GrayImage::from_pixel(4, 4, image::Luma([128])).save(&path).unwrap();
        let (_, msg) = format_error(TangentMap::load(&path).unwrap_err());
        assert_eq!(msg, "expected RGB or RGBA tangent map, got 1 channel (grey)");
        image::GrayAlphaImage::from_pixel(4, 4, image::LumaA([128, 255])).save(&path).unwrap();
        let (_, msg) = format_error(TangentMap::load(&path).unwrap_err());
        std::fs::remove_file(&path).ok();
        assert!(msg.contains("2 channels (grey + alpha)"), "{msg}");
    }
    #[test]
    fn nan_texel_is_refused() {
        let path = temp_path("nan.exr");
        write_exr_with(&path, (3, 2), [f32::NAN, 0.0, 0.0, 1.0]);
        let (p, x, y, msg) = texel_error(TangentMap::load(&path).unwrap_err());
        assert_eq!((p, x, y), (path.clone(), 3, 2));
        assert_eq!(msg, "tangent is NaN");
        write_exr_with(&path, (0, 5), [0.0, f32::INFINITY, 0.0, 1.0]);
        let (_, x, y, msg) = texel_error(TangentMap::load(&path).unwrap_err());
        std::fs::remove_file(&path).ok();
        assert_eq!((x, y), (0, 5));
        assert!(msg.contains("infinite"), "{msg}");
    }
    #[test]
    fn zero_length_texel_is_refused() {
        let path = temp_path("zero.exr");
        write_exr_with(&path, (7, 7), [0.0, 0.0, 0.0, 1.0]);
        let (_, x, y, msg) = texel_error(TangentMap::load(&path).unwrap_err());
        std::fs::remove_file(&path).ok();
        assert_eq!((x, y), (7, 7));
        assert!(msg.starts_with("tangent has zero length"), "{msg}");
        // 8-bit mid-grey, the usual painted "no direction", is zero too, even
        // in a gap.
        let path = temp_path("zero.png");
        image::RgbaImage::from_pixel(4, 4, Rgba([128, 128, 128, 0])).save(&path).unwrap();
        let (_, _, _, msg) = texel_error(TangentMap::load(&path).unwrap_err());
        std::fs::remove_file(&path).ok();
        assert!(msg.starts_with("tangent has zero length"), "{msg}");
    }
    #[test]
    fn non_unit_texels() {
        let path = temp_path("long.exr");
        // Far off: refused.
        write_exr_with(&path, (1, 4), [0.42, 0.0, 0.0, 1.0]);
        let (_, x, y, msg) = texel_error(TangentMap::load(&path).unwrap_err());
        assert_eq!((x, y), (1, 4));
        assert_eq!(msg, "tangent length 0.42 is not unit (allowed 0.9..1.1)");
        // Slightly off: renormalised and reported.
        write_exr_with(&path, (2, 2), [0.0, 1.05, 0.0, 1.0]);
        let (m, report) = TangentMap::load_with_report(&path).unwrap();
        std::fs::remove_file(&path).ok();
        assert_eq!(report.renormalised, 1);
        assert!((report.max_length_error - 0.05).abs() < 1e-5, "{report:?}");
        assert!((m.at(2, 2).t - Vec3::Y).length() < 1e-6);
        // A texel in another convention: a [0, 1] normal map without the
        // 2·rgb − 1 remap reads as length √3·0.5 ≈ 0.87 or so.
        let path = temp_path("normalmap.png");
        image::RgbImage::from_pixel(2, 2, Rgb([255, 255, 255])).save(&path).unwrap();
        let (_, _, _, msg) = texel_error(TangentMap::load(&path).unwrap_err());
        std::fs::remove_file(&path).ok();
        assert!(msg.contains("is not unit"), "{msg}");
    }
    #[test]
    fn bad_coverage_is_refused() {
        let path = temp_path("cov.exr");
        write_exr_with(&path, (4, 1), [1.0, 0.0, 0.0, 1.5]);
        let (_, x, y, msg) = texel_error(TangentMap::load(&path).unwrap_err());
        assert_eq!((x, y), (4, 1));
        assert!(msg.contains("outside [0, 1]"), "{msg}");
        write_exr_with(&path, (4, 1), [1.0, 0.0, 0.0, f32::NAN]);
        let (_, _, _, msg) = texel_error(TangentMap::load(&path).unwrap_err());
        std::fs::remove_file(&path).ok();
        assert_eq!(msg, "coverage is NaN");
    }
    #[test]
    fn preview_is_black_in_gaps() {
        let m = gen(Pattern::Plain);
        let path = temp_path("preview.png");
        m.save_preview(&path).unwrap();
        let img = image::open(&path).unwrap();
        std::fs::remove_file(&path).ok();
        let img = match img {
            image::DynamicImage::ImageRgb8(im) => im,
            other => panic!("preview is {:?}", other.color()),
        };
        assert_eq!(img.dimensions(), (256, 256));
        let mut gaps = 0;
        for (i, t) in m.texels().iter().enumerate() {
            let px = img.get_pixel(i as u32 % 256, i as u32 / 256).0;
            if t.c == 0.0 {
                gaps += 1;
                assert_eq!(px, [0, 0, 0]);
            } else {
                assert!(px.iter().any(|&v| v > 40), "{px:?} for {:?}", t.t);
            }
        }
        assert!(gaps > 0);
        // Opposite tangents get different colours.
        assert_ne!(hsv_to_rgb8(90.0, 0.85, 1.0), hsv_to_rgb8(270.0, 0.85, 1.0));
    }
}
