//! Environment light (MATH.md §11): an equirectangular map of incident
//! radiance over the whole sphere, from a file (`.exr`, `.hdr`) or built in
//! (`sky`, `studio`), with an intensity and a turn about the up axis.
//!
//! Convention (§11.1): `z` is up (the scenes' and the plane's normal);
//! texel `(x, y)` of a `2h × h` map covers polar angles
//! `θ ∈ [π y / h, π (y+1) / h)` from `+z` (row 0 is the zenith) and
//! azimuths `φ ∈ [2π x / w, 2π (x+1) / w)` from `+x` towards `+y`, turned by
//! the rotation. Radiance is constant over a texel (nearest lookup): what
//! the Monte Carlo reference integrates and the light cut partitions are
//! the same piecewise-constant function, so neither has a resampling error
//! of its own.
//!
//! What it cannot do: no MIP chain of the map (the filtered methods shade
//! it as a light cut, [`cut`], and TT as one blurred value per view,
//! [`shade`]), no compressed or tiled HDR formats, and
//! an image's usual `y`-up convention must be turned to `z`-up by the
//! caller (the map's top row is the zenith whatever the file's axis).

pub mod builtin;
pub mod cut;
pub mod reference;
pub mod sampling;
pub mod shade;

use crate::error::{Error, Result};
use glam::{DVec3, Vec3};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

pub use cut::{cut, EnvLight};
pub use sampling::Sampler;

/// The largest map read or built: 16384 × 8192 texels.
pub const MAX_HEIGHT: u32 = 8192;

/// An equirectangular environment map (see the module's convention).
#[derive(Clone, Debug, PartialEq)]
pub struct Environment {
    width: u32,
    height: u32,
    /// Linear RGB radiance, row-major, row 0 the zenith.
    radiance: Vec<Vec3>,
    /// The turn about `+z`, radians, added to every texel's azimuth.
    rotation: f64,
    /// What the map is, for errors and reports (`builtin:sky`, a path).
    name: String,
}

impl Environment {
    /// A `width × height` map of `radiance` (row-major, row 0 the zenith):
    /// `width = 2 · height`, `2 ≤ height ≤ MAX_HEIGHT`, and every texel
    /// finite and non-negative; `name` names the map in errors.
    pub fn new(width: u32, height: u32, radiance: Vec<Vec3>, name: &str) -> Result<Environment> {
        let path = PathBuf::from(name);
        if width != 2 * height || !(2..=MAX_HEIGHT).contains(&height) {
            return Err(Error::format(
                path,
                format!(
                    "an equirectangular map is twice as wide as high (2:1), 4×2 to {}×{MAX_HEIGHT} texels; this one \
is {width}×{height}",
                    2 * MAX_HEIGHT
                ),
            ));
        }
        if radiance.len() != (width * height) as usize {
            return Err(Error::format(path, format!("{} texels for {width}×{height}", radiance.len())));
        }
        if let Some(i) = radiance.iter().position(|v| !v.is_finite() || v.min_element() < 0.0) {
            let (x, y) = (i as u32 % width, i as u32 / width);
            let what = if radiance[i].is_finite() { "is negative" } else { "is not finite" };
            return Err(Error::Texel {
                path,
                x,
                y,
                msg: format!("radiance {} {what}: an environment's radiance is ≥ 0", radiance[i]),
            });
        }
        Ok(Environment { width, height, radiance, rotation: 0.0, name: name.into() })
    }

