//! Baking a tangent map into linear, MIP-mapped statistics (MATH.md §4, §6).
//!
//! Every channel is a coverage-weighted average, so 2×2 box MIP levels and
//! bilinear/trilinear interpolation are exact linear filters of it, and a
//! footprint's statistics never need the level-0 texels at shading time.

pub mod file;
pub mod gpu_layout;

use crate::texture::TangentMap;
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
    /// The mode's CLI name.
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

/// How a map is baked.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BakeOptions {
    /// Clusters per texel K, `1..=K_MAX`.
    pub k: usize,
    /// How the cluster directions are chosen.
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

/// The most memory a bake may take, in bytes, unless the environment
/// variable `FIBERLOD_BAKE_MEMORY_GIB` says otherwise: 8 GiB, a third of a
/// 24 GiB machine.
pub const BAKE_MEMORY_LIMIT: u64 = 8 << 30;

impl BakeOptions {
    /// The bytes a bake of a `size × size` map with these options holds:
    /// every level's statistics (mean 16, second moment 24, and per
    /// cluster 16 + 24 with covariance, bytes per texel), plus the map's
    /// tangents and coverage while it is built.
    pub fn memory_estimate(&self, size: u32) -> u64 {
        let per_texel = 16 + 24 + self.k as u64 * if self.covariance { 40 } else { 16 };
        let n = u64::from(size) * u64::from(size);
        // A pyramid holds 4/3 of its first level.
        n * per_texel * 4 / 3 + n * 16
    }

    /// The memory limit of a bake: [`BAKE_MEMORY_LIMIT`], or
    /// `FIBERLOD_BAKE_MEMORY_GIB` GiB.
    pub fn memory_limit() -> u64 {
        std::env::var("FIBERLOD_BAKE_MEMORY_GIB")
            .ok()
            .and_then(|v| v.trim().parse::<f64>().ok())
            .filter(|g| g.is_finite() && *g > 0.0)
            .map_or(BAKE_MEMORY_LIMIT, |g| (g * (1u64 << 30) as f64) as u64)
    }

    /// Refuses options the bake cannot take, naming the field.
    pub fn validate(&self) -> Result<()> {
        if self.k == 0 || self.k > K_MAX {
            return Err(Error::param(
                "k",
                format!("K = {} is out of range: fiberlod supports 1..={K_MAX} clusters", self.k),
            ));
        }
        Ok(())
    }
}

/// Symmetric 3×3 second moment, stored as `xx yy zz xy xz yz`.
pub type Sym3 = [f32; 6];

/// `c·t tᵀ` of one texel.
pub fn sym3_outer(t: Vec3, c: f32) -> Sym3 {
    [c * t.x * t.x, c * t.y * t.y, c * t.z * t.z, c * t.x * t.y, c * t.x * t.z, c * t.y * t.z]
}

/// `gᵀ M g` for a symmetric `M`.
#[inline]
pub fn sym3_quad(m: &Sym3, g: Vec3) -> f32 {
    m[0] * g.x * g.x
        + m[1] * g.y * g.y
        + m[2] * g.z * g.z
        + 2.0 * (m[3] * g.x * g.y + m[4] * g.x * g.z + m[5] * g.y * g.z)
}

/// `gᵀ M g`, floored at 0, summed in `f64`. For a narrow cluster and `g`
/// in the plane ⊥ its mean, the terms are of order 1 and their sum, the
/// cluster's variance along `g`, of order 1e-4: in `f32` the sum would keep
/// only three or four digits, which a narrow lobe's width then amplifies.
#[inline]
pub fn sym3_quad_f64(m: &Sym3, g: Vec3) -> f32 {
    let (x, y, z) = (f64::from(g.x), f64::from(g.y), f64::from(g.z));
    let m = m.map(f64::from);
    let q = m[0] * x * x + m[1] * y * y + m[2] * z * z + 2.0 * (m[3] * x * y + m[4] * x * z + m[5] * y * z);
    q.max(0.0) as f32
}

/// `M g` for a symmetric `M`.
#[inline]
pub fn sym3_mul(m: &Sym3, g: Vec3) -> Vec3 {
    Vec3::new(
        m[0] * g.x + m[3] * g.y + m[4] * g.z,
        m[3] * g.x + m[1] * g.y + m[5] * g.z,
        m[4] * g.x + m[5] * g.y + m[2] * g.z,
    )
}

/// One MIP level. All arrays are row-major; cluster arrays are texel-major
/// (`[texel][cluster]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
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
    /// The options it was baked with.
    pub options: BakeOptions,
    /// The K cluster directions (unit vectors).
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

