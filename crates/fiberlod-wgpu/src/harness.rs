//! Runs the WGSL functions on arrays of inputs (the compute entry points of
//! `harness.wgsl` beside this file) and reads the results back.

use crate::uniforms::HarnessUniforms;
use crate::{pass, Gpu, GpuError};
use fiberlod::bsdf::Params;
use wgpu::util::DeviceExt;

/// One dispatch of a harness entry point over `n` cases.
#[derive(Clone, Copy)]
pub struct Job<'a> {
    pub entry: &'a str,
    pub params: &'a Params,
    pub n: usize,
    /// Clusters per case (`filter_cases` only).
    pub k: usize,
    /// `vmf`'s node floor (`filter_cases` only).
    pub node_floor: f32,
    pub inputs: &'a [[f32; 4]],
    pub clusters: &'a [[f32; 4]],
    pub n_out: usize,
}

impl<'a> Job<'a> {
    /// A job of `n` cases with no clusters (every entry but `filter_cases`).
    pub fn cases(entry: &'a str, params: &'a Params, n: usize, inputs: &'a [[f32; 4]], n_out: usize) -> Job<'a> {
        Job { entry, params, n, k: 0, node_floor: 0.0, inputs, clusters: &[], n_out }
    }
}

/// The harness shader, compiled once per device, and its one layout (every
/// entry point sees all four bindings, used or not).
pub struct Harness {
    module: wgpu::ShaderModule,
    layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
}

impl Harness {
    pub fn new(gpu: &Gpu) -> Result<Harness, GpuError> {
        let module = pass::module(gpu, "harness")?;
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer { ty, has_dynamic_offset: false, min_binding_size: None },
            count: None,
        };
        let storage = |read_only| wgpu::BufferBindingType::Storage { read_only };
        let layout = gpu.device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("harness"),
            entries: &[
                entry(0, wgpu::BufferBindingType::Uniform),
                entry(1, storage(true)),
                entry(2, storage(true)),
                entry(3, storage(false)),
            ],
        });
        let pipeline_layout = gpu.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("harness"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        Ok(Harness { module, layout, pipeline_layout })
    }

    /// Runs one [`Job`]; returns its `n_out` vec4s.
    pub fn run(&self, gpu: &Gpu, job: &Job) -> Result<Vec<[f32; 4]>, GpuError> {
        let Job { entry, params, n, k, node_floor, inputs, clusters, n_out } = *job;
        let dev = &gpu.device;
        let u = HarnessUniforms {
            params: params.into(),
            n: n as u32,
            k: k as u32,
            node_floor,
            swing_sigmas: fiberlod::filter::SWING_SIGMAS,
        };
        let storage = |label: &str, data: &[[f32; 4]]| {
            // Bindings may not be empty.
            let fallback = [[0.0f32; 4]];
            let data = if data.is_empty() { &fallback[..] } else { data };
            dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::cast_slice(data),
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        let ubuf = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("uniforms"),
            contents: bytemuck::bytes_of(&u),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let ibuf = storage("inputs", inputs);
        let cbuf = storage("clusters", clusters);
        let size = (n_out.max(1) * 16) as u64;
        let obuf = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("outputs"),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let pipeline = dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry),
            layout: Some(&self.pipeline_layout),
            module: &self.module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        });
        let bind = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(entry),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: ubuf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: ibuf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: cbuf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 3, resource: obuf.as_entire_binding() },
            ],
        });
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(entry) });
        {
            let mut pass =
                enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(entry), timestamp_writes: None });
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups((n as u32).div_ceil(64).max(1), 1, 1);
        }
        enc.copy_buffer_to_buffer(&obuf, 0, &readback, 0, size);
        gpu.queue.submit([enc.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        readback.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        dev.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| GpuError::Readback(e.to_string()))?;
        rx.recv().map_err(|e| GpuError::Readback(e.to_string()))?.map_err(|e| GpuError::Readback(e.to_string()))?;
        let view = readback.slice(..).get_mapped_range().map_err(|e| GpuError::Readback(e.to_string()))?;
        let out: Vec<[f32; 4]> = bytemuck::cast_slice(&view[..n_out * 16]).to_vec();
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    //! GPU/CPU agreement on ≥ 10⁴ random inputs per function.
    //!
    //! Tolerance: 1e-4 of the value. Both sides run in `f32`; they differ in
    //! the order of operations and in the transcendental functions (the GPU's
    //! `exp`, `atan2`, `acos` against the CPU's, a few ulps each). A lobe's
    //! exponent `x²/2β²` magnifies a relative error ε in `x` into `2·(x²/2β²)·ε`,
    //! which stays below 1e-5 for every value above the floor. The floor:
    //! values below 1e-6 of the largest case are compared absolutely, since
    //! a relative error of e⁻³⁰ says nothing.
    use super::*;
    use fiberlod::bake::{Bake, BakeOptions, Channels, Stats};
    use fiberlod::bsdf::{self, Angles, Preset};
    use fiberlod::filter::{Method, Vmf, VmfOptions};
    use fiberlod::texture::{generate, Pattern, PatternParams};
    use fiberlod::{footprint, vmf};
    use glam::Vec3;

    const N: usize = 10_000;

    fn gpu() -> (Gpu, Harness) {
        let gpu = crate::device::test_gpu();
        eprintln!("GPU: {gpu}");
        let h = Harness::new(&gpu).unwrap_or_else(|e| panic!("{e}"));
        (gpu, h)
    }

    use fiberlod::rng::SplitMix64 as Rng;

    fn v4(v: Vec3, w: f32) -> [f32; 4] {
        [v.x, v.y, v.z, w]
    }

    /// Asserts every GPU value matches its CPU twin (see the module doc).
    fn assert_close(what: &str, gpu: &[f32], cpu: &[f32]) {
        let scale = cpu.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        let floor = 1e-6 * scale;
        let mut worst = (0.0f32, 0);
        for (i, (g, c)) in gpu.iter().zip(cpu).enumerate() {
            assert!(g.is_finite(), "{what}[{i}]: GPU value {g} is not finite");
            let e = (g - c).abs() / c.abs().max(floor);
            if e > worst.0 {
                worst = (e, i);
            }
        }
        eprintln!("{what}: worst relative error {:.2e} at case {}", worst.0, worst.1);
        assert!(worst.0 <= 1e-4, "{what}[{}]: GPU {} vs CPU {}", worst.1, gpu[worst.1], cpu[worst.1]);
    }

    /// The MIP kernel's texel draw and the LoD rule (`footprint.wgsl`)
    /// against `fiberlod::footprint` on 10⁴ random footprints. The draw
    /// is integer-valued: it must agree exactly, except where a coordinate
    /// lands within f32 rounding of a tap or block edge, which at these
    /// coordinates (|uv·size| < 2¹²) is a fraction ~1e-4 of the cases; the
    /// bound is 1e-3, and a disagreement may only be a neighbouring texel.
    /// The LoD agrees to 1e-4 (log2 in f32 errs by ~1e-7).
    #[test]
    fn footprint_functions_agree() {
        let (gpu, h) = gpu();
        let mut rng = Rng::new(5);
        let p = Params::default();
        let (mut inputs, mut cpu) = (Vec::new(), Vec::new());
        for _ in 0..N {
            let size = 1u32 << (rng.next_f32() * 9.0) as u32;
            let uv = glam::Vec2::new(rng.next_f32() * 8.0 - 4.0, rng.next_f32() * 8.0 - 4.0);
            let lod = rng.next_f32() * 11.0 - 1.0;
            let xi = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
            let mut d = || (rng.next_f32() * 2.0 - 1.0) * 10f32.powf(rng.next_f32() * 5.0 - 2.0);
            let (dx, dy) = (glam::Vec2::new(d(), d()), glam::Vec2::new(d(), d()));
            inputs.extend([[uv.x, uv.y, lod, size as f32], [xi[0], xi[1], xi[2], 0.0], [dx.x, dx.y, dy.x, dy.y]]);
            let (tx, ty) = footprint::mip_kernel_texel(uv, lod, size, xi);
            cpu.push((tx, ty, footprint::lod_from_derivatives(dx, dy, size), size));
        }
        let out = h.run(&gpu, &Job::cases("footprint_cases", &p, N, &inputs, N)).unwrap();
        let mut differ = 0;
        for (i, (g, &(tx, ty, lod, size))) in out.iter().zip(&cpu).enumerate() {
            if (g[0] as u32, g[1] as u32) != (tx, ty) {
                differ += 1;
                let near = |a: u32, b: u32| a.abs_diff(b) <= 1 || a.abs_diff(b) == size - 1;
                assert!(near(g[0] as u32, tx) && near(g[1] as u32, ty), "case {i}: GPU {g:?} vs CPU ({tx}, {ty})");
            }
            assert!((g[2] - lod).abs() <= 1e-4, "case {i}: LoD GPU {} vs CPU {lod}", g[2]);
        }
        eprintln!("MIP kernel draw: {differ} of {N} cases differ by one texel");
        assert!(differ as f64 <= 1e-3 * N as f64, "{differ} of {N} draws differ");
    }

    /// The footprint taps: the same UV and LoD on both sides to f32
    /// rounding (1e-5 of the UV's magnitude; the LoD exactly).
    #[test]
    fn footprint_taps_agree() {
        let (gpu, h) = gpu();
        let mut rng = Rng::new(9);
        let p = Params::default();
        let (mut inputs, mut cpu) = (Vec::new(), Vec::new());
        for _ in 0..N {
            let uv = glam::Vec2::new(rng.next_f32() * 8.0 - 4.0, rng.next_f32() * 8.0 - 4.0);
            let mut d = || (rng.next_f32() * 2.0 - 1.0) * 10f32.powf(rng.next_f32() * 4.0 - 4.0);
            let (dx, dy) = (glam::Vec2::new(d(), d()), glam::Vec2::new(d(), d()));
            let lod = rng.next_f32() * 10.0;
            let n = if rng.next_f32() < 0.25 { 1 } else { 4 };
            let s = (rng.next_f32() * 4.0) as u32 % 4;
            inputs.extend([[uv.x, uv.y, lod, (s + 8 * n) as f32], [dx.x, dx.y, dy.x, dy.y]]);
            cpu.push(footprint::tap(uv, dx, dy, lod, s, n));
        }
        let job = Job::cases("footprint_tap_cases", &p, N, &inputs, N);
        let out = h.run(&gpu, &job).unwrap();
        for (i, (g, (uv, lod))) in out.iter().zip(&cpu).enumerate() {
            let tol = 1e-5 * uv.abs().max_element().max(1.0);
            assert!((g[0] - uv.x).abs() <= tol && (g[1] - uv.y).abs() <= tol, "case {i}: GPU {g:?} vs CPU {uv}");
            assert_eq!(g[2], *lod, "case {i}: LoD");
        }
    }

    /// The shaders read the bake's layers where the upload put them: the
    /// contract's WGSL layer functions equal [`LayerLayout`]'s for every K
    /// and cluster, the colour layers' (found from the layer count) with
    /// and without covariance.
    #[test]
    fn layer_layout_agrees() {
        use fiberlod::bake::gpu_layout::LayerLayout;
        let (gpu, h) = gpu();
        let p = Params::default();
        let cases: Vec<(u32, u32, bool)> = (1..=fiberlod::bake::K_MAX as u32)
            .flat_map(|k| (0..k).flat_map(move |j| [(k, j, true), (k, j, false)]))
            .collect();
        let coloured = |k, covariance| LayerLayout { k, covariance, colour: true };
        let inputs: Vec<[f32; 4]> =
            cases.iter().map(|&(k, j, cov)| [k as f32, j as f32, coloured(k, cov).count() as f32, 0.0]).collect();
        let n = cases.len();
        let job = Job::cases("layout_cases", &p, n, &inputs, 2 * n);
        let out = h.run(&gpu, &job).unwrap();
        for (i, &(k, j, cov)) in cases.iter().enumerate() {
            let l = LayerLayout { k, covariance: true, colour: false };
            let (m2b, odd) = l.cluster_m2b(j);
            let want = [l.cluster(j) as f32, l.cluster_m2a(j) as f32, m2b as f32, if odd { 1.0 } else { 0.0 }];
            assert_eq!(out[2 * i], want, "K = {k}, cluster {j}");
            let c = coloured(k, cov);
            let want = [c.colour_mean() as f32, c.colour_cluster(j) as f32, 0.0, 0.0];
            assert_eq!(out[2 * i + 1], want, "K = {k}, cluster {j}, covariance {cov}: colour layers");
        }
    }

    /// The anisotropic lookups, one or 2 × 2 per piece: the same count on
    /// both sides, and the same UV and LoD to f32 rounding (1e-5 of the
    /// UV's magnitude, 1e-4 of a level). The derivatives' components span
    /// four decades each, so the footprints run from round to needle-thin;
    /// a tenth are degenerate (dy = 0 or parallel to dx), which takes every
    /// tap allowed.
    #[test]
    fn anisotropic_taps_agree() {
        let (gpu, h) = gpu();
        let mut rng = Rng::new(21);
        let p = Params::default();
        let (mut inputs, mut cpu) = (Vec::new(), Vec::new());
        let mut counts = [0usize; 17];
        for i in 0..N {
            let uv = glam::Vec2::new(rng.next_f32() * 8.0 - 4.0, rng.next_f32() * 8.0 - 4.0);
            let mut d = || (rng.next_f32() * 2.0 - 1.0) * 10f32.powf(rng.next_f32() * 4.0 - 5.0);
            let dx = glam::Vec2::new(d(), d());
            let dy = match i % 20 {
                0 => glam::Vec2::ZERO,
                1 => dx * -0.5,
                _ => glam::Vec2::new(d(), d()),
            };
            let size = 1u32 << (4 + (rng.next_f32() * 6.0) as u32);
            let max = 2 + (rng.next_f32() * 15.0) as u32 % 15;
            let m = 1 + i as u32 % 2;
            let s = (rng.next_f32() * 64.0) as u32 % 64;
            inputs
                .extend([[uv.x, uv.y, size as f32, (s + 64 * (max + 32 * (m - 1))) as f32], [dx.x, dx.y, dy.x, dy.y]]);
            let n = footprint::aniso_taps(dx, dy, max);
            counts[n as usize] += 1;
            let (uv, lod) = footprint::aniso_tap(uv, dx, dy, size, s % (n * m * m), n, m);
            cpu.push((uv, lod, n));
        }
        let job = Job::cases("aniso_tap_cases", &p, N, &inputs, N);
        let out = h.run(&gpu, &job).unwrap();
        let mut count_differs = 0;
        for (i, (g, (uv, lod, n))) in out.iter().zip(&cpu).enumerate() {
            // A ratio within rounding of an integer may round either way.
            if g[3] != *n as f32 {
                count_differs += 1;
                continue;
            }
            let tol = 1e-5 * uv.abs().max_element().max(1.0);
            assert!((g[0] - uv.x).abs() <= tol && (g[1] - uv.y).abs() <= tol, "case {i}: GPU {g:?} vs CPU {uv}");
            assert!((g[2] - lod).abs() <= 1e-4, "case {i}: LoD {} vs {lod}", g[2]);
        }
        eprintln!("anisotropic taps: counts {counts:?}; {count_differs} of {N} counts differ");
        assert!(count_differs as f64 <= 1e-3 * N as f64, "{count_differs} counts differ");
        assert!(counts[1] > N / 50 && counts[2..16].iter().filter(|&&c| c > 0).count() >= 10, "{counts:?}");
    }

    #[test]
    fn bcsdf_lobes_agree() {
        let (gpu, h) = gpu();
        let mut rng = Rng::new(1);
        for preset in [Preset::Demo, Preset::Silk, Preset::Cotton] {
            let p = preset.params();
            let mut inputs = Vec::new();
            let mut cases = Vec::new();
            for i in 0..N {
                let (t, wi, mut wo) = (rng.unit_vector(), rng.unit_vector(), rng.unit_vector());
                if i % 10 == 0 {
                    wo = -wi; // forward scattering
                }
                let c = rng.next_f32();
                let rgb = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
                inputs.extend([v4(t, c), v4(wi, 0.0), v4(wo, 0.0), v4(rgb, 0.0)]);
                cases.push((t, c, wi, wo, rgb));
            }
            let out = h.run(&gpu, &Job::cases("bcsdf_cases", &p, N, &inputs, 6 * N)).unwrap();
            let names = ["R", "TT", "D", "S", "response", "coloured response"];
            for (slot, name) in names.iter().enumerate() {
                let (mut g, mut c) = (Vec::new(), Vec::new());
                for (i, &(t, cov, wi, wo, rgb)) in cases.iter().enumerate() {
                    let a = Angles::new(t, wi, wo);
                    let cpu = match slot {
                        0 => bsdf::eval_r(&p, &a),
                        1 => bsdf::eval_tt(&p, &a),
                        2 => bsdf::eval_d(&p),
                        3 => bsdf::eval(&p, t, wi, wo),
                        4 => bsdf::response(&p, t, cov, wi, wo),
                        _ => bsdf::response_coloured(&p, t, cov, rgb, wi, wo),
                    };
                    g.extend_from_slice(&out[6 * i + slot][..3]);
                    c.extend_from_slice(&cpu.to_array());
                }
                assert_close(&format!("{preset:?} {name}"), &g, &c);
            }
        }
    }

    #[test]
    fn vmf_helpers_agree() {
        let (gpu, h) = gpu();
        let mut rng = Rng::new(2);
        let mut inputs = Vec::new();
        let mut cases = Vec::new();
        for i in 0..N {
            let kappa = if i % 7 == 0 { 1e-3 * rng.next_f32() } else { 10f32.powf(-2.0 + 6.0 * rng.next_f32()) };
            let r = if i % 11 == 0 { 1.0 - 1e-6 * rng.next_f32() } else { rng.next_f32() };
            let mu = rng.unit_vector();
            let t = vmf::sample(mu, kappa.min(300.0), rng.next_f32(), rng.next_f32());
            inputs.extend([v4(t, kappa), v4(mu, r)]);
            cases.push((t, kappa, mu, r));
        }
        let out = h.run(&gpu, &Job::cases("vmf_cases", &Params::default(), N, &inputs, N)).unwrap();
        let col = |j: usize| out.iter().map(|o| o[j]).collect::<Vec<f32>>();
        let pdf: Vec<f32> = cases.iter().map(|&(t, k, mu, _)| vmf::pdf(t, mu, k)).collect();
        let a: Vec<f32> = cases.iter().map(|&(_, k, _, _)| vmf::mean_resultant_length(k)).collect();
        let kr: Vec<f32> = cases.iter().map(|&(_, _, _, r)| vmf::kappa_from_r(r)).collect();
        let km: Vec<f32> = cases.iter().map(|&(_, _, mu, r)| vmf::from_mean(mu * r).1).collect();
        assert_close("vmf pdf", &col(0), &pdf);
        assert_close("A(κ)", &col(1), &a);
        assert_close("κ(r)", &col(2), &kr);
        // from_mean goes through |μ·r|, whose f32 rounding near r = 1 moves κ
        // by up to 1e-7/(1−r)²·… ; compare it only where 1 − r ≥ 1e-3.
        let keep: Vec<usize> = (0..N).filter(|&i| cases[i].3 < 0.999).collect();
        let pick = |v: &[f32]| keep.iter().map(|&i| v[i]).collect::<Vec<f32>>();
        assert_close("κ of a mean vector", &pick(&col(3)), &pick(&km));
    }

    /// Every filter's per-pixel evaluation from statistics sampled from real
    /// bakes, at random positions, LoDs and directions; `vmf` with the node
    /// floor of `f32` storage (0) on the knits and of `f16` on the twill.
    /// With yarn colour (a random linear RGB per texel, the knit and the
    /// twill): every method's tints (MATH.md §2.6) and the `separate`
    /// baseline (`filter::Separate`, GPU slot 5), to the same 1e-4, since
    /// colour adds one product per lobe on either side; uncoloured, slot 5
    /// must be vmf's.
    #[test]
    fn filters_agree() {
        let (gpu, h) = gpu();
        let mut rng = Rng::new(3);
        let p = Params::default();
        let k = 16;
        let f16_floor = fiberlod::filter::NODE_VAR_FLOOR;
        for (pattern, node_floor, coloured) in
            [(Pattern::Knit, 0.0, false), (Pattern::Knit, 0.0, true), (Pattern::Twill, f16_floor, true)]
        {
            let mut map =
                generate(pattern, &PatternParams { resolution: 64, ..PatternParams::default_for(pattern) }).unwrap();
            if coloured {
                let n = map.texels().len();
                let rgb = (0..n).map(|_| Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32())).collect();
                map = map.with_colour(rgb).unwrap();
            }
            let bake = Bake::new(&map, BakeOptions { k, ..BakeOptions::default() }).unwrap();
            assert_eq!(bake.has_colour(), coloured);
            let mut inputs = Vec::new();
            let mut clusters = Vec::new();
            let mut cases = Vec::new();
            let mut s = Stats::default();
            for _ in 0..N {
                bake.sample(rng.next_f32(), rng.next_f32(), rng.next_f32() * bake.max_lod(), Channels::ALL, &mut s);
                let (wi, wo) = (rng.unit_vector(), rng.unit_vector());
                // The tints as the shaders take them: (rgb, 1), or white.
                let tint = |c: Option<[f32; 3]>| c.map_or([0.0; 4], |c| [c[0], c[1], c[2], 1.0]);
                inputs.extend([
                    v4(wi, 0.0),
                    v4(wo, 0.0),
                    s.mean,
                    [s.m2[0], s.m2[1], s.m2[2], s.m2[3]],
                    [s.m2[4], s.m2[5], 0.0, 0.0],
                    tint(s.colour.as_ref().map(|c| c.mean)),
                ]);
                for (j, (cl, m)) in s.clusters.iter().zip(&s.cluster_m2).enumerate() {
                    let ct = tint(s.colour.as_ref().map(|c| c.clusters[j]));
                    clusters.extend([*cl, [m[0], m[1], m[2], m[3]], [m[4], m[5], 0.0, 0.0], ct]);
                }
                cases.push((s.clone(), wi, wo));
            }
            let out = h
                .run(
                    &gpu,
                    &Job {
                        entry: "filter_cases",
                        params: &p,
                        n: N,
                        k,
                        node_floor,
                        inputs: &inputs,
                        clusters: &clusters,
                        n_out: 6 * N,
                    },
                )
                .unwrap();
            // The GPU harness runs vmf with its swing nodes on (uniform
            // `swing_sigmas`), the CPU's `Nodes::NearSwing`.
            let options = VmfOptions { node_floor, nodes: fiberlod::filter::Nodes::NearSwing, ..VmfOptions::default() };
            let scalar_vmf = Vmf { params: p, options };
            // `separate` is vmf with flattened tints; uncoloured, vmf itself.
            let separate = fiberlod::filter::Separate(Vmf { params: p, options });
            let what = if coloured { "coloured" } else { "white" };
            let names = Method::ALL.iter().map(|m| m.name()).chain([fiberlod::filter::SEPARATE]);
            for (slot, name) in names.enumerate() {
                let (mut g, mut c) = (Vec::new(), Vec::new());
                for (i, (s, wi, wo)) in cases.iter().enumerate() {
                    // vmf's CPU twin of this WGSL is the readable scalar path.
                    let cpu = match Method::ALL.get(slot) {
                        Some(Method::Vmf) => scalar_vmf.eval_scalar(s, *wi, *wo),
                        Some(m) => m.filter(p).eval(s, *wi, *wo),
                        None => fiberlod::filter::Filter::eval(&separate, s, *wi, *wo),
                    };
                    g.extend_from_slice(&out[6 * i + slot][..3]);
                    c.extend_from_slice(&cpu.to_array());
                }
                assert_close(&format!("{what} {pattern} {name}"), &g, &c);
                if coloured && slot == 5 {
                    // Separate differs from vmf somewhere: the test sees colour.
                    let vmf = (0..N).map(|i| out[6 * i + 4]);
                    let differ =
                        vmf.zip(0..N).filter(|(v, i)| (v[0] - out[6 * i + 5][0]).abs() > 1e-3 * v[0].abs()).count();
                    assert!(differ > N / 10, "separate differs from vmf in only {differ} of {N} cases");
                }
            }
        }
    }

    /// Frame-aware filtering (`frame.wgsl`) against `fiberlod::frame` on
    /// 10⁴ random frames, derivatives from 1e-4 to 3 rad per pixel (past
    /// `FRAME_SPREAD_MAX`, so the cap is covered) and mixtures of three
    /// tangents: the rotation vectors, the turned mean and second moment,
    /// each entry to 1e-4 of its case's scale (f32 sin and cos on both
    /// sides).
    #[test]
    fn frame_functions_agree() {
        use fiberlod::bake::sym3_outer;
        use fiberlod::frame::{frame_rotation, rotation, FrameSpread};
        let (gpu, h) = gpu();
        let mut rng = Rng::new(13);
        let p = Params::default();
        let (mut inputs, mut cpu) = (Vec::new(), Vec::new());
        for _ in 0..N {
            let m = rotation(rng.unit_vector() * 3.0 * rng.next_f32()).transpose();
            let rows = [m.row(0), m.row(1), m.row(2)];
            let mut d = || {
                let scale = 10f32.powf(rng.next_f32() * 4.5 - 4.0);
                [0; 3].map(|_| rng.unit_vector() * scale)
            };
            let (dx, dy) = (d(), d());
            let (mut mean, mut m2) = ([0.0f32; 4], [0.0f32; 6]);
            for _ in 0..3 {
                let (t, c) = (rng.unit_vector(), rng.next_f32());
                mean = [mean[0] + c * t.x, mean[1] + c * t.y, mean[2] + c * t.z, mean[3] + c];
                let o = sym3_outer(t, c);
                m2 = [0, 1, 2, 3, 4, 5].map(|k| m2[k] + o[k]);
            }
            inputs.extend(rows.iter().chain(&dx).chain(&dy).map(|v| v4(*v, 0.0)));
            inputs.extend([mean, [m2[0], m2[1], m2[2], m2[3]], [m2[4], m2[5], 0.0, 0.0]]);
            let (wx, wy) = (frame_rotation(rows, dx), frame_rotation(rows, dy));
            let sp = FrameSpread::over_pixel(wx, wy);
            cpu.push((wx, wy, sp.apply_mean(mean), sp.apply_m2(&m2)));
        }
        let job = Job::cases("frame_cases", &p, N, &inputs, 5 * N);
        let out = h.run(&gpu, &job).unwrap();
        // Entries of a turned moment can cancel to near 0, so each is held
        // to 1e-4 of its case's scale: |w| for the rotation vectors, the
        // weight E[c] for the moments.
        let mut worst = [0.0f32; 3];
        for (i, (wx, wy, mean, m2)) in cpu.iter().enumerate() {
            let o = &out[5 * i..5 * i + 5];
            let groups = [
                (
                    [&o[0][..3], &o[1][..3]].concat(),
                    [wx.to_array(), wy.to_array()].concat(),
                    wx.length().max(wy.length()),
                ),
                (o[2][..3].to_vec(), mean[..3].to_vec(), mean[3]),
                ([&o[3][..], &o[4][..2]].concat(), m2.to_vec(), mean[3]),
            ];
            for (what, (gpu, cpu, scale)) in groups.iter().enumerate() {
                for (g, c) in gpu.iter().zip(cpu) {
                    assert!(g.is_finite(), "case {i}: GPU value {g} is not finite");
                    let e = (g - c).abs() / scale.max(1e-30);
                    worst[what] = worst[what].max(e);
                    assert!(e <= 1e-4, "case {i}: GPU {g} vs CPU {c} (scale {scale})");
                }
            }
            assert_eq!(o[2][3], mean[3], "case {i}: the weight is kept");
        }
        eprintln!(
            "frame: worst error over scale: rotation vectors {:.1e}, mean {:.1e}, second moment {:.1e}",
            worst[0], worst[1], worst[2]
        );
    }

    /// 10⁴ random lights (a third each directional, point and spot, the
    /// spots' cones from 0° to 180°, points on both sides of them and some
    /// within 1e-4 of the light) through `fiberlod_light_at` and
    /// `fiberlod::light::light_at`, by way of the scene file's light
    /// ([`crate::passes::mesh::gpu_light`]): wi and the irradiance to 1e-4
    /// (f32 division and square roots; the cone's step is a polynomial).
    #[test]
    fn lights_agree() {
        use fiberlod_scene::scene_file::Light;
        let (gpu, h) = gpu();
        let mut rng = Rng::new(17);
        let p = Params::default();
        let (mut inputs, mut wis, mut es) = (Vec::new(), Vec::new(), Vec::new());
        let mut lit_in_cone_edge = 0;
        for i in 0..N {
            let pos = (rng.unit_vector() * 4.0 * rng.next_f32()).to_array();
            let strength = 0.1 + 10.0 * rng.next_f32();
            let light = match i % 3 {
                0 => Light::Directional { towards: (rng.unit_vector() * 3.0).to_array(), irradiance: strength },
                1 => Light::Point { position: pos, intensity: strength },
                _ => {
                    let outer_deg = 1.0 + 179.0 * rng.next_f32();
                    Light::Spot {
                        position: pos,
                        towards: (Vec3::from(pos) + rng.unit_vector()).to_array(),
                        intensity: strength,
                        inner_deg: outer_deg * rng.next_f32(),
                        outer_deg,
                    }
                }
            };
            let g = crate::passes::mesh::gpu_light(&light);
            let at = if i % 97 == 0 {
                Vec3::from(pos) + rng.unit_vector() * 1e-4
            } else {
                Vec3::from(pos) + rng.unit_vector() * (0.01 + 3.0 * rng.next_f32())
            };
            inputs.extend([g.pos_or_dir, g.radiance, g.axis, g.cone, v4(at, 0.0)]);
            let (wi, e) = fiberlod::light::light_at(&g.raw(), at);
            if matches!(light, Light::Spot { .. })
                && e.x > 0.0
                && e.x < strength / (Vec3::from(pos) - at).length_squared() * 0.99
            {
                lit_in_cone_edge += 1;
            }
            wis.extend(wi.to_array());
            es.extend(e.to_array());
        }
        let out = h.run(&gpu, &Job::cases("light_cases", &p, N, &inputs, 2 * N)).unwrap();
        let g_wi: Vec<f32> = out.iter().step_by(2).flat_map(|v| v[..3].to_vec()).collect();
        let g_e: Vec<f32> = out.iter().skip(1).step_by(2).flat_map(|v| v[..3].to_vec()).collect();
        for (i, (g, c)) in g_wi.iter().zip(&wis).enumerate() {
            assert!((g - c).abs() <= 1e-4, "case {}: wi GPU {g} vs CPU {c}", i / 3);
        }
        // Irradiances span 1e-1..1e9 (1/d² near a light): each to 1e-4 of itself.
        for (i, (g, c)) in g_e.iter().zip(&es).enumerate() {
            assert!(g.is_finite(), "case {}: GPU irradiance {g}", i / 3);
            assert!((g - c).abs() <= 1e-4 * c.abs().max(1e-6), "case {}: irradiance GPU {g} vs CPU {c}", i / 3);
        }
        eprintln!("lights: {lit_in_cone_edge} spot cases within a cone's smooth edge");
        assert!(lit_in_cone_edge > 50, "the cone's edge is exercised: {lit_in_cone_edge}");
    }
}
