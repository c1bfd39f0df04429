//! The versioned binary bake file (`.flbake`). All values little-endian.
//!
//! ```text
//! offset  size        field
//! 0       8           magic "FLODBAKE"
//! 8       4   u32     version (= 2)
//! 12      4   u32     K, number of clusters (1..=64)
//! 16      4   u32     cluster mode: 0 = fixed (Fibonacci), 1 = adaptive (k-means)
//! 20      4   u32     flags: bit 0 = per-cluster second moments present,
//!                            bit 1 = yarn colour present (MATH.md §4.6)
//! 24      8   u64     k-means seed
//! 32      4   u32     level-0 width  (power of two)
//! 36      4   u32     level-0 height (= width)
//! 40      4   u32     number of levels (= log2(width) + 1)
//! 44      12K f32     cluster directions, K × (x, y, z)
//! ...                 level 0, row-major:
//!                       base        w·h × 4 f32  (t, c): unit tangent, coverage
//!                       ids         w·h × u8     cluster of each texel, zero-padded to a multiple of 4
//!                       colour      w·h × 3 f32  linear RGB in [0, 1], only if flag bit 1
//!                     level 1 (if the map is wider than 1):
//!                       mean        w·h × 4 f32  (mean c·t, mean c)
//!                       mean_colour w·h × 3 f32  mean c·rgb, only if flag bit 1
//!                     per level from 2 (`bake::DENSE_FROM`), finest first:
//!                       mean        w·h × 4   (mean c·t, mean c)
//!                       m2          w·h × 6   mean c·t·tᵀ as xx yy zz xy xz yz
//!                       clusters    w·h·K × 4 per cluster (mean c·t·1_j, mean c·1_j)
//!                       cluster_m2  w·h·K × 6 only if flag bit 0
//!                       mean_colour w·h × 3   mean c·rgb, only if flag bit 1
//!                       colour      w·h·K × 3 per cluster mean c·rgb·1_j, only if flag bit 1
//! end−8   8   u64     FNV-1a 64 of every byte before it
//! ```
//!
//! Version 1 stored every statistic of every level, 16 times the bytes of
//! version 2's; its files are refused with a message that says to re-bake.
//! A version-2 file without flag bit 1 (every file before colour) reads
//! as an uncoloured bake.

use super::{Bake, BakeOptions, ClusterMode, Level, Sym3, DENSE_FROM, K_MAX};
use crate::{Error, Result};
use glam::Vec3;
use std::io::Write;
use std::path::Path;

/// The file's first eight bytes.
pub const MAGIC: &[u8; 8] = b"FLODBAKE";
/// The format version this build writes (and the only one it reads).
pub const VERSION: u32 = 2;
const HEADER: usize = 44;

/// A writer that hashes what passes through it (FNV-1a 64).
struct Hashing<'a> {
    inner: &'a mut dyn std::io::Write,
    hash: u64,
}

