//! The tangent map as a value: a row-major grid of texels that tiles.

use super::validate::{check_all, RawTexel, NEW_LENGTH_TOLERANCE};
use crate::error::{Error, Result};
use glam::Vec3;
use std::path::Path;

/// One texel: a unit fiber tangent in `(T, B, N)` and a coverage in `[0, 1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Texel {
    /// The unit fiber tangent in `(T, B, N)`.
    pub t: Vec3,
    /// The coverage in `[0, 1]`; 0 is a gap with no fiber.
    pub c: f32,
}

/// A tiling map of fiber tangents and coverage (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct TangentMap {
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) texels: Vec<Texel>,
    /// Each texel's linear RGB yarn colour in `[0, 1]`, row-major; empty
    /// for an uncoloured (white) map (MATH.md §2.6).
    pub(super) colour: Vec<Vec3>,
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
        Ok(Self { width, height, texels, colour: Vec::new() })
    }

    /// Width in texels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in texels.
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

    /// The map with a yarn colour per texel: linear RGB, row-major, each
    /// channel in `[0, 1]` (MATH.md §2.6). Refuses a count other than the
    /// texels' and a channel outside `[0, 1]` or NaN, naming the texel.
    pub fn with_colour(mut self, colour: Vec<Vec3>) -> Result<Self> {
        if colour.len() != self.texels.len() {
            return Err(Error::param(
                "colour map",
                format!("{} colours for a {}×{} tangent map", colour.len(), self.width, self.height),
            ));
        }
        if let Some(i) = colour.iter().position(|c| !c.to_array().iter().all(|v| (0.0..=1.0).contains(v))) {
            let (x, y) = (i as u32 % self.width, i as u32 / self.width);
            return Err(Error::param(
                "colour map",
                format!("texel ({x}, {y}) has colour {:?}; every channel must be in [0, 1]", colour[i].to_array()),
            ));
        }
        self.colour = colour;
        Ok(self)
    }

    /// The linear RGB yarn colour per texel, row-major; `None` for an
    /// uncoloured map, whose yarn is white.
    pub fn colour(&self) -> Option<&[Vec3]> {
        (!self.colour.is_empty()).then_some(&self.colour[..])
    }

    /// The colour at `(x, y)`, wrapped like [`TangentMap::at`]; white for an
    /// uncoloured map.
    pub fn colour_at(&self, x: i64, y: i64) -> Vec3 {
        if self.colour.is_empty() {
            return Vec3::ONE;
        }
        let xi = x.rem_euclid(i64::from(self.width)) as usize;
        let yi = y.rem_euclid(i64::from(self.height)) as usize;
        self.colour[yi * self.width as usize + xi]
    }

    /// Mean coverage over the tile.
    pub fn coverage_mean(&self) -> f32 {
        let sum: f64 = self.texels.iter().map(|t| f64::from(t.c)).sum();
        (sum / self.texels.len() as f64) as f32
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::test_util::*;
    use crate::texture::Pattern;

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
}
