//! The plane-ortho scene (EVALUATION.md): an orthographic camera over a flat,
//! tiled plane under a directional light, so `wi` and `wo` are the same at
//! every pixel and a pixel's footprint is an axis-aligned square of texels.

use crate::bake::{Bake, Stats};
use crate::bsdf::dir_from_deg;
use crate::filter::Filter;
use crate::image::Image;
use crate::{Error, Result};
use glam::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// A light/view pair in the plane's frame (x = u, y = v, z = normal).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LightView {
    /// `F1`–`F4` (front) or `B1`–`B4` (back).
    pub id: &'static str,
    /// (θ from the normal, φ azimuth) in degrees.
    pub wi_deg: (f32, f32),
    /// `wo` as (θ, φ) in degrees.
    pub wo_deg: (f32, f32),
}

impl LightView {
    /// The unit direction towards the light.
    pub fn wi(&self) -> Vec3 {
        dir_from_deg(self.wi_deg.0, self.wi_deg.1)
    }
    /// The unit direction towards the camera.
    pub fn wo(&self) -> Vec3 {
        dir_from_deg(self.wo_deg.0, self.wo_deg.1)
    }
    /// Back-lit configurations put the light behind the cloth.
    pub fn is_back(&self) -> bool {
        self.wi_deg.0 > 90.0
    }
}

/// The standard light/view set of EVALUATION.md.
pub const CONFIGS: [LightView; 8] = [
    LightView { id: "F1", wi_deg: (35.0, 0.0), wo_deg: (25.0, 180.0) },
    LightView { id: "F2", wi_deg: (45.0, 30.0), wo_deg: (40.0, 10.0) },
    LightView { id: "F3", wi_deg: (80.0, 0.0), wo_deg: (75.0, 160.0) },
    LightView { id: "F4", wi_deg: (82.0, 90.0), wo_deg: (60.0, 0.0) },
    LightView { id: "B1", wi_deg: (150.0, 0.0), wo_deg: (25.0, 180.0) },
    LightView { id: "B2", wi_deg: (170.0, 20.0), wo_deg: (0.0, 0.0) },
    LightView { id: "B3", wi_deg: (100.0, 0.0), wo_deg: (75.0, 180.0) },
    LightView { id: "B4", wi_deg: (120.0, 90.0), wo_deg: (70.0, 200.0) },
];

/// A standard configuration by id (case-insensitive).
pub fn config(id: &str) -> Result<LightView> {
    CONFIGS.iter().copied().find(|c| c.id.eq_ignore_ascii_case(id)).ok_or_else(|| {
        let ids: Vec<_> = CONFIGS.iter().map(|c| c.id).collect();
        Error::param("config", format!("unknown configuration '{id}' (expected one of {})", ids.join(", ")))
    })
}

/// The orthographic view of the plane: pixel `(x, y)` covers level-0 texels
/// `[x·s + ox, (x+1)·s + ox) × [y·s + oy, (y+1)·s + oy)` with `s = 2^lod`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OrthoView {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Fractional LoDs are allowed; the pixel is then `2^lod` texels wide.
    pub lod: f32,
    /// Tiling offset in level-0 texels.
    pub offset: (f32, f32),
}

impl OrthoView {
    /// The pixel's side in level-0 texels, `2^lod`, taken in `f64` so that
    /// fractional LoDs and large offsets keep their precision.
    pub fn pixel_size(&self) -> f64 {
        f64::from(self.lod).exp2()
    }

    /// The texture coordinate of pixel `(x, y)`'s centre, for a map of
    /// `map_size` texels (one tile = [0,1)).
    pub fn uv(&self, x: u32, y: u32, map_size: u32) -> (f32, f32) {
        let s = self.pixel_size();
        let n = map_size as f64;
        let u = ((x as f64 + 0.5) * s + self.offset.0 as f64) / n;
        let v = ((y as f64 + 0.5) * s + self.offset.1 as f64) / n;
        ((u - u.floor()) as f32, (v - v.floor()) as f32)
    }
}

/// Renders the plane with a filter: every pixel samples the bake's
/// statistics at its footprint's centre and LoD (trilinear, as a GPU would).
pub fn render(bake: &Bake, filter: &dyn Filter, view: &OrthoView, wi: Vec3, wo: Vec3) -> Result<Image> {
    render_at_lod(bake, filter, view, view.lod, wi, wo)
}

