//! Baking a tangent map into linear, MIP-mapped statistics (MATH.md §4, §6).
//!
//! Every channel is a coverage-weighted average, so 2×2 box MIP levels and
//! bilinear/trilinear interpolation are exact linear filters of it, and a
//! footprint's statistics never need the level-0 texels at shading time.

pub mod file;
pub mod gpu_layout;
pub mod memory;

use crate::texture::{TangentMap, Texel};
use crate::{Error, Result};
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// The largest supported cluster count (GPU array layers and uniforms).
pub const K_MAX: usize = 64;

/// How the K cluster directions are chosen (MATH.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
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

impl BakeOptions {
    /// The bytes a bake of a `size × size` map with these options holds
    /// (MATH.md §4.5): level 0's tangents, coverage and cluster ids (17
    /// bytes per texel), level 1's mean (16 bytes per texel of it), and
    /// from level [`DENSE_FROM`] on every statistic (mean 16, second moment
    /// 24, and per cluster 16 + 24 with covariance, bytes per texel), times
    /// 4/3 for the pyramid; plus the map's own 16 bytes per texel, which the
    /// caller holds while it bakes.
    pub fn memory_estimate(&self, size: u32) -> u64 {
        let per_texel = 16 + 24 + self.k as u64 * if self.covariance { 40 } else { 16 };
        let n = u64::from(size) * u64::from(size);
        let dense = n >> (2 * DENSE_FROM);
        n * (16 + 1 + 16) + n / 4 * 16 + dense * per_texel * 4 / 3
    }

    /// What a colour map adds to [`BakeOptions::memory_estimate`] (MATH.md
    /// §4.6): level 0's colour (12 bytes per texel), level 1's mean colour
    /// (12 per texel of it), and from level [`DENSE_FROM`] on the mean and
    /// per-cluster colours (12 + 12 K), times 4/3; plus the map's own 12.
    pub fn colour_estimate(&self, size: u32) -> u64 {
        let n = u64::from(size) * u64::from(size);
        let dense = n >> (2 * DENSE_FROM);
        n * (12 + 12) + n / 4 * 12 + dense * (12 + 12 * self.k as u64) * 4 / 3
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

/// A coverage-weighted linear colour `c·rgb` (MATH.md §4.6).
pub type Tint = [f32; 3];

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

/// The first MIP level that stores every statistic (MATH.md §4.5). The
/// finer ones are sums of at most four level-0 texels per texel, each in
/// one cluster, so they are derived from level 0's tangents and cluster
/// ids where they are read ([`Bake::sample`], [`Bake::dense_level`]):
/// the bake holds 1/16 of the per-cluster statistics a full pyramid would.
pub const DENSE_FROM: usize = 2;

/// One MIP level. All arrays are row-major; cluster arrays are texel-major
/// (`[texel][cluster]`). Below [`DENSE_FROM`] a level stores only its
/// `mean` (none at level 0, where it is [`Bake::base`]'s `c·t`), and
/// [`Bake::dense_level`] derives the rest.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// `(mean c·t, mean c)`: the baselines' mean tangent; empty at level 0.
    pub mean: Vec<[f32; 4]>,
    /// `mean(c t tᵀ)`: the moments baseline; empty below [`DENSE_FROM`].
    pub m2: Vec<Sym3>,
    /// Per cluster `(mean c·t·1_j, mean c·1_j)`; empty below [`DENSE_FROM`].
    pub clusters: Vec<[f32; 4]>,
    /// Per cluster `mean(c t tᵀ 1_j)`; empty without covariance and below
    /// [`DENSE_FROM`].
    pub cluster_m2: Vec<Sym3>,
    /// `mean(c·rgb)`: the footprint's colour (MATH.md §4.6); empty for an
    /// uncoloured bake and at level 0.
    pub mean_colour: Vec<Tint>,
    /// Per cluster `mean(c·rgb·1_j)`; empty for an uncoloured bake and below
    /// [`DENSE_FROM`].
    pub colour: Vec<Tint>,
}

impl Level {
    /// A `width²` level with no statistics (level 0 stores none of its own).
    pub(crate) fn empty(width: usize) -> Level {
        Level::with_capacity(width, 0, false, false)
    }

