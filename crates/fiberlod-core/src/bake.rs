//! Baking a tangent map into linear, MIP-mapped statistics (MATH.md §4, §6).
//!
//! Every channel is a coverage-weighted average, so 2×2 box MIP levels and
//! bilinear/trilinear interpolation are exact linear filters of it, and a
//! footprint's statistics never need the level-0 texels at shading time.

pub mod file;

use crate::tangent_map::TangentMap;
use crate::{Error, Result};
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// The largest supported cluster count (GPU array layers and uniforms).
pub const K_MAX: usize = 64;

/// How the K cluster directions are chosen (MATH.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClusterMode {
    /// A spherical Fibonacci set, fixed, as in the paper.
    Fixed,
    /// Spherical k-means over the map's coverage-weighted tangents.
    Adaptive,
}

impl ClusterMode {
    pub fn name(self) -> &'static str {
        match self {
            ClusterMode::Fixed => "fixed",
            ClusterMode::Adaptive => "adaptive",
        }
    }
}

impl std::str::FromStr for ClusterMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "fixed" => Ok(ClusterMode::Fixed),
            "adaptive" => Ok(ClusterMode::Adaptive),
            _ => Err(format!("unknown cluster mode '{s}' (expected fixed or adaptive)")),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BakeOptions {
    pub k: usize,
    pub mode: ClusterMode,
    /// Also store each cluster's second moment `mean(c t tᵀ 1_j)`.
    pub covariance: bool,
    /// Seeds k-means++ initialisation (adaptive mode only).
    pub seed: u64,
}

impl Default for BakeOptions {
    fn default() -> Self {
        BakeOptions { k: 16, mode: ClusterMode::Adaptive, covariance: true, seed: 1 }
    }
}

impl BakeOptions {
    pub fn validate(&self) -> Result<()> {
        if self.k == 0 || self.k > K_MAX {
            return Err(Error::param("k", format!("K = {} is out of range: fiberlod supports 1..={K_MAX} clusters", self.k)));
        }
        Ok(())
    }
}

/// Symmetric 3×3 second moment, stored as `xx yy zz xy xz yz`.
pub type Sym3 = [f32; 6];

pub fn sym3_outer(t: Vec3, c: f32) -> Sym3 {
    [c * t.x * t.x, c * t.y * t.y, c * t.z * t.z, c * t.x * t.y, c * t.x * t.z, c * t.y * t.z]
}

/// `gᵀ M g` for a symmetric `M`.
#[inline]
pub fn sym3_quad(m: &Sym3, g: Vec3) -> f32 {
    m[0] * g.x * g.x + m[1] * g.y * g.y + m[2] * g.z * g.z + 2.0 * (m[3] * g.x * g.y + m[4] * g.x * g.z + m[5] * g.y * g.z)
}

/// One MIP level. All arrays are row-major; cluster arrays are texel-major
/// (`[texel][cluster]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    pub width: u32,
    pub height: u32,
    /// `(mean c·t, mean c)`: the baselines' mean tangent.
    pub mean: Vec<[f32; 4]>,
    /// `mean(c t tᵀ)`: the moments baseline.
    pub m2: Vec<Sym3>,
    /// Per cluster `(mean c·t·1_j, mean c·1_j)`.
    pub clusters: Vec<[f32; 4]>,
    /// Per cluster `mean(c t tᵀ 1_j)`; empty without covariance.
    pub cluster_m2: Vec<Sym3>,
}

/// A baked tangent map: cluster directions and every pyramid.
#[derive(Clone, Debug, PartialEq)]
pub struct Bake {
    pub options: BakeOptions,
    pub dirs: Vec<Vec3>,
    /// Level 0 is the map itself; the last level is 1×1.
    pub levels: Vec<Level>,
}

/// `n` points of a spherical Fibonacci set (Keinert et al. 2015): equal-area
/// and deterministic, the fixed partition the paper uses.
pub fn fibonacci_dirs(n: usize) -> Vec<Vec3> {
    let golden = (1.0 + 5f64.sqrt()) / 2.0;
    (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let a = 2.0 * std::f64::consts::PI * (i as f64 / golden).fract();
            Vec3::new((r * a.cos()) as f32, (r * a.sin()) as f32, z as f32)
        })
        .collect()
}

/// Index of the direction with the largest dot product (ties: lowest index).
#[inline]
pub fn nearest(dirs: &[Vec3], t: Vec3) -> usize {
    let mut best = (0, f32::NEG_INFINITY);
    for (j, d) in dirs.iter().enumerate() {
        let p = d.dot(t);
        if p > best.1 {
            best = (j, p);
        }
    }
    best.0
}

fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Spherical k-means over coverage-weighted tangents: k-means++ seeding
/// (seeded, so deterministic) then Lloyd iterations on `argmax d·t`. Texels
/// with `c = 0` carry no weight. Clusters that end up empty keep their seed
/// direction, so there are always exactly `k` unit directions.
pub fn kmeans_dirs(ts: &[Vec3], cs: &[f32], k: usize, seed: u64, iterations: usize) -> Vec<Vec3> {
    let pts: Vec<(Vec3, f32)> = ts.iter().zip(cs).filter(|(_, &c)| c > 0.0).map(|(&t, &c)| (t, c)).collect();
    if pts.is_empty() {
        return fibonacci_dirs(k);
    }
    let mut rng = seed ^ 0x5EED_F1BE_u64;
    let mut uniform = move || (splitmix(&mut rng) >> 11) as f64 / (1u64 << 53) as f64;
    // k-means++ on a strided subset (at most 8192 points) to keep seeding O(k·n).
    let stride = pts.len().div_ceil(8192);
    let sub: Vec<(Vec3, f32)> = pts.iter().step_by(stride).copied().collect();
    let mut dirs = vec![sub[(uniform() * sub.len() as f64) as usize % sub.len()].0];
    let mut dist: Vec<f64> = sub.iter().map(|(t, _)| (1.0 - dirs[0].dot(*t)) as f64).collect();
    while dirs.len() < k {
        let total: f64 = sub.iter().zip(&dist).map(|((_, c), d)| *c as f64 * d).sum();
        let next = if total <= 1e-12 {
            // Every point already coincides with a seed: fill with Fibonacci points.
            fibonacci_dirs(k)[dirs.len()]
        } else {
            let mut target = uniform() * total;
            let mut pick = sub.len() - 1;
            for (i, ((_, c), d)) in sub.iter().zip(&dist).enumerate() {
                target -= *c as f64 * d;
                if target <= 0.0 {
                    pick = i;
                    break;
                }
            }
            sub[pick].0
        };
        for ((t, _), d) in sub.iter().zip(dist.iter_mut()) {
            *d = d.min((1.0 - next.dot(*t)) as f64);
        }
        dirs.push(next);
    }
    let mut assign = vec![usize::MAX; pts.len()];
    for _ in 0..iterations {
        let mut changed = false;
        let mut sums = vec![Vec3::ZERO; k];
        for ((t, c), a) in pts.iter().zip(assign.iter_mut()) {
            let j = nearest(&dirs, *t);
            changed |= *a != j;
            *a = j;
            sums[j] += *t * *c;
        }
        for (d, s) in dirs.iter_mut().zip(&sums) {
            if s.length_squared() > 1e-20 {
                *d = s.normalize();
            }
        }
        if !changed {
            break;
        }
    }
    dirs
}

/// The 2×2 box average of a row-major array (sizes are powers of two).
fn downsample<const N: usize>(src: &[[f32; N]], w: usize, per_texel: usize) -> Vec<[f32; N]> {
    let (w2, h2) = (w / 2, src.len() / per_texel / w / 2);
    let mut out = vec![[0.0; N]; w2 * h2 * per_texel];
    for y in 0..h2 {
        for x in 0..w2 {
            for k in 0..per_texel {
                let o = &mut out[(y * w2 + x) * per_texel + k];
                for (dy, dx) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                    let s = &src[((2 * y + dy) * w + 2 * x + dx) * per_texel + k];
                    for c in 0..N {
                        o[c] += 0.25 * s[c];
                    }
                }
            }
        }
    }
    out
}

impl Bake {
    /// Bakes every pyramid. The map must be a square power of two.
    pub fn new(map: &TangentMap, options: BakeOptions) -> Result<Bake> {
        options.validate()?;
        let (w, h) = (map.width() as usize, map.height() as usize);
        if w != h || !w.is_power_of_two() {
            return Err(Error::param(
                "tangent map",
                format!("{w}×{h} is not a square power of two; the MIP pyramid needs one"),
            ));
        }
        let texels = map.texels();
        let ts: Vec<Vec3> = texels.iter().map(|x| x.t).collect();
        let cs: Vec<f32> = texels.iter().map(|x| x.c).collect();
        let k = options.k;
        let dirs = match options.mode {
            ClusterMode::Fixed => fibonacci_dirs(k),
            ClusterMode::Adaptive => kmeans_dirs(&ts, &cs, k, options.seed, 30),
        };
        let n = w * h;
        let mut clusters = vec![[0.0; 4]; n * k];
        let mut cluster_m2 = if options.covariance { vec![[0.0; 6]; n * k] } else { Vec::new() };
        let mut mean = Vec::with_capacity(n);
        let mut m2 = Vec::with_capacity(n);
        for (i, (&t, &c)) in ts.iter().zip(&cs).enumerate() {
            let ct = t * c;
            mean.push([ct.x, ct.y, ct.z, c]);
            m2.push(sym3_outer(t, c));
            if c > 0.0 {
                let j = nearest(&dirs, t);
                clusters[i * k + j] = [ct.x, ct.y, ct.z, c];
                if options.covariance {
                    cluster_m2[i * k + j] = sym3_outer(t, c);
                }
            }
        }
        let mut levels = vec![Level { width: w as u32, height: h as u32, mean, m2, clusters, cluster_m2 }];
        while levels.last().is_some_and(|l| l.width > 1) {
            let l = levels.last().expect("non-empty");
            let lw = l.width as usize;
            let next = Level {
                width: l.width / 2,
                height: l.height / 2,
                mean: downsample(&l.mean, lw, 1),
                m2: downsample(&l.m2, lw, 1),
                clusters: downsample(&l.clusters, lw, k),
                cluster_m2: if options.covariance { downsample(&l.cluster_m2, lw, k) } else { Vec::new() },
            };
            levels.push(next);
        }
        Ok(Bake { options, dirs, levels })
    }

