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
//! | `L − 1 − K` | with yarn colour: `(mean c·rgb, 0)`, the baselines' tint |
//! | `L − K + j` | with yarn colour: cluster j's `(mean c·rgb·1_j, 0)` |
//!
//! So vmf reads 2.5 layers per cluster, not 3 (3.5 with colour). The colour
//! layers are the last `1 + K` of the `L` ([`LayerLayout::count`]), so a
//! shader finds them from the array's layer count alone
//! (`textureNumLayers`), whatever the covariance; an uncoloured bake has
//! none, and its layers are those it always had. Their `.a` is unused:
//! packing the mean colour into a free half (`LAYER_M2B`'s `.zw`) would
//! save one layer of `2 + 2.5K`, and packing clusters three to two layers
//! would make every cluster read straddle layers.

use super::{Bake, Sym3};
use glam::{Vec2, Vec3};

/// A level-0 texel of the compact layout (MATH.md §4.5) packed into two
/// `u32` (one `rg32uint` texel; with yarn colour, the `.xy` of an
/// `rgba32uint` one, [`pack_colour`]): `.x` the unit tangent in octahedral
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

/// A level-0 texel's linear yarn colour packed into two `u32`, the `.zw`
/// of the compact layout's `rgba32uint` level 0 for a coloured bake
/// (MATH.md §4.5): `(r, g)` and `(b, 0)` as `f16` pairs (WGSL's
/// `pack2x16float`, round to nearest). A colour in `[0, 1]` comes back
/// within 2⁻¹¹ = 4.9e-4 of itself, relatively, above f16's subnormals
/// (6.1e-5; below them within 6e-8 absolutely): the `f16` statistics'
/// rounding (measured worst 4.9e-4, test `packed_colours_round_trip`).
/// `f16` rather than 8-bit sRGB (half the bytes): sRGB's steps are 5e-3
/// relative at the top of the range and its decode is the driver's.
pub fn pack_colour(rgb: [f32; 3]) -> [u32; 2] {
    let h = |v: f32| u32::from(half::f16::from_f32(v).to_bits());
    [h(rgb[0]) | (h(rgb[1]) << 16), h(rgb[2])]
}

/// The CPU twin of the WGSL `unpack_colour`: the linear colour of a
/// [`pack_colour`]ed texel.
pub fn unpack_colour(p: [u32; 2]) -> [f32; 3] {
    let f = |v: u32| half::f16::from_bits((v & 0xffff) as u16).to_f32();
    [f(p[0]), f(p[0] >> 16), f(p[1])]
}

/// `±1` per component (`+1` at 0), as WGSL's `select(-1, 1, v >= 0)`.
fn sign(v: Vec2) -> Vec2 {
    Vec2::new(if v.x >= 0.0 { 1.0 } else { -1.0 }, if v.y >= 0.0 { 1.0 } else { -1.0 })
}

/// The WGSL twins of [`unpack_base`] (`(t, c)`; the id is `p.y >> 16u`)
/// and [`unpack_colour`].
pub const BASE_WGSL: &str = "\
fn unpack_base(p: vec2<u32>) -> vec4<f32> {
    let f = unpack2x16unorm(p.x) * 2.0 - 1.0;
    var n = vec3<f32>(f.x, f.y, 1.0 - abs(f.x) - abs(f.y));
    let fold = max(-n.z, 0.0);
    n.x += select(fold, -fold, n.x >= 0.0);
    n.y += select(fold, -fold, n.y >= 0.0);
    return vec4<f32>(normalize(n), unpack2x16unorm(p.y).x);
}

fn unpack_colour(p: vec2<u32>) -> vec3<f32> {
    return vec3<f32>(unpack2x16float(p.x), unpack2x16float(p.y).x);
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
/// second moments, with or without yarn colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LayerLayout {
    /// Clusters per texel.
    pub k: u32,
    /// Whether the per-cluster second moments are stored.
    pub covariance: bool,
    /// Whether the colour layers are stored (MATH.md §4.6).
    pub colour: bool,
}

impl LayerLayout {
    /// The layout of `bake`.
    pub fn of(bake: &Bake) -> LayerLayout {
        LayerLayout { k: bake.k() as u32, covariance: bake.has_covariance(), colour: bake.has_colour() }
    }

    /// The layers before the colour ones: every tangent statistic.
    fn tangent_layers(&self) -> u32 {
        if self.covariance {
            LAYER_CLUSTERS + 2 * self.k + self.k.div_ceil(2)
        } else {
            LAYER_CLUSTERS + self.k
        }
    }

    /// With colour: the layer of `(mean c·rgb, 0)`, `count() − 1 − k`.
    pub fn colour_mean(&self) -> u32 {
        self.tangent_layers()
    }

    /// With colour: cluster `j`'s `(mean c·rgb·1_j, 0)`, `count() − k + j`.
    pub fn colour_cluster(&self, j: u32) -> u32 {
        self.tangent_layers() + 1 + j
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
        self.tangent_layers() + if self.colour { 1 + self.k } else { 0 }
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
        if self.colour {
            let m = self.colour_mean();
            out.push((m, m, "(mean c·rgb, 0): the yarn colour", "naive, toksvig, moments, separate"));
            let (first, last) = (self.colour_cluster(0), self.colour_cluster(k - 1));
            out.push((first, last, "cluster j's (c·rgb, 0)", "vmf-paper, vmf"));
        }
        out
    }

