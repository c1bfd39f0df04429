//! Tangent maps: per-texel fiber tangents and coverage (MATH.md §1), the
//! procedural patterns of the evaluation protocol (EVALUATION.md, "Patterns"),
//! and PNG / EXR input and output.
//!
//! # Layout
//!
//! A [`TangentMap`] is a row-major `width × height` grid of [`Texel`]s; `x`
//! runs along `u` (to the right) and `y` along `v` (down). Each texel holds a
//! unit fiber tangent `t` in the shading frame `(T, B, N)` (x along `u`, y
//! along `v`, z along the surface normal) and a coverage `c ∈ [0, 1]`, where 0
//! is a gap with no fiber. `t` and `-t` are different tangents (MATH.md §1),
//! so every generator keeps the sign consistent along a yarn. Maps tile:
//! [`TangentMap::at`] wraps any integer coordinate.
//!
//! # Files
//!
//! - **PNG** (8- or 16-bit, RGB or RGBA): `t = 2·rgb − 1` with `rgb ∈ [0, 1]`,
//!   coverage in alpha (an RGB file has `c = 1` everywhere). Grey and
//!   grey-alpha files are refused. [`TangentMap::save`] writes 16-bit RGBA,
//!   [`TangentMap::save_png8`] 8-bit RGBA.
//! - **EXR** (32-bit float, channels R, G, B and optional A): the channels hold
//!   `t` itself, signed and unscaled, and the coverage (A absent: `c = 1`).
//!   Saving and loading an EXR is bit-exact.
//!
//! The format is chosen by the extension (`.png` / `.exr`, any case).
//!
//! # Validation policy
//!
//! Every texel of a loaded file is checked, whatever its coverage:
//!
//! - a NaN or infinite tangent component is refused (`Error::Texel`);
//! - a tangent shorter than [`ZERO_LENGTH`] (0.05) is refused as having zero
//!   length. The threshold is far below any unit vector yet above 8-bit
//!   mid-grey (`|t| ≈ 0.007`), the usual way to paint "no direction";
//! - a tangent whose length is within [`LOAD_LENGTH_TOLERANCE`] of 1
//!   (`0.9 ≤ |t| ≤ 1.1`) is accepted and silently renormalised. Quantisation
//!   alone gives `| |t| − 1 | ≲ 0.014` at 8 bits and `≲ 6e-5` at 16 bits, and
//!   the slack above that admits hand-painted maps. Lengths further off are
//!   refused, since they point at a map in another convention (e.g. a normal
//!   map in `[0, 1]` without the `2·rgb − 1` remap);
//! - a coverage that is NaN or outside `[0, 1]` is refused.
//!
//! Every accepted tangent is renormalised with [`unit`] (in `f64`, rounded
//! once), since the angle formulas assume `|t| = 1`; a unit tangent comes
//! back unchanged, so our EXRs round-trip bit for bit. Use
//! [`TangentMap::load_with_report`] to learn how many texels were more than
//! 1e-6 off unit length and by how much, e.g. to warn the user.
//!
//! [`TangentMap::new`] (maps built in memory) is strict: it refuses tangents
//! with `| |t| − 1 | > 1e-3` and renormalises the rest. Its texel errors
//! name the path `<memory>`.
//!
//! Any size ≥ 1×1 loads. The MIP pyramid needs a square power of two; the bake
//! checks that with [`TangentMap::require_pow2_square`].

use std::f32::consts::PI;
use std::fmt;
use std::io::Cursor;
use std::path::Path;
use std::str::FromStr;

use glam::{DVec3, Vec2, Vec3};
use image::{ImageBuffer, ImageFormat, ImageReader, Rgb, Rgba};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::rng::mix64;

/// Tangents shorter than this are refused as having zero length.
pub const ZERO_LENGTH: f32 = 0.05;
/// On load, tangents with `| |t| − 1 |` up to this are renormalised; longer or
/// shorter ones are refused.
pub const LOAD_LENGTH_TOLERANCE: f32 = 0.1;
/// [`TangentMap::new`] refuses tangents with `| |t| − 1 |` above this.
pub const NEW_LENGTH_TOLERANCE: f32 = 1e-3;
/// Tangents further than this from unit length count as renormalised in a
/// [`LoadReport`].
const RENORM_EPS: f32 = 1e-6;
/// Largest `resolution` accepted by [`generate`].
const MAX_RESOLUTION: u32 = 8192;

/// One texel: a unit fiber tangent in `(T, B, N)` and a coverage in `[0, 1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Texel {
    pub t: Vec3,
    pub c: f32,
}

/// A tiling map of fiber tangents and coverage (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct TangentMap {
    width: u32,
    height: u32,
    texels: Vec<Texel>,
}

/// What [`TangentMap::load_with_report`] did to the file's tangents.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LoadReport {
    /// Texels whose tangent was rescaled to unit length.
    pub renormalised: usize,
    /// The largest `| |t| − 1 |` in the file, before renormalisation.
    pub max_length_error: f32,
}

