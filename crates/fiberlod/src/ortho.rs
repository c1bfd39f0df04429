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
    bake.check_lod(lod)?;
    let n = bake.levels[0].width;
    let (w, h) = (view.width, view.height);
    let mut img = Image::new(w, h);
    let channels = filter.channels();
    img.data.par_chunks_mut(w as usize).enumerate().for_each_init(Stats::default, |stats, (y, row)| {
        for (x, px) in row.iter_mut().enumerate() {
            let (u, v) = view.uv(x as u32, y as u32, n);
            bake.sample(u, v, lod, channels, stats);
            *px = filter.eval(stats, wi, wo);
        }
    });
    Ok(img)
}
