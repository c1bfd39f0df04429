//! The versioned binary bake file (`.flbake`). All values little-endian.
//!
//! ```text
//! offset  size        field
//! 0       8           magic "FLODBAKE"
//! 8       4   u32     version (= 1)
//! 12      4   u32     K, number of clusters (1..=64)
//! 16      4   u32     cluster mode: 0 = fixed (Fibonacci), 1 = adaptive (k-means)
//! 20      4   u32     flags: bit 0 = per-cluster second moments present
//! 24      8   u64     k-means seed
//! 32      4   u32     level-0 width  (power of two)
//! 36      4   u32     level-0 height (= width)
//! 40      4   u32     number of levels (= log2(width) + 1)
//! 44      12K f32     cluster directions, K × (x, y, z)
//! ...                 per level, finest first, each array row-major:
//!                       mean        w·h × 4   (mean c·t, mean c)
//!                       m2          w·h × 6   mean c·t·tᵀ as xx yy zz xy xz yz
//!                       clusters    w·h·K × 4 per cluster (mean c·t·1_j, mean c·1_j)
//!                       cluster_m2  w·h·K × 6 only if flag bit 0
//! end−8   8   u64     FNV-1a 64 of every byte before it
//! ```

use super::{Bake, BakeOptions, ClusterMode, Level, K_MAX};
use crate::{Error, Result};
use glam::Vec3;
use std::path::Path;

/// The file's first eight bytes.
pub const MAGIC: &[u8; 8] = b"FLODBAKE";
/// The format version this build writes (and the only one it reads).
pub const VERSION: u32 = 1;
const HEADER: usize = 44;

fn put_f32s<const N: usize>(out: &mut Vec<u8>, xs: &[[f32; N]]) {
    for x in xs {
        for v in x {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
}

/// Serialises a bake into the file format above.
pub fn to_bytes(b: &Bake) -> Vec<u8> {
    let k = b.k();
    let mut out = Vec::new();
    out.extend_from_slice(MAGIC);
    for v in [
        VERSION,
        k as u32,
        match b.options.mode {
            ClusterMode::Fixed => 0,
            ClusterMode::Adaptive => 1,
        },
        b.options.covariance as u32,
    ] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&b.options.seed.to_le_bytes());
    for v in [b.levels[0].width, b.levels[0].height, b.levels.len() as u32] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    let dirs: Vec<[f32; 3]> = b.dirs.iter().map(|d| d.to_array()).collect();
    put_f32s(&mut out, &dirs);
    for l in &b.levels {
        put_f32s(&mut out, &l.mean);
        put_f32s(&mut out, &l.m2);
        put_f32s(&mut out, &l.clusters);
        put_f32s(&mut out, &l.cluster_m2);
    }
    let sum = crate::hash::fnv1a64(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// Writes `b` to `path` in the format above, whole or not at all.
pub fn save(b: &Bake, path: &Path) -> Result<()> {
    std::fs::write(path, to_bytes(b)).map_err(|e| Error::io(path, e))
}

/// Reads and validates a bake file; every error names the file and what is wrong.
pub fn load(path: &Path) -> Result<Bake> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    from_bytes(&bytes, path)
}

/// The size in bytes of a version-1 file with these dimensions.
fn expected_len(k: usize, cov: bool, width: usize, levels: usize) -> usize {
    let per_texel = 4 + 6 + k * 4 + if cov { k * 6 } else { 0 };
    let texels: usize = (0..levels).map(|i| (width >> i).max(1).pow(2)).sum();
    HEADER + 12 * k + 4 * per_texel * texels + 8
}

/// Parses and validates a bake file; `path` only names it in errors.
pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Bake> {
    let bad = |msg: String| Error::format(path, msg);
    if !bytes.starts_with(MAGIC) && !MAGIC.starts_with(bytes) {
        return Err(bad("not a fiberlod bake file (bad magic; expected \"FLODBAKE\")".into()));
    }
    if bytes.len() < 12 {
        return Err(bad(format!("truncated: the magic and version need 12 bytes, file has {}", bytes.len())));
    }
    let u32_at = |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let version = u32_at(8);
    if version != VERSION {
        return Err(bad(format!(
            "bake file version {version} is not supported (this build reads version {VERSION}); re-bake the map"
        )));
    }
    if bytes.len() < HEADER {
        return Err(bad(format!("truncated: header needs {HEADER} bytes, file has {}", bytes.len())));
    }
    let k = u32_at(12) as usize;
    if k == 0 || k > K_MAX {
        return Err(bad(format!("K = {k} is out of range 1..={K_MAX}")));
    }
    let mode = match u32_at(16) {
        0 => ClusterMode::Fixed,
        1 => ClusterMode::Adaptive,
        m => return Err(bad(format!("unknown cluster mode {m}"))),
    };
    let flags = u32_at(20);
    if flags > 1 {
        return Err(bad(format!("unknown flags {flags:#x}")));
    }
    let cov = flags & 1 == 1;
    let seed = u64::from_le_bytes(bytes[24..32].try_into().expect("8 bytes"));
    let (width, height, levels) = (u32_at(32) as usize, u32_at(36) as usize, u32_at(40) as usize);
    if width == 0 || width != height || !width.is_power_of_two() || width > 1 << 15 {
        return Err(bad(format!("level-0 size {width}×{height} is not a square power of two up to 32768")));
    }
    if levels != width.trailing_zeros() as usize + 1 {
        return Err(bad(format!(
            "{levels} levels do not match a {width}×{width} pyramid ({} expected)",
            width.trailing_zeros() + 1
        )));
    }
    let want = expected_len(k, cov, width, levels);
    if bytes.len() != want {
        let what = if bytes.len() < want { "truncated" } else { "trailing bytes" };
        return Err(bad(format!(
            "{what}: expected {want} bytes for K={k}, {width}², {levels} levels, found {}",
            bytes.len()
        )));
    }
    let stored = u64::from_le_bytes(bytes[want - 8..].try_into().expect("8 bytes"));
    if stored != crate::hash::fnv1a64(&bytes[..want - 8]) {
        return Err(bad("checksum mismatch: the file is corrupted".into()));
    }
    let mut pos = HEADER;
    let mut take = |n: usize| -> Vec<f32> {
        let v = bytes[pos..pos + 4 * n].chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        pos += 4 * n;
        v
    };
    fn group<const N: usize>(v: Vec<f32>) -> Vec<[f32; N]> {
        v.chunks_exact(N).map(|c| c.try_into().expect("chunk of N")).collect()
    }
    let dirs: Vec<Vec3> = group::<3>(take(3 * k)).into_iter().map(Vec3::from).collect();
    for (j, d) in dirs.iter().enumerate() {
        if !d.is_finite() || (d.length() - 1.0).abs() > 1e-3 {
            return Err(bad(format!("cluster direction {j} is not a unit vector: {d}")));
        }
    }
    let mut out = Vec::with_capacity(levels);
    for i in 0..levels {
        let w = (width >> i).max(1);
        let n = w * w;
        let level = Level {
            width: w as u32,
            height: w as u32,
            mean: group(take(4 * n)),
            m2: group(take(6 * n)),
            clusters: group(take(4 * n * k)),
            cluster_m2: if cov { group(take(6 * n * k)) } else { Vec::new() },
        };
        if let Some(t) = level.mean.iter().position(|m| m.iter().any(|v| !v.is_finite())) {
            return Err(bad(format!("level {i}, texel ({}, {}): non-finite statistics", t % w, t / w)));
        }
        out.push(level);
    }
    Ok(Bake { options: BakeOptions { k, mode, covariance: cov, seed }, dirs, levels: out })
}