impl std::io::Write for Hashing<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hash = crate::hash::fnv1a64_extend(self.hash, &buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

fn put_f32s<const N: usize>(out: &mut dyn std::io::Write, xs: &[[f32; N]]) -> std::io::Result<()> {
    let mut buf = Vec::with_capacity(4 * N * xs.len().min(1 << 14));
    for chunk in xs.chunks(1 << 14) {
        buf.clear();
        buf.extend(chunk.iter().flatten().flat_map(|v| v.to_le_bytes()));
        out.write_all(&buf)?;
    }
    Ok(())
}

/// Writes `b` in the format above to `w`, hashing as it goes.
pub fn write_to(b: &Bake, w: &mut dyn std::io::Write) -> std::io::Result<()> {
    let mut out = Hashing { inner: w, hash: crate::hash::FNV_OFFSET };
    out.write_all(MAGIC)?;
    let mode = match b.options.mode {
        ClusterMode::Fixed => 0u32,
        ClusterMode::Adaptive => 1,
    };
    let flags = b.options.covariance as u32 | (b.has_colour() as u32) << 1;
    for v in [VERSION, b.k() as u32, mode, flags] {
        out.write_all(&v.to_le_bytes())?;
    }
    out.write_all(&b.options.seed.to_le_bytes())?;
    for v in [b.levels[0].width, b.levels[0].height, b.levels.len() as u32] {
        out.write_all(&v.to_le_bytes())?;
    }
    let dirs: Vec<[f32; 3]> = b.dirs.iter().map(|d| d.to_array()).collect();
    put_f32s(&mut out, &dirs)?;
    put_f32s(&mut out, &b.base)?;
    out.write_all(&b.ids)?;
    out.write_all(&[0u8; 3][..b.ids.len().next_multiple_of(4) - b.ids.len()])?;
    put_f32s(&mut out, &b.base_colour)?;
    for l in &b.levels {
        put_f32s(&mut out, &l.mean)?;
        put_f32s(&mut out, &l.m2)?;
        put_f32s(&mut out, &l.clusters)?;
        put_f32s(&mut out, &l.cluster_m2)?;
        put_f32s(&mut out, &l.mean_colour)?;
        put_f32s(&mut out, &l.colour)?;
    }
    let sum = out.hash;
    out.inner.write_all(&sum.to_le_bytes())
}

/// Serialises a bake into the file format above.
pub fn to_bytes(b: &Bake) -> Vec<u8> {
    let mut out = Vec::new();
    write_to(b, &mut out).expect("writing to memory cannot fail");
    out
}

/// Writes `b` to `path` in the format above, whole or not at all, streamed
/// (a 4096² bake is 1.3 GB). The path must end in `.flbake` (or be a
/// device or pipe that exists, `/dev/null`): a bake written to `x.png`
/// would be taken for an image.
pub fn save(b: &Bake, path: &Path) -> Result<()> {
    let special = std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir());
    let flbake = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("flbake"));
    if !special && !flbake {
        return Err(Error::format(path, "a bake is written as .flbake; name it *.flbake"));
    }
    crate::fs::write_atomic_with(path, |w| write_to(b, w))
}

/// Reads and validates a bake file; every error names the file and what is
/// wrong. Only a regular file is read, and no more of it than its header
/// says the file holds (so a device or an endless stream is refused, not
/// read until memory runs out).
pub fn load(path: &Path) -> Result<Bake> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    crate::fs::check_regular(path, &meta)?;
    let mut header = [0u8; HEADER];
    let n = {
        use std::io::Read;
        let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let mut n = 0;
        while n < HEADER {
            match f.read(&mut header[n..]).map_err(|e| Error::io(path, e))? {
                0 => break,
                r => n += r,
            }
        }
        n
    };
    // The header's own checks (magic, version, sizes) run on what was read;
    // a valid header bounds the read.
    let h = parse_header(&header[..n], path)?;
    let want = expected_len(&h);
    if meta.len() != want as u64 {
        return Err(Error::format(path, length_mismatch(&h, want, meta.len())));
    }
    let bytes = crate::fs::read_regular(path, want as u64)?;
    from_bytes(&bytes, path)
}

/// The size in bytes of a version-2 file with this header.
fn expected_len(h: &Header) -> usize {
    let (k, width, levels) = (h.k, h.width, h.levels);
    let colour = if h.colour { 3 + 3 * k } else { 0 };
    let per_texel = 4 + 6 + k * 4 + if h.cov { k * 6 } else { 0 } + colour;
    let n0 = width * width;
    let level1 = if levels > 1 { (16 + if h.colour { 12 } else { 0 }) * n0 / 4 } else { 0 };
    let dense: usize = (DENSE_FROM..levels).map(|i| (width >> i).max(1).pow(2)).sum();
    let base = 16 * n0 + n0.next_multiple_of(4) + if h.colour { 12 * n0 } else { 0 };
    HEADER + 12 * k + base + level1 + 4 * per_texel * dense + 8
}

/// The header's fields.
struct Header {
    k: usize,
    mode: ClusterMode,
    cov: bool,
    colour: bool,
    seed: u64,
    width: usize,
    levels: usize,
}

