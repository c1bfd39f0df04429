//! The environment as a few directional lights (MATH.md §11.3): a median
//! cut of the map (after Debevec 2005), each region one light at its
//! power-weighted mean direction carrying its irradiance `∫_region L dω`.
//! Where Debevec splits every region into equal power, this splits the
//! region whose power times angular size is largest: the error of putting
//! a region's light at one point grows with both, so a small bright sun,
//! once it has a region of its own, is left whole and the lights go to
//! the broad sky. The filtered methods shade an
//! environment as these lights, reading the footprint's statistics once
//! ([`crate::ortho::render_lights_at_lod`]).
//!
//! What it cannot do: a region's light is a point on the sphere, so a lobe
//! narrower than the region sees its power at one direction instead of
//! spread over the region; `spread_deg` says how wide each region is, and
//! MATH.md §11.4 measures the error this leaves, per light count.

use super::Environment;
use glam::{DVec3, Vec3};
use std::f64::consts::PI;

/// One light of a cut.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvLight {
    /// Towards the light (unit, the map's frame: `z` up).
    pub direction: Vec3,
    /// `∫ L dω` over its region (RGB).
    pub irradiance: Vec3,
    /// The power-weighted RMS angle of its region about `direction`, degrees.
    pub spread_deg: f32,
}

/// The most lights a cut makes.
pub const MAX_LIGHTS: usize = 256;

/// A region of texels `[x0, x1) × [y0, y1)`.
#[derive(Clone, Copy)]
struct Region {
    x0: u32,
    x1: u32,
    y0: u32,
    y1: u32,
    power: f64,
}