    /// A `width²` level with room for every statistic of `k` clusters.
    fn with_capacity(width: usize, k: usize, covariance: bool, colour: bool) -> Level {
        let n = width * width;
        let c = if colour { n } else { 0 };
        Level {
            width: width as u32,
            height: width as u32,
            mean: Vec::with_capacity(n),
            m2: Vec::with_capacity(n),
            clusters: Vec::with_capacity(n * k),
            cluster_m2: Vec::with_capacity(if covariance { n * k } else { 0 }),
            mean_colour: Vec::with_capacity(c),
            colour: Vec::with_capacity(c * k),
        }
    }

    /// Appends one texel's statistics.
    fn push(&mut self, t: &DenseTexel) {
        self.mean.push(t.mean);
        self.m2.push(t.m2);
        self.clusters.extend_from_slice(&t.clusters);
        self.cluster_m2.extend_from_slice(&t.cluster_m2);
        if let Some(c) = &t.colour {
            self.mean_colour.push(c.mean);
            self.colour.extend_from_slice(&c.clusters);
        }
    }

    /// The next coarser level: every array's 2×2 box average (`k` clusters
    /// per texel; empty arrays stay empty).
    fn downsampled(&self, k: usize) -> Level {
        let w = self.width as usize;
        Level {
            width: self.width / 2,
            height: self.height / 2,
            mean: downsample(&self.mean, w, 1),
            m2: downsample(&self.m2, w, 1),
            clusters: downsample(&self.clusters, w, k),
            cluster_m2: downsample(&self.cluster_m2, w, k),
            mean_colour: downsample(&self.mean_colour, w, 1),
            colour: downsample(&self.colour, w, k),
        }
    }
}

/// A baked tangent map: cluster directions, level 0's texels with their
/// clusters, and the pyramid of statistics above them (MATH.md §4.4–4.5).
#[derive(Clone, Debug, PartialEq)]
pub struct Bake {
    /// The options it was baked with.
    pub options: BakeOptions,
    /// The K cluster directions (unit vectors).
    pub dirs: Vec<Vec3>,
    /// Level 0's texels `(t, c)`: the map's unit tangents and coverage.
    pub base: Vec<[f32; 4]>,
    /// Level 0's cluster per texel, `nearest(dirs, t)` (0 where `c = 0`,
    /// which weighs nothing).
    pub ids: Vec<u8>,
    /// Level 0's linear yarn colour per texel (not weighted by coverage);
    /// empty for an uncoloured map (MATH.md §4.6).
    pub base_colour: Vec<[f32; 3]>,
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
/// direction, so there are always exactly `k` unit directions. Beyond the
/// texels it holds a byte per texel.
pub fn kmeans_dirs(texels: &[Texel], k: usize, seed: u64, iterations: usize) -> Vec<Vec3> {
    let pts = || texels.iter().filter(|x| x.c > 0.0);
    let n = pts().count();
    if n == 0 {
        return fibonacci_dirs(k);
    }
    let mut rng = crate::rng::SplitMix64::new(seed ^ 0x5EED_F1BE_u64);
    let mut uniform = move || rng.next_f64();
    // k-means++ on a strided subset (at most 8192 points) to keep seeding O(k·n).
    let stride = n.div_ceil(8192);
    let sub: Vec<(Vec3, f32)> = pts().step_by(stride).map(|x| (x.t, x.c)).collect();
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
    let mut assign = vec![u8::MAX; n];
    for _ in 0..iterations {
        let mut changed = false;
        let mut sums = vec![Vec3::ZERO; k];
        for (x, a) in pts().zip(assign.iter_mut()) {
            let j = nearest(&dirs, x.t);
            changed |= *a as usize != j;
            *a = j as u8;
            sums[j] += x.t * x.c;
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

/// One texel's statistics in full: what a level at or above [`DENSE_FROM`]
/// stores per texel, and what a finer one derives.
#[derive(Clone, Debug)]
struct DenseTexel {
    mean: [f32; 4],
    m2: Sym3,
    clusters: Vec<[f32; 4]>,
    cluster_m2: Vec<Sym3>,
    colour: Option<Colours>,
}

/// A coloured texel's `mean(c·rgb)` and per-cluster `mean(c·rgb·1_j)`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Colours {
    /// `mean(c·rgb)`.
    pub mean: Tint,
    /// Per cluster `mean(c·rgb·1_j)`; they sum to `mean`.
    pub clusters: Vec<Tint>,
}

impl DenseTexel {
    fn zero(k: usize, covariance: bool, colour: bool) -> DenseTexel {
        DenseTexel {
            mean: [0.0; 4],
            m2: [0.0; 6],
            clusters: vec![[0.0; 4]; k],
            cluster_m2: if covariance { vec![[0.0; 6]; k] } else { Vec::new() },
            colour: colour.then(|| Colours { mean: [0.0; 3], clusters: vec![[0.0; 3]; k] }),
        }
    }

    fn reset(&mut self) {
        self.mean = [0.0; 4];
        self.m2 = [0.0; 6];
        self.clusters.fill([0.0; 4]);
        self.cluster_m2.fill([0.0; 6]);
        if let Some(c) = &mut self.colour {
            c.mean = [0.0; 3];
            c.clusters.fill([0.0; 3]);
        }
    }

    /// `self += w · o`, channel by channel, as [`downsample`] sums.
    fn add_scaled(&mut self, o: &DenseTexel, w: f32) {
        add(&mut self.mean, &o.mean, w);
        add(&mut self.m2, &o.m2, w);
        for (a, b) in self.clusters.iter_mut().zip(&o.clusters) {
            add(a, b, w);
        }
        for (a, b) in self.cluster_m2.iter_mut().zip(&o.cluster_m2) {
            add(a, b, w);
        }
        if let (Some(a), Some(b)) = (&mut self.colour, &o.colour) {
            add(&mut a.mean, &b.mean, w);
            for (a, b) in a.clusters.iter_mut().zip(&b.clusters) {
                add(a, b, w);
            }
        }
    }
}

impl Bake {
    /// Bakes every pyramid. The map must be a square power of two, and the
    /// bake must fit the memory the machine and the process allow
    /// ([`memory::limits`]): one that does not is refused before anything
    /// is allocated, saying what it needs and what limits it.
    pub fn new(map: &TangentMap, options: BakeOptions) -> Result<Bake> {
        Bake::with_limits(map, options, &memory::limits())
    }

    /// [`Bake::new`] refusing bakes whose [`BakeOptions::memory_estimate`]
    /// exceeds `limit` bytes (and no other limit).
    pub fn with_memory_limit(map: &TangentMap, options: BakeOptions, limit: u64) -> Result<Bake> {
        let l = memory::Limit { bytes: limit, address_space: false, why: "allowed".into() };
        Bake::with_limits(map, options, &[l])
    }

    /// [`Bake::new`] held to `limits`.
    pub fn with_limits(map: &TangentMap, options: BakeOptions, limits: &[memory::Limit]) -> Result<Bake> {
        options.validate()?;
        let (w, h) = (map.width() as usize, map.height() as usize);
        if w != h || !w.is_power_of_two() {
            return Err(Error::param(
                "tangent map",
                format!("{w}×{h} is not a square power of two; the MIP pyramid needs one"),
            ));
        }
        let coloured = map.colour().is_some();
        memory::check(&options, w as u32, coloured, limits).map_err(|e| Error::param("tangent map", e))?;
        let texels = map.texels();
        let k = options.k;
        let dirs = match options.mode {
            ClusterMode::Fixed => fibonacci_dirs(k),
            ClusterMode::Adaptive => kmeans_dirs(texels, k, options.seed, 30),
        };
        let base: Vec<[f32; 4]> = texels.iter().map(|x| [x.t.x, x.t.y, x.t.z, x.c]).collect();
        let ids: Vec<u8> = texels.iter().map(|x| if x.c > 0.0 { nearest(&dirs, x.t) as u8 } else { 0 }).collect();
        let base_colour = map.colour().map_or_else(Vec::new, |c| c.iter().map(|c| c.to_array()).collect());
        let mut bake = Bake { options, dirs, base, ids, base_colour, levels: vec![Level::empty(w)] };
        if w > 1 {
            let mut l1 = Level::empty(w / 2);
            l1.mean = downsample(&bake.level0_mean(), w, 1);
            if coloured {
                l1.mean_colour = downsample(&bake.level0_tint(), w, 1);
            }
            bake.levels.push(l1);
        }
        if w >= 1 << DENSE_FROM {
            let l2 = bake.level2();
            bake.levels.push(l2);
        }
        while let Some(l) = bake.levels.last().filter(|l| l.width > 1) {
            let next = l.downsampled(k);
            bake.levels.push(next);
        }
        Ok(bake)
    }

    /// Level 0's `(c·t, c)` per texel.
    pub fn level0_mean(&self) -> Vec<[f32; 4]> {
        self.base
            .iter()
            .map(|b| {
                let ct = Vec3::new(b[0], b[1], b[2]) * b[3];
                [ct.x, ct.y, ct.z, b[3]]
            })
            .collect()
    }

    /// Level 0's `c·rgb` per texel; empty for an uncoloured bake.
    pub fn level0_tint(&self) -> Vec<Tint> {
        (0..self.base_colour.len()).map(|i| self.base_tint(i)).collect()
    }

    /// Whether the bake carries yarn colour (MATH.md §4.6).
    pub fn has_colour(&self) -> bool {
        !self.base_colour.is_empty()
    }

    /// Level-0 texel `i`'s statistics added to `o` with weight `w`, as a
    /// full level 0 would hold them: `(c·t, c)` and `c t tᵀ` in the mean,
    /// the second moment and its cluster. A texel with `c = 0` adds nothing.
    fn add_base(&self, i: usize, w: f32, o: &mut DenseTexel) {
        if let Some(s) = self.base_stats(i) {
            add_texel(&mut o.mean, &mut o.m2, &mut o.clusters, &mut o.cluster_m2, s, w);
            if let Some(c) = &mut o.colour {
                add_tint(&mut c.mean, &mut c.clusters, self.base_tint(i), s.2, w);
            }
        }
    }

    /// Level-1 texel `(x, y)`: the box average of its four level-0 texels,
    /// summed in [`downsample`]'s order so that it is bit for bit what a
    /// stored level 1 would hold.
    fn level1_texel(&self, x: usize, y: usize, o: &mut DenseTexel) {
        let w0 = self.levels[0].width as usize;
        for (dy, dx) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            self.add_base((2 * y + dy) * w0 + 2 * x + dx, 0.25, o);
        }
    }

    /// Level [`DENSE_FROM`] = 2, from level 0 through level 1's texels, one
    /// at a time.
    fn level2(&self) -> Level {
        let mut child = DenseTexel::zero(self.k(), self.has_covariance(), self.has_colour());
        self.derived_level(self.levels[0].width as usize / 4, |x, y, o| {
            for (dy, dx) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                child.reset();
                self.level1_texel(2 * x + dx, 2 * y + dy, &mut child);
                o.add_scaled(&child, 0.25);
            }
        })
    }

    /// A `width²` level whose every texel `texel(x, y, o)` adds into a
    /// zeroed `o`.
    fn derived_level(&self, width: usize, mut texel: impl FnMut(usize, usize, &mut DenseTexel)) -> Level {
        let (k, cov, col) = (self.k(), self.has_covariance(), self.has_colour());
        let mut l = Level::with_capacity(width, k, cov, col);
        let mut o = DenseTexel::zero(k, cov, col);
        for y in 0..width {
            for x in 0..width {
                o.reset();
                texel(x, y, &mut o);
                l.push(&o);
            }
        }
        l
    }

    /// Level `li` with every statistic: borrowed from [`DENSE_FROM`] on,
    /// derived from level 0 below it, bit for bit what a full pyramid would
    /// hold there.
    pub fn dense_level(&self, li: usize) -> std::borrow::Cow<'_, Level> {
        use std::borrow::Cow;
        if li >= DENSE_FROM {
            return Cow::Borrowed(&self.levels[li]);
        }
        let w = self.levels[li].width as usize;
        Cow::Owned(self.derived_level(w, |x, y, o| match li {
            0 => self.add_base(y * w + x, 1.0, o),
            _ => self.level1_texel(x, y, o),
        }))
    }