/// Parses and checks the header at the start of `bytes` (all of the file,
/// or its first [`HEADER`] bytes).
fn parse_header(bytes: &[u8], path: &Path) -> Result<Header> {
    let bad = |msg: String| Error::format(path, msg);
    if !bytes.starts_with(MAGIC) && !MAGIC.starts_with(bytes) {
        return Err(bad("not a fiberlod bake file (bad magic; expected \"FLODBAKE\")".into()));
    }
    if bytes.len() < 12 {
        return Err(bad(format!("truncated: the magic and version need 12 bytes, file has {}", bytes.len())));
    }
    let u32_at = |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let version = u32_at(8);
    if version == 1 {
        return Err(bad(format!(
            "bake file version 1 stores every MIP level in full (16 times the bytes); this build reads version \
{VERSION}: re-bake the map with `fiberlod bake`"
        )));
    }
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
    if flags > 3 {
        return Err(bad(format!("unknown flags {flags:#x}")));
    }
    let (cov, colour) = (flags & 1 == 1, flags & 2 == 2);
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
    Ok(Header { k, mode, cov, colour, seed, width, levels })
}

/// The error of a file of `found` bytes whose header says `want`.
fn length_mismatch(h: &Header, want: usize, found: u64) -> String {
    let what = if found < want as u64 { "truncated" } else { "trailing bytes" };
    format!("{what}: expected {want} bytes for K={}, {}², {} levels, found {found}", h.k, h.width, h.levels)
}

/// Parses and validates a bake file; `path` only names it in errors.
pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Bake> {
    let bad = |msg: String| Error::format(path, msg);
    let h = parse_header(bytes, path)?;
    let want = expected_len(&h);
    if bytes.len() != want {
        return Err(bad(length_mismatch(&h, want, bytes.len() as u64)));
    }
    let Header { k, mode, cov, colour, seed, width, levels } = h;
    let stored = u64::from_le_bytes(bytes[want - 8..].try_into().expect("8 bytes"));
    if stored != crate::hash::fnv1a64(&bytes[..want - 8]) {
        return Err(bad("checksum mismatch: the file is corrupted".into()));
    }
    let mut r = Reader { bytes, pos: HEADER };
    let dirs: Vec<Vec3> = r.arrays::<3>(k).into_iter().map(Vec3::from).collect();
    for (j, d) in dirs.iter().enumerate() {
        if !d.is_finite() || (d.length() - 1.0).abs() > 1e-3 {
            return Err(bad(format!("cluster direction {j} is not a unit vector: {d}")));
        }
    }
    let n0 = width * width;
    let base = r.arrays::<4>(n0);
    let ids = r.raw(n0).to_vec();
    r.raw(n0.next_multiple_of(4) - n0);
    for (t, (b, &id)) in base.iter().zip(&ids).enumerate() {
        let at = || format!("level 0, texel ({}, {})", t % width, t / width);
        if let Some(e) = check_base(b) {
            return Err(bad(format!("{}: {e}", at())));
        }
        if id as usize >= k {
            return Err(bad(format!("{}: cluster id {id} is out of range 0..{k}", at())));
        }
    }
    let base_colour = if colour { r.arrays::<3>(n0) } else { vec![] };
    if let Some(t) = base_colour.iter().position(|c| !c.iter().all(|v| (0.0..=1.0).contains(v))) {
        return Err(bad(format!(
            "level 0, texel ({}, {}): colour {:?} is not a linear colour in [0, 1]",
            t % width,
            t / width,
            base_colour[t]
        )));
    }
    let mut out = Vec::with_capacity(levels);
    out.push(Level::empty(width));
    for i in 1..levels {
        let w = (width >> i).max(1);
        let n = w * w;
        let dense = i >= DENSE_FROM;
        let level = Level {
            width: w as u32,
            height: w as u32,
            mean: r.arrays(n),
            m2: if dense { r.arrays(n) } else { vec![] },
            clusters: if dense { r.arrays(n * k) } else { vec![] },
            cluster_m2: if dense && cov { r.arrays(n * k) } else { vec![] },
            mean_colour: if colour { r.arrays(n) } else { vec![] },
            colour: if dense && colour { r.arrays(n * k) } else { vec![] },
        };
        let tints = level.mean_colour.iter().chain(&level.colour);
        if let Some(t) = tints.clone().position(|c| !c.iter().all(|v| v.is_finite() && *v >= -1e-6 && *v <= 1.0 + 1e-5))
        {
            let (per, what) = if t < n { (1, "mean colour") } else { (k, "cluster colour") };
            let t = if t < n { t } else { t - n };
            return Err(bad(format!(
                "level {i}, texel ({}, {}): {what} is not a weighted colour in [0, 1]",
                t / per % w,
                t / per / w
            )));
        }
        if dense {
            check_level(&level, i, k).map_err(bad)?;
        } else if let Some((t, e)) =
            level.mean.iter().enumerate().find_map(|(t, m)| check_stats(m, None).map(|e| (t, e)))
        {
            return Err(bad(format!("level {i}, texel ({}, {}): mean: {e}", t % w, t / w)));
        }
        out.push(level);
    }
    Ok(Bake { options: BakeOptions { k, mode, covariance: cov, seed }, dirs, base, ids, base_colour, levels: out })
}