    /// How many of the layers `method`'s shader reads: what an engine that
    /// draws only that method would upload. naive and toksvig read the
    /// mean, moments also the mean second moment, vmf-paper every
    /// cluster's mean, vmf every cluster's mean and second moment; with
    /// colour, the baselines also the mean colour and the cluster methods
    /// every cluster's colour (`separate`, vmf with the mean colour, reads
    /// vmf's layers and the mean colour's).
    pub fn method_layers(&self, method: crate::filter::Method) -> u32 {
        use crate::filter::Method;
        let (mean, clusters) = if self.colour { (1, self.k) } else { (0, 0) };
        match method {
            Method::Naive | Method::Toksvig => 1 + mean,
            Method::Moments => LAYER_CLUSTERS + mean,
            Method::VmfPaper => self.k + clusters,
            Method::Vmf => self.tangent_layers() - LAYER_CLUSTERS + clusters,
        }
    }

    /// The WGSL twins of [`LayerLayout::cluster`], `cluster_m2a`,
    /// `cluster_m2b` (the layer; the half is `j & 1`), `colour_mean` and
    /// `colour_cluster` (from the array's layer count, `layers`), as the
    /// shader contract emits them.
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

fn layer_colour_mean(layers: u32, k: u32) -> u32 {
    return layers - 1u - k;
}

fn layer_colour_cluster(layers: u32, k: u32, j: u32) -> u32 {
    return layers - k + j;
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
        if self.colour {
            let c = |v: &[f32; 3]| [v[0], v[1], v[2], 0.0];
            out.extend(l.mean_colour.iter().map(c));
            for j in 0..k {
                out.extend((0..n).map(|i| c(&l.colour[i * k + j])));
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
        let l = LayerLayout { k: 16, covariance: true, colour: false };
        let got: Vec<u32> = Method::ALL.iter().map(|&m| l.method_layers(m)).collect();
        assert_eq!(got, [1, 1, 3, 16, 40]);
        assert_eq!(l.count(), 43);
        assert_eq!(LayerLayout { k: 5, covariance: true, colour: false }.method_layers(Method::Vmf), 13);
        // With colour: one more layer for the baselines, one per cluster for
        // the cluster methods; 17 more in all.
        let c = LayerLayout { colour: true, ..l };
        let got: Vec<u32> = Method::ALL.iter().map(|&m| c.method_layers(m)).collect();
        assert_eq!(got, [2, 2, 4, 32, 56]);
        assert_eq!(c.count(), 60);
        assert_eq!((c.colour_mean(), c.colour_cluster(15)), (43, 59));
    }

    /// Every colour in `[0, 1]` comes back from [`pack_colour`] within
    /// f16's rounding, 2⁻¹¹ relative (or 6e-8 absolute below f16's
    /// normals); the measured worst is printed.
    #[test]
    fn packed_colours_round_trip() {
        let mut rng = crate::rng::SplitMix64::new(5);
        let mut worst = 0.0f32;
        for i in 0..20_000 {
            let mut v = || match i % 4 {
                0 => rng.next_f64() as f32,
                _ => (rng.next_f64() as f32).powf(2.2 + 4.0 * (i % 3) as f32),
            };
            let rgb = [v(), v(), v()];
            let back = unpack_colour(pack_colour(rgb));
            for (a, b) in rgb.iter().zip(back) {
                let e = (a - b).abs();
                if *a >= 6.1e-5 {
                    worst = worst.max(e / a);
                    assert!(e <= a * 4.89e-4, "{a} → {b}");
                } else {
                    assert!(e <= 6e-8, "{a} → {b}");
                }
            }
        }
        eprintln!("pack_colour: worst relative error {worst:.2e}");
        assert!(worst > 1e-4, "the measurement saw f16's rounding ({worst})");
    }

    /// Every statistic has exactly one layer (and half), and they fill
    /// `0..count()` with no gap.
    #[test]
    fn layers_are_a_partition() {
        for k in 1..=crate::bake::K_MAX as u32 {
            for (covariance, colour) in [(false, false), (true, false), (false, true), (true, true)] {
                let l = LayerLayout { k, covariance, colour };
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
                    if colour {
                        used[l.colour_cluster(j) as usize] += 2;
                        assert_eq!(l.colour_cluster(j), l.count() - k + j, "the WGSL's rule");
                    }
                }
                if colour {
                    used[l.colour_mean() as usize] += 2;
                    assert_eq!(l.colour_mean(), l.count() - 1 - k, "the WGSL's rule");
                }
                // The pair layer of an odd K's last cluster is half full.
                let odd_tail = covariance && k % 2 == 1;
                let half = odd_tail.then(|| l.cluster_m2b(k - 1).0 as usize);
                for (i, u) in used.iter().enumerate() {
                    assert_eq!(*u, if Some(i) == half { 1 } else { 2 }, "k {k} cov {covariance} layer {i}");
                }
            }
        }
    }
}