/// `env` cut into at most `n` lights (1..=[`MAX_LIGHTS`]): the region of
/// most power times angular size (its wider side) that has more than one
/// texel is split, along that side, where its power is halved, until there
/// are `n` regions or none can be split; regions without power give no
/// light. The lights'
/// irradiances sum to [`Environment::integral`] exactly.
pub fn cut(env: &Environment, n: usize) -> crate::Result<Vec<EnvLight>> {
    if !(1..=MAX_LIGHTS).contains(&n) {
        return Err(crate::Error::param("environment lights", format!("{n} must be within 1..={MAX_LIGHTS}")));
    }
    let (w, h) = (env.width(), env.height());
    let weight = |x: u32, y: u32| Environment::luminance(env.texel(x, y)) * env.texel_solid_angle(y);
    let power = |r: &Region| -> f64 { (r.y0..r.y1).map(|y| (r.x0..r.x1).map(|x| weight(x, y)).sum::<f64>()).sum() };
    // A region's sides in radians: across at its widest row, and up.
    let sides = |r: &Region| -> (f64, f64) {
        let widest = (r.y0..r.y1).map(|y| (PI * (f64::from(y) + 0.5) / f64::from(h)).sin()).fold(0.0f64, f64::max);
        (f64::from(r.x1 - r.x0) / f64::from(w) * 2.0 * PI * widest, f64::from(r.y1 - r.y0) / f64::from(h) * PI)
    };
    let mut regions = vec![Region { x0: 0, x1: w, y0: 0, y1: h, power: 0.0 }];
    regions[0].power = power(&regions[0]);
    while regions.len() < n {
        let Some(i) = (0..regions.len())
            .filter(|&i| {
                let r = &regions[i];
                r.power > 0.0 && (r.x1 - r.x0) * (r.y1 - r.y0) > 1
            })
            .map(|i| {
                let (across, up) = sides(&regions[i]);
                (i, regions[i].power * across.max(up))
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
        else {
            break;
        };
        let r = regions[i];
        let (across, up) = sides(&r);
        let split_x = (across >= up && r.x1 - r.x0 > 1) || r.y1 - r.y0 == 1;
        let (lo, hi) = if split_x { (r.x0, r.x1) } else { (r.y0, r.y1) };
        let slice = |k: u32| -> f64 {
            if split_x {
                (r.y0..r.y1).map(|y| weight(k, y)).sum()
            } else {
                (r.x0..r.x1).map(|x| weight(x, k)).sum()
            }
        };
        // The first cut whose lower part holds at least half the power,
        // leaving both parts non-empty.
        let mut acc = 0.0;
        let mut at = hi - 1;
        for k in lo..hi - 1 {
            acc += slice(k);
            if acc >= 0.5 * r.power {
                at = k + 1;
                break;
            }
        }
        let (mut a, mut b) = (r, r);
        if split_x {
            a.x1 = at;
            b.x0 = at;
        } else {
            a.y1 = at;
            b.y0 = at;
        }
        a.power = power(&a);
        b.power = r.power - a.power;
        regions[i] = a;
        regions.push(b);
    }
    Ok(regions.iter().filter_map(|r| light_of(env, r)).collect())
}

/// A region's light, or `None` if it carries nothing.
fn light_of(env: &Environment, r: &Region) -> Option<EnvLight> {
    let (mut e, mut mean, mut wsum) = (DVec3::ZERO, DVec3::ZERO, 0.0);
    for y in r.y0..r.y1 {
        let omega = env.texel_solid_angle(y);
        for x in r.x0..r.x1 {
            let l = env.texel(x, y);
            e += l.as_dvec3() * omega;
            let wgt = Environment::luminance(l) * omega;
            mean += env.direction_at(f64::from(x) + 0.5, f64::from(y) + 0.5) * wgt;
            wsum += wgt;
        }
    }
    if e.max_element() <= 0.0 {
        return None;
    }
    let centre = env.direction_at(f64::from(r.x0 + r.x1) / 2.0, f64::from(r.y0 + r.y1) / 2.0);
    let d = if wsum > 0.0 { mean.normalize_or(centre) } else { centre };
    let mut second = 0.0;
    for y in r.y0..r.y1 {
        let omega = env.texel_solid_angle(y);
        for x in r.x0..r.x1 {
            let wgt = Environment::luminance(env.texel(x, y)) * omega;
            let a = env.direction_at(f64::from(x) + 0.5, f64::from(y) + 0.5).dot(d).clamp(-1.0, 1.0).acos();
            second += wgt * a * a;
        }
    }
    let spread = if wsum > 0.0 { (second / wsum).sqrt().to_degrees() } else { 0.0 };
    Some(EnvLight { direction: d.as_vec3(), irradiance: e.as_vec3(), spread_deg: spread as f32 })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cut conserves the map's integral (to f32 rounding, 1e-5), gives
    /// `n` lights on a map with power everywhere, and its regions get
    /// narrower as `n` grows; at 16 lights the sky's sun (0.07 % of the
    /// sphere, half its power) is carried by the lights near it, the
    /// brightest within a degree of it.
    #[test]
    fn a_cut_conserves_power_and_finds_the_sun() {
        let sky = super::super::builtin::by_name("sky").unwrap();
        let total = sky.integral();
        let mut last_spread = f32::INFINITY;
        for n in [1, 4, 16, 64] {
            let lights = cut(&sky, n).unwrap();
            assert_eq!(lights.len(), n);
            let sum = lights.iter().fold(DVec3::ZERO, |a, l| a + l.irradiance.as_dvec3());
            assert!((sum - total).abs().max_element() < 1e-5 * total.max_element(), "{n}: {sum} vs {total}");
            let mean_spread = lights.iter().map(|l| l.spread_deg).sum::<f32>() / n as f32;
            assert!(mean_spread < last_spread, "{n}: spread {mean_spread} after {last_spread}");
            last_spread = mean_spread;
        }
        // The sun's disc straddles cuts: some of its regions are its own
        // (spread about its radius), some share it with the sky near it;
        // the lights within 12° carry its irradiance, and some sky.
        let sun = super::super::builtin::sun_direction();
        let e = super::super::builtin::SUN_IRRADIANCE[0];
        let near = 12f32.to_radians();
        let lights = cut(&sky, 16).unwrap();
        let at_sun: f64 =
            lights.iter().filter(|l| l.direction.angle_between(sun) < near).map(|l| f64::from(l.irradiance.x)).sum();
        assert!((0.95 * e..1.3 * e).contains(&at_sun), "{at_sun} vs {e}: {lights:?}");
        let brightest = lights.iter().max_by(|a, b| a.irradiance.x.total_cmp(&b.irradiance.x)).unwrap();
        assert!(brightest.direction.angle_between(sun).to_degrees() < 1.0, "{brightest:?}");
        assert!(cut(&sky, 0).is_err() && cut(&sky, MAX_LIGHTS + 1).is_err());
        // One lit texel: one light, the rest carry nothing.
        let mut px = vec![Vec3::ZERO; 8 * 4];
        px[8 + 2] = Vec3::ONE;
        let one = Environment::new(8, 4, px, "one").unwrap();
        let lights = cut(&one, 8).unwrap();
        assert_eq!(lights.len(), 1);
        assert!((lights[0].direction.as_dvec3() - one.direction_at(2.5, 1.5)).length() < 1e-6);
    }
}