    pub fn k(&self) -> usize {
        self.options.k
    }

    /// The coarsest level index (1×1).
    pub fn max_lod(&self) -> f32 {
        (self.levels.len() - 1) as f32
    }

    pub fn has_covariance(&self) -> bool {
        self.options.covariance
    }

    /// Checks a LoD against the pyramid, naming the valid range.
    pub fn check_lod(&self, lod: f32) -> Result<()> {
        if !(lod >= 0.0 && lod <= self.max_lod()) {
            return Err(Error::param("lod", format!("LoD {lod} is outside this pyramid's range 0..={}", self.max_lod())));
        }
        Ok(())
    }

    /// Trilinear, wrapping interpolation of every channel at texture
    /// coordinate `(u, v)` (one tile = [0,1)²) and a LoD already checked by
    /// [`Bake::check_lod`], exactly as a GPU sampler with repeat addressing
    /// and linear mip filtering would. Taps of zero weight are skipped.
    pub fn sample(&self, u: f32, v: f32, lod: f32, out: &mut Stats) {
        out.reset(self.k(), self.has_covariance());
        let l0 = lod.floor().max(0.0) as usize;
        let frac = lod - l0 as f32;
        let l0 = l0.min(self.levels.len() - 1);
        self.accumulate_level(l0, u, v, 1.0 - frac, out);
        if frac > 0.0 && l0 + 1 < self.levels.len() {
            self.accumulate_level(l0 + 1, u, v, frac, out);
        }
    }

    fn accumulate_level(&self, li: usize, u: f32, v: f32, weight: f32, out: &mut Stats) {
        let l = &self.levels[li];
        let (w, h) = (l.width as i64, l.height as i64);
        let x = u * w as f32 - 0.5;
        let y = v * h as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let k = self.k();
        for (dy, wy) in [(0, 1.0 - fy), (1, fy)] {
            for (dx, wx) in [(0, 1.0 - fx), (1, fx)] {
                let wt = weight * wx * wy;
                if wt == 0.0 {
                    continue;
                }
                let tx = (x0 as i64 + dx).rem_euclid(w) as usize;
                let ty = (y0 as i64 + dy).rem_euclid(h) as usize;
                let i = ty * w as usize + tx;
                add(&mut out.mean, &l.mean[i], wt);
                add(&mut out.m2, &l.m2[i], wt);
                for (o, s) in out.clusters.iter_mut().zip(&l.clusters[i * k..(i + 1) * k]) {
                    add(o, s, wt);
                }
                if !l.cluster_m2.is_empty() {
                    for (o, s) in out.cluster_m2.iter_mut().zip(&l.cluster_m2[i * k..(i + 1) * k]) {
                        add(o, s, wt);
                    }
                }
            }
        }
    }
}

#[inline]
fn add<const N: usize>(o: &mut [f32; N], s: &[f32; N], w: f32) {
    for c in 0..N {
        o[c] += w * s[c];
    }
}

/// The linear statistics of one footprint, as a filter reads them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    pub mean: [f32; 4],
    pub m2: Sym3,
    pub clusters: Vec<[f32; 4]>,
    /// Empty when the bake has no covariance.
    pub cluster_m2: Vec<Sym3>,
}

impl Stats {
    fn reset(&mut self, k: usize, covariance: bool) {
        self.mean = [0.0; 4];
        self.m2 = [0.0; 6];
        self.clusters.clear();
        self.clusters.resize(k, [0.0; 4]);
        self.cluster_m2.clear();
        if covariance {
            self.cluster_m2.resize(k, [0.0; 6]);
        }
    }
}