/// The file's bytes read in order, after the header (whose length checks
/// have bounded every read).
struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    /// The next `n` bytes.
    fn raw(&mut self, n: usize) -> &'a [u8] {
        let out = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        out
    }

    /// The next `n` arrays of `N` little-endian `f32`.
    fn arrays<const N: usize>(&mut self, n: usize) -> Vec<[f32; N]> {
        let f32s = self.raw(4 * N * n).chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]));
        f32s.collect::<Vec<f32>>().chunks_exact(N).map(|c| c.try_into().expect("chunk of N")).collect()
    }
}

/// One level-0 texel `(t, c)`: finite, `c ∈ [0, 1]` and, where `c > 0`, a
/// unit `t` (to 1e-3, the maps' own tolerance). Returns what is wrong.
fn check_base(b: &[f32; 4]) -> Option<String> {
    if b.iter().any(|v| !v.is_finite()) {
        return Some("tangent: non-finite value".into());
    }
    if !(0.0..=1.0).contains(&b[3]) {
        return Some(format!("tangent: weight {} is outside [0, 1]", b[3]));
    }
    let len = Vec3::new(b[0], b[1], b[2]).length();
    if b[3] > 0.0 && (len - 1.0).abs() > 1e-3 {
        return Some(format!("tangent: length {len} is not 1"));
    }
    None
}

/// Slack for the MIP chain's f32 averages in [`check_level`]'s bounds.
const SLACK: f32 = 1e-4;

/// One texel's `(c·t, c)` with its second moment: finite, `c ∈ [0, 1]`,
/// `|c·t| ≤ c`, the moment's diagonal in `[0, c]`, its trace `c` (the
/// tangents are unit) and each off-diagonal term within `c` — all up to
/// [`SLACK`]. Returns what is wrong.
fn check_stats(m: &[f32; 4], m2: Option<&Sym3>) -> Option<String> {
    let c = m[3];
    if m.iter().chain(m2.into_iter().flatten()).any(|v| !v.is_finite()) {
        return Some("non-finite value".into());
    }
    if !(-SLACK..=1.0 + SLACK).contains(&c) {
        return Some(format!("weight {c} is outside [0, 1]"));
    }
    let len = Vec3::new(m[0], m[1], m[2]).length();
    if len > c * (1.0 + SLACK) + SLACK {
        return Some(format!("|c·t| = {len} exceeds the weight {c}"));
    }
    if let Some(s) = m2 {
        let tol = c * SLACK + SLACK;
        if s[..3].iter().any(|&d| d < -tol || d > c + tol) {
            return Some(format!("second-moment diagonal ({}, {}, {}) is outside [0, {c}]", s[0], s[1], s[2]));
        }
        let trace = s[0] + s[1] + s[2];
        if (trace - c).abs() > tol {
            return Some(format!("second-moment trace {trace} differs from the weight {c}"));
        }
        if s[3..].iter().any(|o| o.abs() > c + tol) {
            return Some(format!("second-moment off-diagonal ({}, {}, {}) exceeds the weight {c}", s[3], s[4], s[5]));
        }
    }
    None
}