    /// The bytes this bake holds in memory (and on disk, with the 44-byte
    /// header, 12 bytes per cluster direction, the ids' padding to a
    /// multiple of 4 and the 8-byte checksum).
    pub fn bytes(&self) -> u64 {
        let levels: usize = self
            .levels
            .iter()
            .map(|l| {
                16 * l.mean.len()
                    + 24 * l.m2.len()
                    + 16 * l.clusters.len()
                    + 24 * l.cluster_m2.len()
                    + 12 * (l.mean_colour.len() + l.colour.len())
            })
            .sum();
        (16 * self.base.len() + self.ids.len() + 12 * self.base_colour.len() + levels) as u64
    }

    /// The bytes of the full pyramid this bake stands for: every statistic
    /// of every level (MATH.md §4.4).
    pub fn full_bytes(&self) -> u64 {
        let colour = if self.has_colour() { 12 + 12 * self.k() as u64 } else { 0 };
        let per_texel = 16 + 24 + self.k() as u64 * if self.has_covariance() { 40 } else { 16 } + colour;
        self.levels.iter().map(|l| u64::from(l.width * l.height) * per_texel).sum()
    }

    /// Level-0 width (= height).
    pub fn size(&self) -> u32 {
        self.levels[0].width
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
        out.reset(self.k(), channels, self.has_covariance(), self.has_colour());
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
                match li {
                    0 => {
                        self.add_base_tap(i, wt, out);
                        continue;
                    }
                    1 => {
                        self.add_level1_tap(tx, ty, wt, out);
                        continue;
                    }
                    _ => {}
                }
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
                if let Some(c) = &mut out.colour {
                    add(&mut c.mean, &l.mean_colour[i], wt);
                    for (o, s) in c.clusters.iter_mut().zip(&l.colour[i * k..(i + 1) * k]) {
                        add(o, s, wt);
                    }
                }
            }
        }
    }
}

