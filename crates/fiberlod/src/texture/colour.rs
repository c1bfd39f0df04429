//! The colour map of a weave: at each texel of a woven tile, the colour of
//! the yarn on top (DESIGN.md, "Weave drafts (WIF)").
//!
//! It is written beside a draft's tangent map as an 8-bit sRGB PNG; the
//! colours are the draft's own 8-bit values, taken as sRGB. A gap (coverage
//! 0) has the colour of the nearer yarn, whose tangent it carries.
//!
//! Any colour map loads beside a tangent map ([`load_linear`]): a PNG is
//! sRGB (8 or 16 bits), an EXR linear. The renderer works in linear RGB
//! (MATH.md §2.6).

use super::patterns::Top;
use crate::error::{Error, Result};
use glam::Vec3;
use image::{ImageBuffer, ImageFormat, Rgb};
use std::io::Cursor;
use std::path::{Path, PathBuf};

/// The sRGB transfer function's inverse (IEC 61966-2-1): an encoded value
/// in `[0, 1]` to linear.
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// The colour map a tangent map file has beside it: `map.png` →
/// `map.colour.png` (what `fiberlod pattern --wif` writes), or
/// `map.colour.exr` when only that exists. `None` when neither does.
pub fn sidecar(map: &Path) -> Option<PathBuf> {
    let stem = map.file_stem()?.to_string_lossy().into_owned();
    ["png", "exr"].into_iter().map(|ext| map.with_file_name(format!("{stem}.colour.{ext}"))).find(|p| p.is_file())
}

/// Reads a colour map of `width × height` texels as linear RGB, row-major:
/// a PNG (8 or 16 bits, RGB or RGBA, alpha ignored) is sRGB-decoded, an
/// EXR is taken as linear and must lie in `[0, 1]`. Refuses another size,
/// extension or a channel out of range, naming the file (and texel).
pub fn load_linear(path: &Path, width: u32, height: u32) -> Result<Vec<Vec3>> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let (format, srgb) = match ext.as_deref() {
        Some("png") => (ImageFormat::Png, true),
        Some("exr") => (ImageFormat::OpenExr, false),
        _ => return Err(Error::format(path, "a colour map must be .png (sRGB) or .exr (linear)")),
    };
    let bytes = crate::fs::read_regular(path, crate::fs::MAX_INPUT)?;
    let img = image::load_from_memory_with_format(&bytes, format)
        .map_err(|e| Error::format(path, format!("cannot decode the colour map: {e}")))?;
    if (img.width(), img.height()) != (width, height) {
        return Err(Error::format(
            path,
            format!(
                "the colour map is {}×{} but its tangent map is {width}×{height}; they must match",
                img.width(),
                img.height()
            ),
        ));
    }
    let rgb = img.to_rgb32f();
    let mut out = Vec::with_capacity(rgb.len() / 3);
    for (i, px) in rgb.pixels().enumerate() {
        let c = Vec3::from_array(px.0);
        if !c.to_array().iter().all(|v| (0.0..=1.0).contains(v)) {
            let (x, y) = (i as u32 % width, i as u32 / width);
            return Err(Error::format(
                path,
                format!("texel ({x}, {y}) has colour {:?}; a linear colour must lie in [0, 1]", px.0),
            ));
        }
        out.push(if srgb { c.to_array().map(srgb_to_linear).into() } else { c });
    }
    Ok(out)
}

/// A `size × size` grid of 8-bit sRGB colours, row-major.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ColourMap {
    size: u32,
    rgb: Vec<[u8; 3]>,
}