/// [`render`] with the lookups at `lod` instead of the view's own: what a
/// mesh renderer does whose LoD rule is not `log2` of the pixel size
/// (`footprint::lod_from_derivatives`).
pub fn render_at_lod(
    bake: &Bake,
    filter: &dyn Filter,
    view: &OrthoView,
    lod: f32,
    wi: Vec3,
    wo: Vec3,
) -> Result<Image> {
    // One light of unit irradiance: `0 + 1·f` is `f` exactly.
    render_lights_at_lod(bake, filter, view, lod, &[(wi, Vec3::ONE)], wo)
}

/// [`render_at_lod`] under several directional lights `(wi, irradiance)`,
/// each pixel's statistics sampled once and the filter evaluated per light
/// (MATH.md §11.3): `Σ_j E_j ⊙ f(stats; wi_j, wo)`. An environment is
/// shaded as its light cut ([`crate::environment::cut`]) this way.
pub fn render_lights_at_lod(
    bake: &Bake,
    filter: &dyn Filter,
    view: &OrthoView,
    lod: f32,
    lights: &[(Vec3, Vec3)],
    wo: Vec3,
) -> Result<Image> {
    render_shaded_at_lod(bake, filter, view, lod, |stats| lights_term(filter, stats, lights, wo))
}

/// `Σ_j E_j ⊙ f(stats; wi_j, wo)`: `lights` shaded from one lookup's statistics.
pub fn lights_term(filter: &dyn Filter, stats: &Stats, lights: &[(Vec3, Vec3)], wo: Vec3) -> Vec3 {
    lights.iter().fold(Vec3::ZERO, |a, (wi, e)| a + *e * filter.eval(stats, *wi, wo))
}

/// Every pixel of `view`: the bake's statistics sampled once at its
/// footprint's centre and `lod` (the channels `filter` reads), then
/// `shade(stats)`.
pub fn render_shaded_at_lod(
    bake: &Bake,
    filter: &dyn Filter,
    view: &OrthoView,
    lod: f32,
    shade: impl Fn(&Stats) -> Vec3 + Sync,
) -> Result<Image> {
    bake.check_lod(lod)?;
    let n = bake.levels[0].width;
    let (w, h) = (view.width, view.height);
    let mut img = Image::new(w, h);
    let channels = filter.channels();
    img.data.par_chunks_mut(w as usize).enumerate().for_each_init(Stats::default, |stats, (y, row)| {
        for (x, px) in row.iter_mut().enumerate() {
            let (u, v) = view.uv(x as u32, y as u32, n);
            bake.sample(u, v, lod, channels, stats);
            *px = shade(stats);
        }
    });
    Ok(img)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::{generate, Pattern, PatternParams};

    /// Many lights with one fetch are the sum of one-light renders, each
    /// scaled by its irradiance (to f32 rounding of the sum, 1e-6
    /// relative), for every method.
    #[test]
    fn many_lights_are_the_sum_of_one_light_renders() {
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let params = crate::Preset::Demo.params();
        let view = OrthoView { width: 8, height: 8, lod: 2.5, offset: (3.0, 1.0) };
        let wo = crate::bsdf::dir_from_deg(30.0, 250.0);
        let lights = [
            (crate::bsdf::dir_from_deg(40.0, 10.0), Vec3::new(1.0, 0.5, 0.25)),
            (crate::bsdf::dir_from_deg(130.0, 80.0), Vec3::new(0.2, 0.3, 2.0)),
            (crate::bsdf::dir_from_deg(75.0, 200.0), Vec3::splat(0.7)),
        ];
        for m in crate::Method::ALL {
            let bake = Bake::new(&map, m.bake_options(8, 1)).unwrap();
            let f = crate::filter::by_name(m.name(), params).unwrap();
            let all = render_lights_at_lod(&bake, &*f, &view, 2.5, &lights, wo).unwrap();
            let mut sum = vec![Vec3::ZERO; 64];
            for (wi, e) in lights {
                let one = render_at_lod(&bake, &*f, &view, 2.5, wi, wo).unwrap();
                sum.iter_mut().zip(&one.data).for_each(|(s, v)| *s += *v * e);
            }
            for (a, b) in all.data.iter().zip(&sum) {
                assert!((*a - *b).abs().max_element() <= 1e-6 * b.max_element().max(1e-6), "{}: {a} vs {b}", m.name());
            }
        }
    }
}
