//! `fiberlod export` as an engine uses it: the folder's KTX2 files are
//! parsed with the `ktx2` crate, the textures, sampler and uniforms are
//! made as `manifest.json` says, and plane-persp is drawn with the
//! exported `fiberlod.wgsl` and the WebGPU page's vertex and fragment
//! stages (`page.wgsl`), through wgpu alone: none of the renderer's
//! pipeline code. The image must be `fiberlod render`'s.

mod common;

use common::{fails, stdout, Tmp};
use fiberlod::image::Image;
use fiberlod_scene::scene_file::SceneFile;
use serde_json::Value;
use std::path::Path;
use wgpu::util::DeviceExt;

const SCENES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes");

/// The engine side: the WebGPU page's own stages (`examples/webgpu/
/// page.wgsl`, what an engine writes around the library: a vertex stage and
/// a fragment stage that shades all the lights with one
/// `fiberlod_shade_lights` call), group 1.
const ENGINE_WGSL: &str = include_str!("../../../examples/webgpu/page.wgsl");

fn vk_format(v: u64) -> wgpu::TextureFormat {
    match v {
        97 => wgpu::TextureFormat::Rgba16Float,
        109 => wgpu::TextureFormat::Rgba32Float,
        101 => wgpu::TextureFormat::Rg32Uint,
        107 => wgpu::TextureFormat::Rgba32Uint,
        _ => panic!("the manifest names vkFormat {v}, which this engine does not load"),
    }
}

/// A KTX2 file as a wgpu texture, every level uploaded as the file holds it.
fn load_ktx2(device: &wgpu::Device, queue: &wgpu::Queue, path: &Path, entry: &Value) -> wgpu::Texture {
    let bytes = std::fs::read(path).unwrap();
    let r = ktx2::Reader::new(&bytes[..]).unwrap();
    let h = r.header();
    let format = vk_format(u64::from(h.format.unwrap().value()));
    assert_eq!(u64::from(h.format.unwrap().value()), entry["vk_format"].as_u64().unwrap());
    let layers = h.layer_count.max(1);
    assert_eq!(u64::from(layers), entry["layers"].as_u64().unwrap());
    let texel = format.block_copy_size(None).unwrap();
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(entry["file"].as_str().unwrap()),
        size: wgpu::Extent3d { width: h.pixel_width, height: h.pixel_height, depth_or_array_layers: layers },
        mip_level_count: h.level_count,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (i, level) in r.levels().enumerate() {
        let (w, hh) = ((h.pixel_width >> i).max(1), (h.pixel_height >> i).max(1));
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: i as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            level.data,
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(texel * w), rows_per_image: Some(hh) },
            wgpu::Extent3d { width: w, height: hh, depth_or_array_layers: layers },
        );
    }
    texture
}

fn filter(s: &Value) -> wgpu::FilterMode {
    match s.as_str().unwrap() {
        "linear" => wgpu::FilterMode::Linear,
        "nearest" => wgpu::FilterMode::Nearest,
        other => panic!("filter {other}"),
    }
}

