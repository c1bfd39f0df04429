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
