//! The bake's textures in KTX 2.0 containers (Khronos, "KTX File Format
//! Specification 2.0"): a 2D array with its full mip chain, uncompressed,
//! in the storage format the renderer uploads, and key/value data naming
//! the layer layout's version ([`LAYOUT_KEY`]).
//!
//! [`write`] writes the container; [`read`] parses one, trusting nothing
//! in its header (every size checked in `u64` against the file, no
//! overlapping regions), and [`layout_of`] refuses a file whose layout
//! version this fiberlod does not read. The tests read what [`write`]
//! writes with the `ktx2` crate, an independent implementation, and feed
//! [`read`] thousands of seeded mutations of a valid file.
//!
//! What it cannot do: supercompression (Basis, Zstandard) or block
//! compression; the statistics are linear data that a block codec would
//! round beyond what the filters' errors allow (not measured).

/// The key/value key holding the layer layout's description: a
/// NUL-terminated JSON object, `{"version": …, "texture": …, "layout": …,
/// "k": …, "covariance": …, "first_level": …}`.
pub const LAYOUT_KEY: &str = "fiberlod.layout";

/// The version of the layer layout (`fiberlod::bake::gpu_layout`) that
/// this fiberlod writes and reads. Raise it whenever a layer's meaning or
/// order changes.
pub const LAYOUT_VERSION: u32 = 1;

const IDENTIFIER: [u8; 12] = [0xAB, b'K', b'T', b'X', b' ', b'2', b'0', 0xBB, b'\r', b'\n', 0x1A, b'\n'];

/// The texel formats fiberlod stores, with their Vulkan `VkFormat` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TexelFormat {
    /// `VK_FORMAT_R16G16B16A16_SFLOAT` (97): the statistics in `f16`.
    Rgba16Float,
    /// `VK_FORMAT_R32G32B32A32_SFLOAT` (109): the statistics in `f32`.
    Rgba32Float,
    /// `VK_FORMAT_R32G32_UINT` (101): the compact layout's packed level 0.
    Rg32Uint,
    /// `VK_FORMAT_R32G32B32A32_UINT` (107): a coloured bake's compact level
    /// 0, the yarn colour in `.zw` (`gpu_layout::pack_colour`).
    Rgba32Uint,
}

impl TexelFormat {
    /// Its `VkFormat`.
    pub fn vk_format(self) -> u32 {
        match self {
            TexelFormat::Rgba16Float => 97,
            TexelFormat::Rgba32Float => 109,
            TexelFormat::Rg32Uint => 101,
            TexelFormat::Rgba32Uint => 107,
        }
    }

    /// The format with `VkFormat` `v`, if fiberlod stores it.
    pub fn from_vk_format(v: u32) -> Option<TexelFormat> {
        [TexelFormat::Rgba16Float, TexelFormat::Rgba32Float, TexelFormat::Rg32Uint, TexelFormat::Rgba32Uint]
            .into_iter()
            .find(|f| f.vk_format() == v)
    }

    /// Its WebGPU / wgpu name.
    pub fn name(self) -> &'static str {
        match self {
            TexelFormat::Rgba16Float => "rgba16float",
            TexelFormat::Rgba32Float => "rgba32float",
            TexelFormat::Rg32Uint => "rg32uint",
            TexelFormat::Rgba32Uint => "rgba32uint",
        }
    }

    /// `(channels, bytes per channel, float)`.
    fn shape(self) -> (u32, u32, bool) {
        match self {
            TexelFormat::Rgba16Float => (4, 2, true),
            TexelFormat::Rgba32Float => (4, 4, true),
            TexelFormat::Rg32Uint => (2, 4, false),
            TexelFormat::Rgba32Uint => (4, 4, false),
        }
    }

    /// Whether its channels are floats (`rgba16float`, `rgba32float`).
    pub fn is_float(self) -> bool {
        self.shape().2
    }

    /// Bytes per texel.
    pub fn texel_bytes(self) -> u32 {
        let (c, b, _) = self.shape();
        c * b
    }
}

/// A 2D array texture with its mip chain, as a KTX2 file holds it.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// The texel format.
    pub format: TexelFormat,
    /// Level 0's width and height.
    pub width: u32,
    /// Level 0's height.
    pub height: u32,
    /// Array layers (1 for a plain 2D texture, written as `layerCount` 0).
    pub layers: u32,
    /// Each level's texels, level 0 first, layer-major, tightly packed.
    pub levels: Vec<Vec<u8>>,
    /// Key/value data, other than `KTXwriter`.
    pub key_values: Vec<(String, Vec<u8>)>,
}