/// A number with at most 4 decimals and no trailing zeros, for messages.
fn fmt_num(x: f32) -> String {
    let s = format!("{x:.4}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Checks one texel under the policy of the module docs. Returns the stored
/// tangent, its length error and whether it was renormalised.
fn check_texel(t: DVec3, c: f32, tolerance: f32) -> std::result::Result<(Vec3, f32, bool), String> {
    if t.is_nan() {
        return Err("tangent is NaN".into());
    }
    if !t.is_finite() {
        return Err("tangent is infinite".into());
    }
    let len = t.length() as f32;
    if len < ZERO_LENGTH {
        return Err(format!("tangent has zero length (|t| = {} < {})", fmt_num(len), fmt_num(ZERO_LENGTH)));
    }
    let err = (len - 1.0).abs();
    if err > tolerance {
        return Err(format!(
            "tangent length {} is not unit (allowed {}..{})",
            fmt_num(len),
            fmt_num(1.0 - tolerance),
            fmt_num(1.0 + tolerance)
        ));
    }
    if c.is_nan() {
        return Err("coverage is NaN".into());
    }
    if !(0.0..=1.0).contains(&c) {
        return Err(format!("coverage {} is outside [0, 1]", fmt_num(c)));
    }
    Ok((unit64(t), err, err > RENORM_EPS))
}

/// `t / |t|`, formed in `f64` and rounded once, so that every stored
/// tangent is as close to unit length as `f32` allows: the angle formulas
/// of MATH.md §2.1 assume `|t| = 1`, and a tangent 1e-6 off moves φ and
/// `cos²θd` where `wi ≈ −wo`. A tangent already within 2⁻²³ of unit length
/// (what rounding a unit vector to `f32` leaves, 2⁻²⁴ at most) is returned
/// as it is, so `unit(unit(t)) == unit(t)` bit for bit.
pub fn unit(t: Vec3) -> Vec3 {
    unit64(t.as_dvec3())
}

/// [`unit`] of a tangent decoded in `f64` (a PNG's `2·v − 1`): rounded to
/// `f32` once, after the normalisation.
fn unit64(d: DVec3) -> Vec3 {
    let len = d.length();
    let t = d.as_vec3();
    if (len - 1.0).abs() <= f64::from(f32::EPSILON) && t.as_dvec3() == d {
        t
    } else {
        (d / len).as_vec3()
    }
}

/// A texel as decoded, before validation: the tangent in `f64`.
struct RawTexel {
    t: DVec3,
    c: f32,
}

/// Validates and renormalises every texel.
fn check_all(path: &Path, width: u32, raw: &[RawTexel], tolerance: f32) -> Result<(Vec<Texel>, LoadReport)> {
    let mut report = LoadReport::default();
    let mut texels = Vec::with_capacity(raw.len());
    for (i, r) in raw.iter().enumerate() {
        match check_texel(r.t, r.c, tolerance) {
            Ok((t, err, renormed)) => {
                texels.push(Texel { t, c: r.c });
                report.max_length_error = report.max_length_error.max(err);
                report.renormalised += usize::from(renormed);
            }
            Err(msg) => {
                let w = width as usize;
                return Err(Error::Texel { path: path.to_path_buf(), x: (i % w) as u32, y: (i / w) as u32, msg });
            }
        }
    }
    Ok((texels, report))
}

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

/// Encodes an image in memory and writes it, so that I/O and encoding errors
/// are told apart.
fn write_image<P, C>(path: &Path, img: &ImageBuffer<P, C>, format: ImageFormat) -> Result<()>
where
    P: image::Pixel + image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    let mut bytes = Cursor::new(Vec::new());
    img.write_to(&mut bytes, format).map_err(|e| Error::format(path, format!("cannot encode {format:?}: {e}")))?;
    std::fs::write(path, bytes.into_inner()).map_err(|e| Error::io(path, e))
}

fn require_png(path: &Path) -> Result<()> {
    match file_kind(path) {
        Ok(FileKind::Png) => Ok(()),
        _ => Err(Error::format(path, "this output is always PNG; name it *.png")),
    }
}

impl TangentMap {
    /// Builds a map from row-major texels. Refuses a size of 0, a texel count
    /// other than `width·height`, and texels that break the strict in-memory
    /// policy (module docs); renormalises tangents off unit by at most 1e-3.
    pub fn new(width: u32, height: u32, texels: Vec<Texel>) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(Error::param("size", format!("a tangent map must be at least 1×1, got {width}×{height}")));
        }
        let expected = width as u64 * height as u64;
        if texels.len() as u64 != expected {
            return Err(Error::param(
                "texels",
                format!("expected {width}×{height} = {expected} texels, got {}", texels.len()),
            ));
        }
        let raw: Vec<RawTexel> = texels.iter().map(|x| RawTexel { t: x.t.as_dvec3(), c: x.c }).collect();
        let (texels, _) = check_all(Path::new("<memory>"), width, &raw, NEW_LENGTH_TOLERANCE)?;
        Ok(Self { width, height, texels })
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// All texels, row-major.
    pub fn texels(&self) -> &[Texel] {
        &self.texels
    }

    /// The texel at `(x, y)`, wrapped into the tile for any integer
    /// (negative included).
    pub fn at(&self, x: i64, y: i64) -> &Texel {
        let xi = x.rem_euclid(i64::from(self.width)) as usize;
        let yi = y.rem_euclid(i64::from(self.height)) as usize;
        &self.texels[yi * self.width as usize + xi]
    }

    /// Mean coverage over the tile.
    pub fn coverage_mean(&self) -> f32 {
        let sum: f64 = self.texels.iter().map(|t| f64::from(t.c)).sum();
        (sum / self.texels.len() as f64) as f32
    }

    /// Loads a PNG or EXR tangent map (see the module docs for the policy).
    pub fn load(path: &Path) -> Result<Self> {
        Self::load_with_report(path).map(|(map, _)| map)
    }

    /// Like [`TangentMap::load`], and also says how many tangents were
    /// renormalised.
    pub fn load_with_report(path: &Path) -> Result<(Self, LoadReport)> {
        let kind = file_kind(path)?;
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let format = match kind {
            FileKind::Png => ImageFormat::Png,
            FileKind::Exr => ImageFormat::OpenExr,
        };
        let img = ImageReader::with_format(Cursor::new(bytes), format)
            .decode()
            .map_err(|e| Error::format(path, format!("cannot decode {format:?}: {e}")))?;
        let (width, height) = (img.width(), img.height());
        if width == 0 || height == 0 {
            return Err(Error::format(path, "the image is empty"));
        }
        let raw = decode_texels(path, img)?;
        let (texels, report) = check_all(path, width, &raw, LOAD_LENGTH_TOLERANCE)?;
        Ok((Self { width, height, texels }, report))
    }

    /// Errors unless the map is square with a power-of-two side, as the MIP
    /// pyramid needs. `path` names the map in the message.
    pub fn require_pow2_square(&self, path: &Path) -> Result<()> {
        if self.width == self.height && self.width.is_power_of_two() {
            Ok(())
        } else {
            Err(Error::format(
                path,
                format!("{}×{} is not a square power of two; the MIP pyramid needs one", self.width, self.height),
            ))
        }
    }

    /// Saves by extension: `.png` as 16-bit RGBA, `.exr` as float RGBA.
    pub fn save(&self, path: &Path) -> Result<()> {
        match file_kind(path)? {
            FileKind::Png => {
                let img = self.to_rgba::<u16>(f32::from(u16::MAX));
                write_image(path, &img, ImageFormat::Png)
            }
            FileKind::Exr => {
                let data = self.texels.iter().flat_map(|t| [t.t.x, t.t.y, t.t.z, t.c]).collect();
                let img = ImageBuffer::<Rgba<f32>, Vec<f32>>::from_raw(self.width, self.height, data)
                    .ok_or_else(|| Error::format(path, "texel buffer does not match the size"))?;
                write_image(path, &img, ImageFormat::OpenExr)
            }
        }
    }

    /// Saves as 8-bit RGBA PNG (the path must end in `.png`).
    pub fn save_png8(&self, path: &Path) -> Result<()> {
        require_png(path)?;
        let img = self.to_rgba::<u8>(f32::from(u8::MAX));
        write_image(path, &img, ImageFormat::Png)
    }

    /// Saves a false-colour 8-bit sRGB PNG for looking at (the path must end
    /// in `.png`): the hue is the in-plane angle `atan2(t.y, t.x)` over the
    /// full 360° (so `t` and `-t` get opposite hues), the brightness is
    /// `1 − 0.75·|t.z|` (darker where the fiber leaves the plane), scaled by
    /// the coverage (black in gaps).
    pub fn save_preview(&self, path: &Path) -> Result<()> {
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
        write_image(path, &img, ImageFormat::Png)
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

/// The procedural patterns of EVALUATION.md.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Pattern {
    /// Stockinette (jersey), face side, knitted in the round.
    Knit,
    /// Plain weave (1/1).
    Plain,
    /// 2/2 twill.
    Twill,
    /// 5-harness warp-faced satin, move number 2.
    Satin,
}

impl Pattern {
    pub const ALL: [Pattern; 4] = [Pattern::Knit, Pattern::Plain, Pattern::Twill, Pattern::Satin];

    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Pattern::Knit => "knit",
            Pattern::Plain => "plain",
            Pattern::Twill => "twill",
            Pattern::Satin => "satin",
        }
    }

    /// Whether the pattern is a weave (as opposed to the knit).
    pub fn is_woven(self) -> bool {
        !matches!(self, Pattern::Knit)
    }
}

