//! The built-in environments (MATH.md §11.1), so that tests and demos
//! need no download: `sky`, a clear sky with a sun, and `studio`, three
//! soft boxes in a dark room. Both are 512 × 256 texels, each texel the
//! mean of 4 × 4 samples of the analytic radiance below (so the sun's
//! and the boxes' edges are area-weighted, not aliased).

use super::Environment;
use glam::{DVec3, Vec3};

/// The built-ins' names.
pub const NAMES: [&str; 2] = ["sky", "studio"];

/// The built-ins' height in texels (width twice that).
pub const HEIGHT: u32 = 256;

/// A built-in by name.
pub fn by_name(name: &str) -> Option<Environment> {
    let f: fn(DVec3) -> DVec3 = match name {
        "sky" => sky,
        "studio" => studio,
        _ => return None,
    };
    Some(tabulate(&format!("builtin:{name}"), f))
}

/// A unit direction from elevation above the horizon and azimuth, degrees.
fn dir(elevation_deg: f64, azimuth_deg: f64) -> DVec3 {
    let (se, ce) = elevation_deg.to_radians().sin_cos();
    let (sa, ca) = azimuth_deg.to_radians().sin_cos();
    DVec3::new(ce * ca, ce * sa, se)
}

/// The sun's direction in `sky`: 35° up, azimuth 40°.
pub fn sun_direction() -> Vec3 {
    dir(35.0, 40.0).as_vec3()
}

/// The sun's angular radius in `sky`, degrees (wider than the real 0.27°,
/// so that a 256-row map resolves it).
pub const SUN_RADIUS_DEG: f64 = 1.5;

/// The sun's irradiance at normal incidence in `sky` (RGB).
pub const SUN_IRRADIANCE: [f64; 3] = [3.0, 2.8, 2.5];

fn sky(d: DVec3) -> DVec3 {
    let sun = dir(35.0, 40.0);
    let cos_r = SUN_RADIUS_DEG.to_radians().cos();
    let sun_solid_angle = 2.0 * std::f64::consts::PI * (1.0 - cos_r);
    let mut l = if d.z >= 0.0 {
        // Zenith blue to a pale horizon, and a glow around the sun.
        let t = (1.0 - d.z).powi(2);
        let zenith = DVec3::new(0.12, 0.22, 0.55);
        let horizon = DVec3::new(0.55, 0.6, 0.7);
        let glow = (-(d.dot(sun).clamp(-1.0, 1.0).acos().powi(2)) / (2.0 * 0.2f64.powi(2))).exp();
        zenith.lerp(horizon, t) + DVec3::new(0.6, 0.5, 0.35) * glow
    } else {
        // The ground: a dim brown, darker towards the nadir.
        DVec3::new(0.16, 0.13, 0.1) * (0.6 + 0.4 * (1.0 + d.z))
    };
    if d.dot(sun) >= cos_r {
        l += DVec3::from(SUN_IRRADIANCE) / sun_solid_angle;
    }
    l
}

/// A soft box: centre direction, half-sizes (degrees across and up), radiance.
struct SoftBox {
    elevation: f64,
    azimuth: f64,
    half_across: f64,
    half_up: f64,
    radiance: [f64; 3],
}

/// The studio's boxes: a key light in front and to the left of a camera
/// at −y, a dimmer fill on its right, and a long strip behind the cloth
/// (azimuth 90°, +y), which back-lights it.
const BOXES: [SoftBox; 3] = [
    SoftBox { elevation: 35.0, azimuth: 240.0, half_across: 22.0, half_up: 15.0, radiance: [4.0, 3.9, 3.7] },
    SoftBox { elevation: 15.0, azimuth: 320.0, half_across: 18.0, half_up: 12.0, radiance: [1.1, 1.15, 1.25] },
    SoftBox { elevation: 20.0, azimuth: 90.0, half_across: 35.0, half_up: 6.0, radiance: [3.0, 3.0, 3.0] },
];