/// Draws the scene file `scene` at `size` from the export in `dir` as an engine would.
fn engine_render(dir: &Path, scene: &Path, size: (u32, u32)) -> Image {
    let manifest: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    let library = std::fs::read_to_string(dir.join(manifest["shader"]["files"]["wgsl"].as_str().unwrap())).unwrap();
    let gpu = fiberlod_wgpu::Gpu::new().unwrap();
    let (device, queue) = (&gpu.device, &gpu.queue);
    let stats = load_ktx2(device, queue, &dir.join("fiberlod.ktx2"), &manifest["texture"]);
    let base = match manifest["base"].as_object() {
        Some(_) => load_ktx2(device, queue, &dir.join("fiberlod_base.ktx2"), &manifest["base"]),
        None => device.create_texture(&wgpu::TextureDescriptor {
            label: Some("1×1 base"),
            size: wgpu::Extent3d { width: 1, height: 1, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rg32Uint,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        }),
    };
    let s = &manifest["sampler"];
    assert_eq!(s["address_mode_u"], "repeat");
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        address_mode_u: wgpu::AddressMode::Repeat,
        address_mode_v: wgpu::AddressMode::Repeat,
        mag_filter: filter(&s["mag_filter"]),
        min_filter: filter(&s["min_filter"]),
        mipmap_filter: match s["mipmap_filter"].as_str().unwrap() {
            "linear" => wgpu::MipmapFilterMode::Linear,
            _ => wgpu::MipmapFilterMode::Nearest,
        },
        ..Default::default()
    });
    let floats: Vec<f32> =
        manifest["uniforms"]["f32"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap() as f32).collect();
    assert_eq!(floats.len() * 4, manifest["uniforms"]["bytes"].as_u64().unwrap() as usize);
    let ubuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("fiberlod uniforms"),
        contents: bytemuck::cast_slice(&floats),
        usage: wgpu::BufferUsages::UNIFORM,
    });

    let scene = SceneFile::load(scene).unwrap();
    let mesh = scene.mesh().unwrap();
    let (eye, _, _) = scene.camera.frame();
    // `PageUniforms`: view_proj, eye, MAX_LIGHTS × `FiberlodLight` (pos_or_dir,
    // radiance, axis, cone), n_lights, 3 × padding.
    let max = fiberlod_wgpu::uniforms::MAX_LIGHTS;
    let mut camera: Vec<f32> = scene.camera.view_proj(size.0 as f32 / size.1 as f32).to_cols_array().to_vec();
    camera.extend([eye.x, eye.y, eye.z, 1.0]);
    for i in 0..max {
        let l = scene.lights.get(i).map(fiberlod_wgpu::passes::mesh::gpu_light);
        camera.extend(l.map(bytemuck::cast::<_, [f32; 16]>).unwrap_or([0.0; 16]));
    }
    camera.extend([f32::from_bits(scene.lights.len() as u32), 0.0, 0.0, 0.0]);
    assert_eq!(camera.len() * 4, 80 + 64 * max + 16);
    let cbuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("engine camera"),
        contents: bytemuck::cast_slice(&camera),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let vertices: Vec<f32> = mesh
        .vertices
        .iter()
        .flat_map(|v| v.position.into_iter().chain(v.uv).chain(v.tangent).chain(v.bitangent).chain(v.normal))
        .collect();
    let vbuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("plane"),
        contents: bytemuck::cast_slice(&vertices),
        usage: wgpu::BufferUsages::VERTEX,
    });
    let ibuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("plane indices"),
        contents: bytemuck::cast_slice(&mesh.indices),
        usage: wgpu::BufferUsages::INDEX,
    });

    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("engine + fiberlod.wgsl"),
        source: wgpu::ShaderSource::Wgsl(format!("{library}\n{ENGINE_WGSL}").into()),
    });
    let target_format = wgpu::TextureFormat::Rgba32Float;
    let attributes =
        wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x2, 2 => Float32x3, 3 => Float32x3, 4 => Float32x3];
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("engine"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("page_vs"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: 14 * 4,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &attributes,
            })],
        },
        primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: wgpu::TextureFormat::Depth32Float,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("page_fs"),
            compilation_options: Default::default(),
            targets: &[Some(target_format.into())],
        }),
        multiview_mask: None,
        cache: None,
    });
    let view = |t: &wgpu::Texture, d: wgpu::TextureViewDimension| {
        t.create_view(&wgpu::TextureViewDescriptor { dimension: Some(d), ..Default::default() })
    };
    let (stats_view, base_view) =
        (view(&stats, wgpu::TextureViewDimension::D2Array), view(&base, wgpu::TextureViewDimension::D2));
    let group0 = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("fiberlod"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: ubuf.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&stats_view) },
            wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(&sampler) },
            wgpu::BindGroupEntry { binding: 3, resource: wgpu::BindingResource::TextureView(&base_view) },
        ],
    });
    let group1 = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("engine"),
        layout: &pipeline.get_bind_group_layout(1),
        entries: &[wgpu::BindGroupEntry { binding: 0, resource: cbuf.as_entire_binding() }],
    });
    let extent = wgpu::Extent3d { width: size.0, height: size.1, depth_or_array_layers: 1 };
    let target = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("engine target"),
        size: extent,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: target_format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let depth = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("engine depth"),
        size: extent,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Depth32Float,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    });
    let (tv, dv) = (target.create_view(&Default::default()), depth.create_view(&Default::default()));
    let row = (size.0 * 16).div_ceil(256) * 256;
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: u64::from(row * size.1),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut enc = device.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("engine"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &tv,
                resolve_target: None,
                depth_slice: None,
                ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::BLACK), store: wgpu::StoreOp::Store },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &dv,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &group0, &[]);
        pass.set_bind_group(1, &group1, &[]);
        pass.set_vertex_buffer(0, vbuf.slice(..));
        pass.set_index_buffer(ibuf.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..mesh.indices.len() as u32, 0, 0..1);
    }
    enc.copy_texture_to_buffer(
        target.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &readback,
            layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(row), rows_per_image: Some(size.1) },
        },
        extent,
    );
    queue.submit([enc.finish()]);
    let slice = readback.slice(..);
    slice.map_async(wgpu::MapMode::Read, |r| r.unwrap());
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let data = slice.get_mapped_range().unwrap();
    let mut img = Image::new(size.0, size.1);
    for y in 0..size.1 {
        let line: &[f32] = bytemuck::cast_slice(&data[(y * row) as usize..(y * row + size.0 * 16) as usize]);
        for x in 0..size.0 {
            let p = &line[(x * 4) as usize..];
            img.set(x, y, glam::Vec3::new(p[0], p[1], p[2]));
        }
    }
    img
}

