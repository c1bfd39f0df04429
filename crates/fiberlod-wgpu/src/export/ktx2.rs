//! The bake's textures in KTX 2.0 containers (Khronos, "KTX File Format
//! Specification 2.0"): a 2D array with its full mip chain, uncompressed,
//! in the storage format the renderer uploads, and key/value data naming
//! the layer layout's version ([`LAYOUT_KEY`]).
//!
//! [`write`] writes the container; [`read`] parses one with the `ktx2`
//! crate (an implementation independent of [`write`]) and refuses a file
//! whose layout version this fiberlod does not read.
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
}

impl TexelFormat {
    /// Its `VkFormat`.
    pub fn vk_format(self) -> u32 {
        match self {
            TexelFormat::Rgba16Float => 97,
            TexelFormat::Rgba32Float => 109,
            TexelFormat::Rg32Uint => 101,
        }
    }

    /// The format with `VkFormat` `v`, if fiberlod stores it.
    pub fn from_vk_format(v: u32) -> Option<TexelFormat> {
        [TexelFormat::Rgba16Float, TexelFormat::Rgba32Float, TexelFormat::Rg32Uint]
            .into_iter()
            .find(|f| f.vk_format() == v)
    }

    /// Its WebGPU / wgpu name.
    pub fn name(self) -> &'static str {
        match self {
            TexelFormat::Rgba16Float => "rgba16float",
            TexelFormat::Rgba32Float => "rgba32float",
            TexelFormat::Rg32Uint => "rg32uint",
        }
    }

    /// `(channels, bytes per channel, float)`.
    fn shape(self) -> (u32, u32, bool) {
        match self {
            TexelFormat::Rgba16Float => (4, 2, true),
            TexelFormat::Rgba32Float => (4, 4, true),
            TexelFormat::Rg32Uint => (2, 4, false),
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
        let (w, h) = ((self.width >> i).max(1), (self.height >> i).max(1));
        (w * h * self.layers * self.format.texel_bytes()) as usize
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
            TexelFormat::Rg32Uint => None,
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

/// Parses a KTX2 file of a format fiberlod stores. Errors say what is
/// wrong; the caller adds the file's name.
pub fn read(bytes: &[u8]) -> Result<Texture, String> {
    let r = ::ktx2::Reader::new(bytes).map_err(|e| format!("not a valid KTX2 file ({e:?})"))?;
    let h = r.header();
    let vk = h.format.map(|f| f.value()).unwrap_or(0);
    let format = TexelFormat::from_vk_format(vk).ok_or_else(|| {
        format!("vkFormat {vk} is not one fiberlod stores (97 rgba16float, 109 rgba32float, 101 rg32uint)")
    })?;
    if h.supercompression_scheme.is_some() {
        return Err("supercompressed KTX2 files are not read".into());
    }
    if h.pixel_depth > 1 || h.face_count != 1 {
        return Err(format!("a {}-deep, {}-face texture is not a 2D array", h.pixel_depth, h.face_count));
    }
    let key_values: Vec<(String, Vec<u8>)> =
        r.key_value_data().filter(|(k, _)| *k != "KTXwriter").map(|(k, v)| (k.to_string(), v.to_vec())).collect();
    let mut t = Texture {
        format,
        width: h.pixel_width,
        height: h.pixel_height.max(1),
        layers: h.layer_count.max(1),
        levels: r.levels().map(|l| l.data.to_vec()).collect(),
        key_values,
    };
    for i in 0..t.levels.len() {
        if t.levels[i].len() != t.level_len(i) {
            return Err(format!("level {i} holds {} bytes; its size needs {}", t.levels[i].len(), t.level_len(i)));
        }
    }
    t.levels.shrink_to_fit();
    Ok(t)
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
        for (format, layers) in
            [(TexelFormat::Rgba16Float, 5), (TexelFormat::Rgba32Float, 3), (TexelFormat::Rg32Uint, 1)]
        {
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
        assert!(read(&bytes[..100]).unwrap_err().contains("not a valid KTX2"));
        let mut other = bytes.clone();
        other[12..16].copy_from_slice(&37u32.to_le_bytes()); // VK_FORMAT_R8G8B8A8_UNORM
        assert!(read(&other).unwrap_err().contains("vkFormat 37"));
    }
}
