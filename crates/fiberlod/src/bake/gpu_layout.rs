//! How a bake is laid out on the GPU: every statistic of every level in the
//! layers of one `rgba` texture array with full mips (MATH.md §4.4). The
//! renderer uploads this layout, the shaders read it through the functions
//! that [`crate::shader`] emits from [`LayerLayout::WGSL`], and a GPU test
//! holds the two to each other for every K.
//!
//! | layers | what |
//! |---|---|
//! | 0 | `(mean c·t, mean c)`: the baselines' mean tangent |
//! | 1, 2 | `(xx, yy, zz, xy)` and `(xz, yz, 0, 0)` of the mean second moment |
//! | `3 + j` | cluster j's `(mean c·t·1_j, mean c·1_j)` |
//! | `3 + K + j` | with covariance: cluster j's `(xx, yy, zz, xy)` |
//! | `3 + 2K + j/2` | with covariance: `(xz, yz)` of clusters 2p (`.xy`) and 2p + 1 (`.zw`) |
//!
//! So vmf reads 2.5 layers per cluster, not 3.

use super::{Bake, Sym3};
use glam::{Vec2, Vec3};

/// A level-0 texel of the compact layout (MATH.md §4.5) packed into two
/// `u32` (one `rg32uint` texel): `.x` the unit tangent in octahedral
/// coordinates (Cigolle et al. 2014), two 16-bit unorms; `.y` the coverage
/// as a 16-bit unorm in the low half and the cluster id in the high half.
/// The tangent comes back within 1e-4 rad (measured worst 6.3e-5; `f16`
/// statistics round tangents by up to 5e-4) and the coverage within 8e-6
/// ([`unpack_base`], test `packed_texels_round_trip`).
pub fn pack_base(t: Vec3, c: f32, id: u8) -> [u32; 2] {
    let p = Vec2::new(t.x, t.y) / (t.x.abs() + t.y.abs() + t.z.abs());
    let p = if t.z < 0.0 { (Vec2::ONE - Vec2::new(p.y.abs(), p.x.abs())) * sign(p) } else { p };
    let unorm = |v: f32| (v.clamp(0.0, 1.0) * 65535.0).round() as u32;
    let (x, y) = (unorm(0.5 * p.x + 0.5), unorm(0.5 * p.y + 0.5));
    [x | (y << 16), unorm(c) | (u32::from(id) << 16)]
}

/// The CPU twin of the WGSL `unpack_base`: `(t, c, id)` of a [`pack_base`]d texel.
pub fn unpack_base(p: [u32; 2]) -> (Vec3, f32, u32) {
    let unorm = |v: u32| (v & 0xffff) as f32 / 65535.0;
    let f = Vec2::new(unorm(p[0]), unorm(p[0] >> 16)) * 2.0 - Vec2::ONE;
    let mut n = Vec3::new(f.x, f.y, 1.0 - f.x.abs() - f.y.abs());
    let fold = (-n.z).max(0.0);
    n.x += if n.x >= 0.0 { -fold } else { fold };
    n.y += if n.y >= 0.0 { -fold } else { fold };
    (n.normalize(), unorm(p[1]), p[1] >> 16)
}

/// `±1` per component (`+1` at 0), as WGSL's `select(-1, 1, v >= 0)`.
fn sign(v: Vec2) -> Vec2 {
    Vec2::new(if v.x >= 0.0 { 1.0 } else { -1.0 }, if v.y >= 0.0 { 1.0 } else { -1.0 })
}

/// The WGSL twin of [`unpack_base`]: `(t, c)`; the id is `p.y >> 16u`.
pub const BASE_WGSL: &str = "\
fn unpack_base(p: vec2<u32>) -> vec4<f32> {
    let f = unpack2x16unorm(p.x) * 2.0 - 1.0;
    var n = vec3<f32>(f.x, f.y, 1.0 - abs(f.x) - abs(f.y));
    let fold = max(-n.z, 0.0);
    n.x += select(fold, -fold, n.x >= 0.0);
    n.y += select(fold, -fold, n.y >= 0.0);
    return vec4<f32>(normalize(n), unpack2x16unorm(p.y).x);
}
";