impl Texture {
    /// The bytes level `i` must have.
    pub fn level_len(&self, i: usize) -> usize {
        let side = |s: u32| u64::from(s.checked_shr(i as u32).unwrap_or(0).max(1));
        let (w, h) = (side(self.width), side(self.height));
        let n = w * h * u64::from(self.layers) * u64::from(self.format.texel_bytes());
        usize::try_from(n).unwrap_or(usize::MAX)
    }

    /// The value of key `key`, if present.
    pub fn value(&self, key: &str) -> Option<&[u8]> {
        self.key_values.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_slice())
    }

    /// Level `i`'s channels as `f32`, layer-major, for the float formats
    /// (`None` for `rg32uint`, or a level that is absent or of the wrong
    /// length).
    pub fn float_level(&self, i: usize) -> Option<Vec<f32>> {
        let bytes = self.levels.get(i).filter(|b| b.len() == self.level_len(i))?;
        match self.format {
            TexelFormat::Rgba16Float => {
                Some(bytes.chunks_exact(2).map(|c| half::f16::from_le_bytes([c[0], c[1]]).to_f32()).collect())
            }
            TexelFormat::Rgba32Float => {
                Some(bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
            }
            TexelFormat::Rg32Uint | TexelFormat::Rgba32Uint => None,
        }
    }
}

fn push_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn push_u64(out: &mut Vec<u8>, v: u64) {
    out.extend_from_slice(&v.to_le_bytes());
}

/// The Basic Data Format Descriptor of `f` (KTX2 §3.10, Khronos Data
/// Format 1.3 §5): RGBSDA colour model, linear transfer, unspecified
/// primaries (the channels are statistics, not colours).
fn dfd(f: TexelFormat) -> Vec<u8> {
    let (channels, bytes, float) = f.shape();
    let block = 24 + 16 * channels;
    let mut out = Vec::new();
    push_u32(&mut out, 4 + block);
    push_u32(&mut out, 0); // vendor 0 (Khronos), descriptor type 0 (basic)
    push_u32(&mut out, 2 | (block << 16)); // version 2
    push_u32(&mut out, 1 | (1 << 16)); // model RGBSDA, primaries unspecified, transfer linear, flags 0
    push_u32(&mut out, 0); // texel block 1 × 1 × 1 × 1
    push_u32(&mut out, f.texel_bytes()); // bytesPlane0
    push_u32(&mut out, 0);
    for c in 0..channels {
        let id = if c == 3 { 15 } else { c }; // R, G, B, A
        let qualifiers = if float { 0x80 | 0x40 } else { 0 };
        let bits = bytes * 8;
        push_u32(&mut out, (c * bits) | ((bits - 1) << 16) | ((id | qualifiers) << 24));
        push_u32(&mut out, 0); // sample position
        let (lower, upper) = if float { ((-1.0f32).to_bits(), 1.0f32.to_bits()) } else { (0, 1) };
        push_u32(&mut out, lower);
        push_u32(&mut out, upper);
    }
    out
}

fn align(n: usize, to: usize) -> usize {
    n.div_ceil(to) * to
}