/// The export of a scene, drawn through the exported WGSL alone, is
/// `fiberlod render`'s image within relative MSE 1e-5: f32 arithmetic on
/// the same device in the same order, for one light (plane-persp, in the
/// compact layout vmf uses and in the full layout with a baseline), the
/// dress's two and plane-lights' eight directional, point and spot lights
/// (the page's one `fiberlod_shade_lights` call reads the statistics once
/// and sums the lights as the renderer's pass does); measured 0 in every
/// case on lavapipe. A coloured twill
/// (`pattern --wif`, red warp and blue weft; `twill`) too, in both layouts:
/// the colour layers and the compact layout's `rgba32uint` level 0.
#[test]
fn exported_wgsl_renders_what_render_renders() {
    let tmp = Tmp::new("export-render");
    let wif = "[WIF]\nVersion=1.1\n[CONTENTS]\nCOLOR PALETTE=yes\nWEAVING=yes\nWARP=yes\nWEFT=yes\nTHREADING=yes\n\
               TIEUP=yes\nTREADLING=yes\nCOLOR TABLE=yes\n[COLOR PALETTE]\nEntries=2\nRange=0,255\n\
               [COLOR TABLE]\n1=200,30,20\n2=20,40,210\n[WEAVING]\nShafts=4\nTreadles=4\n[WARP]\nThreads=4\n\
               Color=1\n[WEFT]\nThreads=4\nColor=2\n[THREADING]\n1=1\n2=2\n3=3\n4=4\n[TIEUP]\n1=1,2\n2=2,3\n\
               3=3,4\n4=4,1\n[TREADLING]\n1=1\n2=2\n3=3\n4=4\n";
    std::fs::write(tmp.path("twill.wif"), wif).unwrap();
    let out = tmp.run(&["pattern", "--wif", "twill.wif", "--resolution", "64", "-o", "twill.png"]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let persp = std::fs::read_to_string(format!("{SCENES}/plane-persp.toml")).unwrap();
    let map = format!("{:?}", tmp.path("twill.png").to_str().unwrap());
    std::fs::write(
        tmp.path("twill.toml"),
        persp.replace("\"builtin:knit\"", &map).replace("tiles = 160", "tiles = 40"),
    )
    .unwrap();
    for (scene, method, layout, (w, h)) in [
        ("plane-persp", "vmf", "compact", (320, 180)),
        ("plane-persp", "moments", "full", (320, 180)),
        ("dress", "vmf", "compact", (200, 200)),
        ("plane-lights", "vmf", "compact", (320, 180)),
        ("plane-lights", "moments", "full", (320, 180)),
        ("twill", "vmf", "compact", (160, 90)),
        ("twill", "naive", "full", (160, 90)),
    ] {
        let path = match scene {
            "twill" => tmp.path("twill.toml").to_str().unwrap().to_string(),
            _ => format!("{SCENES}/{scene}.toml"),
        };
        let dir = tmp.path(&format!("export-{scene}-{method}"));
        let out = tmp.run(&["export", &path, "-o", dir.to_str().unwrap(), "--method", method, "--layout", layout]);
        assert!(out.status.success(), "{}", common::stderr(&out));
        assert!(stdout(&out).contains(&format!("{layout} layout")), "{}", stdout(&out));
        let exr = tmp.path(&format!("render-{scene}-{method}.exr"));
        let size = format!("{w}x{h}");
        let out = tmp.run(&[
            "render",
            &path,
            "--method",
            method,
            "--layout",
            layout,
            "--size",
            &size,
            "-o",
            exr.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{}", common::stderr(&out));
        let reference = Image::load_exr(&exr).unwrap();
        let engine = engine_render(&dir, Path::new(&path), (w, h));
        let e = fiberlod::metrics::rel_mse(&engine, &reference).unwrap();
        let lit = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| reference.get(x, y).max_element() > 1e-3)
            .count();
        assert!(lit > (w * h / 10) as usize, "{scene}: the reference image is mostly black");
        assert!(e <= 1e-5, "{scene} {method} ({layout}): relative MSE {e:e} against fiberlod render");
        common::say(&format!("export {scene} {method} ({layout}): relative MSE {e:e} against fiberlod render"));
    }
}

/// The folder holds every file the manifest names, the KTX2 files are the
/// bake's levels bit for bit (`fiberlod_wgpu::export::read_texture`
/// against the upload bytes of the same bake), and bad input is refused
/// before anything is written.
#[test]
fn export_writes_the_folder_and_refuses_bad_input() {
    let tmp = Tmp::new("export-files");
    let dir = tmp.path("knit");
    let out = tmp.run(&["export", "builtin:knit", "-o", "knit", "-k", "8", "--layout", "full"]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    for f in [
        "fiberlod.ktx2",
        "manifest.json",
        "README.md",
        "shaders/fiberlod.wgsl",
        "shaders/fiberlod.glsl",
        "shaders/fiberlod.hlsl",
        "shaders/fiberlod.metal",
        "shaders/fiberlod.spv",
        "fiberlod-files.txt",
    ] {
        assert!(dir.join(f).is_file(), "{f} is missing");
    }
    assert!(!dir.join("fiberlod_base.ktx2").exists(), "the full layout has no base texture");
    let manifest: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["bake"]["k"], 8);
    assert_eq!(manifest["layers"].as_array().unwrap().len() as u64, manifest["texture"]["layers"].as_u64().unwrap());
    assert_eq!(manifest["shader"]["overrides"]["K"], 8.0);

    let map = fiberlod_scene::texture::load_map("builtin:knit").unwrap();
    let bake = fiberlod::Bake::new(&map, fiberlod::Method::Vmf.bake_options(8, 1)).unwrap();
    let (t, layout) = fiberlod_wgpu::export::read_texture(&dir.join("fiberlod.ktx2")).unwrap();
    let levels = fiberlod_wgpu::bake_texture::stats_level_bytes(&bake, Default::default(), Default::default());
    assert_eq!(t.levels, levels, "the KTX2 levels are the bake's upload bytes");
    assert_eq!(layout["k"], 8);

    // An earlier export is replaced; a folder of other files is refused, untouched.
    let again = tmp.run(&["export", "builtin:knit", "-o", "knit", "-k", "4"]);
    assert!(again.status.success(), "{}", common::stderr(&again));
    std::fs::create_dir_all(tmp.path("mine")).unwrap();
    std::fs::write(tmp.path("mine/notes.txt"), "keep").unwrap();
    fails(&tmp, &["export", "builtin:knit", "-o", "mine"], &["mine: holds notes.txt and no fiberlod-files.txt"]);
    assert_eq!(std::fs::read_to_string(tmp.path("mine/notes.txt")).unwrap(), "keep");
    fails(&tmp, &["export", "builtin:knit", "-o", "x", "-k", "0"], &["-k", "K = 0"]);
    fails(&tmp, &["export", "nope.png", "-o", "x"], &["nope.png"]);
    fails(&tmp, &["export", "builtin:knit", "-o", "x", "--taps", "3"], &["--taps 3"]);
    fails(&tmp, &["export", "builtin:knit", "-o", "x", "--method", "nope"], &["nope"]);
    assert!(!tmp.path("x").exists(), "nothing is written for bad input");
    let bake_file = tmp.path("k.flbake");
    assert!(tmp.run(&["bake", "builtin:plain", "-k", "4", "-o", bake_file.to_str().unwrap()]).status.success());
    fails(&tmp, &["export", "k.flbake", "-o", "x", "-k", "8"], &["-k", "exported as baked"]);
    let ok = tmp.run(&["export", "k.flbake", "-o", "plain"]);
    assert!(ok.status.success(), "{}", common::stderr(&ok));

    // A scene's map is baked as `fiberlod render` bakes it: its K and cluster mode.
    let scene = std::fs::read_to_string(format!("{SCENES}/plane-persp.toml"))
        .unwrap()
        .replace("k = 16", "k = 6\nclusters = \"fixed\"");
    std::fs::write(tmp.path("fixed.toml"), scene).unwrap();
    let ok = tmp.run(&["export", "fixed.toml", "-o", "fixed"]);
    assert!(ok.status.success(), "{}", common::stderr(&ok));
    let m: Value = serde_json::from_str(&std::fs::read_to_string(tmp.path("fixed/manifest.json")).unwrap()).unwrap();
    assert_eq!((m["bake"]["k"].as_u64(), m["bake"]["clusters"].as_str()), (Some(6), Some("fixed")));
    fails(&tmp, &["export", "fixed.toml", "-o", "x", "--seed", "2"], &["--seed", "fixed.toml", "scene"]);

    // A file of another layout version is refused, by name.
    let mut bytes = std::fs::read(dir.join("fiberlod.ktx2")).unwrap();
    let key = b"\"version\":1";
    let at = bytes.windows(key.len()).position(|w| w == key).expect("the layout key");
    bytes[at + key.len() - 1] = b'7';
    let bad = tmp.path("v7.ktx2");
    std::fs::write(&bad, &bytes).unwrap();
    let e = fiberlod_wgpu::export::read_texture(&bad).unwrap_err().to_string();
    assert!(e.contains("v7.ktx2") && e.contains("version 7"), "{e}");

    // `fiberlod inspect` reads what the export wrote (here K = 4, compact):
    // the format, the layers with the manifest's channel names, no value
    // that is not finite; a NaN put into a level is found at its texel.
    let m: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    let layers = m["texture"]["layers"].as_u64().unwrap();
    let text = common::stdout(&common::succeeds(&tmp, &["inspect", "knit/fiberlod.ktx2"]));
    for needle in [
        "rgba16float (vkFormat 97)".to_string(),
        format!("{layers} layers"),
        "non-finite      none".into(),
        "E[c t.x 1_3], E[c t.y 1_3], E[c t.z 1_3], E[c 1_3]".into(),
        "\"k\":4".into(),
    ] {
        assert!(text.contains(&needle), "{needle:?} not in:\n{text}");
    }
    assert_eq!(
        text.lines().filter(|l| l.trim_start().starts_with(|c: char| c.is_ascii_digit())).count() as u64,
        layers
    );
    let text = common::stdout(&common::succeeds(&tmp, &["inspect", "knit/fiberlod_base.ktx2"]));
    assert!(text.contains("rg32uint (vkFormat 101)") && text.contains("packed"), "{text}");
    let (mut t, _) = fiberlod_wgpu::export::read_texture(&dir.join("fiberlod.ktx2")).unwrap();
    let w = t.width as usize;
    // Layer 2, level 1, texel (3, 1), channel y: f16 NaN.
    let at = ((2 * (w / 2) * (w / 2) + w / 2 + 3) * 4 + 1) * 2;
    t.levels[1][at..at + 2].copy_from_slice(&half_nan());
    std::fs::write(tmp.path("nan.ktx2"), fiberlod_wgpu::export::ktx2::write(&t, "test")).unwrap();
    let text = common::stdout(&common::succeeds(&tmp, &["inspect", "nan.ktx2"]));
    assert!(text.contains("non-finite      1 channel value (its layer below)"), "{text}");
    let line = text.lines().find(|l| l.trim_start().starts_with("2 ")).unwrap();
    assert!(line.contains("(1 non-finite; first at level 1, texel (3, 1))"), "{line}");
    fails(&tmp, &["inspect", "v7.ktx2"], &["v7.ktx2", "version 7"]);
}

/// An f16 quiet NaN, little-endian.
fn half_nan() -> [u8; 2] {
    0x7e00u16.to_le_bytes()
}
