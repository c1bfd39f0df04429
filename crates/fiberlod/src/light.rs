//! Lights (MATH.md §2.7): the direction towards a light and the irradiance
//! it brings to a surface point, for directional, point and spot lights.
//! Every renderer's shading call takes each light's `(wi, E)` from here
//! once and evaluates the filter's statistics under all of them; the WGSL
//! twin is `light.wgsl` beside this file (`fiberlod_light_at`), and the
//! GPU tests compare the two on random lights.

use glam::{Vec3, Vec4};

/// `pos_or_dir.w` of a directional light: `xyz` is the direction towards it.
pub const LIGHT_DIRECTIONAL: f32 = 0.0;
/// `pos_or_dir.w` of a point light: `xyz` is its position.
pub const LIGHT_POINT: f32 = 1.0;
/// `pos_or_dir.w` of a spot light: `xyz` is its position, `axis` the unit
/// direction it shines along.
pub const LIGHT_SPOT: f32 = 2.0;

/// The floor on `d²` (MATH.md §2.7): a point on a light is lit finitely.
pub const D2_FLOOR: f32 = 1e-8;

/// A light as the shaders read it (`FiberlodLight` in WGSL; the four
/// vectors of its uniform, in order).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightRaw {
    /// xyz: the direction towards the light (w = [`LIGHT_DIRECTIONAL`]) or
    /// its position (w = [`LIGHT_POINT`], [`LIGHT_SPOT`]).
    pub pos_or_dir: Vec4,
    /// rgb: irradiance (directional) or intensity (point, spot).
    pub radiance: Vec3,
    /// A spot's unit axis, the direction it shines along.
    pub axis: Vec3,
    /// A spot's `(cos θ_inner, cos θ_outer)`, `θ_inner < θ_outer`.
    pub cone: [f32; 2],
}

/// A spot's smooth cone (MATH.md §2.7): 1 inside the inner half-angle, 0
/// outside the outer one, and between them the cubic Hermite step
/// `s²(3 − 2s)` of `s = (cos θ − cos θ_outer) / (cos θ_inner − cos θ_outer)`.
pub fn spot_falloff(cos_theta: f32, cos_inner: f32, cos_outer: f32) -> f32 {
    let s = ((cos_theta - cos_outer) / (cos_inner - cos_outer)).clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// The unit direction towards light `l` from `p` and the irradiance it
/// brings there (MATH.md §2.7): a directional light's own; a point
/// light's intensity over `d²` (floored at [`D2_FLOOR`]); a spot's that
/// times [`spot_falloff`] of the angle between its axis and `p − position`.
pub fn light_at(l: &LightRaw, p: Vec3) -> (Vec3, Vec3) {
    if l.pos_or_dir.w == LIGHT_DIRECTIONAL {
        return (l.pos_or_dir.truncate().normalize(), l.radiance);
    }
    let d = l.pos_or_dir.truncate() - p;
    let d2 = d.dot(d).max(D2_FLOOR);
    let wi = d / d2.sqrt();
    let mut e = l.radiance / d2;
    if l.pos_or_dir.w == LIGHT_SPOT {
        e *= spot_falloff(-wi.dot(l.axis), l.cone[0], l.cone[1]);
    }
    (wi, e)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spot(inner_deg: f32, outer_deg: f32) -> LightRaw {
        LightRaw {
            pos_or_dir: Vec4::new(0.0, 0.0, 2.0, LIGHT_SPOT),
            radiance: Vec3::splat(4.0),
            axis: Vec3::NEG_Z,
            cone: [inner_deg.to_radians().cos(), outer_deg.to_radians().cos()],
        }
    }

    /// A spot is a point light inside its inner cone, dark outside the
    /// outer one, and falls smoothly and monotonically between them.
    #[test]
    fn a_spot_is_a_point_light_inside_its_cone_and_dark_outside() {
        let l = spot(20.0, 30.0);
        let (wi, e) = light_at(&l, Vec3::ZERO);
        assert_eq!(wi, Vec3::Z);
        assert_eq!(e, Vec3::splat(1.0), "on the axis at d = 2: 4 / 2²");
        let at = |deg: f32| light_at(&l, Vec3::new(2.0 * deg.to_radians().tan(), 0.0, 0.0)).1.x;
        assert!((at(15.0) * (2.0 / 15f32.to_radians().cos()).powi(2) - 4.0).abs() < 1e-5);
        assert_eq!(at(31.0), 0.0);
        let mut last = f32::INFINITY;
        for i in 0..=20 {
            let a = 20.0 + i as f32 * 0.5;
            let f = spot_falloff(a.to_radians().cos(), l.cone[0], l.cone[1]);
            assert!(f <= last && (0.0..=1.0).contains(&f), "{a}°: {f}");
            last = f;
        }
        // Halfway in cos θ the step is ½; a quarter of the way, 5/32.
        let at_s = |s: f32| spot_falloff(l.cone[1] + s * (l.cone[0] - l.cone[1]), l.cone[0], l.cone[1]);
        assert!((at_s(0.5) - 0.5).abs() < 1e-6 && (at_s(0.25) - 5.0 / 32.0).abs() < 1e-5);
    }

    /// A directional light's direction is normalised and its irradiance
    /// constant; a point light's falls as 1/d².
    #[test]
    fn directional_and_point_lights() {
        let d =
            LightRaw { pos_or_dir: Vec4::new(0.0, 3.0, 4.0, LIGHT_DIRECTIONAL), radiance: Vec3::ONE, ..spot(0.0, 1.0) };
        assert_eq!(light_at(&d, Vec3::splat(7.0)), (Vec3::new(0.0, 0.6, 0.8), Vec3::ONE));
        let p = LightRaw { pos_or_dir: Vec4::new(0.0, 0.0, 3.0, LIGHT_POINT), ..d };
        assert_eq!(light_at(&p, Vec3::ZERO), (Vec3::Z, Vec3::splat(1.0 / 9.0)));
        assert!(light_at(&p, Vec3::new(0.0, 0.0, 3.0)).1.is_finite());
    }
}
