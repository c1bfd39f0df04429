// The fiberlod WebGPU demo: loads an export folder (`export/`: manifest,
// KTX2 textures, the WGSL library) and the demo scenes (`scenes/`), and
// draws them with orbit controls, a method selector and a split view. No
// framework, no bundler, no build step.
//
// Test mode (`?test=SCENE&method=M&size=WxH&report=/path`): draws SCENE once
// at the scene file's camera into an rgba32float target and POSTs
// {status, adapter, errors, width, height, rgba (base64 Float32Array)} to
// `report`. `&shot=/path` POSTs a PNG of the interactive page instead.

import { parseKtx2, layoutOf, uploadKtx2 } from './ktx2.js';
import { Orbit } from './orbit.js';

const METHODS = ['naive', 'toksvig', 'moments', 'vmf-paper', 'vmf'];
const HDR = 'rgba32float';
const DEPTH = 'depth32float';
const errors = [];
const params = new URLSearchParams(location.search);

window.addEventListener('error', (e) => errors.push(`script error: ${e.message} (${e.filename}:${e.lineno})`));
window.addEventListener('unhandledrejection', (e) => errors.push(`unhandled rejection: ${describe(e.reason)}`));
const consoleError = console.error.bind(console);
const describe = (x) => (x && x.message !== undefined ? `${x.name}: ${x.message}` : String(x));
console.error = (...a) => { const text = a.map(describe).join(' '); errors.push(text); consoleError(text); };

const status = (text) => { document.getElementById('status').textContent = text; };