/// Layer of `(mean c·t, mean c)`.
pub const LAYER_MEAN: u32 = 0;
/// Layer of the mean second moment's `(xx, yy, zz, xy)`.
pub const LAYER_M2A: u32 = 1;
/// Layer of the mean second moment's `(xz, yz)`.
pub const LAYER_M2B: u32 = 2;
/// The first cluster layer.
pub const LAYER_CLUSTERS: u32 = 3;

/// The layers of a bake with `k` clusters, with or without per-cluster
/// second moments.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LayerLayout {
    /// Clusters per texel.
    pub k: u32,
    /// Whether the per-cluster second moments are stored.
    pub covariance: bool,
}

impl LayerLayout {
    /// The layout of `bake`.
    pub fn of(bake: &Bake) -> LayerLayout {
        LayerLayout { k: bake.k() as u32, covariance: bake.has_covariance() }
    }

    /// Cluster `j`'s `(c·t, c)`.
    pub fn cluster(&self, j: u32) -> u32 {
        LAYER_CLUSTERS + j
    }

    /// Cluster `j`'s `(xx, yy, zz, xy)`.
    pub fn cluster_m2a(&self, j: u32) -> u32 {
        LAYER_CLUSTERS + self.k + j
    }

    /// The layer holding cluster `j`'s `(xz, yz)`, and whether they sit in
    /// its `.zw` half (odd `j`) rather than `.xy`.
    pub fn cluster_m2b(&self, j: u32) -> (u32, bool) {
        (LAYER_CLUSTERS + 2 * self.k + j / 2, j % 2 == 1)
    }

    /// How many layers the texture array has.
    pub fn count(&self) -> u32 {
        if self.covariance {
            LAYER_CLUSTERS + 2 * self.k + self.k.div_ceil(2)
        } else {
            LAYER_CLUSTERS + self.k
        }
    }

    /// The layers' ranges and what each holds, for `fiberlod inspect`:
    /// `(first, last, statistic, the methods that read it)`.
    pub fn describe(&self) -> Vec<(u32, u32, &'static str, &'static str)> {
        let k = self.k;
        let mut out = vec![
            (LAYER_MEAN, LAYER_MEAN, "(mean c·t, mean c)", "naive, toksvig, moments"),
            (LAYER_M2A, LAYER_M2B, "mean second moment (xx yy zz xy | xz yz)", "moments"),
            (self.cluster(0), self.cluster(k - 1), "cluster j's (c·t, c)", "vmf-paper, vmf"),
        ];
        if self.covariance {
            out.push((self.cluster_m2a(0), self.cluster_m2a(k - 1), "cluster j's (xx yy zz xy)", "vmf"));
            let (first, last) = (self.cluster_m2b(0).0, self.cluster_m2b(k - 1).0);
            out.push((first, last, "clusters 2p and 2p + 1's (xz yz | xz yz)", "vmf"));
        }
        out
    }

    /// How many of the layers `method`'s shader reads: what an engine that
    /// draws only that method would upload. naive and toksvig read the
    /// mean, moments also the mean second moment, vmf-paper every
    /// cluster's mean, vmf every cluster's mean and second moment.
    pub fn method_layers(&self, method: crate::filter::Method) -> u32 {
        use crate::filter::Method;
        match method {
            Method::Naive | Method::Toksvig => 1,
            Method::Moments => LAYER_CLUSTERS,
            Method::VmfPaper => self.k,
            Method::Vmf => self.count() - LAYER_CLUSTERS,
        }
    }

    /// The WGSL twins of [`LayerLayout::cluster`], `cluster_m2a` and
    /// `cluster_m2b` (the layer; the half is `j & 1`), as the shader
    /// contract emits them.
    pub const WGSL: &'static str = "\
fn layer_cluster(k: u32, j: u32) -> u32 {
    return LAYER_CLUSTERS + j;
}

fn layer_cluster_m2a(k: u32, j: u32) -> u32 {
    return LAYER_CLUSTERS + k + j;
}

