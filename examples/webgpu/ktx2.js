// KTX 2.0 parsing for fiberlod's exports (Khronos, "KTX File Format
// Specification 2.0"): uncompressed 2D arrays with their mip chain and
// key/value data. The layout version in the `fiberlod.layout` key must be
// the one this page reads.

export const LAYOUT_KEY = 'fiberlod.layout';
export const LAYOUT_VERSION = 1;

const IDENTIFIER = [0xab, 0x4b, 0x54, 0x58, 0x20, 0x32, 0x30, 0xbb, 0x0d, 0x0a, 0x1a, 0x0a];

// vkFormat → WebGPU format and bytes per texel.
export const FORMATS = {
  97: { format: 'rgba16float', bytes: 8 },
  109: { format: 'rgba32float', bytes: 16 },
  101: { format: 'rg32uint', bytes: 8 },
  107: { format: 'rgba32uint', bytes: 16 },
};

// Parses `buffer` (an ArrayBuffer holding the file `name`): the format,
// size, layers, every level's bytes (level 0 first) and the key/value
// pairs. Throws an Error that names the file and what is wrong.
export function parseKtx2(buffer, name) {
  const fail = (msg) => { throw new Error(`${name}: ${msg}`); };
  const bytes = new Uint8Array(buffer);
  if (bytes.length < 80 || IDENTIFIER.some((b, i) => bytes[i] !== b)) fail('not a KTX2 file');
  const view = new DataView(buffer);
  const u32 = (o) => view.getUint32(o, true);
  const u64 = (o) => Number(view.getBigUint64(o, true));
  const vkFormat = u32(12);
  const fmt = FORMATS[vkFormat];
  if (!fmt) fail(`vkFormat ${vkFormat} is not one fiberlod stores (97, 109 or 101)`);
  const width = u32(20), height = Math.max(1, u32(24));
  const layers = Math.max(1, u32(32));
  if (u32(28) > 1 || u32(36) !== 1) fail('not a 2D array texture');
  const levelCount = Math.max(1, u32(40));
  if (u32(44) !== 0) fail('supercompressed files are not read');
  const kvdOffset = u32(56), kvdLength = u32(60);
  const levels = [];
  for (let i = 0; i < levelCount; i++) {
    const offset = u64(80 + 24 * i), length = u64(88 + 24 * i);
    const w = Math.max(1, width >> i), h = Math.max(1, height >> i);
    const expected = w * h * layers * fmt.bytes;
    if (length !== expected) fail(`level ${i} holds ${length} bytes; its size needs ${expected}`);
    if (offset + length > bytes.length) fail(`level ${i} runs past the end of the file`);
    levels.push(new Uint8Array(buffer, offset, length));
  }
  const keyValues = {};
  const decoder = new TextDecoder();
  for (let at = kvdOffset; at < kvdOffset + kvdLength;) {
    const n = u32(at);
    const entry = bytes.subarray(at + 4, at + 4 + n);
    const nul = entry.indexOf(0);
    if (nul < 0) fail('a key/value entry without a key');
    keyValues[decoder.decode(entry.subarray(0, nul))] = entry.subarray(nul + 1);
    at += 4 + Math.ceil(n / 4) * 4;
  }
  return { vkFormat, format: fmt.format, texelBytes: fmt.bytes, width, height, layers, levels, keyValues };
}

// The layout description of a parsed file, refusing a missing key or a
// version other than LAYOUT_VERSION.
export function layoutOf(ktx, name) {
  const raw = ktx.keyValues[LAYOUT_KEY];
  if (!raw) throw new Error(`${name}: no '${LAYOUT_KEY}' key: not a fiberlod export`);
  let text = new TextDecoder().decode(raw);
  if (text.endsWith('\0')) text = text.slice(0, -1);
  const layout = JSON.parse(text);
  if (layout.version !== LAYOUT_VERSION) {
    throw new Error(`${name}: '${LAYOUT_KEY}' names layer layout version ${layout.version}; this page reads version ${LAYOUT_VERSION}`);
  }
  return layout;
}

// Uploads a parsed file as a GPUTexture (2D array when it has layers).
export function uploadKtx2(device, ktx, label) {
  const texture = device.createTexture({
    label,
    size: [ktx.width, ktx.height, ktx.layers],
    mipLevelCount: ktx.levels.length,
    format: ktx.format,
    usage: GPUTextureUsage.TEXTURE_BINDING | GPUTextureUsage.COPY_DST,
  });
  ktx.levels.forEach((data, i) => {
    const w = Math.max(1, ktx.width >> i), h = Math.max(1, ktx.height >> i);
    device.queue.writeTexture(
      { texture, mipLevel: i },
      data,
      { bytesPerRow: w * ktx.texelBytes, rowsPerImage: h },
      [w, h, ktx.layers],
    );
  });
  return texture;
}