/// `t` as a KTX2 file: `KTXwriter` set to `writer`, its other key/value
/// pairs sorted by key, the smallest level first in the file, each level
/// aligned to its texel size.
pub fn write(t: &Texture, writer: &str) -> Vec<u8> {
    let levels = t.levels.len();
    assert!(levels >= 1 && (0..levels).all(|i| t.levels[i].len() == t.level_len(i)), "a level has the wrong size");
    let mut kv: Vec<(String, Vec<u8>)> = t.key_values.clone();
    let mut w = writer.as_bytes().to_vec();
    w.push(0);
    kv.push(("KTXwriter".into(), w));
    kv.sort_by(|a, b| a.0.as_bytes().cmp(b.0.as_bytes()));
    let mut kvd = Vec::new();
    for (k, v) in &kv {
        push_u32(&mut kvd, (k.len() + 1 + v.len()) as u32);
        kvd.extend_from_slice(k.as_bytes());
        kvd.push(0);
        kvd.extend_from_slice(v);
        kvd.resize(align(kvd.len(), 4), 0);
    }
    let dfd = dfd(t.format);
    let index_end = 80 + 24 * levels;
    let dfd_at = index_end;
    let kvd_at = dfd_at + dfd.len();
    let mut at = kvd_at + kvd.len();
    let unit = t.format.texel_bytes().max(4) as usize;
    // Level offsets: the smallest level first.
    let mut offsets = vec![0usize; levels];
    for i in (0..levels).rev() {
        at = align(at, unit);
        offsets[i] = at;
        at += t.levels[i].len();
    }
    let mut out = Vec::with_capacity(at);
    out.extend_from_slice(&IDENTIFIER);
    let (_, bytes, _) = t.format.shape();
    for v in [
        t.format.vk_format(),
        bytes,
        t.width,
        t.height,
        0,
        if t.layers > 1 { t.layers } else { 0 },
        1,
        levels as u32,
        0,
    ] {
        push_u32(&mut out, v);
    }
    for v in [dfd_at as u32, dfd.len() as u32, kvd_at as u32, kvd.len() as u32] {
        push_u32(&mut out, v);
    }
    push_u64(&mut out, 0);
    push_u64(&mut out, 0);
    for (level, &offset) in t.levels.iter().zip(&offsets) {
        let n = level.len() as u64;
        push_u64(&mut out, offset as u64);
        push_u64(&mut out, n);
        push_u64(&mut out, n);
    }
    out.extend_from_slice(&dfd);
    out.extend_from_slice(&kvd);
    for i in (0..levels).rev() {
        out.resize(offsets[i], 0);
        out.extend_from_slice(&t.levels[i]);
    }
    out
}

/// A little-endian reader over a KTX2 file's bytes, every read bounded.
struct Fields<'a>(&'a [u8]);

impl Fields<'_> {
    fn u32(&self, at: usize) -> u32 {
        u32::from_le_bytes(self.0[at..at + 4].try_into().unwrap())
    }
    fn u64(&self, at: usize) -> u64 {
        u64::from_le_bytes(self.0[at..at + 8].try_into().unwrap())
    }
}

/// The largest level 0 side [`read`] accepts (WebGPU's and Vulkan's
/// common maximum 2D size is 8192; 65536 leaves room).
pub const MAX_SIDE: u32 = 1 << 16;

/// The most array layers [`read`] accepts (Vulkan's guaranteed
/// `maxImageArrayLayers`; fiberlod's layouts have at most a few hundred).
pub const MAX_LAYERS: u32 = 2048;

