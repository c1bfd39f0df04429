//! The plane under an environment as the filtered methods shade it
//! (MATH.md §11.5): R and D from the light cut, one read of the
//! footprint's statistics for every light, and TT from one value of the
//! map blurred about `−wo` times the footprint's `mean(c·rgb)`.
//!
//! What it cannot do: the blur is isotropic (TT's lobe is longer along the
//! fibre at grazing views, §11.4's worst rows), the TT furnace's
//! dependence on `θo` is taken as 1, `α_TT` is taken as 0 (the lobe's
//! peak then lies at `−wo` for every fibre), and the blurred value is
//! computed by brute force over the map, once per view: fine for the
//! plane's one `wo`, not for a mesh, which needs a prefiltered map (not
//! built).

use super::{EnvLight, Environment};
use crate::bake::Bake;
use crate::filter::Filter;
use crate::image::Image;
use crate::ortho::OrthoView;
use glam::{DVec3, Vec3};

/// The blur of the TT lookup, degrees: the best of §11.4's σ over its
/// eight views (10°–25° measured).
pub const TT_BLUR_DEG: f64 = 15.0;

impl Environment {
    /// The map's radiance blurred by a Gaussian of `sigma` radians about
    /// unit direction `d`: `Σ L G Ω / Σ G Ω` over the texels.
    pub fn blurred(&self, d: DVec3, sigma: f64) -> Vec3 {
        let (mut num, mut den) = (DVec3::ZERO, 0.0);
        for y in 0..self.height() {
            let omega = self.texel_solid_angle(y);
            for x in 0..self.width() {
                let a = self.direction_at(f64::from(x) + 0.5, f64::from(y) + 0.5).dot(d).clamp(-1.0, 1.0).acos();
                let g = (-a * a / (2.0 * sigma * sigma)).exp() * omega;
                num += self.texel(x, y).as_dvec3() * g;
                den += g;
            }
        }
        (num / den).as_vec3()
    }
}

/// How a filtered method sees an environment for one view.
pub struct EnvShading {
    /// The cut's lights `(wi, irradiance)`, shaded with TT's albedo zeroed.
    pub lights: Vec<(Vec3, Vec3)>,
    /// `A_TT ⊙ L_σ(−wo)`: TT's radiance per unit of the footprint's
    /// `mean(c·rgb)`.
    pub tt: Vec3,
}

impl EnvShading {
    /// `lights` (a cut of `env`) for R and D, and TT's lookup for the view
    /// `wo` with albedo `a_tt`.
    pub fn new(env: &Environment, lights: &[EnvLight], wo: Vec3, a_tt: Vec3) -> EnvShading {
        let l = env.blurred((-wo).as_dvec3(), TT_BLUR_DEG.to_radians());
        EnvShading { lights: lights.iter().map(|l| (l.direction, l.irradiance)).collect(), tt: a_tt * l }
    }
}

/// The plane under `shading` with `filter` (built with TT's albedo zeroed:
/// TT comes from `shading.tt`): per pixel one lookup at `lod`,
/// `Σ_j E_j ⊙ f(stats; wi_j, wo) + shading.tt ⊙ mean(c·rgb)`.
pub fn render_ortho(
    bake: &Bake,
    filter: &dyn Filter,
    view: &OrthoView,
    lod: f32,
    shading: &EnvShading,
    wo: Vec3,
) -> crate::Result<Image> {
    crate::ortho::render_shaded_at_lod(bake, filter, view, lod, |stats| {
        crate::ortho::lights_term(filter, stats, &shading.lights, wo) + shading.tt * stats.tint()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::{generate, Pattern, PatternParams};

    /// Under a uniform environment of radiance L the blurred value is L,
    /// and the TT term is `A_TT ⊙ L ⊙ mean(c·rgb)`: with R and D zeroed
    /// and no lights, the image is the footprint's mean coverage times
    /// that (to 1e-5), for every method.
    #[test]
    fn tt_is_the_blurred_map_times_the_footprints_colour() {
        let env = Environment::new(64, 32, vec![Vec3::new(0.5, 1.0, 2.0); 64 * 32], "uniform").unwrap();
        let wo = crate::bsdf::dir_from_deg(40.0, 100.0);
        let l = env.blurred((-wo).as_dvec3(), 0.3);
        assert!((l - Vec3::new(0.5, 1.0, 2.0)).abs().max_element() < 1e-5, "{l}");
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let base = crate::Preset::Demo.params();
        let a_tt = base.a_tt;
        let shading = EnvShading { lights: Vec::new(), ..EnvShading::new(&env, &[], wo, a_tt) };
        let view = OrthoView { width: 8, height: 8, lod: 3.0, offset: (0.0, 0.0) };
        let coverage: Vec<DVec3> = map.texels().iter().map(|t| DVec3::splat(f64::from(t.c))).collect();
        let want = crate::reference::render_from(&crate::reference::PeriodicSat::new(64, &coverage), &view);
        for m in crate::Method::ALL {
            let bake = Bake::new(&map, m.bake_options(8, 1)).unwrap();
            let f = crate::filter::by_name(m.name(), base).unwrap();
            let img = render_ortho(&bake, &*f, &view, 3.0, &shading, wo).unwrap();
            for (a, c) in img.data.iter().zip(&want.data) {
                let w = a_tt * Vec3::new(0.5, 1.0, 2.0) * c.x;
                assert!((*a - w).abs().max_element() < 1e-5, "{}: {a} vs {w}", m.name());
            }
        }
    }
}