/// Spherical k-means over coverage-weighted tangents: k-means++ seeding
/// (seeded, so deterministic) then Lloyd iterations on `argmax d·t`. Texels
/// with `c = 0` carry no weight. Clusters that end up empty keep their seed
/// direction, so there are always exactly `k` unit directions.
pub fn kmeans_dirs(ts: &[Vec3], cs: &[f32], k: usize, seed: u64, iterations: usize) -> Vec<Vec3> {
    let pts: Vec<(Vec3, f32)> = ts.iter().zip(cs).filter(|(_, &c)| c > 0.0).map(|(&t, &c)| (t, c)).collect();
    if pts.is_empty() {
        return fibonacci_dirs(k);
    }
    let mut rng = crate::rng::SplitMix64::new(seed ^ 0x5EED_F1BE_u64);
    let mut uniform = move || rng.next_f64();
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
        let (need, limit) = (options.memory_estimate(w as u32), BakeOptions::memory_limit());
        if need > limit {
            let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
            return Err(Error::param(
                "tangent map",
                format!(
                    "baking a {w}×{h} map at K = {} needs {:.1} GiB, more than the {:.1} GiB allowed (set \
FIBERLOD_BAKE_MEMORY_GIB to allow more, or bake a smaller map or fewer clusters)",
                    options.k,
                    gib(need),
                    gib(limit)
                ),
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

    /// Clusters per texel K.
    pub fn k(&self) -> usize {
        self.options.k
    }

    /// The coarsest level index (1×1).
    pub fn max_lod(&self) -> f32 {
        (self.levels.len() - 1) as f32
    }

    /// Whether the per-cluster second moments are stored.
    pub fn has_covariance(&self) -> bool {
        self.options.covariance
    }

    /// Checks a LoD against the pyramid, naming the valid range.
    pub fn check_lod(&self, lod: f32) -> Result<()> {
        if !(lod >= 0.0 && lod <= self.max_lod()) {
            return Err(Error::param(
                "lod",
                format!("LoD {lod} is outside this pyramid's range 0..={}", self.max_lod()),
            ));
        }
        Ok(())
    }

    /// The statistics `channels` of the footprint at texture coordinate
    /// `(u, v)` and `lod` (see [`Bake::sample`]), after checking the LoD.
    pub fn stats_at(&self, u: f32, v: f32, lod: f32, channels: Channels) -> Result<Stats> {
        self.check_lod(lod)?;
        let mut s = Stats::default();
        self.sample(u, v, lod, channels, &mut s);
        Ok(s)
    }

    /// Trilinear, wrapping interpolation of every channel at texture
    /// coordinate `(u, v)` (one tile = [0,1)²) and a LoD already checked by
    /// [`Bake::check_lod`], exactly as a GPU sampler with repeat addressing
    /// and linear mip filtering would. Taps of zero weight are skipped.
    pub fn sample(&self, u: f32, v: f32, lod: f32, channels: Channels, out: &mut Stats) {
        out.reset(self.k(), channels, self.has_covariance());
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
                // Repeat addressing; sizes are powers of two, so a mask wraps.
                let tx = ((x0 as i64 + dx) & (w - 1)) as usize;
                let ty = ((y0 as i64 + dy) & (h - 1)) as usize;
                let i = ty * w as usize + tx;
                add(&mut out.mean, &l.mean[i], wt);
                add(&mut out.m2, &l.m2[i], wt);
                for (o, s) in out.clusters.iter_mut().zip(&l.clusters[i * k..(i + 1) * k]) {
                    add(o, s, wt);
                }
                if !out.cluster_m2.is_empty() {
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
    /// `(mean c·t, mean c)`.
    pub mean: [f32; 4],
    /// `mean(c t tᵀ)`.
    pub m2: Sym3,
    /// Per cluster `(mean c·t·1_j, mean c·1_j)`; empty unless the filter reads clusters.
    pub clusters: Vec<[f32; 4]>,
    /// Empty when the bake has no covariance.
    pub cluster_m2: Vec<Sym3>,
}

impl Stats {
    fn reset(&mut self, k: usize, channels: Channels, covariance: bool) {
        self.mean = [0.0; 4];
        self.m2 = [0.0; 6];
        self.clusters.clear();
        if channels.clusters {
            self.clusters.resize(k, [0.0; 4]);
        }
        self.cluster_m2.clear();
        if channels.clusters && channels.cluster_m2 && covariance {
            self.cluster_m2.resize(k, [0.0; 6]);
        }
    }
}

/// Which statistics a filter reads beyond the mean `(c·t, c)`, so that a
/// renderer fetches only those (as a shader binds only its textures).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Channels {
    /// Per-cluster means `(c·t·1_j, c·1_j)`.
    pub clusters: bool,
    /// Per-cluster second moments (when the bake has them).
    pub cluster_m2: bool,
}

impl Channels {
    /// Every statistic.
    pub const ALL: Channels = Channels { clusters: true, cluster_m2: true };
    /// Only the mean and the mean second moment (the baselines).
    pub const MEAN_ONLY: Channels = Channels { clusters: false, cluster_m2: false };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::{generate, Pattern, PatternParams, Texel};
    const ALL: Channels = Channels::ALL;

    fn knit(res: u32) -> TangentMap {
        generate(
            Pattern::Knit,
            &PatternParams { resolution: res, repeats: (res / 8).min(4), ..PatternParams::default_for(Pattern::Knit) },
        )
        .unwrap()
    }

    #[test]
    fn fibonacci_dirs_are_unit_and_spread() {
        for n in [1, 2, 8, 16, 64] {
            let d = fibonacci_dirs(n);
            assert_eq!(d.len(), n);
            assert!(d.iter().all(|v| (v.length() - 1.0).abs() < 1e-5));
            // Equal-area cells: the mean is close to the origin.
            let m: Vec3 = d.iter().copied().sum::<Vec3>() / n as f32;
            assert!(n < 8 || m.length() < 0.05, "n={n}: |mean| = {}", m.length());
        }
    }

    #[test]
    fn kmeans_is_deterministic_and_beats_fixed_cells() {
        let map = knit(64);
        let ts: Vec<Vec3> = map.texels().iter().map(|x| x.t).collect();
        let cs: Vec<f32> = map.texels().iter().map(|x| x.c).collect();
        let a = kmeans_dirs(&ts, &cs, 8, 3, 30);
        assert_eq!(a, kmeans_dirs(&ts, &cs, 8, 3, 30));
        assert_ne!(a, kmeans_dirs(&ts, &cs, 8, 4, 30), "the seed must matter");
        // Adaptive directions fit the map's tangents better than fixed cells.
        let cost = |dirs: &[Vec3]| -> f32 {
            ts.iter().zip(&cs).map(|(t, c)| c * (1.0 - dirs[nearest(dirs, *t)].dot(*t))).sum()
        };
        assert!(cost(&a) < 0.5 * cost(&fibonacci_dirs(8)), "{} vs {}", cost(&a), cost(&fibonacci_dirs(8)));
    }

    /// Every level is the exact average of its level-0 block (linearity),
    /// and cluster statistics partition the mean ones.
    #[test]
    fn pyramid_levels_are_exact_box_averages() {
        let map = knit(32);
        let b = Bake::new(&map, BakeOptions { k: 8, ..BakeOptions::default() }).unwrap();
        assert_eq!(b.levels.len(), 6);
        let k = b.k();
        for (li, l) in b.levels.iter().enumerate() {
            let s = 1usize << li;
            for y in 0..l.height as usize {
                for x in 0..l.width as usize {
                    let mut want = [0.0f64; 4];
                    for dy in 0..s {
                        for dx in 0..s {
                            let t = map.texels()[(y * s + dy) * 32 + x * s + dx];
                            let ct = t.t * t.c;
                            for (w, v) in want.iter_mut().zip([ct.x, ct.y, ct.z, t.c]) {
                                *w += v as f64 / (s * s) as f64;
                            }
                        }
                    }
                    let i = y * l.width as usize + x;
                    for (c, want) in want.iter().enumerate() {
                        assert!((l.mean[i][c] as f64 - want).abs() < 1e-5, "level {li} ({x},{y})");
                        let sum: f32 = (0..k).map(|j| l.clusters[i * k + j][c]).sum();
                        assert!((sum as f64 - want).abs() < 1e-5);
                    }
                    let m2sum: f32 = (0..k).map(|j| l.cluster_m2[i * k + j][0]).sum();
                    assert!((m2sum - l.m2[i][0]).abs() < 1e-5);
                }
            }
        }
    }

    #[test]
    fn sampling_is_trilinear_and_wraps() {
        let map = knit(16);
        let b = Bake::new(&map, BakeOptions { k: 4, ..BakeOptions::default() }).unwrap();
        let mut s = Stats::default();
        // A texel centre at an integer LoD returns that texel exactly.
        let l = &b.levels[2];
        b.sample((1.5) / 4.0, (2.5) / 4.0, 2.0, ALL, &mut s);
        assert_eq!(s.mean, l.mean[2 * 4 + 1]);
        // Half-way between levels: the average of both levels' values.
        let (mut a, mut c) = (Stats::default(), Stats::default());
        b.sample(0.3, 0.7, 1.0, ALL, &mut a);
        b.sample(0.3, 0.7, 2.0, ALL, &mut c);
        b.sample(0.3, 0.7, 1.5, ALL, &mut s);
        for i in 0..4 {
            assert!((s.mean[i] - 0.5 * (a.mean[i] + c.mean[i])).abs() < 1e-6);
        }
        // Repeat addressing: u and u + 1 (and u − 1) agree.
        b.sample(0.01, 0.99, 0.0, ALL, &mut a);
        b.sample(1.01, -0.01, 0.0, ALL, &mut c);
        for i in 0..4 {
            assert!((a.mean[i] - c.mean[i]).abs() < 1e-5);
        }
        // At the top level every tap is the whole-map mean.
        b.sample(0.123, 0.456, b.max_lod(), ALL, &mut s);
        let top = b.levels.last().unwrap().mean[0];
        assert!(s.mean.iter().zip(top).all(|(a, b)| (a - b).abs() < 1e-6), "{:?} vs {top:?}", s.mean);
    }

    #[test]
    fn bad_options_and_maps_are_refused() {
        let map = knit(16);
        for k in [0, K_MAX + 1] {
            let e = Bake::new(&map, BakeOptions { k, ..BakeOptions::default() }).unwrap_err().to_string();
            assert!(e.contains(&format!("K = {k}")) && e.contains("1..=64"), "{e}");
        }
        let odd = TangentMap::new(12, 12, vec![Texel { t: Vec3::X, c: 1.0 }; 144]).unwrap();
        let e = Bake::new(&odd, BakeOptions::default()).unwrap_err().to_string();
        assert!(e.contains("12×12") && e.contains("power of two"), "{e}");
        let b = Bake::new(&map, BakeOptions { k: 2, ..BakeOptions::default() }).unwrap();
        for lod in [-0.5, 4.5, f32::NAN] {
            let e = b.check_lod(lod).unwrap_err().to_string();
            assert!(e.contains("0..=4"), "{e}");
        }
        assert!(b.check_lod(4.0).is_ok() && b.check_lod(0.0).is_ok());
    }

    #[test]
    fn file_round_trip_and_corruption() {
        let map = knit(16);
        let path = std::path::Path::new("test.flbake");
        for cov in [false, true] {
            let b = Bake::new(&map, BakeOptions { k: 5, covariance: cov, ..BakeOptions::default() }).unwrap();
            let bytes = file::to_bytes(&b);
            assert_eq!(file::from_bytes(&bytes, path).unwrap(), b);
            // Truncated anywhere: a clear error, never a panic.
            for cut in [0, 7, 11, 20, 43, 100, bytes.len() / 2, bytes.len() - 1] {
                let e = file::from_bytes(&bytes[..cut], path).unwrap_err().to_string();
                assert!(e.starts_with("test.flbake: "), "{e}");
                assert!(e.contains("truncated"), "cut {cut}: {e}");
            }
            // One flipped payload byte: the checksum catches it.
            let mut bad = bytes.clone();
            bad[bytes.len() / 2] ^= 0x10;
            assert!(file::from_bytes(&bad, path).unwrap_err().to_string().contains("checksum"));
            // A future version is refused by name.
            let mut v2 = bytes.clone();
            v2[8] = 2;
            let e = file::from_bytes(&v2, path).unwrap_err().to_string();
            assert!(e.contains("version 2") && e.contains("version 1"), "{e}");
            let mut k0 = bytes.clone();
            k0[12..16].copy_from_slice(&0u32.to_le_bytes());
            assert!(file::from_bytes(&k0, path).unwrap_err().to_string().contains("K = 0"));
        }
        let e = file::from_bytes(b"PNG\x89 not a bake file", path).unwrap_err().to_string();
        assert!(e.contains("bad magic"), "{e}");
        let e = file::load(std::path::Path::new("/nonexistent/x.flbake")).unwrap_err().to_string();
        assert!(e.contains("/nonexistent/x.flbake"), "{e}");
    }

    /// A map whose bake would not fit the memory limit is refused before
    /// anything is allocated, with the memory it would need (a 4096² map
    /// at K = 16 needs about 14.7 GiB). The 2048² map at K = 64 here
    /// needs 13 GiB.
    #[test]
    fn bakes_beyond_the_memory_limit_are_refused_up_front() {
        let o = BakeOptions { k: 16, ..BakeOptions::default() };
        let gib = o.memory_estimate(4096) as f64 / (1u64 << 30) as f64;
        assert!((14.0..15.5).contains(&gib), "{gib}");
        let texels = vec![Texel { t: Vec3::X, c: 1.0 }; 2048 * 2048];
        let map = TangentMap::new(2048, 2048, texels).unwrap();
        let e = Bake::new(&map, BakeOptions { k: 64, ..BakeOptions::default() }).unwrap_err().to_string();
        assert!(e.contains("2048×2048") && e.contains("GiB") && e.contains("FIBERLOD_BAKE_MEMORY_GIB"), "{e}");
    }
}