impl Bake {
    /// Level-0 texel `i`'s `((c·t, c), c t tᵀ, cluster)`, or `None` where
    /// `c = 0`.
    #[inline]
    fn base_stats(&self, i: usize) -> Option<([f32; 4], Sym3, usize)> {
        let b = self.base[i];
        if b[3] <= 0.0 {
            return None;
        }
        let t = Vec3::new(b[0], b[1], b[2]);
        let ct = t * b[3];
        Some(([ct.x, ct.y, ct.z, b[3]], sym3_outer(t, b[3]), self.ids[i] as usize))
    }

    /// One bilinear tap of weight `wt` on level-0 texel `i`: what a stored
    /// level 0 adds (its other clusters hold zeros).
    fn add_base_tap(&self, i: usize, wt: f32, out: &mut Stats) {
        if let Some(s) = self.base_stats(i) {
            add_texel(&mut out.mean, &mut out.m2, &mut out.clusters, &mut out.cluster_m2, s, wt);
            if let Some(c) = &mut out.colour {
                add_tint(&mut c.mean, &mut c.clusters, self.base_tint(i), s.2, wt);
            }
        }
    }

    /// Level-0 texel `i`'s `c·rgb` (zero for an uncoloured bake).
    #[inline]
    fn base_tint(&self, i: usize) -> Tint {
        match self.base_colour.get(i) {
            Some(rgb) => rgb.map(|v| v * self.base[i][3]),
            None => [0.0; 3],
        }
    }