fn layer_cluster_m2b(k: u32, j: u32) -> u32 {
    return LAYER_CLUSTERS + 2u * k + j / 2u;
}
";

    /// Level `level` of `bake` in this layout: every layer, layer-major, as
    /// RGBA32F texels.
    pub fn level_texels(&self, bake: &Bake, level: usize) -> Vec<[f32; 4]> {
        let l = bake.dense_level(level);
        let (n, k) = ((l.width * l.height) as usize, self.k as usize);
        let a = |m: &Sym3| [m[0], m[1], m[2], m[3]];
        let mut out = Vec::with_capacity(n * self.count() as usize);
        out.extend_from_slice(&l.mean);
        out.extend(l.m2.iter().map(a));
        out.extend(l.m2.iter().map(|m| [m[4], m[5], 0.0, 0.0]));
        for j in 0..k {
            out.extend((0..n).map(|i| l.clusters[i * k + j]));
        }
        if self.covariance {
            for j in 0..k {
                out.extend((0..n).map(|i| a(&l.cluster_m2[i * k + j])));
            }
            for pair in 0..k.div_ceil(2) {
                out.extend((0..n).map(|i| {
                    let x = l.cluster_m2[i * k + 2 * pair];
                    let y = if 2 * pair + 1 < k { l.cluster_m2[i * k + 2 * pair + 1] } else { [0.0; 6] };
                    [x[4], x[5], y[4], y[5]]
                }));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Random unit tangents (both hemispheres, the poles and the equator),
    /// coverages and ids come back from [`pack_base`] within the bounds it
    /// states: 16-bit octahedral coordinates are 3e-5 apart, and the map
    /// stretches them by up to about 2 near the fold, so a tangent moves by
    /// up to about 6e-5 (measured 6.3e-5 over 20 000).
    #[test]
    fn packed_texels_round_trip() {
        let mut rng = crate::rng::SplitMix64::new(3);
        let mut worst = 0.0f32;
        let special = [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Z, Vec3::Z, Vec3::new(1.0, 1.0, 0.0).normalize()];
        for i in 0..20_000 {
            let t = special.get(i).copied().unwrap_or_else(|| {
                let (z, a) = (2.0 * rng.next_f64() as f32 - 1.0, std::f32::consts::TAU * rng.next_f64() as f32);
                let r = (1.0 - z * z).max(0.0).sqrt();
                Vec3::new(r * a.cos(), r * a.sin(), z)
            });
            let (c, id) = (rng.next_f64() as f32, (i % 64) as u8);
            let (t2, c2, id2) = unpack_base(pack_base(t, c, id));
            worst = worst.max((t - t2).length());
            assert!((c - c2).abs() <= 8e-6, "{c} → {c2}");
            assert_eq!(id2, u32::from(id));
        }
        assert!(worst <= 1e-4, "worst tangent error {worst} rad");
    }

    /// vmf reads 2.5 layers per cluster and nothing else.
    #[test]
    fn method_layers_are_what_each_shader_reads() {
        use crate::filter::Method;
        let l = LayerLayout { k: 16, covariance: true };
        let got: Vec<u32> = Method::ALL.iter().map(|&m| l.method_layers(m)).collect();
        assert_eq!(got, [1, 1, 3, 16, 40]);
        assert_eq!(l.count(), 43);
        assert_eq!(LayerLayout { k: 5, covariance: true }.method_layers(Method::Vmf), 13);
    }

    /// Every statistic has exactly one layer (and half), and they fill
    /// `0..count()` with no gap.
    #[test]
    fn layers_are_a_partition() {
        for k in 1..=crate::bake::K_MAX as u32 {
            for covariance in [false, true] {
                let l = LayerLayout { k, covariance };
                let mut used = vec![0u32; l.count() as usize];
                for layer in [LAYER_MEAN, LAYER_M2A, LAYER_M2B] {
                    used[layer as usize] += 2;
                }
                for j in 0..k {
                    used[l.cluster(j) as usize] += 2;
                    if covariance {
                        used[l.cluster_m2a(j) as usize] += 2;
                        used[l.cluster_m2b(j).0 as usize] += 1;
                    }
                }
                let odd_tail = covariance && k % 2 == 1;
                for (i, u) in used.iter().enumerate() {
                    let last = i + 1 == used.len();
                    assert_eq!(*u, if odd_tail && last { 1 } else { 2 }, "k {k} cov {covariance} layer {i}");
                }
            }
        }
    }
}