async function fetchOk(url, kind) {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status} (is this an export folder made with --web?)`);
  return kind === 'json' ? r.json() : kind === 'text' ? r.text() : r.arrayBuffer();
}

// Everything the page draws with: the device, the export's textures and
// library, the scenes, and the pipelines per method.
class Demo {
  static async create() {
    if (!navigator.gpu) throw new Error('this browser has no WebGPU (Chromium: --enable-unsafe-webgpu)');
    const adapter = await navigator.gpu.requestAdapter();
    if (!adapter) throw new Error('no WebGPU adapter');
    const device = await adapter.requestDevice();
    device.addEventListener('uncapturederror', (e) => errors.push(`WebGPU: ${e.error.message}`));
    const d = new Demo(device, adapter);
    await d.load();
    return d;
  }

  constructor(device, adapter) {
    this.device = device;
    this.adapterName = adapter.info ? `${adapter.info.vendor} ${adapter.info.architecture} ${adapter.info.description}`.trim() : 'unknown';
    this.pipelines = new Map();
    this.meshes = new Map();
  }

  async load() {
    const dev = this.device;
    this.manifest = await fetchOk('export/manifest.json', 'json');
    const m = this.manifest;
    const library = await fetchOk(`export/${m.shader.files.wgsl}`, 'text');
    const page = await fetchOk('page.wgsl', 'text');
    const display = await fetchOk('display.wgsl', 'text');
    const stats = parseKtx2(await fetchOk(`export/${m.texture.file}`), m.texture.file);
    layoutOf(stats, m.texture.file);
    this.stats = uploadKtx2(dev, stats, 'fiberlod stats');
    if (m.base) {
      const base = parseKtx2(await fetchOk(`export/${m.base.file}`), m.base.file);
      layoutOf(base, m.base.file);
      this.base = uploadKtx2(dev, base, 'fiberlod base');
    } else {
      this.base = dev.createTexture({ size: [1, 1], format: 'rg32uint', usage: GPUTextureUsage.TEXTURE_BINDING });
    }
    const s = m.sampler;
    this.sampler = dev.createSampler({
      addressModeU: s.address_mode_u.replaceAll('_', '-'), addressModeV: s.address_mode_v.replaceAll('_', '-'),
      magFilter: s.mag_filter, minFilter: s.min_filter, mipmapFilter: s.mipmap_filter,
    });
    this.uniforms = dev.createBuffer({ size: m.uniforms.bytes, usage: GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST });
    dev.queue.writeBuffer(this.uniforms, 0, new Float32Array(m.uniforms.f32));
    dev.pushErrorScope('validation');
    this.module = dev.createShaderModule({ label: 'fiberlod.wgsl + page.wgsl', code: `${library}\n${page}` });
    this.displayModule = dev.createShaderModule({ label: 'display.wgsl', code: display });
    const e = await dev.popErrorScope();
    if (e) throw new Error(`the page's shaders: ${e.message}`);
    const F = GPUShaderStage.FRAGMENT, V = GPUShaderStage.VERTEX;
    this.libraryLayout = dev.createBindGroupLayout({
      entries: [
        { binding: 0, visibility: F, buffer: {} },
        { binding: 1, visibility: F, texture: { sampleType: 'float', viewDimension: '2d-array' } },
        { binding: 2, visibility: F, sampler: { type: 'filtering' } },
        { binding: 3, visibility: F, texture: { sampleType: 'uint' } },
      ],
    });
    this.pageLayout = dev.createBindGroupLayout({ entries: [{ binding: 0, visibility: V | F, buffer: {} }] });
    this.libraryGroup = dev.createBindGroup({
      layout: this.libraryLayout,
      entries: [
        { binding: 0, resource: { buffer: this.uniforms } },
        { binding: 1, resource: this.stats.createView({ dimension: '2d-array' }) },
        { binding: 2, resource: this.sampler },
        { binding: 3, resource: this.base.createView() },
      ],
    });
    // `PageUniforms` (page.wgsl): view_proj, eye, MAX_LIGHTS × FiberlodLight, n_lights, padding.
    this.maxLights = m.shader.max_lights;
    this.pageBytes = 4 * (20 + 16 * this.maxLights + 4);
    this.pageUniforms = dev.createBuffer({ size: this.pageBytes, usage: GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST });
    this.pageGroup = dev.createBindGroup({ layout: this.pageLayout, entries: [{ binding: 0, resource: { buffer: this.pageUniforms } }] });
    this.layout = dev.createPipelineLayout({ bindGroupLayouts: [this.libraryLayout, this.pageLayout] });
    const index = await fetchOk('scenes/index.json', 'json');
    this.sceneNames = index.scenes;
  }

  // The method's pipeline (its id as the library's METHOD override).
  pipeline(method) {
    if (!this.pipelines.has(method)) {
      const id = METHODS.indexOf(method);
      if (id < 0) throw new Error(`unknown method '${method}' (expected ${METHODS.join(', ')})`);
      const attributes = [3, 2, 3, 3, 3].reduce((acc, n, i) => {
        acc.list.push({ shaderLocation: i, offset: acc.offset, format: n === 2 ? 'float32x2' : 'float32x3' });
        acc.offset += 4 * n;
        return acc;
      }, { list: [], offset: 0 }).list;
      this.pipelines.set(method, this.device.createRenderPipeline({
        label: method,
        layout: this.layout,
        vertex: { module: this.module, entryPoint: 'page_vs', buffers: [{ arrayStride: 56, attributes }] },
        fragment: { module: this.module, entryPoint: 'page_fs', targets: [{ format: HDR }], constants: { METHOD: id } },
        primitive: { topology: 'triangle-list', cullMode: 'none' },
        depthStencil: { format: DEPTH, depthWriteEnabled: true, depthCompare: 'less' },
      }));
    }
    return this.pipelines.get(method);
  }

  async scene(name) {
    if (!this.meshes.has(name)) {
      const meta = await fetchOk(`scenes/${name}.json`, 'json');
      const bin = await fetchOk(meta.mesh);
      const vbytes = meta.vertices * 56;
      const vertices = this.device.createBuffer({ size: vbytes, usage: GPUBufferUsage.VERTEX | GPUBufferUsage.COPY_DST });
      this.device.queue.writeBuffer(vertices, 0, bin, 0, vbytes);
      const indices = this.device.createBuffer({ size: meta.indices * 4, usage: GPUBufferUsage.INDEX | GPUBufferUsage.COPY_DST });
      this.device.queue.writeBuffer(indices, 0, bin, vbytes, meta.indices * 4);
      this.meshes.set(name, { meta, vertices, indices });
    }
    return this.meshes.get(name);
  }

  targets(width, height) {
    if (!this.hdr || this.hdr.width !== width || this.hdr.height !== height) {
      this.hdr = this.device.createTexture({
        size: [width, height], format: HDR,
        usage: GPUTextureUsage.RENDER_ATTACHMENT | GPUTextureUsage.TEXTURE_BINDING | GPUTextureUsage.COPY_SRC,
      });
      this.depth = this.device.createTexture({ size: [width, height], format: DEPTH, usage: GPUTextureUsage.RENDER_ATTACHMENT });
    }
  }

  // Draws `scene` into the HDR target: `left` everywhere, or `left` left of
  // `divider` and `right` from it.
  draw(encoder, scene, orbit, width, height, left, right, divider) {
    this.targets(width, height);
    const u = new ArrayBuffer(this.pageBytes);
    const f = new Float32Array(u), w = new Uint32Array(u);
    f.set(orbit.viewProj(width / height), 0);
    f.set([...orbit.eye(), 1], 16);
    // `FiberlodLight`: pos_or_dir, radiance, axis, cone (16 floats each).
    scene.meta.lights.slice(0, this.maxLights).forEach((l, i) => {
      const at = 20 + 16 * i;
      f.set(l.pos_or_dir, at);
      f.set([...l.radiance, 0], at + 4);
      f.set(l.axis, at + 8);
      f.set(l.cone, at + 12);
    });
    w[20 + 16 * this.maxLights] = Math.min(scene.meta.lights.length, this.maxLights);
    this.device.queue.writeBuffer(this.pageUniforms, 0, u);
    const pass = encoder.beginRenderPass({
      colorAttachments: [{ view: this.hdr.createView(), loadOp: 'clear', storeOp: 'store', clearValue: [0, 0, 0, 0] }],
      depthStencilAttachment: { view: this.depth.createView(), depthLoadOp: 'clear', depthStoreOp: 'store', depthClearValue: 1 },
    });
    pass.setBindGroup(0, this.libraryGroup);
    pass.setBindGroup(1, this.pageGroup);
    pass.setVertexBuffer(0, scene.vertices);
    pass.setIndexBuffer(scene.indices, 'uint32');
    const halves = right ? [[left, 0, Math.round(divider)], [right, Math.round(divider), width]] : [[left, 0, width]];
    for (const [method, x0, x1] of halves) {
      if (x1 <= x0) continue;
      pass.setScissorRect(x0, 0, x1 - x0, height);
      pass.setPipeline(this.pipeline(method));
      pass.drawIndexed(scene.meta.indices);
    }
    pass.end();
  }

  // The HDR target's linear RGBA, read back.
  async readback(width, height) {
    const row = Math.ceil(width * 16 / 256) * 256;
    const buffer = this.device.createBuffer({ size: row * height, usage: GPUBufferUsage.COPY_DST | GPUBufferUsage.MAP_READ });
    const enc = this.device.createCommandEncoder();
    enc.copyTextureToBuffer({ texture: this.hdr }, { buffer, bytesPerRow: row }, [width, height]);
    this.device.queue.submit([enc.finish()]);
    await buffer.mapAsync(GPUMapMode.READ);
    const mapped = new Uint8Array(buffer.getMappedRange());
    const out = new Float32Array(width * height * 4);
    for (let y = 0; y < height; y++) out.set(new Float32Array(mapped.slice(y * row, y * row + width * 16).buffer), y * width * 4);
    buffer.unmap();
    return out;
  }
}