fn studio(d: DVec3) -> DVec3 {
    let mut l = if d.z >= 0.0 { DVec3::splat(0.03) } else { DVec3::splat(0.05) };
    for b in &BOXES {
        let c = dir(b.elevation, b.azimuth);
        let across = DVec3::Z.cross(c).normalize();
        let up = c.cross(across);
        let z = d.dot(c);
        if z <= 0.0 {
            continue;
        }
        let a = d.dot(across).atan2(z).to_degrees().abs();
        let e = d.dot(up).atan2(z).to_degrees().abs();
        if a <= b.half_across && e <= b.half_up {
            l += DVec3::from(b.radiance);
        }
    }
    l
}

/// The map of `f`, each texel the mean of 4 × 4 stratified samples.
fn tabulate(name: &str, f: fn(DVec3) -> DVec3) -> Environment {
    let (w, h) = (2 * HEIGHT, HEIGHT);
    let proto = Environment::new(w, h, vec![Vec3::ZERO; (w * h) as usize], name).expect("a valid size");
    let n = 4;
    let radiance = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let mut sum = DVec3::ZERO;
            let mut weight = 0.0;
            for sy in 0..n {
                for sx in 0..n {
                    let fx = f64::from(x) + (f64::from(sx) + 0.5) / f64::from(n);
                    let fy = f64::from(y) + (f64::from(sy) + 0.5) / f64::from(n);
                    // Each sample weighted by its solid angle (sin θ).
                    let s = (std::f64::consts::PI * fy / f64::from(h)).sin();
                    sum += f(proto.direction_at(fx, fy)) * s;
                    weight += s;
                }
            }
            (sum / weight).as_vec3()
        })
        .collect();
    Environment::new(w, h, radiance, name).expect("the built-ins are finite and non-negative")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sky's sun carries the irradiance it is built with (to 2 %: its
    /// disc is area-sampled at 4 × 4 per texel), and is its brightest
    /// texel; the studio's back strip is behind the cloth (+y, above the
    /// horizon) and the key light in front (−y).
    #[test]
    fn the_built_ins_are_what_they_say() {
        let sky = by_name("sky").unwrap();
        assert_eq!((sky.width(), sky.height()), (512, 256));
        let sun = sun_direction().as_dvec3();
        let cone = (SUN_RADIUS_DEG + 1.5).to_radians().cos();
        let mut near_sun = DVec3::ZERO;
        let mut brightest = (0.0, (0, 0));
        for y in 0..sky.height() {
            for x in 0..sky.width() {
                let d = sky.direction_at(f64::from(x) + 0.5, f64::from(y) + 0.5);
                let l = sky.texel(x, y);
                if d.dot(sun) > cone {
                    near_sun += l.as_dvec3() * sky.texel_solid_angle(y);
                }
                if Environment::luminance(l) > brightest.0 {
                    brightest = (Environment::luminance(l), (x, y));
                }
            }
        }
        let e = DVec3::from(SUN_IRRADIANCE);
        // The sky around the sun adds a little; the sun's own share is
        // within 2 % plus that.
        assert!((near_sun.x - e.x).abs() < 0.02 * e.x + 0.01, "{near_sun} vs {e}");
        let (bx, by) = brightest.1;
        let at = sky.direction_at(f64::from(bx) + 0.5, f64::from(by) + 0.5);
        assert!(at.angle_between(sun).to_degrees() < SUN_RADIUS_DEG, "the brightest texel is in the sun");
        let studio = by_name("studio").unwrap();
        let back = studio.radiance(dir(20.0, 90.0));
        let key = studio.radiance(dir(35.0, 240.0));
        let dark = studio.radiance(dir(-40.0, 0.0));
        assert!(back.x > 2.9 && key.x > 3.9 && dark.x < 0.06, "{back} {key} {dark}");
        assert!(by_name("moon").is_none());
    }
}