    /// Reads an `.exr` (linear) or `.hdr` (Radiance RGBE) equirectangular map.
    pub fn load(path: &Path) -> Result<Environment> {
        let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
        let format = match ext.as_str() {
            "exr" => image::ImageFormat::OpenExr,
            "hdr" => image::ImageFormat::Hdr,
            _ => {
                return Err(Error::format(
                    path,
                    format!("unknown environment format '.{ext}' (expected an equirectangular .exr or .hdr)"),
                ))
            }
        };
        let bytes = crate::fs::read_regular(path, crate::fs::MAX_INPUT)?;
        let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes));
        reader.set_format(format);
        let decoded = reader.decode().map_err(|e| Error::format(path, format!("cannot decode it: {e}")))?;
        let (w, h) = (decoded.width(), decoded.height());
        if w != 2 * h || !(2..=MAX_HEIGHT).contains(&h) {
            // Before converting a large wrong-shaped image.
            return Environment::new(w, h, Vec::new(), &path.display().to_string());
        }
        let rgb = decoded.into_rgb32f();
        let radiance = rgb.as_raw().chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
        Environment::new(w, h, radiance, &path.display().to_string())
    }

    /// `builtin:sky`, `builtin:studio` (or the bare names), or a file.
    pub fn from_source(source: &str) -> Result<Environment> {
        let name = source.strip_prefix("builtin:").unwrap_or(source);
        match builtin::by_name(name) {
            Some(env) => Ok(env),
            None if source.starts_with("builtin:") => Err(Error::param(
                "environment",
                format!("unknown built-in environment '{name}' (expected {})", builtin::NAMES.join(" or ")),
            )),
            None => Environment::load(Path::new(source)),
        }
    }

    /// Every texel's radiance times `intensity` (finite, ≥ 0).
    pub fn scaled(mut self, intensity: f32) -> Result<Environment> {
        if !(intensity.is_finite() && intensity >= 0.0) {
            return Err(Error::param("environment intensity", format!("{intensity} must be a finite number ≥ 0")));
        }
        self.radiance.iter_mut().for_each(|v| *v *= intensity);
        Ok(self)
    }

    /// The map turned by `deg` degrees about `+z` (positive: from `+x`
    /// towards `+y`), within ±360.
    pub fn rotated(mut self, deg: f32) -> Result<Environment> {
        if !(deg.is_finite() && deg.abs() <= 360.0) {
            return Err(Error::param("environment rotation", format!("{deg} must be an angle within ±360 degrees")));
        }
        self.rotation = f64::from(deg).to_radians();
        Ok(self)
    }

    /// Texels across (azimuth).
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Texels down (polar angle).
    pub fn height(&self) -> u32 {
        self.height
    }

    /// What the map is: `builtin:sky`, or its path.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Texel `(x, y)`'s radiance.
    pub fn texel(&self, x: u32, y: u32) -> Vec3 {
        self.radiance[(y * self.width + x) as usize]
    }

    /// The unit direction at fractional texel coordinates `(fx, fy)`
    /// (`fx ∈ [0, w]`, `fy ∈ [0, h]`; the texel centre is `x + ½`).
    pub fn direction_at(&self, fx: f64, fy: f64) -> DVec3 {
        let theta = PI * fy / f64::from(self.height);
        let phi = 2.0 * PI * fx / f64::from(self.width) + self.rotation;
        let (st, ct) = theta.sin_cos();
        DVec3::new(st * phi.cos(), st * phi.sin(), ct)
    }

    /// The texel a unit direction falls in.
    pub fn texel_of(&self, d: DVec3) -> (u32, u32) {
        let theta = d.z.clamp(-1.0, 1.0).acos();
        let phi = (d.y.atan2(d.x) - self.rotation).rem_euclid(2.0 * PI);
        let y = ((theta / PI * f64::from(self.height)) as u32).min(self.height - 1);
        let x = ((phi / (2.0 * PI) * f64::from(self.width)) as u32).min(self.width - 1);
        (x, y)
    }

    /// The radiance arriving from direction `d` (unit).
    pub fn radiance(&self, d: DVec3) -> Vec3 {
        let (x, y) = self.texel_of(d);
        self.texel(x, y)
    }

    /// The solid angle of one texel of row `y`, exactly:
    /// `(2π / w) · (cos θ₀ − cos θ₁)`.
    pub fn texel_solid_angle(&self, y: u32) -> f64 {
        let h = f64::from(self.height);
        let (t0, t1) = (PI * f64::from(y) / h, PI * f64::from(y + 1) / h);
        2.0 * PI / f64::from(self.width) * (t0.cos() - t1.cos())
    }

    /// `∫ L dω` over the sphere, exactly (the sum of texel radiance times
    /// solid angle): the irradiance a surface facing every way at once
    /// would gather, and what a light cut's irradiances sum to.
    pub fn integral(&self) -> DVec3 {
        let mut sum = DVec3::ZERO;
        for y in 0..self.height {
            let omega = self.texel_solid_angle(y);
            let row = (0..self.width).fold(DVec3::ZERO, |a, x| a + self.texel(x, y).as_dvec3());
            sum += row * omega;
        }
        sum
    }

    /// The map's luminance-like weight of a radiance (Rec. 709 Y).
    pub fn luminance(v: Vec3) -> f64 {
        f64::from(0.2126 * v.x + 0.7152 * v.y + 0.0722 * v.z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Texel centres map to directions and back; the solid angles sum to
    /// 4π; the rotation turns directions about +z.
    #[test]
    fn texels_and_directions_round_trip() {
        let env = Environment::new(16, 8, vec![Vec3::ONE; 128], "t").unwrap();
        let total: f64 = (0..8).map(|y| env.texel_solid_angle(y) * 16.0).sum();
        assert!((total - 4.0 * PI).abs() < 1e-12, "{total}");
        for y in 0..8 {
            for x in 0..16 {
                let d = env.direction_at(f64::from(x) + 0.5, f64::from(y) + 0.5);
                assert!((d.length() - 1.0).abs() < 1e-12);
                assert_eq!(env.texel_of(d), (x, y));
            }
        }
        assert!((env.integral() - DVec3::splat(4.0 * PI)).abs().max_element() < 1e-9);
        let turned = env.clone().rotated(90.0).unwrap();
        let (a, b) = (env.direction_at(0.5, 3.5), turned.direction_at(0.5, 3.5));
        let expect = DVec3::new(-a.y, a.x, a.z);
        assert!((b - expect).length() < 1e-12, "{b} vs {expect}");
        assert_eq!(turned.texel_of(b), (0, 3));
    }

    /// A map that is not 2:1, a negative or non-finite texel, a bad
    /// intensity or rotation, an unknown built-in or format: each one error
    /// naming the map, the texel or the parameter.
    #[test]
    fn bad_maps_are_refused_by_name() {
        let e = Environment::new(10, 4, vec![Vec3::ONE; 40], "wide.exr").unwrap_err().to_string();
        assert!(e.contains("wide.exr") && e.contains("2:1") && e.contains("10×4"), "{e}");
        let mut px = vec![Vec3::ONE; 32];
        px[8 + 3] = Vec3::new(1.0, -0.5, 0.0);
        let e = Environment::new(8, 4, px.clone(), "neg.exr").unwrap_err().to_string();
        assert!(e.contains("neg.exr: texel (3, 1)") && e.contains("negative"), "{e}");
        px[11] = Vec3::new(f32::NAN, 0.0, 0.0);
        let e = Environment::new(8, 4, px, "nan.exr").unwrap_err().to_string();
        assert!(e.contains("texel (3, 1)") && e.contains("not finite"), "{e}");
        let ok = || Environment::new(8, 4, vec![Vec3::ONE; 32], "ok").unwrap();
        assert!(ok().scaled(-1.0).unwrap_err().to_string().contains("intensity"));
        assert!(ok().scaled(f32::INFINITY).is_err());
        assert!(ok().rotated(400.0).unwrap_err().to_string().contains("±360"));
        let e = Environment::from_source("builtin:moon").unwrap_err().to_string();
        assert!(e.contains("'moon'") && e.contains("sky or studio"), "{e}");
        let e = Environment::from_source("sky.png").unwrap_err().to_string();
        assert!(e.contains("sky.png") && e.contains(".exr or .hdr"), "{e}");
        let e = Environment::from_source("/nonexistent/sky.exr").unwrap_err().to_string();
        assert!(e.contains("/nonexistent/sky.exr"), "{e}");
    }

    /// An `.exr` and an `.hdr` written by the `image` crate read back as
    /// the map written (the .hdr to its RGBE precision, 1 %); a 1:1 file
    /// is refused before it is converted.
    #[test]
    fn exr_and_hdr_files_load() {
        let dir = std::env::temp_dir().join(format!("fiberlod-env-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let px: Vec<f32> = (0..8 * 4 * 3).map(|i| 0.25 + i as f32 * 0.5).collect();
        let img = image::Rgb32FImage::from_raw(8, 4, px.clone()).unwrap();
        for ext in ["exr", "hdr"] {
            let p = dir.join(format!("e.{ext}"));
            image::DynamicImage::ImageRgb32F(img.clone()).save(&p).unwrap();
            let env = Environment::load(&p).unwrap();
            let tol = if ext == "exr" { 1e-6 } else { 1e-2 };
            for (i, c) in px.chunks_exact(3).enumerate() {
                let v = env.texel(i as u32 % 8, i as u32 / 8);
                for k in 0..3 {
                    assert!((v[k] - c[k]).abs() <= tol * c[k], "{ext} texel {i}: {v} vs {c:?}");
                }
            }
        }
        let square = image::Rgb32FImage::from_raw(4, 4, vec![1.0; 48]).unwrap();
        let p = dir.join("square.exr");
        image::DynamicImage::ImageRgb32F(square).save(&p).unwrap();
        let e = Environment::load(&p).unwrap_err().to_string();
        std::fs::remove_dir_all(&dir).ok();
        assert!(e.contains("square.exr") && e.contains("2:1") && e.contains("4×4"), "{e}");
    }
}
#[cfg(test)]
mod study;