/// Parses a KTX2 file of a format fiberlod stores. Errors say what is
/// wrong; the caller adds the file's name.
///
/// Nothing in the header is trusted: every size is computed in `u64` and
/// checked against the file's length before anything is allocated, each
/// level must hold exactly the bytes its size needs, at an offset aligned
/// as the specification requires (§3.9.7), and no two of the header, the
/// level index, the data format descriptor, the key/value data, the
/// supercompression data and the levels may overlap. Key/value entries are
/// read within their block. (The tests check [`write`] against the `ktx2`
/// crate, an independent reader.)
pub fn read(bytes: &[u8]) -> Result<Texture, String> {
    let len = bytes.len() as u64;
    if bytes.len() < 80 || bytes[..12] != IDENTIFIER {
        return Err("not a KTX2 file (it does not start with the KTX 2.0 identifier and an 80-byte header)".into());
    }
    let f = Fields(bytes);
    let vk = f.u32(12);
    let format = TexelFormat::from_vk_format(vk).ok_or_else(|| {
        format!(
            "vkFormat {vk} is not one fiberlod stores (97 rgba16float, 109 rgba32float, 101 rg32uint, 107 rgba32uint)"
        )
    })?;
    let (_, channel_bytes, _) = format.shape();
    let [type_size, width, height, depth, layer_count, faces, level_count, scheme] =
        [16, 20, 24, 28, 32, 36, 40, 44].map(|at| f.u32(at));
    if type_size != channel_bytes {
        return Err(format!("typeSize is {type_size}; {} has {channel_bytes}-byte channels", format.name()));
    }
    if scheme != 0 {
        return Err(format!("supercompressed KTX2 files (scheme {scheme}) are not read"));
    }
    if depth > 1 || faces != 1 {
        return Err(format!("a {depth}-deep, {faces}-face texture is not a 2D array"));
    }
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(format!("a {width}×{height} texture: each side must be 1 to {MAX_SIDE}"));
    }
    let layers = layer_count.max(1);
    if layers > MAX_LAYERS {
        return Err(format!("layerCount is {layer_count}; fiberlod reads at most {MAX_LAYERS} layers"));
    }
    let full_chain = 32 - width.max(height).leading_zeros();
    if level_count == 0 || level_count > full_chain {
        return Err(format!("levelCount is {level_count}; a {width}×{height} texture has 1 to {full_chain} levels"));
    }
    let levels = level_count as usize;
    let index_end = 80 + 24 * levels as u64;
    if index_end > len {
        return Err(format!("the level index of {levels} levels runs past the file's end ({len} bytes)"));
    }
    // Every region: (start, length, what).
    let mut regions: Vec<(u64, u64, String)> = vec![(0, index_end, "the header and level index".into())];
    let region = |name: &str, offset: u64, length: u64| -> Result<(u64, u64, String), String> {
        match offset.checked_add(length) {
            Some(end) if end <= len => Ok((offset, length, name.to_string())),
            _ => Err(format!("{name} (bytes {offset} + {length}) runs past the file's end ({len} bytes)")),
        }
    };
    let [dfd_at, dfd_len, kvd_at, kvd_len] = [48, 52, 56, 60].map(|at| u64::from(f.u32(at)));
    let (sgd_at, sgd_len) = (f.u64(64), f.u64(72));
    if dfd_len < 4 {
        return Err(format!("the data format descriptor has {dfd_len} bytes; it needs at least 4"));
    }
    regions.push(region("the data format descriptor", dfd_at, dfd_len)?);
    if u64::from(f.u32(dfd_at as usize)) != dfd_len {
        return Err(format!("the data format descriptor's dfdTotalSize is not its dfdByteLength ({dfd_len})"));
    }
    if kvd_len > 0 {
        regions.push(region("the key/value data", kvd_at, kvd_len)?);
    }
    if sgd_len > 0 {
        return Err(format!("{sgd_len} bytes of supercompression global data in a file that is not supercompressed"));
    }
    let _ = sgd_at;
    let texel = u64::from(format.texel_bytes());
    let align = if texel % 4 == 0 { texel } else { texel * 4 };
    let mut spans = Vec::with_capacity(levels);
    for i in 0..levels {
        let at = 80 + 24 * i;
        let (offset, length, uncompressed) = (f.u64(at), f.u64(at + 8), f.u64(at + 16));
        let (w, h) = (u64::from((width >> i).max(1)), u64::from((height >> i).max(1)));
        // At most 2^16 · 2^16 · 2^11 · 16 = 2^47: no overflow.
        let need = w * h * u64::from(layers) * texel;
        if length != need || uncompressed != need {
            return Err(format!(
                "level {i} holds {length} bytes ({uncompressed} uncompressed); {w}×{h} × {layers} layers of {} needs {need}",
                format.name()
            ));
        }
        if offset % align != 0 {
            return Err(format!("level {i}'s offset {offset} is not a multiple of {align}"));
        }
        regions.push(region(&format!("level {i}"), offset, length)?);
        spans.push((offset as usize, length as usize));
    }
    regions.sort();
    for w in regions.windows(2) {
        let ((a, al, an), (b, _, bn)) = (&w[0], &w[1]);
        if a + al > *b {
            return Err(format!("{an} (bytes {a}..{}) overlaps {bn} (from byte {b})", a + al));
        }
    }
    let mut key_values = Vec::new();
    let (mut at, kvd_end) = (kvd_at as usize, (kvd_at + kvd_len) as usize);
    while at < kvd_end {
        if at + 4 > kvd_end {
            return Err(format!("the key/value data ends inside an entry's length (byte {at})"));
        }
        let n = f.u32(at) as usize;
        let entry = bytes.get(at + 4..at + 4 + n).filter(|_| at + 4 + n <= kvd_end).ok_or_else(|| {
            format!("a key/value entry of {n} bytes at byte {at} runs past the key/value data's end ({kvd_end})")
        })?;
        let nul = entry
            .iter()
            .position(|&b| b == 0)
            .ok_or(format!("the key/value entry at byte {at} has no NUL after its key"))?;
        let key = std::str::from_utf8(&entry[..nul]).map_err(|_| format!("the key at byte {} is not UTF-8", at + 4))?;
        if key != "KTXwriter" {
            key_values.push((key.to_string(), entry[nul + 1..].to_vec()));
        }
        at += 4 + n.div_ceil(4) * 4;
    }
    let levels = spans.iter().map(|&(o, n)| bytes[o..o + n].to_vec()).collect();
    Ok(Texture { format, width, height, layers, levels, key_values })
}

