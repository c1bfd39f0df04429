//! The Monte Carlo reference of the plane under an environment (MATH.md
//! §11.2): each pixel is `∫ ρ̄(ω, wo) L(ω) dω`, where `ρ̄` is the exact
//! box average of the texel responses over the pixel's footprint
//! ([`crate::reference::render`]), estimated with directions drawn from
//! the map's luminance ([`super::Sampler`]) and, one in eight, uniformly
//! over the sphere, combined by the balance heuristic. Every direction
//! serves every pixel, so the image is smooth and its error is the
//! estimate's, which it reports per pixel as the standard error.

use super::{sampling, Environment, Sampler};
use crate::bsdf::Params;
use crate::image::Image;
use crate::ortho::OrthoView;
use crate::rng::SplitMix64;
use crate::texture::TangentMap;
use glam::{DVec3, Vec3};
use std::f64::consts::PI;

/// The reference's image and its uncertainty.
pub struct EnvReference {
    /// The estimate.
    pub mean: Image,
    /// Per pixel, the standard error of the mean, `√(var / n)` with the
    /// sample variance over the directions (conservative: the directions
    /// are stratified).
    pub stderr: Image,
    /// Directions drawn.
    pub samples: u32,
    /// The seed of the strata's jitter.
    pub seed: u64,
}

impl EnvReference {
    /// The noise floor of a relative MSE against this reference:
    /// `Σ stderr² / Σ mean²` over pixels and channels, what an exact image
    /// would score against it on average.
    pub fn noise_floor(&self) -> f64 {
        let s: f64 = self.stderr.data.iter().map(|v| v.as_dvec3().length_squared()).sum();
        let m: f64 = self.mean.data.iter().map(|v| v.as_dvec3().length_squared()).sum();
        if m > 0.0 {
            s / m
        } else {
            0.0
        }
    }
}

/// How many directions a reference draws, and the seed of their strata.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Directions {
    /// Directions drawn (≥ 2).
    pub count: u32,
    /// The seed of the strata's jitter and order.
    pub seed: u64,
}

/// The reference of `view` of `map` seen from `wo` under `env`, with
/// `directions.count` directions (≥ 2) on jittered strata seeded by
/// `directions.seed`; `progress(done, count)` after each.
pub fn render(
    map: &TangentMap,
    params: &Params,
    view: &OrthoView,
    wo: Vec3,
    env: &Environment,
    directions: Directions,
    mut progress: impl FnMut(u32, u32),
) -> crate::Result<EnvReference> {
    let Directions { count: samples, seed } = directions;
    if samples < 2 {
        return Err(crate::Error::param("samples", format!("{samples}: the standard error needs two or more")));
    }
    let sampler = Sampler::new(env);
    let n = samples as usize;
    let n_uniform = if sampler.is_black() { n } else { n / 8 };
    let n_env = n - n_uniform;
    let mut rng = SplitMix64::new(seed ^ 0xE4F1_5EED);
    let mut drawn = Vec::with_capacity(n);
    for (count, from_env) in [(n_env, true), (n_uniform, false)] {
        for (u1, u2) in strata(count, &mut rng) {
            let d =
                if from_env { sampler.sample(u1, u2).expect("not black").0 } else { sampling::uniform_sphere(u1, u2) };
            drawn.push(d);
        }
    }
    let pixels = (view.width * view.height) as usize;
    let (mut mean, mut m2) = (vec![DVec3::ZERO; pixels], vec![DVec3::ZERO; pixels]);
    for (i, d) in drawn.iter().enumerate() {
        // The balance heuristic over both strategies' counts.
        let p = (n_env as f64 * sampler.pdf(*d) + n_uniform as f64 / (4.0 * PI)) / n as f64;
        let l = env.radiance(*d).as_dvec3() / p;
        let k = (i + 1) as f64;
        if l.max_element() > 0.0 {
            let img = crate::reference::render(map, params, view, d.as_vec3(), wo);
            for (j, v) in img.data.iter().enumerate() {
                let x = v.as_dvec3() * l;
                let delta = x - mean[j];
                mean[j] += delta / k;
                m2[j] += delta * (x - mean[j]);
            }
        } else {
            // A zero sample still counts.
            for j in 0..pixels {
                let delta = -mean[j];
                mean[j] += delta / k;
                m2[j] += delta * (-mean[j]);
            }
        }
        progress(i as u32 + 1, samples);
    }
    let nf = n as f64;
    let to_image = |f: &(dyn Fn(usize) -> DVec3 + Sync)| {
        Image::from_fn(view.width, view.height, |x, y| f((y * view.width + x) as usize).as_vec3())
    };
    let mean_img = to_image(&|j| mean[j]);
    let stderr = to_image(&|j| (m2[j] / (nf - 1.0) / nf).map(f64::sqrt));
    Ok(EnvReference { mean: mean_img, stderr, samples, seed })
}