/// Every statistic of one level, checked by [`check_stats`], and the
/// clusters' weights summing to the mean's. The message names the level,
/// the texel and the array.
fn check_level(l: &Level, li: usize, k: usize) -> std::result::Result<(), String> {
    let w = l.width as usize;
    let at = |t: usize| format!("level {li}, texel ({}, {})", t % w, t / w);
    for (t, (m, m2)) in l.mean.iter().zip(&l.m2).enumerate() {
        if let Some(e) = check_stats(m, Some(m2)) {
            return Err(format!("{}: mean: {e}", at(t)));
        }
        let cl = &l.clusters[t * k..(t + 1) * k];
        for (j, c) in cl.iter().enumerate() {
            let cm = l.cluster_m2.get(t * k + j);
            if let Some(e) = check_stats(c, cm) {
                return Err(format!("{}: cluster {j}: {e}", at(t)));
            }
        }
        let sum: f32 = cl.iter().map(|c| c[3]).sum();
        if (sum - m[3]).abs() > m[3] * SLACK + SLACK {
            return Err(format!("{}: the clusters' weights sum to {sum}, the mean's is {}", at(t), m[3]));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::{generate, Pattern, PatternParams};

    fn small_bake() -> Bake {
        let p = PatternParams { resolution: 16, repeats: 2, ..PatternParams::default_for(Pattern::Knit) };
        Bake::new(&generate(Pattern::Knit, &p).unwrap(), BakeOptions { k: 4, ..BakeOptions::default() }).unwrap()
    }

    /// [`small_bake`]'s map with a yarn colour per texel.
    fn small_coloured_bake() -> Bake {
        let p = PatternParams { resolution: 16, repeats: 2, ..PatternParams::default_for(Pattern::Knit) };
        let map = generate(Pattern::Knit, &p).unwrap();
        let rgb = (0..256).map(|i| glam::Vec3::new((i % 7) as f32 / 6.0, 0.5, (i % 3) as f32 / 2.0)).collect();
        let map = map.with_colour(rgb).unwrap();
        Bake::new(&map, BakeOptions { k: 4, ..BakeOptions::default() }).unwrap()
    }

    /// A coloured bake (flag bit 1) reads back equal, its length is what
    /// the header says, and a colour out of range is refused naming the
    /// texel: level 0's colour, a level's mean colour, a cluster's.
    #[test]
    fn coloured_bakes_round_trip_and_refuse_bad_colours() {
        let b = small_coloured_bake();
        let path = Path::new("c.flbake");
        let bytes = to_bytes(&b);
        assert_eq!(u32::from_le_bytes(bytes[20..24].try_into().unwrap()), 3, "covariance and colour flags");
        assert_eq!(from_bytes(&bytes, path).unwrap(), b);
        assert_eq!(bytes.len() as u64, b.bytes() + HEADER as u64 + 12 * 4 + 8);
        let k = b.k();
        let n = 16 * 16;
        let colour = HEADER + 12 * k + 16 * n + n;
        let level1_colour = colour + 12 * n + 16 * n / 4;
        let level2 = level1_colour + 12 * n / 4;
        let level2_colour = level2 + 4 * (4 + 6 + 10 * k) * 16;
        let cases: [(usize, f32, &str); 4] = [
            (colour + 4 * (3 * 5 + 1), 1.5, "level 0, texel (5, 0): colour"),
            (colour + 4 * (3 * 5), f32::NAN, "level 0, texel (5, 0): colour"),
            (level1_colour + 4 * (3 * 3), -0.5, "level 1, texel (3, 0): mean colour"),
            (level2_colour + 4 * (3 * 16 + 3 * (5 * k + 2)), f32::INFINITY, "level 2, texel (1, 1): cluster colour"),
        ];
        for (offset, v, want) in cases {
            let e = from_bytes(&with_value(&b, offset, v), path).unwrap_err().to_string();
            assert!(e.contains(want) && e.contains("c.flbake"), "{v} at {offset}: {e}");
        }
    }

    /// The bytes of `b`, with the f32 at byte `offset` replaced by `v` and
    /// the checksum recomputed: a file whose checksum is valid but whose
    /// statistics are not.
    fn with_value(b: &Bake, offset: usize, v: f32) -> Vec<u8> {
        let mut bytes = to_bytes(b);
        bytes[offset..offset + 4].copy_from_slice(&v.to_le_bytes());
        let n = bytes.len() - 8;
        let sum = crate::hash::fnv1a64(&bytes[..n]);
        bytes[n..].copy_from_slice(&sum.to_le_bytes());
        bytes
    }

    /// Statistics that are not finite or not in range are refused even when
    /// the checksum is valid, naming the level, texel and array: level 0's
    /// tangents (NaN, not unit, a weight above 1) and cluster ids (not
    /// below K), level 1's mean, and level 2's cluster statistics.
    #[test]
    fn invalid_statistics_with_a_valid_checksum_are_refused() {
        let b = small_bake();
        let path = Path::new("x.flbake");
        let k = b.k();
        let n = 16 * 16;
        let base = HEADER + 12 * k;
        let ids = base + 16 * n;
        let level1 = ids + n;
        let level2 = level1 + 16 * n / 4;
        let (n2, clusters) = (16, level2 + 4 * (4 + 6) * 16);
        let cluster_m2 = clusters + 4 * 4 * n2 * k;
        // Texel 5 of level 0 (tangent x, its weight), texel 3 of level 1,
        // texel 5 = (1, 1) of level 2: cluster 1's x, cluster 2's xx.
        let cases: [(usize, f32, &str); 7] = [
            (base + 4 * (4 * 5), f32::NAN, "level 0, texel (5, 0): tangent: non-finite value"),
            (base + 4 * (4 * 5), 0.3, "level 0, texel (5, 0): tangent: length"),
            (base + 4 * (4 * 5 + 3), 2.0, "level 0, texel (5, 0): tangent: weight 2 is outside [0, 1]"),
            (level1 + 4 * (4 * 3 + 3), -0.5, "level 1, texel (3, 0): mean: weight -0.5 is outside [0, 1]"),
            (level1 + 4 * (4 * 3), 1e38, "level 1, texel (3, 0): mean: |c·t|"),
            (clusters + 4 * (4 * (5 * k + 1)), f32::NAN, "level 2, texel (1, 1): cluster 1: non-finite value"),
            (cluster_m2 + 4 * (6 * (5 * k + 2)), f32::INFINITY, "level 2, texel (1, 1): cluster 2: non-finite value"),
        ];
        for (offset, v, want) in cases {
            let e = from_bytes(&with_value(&b, offset, v), path).unwrap_err().to_string();
            assert!(e.contains(want) && e.contains("x.flbake"), "{v} at {offset}: {e}");
        }
        let mut bad_id = to_bytes(&b);
        bad_id[ids + 5] = 9;
        let m = bad_id.len() - 8;
        let sum = crate::hash::fnv1a64(&bad_id[..m]);
        bad_id[m..].copy_from_slice(&sum.to_le_bytes());
        let e = from_bytes(&bad_id, path).unwrap_err().to_string();
        assert!(e.contains("level 0, texel (5, 0): cluster id 9 is out of range 0..4"), "{e}");
        // And the unmodified file is accepted.
        assert_eq!(from_bytes(&to_bytes(&b), path).unwrap(), b);
    }

    /// `load` refuses what is not a regular file instead of reading it
    /// until memory runs out, and a file longer than its header says.
    #[cfg(unix)]
    #[test]
    fn load_refuses_devices_and_oversized_files() {
        let dir = std::env::temp_dir().join(format!("fiberlod-bakefile-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let link = dir.join("full.flbake");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        let e = load(&link).unwrap_err().to_string();
        assert!(e.contains("full.flbake") && e.contains("character device"), "{e}");
        let long = dir.join("long.flbake");
        let mut bytes = to_bytes(&small_bake());
        bytes.extend(std::iter::repeat_n(0u8, 1 << 20));
        std::fs::write(&long, bytes).unwrap();
        let e = load(&long).unwrap_err().to_string();
        assert!(e.contains("long.flbake") && e.contains("bytes"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    /// A bake is saved only under a `.flbake` name (or into a device):
    /// `x.png` would be taken for an image.
    #[test]
    fn bakes_are_saved_as_flbake_only() {
        let dir = std::env::temp_dir().join(format!("fiberlod-bakesave-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let b = small_bake();
        let e = save(&b, &dir.join("x.png")).unwrap_err().to_string();
        assert!(e.contains("x.png: a bake is written as .flbake"), "{e}");
        assert!(!dir.join("x.png").exists());
        save(&b, &dir.join("x.FLBAKE")).unwrap();
        save(&b, Path::new("/dev/null")).unwrap();
        std::fs::remove_dir_all(&dir).ok();
    }

    /// Seeded mutation fuzzing of the reader: 3000 damaged copies of a bake
    /// (bits flipped, bytes overwritten, cut, extended, chunks moved), half
    /// with the checksum recomputed so that the statistics' own checks are
    /// reached. None may panic; every refusal names the file; every bake
    /// accepted shades finite, non-negative radiance with every method.
    #[test]
    fn mutated_bake_files_never_panic() {
        fuzz(&small_bake(), 0xF022);
        fuzz(&small_coloured_bake(), 0xC010);
    }

    fn fuzz(b: &Bake, seed: u64) {
        use crate::filter::Method;
        use crate::rng::SplitMix64;
        let good = to_bytes(b);
        let path = Path::new("fuzz.flbake");
        let mut rng = SplitMix64::new(seed);
        let (mut accepted, mut refused) = (0, 0);
        for case in 0..3000 {
            let mut bytes = good.clone();
            let at = |rng: &mut SplitMix64, len: usize| (rng.next_u64() % len.max(1) as u64) as usize;
            match case % 6 {
                0 => {
                    for _ in 0..1 + rng.next_u64() % 4 {
                        let i = at(&mut rng, bytes.len());
                        bytes[i] ^= 1 << (rng.next_u64() % 8);
                    }
                }
                1 => {
                    let i = at(&mut rng, bytes.len() - 4);
                    let v = [f32::NAN, f32::INFINITY, -1.0, 1e38, 2.0, 0.0, -0.0][at(&mut rng, 7)];
                    bytes[i..i + 4].copy_from_slice(&v.to_le_bytes());
                }
                2 => bytes.truncate(at(&mut rng, bytes.len())),
                3 => bytes.extend((0..1 + rng.next_u64() % 64).map(|_| rng.next_u64() as u8)),
                4 => {
                    let (i, j) = (at(&mut rng, bytes.len() - 64), at(&mut rng, bytes.len() - 64));
                    let chunk: Vec<u8> = bytes[i..i + 64].to_vec();
                    bytes[j..j + 64].copy_from_slice(&chunk);
                }
                _ => {
                    let i = at(&mut rng, HEADER);
                    bytes[i] = rng.next_u64() as u8;
                }
            }
            if rng.next_u64().is_multiple_of(2) && bytes.len() >= 8 {
                let n = bytes.len() - 8;
                let sum = crate::hash::fnv1a64(&bytes[..n]);
                bytes[n..].copy_from_slice(&sum.to_le_bytes());
            }
            match from_bytes(&bytes, path) {
                Err(e) => {
                    refused += 1;
                    assert!(e.to_string().contains("fuzz.flbake"), "case {case}: {e}");
                }
                Ok(m) => {
                    accepted += 1;
                    let (wi, wo) = (crate::bsdf::dir_from_deg(150.0, 0.0), crate::bsdf::dir_from_deg(25.0, 180.0));
                    for name in Method::ALL.iter().map(|m| m.name()).chain([crate::filter::SEPARATE]) {
                        let f = crate::filter::by_name(name, crate::Params::default()).unwrap();
                        for (u, v, lod) in [(0.1, 0.2, 0.0), (0.7, 0.4, 1.5), (0.3, 0.9, 4.0)] {
                            let s = m.stats_at(u, v, lod, f.channels()).unwrap();
                            let r = f.eval(&s, wi, wo);
                            assert!(r.is_finite() && r.min_element() >= 0.0, "case {case}, {name}: {r}");
                        }
                    }
                }
            }
        }
        assert!(accepted > 0 && refused > 2000, "{accepted} accepted, {refused} refused");
    }
}