impl ColourMap {
    /// The colours of a woven tile from the yarns on top at its texels
    /// ([`crate::texture::generate_weave`]'s second output) and the colour
    /// of each warp and weft of the repeat. Refuses a count of texels other
    /// than `size²` and a yarn without a colour.
    pub fn of_weave(size: u32, tops: &[Top], warp: &[[u8; 3]], weft: &[[u8; 3]]) -> Result<Self> {
        if tops.len() as u64 != u64::from(size) * u64::from(size) {
            return Err(Error::param("colour map", format!("{size}² texels, but {} yarns on top", tops.len())));
        }
        let rgb = tops
            .iter()
            .map(|top| match *top {
                Top::Warp(i) => warp.get(i as usize).copied().ok_or(("warp", i)),
                Top::Weft(j) => weft.get(j as usize).copied().ok_or(("weft", j)),
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|(family, k)| Error::param("colour map", format!("{family} {k} has no colour")))?;
        Ok(Self { size, rgb })
    }

    /// A map of `size × size` colours given row-major (8-bit sRGB);
    /// refuses any other count.
    pub fn from_rgb(size: u32, rgb: Vec<[u8; 3]>) -> Result<Self> {
        if rgb.len() as u64 != u64::from(size) * u64::from(size) || size == 0 {
            return Err(Error::param("colour map", format!("{size}² texels, but {} colours", rgb.len())));
        }
        Ok(Self { size, rgb })
    }

    /// The side in texels.
    pub fn size(&self) -> u32 {
        self.size
    }

    /// The colour at texel (x, y) (inside the tile).
    pub fn at(&self, x: u32, y: u32) -> [u8; 3] {
        self.rgb[y as usize * self.size as usize + x as usize]
    }

    /// The map as linear RGB, row-major (each 8-bit value sRGB-decoded).
    pub fn to_linear(&self) -> Vec<Vec3> {
        self.rgb.iter().map(|c| c.map(|v| srgb_to_linear(f32::from(v) / 255.0)).into()).collect()
    }

    /// The bytes of an 8-bit RGB PNG of the map (`path` names it in errors
    /// and must end in `.png`).
    pub fn encode_png(&self, path: &Path) -> Result<Vec<u8>> {
        let png = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("png"));
        if !png {
            return Err(Error::format(path, "a colour map is always PNG; name it *.png"));
        }
        let data = self.rgb.iter().flatten().copied().collect();
        let img = ImageBuffer::<Rgb<u8>, Vec<u8>>::from_raw(self.size, self.size, data)
            .ok_or_else(|| Error::format(path, "colour buffer does not match the size"))?;
        let mut bytes = Cursor::new(Vec::new());
        img.write_to(&mut bytes, ImageFormat::Png)
            .map_err(|e| Error::format(path, format!("cannot encode PNG: {e}")))?;
        Ok(bytes.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::{generate_weave, Drawdown, Pattern, PatternParams};

    /// Red warps and blue wefts on a 2/2 twill: each texel has the colour
    /// of the yarn whose direction it has, half of each, and the PNG reads
    /// back the same.
    #[test]
    fn the_colour_is_the_yarn_on_top() {
        let (red, blue) = ([200, 10, 10], [10, 10, 200]);
        let weave = Drawdown::builtin(Pattern::Twill).unwrap();
        let params = PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Twill) };
        let (map, tops) = generate_weave(&weave, &params).unwrap();
        let colours = ColourMap::of_weave(64, &tops, &[red; 4], &[blue; 4]).unwrap();
        let mut reds = 0;
        for y in 0..64 {
            for x in 0..64 {
                let t = map.at(i64::from(x), i64::from(y)).t;
                let want = if t.y > t.x { red } else { blue };
                assert_eq!(colours.at(x, y), want, "({x}, {y})");
                reds += usize::from(want == red);
            }
        }
        assert!((0.4..0.6).contains(&(reds as f32 / 4096.0)), "{reds}");
        let bytes = colours.encode_png(Path::new("c.PNG")).unwrap();
        let back = image::load_from_memory(&bytes).unwrap().to_rgb8();
        assert_eq!((back.width(), back.height()), (64, 64));
        assert_eq!(back.get_pixel(5, 7).0, colours.at(5, 7));
        assert!(colours.encode_png(Path::new("c.exr")).is_err());
        // A yarn without a colour is refused.
        let e = ColourMap::of_weave(64, &tops, &[red; 3], &[blue; 4]).unwrap_err().to_string();
        assert!(e.contains("warp 3 has no colour"), "{e}");
    }

    /// A map given its colours row-major reads them back by (x, y); any
    /// other count is refused.
    #[test]
    fn colours_given_row_major() {
        let c = ColourMap::from_rgb(2, vec![[1, 2, 3], [4, 5, 6], [7, 8, 9], [10, 11, 12]]).unwrap();
        assert_eq!((c.at(1, 0), c.at(0, 1)), ([4, 5, 6], [7, 8, 9]));
        let e = ColourMap::from_rgb(2, vec![[0; 3]; 3]).unwrap_err().to_string();
        assert!(e.contains("2² texels, but 3 colours"), "{e}");
        assert!(ColourMap::from_rgb(0, vec![]).is_err());
    }
}