/// `n` points of `[0, 1)²`, one per cell of a `⌈√n⌉²` grid's first `n`
/// cells taken in a seeded random order, jittered within the cell.
fn strata(n: usize, rng: &mut SplitMix64) -> Vec<(f64, f64)> {
    if n == 0 {
        return Vec::new();
    }
    let m = (n as f64).sqrt().ceil() as usize;
    let mut cells: Vec<usize> = (0..m * m).collect();
    for i in (1..cells.len()).rev() {
        cells.swap(i, (rng.next_f64() * (i + 1) as f64) as usize % (i + 1));
    }
    cells[..n]
        .iter()
        .map(|&c| {
            let (cx, cy) = ((c % m) as f64, (c / m) as f64);
            ((cx + rng.next_f64()) / m as f64, (cy + rng.next_f64()) / m as f64)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::{generate, Pattern, PatternParams};

    fn small_map() -> TangentMap {
        generate(Pattern::Twill, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Twill) })
            .unwrap()
    }

    /// Under a map lit in one texel only, every draw lands in that texel,
    /// so the estimate is that texel's solid angle times its radiance times
    /// the response towards it, up to where in the texel each draw lands:
    /// within 2 % of the texel-centre value on a 256-row map (a texel
    /// spans 0.7°). The reported standard error is the conservative one:
    /// the eighth of the draws that are uniform give 0 here, so the sample
    /// variance is that of a 7:1 split, `√(1/7 / 256)` = 2.4 % of the mean
    /// (noise floor 5.6e-4, bound 1e-3), though the split is fixed, not
    /// drawn, and the estimate's true error is the texel's 2 %.
    #[test]
    fn one_lit_texel_is_one_light() {
        let (w, h) = (512u32, 256u32);
        let (x, y) = (100u32, 60u32);
        let mut px = vec![Vec3::ZERO; (w * h) as usize];
        px[(y * w + x) as usize] = Vec3::new(1.0, 2.0, 3.0);
        let env = Environment::new(w, h, px, "spot").unwrap();
        let map = small_map();
        let params = crate::Preset::Demo.params();
        let view = OrthoView { width: 8, height: 8, lod: 2.0, offset: (0.0, 0.0) };
        let wo = crate::bsdf::dir_from_deg(30.0, 250.0);
        let r = render(&map, &params, &view, wo, &env, Directions { count: 256, seed: 7 }, |_, _| {}).unwrap();
        let wi = env.direction_at(f64::from(x) + 0.5, f64::from(y) + 0.5).as_vec3();
        let one = crate::reference::render(&map, &params, &view, wi, wo);
        let e = (env.texel_solid_angle(y) as f32) * Vec3::new(1.0, 2.0, 3.0);
        for (a, b) in r.mean.data.iter().zip(&one.data) {
            let want = *b * e;
            assert!((*a - want).abs().max_element() <= 0.02 * want.max_element() + 1e-9, "{a} vs {want}");
        }
        assert!(r.noise_floor() < 1e-3, "{}", r.noise_floor());
    }

    /// Under a uniform environment the estimate converges as 1/√n: the
    /// error against a 4096-direction estimate falls from 64 to 1024
    /// directions, and stays within 4 standard errors of it per pixel on
    /// average (stratification makes the reported error conservative).
    #[test]
    fn the_estimate_converges_within_its_standard_error() {
        let env = super::super::builtin::by_name("studio").unwrap();
        let map = small_map();
        let params = crate::Preset::Demo.params();
        let view = OrthoView { width: 4, height: 4, lod: 3.0, offset: (0.0, 0.0) };
        let wo = crate::bsdf::dir_from_deg(20.0, 270.0);
        let fine = render(&map, &params, &view, wo, &env, Directions { count: 4096, seed: 1 }, |_, _| {}).unwrap();
        let mut last = f64::INFINITY;
        for n in [64, 1024] {
            let r = render(&map, &params, &view, wo, &env, Directions { count: n, seed: 2 }, |_, _| {}).unwrap();
            let e = crate::metrics::rel_mse(&r.mean, &fine.mean).unwrap();
            assert!(e < last, "{n}: {e} after {last}");
            last = e;
            let z: f64 = r
                .mean
                .data
                .iter()
                .zip(&fine.mean.data)
                .zip(&r.stderr.data)
                .map(|((a, b), s)| ((a.y - b.y) / s.y.max(1e-12)).abs() as f64)
                .sum::<f64>()
                / r.mean.data.len() as f64;
            assert!(z < 4.0, "{n}: mean |z| {z}");
        }
        assert!(render(&map, &params, &view, wo, &env, Directions { count: 1, seed: 1 }, |_, _| {}).is_err());
    }
}