impl fmt::Display for Pattern {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Pattern {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        let s = s.trim();
        Pattern::ALL.into_iter().find(|p| p.name().eq_ignore_ascii_case(s)).ok_or_else(|| {
            Error::param("pattern", format!("unknown pattern '{s}' (expected knit, plain, twill or satin)"))
        })
    }
}

/// Parameters of [`generate`].
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct PatternParams {
    /// The tile is `resolution × resolution` texels; a power of two ≥ 8.
    pub resolution: u32,
    /// Pattern cells across the tile: stitches (and as many courses) for the
    /// knit, weave repeats (2, 4 or 5 yarns each way) for the woven patterns.
    /// Must divide `resolution`, leaving at least 8 texels per stitch or 2 per
    /// yarn.
    pub repeats: u32,
    /// Yarn width as a fraction of its pitch, in (0, 1]. The pitch is the
    /// yarn spacing for the weaves and half a wale (one leg) for the knit.
    pub yarn_width: f32,
    /// Angle of the fibers around the yarn axis (ply twist), degrees, |·| < 90.
    /// The sign picks the handedness (S or Z twist); 0 gives untwisted yarns.
    pub ply_twist_deg: f32,
    /// Knit: how far the loops dip out of the plane; woven: the crimp angle.
    /// Degrees, in [0, 90).
    pub dip_deg: f32,
    /// Seed of the small deterministic jitter.
    pub seed: u64,
}

impl PatternParams {
    /// The defaults for one pattern.
    pub fn default_for(p: Pattern) -> Self {
        let knit = p == Pattern::Knit;
        Self {
            resolution: 256,
            repeats: if knit { 4 } else { 8 },
            yarn_width: 0.85,
            ply_twist_deg: 25.0,
            dip_deg: if knit { 30.0 } else { 12.0 },
            seed: 1,
        }
    }

    fn validate(&self, pattern: Pattern) -> Result<()> {
        let r = self.resolution;
        if !(8..=MAX_RESOLUTION).contains(&r) || !r.is_power_of_two() {
            return Err(Error::param("resolution", format!("{r} is not a power of two in 8..={MAX_RESOLUTION}")));
        }
        if r.checked_rem(self.repeats) != Some(0) {
            return Err(Error::param("repeats", format!("{} does not divide the resolution {r}", self.repeats)));
        }
        let period = r / self.repeats;
        let yarns = harness(pattern).unwrap_or(1);
        // Knit: a stitch of at least 8 texels; woven: a yarn pitch of at
        // least 2 texels.
        let min_period = if pattern.is_woven() { 2 * yarns } else { 8 };
        if period < min_period {
            return Err(Error::param(
                "repeats",
                format!(
                    "{} repeats leave {period} texels per {}; at least {min_period} are needed",
                    self.repeats,
                    if pattern.is_woven() { "weave repeat" } else { "stitch" }
                ),
            ));
        }
        if !(self.yarn_width > 0.0 && self.yarn_width <= 1.0) {
            return Err(Error::param("yarn_width", format!("{} is not in (0, 1]", self.yarn_width)));
        }
        if self.ply_twist_deg.is_nan() || self.ply_twist_deg.abs() >= 90.0 {
            return Err(Error::param("ply_twist_deg", format!("{} is not in (-90, 90)", self.ply_twist_deg)));
        }
        if !(0.0..90.0).contains(&self.dip_deg) {
            return Err(Error::param("dip_deg", format!("{} is not in [0, 90)", self.dip_deg)));
        }
        Ok(())
    }
}

/// Generates a tile of `pattern`. Deterministic: the same parameters give a
/// bit-identical map. The tile is seamless: the pattern period divides the
/// resolution and the jitter is periodic over the tile.
///
/// Coverage is binary: 1 on a yarn, 0 in the gaps. Every fiber tangent is the
/// local yarn axis (tilted out of the plane by the knit's dip or the weave's
/// crimp) with the ply twist applied as described at `ply_fiber` in the source:
/// the helix tangent on the round yarn surface seen from above. The knit is a
/// stockinette face knitted in the round (legs of the V's, with the loop heads
/// and sinkers behind); the weaves have warps along +v and wefts along +u.
/// Directions keep one sign along a yarn. The source documents each model in
/// detail.
pub fn generate(pattern: Pattern, params: &PatternParams) -> Result<TangentMap> {
    params.validate(pattern)?;
    let n = params.resolution as usize;
    let mut texels = vec![Texel { t: Vec3::Y, c: 0.0 }; n * n];
    texels.par_chunks_mut(n).enumerate().for_each(|(y, row)| {
        for (x, texel) in row.iter_mut().enumerate() {
            *texel = pattern_texel(pattern, params, x as u32, y as u32);
        }
    });
    TangentMap::new(params.resolution, params.resolution, texels)
}

/// The texel at (x, y) of the (infinitely tiled) pattern: the pattern
/// function is periodic in x and y with the period `resolution`.
fn pattern_texel(pattern: Pattern, params: &PatternParams, x: u32, y: u32) -> Texel {
    match harness(pattern) {
        None => knit_texel(params, x, y),
        Some(h) => woven_texel(pattern, h, params, x, y),
    }
}