/// The layout description in `t`'s [`LAYOUT_KEY`], refusing a missing key,
/// a malformed value or a version other than [`LAYOUT_VERSION`].
pub fn layout_of(t: &Texture) -> Result<serde_json::Value, String> {
    let raw = t.value(LAYOUT_KEY).ok_or_else(|| format!("no '{LAYOUT_KEY}' key: not a fiberlod export"))?;
    let text = std::str::from_utf8(raw.strip_suffix(&[0]).unwrap_or(raw))
        .map_err(|_| format!("'{LAYOUT_KEY}' is not UTF-8 text"))?;
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| format!("'{LAYOUT_KEY}' is not a JSON object: {e}"))?;
    match v.get("version").and_then(|x| x.as_u64()) {
        Some(n) if n == u64::from(LAYOUT_VERSION) => Ok(v),
        Some(n) => Err(format!(
            "'{LAYOUT_KEY}' names layer layout version {n}; this fiberlod reads version {LAYOUT_VERSION} (re-export the bake with this version)"
        )),
        None => Err(format!("'{LAYOUT_KEY}' has no numeric \"version\"")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(format: TexelFormat, layers: u32) -> Texture {
        let mut t = Texture { format, width: 8, height: 8, layers, levels: vec![], key_values: vec![] };
        for i in 0..4 {
            let n = t.level_len(i);
            t.levels.push((0..n).map(|b| (b * 7 + i * 13) as u8).collect());
        }
        t.key_values.push((LAYOUT_KEY.into(), b"{\"version\": 1}\0".to_vec()));
        t
    }

    /// What [`write`] writes, the `ktx2` crate reads back: the header, the
    /// key/value data and every level, byte for byte, for each format.
    #[test]
    fn written_files_read_back_with_the_ktx2_crate() {
        for (format, layers) in [
            (TexelFormat::Rgba16Float, 5),
            (TexelFormat::Rgba32Float, 3),
            (TexelFormat::Rg32Uint, 1),
            (TexelFormat::Rgba32Uint, 1),
        ] {
            let t = sample(format, layers);
            let bytes = write(&t, "fiberlod test");
            let r = ::ktx2::Reader::new(&bytes[..]).unwrap();
            let h = r.header();
            assert_eq!(h.format.unwrap().value(), format.vk_format());
            assert_eq!((h.pixel_width, h.pixel_height, h.level_count), (8, 8, 4));
            assert_eq!(h.layer_count, if layers > 1 { layers } else { 0 });
            assert_eq!(r.writer().map(|w| w.trim_end_matches('\0')), Some("fiberlod test"));
            let dfd = r.basic_dfd().expect("a basic DFD");
            assert_eq!(dfd.sample_information.len(), if format == TexelFormat::Rg32Uint { 2 } else { 4 });
            for (i, l) in r.levels().enumerate() {
                assert_eq!(l.data, &t.levels[i][..], "{format:?} level {i}");
                let offset = l.data.as_ptr() as usize - bytes.as_ptr() as usize;
                assert_eq!(offset % format.texel_bytes() as usize, 0, "level {i} is aligned");
            }
            let back = read(&bytes).unwrap();
            assert_eq!(back, t);
        }
    }

    /// `float_level` decodes the float formats' channels exactly (values
    /// f16 holds exactly), refuses the packed format, and a level of the
    /// wrong length.
    #[test]
    fn float_levels_decode_the_channels() {
        let values = [0.0f32, 1.0, -2.5, 65504.0, f32::INFINITY, 0.125, -0.0, 3.0];
        for format in [TexelFormat::Rgba16Float, TexelFormat::Rgba32Float] {
            let bytes: Vec<u8> = if format == TexelFormat::Rgba16Float {
                values.iter().flat_map(|&v| half::f16::from_f32(v).to_le_bytes()).collect()
            } else {
                values.iter().flat_map(|&v| v.to_le_bytes()).collect()
            };
            let mut t = Texture { format, width: 2, height: 1, layers: 1, levels: vec![bytes], key_values: vec![] };
            assert!(format.is_float());
            assert_eq!(t.float_level(0).unwrap(), values, "{format:?}");
            assert_eq!(t.float_level(1), None);
            t.levels[0].pop();
            assert_eq!(t.float_level(0), None, "{format:?}: a short level");
        }
        assert!(!TexelFormat::Rg32Uint.is_float());
        assert_eq!(sample(TexelFormat::Rg32Uint, 1).float_level(0), None);
    }

    /// Headers that lie are refused before anything is allocated: sizes
    /// whose product wrapped in `u32` (536870920 × 8 pixels, 2²⁹ layers, in
    /// a file of a few kB: both used to be accepted), a level at offset 0
    /// (it would read texels out of the header), levels that overlap, a
    /// misaligned level, a level count larger than the chain, key/value
    /// entries past their block.
    #[test]
    fn lying_headers_are_refused() {
        let good = write(&sample(TexelFormat::Rgba16Float, 5), "w");
        assert!(read(&good).is_ok());
        let set32 = |at: usize, v: u32| {
            let mut b = good.clone();
            b[at..at + 4].copy_from_slice(&v.to_le_bytes());
            b
        };
        let set64 = |b: &mut Vec<u8>, at: usize, v: u64| b[at..at + 8].copy_from_slice(&v.to_le_bytes());
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (set32(20, 536870920), "each side must be 1 to 65536"),
            (set32(32, 1 << 29), "layerCount is 536870912"),
            (set32(32, 0xFFFF_FFFF), "layerCount is 4294967295"),
            (set32(32, 6), "level 0 holds 2560 bytes (2560 uncompressed); 8×8 × 6 layers of rgba16float needs 3072"),
            (set32(40, 0), "levelCount is 0"),
            (set32(40, 5), "levelCount is 5; a 8×8 texture has 1 to 4 levels"),
            (set32(40, 0x0FFF_FFFF), "levelCount is 268435455"),
            (set32(16, 4), "typeSize is 4"),
            (set32(44, 2), "supercompressed"),
            (set32(28, 2), "2-deep"),
            (set32(36, 6), "6-face"),
            (set32(52, 0), "descriptor has 0 bytes"),
            (set32(48, 0xFFFF_FFF0), "the data format descriptor (bytes 4294967280 + "),
            (set32(60, 0xFFFF), "the key/value data (bytes"),
            (good[..good.len() - 1].to_vec(), "runs past the file's end"),
            (good[..79].to_vec(), "not a KTX2 file"),
        ];
        let mut cases = cases;
        let mut zero = good.clone();
        set64(&mut zero, 80, 0);
        cases.push((zero, "overlaps"));
        let mut same = good.clone();
        let l1 = u64::from_le_bytes(good[104..112].try_into().unwrap());
        set64(&mut same, 80, l1);
        cases.push((same, "overlaps level"));
        let mut odd = good.clone();
        let l0 = u64::from_le_bytes(good[80..88].try_into().unwrap());
        set64(&mut odd, 80, l0 + 4);
        cases.push((odd, "is not a multiple of 8"));
        let mut sgd = good.clone();
        set64(&mut sgd, 72, 8);
        cases.push((sgd, "supercompression global data"));
        // A key/value entry whose length runs past the block.
        let kvd_at = u32::from_le_bytes(good[56..60].try_into().unwrap()) as usize;
        let mut kv = good.clone();
        kv[kvd_at..kvd_at + 4].copy_from_slice(&0xFFFF_FF00u32.to_le_bytes());
        cases.push((kv, "runs past the key/value data's end"));
        for (i, (bytes, want)) in cases.iter().enumerate() {
            let e = read(bytes).err().unwrap_or_else(|| panic!("case {i} ({want}) was accepted"));
            assert!(e.contains(want), "case {i}: expected {want:?} in: {e}");
        }
    }

    /// Seeded mutation fuzzing of [`read`]: 3000 damaged copies of a valid
    /// file (bits flipped; header fields, level offsets and lengths set to
    /// edge values; cut; extended; chunks moved). None may panic or
    /// allocate past the file; every texture accepted has levels of the
    /// sizes its header implies, decodes, and reads its layout key without
    /// panicking.
    #[test]
    fn mutated_ktx2_files_never_panic() {
        use fiberlod::rng::SplitMix64;
        let mut rng = SplitMix64::new(0x4B54_5832);
        let goods: Vec<Vec<u8>> = [
            (TexelFormat::Rgba16Float, 5),
            (TexelFormat::Rgba32Float, 1),
            (TexelFormat::Rg32Uint, 1),
            (TexelFormat::Rgba32Uint, 1),
        ]
        .into_iter()
        .map(|(f, l)| write(&sample(f, l), "fiberlod fuzz"))
        .collect();
        let edge = [0u64, 1, 2, 3, 4, 7, 8, 80, 0xFF, 1 << 16, 1 << 29, 536870920, 0x7FFF_FFFF, 0xFFFF_FFFF, u64::MAX];
        let (mut accepted, mut refused) = (0, 0);
        for case in 0..3000 {
            let good = &goods[case % goods.len()];
            let mut bytes = good.clone();
            let at = |rng: &mut SplitMix64, n: usize| (rng.next_u64() % n.max(1) as u64) as usize;
            match (case / goods.len()) % 6 {
                0 => {
                    for _ in 0..1 + rng.next_u64() % 4 {
                        let i = at(&mut rng, bytes.len());
                        bytes[i] ^= 1 << (rng.next_u64() % 8);
                    }
                }
                1 => {
                    // A header u32 field.
                    let field = 12 + 4 * at(&mut rng, 13);
                    let v = edge[at(&mut rng, edge.len())] as u32;
                    bytes[field..field + 4].copy_from_slice(&v.to_le_bytes());
                }
                2 => {
                    // A u64 of the supercompression index or the level index.
                    let n = (bytes.len().min(80 + 24 * 4) - 64) / 8;
                    let field = 64 + 8 * at(&mut rng, n);
                    let v = edge[at(&mut rng, edge.len())];
                    bytes[field..field + 8].copy_from_slice(&v.to_le_bytes());
                }
                3 => bytes.truncate(at(&mut rng, bytes.len())),
                4 => bytes.extend((0..1 + rng.next_u64() % 64).map(|_| rng.next_u64() as u8)),
                _ => {
                    let (i, j) = (at(&mut rng, bytes.len() - 32), at(&mut rng, bytes.len() - 32));
                    let chunk: Vec<u8> = bytes[i..i + 32].to_vec();
                    bytes[j..j + 32].copy_from_slice(&chunk);
                }
            }
            match std::panic::catch_unwind(|| read(&bytes)) {
                Err(_) => panic!("case {case}: read panicked"),
                Ok(Err(e)) => {
                    assert!(!e.is_empty());
                    refused += 1;
                }
                Ok(Ok(t)) => {
                    accepted += 1;
                    let total: usize = t.levels.iter().map(Vec::len).sum();
                    assert!(
                        total <= bytes.len(),
                        "case {case}: {total} bytes of levels from a {}-byte file",
                        bytes.len()
                    );
                    for i in 0..t.levels.len() {
                        assert_eq!(t.levels[i].len(), t.level_len(i), "case {case}: level {i}");
                        if t.format.is_float() {
                            assert!(t.float_level(i).is_some(), "case {case}: level {i} decodes");
                        }
                    }
                    let _ = layout_of(&t);
                }
            }
        }
        // Both outcomes are reached, so the test sees the reader's checks
        // and its accepted path (bit flips in texels are accepted).
        assert!(accepted > 100 && refused > 1000, "accepted {accepted}, refused {refused}");
    }

    /// A file of another layout version, or none, is refused by name.
    #[test]
    fn unknown_layout_versions_are_refused() {
        let mut t = sample(TexelFormat::Rgba16Float, 2);
        assert!(layout_of(&read(&write(&t, "w")).unwrap()).is_ok());
        t.key_values[0].1 = b"{\"version\": 2}\0".to_vec();
        let e = layout_of(&read(&write(&t, "w")).unwrap()).unwrap_err();
        assert!(e.contains("version 2") && e.contains("reads version 1"), "{e}");
        t.key_values.clear();
        assert!(layout_of(&read(&write(&t, "w")).unwrap()).unwrap_err().contains("not a fiberlod export"));
        let bytes = write(&sample(TexelFormat::Rgba16Float, 2), "w");
        assert!(read(&bytes[..100]).unwrap_err().contains("runs past the file's end"));
        let mut other = bytes.clone();
        other[12..16].copy_from_slice(&37u32.to_le_bytes()); // VK_FORMAT_R8G8B8A8_UNORM
        assert!(read(&other).unwrap_err().contains("vkFormat 37"));
    }
}