    /// One bilinear tap of weight `wt` on level-1 texel `(x, y)`: its four
    /// level-0 texels summed per cluster in [`downsample`]'s order, then
    /// weighted, so that the sum is bit for bit a stored level 1's.
    fn add_level1_tap(&self, x: usize, y: usize, wt: f32, out: &mut Stats) {
        let w0 = self.levels[0].width as usize;
        let mut m2 = [0.0; 6];
        // The texel's clusters (at most four) and their sums.
        let (mut ids, mut cm, mut cm2, mut n) = ([0usize; 4], [[0.0f32; 4]; 4], [[0.0f32; 6]; 4], 0);
        let mut tint = [[0.0f32; 3]; 4];
        for (dy, dx) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            let i = (2 * y + dy) * w0 + 2 * x + dx;
            let Some((m, s2, j)) = self.base_stats(i) else { continue };
            add(&mut m2, &s2, 0.25);
            let slot = ids[..n].iter().position(|&i| i == j).unwrap_or_else(|| {
                ids[n] = j;
                n += 1;
                n - 1
            });
            add(&mut cm[slot], &m, 0.25);
            add(&mut cm2[slot], &s2, 0.25);
            add(&mut tint[slot], &self.base_tint(i), 0.25);
        }
        add(&mut out.mean, &self.levels[1].mean[y * (w0 / 2) + x], wt);
        if let Some(c) = &mut out.colour {
            add(&mut c.mean, &self.levels[1].mean_colour[y * (w0 / 2) + x], wt);
            for s in 0..n {
                if let Some(o) = c.clusters.get_mut(ids[s]) {
                    add(o, &tint[s], wt);
                }
            }
        }
        add(&mut out.m2, &m2, wt);
        for s in 0..n {
            if let Some(o) = out.clusters.get_mut(ids[s]) {
                add(o, &cm[s], wt);
            }
            if let Some(o) = out.cluster_m2.get_mut(ids[s]) {
                add(o, &cm2[s], wt);
            }
        }
    }
}