/// The number of yarns in one weave repeat (None for the knit).
fn harness(p: Pattern) -> Option<u32> {
    match p {
        Pattern::Knit => None,
        Pattern::Plain => Some(2),
        Pattern::Twill => Some(4),
        Pattern::Satin => Some(5),
    }
}

/// A deterministic number in [-1, 1) from the seed and three keys.
fn jitter(seed: u64, tag: u64, a: u64, b: u64) -> f32 {
    let h = mix64(mix64(mix64(mix64(seed) ^ tag) ^ a) ^ b);
    ((h >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
}

/// The fiber tangent of a twisted yarn seen from above.
///
/// Model: the fibers are helices around the yarn axis `a` at the ply twist
/// angle `twist`. The point seen at signed offset `s ∈ [-1, 1]` across the
/// yarn (along `cross`, an in-plane direction perpendicular to the yarn) lies
/// on the yarn's round surface, whose normal there is
/// `m = s·cross + √(1 − s²)·up` (`up` is the surface normal made
/// perpendicular to `a`). The helix tangent at that point is `a` rotated
/// about `m` by `twist`: `t = a·cos(twist) + (m × a)·sin(twist)`. On the yarn's
/// crest (`s = 0`) the fibers slant in the plane; at its flanks (`s = ±1`)
/// they tilt out of the plane by ±twist, with opposite signs on the two
/// flanks. All yarns share one twist handedness.
fn ply_fiber(a: Vec3, cross: Vec3, s: f32, twist: f32) -> Vec3 {
    let up = (Vec3::Z - a * a.z).normalize_or(Vec3::Z);
    let cross = (cross - a * cross.dot(a)).normalize_or(cross);
    let s = s.clamp(-1.0, 1.0);
    let m = cross * s + up * (1.0 - s * s).max(0.0).sqrt();
    (a * twist.cos() + m.cross(a) * twist.sin()).normalize_or(a)
}

/// Yarn axis from an in-plane travel direction `d` (unit) and a tilt `theta`
/// out of the plane (positive toward +N).
fn tilted_axis(d: Vec2, theta: f32) -> Vec3 {
    let (s, c) = theta.sin_cos();
    Vec3::new(d.x * c, d.y * c, s)
}

/// The in-plane unit perpendicular of `d` whose component along `along` is
/// positive (`along` is the axis the caller measures its offset on).
fn perp_toward(d: Vec2, along: Vec2) -> Vec3 {
    let p = Vec2::new(-d.y, d.x);
    let p = if p.dot(along) < 0.0 { -p } else { p };
    p.extend(0.0)
}

// --- knit -------------------------------------------------------------------
//
// Stockinette face, one stitch per square cell (ξ across, η down, both in
// [0, 1) per cell; `repeats` wales and `repeats` courses per tile). Each stitch
// is a loop of one course, all courses running to +u (knitted in the round):
//
// - front layer: the two legs of the V. They run from the apex (bottom
//   centre, η = KNIT_ETA1 > 1, reaching into the notch of the V below) up to
//   the top corners (η = KNIT_ETA0 < 0, beside the apex of the V above); a V
//   is 1.5 courses tall, so the V's of a wale nest. A leg's distance from the
//   wale centre grows as (distance from the apex)^1.5: the two legs lie side
//   by side low down and splay out at the top (about 20° from v there). The
//   apex ends are rounded. The yarn goes *up* the left leg (tangent ≈ (−x, −y)
//   in (u, v)) and *down* the right leg (≈ (−x, +y)). Along a leg the yarn
//   emerges from the back at its start and dives back at its end: the tilt is
//   dip·cos(πλ) for the travelled fraction λ ∈ [0, 1] (height ∝ sin(πλ)).
// - back layer, visible only in the openings between legs: the loop head,
//   an upward arc joining the tops of the two legs (travel +u), and the
//   sinker, a downward arc joining this stitch's right apex to the next
//   wale's left apex (travel +u). Both have tilt −dip·cos(πτ), continuing the
//   dive of the leg before and the rise of the leg after.
//
// Where two segments of one layer overlap, the one whose centreline is
// nearer wins (legs pressed side by side). Gap texels (c = 0) carry the
// tangent of the nearest segment, so a consumer that ignores coverage still
// sees plausible directions.

/// Top end of the legs (η, in cells), above the cell.
const KNIT_ETA0: f32 = -0.25;
/// Bottom end (apex) of the legs, below the cell: a V is taller than a
/// course, so the V's of consecutive courses nest.
const KNIT_ETA1: f32 = 1.25;
/// Horizontal distance of a leg's top from the wale centre (in cells).
const KNIT_TOP_SPREAD: f32 = 0.47;
/// Shape of a leg: its distance from the wale centre grows as the power
/// KNIT_LEG_CURVE of the distance from the apex, so the legs of a V lie close
/// together low down and splay out at the top, around the apex of the V above.
const KNIT_LEG_CURVE: f32 = 1.5;
/// Depth of the rounding of a leg's apex end (in cells).
const KNIT_APEX_ROUND: f32 = 0.12;
/// Height of the head and sinker arcs (in cells).
const KNIT_ARC: f32 = 0.12;
/// Largest per-stitch horizontal shift (in cells).
const KNIT_SHIFT: f32 = 0.015;
/// Largest relative jitter of twist and dip.
const JITTER_SCALE: f32 = 0.1;

#[derive(Clone, Copy, Debug, PartialEq)]
enum KnitSeg {
    LeftLeg,
    RightLeg,
    Head,
    Sinker,
}

/// One stitch's geometry, with its jitter.
struct Stitch {
    /// Yarn half-width across the wale (horizontal, in cells).
    b: f32,
    /// Half-distance between the leg centres at the apex.
    g: f32,
    /// How far a leg's top lies further out than its apex.
    spread: f32,
    shift: f32,
    twist: f32,
    dip: f32,
}

impl Stitch {
    fn new(params: &PatternParams, wale: i64, course: i64) -> Self {
        let reps = i64::from(params.repeats);
        let (i, r) = (wale.rem_euclid(reps) as u64, course.rem_euclid(reps) as u64);
        let seed = params.seed;
        let b = params.yarn_width / 4.0;
        let g = 0.5 * b;
        Self {
            b,
            g,
            spread: KNIT_TOP_SPREAD - g,
            shift: KNIT_SHIFT * jitter(seed, 1, i, r),
            twist: params.ply_twist_deg.to_radians() * (1.0 + JITTER_SCALE * jitter(seed, 2, i, r)),
            dip: params.dip_deg.to_radians() * (1.0 + JITTER_SCALE * jitter(seed, 3, i, r)),
        }
    }

    /// The span of the head (ξ at the leg tops).
    fn head_span(&self) -> (f32, f32) {
        let half = self.g + self.spread;
        (0.5 + self.shift - half, 0.5 + self.shift + half)
    }

    /// The span of the sinker (this right apex to the next wale's left apex).
    fn sinker_span(&self) -> (f32, f32) {
        (0.5 + self.shift + self.g, 1.5 + self.shift - self.g)
    }

    /// Where the point (ξ, η) lies relative to segment `seg`: the signed
    /// offset `s` across the yarn (1 = its edge), or None outside the
    /// segment's length.
    fn offset(&self, seg: KnitSeg, xi: f32, eta: f32) -> Option<f32> {
        match seg {
            KnitSeg::LeftLeg | KnitSeg::RightLeg => {
                if !(KNIT_ETA0..=KNIT_ETA1).contains(&eta) {
                    return None;
                }
                let (centre, _) = self.leg(seg, eta);
                let s = (xi - centre) / self.b;
                // The apex end is rounded, as the leg bends away to the back.
                let cut = KNIT_APEX_ROUND * (1.0 - (1.0 - s * s).max(0.0).sqrt());
                (eta <= KNIT_ETA1 - cut).then_some(s)
            }
            KnitSeg::Head | KnitSeg::Sinker => {
                let (lo, hi) = if seg == KnitSeg::Head { self.head_span() } else { self.sinker_span() };
                if !(lo..=hi).contains(&xi) {
                    return None;
                }
                let (centre, _) = self.arc(seg, (xi - lo) / (hi - lo), hi - lo);
                Some((eta - centre) / self.b)
            }
        }
    }

    /// A leg's centre ξ and dξ/dη at height η.
    fn leg(&self, seg: KnitSeg, eta: f32) -> (f32, f32) {
        let side = if seg == KnitSeg::LeftLeg { -1.0 } else { 1.0 };
        let span = KNIT_ETA1 - KNIT_ETA0;
        let q = (eta - KNIT_ETA0) / span;
        let rise = (1.0 - q).max(0.0);
        let centre = 0.5 + self.shift + side * (self.g + self.spread * rise.powf(KNIT_LEG_CURVE));
        let deriv = -side * self.spread * KNIT_LEG_CURVE * rise.powf(KNIT_LEG_CURVE - 1.0) / span;
        (centre, deriv)
    }

    /// An arc's centre η and dη/dξ at fraction τ of its span of width `w`.
    fn arc(&self, seg: KnitSeg, tau: f32, w: f32) -> (f32, f32) {
        let (base, dir) = if seg == KnitSeg::Head { (KNIT_ETA0, -1.0) } else { (KNIT_ETA1, 1.0) };
        let centre = base + dir * KNIT_ARC * (PI * tau).sin();
        let deriv = dir * KNIT_ARC * PI / w * (PI * tau).cos();
        (centre, deriv)
    }

    /// The fiber tangent of segment `seg` at (ξ, η), offset `s` across it.
    fn tangent(&self, seg: KnitSeg, xi: f32, eta: f32, s: f32) -> Vec3 {
        let (d, lambda, cross_axis, tilt_sign) = match seg {
            KnitSeg::LeftLeg | KnitSeg::RightLeg => {
                let (_, deriv) = self.leg(seg, eta);
                let q = (eta - KNIT_ETA0) / (KNIT_ETA1 - KNIT_ETA0);
                if seg == KnitSeg::LeftLeg {
                    // Travels up: from the apex (η = 1) to the top.
                    (-Vec2::new(deriv, 1.0), 1.0 - q, Vec2::X, 1.0)
                } else {
                    (Vec2::new(deriv, 1.0), q, Vec2::X, 1.0)
                }
            }
            KnitSeg::Head | KnitSeg::Sinker => {
                let (lo, hi) = if seg == KnitSeg::Head { self.head_span() } else { self.sinker_span() };
                let tau = ((xi - lo) / (hi - lo)).clamp(0.0, 1.0);
                let (_, deriv) = self.arc(seg, tau, hi - lo);
                (Vec2::new(1.0, deriv), tau, Vec2::Y, -1.0)
            }
        };
        let d = d.normalize_or(Vec2::Y);
        let theta = tilt_sign * self.dip * (PI * lambda).cos();
        let a = tilted_axis(d, theta);
        ply_fiber(a, perp_toward(d, cross_axis), s, self.twist)
    }
}

/// A candidate segment at one texel.
struct KnitHit {
    /// 0: on a front yarn, 1: on a back yarn, 2: outside any yarn.
    layer: u8,
    wale: i64,
    course: i64,
    seg: KnitSeg,
    xi: f32,
    eta: f32,
    s: f32,
}

fn knit_texel(params: &PatternParams, x: u32, y: u32) -> Texel {
    let cell = params.resolution / params.repeats;
    let (wale0, course0) = (i64::from(x / cell), i64::from(y / cell));
    // Cell-local texel position, in texels, so every cell sees the same
    // coordinates bit for bit.
    let (lx, ly) = (i64::from(x % cell), i64::from(y % cell));
    let cellf = cell as f32;
    let mut best: Option<KnitHit> = None;
    for dc in -1i64..=1 {
        for dw in -1i64..=1 {
            let (wale, course) = (wale0 + dw, course0 + dc);
            let stitch = Stitch::new(params, wale, course);
            let xi = ((lx - dw * i64::from(cell)) as f32 + 0.5) / cellf;
            let eta = ((ly - dc * i64::from(cell)) as f32 + 0.5) / cellf;
            for seg in [KnitSeg::LeftLeg, KnitSeg::RightLeg, KnitSeg::Head, KnitSeg::Sinker] {
                let Some(s) = stitch.offset(seg, xi, eta) else {
                    continue;
                };
                let front = matches!(seg, KnitSeg::LeftLeg | KnitSeg::RightLeg);
                let layer = if s.abs() > 1.0 {
                    2
                } else if front {
                    0
                } else {
                    1
                };
                let better = match &best {
                    None => true,
                    Some(b) => layer < b.layer || (layer == b.layer && s.abs() < b.s.abs()),
                };
                if better {
                    best = Some(KnitHit { layer, wale, course, seg, xi, eta, s });
                }
            }
        }
    }
    match best {
        Some(hit) => {
            let stitch = Stitch::new(params, hit.wale, hit.course);
            Texel { t: stitch.tangent(hit.seg, hit.xi, hit.eta, hit.s), c: if hit.layer < 2 { 1.0 } else { 0.0 } }
        }
        None => Texel { t: Vec3::Y, c: 0.0 },
    }
}

// --- woven ------------------------------------------------------------------
//
// Warp yarns run along +v, weft yarns along +u, `harness` of each per weave
// repeat. At a crossing the weave decides which is on top (plain: (i + j)
// even → warp; 2/2 twill: (i − j) mod 4 < 2 → warp; satin: weft only where
// (i − 2j) mod 5 = 0). Between crossings each yarn is visible where it is not
// covered. Crimp: with the states σ_k = ±1 (over / under) at the crossing
// centres along a yarn, the yarn tilts by dip·(σ_{k+1} − σ_k)/2·sin(πf) at
// fraction f between crossings k and k+1 (height ∝ a cosine blend of the
// states): flat on floats, steepest where it passes between two cross yarns.
// Gaps (1 − yarn_width of the pitch on each axis) have c = 0 and carry the
// tangent of the nearer yarn.

/// Largest per-yarn shift of the yarn centre (in pitches).
const WOVEN_SHIFT: f32 = 0.03;

/// Whether warp `i` lies over weft `j`.
fn warp_up(pattern: Pattern, i: i64, j: i64) -> bool {
    match pattern {
        Pattern::Plain => (i + j).rem_euclid(2) == 0,
        Pattern::Twill => (i - j).rem_euclid(4) < 2,
        Pattern::Satin => (i - 2 * j).rem_euclid(5) != 0,
        Pattern::Knit => true,
    }
}

/// Per-yarn jitter: (centre shift, twist scale, dip scale). `axis` 0 = warp,
/// 1 = weft; `index` is taken modulo the yarns per tile.
fn yarn_jitter(params: &PatternParams, axis: u64, index: i64, yarns: i64) -> (f32, f32, f32) {
    let k = index.rem_euclid(yarns) as u64;
    let s = params.seed;
    (
        WOVEN_SHIFT * jitter(s, 10 + axis, k, 0),
        1.0 + JITTER_SCALE * jitter(s, 12 + axis, k, 0),
        1.0 + JITTER_SCALE * jitter(s, 14 + axis, k, 0),
    )
}

/// The nearest yarn of one family to position `g` (in pitches, local to the
/// repeat starting at yarn `base`): (global index, signed offset s).
fn nearest_yarn(params: &PatternParams, axis: u64, base: i64, g: f32, yarns: i64) -> (i64, f32) {
    let half = 0.5 * params.yarn_width;
    let k0 = g.floor() as i64;
    let mut best = (base + k0, f32::INFINITY);
    for dk in -1..=1 {
        let k = k0 + dk;
        let (shift, _, _) = yarn_jitter(params, axis, base + k, yarns);
        let s = (g - (k as f32 + 0.5 + shift)) / half;
        if s.abs() < best.1.abs() {
            best = (base + k, s);
        }
    }
    best
}

fn woven_texel(pattern: Pattern, harness: u32, params: &PatternParams, x: u32, y: u32) -> Texel {
    let period = params.resolution / params.repeats;
    let h = i64::from(harness);
    let yarns = i64::from(params.repeats) * h;
    let scale = harness as f32 / period as f32;
    // Local positions in pitches inside the repeat, and the repeat's first yarn.
    let gu = ((x % period) as f32 + 0.5) * scale;
    let gv = ((y % period) as f32 + 0.5) * scale;
    let (base_u, base_v) = (i64::from(x / period) * h, i64::from(y / period) * h);

    let (warp, s_warp) = nearest_yarn(params, 0, base_u, gu, yarns);
    let (weft, s_weft) = nearest_yarn(params, 1, base_v, gv, yarns);
    let in_warp = s_warp.abs() <= 1.0;
    let in_weft = s_weft.abs() <= 1.0;
    let warp_on_top = match (in_warp, in_weft) {
        (true, true) => warp_up(pattern, warp, weft),
        (true, false) => true,
        (false, true) => false,
        // Gap: the nearer yarn lends its tangent.
        (false, false) => s_warp.abs() <= s_weft.abs(),
    };
    let c = if in_warp || in_weft { 1.0 } else { 0.0 };

    // Crimp of the visible yarn along its own length.
    let (index, s, along, along_base, axis) =
        if warp_on_top { (warp, s_warp, gv, base_v, 0) } else { (weft, s_weft, gu, base_u, 1) };
    let state = |k: i64| -> f32 {
        let over =
            if axis == 0 { warp_up(pattern, index, along_base + k) } else { !warp_up(pattern, along_base + k, index) };
        if over {
            1.0
        } else {
            -1.0
        }
    };
    let k = (along - 0.5).floor();
    let f = along - 0.5 - k;
    let k = k as i64;
    let slope = 0.5 * (state(k + 1) - state(k)) * (PI * f).sin();
    let (_, twist_scale, dip_scale) = yarn_jitter(params, axis, index, yarns);
    let theta = params.dip_deg.to_radians() * dip_scale * slope;
    let (d, cross) = if axis == 0 { (Vec2::Y, Vec3::X) } else { (Vec2::X, Vec3::Y) };
    let a = tilted_axis(d, theta);
    let t = ply_fiber(a, cross, s, params.ply_twist_deg.to_radians() * twist_scale);
    Texel { t, c }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn temp_path(name: &str) -> PathBuf {
        use std::sync::atomic::{AtomicU64, Ordering};
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        std::env::temp_dir().join(format!("fiberlod-tmap-{}-{n}-{name}", std::process::id()))
    }

    fn gen(p: Pattern) -> TangentMap {
        match generate(p, &PatternParams::default_for(p)) {
            Ok(m) => m,
            Err(e) => panic!("generate {p}: {e}"),
        }
    }

    fn texel_error(e: Error) -> (PathBuf, u32, u32, String) {
        match e {
            Error::Texel { path, x, y, msg } => (path, x, y, msg),
            other => panic!("expected Error::Texel, got {other:?}"),
        }
    }

    fn format_error(e: Error) -> (PathBuf, String) {
        match e {
            Error::Format { path, msg } => (path, msg),
            other => panic!("expected Error::Format, got {other:?}"),
        }
    }

    fn param_error(e: Error) -> (String, String) {
        match e {
            Error::Param { name, msg } => (name, msg),
            other => panic!("expected Error::Param, got {other:?}"),
        }
    }

    /// A small float RGBA EXR with every texel (1, 0, 0, 1) except one.
    fn write_exr_with(path: &Path, at: (u32, u32), px: [f32; 4]) {
        let img = ImageBuffer::<Rgba<f32>, Vec<f32>>::from_fn(8, 8, |x, y| {
            if (x, y) == at {
                Rgba(px)
            } else {
                Rgba([1.0, 0.0, 0.0, 1.0])
            }
        });
        img.save_with_format(path, ImageFormat::OpenExr).unwrap();
    }

    #[test]
    fn generate_is_deterministic() {
        for p in Pattern::ALL {
            let (a, b) = (gen(p), gen(p));
            assert_eq!(a.texels().len(), b.texels().len());
            for (ta, tb) in a.texels().iter().zip(b.texels()) {
                assert_eq!(ta.t.to_array().map(f32::to_bits), tb.t.to_array().map(f32::to_bits));
                assert_eq!(ta.c.to_bits(), tb.c.to_bits());
            }
            // The seed matters.
            let mut params = PatternParams::default_for(p);
            params.seed = 2;
            let c = generate(p, &params).unwrap();
            assert_ne!(a, c, "{p}: the seed changes nothing");
        }
    }

    #[test]
    fn tangents_are_unit_and_coverage_binary() {
        for p in Pattern::ALL {
            let m = gen(p);
            assert_eq!((m.width(), m.height()), (256, 256));
            for t in m.texels() {
                assert!((t.t.length() - 1.0).abs() <= 1e-5, "{p}: |t| = {}", t.t.length());
                assert!(t.c == 0.0 || t.c == 1.0, "{p}: c = {}", t.c);
            }
        }
    }

    /// Mean absolute difference between texel (x, y) and its neighbour
    /// (x + dx, y + dy), averaged over the line through (x, y) across the
    /// direction of (dx, dy).
    fn line_diff(m: &TangentMap, k: i64, vertical: bool) -> f32 {
        let n = i64::from(m.width());
        let mut sum = 0.0;
        for j in 0..n {
            let (a, b) = if vertical { (m.at(k, j), m.at(k + 1, j)) } else { (m.at(j, k), m.at(j, k + 1)) };
            sum += (a.t - b.t).length() + (a.c - b.c).abs();
        }
        sum / n as f32
    }

    #[test]
    fn tiles_are_seamless() {
        for p in Pattern::ALL {
            let params = PatternParams::default_for(p);
            let m = generate(p, &params).unwrap();
            let n = i64::from(params.resolution);
            // The pattern function itself has the tile as its period, so the
            // neighbours across the seam are the ones the pattern continues
            // with (bit for bit).
            let nu = params.resolution;
            for y in 0..nu {
                for x in 0..nu {
                    let t = *m.at(i64::from(x), i64::from(y));
                    for (dx, dy) in [(nu, 0), (0, nu), (nu, nu), (2 * nu, 3 * nu)] {
                        let raw = pattern_texel(p, &params, x + dx, y + dy);
                        assert_eq!(Texel { t: unit(raw.t), ..raw }, t, "{p} ({x}, {y})");
                    }
                }
            }
            // And statistically: the jump across the seam is like the jumps
            // at the same place in the pattern inside the tile (which vary
            // with the jitter).
            let period = n / i64::from(params.repeats);
            for vertical in [true, false] {
                let seam = line_diff(&m, n - 1, vertical);
                // The same place in the pattern, one period inside the tile.
                let same_phase_max = (1..i64::from(params.repeats))
                    .map(|r| line_diff(&m, r * period - 1, vertical))
                    .fold(0.0f32, f32::max);
                assert!(seam <= 1.5 * same_phase_max + 1e-3, "{p}: seam {seam} vs same phase {same_phase_max}");
            }
        }
    }

    #[test]
    fn coverage_is_sensible() {
        for p in Pattern::ALL {
            let m = gen(p);
            let c = m.coverage_mean();
            let (lo, hi) = if p == Pattern::Knit {
                (0.80, 0.995)
            } else {
                // 1 − (1 − 0.85)² ≈ 0.978, give or take the jitter.
                (0.94, 0.995)
            };
            assert!((lo..=hi).contains(&c), "{p}: coverage {c}");
        }
        // Thinner yarns leave more gap.
        let mut params = PatternParams::default_for(Pattern::Plain);
        params.yarn_width = 0.5;
        let c = generate(Pattern::Plain, &params).unwrap().coverage_mean();
        assert!((0.70..=0.80).contains(&c), "plain at yarn width 0.5: {c}");
    }

    #[test]
    fn knit_dips_out_of_plane() {
        let params = PatternParams::default_for(Pattern::Knit);
        let m = generate(Pattern::Knit, &params).unwrap();
        let bound = (params.dip_deg.to_radians() / 2.0).sin();
        let steep = m.texels().iter().filter(|t| t.c > 0.0 && t.t.z.abs() > bound).count();
        assert!(steep as f32 > 0.02 * m.texels().len() as f32, "only {steep} texels with |z| > {bound}");
        // The dip tilts both ways: into and out of the fabric.
        assert!(m.texels().iter().any(|t| t.c > 0.0 && t.t.z > bound));
        assert!(m.texels().iter().any(|t| t.c > 0.0 && t.t.z < -bound));
        // Both legs of the V are present, with their consistent directions:
        // up the left leg and down the right one. (The twist turns one more
        // upright and the other more slanted, so they do not mirror exactly.)
        let count = |f: &dyn Fn(Vec3) -> bool| m.texels().iter().filter(|t| t.c > 0.0 && f(t.t)).count();
        let (up, down) = (count(&|t| t.y < -0.5), count(&|t| t.y > 0.5));
        assert!(up > 15_000 && down > 15_000, "{up} {down}");
    }

    #[test]
    fn woven_directions_and_crimp() {
        for p in [Pattern::Plain, Pattern::Twill, Pattern::Satin] {
            let params = PatternParams::default_for(p);
            let m = generate(p, &params).unwrap();
            // Warps run to +v, wefts to +u: the travel component is positive.
            for t in m.texels().iter().filter(|t| t.c > 0.0) {
                assert!(t.t.x.max(t.t.y) > 0.5, "{p}: {:?}", t.t);
            }
            // Crimp tilts the yarns, and with the twist some texels leave the
            // plane by more than the crimp angle.
            let dip = params.dip_deg.to_radians().sin();
            assert!(m.texels().iter().any(|t| t.t.z > dip));
            assert!(m.texels().iter().any(|t| t.t.z < -dip));
        }
    }

    #[test]
    fn weaves_differ() {
        let plain = gen(Pattern::Plain);
        for p in [Pattern::Twill, Pattern::Satin] {
            let other = gen(p);
            let differing =
                plain.texels().iter().zip(other.texels()).filter(|(a, b)| (a.t - b.t).length() > 0.1).count();
            assert!(
                differing as f32 > 0.1 * plain.texels().len() as f32,
                "{p} differs from plain in only {differing} texels"
            );
        }
        // Twill has a diagonal: the visible-warp mask shifted by one yarn
        // right and one down matches itself better than plain's does.
        let warp = |m: &TangentMap, x: i64, y: i64| m.at(x, y).t.y > m.at(x, y).t.x;
        let diag_match = |m: &TangentMap| {
            let yarn = 256 / (8 * 4);
            let mut same = 0;
            for y in 0..256 {
                for x in 0..256 {
                    same += usize::from(warp(m, x, y) == warp(m, x + yarn, y + yarn));
                }
            }
            same
        };
        let twill = gen(Pattern::Twill);
        assert!(diag_match(&twill) > diag_match(&plain));
    }

    #[test]
    fn wrapping_access() {
        let m = gen(Pattern::Knit);
        let (w, h) = (i64::from(m.width()), i64::from(m.height()));
        assert_eq!(m.at(-1, -1), m.at(w - 1, h - 1));
        assert_eq!(m.at(w, 0), m.at(0, 0));
        assert_eq!(m.at(3 - 5 * w, 7 + 9 * h), m.at(3, 7));
        assert_eq!(m.at(i64::MIN, i64::MAX), m.at(i64::MIN.rem_euclid(w), i64::MAX.rem_euclid(h)));
        assert_eq!(m.at(5, 2), &m.texels()[(2 * w + 5) as usize]);
    }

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
    fn pow2_square_requirement() {
        let texels = |n: usize| vec![Texel { t: Vec3::X, c: 1.0 }; n];
        let path = Path::new("map.png");
        let m = TangentMap::new(256, 200, texels(256 * 200)).unwrap();
        let (p, msg) = format_error(m.require_pow2_square(path).unwrap_err());
        assert_eq!(p, path);
        assert_eq!(msg, "256×200 is not a square power of two; the MIP pyramid needs one");
        let m = TangentMap::new(48, 48, texels(48 * 48)).unwrap();
        assert!(m.require_pow2_square(path).is_err());
        let m = TangentMap::new(64, 64, texels(64 * 64)).unwrap();
        assert!(m.require_pow2_square(path).is_ok());
        let m = TangentMap::new(1, 1, texels(1)).unwrap();
        assert!(m.require_pow2_square(path).is_ok());
    }

    #[test]
    fn new_validates() {
        let good = Texel { t: Vec3::X, c: 1.0 };
        let (name, _) = param_error(TangentMap::new(4, 4, vec![good; 15]).unwrap_err());
        assert_eq!(name, "texels");
        param_error(TangentMap::new(0, 4, vec![]).unwrap_err());
        let mut texels = vec![good; 16];
        texels[6].t = Vec3::new(f32::NAN, 0.0, 0.0);
        let (p, x, y, msg) = texel_error(TangentMap::new(4, 4, texels.clone()).unwrap_err());
        assert_eq!((p.as_path(), x, y, msg.as_str()), (Path::new("<memory>"), 2, 1, "tangent is NaN"));
        texels[6].t = Vec3::X * 1.01;
        texel_error(TangentMap::new(4, 4, texels.clone()).unwrap_err());
        texels[6].t = Vec3::X * 1.0005;
        let m = TangentMap::new(4, 4, texels).unwrap();
        assert!((m.at(2, 1).t.length() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn bad_params_are_refused() {
        let p = PatternParams::default_for(Pattern::Knit);
        let cases: Vec<(&str, PatternParams)> = vec![
            ("resolution", PatternParams { resolution: 100, ..p.clone() }),
            ("resolution", PatternParams { resolution: 4, ..p.clone() }),
            ("resolution", PatternParams { resolution: 1 << 20, ..p.clone() }),
            ("yarn_width", PatternParams { yarn_width: 0.0, ..p.clone() }),
            ("yarn_width", PatternParams { yarn_width: 1.2, ..p.clone() }),
            ("yarn_width", PatternParams { yarn_width: f32::NAN, ..p.clone() }),
            ("repeats", PatternParams { repeats: 0, ..p.clone() }),
            ("repeats", PatternParams { repeats: 3, ..p.clone() }),
            ("repeats", PatternParams { repeats: 64, ..p.clone() }),
            ("ply_twist_deg", PatternParams { ply_twist_deg: 90.0, ..p.clone() }),
            ("dip_deg", PatternParams { dip_deg: -1.0, ..p.clone() }),
            ("dip_deg", PatternParams { dip_deg: f32::NAN, ..p.clone() }),
        ];
        for (field, params) in cases {
            let (name, msg) = param_error(generate(Pattern::Knit, &params).unwrap_err());
            assert_eq!(name, field, "{msg}");
        }
        // Satin needs 5 yarns of at least 2 texels per repeat.
        let satin = PatternParams { resolution: 64, repeats: 8, ..PatternParams::default_for(Pattern::Satin) };
        param_error(generate(Pattern::Satin, &satin).unwrap_err());
        assert!(generate(Pattern::Plain, &satin).is_ok());
    }

    #[test]
    fn small_and_large_tiles() {
        for p in Pattern::ALL {
            let params = PatternParams {
                resolution: if p.is_woven() { 16 } else { 8 },
                repeats: 1,
                ..PatternParams::default_for(p)
            };
            let m = generate(p, &params).unwrap();
            assert_eq!(m.width(), params.resolution);
        }
        let params = PatternParams { resolution: 1024, ..PatternParams::default_for(Pattern::Knit) };
        let m = generate(Pattern::Knit, &params).unwrap();
        // Same stitch count, finer sampling: about the same coverage.
        let c0 = gen(Pattern::Knit).coverage_mean();
        assert!((m.coverage_mean() - c0).abs() < 0.01);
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

    #[test]
    fn pattern_names() {
        for p in Pattern::ALL {
            assert_eq!(p.to_string().parse::<Pattern>().unwrap(), p);
            let json = serde_json::to_string(&p).unwrap();
            assert_eq!(json, format!("\"{p}\""));
            assert_eq!(serde_json::from_str::<Pattern>(&json).unwrap(), p);
        }
        assert_eq!("Twill".parse::<Pattern>().unwrap(), Pattern::Twill);
        let (name, msg) = param_error("herringbone".parse::<Pattern>().unwrap_err());
        assert_eq!(name, "pattern");
        assert!(msg.contains("herringbone"));
        let d = PatternParams::default_for(Pattern::Knit);
        assert_eq!((d.resolution, d.repeats, d.dip_deg), (256, 4, 30.0));
        let d = PatternParams::default_for(Pattern::Satin);
        assert_eq!((d.repeats, d.dip_deg, d.yarn_width, d.ply_twist_deg, d.seed), (8, 12.0, 0.85, 25.0, 1));
        let json = serde_json::to_string(&d).unwrap();
        assert_eq!(serde_json::from_str::<PatternParams>(&json).unwrap(), d);
    }
}