// Exposure as `fiberlod render` picks it: 0.7 over the 99th-percentile luminance.
function autoExposure(rgba) {
  const lum = [];
  for (let i = 0; i < rgba.length; i += 4) lum.push(Math.max(0, 0.2126 * rgba[i] + 0.7152 * rgba[i + 1] + 0.0722 * rgba[i + 2]));
  lum.sort((a, b) => a - b);
  const p99 = lum[Math.min(lum.length - 1, Math.floor(0.99 * lum.length))];
  return p99 > 0 ? 0.7 / p99 : 1;
}

function base64(bytes) {
  let s = '';
  for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
  return btoa(s);
}

async function report(url, body) {
  await fetch(url, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
}

async function testMode() {
  const url = params.get('report') || '/result';
  try {
    const demo = await Demo.create();
    const scene = await demo.scene(params.get('test'));
    const [width, height] = (params.get('size') || '320x180').split('x').map(Number);
    const method = params.get('method') || 'vmf';
    const enc = demo.device.createCommandEncoder();
    demo.draw(enc, scene, new Orbit(scene.meta.camera), width, height, method, null, 0);
    demo.device.queue.submit([enc.finish()]);
    const rgba = await demo.readback(width, height);
    await demo.device.queue.onSubmittedWorkDone();
    await report(url, { status: 'ok', adapter: demo.adapterName, errors, width, height, rgba: base64(new Uint8Array(rgba.buffer)) });
  } catch (e) {
    await report(url, { status: `error: ${e.message}`, errors });
  }
}

async function interactive() {
  const canvas = document.getElementById('view');
  const demo = await Demo.create();
  // `present=copy` draws the display pass offscreen and copies it into a 2D
  // canvas: for headless browsers, whose WebGPU canvases do not present.
  const copy = params.get('present') === 'copy';
  const context = canvas.getContext(copy ? '2d' : 'webgpu');
  const format = copy ? 'rgba8unorm' : navigator.gpu.getPreferredCanvasFormat();
  if (!copy) context.configure({ device: demo.device, format, alphaMode: 'opaque' });
  let shown = null;
  const displayPipeline = demo.device.createRenderPipeline({
    layout: 'auto',
    vertex: { module: demo.displayModule, entryPoint: 'display_vs' },
    fragment: { module: demo.displayModule, entryPoint: 'display_fs', targets: [{ format }] },
  });
  const displayUniforms = demo.device.createBuffer({ size: 16, usage: GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST });
  const ui = {
    scene: document.getElementById('scene'), left: document.getElementById('left'), right: document.getElementById('right'),
    split: document.getElementById('split'), ev: document.getElementById('ev'), info: document.getElementById('info'),
  };
  for (const name of demo.sceneNames) ui.scene.add(new Option(name, name));
  for (const sel of [ui.left, ui.right]) for (const m of METHODS) sel.add(new Option(m, m));
  ui.left.value = params.get('left') || 'vmf';
  ui.right.value = params.get('right') || 'naive';
  ui.split.checked = params.get('split') !== '0';
  ui.scene.value = params.get('scene') || demo.sceneNames[0];
  let scene = null, orbit = null, exposure = null, divider = null, dragging = false;
  // One frame at a time: a request while one is drawn draws once more after it.
  let busy = false, again = false, drawn = null;
  const firstFrame = new Promise((resolve) => { drawn = resolve; });
  const frame = async () => {
    const width = canvas.width, height = canvas.height;
    if (divider === null) divider = width / 2;
    const t0 = performance.now();
    const enc = demo.device.createCommandEncoder();
    demo.draw(enc, scene, orbit, width, height, ui.left.value, ui.split.checked ? ui.right.value : null, divider);
    if (exposure === null) {
      demo.device.queue.submit([enc.finish()]);
      exposure = autoExposure(await demo.readback(width, height));
      return frame();
    }
    // The frame's bind group reads the HDR target drawn above.
    const ev = Number(ui.ev.value);
    demo.device.queue.writeBuffer(displayUniforms, 0, new Float32Array([exposure * 2 ** ev, ui.split.checked ? divider : -1, 0, 0]));
    const group = demo.device.createBindGroup({
      layout: displayPipeline.getBindGroupLayout(0),
      entries: [{ binding: 0, resource: { buffer: displayUniforms } }, { binding: 1, resource: demo.hdr.createView() }],
    });
    if (copy && (!shown || shown.width !== width || shown.height !== height)) {
      shown = demo.device.createTexture({ size: [width, height], format, usage: GPUTextureUsage.RENDER_ATTACHMENT | GPUTextureUsage.COPY_SRC });
    }
    const view = copy ? shown.createView() : context.getCurrentTexture().createView();
    const pass = enc.beginRenderPass({ colorAttachments: [{ view, loadOp: 'clear', storeOp: 'store', clearValue: [0, 0, 0, 1] }] });
    pass.setPipeline(displayPipeline);
    pass.setBindGroup(0, group);
    pass.draw(3);
    pass.end();
    let buffer = null;
    const row = Math.ceil(width * 4 / 256) * 256;
    if (copy) {
      buffer = demo.device.createBuffer({ size: row * height, usage: GPUBufferUsage.COPY_DST | GPUBufferUsage.MAP_READ });
      enc.copyTextureToBuffer({ texture: shown }, { buffer, bytesPerRow: row }, [width, height]);
    }
    demo.device.queue.submit([enc.finish()]);
    await demo.device.queue.onSubmittedWorkDone();
    if (copy) {
      await buffer.mapAsync(GPUMapMode.READ);
      const mapped = new Uint8Array(buffer.getMappedRange());
      const pixels = new Uint8ClampedArray(width * height * 4);
      for (let y = 0; y < height; y++) pixels.set(mapped.subarray(y * row, y * row + width * 4), y * width * 4);
      buffer.unmap();
      context.putImageData(new ImageData(pixels, width, height), 0, 0);
    }
    const ms = performance.now() - t0;
    ui.info.textContent = `${demo.adapterName} · export K = ${demo.manifest.bake.k}, ${demo.manifest.layout} layout, ${demo.manifest.storage} · ${width}×${height} · ${ms.toFixed(0)} ms (CPU-measured, GPU included)`;
    if (errors.length) status(`errors: ${errors.join('; ')}`);
    drawn();
  };
  const redraw = async () => {
    if (busy) { again = true; return; }
    busy = true;
    try {
      do { again = false; await frame(); } while (again);
    } catch (e) {
      status(`error: ${e.message}`);
      console.error(e);
    } finally {
      busy = false;
    }
  };
  const load = async () => {
    scene = await demo.scene(ui.scene.value);
    if (orbit) orbit.setCamera(scene.meta.camera);
    else orbit = new Orbit(scene.meta.camera);
    exposure = null;
    redraw();
  };
  const nearDivider = (e) => ui.split.checked && Math.abs(e.offsetX * canvas.width / canvas.clientWidth - divider) < 6;
  canvas.addEventListener('pointerdown', (e) => { if (nearDivider(e)) { dragging = true; canvas.setPointerCapture(e.pointerId); } });
  canvas.addEventListener('pointermove', (e) => {
    canvas.style.cursor = dragging || nearDivider(e) ? 'ew-resize' : 'grab';
    if (dragging) { divider = Math.max(0, Math.min(canvas.width, e.offsetX * canvas.width / canvas.clientWidth)); redraw(); }
  });
  canvas.addEventListener('pointerup', () => { dragging = false; });
  for (const el of [ui.left, ui.right, ui.split, ui.ev]) el.addEventListener('input', redraw);
  ui.scene.addEventListener('input', load);
  window.addEventListener('keydown', (e) => {
    const i = '12345'.indexOf(e.key);
    if (i >= 0) { ui.left.value = METHODS[i]; redraw(); }
    if (e.key === 's' || e.key === 'S') { ui.split.checked = !ui.split.checked; redraw(); }
    if (e.key === ' ') { [ui.left.value, ui.right.value] = [ui.right.value, ui.left.value]; e.preventDefault(); redraw(); }
  });
  await load();
  // One orbit, attached once; a new scene gives it its camera.
  orbit.attach(canvas, redraw, (e) => dragging || nearDivider(e));
  status('ready: drag to orbit, wheel to zoom, R to reset; drag the divider; keys 1–5 pick the left method, S splits, Space swaps');
  if (params.get('shot')) {
    await firstFrame;
    await new Promise((resolve) => requestAnimationFrame(resolve));
    await frame();
    const blob = await new Promise((resolve) => canvas.toBlob(resolve, 'image/png'));
    await fetch(params.get('shot'), { method: 'POST', body: blob });
  }
}

if (params.get('test')) {
  testMode();
} else {
  interactive().catch((e) => { status(`error: ${e.message}`); console.error(e); });
}