/// One level-0 texel's `((c·t, c), c t tᵀ, cluster j)` added with weight `w`
/// to a mean, second moment and per-cluster arrays (which may be empty:
/// the channels not read).
fn add_texel(
    mean: &mut [f32; 4],
    m2: &mut Sym3,
    clusters: &mut [[f32; 4]],
    cluster_m2: &mut [Sym3],
    (m, s2, j): ([f32; 4], Sym3, usize),
    w: f32,
) {
    add(mean, &m, w);
    add(m2, &s2, w);
    if let Some(c) = clusters.get_mut(j) {
        add(c, &m, w);
    }
    if let Some(c) = cluster_m2.get_mut(j) {
        add(c, &s2, w);
    }
}

/// `c·rgb` of a texel in cluster `j` added to a mean colour and its
/// cluster's, with weight `w`.
fn add_tint(mean: &mut Tint, clusters: &mut [Tint], tint: Tint, j: usize, w: f32) {
    add(mean, &tint, w);
    if let Some(c) = clusters.get_mut(j) {
        add(c, &tint, w);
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
    /// The footprint's `mean(c·rgb)` and, when clusters are read, each
    /// cluster's `mean(c·rgb·1_j)`; `None` for an uncoloured bake, whose
    /// yarn is white (MATH.md §4.6).
    pub colour: Option<Colours>,
}

impl Stats {
    /// `mean(c·rgb)`: the footprint's coverage-weighted colour (`(c, c, c)`
    /// for white yarn).
    pub fn tint(&self) -> glam::Vec3 {
        match &self.colour {
            Some(c) => c.mean.into(),
            None => glam::Vec3::splat(self.mean[3]),
        }
    }

    /// Cluster `j`'s `mean(c·rgb·1_j) = W_j·colour_j` (`W_j` for white yarn).
    #[inline]
    pub fn cluster_tint(&self, j: usize) -> glam::Vec3 {
        match self.colour.as_ref().and_then(|c| c.clusters.get(j)) {
            Some(c) => (*c).into(),
            None => glam::Vec3::splat(self.clusters[j][3]),
        }
    }

    fn reset(&mut self, k: usize, channels: Channels, covariance: bool, colour: bool) {
        self.colour = colour.then(|| {
            let mut c = self.colour.take().unwrap_or_default();
            c.mean = [0.0; 3];
            c.clusters.clear();
            if channels.clusters {
                c.clusters.resize(k, [0.0; 3]);
            }
            c
        });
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
        let a = kmeans_dirs(map.texels(), 8, 3, 30);
        assert_eq!(a, kmeans_dirs(map.texels(), 8, 3, 30));
        assert_ne!(a, kmeans_dirs(map.texels(), 8, 4, 30), "the seed must matter");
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
        for li in 0..b.levels.len() {
            let l = &*b.dense_level(li);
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
            // A future version is refused by name, and version 1 (every
            // level in full) with the command that makes a version 2.
            let mut v3 = bytes.clone();
            v3[8] = 3;
            let e = file::from_bytes(&v3, path).unwrap_err().to_string();
            assert!(e.contains("version 3") && e.contains("version 2"), "{e}");
            v3[8] = 1;
            let e = file::from_bytes(&v3, path).unwrap_err().to_string();
            assert!(e.contains("version 1") && e.contains("re-bake") && e.contains("fiberlod bake"), "{e}");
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
    /// anything is allocated, with the memory it would need. A 4096² map at
    /// K = 16 needs about 1.5 GiB (a full pyramid would need 14.7).
    #[test]
    fn bakes_beyond_the_memory_limit_are_refused_up_front() {
        let o = BakeOptions { k: 16, ..BakeOptions::default() };
        let gib = o.memory_estimate(4096) as f64 / (1u64 << 30) as f64;
        assert!((1.3..1.7).contains(&gib), "{gib}");
        let map = knit(256);
        let need = o.memory_estimate(256);
        let e = Bake::with_memory_limit(&map, o, need - 1).unwrap_err().to_string();
        assert!(e.contains("256×256") && e.contains("needs about 6 MiB") && e.contains("allowed"), "{e}");
        assert!(Bake::with_memory_limit(&map, o, need).is_ok());
    }

    /// Colour adds at most half to the compact bake's bytes (issue target;
    /// MATH.md §4.6 counts 32 bytes on 91 per level-0 texel at K = 16), and
    /// the estimates that guard memory count it.
    #[test]
    fn colour_adds_at_most_half_the_compact_bytes() {
        let map = knit(64);
        let rgb = vec![Vec3::new(0.2, 0.5, 0.9); 64 * 64];
        let coloured = map.clone().with_colour(rgb).unwrap();
        let o = BakeOptions::default();
        let (plain, col) = (Bake::new(&map, o).unwrap(), Bake::new(&coloured, o).unwrap());
        let ratio = col.bytes() as f64 / plain.bytes() as f64;
        assert!((1.3..=1.5).contains(&ratio), "colour adds {:.1} %", 100.0 * (ratio - 1.0));
        let extra = col.bytes() - plain.bytes();
        assert!(o.colour_estimate(64) >= extra, "{} < {extra}", o.colour_estimate(64));
        let over = o.colour_estimate(64) as f64 / (extra + 64 * 64 * 12) as f64;
        assert!(over <= 1.02, "the map's own 12 bytes a texel and 2 % more at most: {over}");
    }

    /// The pyramid a bake would hold in full: level 0 from the map, each
    /// level the 2×2 box average of the one below.
    fn full_pyramid(map: &TangentMap, b: &Bake) -> Vec<Level> {
        let (k, w) = (b.k(), map.width() as usize);
        let mut l0 = Level {
            width: w as u32,
            height: w as u32,
            mean: vec![],
            m2: vec![],
            clusters: vec![[0.0; 4]; w * w * k],
            cluster_m2: if b.has_covariance() { vec![[0.0; 6]; w * w * k] } else { vec![] },
            mean_colour: vec![],
            colour: if b.has_colour() { vec![[0.0; 3]; w * w * k] } else { vec![] },
        };
        for (i, x) in map.texels().iter().enumerate() {
            let ct = x.t * x.c;
            l0.mean.push([ct.x, ct.y, ct.z, x.c]);
            l0.m2.push(sym3_outer(x.t, x.c));
            let tint = map.colour().map(|c| (c[i] * x.c).to_array());
            if let Some(tint) = tint {
                l0.mean_colour.push(tint);
            }
            if x.c > 0.0 {
                let j = nearest(&b.dirs, x.t);
                l0.clusters[i * k + j] = [ct.x, ct.y, ct.z, x.c];
                if let Some(m) = l0.cluster_m2.get_mut(i * k + j) {
                    *m = sym3_outer(x.t, x.c);
                }
                if let (Some(c), Some(tint)) = (l0.colour.get_mut(i * k + j), tint) {
                    *c = tint;
                }
            }
        }
        let mut levels = vec![l0];
        while let Some(l) = levels.last().filter(|l| l.width > 1) {
            let next = l.downsampled(k);
            levels.push(next);
        }
        levels
    }

    /// Numerically equal (+0 and −0 alike), entry by entry.
    fn same<const N: usize>(a: &[[f32; N]], b: &[[f32; N]]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.iter().zip(y).all(|(p, q)| p == q))
    }

    /// The compact bake (MATH.md §4.5) is the full pyramid bit for bit:
    /// every level [`Bake::dense_level`] derives or stores equals the full
    /// one's, and every trilinear lookup [`Bake::sample`] makes equals the
    /// same lookup of the full pyramid, at LoDs in and between levels 0–2
    /// and above, with and without covariance, with and without yarn colour
    /// (MATH.md §4.6). Its memory is 1/10 of it.
    #[test]
    fn the_compact_bake_is_the_full_pyramid_bit_for_bit() {
        let plain = knit(32);
        let mut rng = crate::rng::SplitMix64::new(3);
        let rgb = (0..32 * 32).map(|_| Vec3::new(rng.next_f64() as f32, rng.next_f64() as f32, 0.25)).collect();
        let coloured = plain.clone().with_colour(rgb).unwrap();
        for (cov, map) in [(true, &plain), (false, &plain), (true, &coloured), (false, &coloured)] {
            let colour = map.colour().is_some();
            let b = Bake::new(map, BakeOptions { k: 6, covariance: cov, ..BakeOptions::default() }).unwrap();
            assert_eq!(b.has_colour(), colour);
            let full = full_pyramid(map, &b);
            for (li, f) in full.iter().enumerate() {
                let d = b.dense_level(li);
                assert!(same(&d.mean, &f.mean) && same(&d.m2, &f.m2), "level {li}");
                assert!(same(&d.clusters, &f.clusters) && same(&d.cluster_m2, &f.cluster_m2), "level {li}");
                if li > 0 {
                    assert!(same(&d.mean_colour, &f.mean_colour), "level {li}'s mean colour");
                }
                assert!(same(&d.colour, &f.colour), "level {li}'s cluster colours");
            }
            let mut rng = crate::rng::SplitMix64::new(7);
            let mut s = Stats::default();
            for _ in 0..400 {
                let (u, v) = (rng.next_f64() as f32 * 3.0 - 1.0, rng.next_f64() as f32);
                let lod = [0.0, 0.3, 1.0, 1.6, 2.0, 2.5, 4.2][(rng.next_u64() % 7) as usize];
                b.sample(u, v, lod, ALL, &mut s);
                let mut want = Stats::default();
                want.reset(b.k(), ALL, cov, colour);
                let l0 = lod.floor() as usize;
                for (li, wl) in [(l0, 1.0 - lod.fract()), (l0 + 1, lod.fract())] {
                    if wl == 0.0 || li >= full.len() {
                        continue;
                    }
                    let l = &full[li];
                    let w = l.width as i64;
                    let (x, y) = (u * w as f32 - 0.5, v * w as f32 - 0.5);
                    let (x0, y0) = (x.floor(), y.floor());
                    for (dy, wy) in [(0, 1.0 - (y - y0)), (1, y - y0)] {
                        for (dx, wx) in [(0, 1.0 - (x - x0)), (1, x - x0)] {
                            let wt = wl * wx * wy;
                            if wt == 0.0 {
                                continue;
                            }
                            let i = (((y0 as i64 + dy) & (w - 1)) * w + ((x0 as i64 + dx) & (w - 1))) as usize;
                            add(&mut want.mean, &l.mean[i], wt);
                            add(&mut want.m2, &l.m2[i], wt);
                            for j in 0..b.k() {
                                add(&mut want.clusters[j], &l.clusters[i * b.k() + j], wt);
                                if cov {
                                    add(&mut want.cluster_m2[j], &l.cluster_m2[i * b.k() + j], wt);
                                }
                            }
                            if let Some(c) = &mut want.colour {
                                add(&mut c.mean, &l.mean_colour[i], wt);
                                for j in 0..b.k() {
                                    add(&mut c.clusters[j], &l.colour[i * b.k() + j], wt);
                                }
                            }
                        }
                    }
                }
                assert!(same(&[s.mean], &[want.mean]) && same(&[s.m2], &[want.m2]), "({u}, {v}) LoD {lod}");
                assert!(same(&s.clusters, &want.clusters) && same(&s.cluster_m2, &want.cluster_m2), "LoD {lod}");
                let (got, want) = (s.colour.clone().unwrap_or_default(), want.colour.clone().unwrap_or_default());
                assert!(same(&[got.mean], &[want.mean]) && same(&got.clusters, &want.clusters), "colour, LoD {lod}");
            }
        }
        let o = BakeOptions::default();
        let full = (16 + 24 + o.k as u64 * 40) * 256 * 256 * 4 / 3;
        assert!(o.memory_estimate(256) * 10 < full + 256 * 256 * 16 * 10, "{} vs {full}", o.memory_estimate(256));
    }
}
