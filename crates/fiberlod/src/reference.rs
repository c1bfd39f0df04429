//! The exact orthographic reference (MATH.md §7): each pixel is the exact
//! average of the texel response ρ over its footprint, with fractional
//! weights for texels the footprint only partly covers.

use crate::bsdf::{response, Params};
use crate::footprint::MipPyramid;
use crate::image::Image;
use crate::ortho::OrthoView;
use crate::texture::TangentMap;
use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// The periodic integral of a piecewise-constant texel field: a summed-area
/// table in `f64`, so any box (fractional, larger than a tile, or crossing
/// tile edges) is integrated exactly in O(1).
pub struct PeriodicSat {
    n: usize,
    /// `(n+1)²` prefix sums; `sat[y][x] = Σ_{y'<y, x'<x} f`.
    sat: Vec<DVec3>,
}

impl PeriodicSat {
    pub fn new(n: usize, values: &[DVec3]) -> Self {
        let m = n + 1;
        let mut sat = vec![DVec3::ZERO; m * m];
        for y in 0..n {
            let mut row = DVec3::ZERO;
            for x in 0..n {
                row += values[y * n + x];
                sat[(y + 1) * m + x + 1] = sat[y * m + x + 1] + row;
            }
        }
        PeriodicSat { n, sat }
    }

    fn at(&self, x: usize, y: usize) -> DVec3 {
        self.sat[y * (self.n + 1) + x]
    }

    /// `∫₀^x ∫₀^y f` inside one tile, `x, y ∈ [0, n]`: bilinear in each cell.
    fn inner(&self, x: f64, y: f64) -> DVec3 {
        let (xi, yi) = ((x.floor() as usize).min(self.n - 1), (y.floor() as usize).min(self.n - 1));
        let (fx, fy) = (x - xi as f64, y - yi as f64);
        let a = self.at(xi, yi);
        let b = self.at(xi + 1, yi);
        let c = self.at(xi, yi + 1);
        let d = self.at(xi + 1, yi + 1);
        a * ((1.0 - fx) * (1.0 - fy)) + b * (fx * (1.0 - fy)) + c * ((1.0 - fx) * fy) + d * (fx * fy)
    }

    /// `∫₀^x ∫₀^y f` for any real `x, y` (f periodic with period n).
    pub fn integral(&self, x: f64, y: f64) -> DVec3 {
        let n = self.n as f64;
        let (qx, rx) = ((x / n).floor(), x.rem_euclid(n));
        let (qy, ry) = ((y / n).floor(), y.rem_euclid(n));
        self.inner(rx, ry) + self.inner(n, ry) * qx + self.inner(rx, n) * qy + self.inner(n, n) * (qx * qy)
    }

    /// The average of f over `[x0, x1) × [y0, y1)`.
    pub fn box_mean(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> DVec3 {
        let s = self.integral(x1, y1) - self.integral(x0, y1) - self.integral(x1, y0) + self.integral(x0, y0);
        s / ((x1 - x0) * (y1 - y0))
    }
}

/// The texel responses `ρ(t_k; wi, wo)` of a whole map.
pub fn texel_responses(map: &TangentMap, params: &Params, wi: Vec3, wo: Vec3) -> Vec<DVec3> {
    map.texels().par_iter().map(|x| response(params, x.t, x.c, wi, wo).as_dvec3()).collect()
}

/// The periodic integral of `ρ(·; wi, wo)` over a whole map: build it once
/// per light/view pair, then [`render_from`] any number of views.
pub fn responses_sat(map: &TangentMap, params: &Params, wi: Vec3, wo: Vec3) -> PeriodicSat {
    PeriodicSat::new(map.width() as usize, &texel_responses(map, params, wi, wo))
}

/// The exact reference image of one view from [`responses_sat`].
pub fn render_from(sat: &PeriodicSat, view: &OrthoView) -> Image {
    let s = view.pixel_size() as f64;
    let (ox, oy) = (view.offset.0 as f64, view.offset.1 as f64);
    Image::from_fn(view.width, view.height, |x, y| {
        let (x0, y0) = (x as f64 * s + ox, y as f64 * s + oy);
        sat.box_mean(x0, y0, x0 + s, y0 + s).as_vec3()
    })
}

/// The exact reference image of the plane-ortho scene. The map must be
/// square (the bake's requirement).
pub fn render(map: &TangentMap, params: &Params, view: &OrthoView, wi: Vec3, wo: Vec3) -> Image {
    render_from(&responses_sat(map, params, wi, wo), view)
}

/// The plane-ortho image of the MIP-kernel reference: each pixel is the
/// trilinear lookup, at its centre and LoD, of the texel responses' box
/// pyramid — the effective BCSDF over the footprint the filters' texture
/// lookups actually weight (see [`crate::footprint`]), where [`render`]
/// weights the pixel's box. The two agree when every pixel lines up with
/// one texel of an integer LoD. The lookups are at `lod` (a mesh renderer's
/// LoD rule need not give the view's own).
pub fn render_mip(map: &TangentMap, params: &Params, view: &OrthoView, lod: f32, wi: Vec3, wo: Vec3) -> Image {
    let n = map.width() as usize;
    let pyramid = MipPyramid::new(n, texel_responses(map, params, wi, wo));
    let s = view.pixel_size();
    Image::from_fn(view.width, view.height, |x, y| {
        let centre = glam::Vec2::new((x as f32 + 0.5) * s + view.offset.0, (y as f32 + 0.5) * s + view.offset.1);
        pyramid.sample(centre / n as f32, lod).as_vec3()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sat_box_mean_matches_brute_force_with_fractional_weights() {
        let n = 8;
        let vals: Vec<DVec3> = (0..n * n).map(|i| DVec3::splat(((i * 37) % 11) as f64)).collect();
        let sat = PeriodicSat::new(n, &vals);
        let f = |x: i64, y: i64| vals[(y.rem_euclid(n as i64) as usize) * n + x.rem_euclid(n as i64) as usize].x;
        for (x0, y0, s) in
            [(0.0f64, 0.0f64, 1.0f64), (0.5, 0.25, 1.5), (-3.3, 5.7, 2.25), (6.0, 7.0, 19.5), (-20.1, -0.9, 0.3)]
        {
            // Brute force: every texel weighted by its exact overlap with the box.
            let (x1, y1) = (x0 + s, y0 + s);
            let mut sum = 0.0;
            for ty in y0.floor() as i64 - 1..=y1.ceil() as i64 {
                for tx in x0.floor() as i64 - 1..=x1.ceil() as i64 {
                    let wx = ((tx + 1) as f64).min(x1) - (tx as f64).max(x0);
                    let wy = ((ty + 1) as f64).min(y1) - (ty as f64).max(y0);
                    if wx > 0.0 && wy > 0.0 {
                        sum += wx * wy * f(tx, ty);
                    }
                }
            }
            let want = sum / (s * s);
            let got = sat.box_mean(x0, y0, x1, y1).x;
            assert!((got - want).abs() < 1e-9 * want.abs().max(1.0), "box ({x0},{y0},{s}): {got} vs {want}");
        }
    }
}
