//! The exact orthographic reference (MATH.md §7): each pixel is the exact
//! average of the texel response ρ over its footprint, with fractional
//! weights for texels the footprint only partly covers.

use crate::bsdf::{response, response_coloured, Params};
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
    /// The table of `n × n` values, row-major.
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

/// The texel responses `ρ(t_k, c_k, rgb_k; wi, wo)` of a whole map, with
/// each texel's yarn colour when the map has one (MATH.md §2.6).
pub fn texel_responses(map: &TangentMap, params: &Params, wi: Vec3, wo: Vec3) -> Vec<DVec3> {
    match map.colour() {
        None => map.texels().par_iter().map(|x| response(params, x.t, x.c, wi, wo).as_dvec3()).collect(),
        Some(rgb) => map
            .texels()
            .par_iter()
            .zip(rgb)
            .map(|(x, rgb)| response_coloured(params, x.t, x.c, *rgb, wi, wo).as_dvec3())
            .collect(),
    }
}

/// The periodic integral of `ρ(·; wi, wo)` over a whole map: build it once
/// per light/view pair, then [`render_from`] any number of views.
pub fn responses_sat(map: &TangentMap, params: &Params, wi: Vec3, wo: Vec3) -> PeriodicSat {
    PeriodicSat::new(map.width() as usize, &texel_responses(map, params, wi, wo))
}

/// The exact reference image of one view from [`responses_sat`].
pub fn render_from(sat: &PeriodicSat, view: &OrthoView) -> Image {
    let s = view.pixel_size();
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

/// The exact image of the map with its colour **decorrelated** from
/// direction (MATH.md §7.1): each pixel's R, and its TT and D times the
/// footprint's mean colour `box(c·rgb) / box(c)`, each box-averaged exactly
/// as [`render`] averages ρ. It is what `separate` would give with an
/// exact BCSDF filter, so its relative MSE against [`render`] measures how
/// much of the image the correlation of colour with direction holds: the
/// floor of any base-colour MIP chain. `None` for an uncoloured map.
pub fn render_decorrelated(map: &TangentMap, params: &Params, view: &OrthoView, wi: Vec3, wo: Vec3) -> Option<Image> {
    Some(Decorrelated::new(map, params, wi, wo)?.render(view))
}

/// The periodic integrals [`render_decorrelated`] reads for one light/view
/// pair: build them once, then [`Decorrelated::render`] any number of views
/// (as [`responses_sat`] and [`render_from`]).
pub struct Decorrelated {
    /// `c·S_R·cos θi`.
    r: PeriodicSat,
    /// `c·(S_TT + S_D)·cos θi`, uncoloured.
    td: PeriodicSat,
    /// `c·rgb`.
    tint: PeriodicSat,
    /// `c` (in every channel).
    c: PeriodicSat,
}

impl Decorrelated {
    /// The integrals of a coloured map; `None` for an uncoloured one.
    pub fn new(map: &TangentMap, params: &Params, wi: Vec3, wo: Vec3) -> Option<Decorrelated> {
        let rgb = map.colour()?;
        let n = map.width() as usize;
        let parts: Vec<[DVec3; 4]> = map
            .texels()
            .par_iter()
            .zip(rgb)
            .map(|(x, rgb)| {
                let a = crate::bsdf::Angles::new(x.t, wi, wo);
                let w = x.c * a.cos_theta_i;
                let r = crate::bsdf::eval_r(params, &a) * w;
                let td = (crate::bsdf::eval_tt(params, &a) + crate::bsdf::eval_d(params)) * w;
                [r.as_dvec3(), td.as_dvec3(), (*rgb * x.c).as_dvec3(), DVec3::splat(f64::from(x.c))]
            })
            .collect();
        let sat = |i: usize| PeriodicSat::new(n, &parts.iter().map(|p| p[i]).collect::<Vec<_>>());
        Some(Decorrelated { r: sat(0), td: sat(1), tint: sat(2), c: sat(3) })
    }

    /// The decorrelated image of one view.
    pub fn render(&self, view: &OrthoView) -> Image {
        let s = view.pixel_size();
        let (ox, oy) = (f64::from(view.offset.0), f64::from(view.offset.1));
        Image::from_fn(view.width, view.height, |x, y| {
            let (x0, y0) = (f64::from(x) * s + ox, f64::from(y) * s + oy);
            let mean = |t: &PeriodicSat| t.box_mean(x0, y0, x0 + s, y0 + s);
            let cov = mean(&self.c).x;
            let colour = if cov > 0.0 { mean(&self.tint) / cov } else { DVec3::ZERO };
            (mean(&self.r) + mean(&self.td) * colour).as_vec3()
        })
    }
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
    let (ox, oy) = (f64::from(view.offset.0), f64::from(view.offset.1));
    Image::from_fn(view.width, view.height, |x, y| {
        let centre = glam::DVec2::new((f64::from(x) + 0.5) * s + ox, (f64::from(y) + 0.5) * s + oy) / n as f64;
        pyramid.sample(centre.as_vec2(), lod).as_vec3()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::Params;
    use crate::TangentMap;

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

    /// An independent `f64` evaluation of the texel response of MATH.md
    /// §2, written from the textbook formulas (two `asin`, `acos` of the
    /// projections' cosine) rather than from the `f32` code's forms.
    fn response_f64(p: &Params, t: glam::DVec3, c: f64, wi: glam::DVec3, wo: glam::DVec3) -> DVec3 {
        use std::f64::consts::PI;
        let g = |b: f64, x: f64| (-0.5 * x * x / (b * b)).exp() / ((2.0 * PI).sqrt() * b);
        let (si, so) = (wi.dot(t).clamp(-1.0, 1.0), wo.dot(t).clamp(-1.0, 1.0));
        let (ti, to) = (si.asin(), so.asin());
        let (th, td) = (0.5 * (ti + to), 0.5 * (to - ti));
        let cos2d = (td.cos() * td.cos()).max(f64::from(crate::bsdf::COS2_THETA_D_MIN));
        let (a, b) = (wi - t * si, wo - t * so);
        let phi = if a.length() * b.length() > 1e-6 {
            (a.dot(b) / (a.length() * b.length())).clamp(-1.0, 1.0).acos()
        } else {
            0.0
        };
        let (br, ar, btt, att, gtt) = (
            f64::from(p.beta_r),
            f64::from(p.alpha_r),
            f64::from(p.beta_tt),
            f64::from(p.alpha_tt),
            f64::from(p.gamma_tt),
        );
        let ntt = g(gtt, PI - phi) + g(gtt, PI - phi - 2.0 * PI) + g(gtt, PI - phi + 2.0 * PI);
        let r = 0.5 * g(br, th - ar) * 0.25 * (0.5 * phi).cos() / cos2d;
        let tt = 0.5 * g(btt, th - att) * ntt / cos2d;
        let s = p.a_r.as_dvec3() * r + p.a_tt.as_dvec3() * tt + p.a_d.as_dvec3() / (PI * PI);
        s * (c * ti.cos())
    }

    /// The exact reference agrees with an `f64` evaluation of the same map
    /// to 1e-5 of its peak, in every standard configuration and at every
    /// LoD, for an EXR map and a 16-bit PNG map. The tolerance is the
    /// project's target (MATH.md §7.1): `f32` rounding of one response is
    /// about 1e-7 of it, and what is left above that comes from the angle
    /// formulas' conditioning where `wi ≈ −wo` (B3).
    #[test]
    fn reference_matches_an_f64_evaluation() {
        use crate::ortho::CONFIGS;
        use crate::texture::{generate, Pattern, PatternParams};
        let map = generate(Pattern::Knit, &PatternParams::default_for(Pattern::Knit)).unwrap();
        let n = map.width() as usize;
        let dir = std::env::temp_dir().join(format!("fiberlod-ref64-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (exr, png) = (dir.join("knit.exr"), dir.join("knit.png"));
        map.save(&exr).unwrap();
        map.save(&png).unwrap();
        // The files' own tangents, decoded and normalised in f64.
        let exr_t: Vec<(glam::DVec3, f64)> = TangentMap::load(&exr)
            .unwrap()
            .texels()
            .iter()
            .map(|x| (x.t.as_dvec3().normalize(), f64::from(x.c)))
            .collect();
        let raw = image::open(&png).unwrap().into_rgba16();
        let png_t: Vec<(glam::DVec3, f64)> = raw
            .pixels()
            .map(|p| {
                let v = |i: usize| 2.0 * f64::from(p.0[i]) / 65535.0 - 1.0;
                (glam::DVec3::new(v(0), v(1), v(2)).normalize(), f64::from(p.0[3]) / 65535.0)
            })
            .collect();
        let params = Params::default();
        let mut worst: (f64, String) = (0.0, String::new());
        for (file, texels64) in [(&exr, &exr_t), (&png, &png_t)] {
            let loaded = TangentMap::load(file).unwrap();
            for cfg in CONFIGS {
                let (wi, wo) = (cfg.wi(), cfg.wo());
                let sat32 = responses_sat(&loaded, &params, wi, wo);
                // The configuration's directions, as unit vectors in f64.
                let (wi64, wo64) = (wi.as_dvec3().normalize(), wo.as_dvec3().normalize());
                let r64: Vec<DVec3> = texels64.iter().map(|&(t, c)| response_f64(&params, t, c, wi64, wo64)).collect();
                let sat64 = PeriodicSat::new(n, &r64);
                for lod in 0..=8u32 {
                    let px = (n >> lod).max(1) as u32;
                    let view = OrthoView { width: px, height: px, lod: lod as f32, offset: (0.0, 0.0) };
                    let (a, b) = (render_from(&sat32, &view), render_from(&sat64, &view));
                    let peak = b.data.iter().map(|v| v.max_element()).fold(0.0f32, f32::max) as f64;
                    let err = a
                        .data
                        .iter()
                        .zip(&b.data)
                        .map(|(x, y)| (x.as_dvec3() - y.as_dvec3()).abs().max_element())
                        .fold(0.0, f64::max)
                        / peak;
                    if err > worst.0 {
                        worst = (err, format!("{} {} LoD {lod}", file.display(), cfg.id));
                    }
                }
            }
        }
        std::fs::remove_dir_all(&dir).ok();
        eprintln!("worst error against f64: {:.2e} of the peak ({})", worst.0, worst.1);
        assert!(worst.0 <= 1e-5, "{:.2e} of the peak at {}", worst.0, worst.1);
    }

    /// The decorrelated reference (MATH.md §7.1) is the exact one where
    /// colour cannot correlate with direction: at LoD 0 (one texel a pixel)
    /// and on a map of one colour. On shot silk at grazing back light (B3) and LoD 3 it
    /// differs from it by more than 1e-3 (relative MSE), and the `separate`
    /// filter lands on it, within a tenth of that difference: `separate`'s
    /// error is the correlation it drops, not its BCSDF filter's.
    #[test]
    fn the_decorrelated_reference_drops_only_the_correlation() {
        use crate::bake::{Bake, BakeOptions};
        use crate::metrics::rel_mse;
        let (silk, _) = crate::texture::load_source("builtin:shot-silk").unwrap();
        let cfg = crate::ortho::config("B3").unwrap();
        let (wi, wo) = (cfg.wi(), cfg.wo());
        let p = Params::default();
        let view = |lod| OrthoView { width: 32, height: 32, lod, offset: (0.0, 0.0) };
        assert!(render_decorrelated(
            &TangentMap::new(1, 1, silk.texels()[..1].to_vec()).unwrap(),
            &p,
            &view(0.0),
            wi,
            wo
        )
        .is_none());
        let exact0 = render(&silk, &p, &view(0.0), wi, wo);
        assert!(rel_mse(&render_decorrelated(&silk, &p, &view(0.0), wi, wo).unwrap(), &exact0).unwrap() < 1e-12);
        let grey = silk.clone().with_colour(vec![Vec3::new(0.3, 0.6, 0.2); 256 * 256]).unwrap();
        let exact_grey = render(&grey, &p, &view(3.0), wi, wo);
        assert!(rel_mse(&render_decorrelated(&grey, &p, &view(3.0), wi, wo).unwrap(), &exact_grey).unwrap() < 1e-12);
        let exact = render(&silk, &p, &view(3.0), wi, wo);
        let flat = render_decorrelated(&silk, &p, &view(3.0), wi, wo).unwrap();
        let dropped = rel_mse(&flat, &exact).unwrap();
        assert!(dropped > 1e-3, "{dropped}");
        let bake = Bake::new(&silk, BakeOptions::default()).unwrap();
        let separate = crate::filter::by_name(crate::filter::SEPARATE, p).unwrap();
        let img = crate::ortho::render(&bake, separate.as_ref(), &view(3.0), wi, wo).unwrap();
        let off = rel_mse(&img, &flat).unwrap();
        assert!(
            off < 0.1 * dropped,
            "separate is {off} from the decorrelated reference, which is {dropped} from exact"
        );
    }
}
