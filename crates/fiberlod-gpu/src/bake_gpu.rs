//! A bake on the GPU: every statistic of every MIP level in one
//! `texture_2d_array` with full mips, sampled trilinearly with repeat
//! addressing, so hardware filtering is the same linear filter as
//! `fiberlod_core::bake::Bake::sample`.
//!
//! Layers: 0 `(mean c·t, mean c)`, 1 `(xx, yy, zz, xy)` and 2 `(xz, yz)` of
//! the mean second moment, `3 + j` cluster j's `(c·t, c)`, and with
//! covariance `3 + K + 2j`, `4 + K + 2j` cluster j's second moment.
//!
//! Storage is `rgba32float`, which keeps the GPU's statistics identical to
//! the CPU's. `rgba16float` is measured by the test
//! `f16_storage_loses_accuracy` (`--nocapture` prints it): rounding every
//! statistic to f16 raises vmf's geometric-mean relative MSE at LoD 0 from
//! 4e-13 to 8e-8 and leaves LoD 2 and 4 unchanged (9.4e-5, 4.1e-5). That
//! test rounds in the normal range only; f16 subnormals (below 6e-5, where
//! small clusters' second moments fall at coarse levels) are not modelled.
//! Filtering `rgba32float` needs the `FLOAT32_FILTERABLE` feature, which
//! [`GpuBake::new`] checks by name.

use crate::{Gpu, GpuError};
use fiberlod_core::bake::Bake;

pub struct GpuBake {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    pub k: u32,
    pub has_covariance: bool,
    pub size: u32,
    pub levels: u32,
}

/// The array layers of one level, layer-major, as RGBA32F texels.
fn layers(b: &Bake, level: usize) -> Vec<[f32; 4]> {
    let l = &b.levels[level];
    let (n, k) = ((l.width * l.height) as usize, b.k());
    let mut out = Vec::with_capacity(n * layer_count(b) as usize);
    out.extend_from_slice(&l.mean);
    out.extend(l.m2.iter().map(|m| [m[0], m[1], m[2], m[3]]));
    out.extend(l.m2.iter().map(|m| [m[4], m[5], 0.0, 0.0]));
    for j in 0..k {
        out.extend((0..n).map(|i| l.clusters[i * k + j]));
    }
    if b.has_covariance() {
        for j in 0..k {
            out.extend((0..n).map(|i| {
                let m = l.cluster_m2[i * k + j];
                [m[0], m[1], m[2], m[3]]
            }));
            out.extend((0..n).map(|i| {
                let m = l.cluster_m2[i * k + j];
                [m[4], m[5], 0.0, 0.0]
            }));
        }
    }
    out
}

pub fn layer_count(b: &Bake) -> u32 {
    3 + b.k() as u32 * if b.has_covariance() { 3 } else { 1 }
}

impl GpuBake {
    pub fn new(gpu: &Gpu, b: &Bake) -> Result<GpuBake, GpuError> {
        if !gpu.device.features().contains(wgpu::Features::FLOAT32_FILTERABLE) {
            return Err(GpuError::Device {
                adapter: gpu.info.name.clone(),
                msg: "the device cannot filter rgba32float textures (feature FLOAT32_FILTERABLE)".into(),
            });
        }
        let size = b.levels[0].width;
        let depth = layer_count(b);
        let max_layers = gpu.device.limits().max_texture_array_layers;
        if depth > max_layers {
            return Err(GpuError::Device {
                adapter: gpu.info.name.clone(),
                msg: format!("a K = {} bake needs {depth} texture layers; the device allows {max_layers}", b.k()),
            });
        }
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("bake"),
            size: wgpu::Extent3d { width: size, height: size, depth_or_array_layers: depth },
            mip_level_count: b.levels.len() as u32,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        for (li, l) in b.levels.iter().enumerate() {
            let data = layers(b, li);
            gpu.queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: li as u32,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                bytemuck::cast_slice(&data),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(16 * l.width),
                    rows_per_image: Some(l.height),
                },
                wgpu::Extent3d { width: l.width, height: l.height, depth_or_array_layers: depth },
            );
        }
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });
        Ok(GpuBake {
            texture,
            view,
            k: b.k() as u32,
            has_covariance: b.has_covariance(),
            size,
            levels: b.levels.len() as u32,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fiberlod_core::bake::BakeOptions;
    use fiberlod_core::filter::Method;
    use fiberlod_core::scene::{self, OrthoView, CONFIGS};
    use fiberlod_core::tangent_map::{generate, Pattern, PatternParams};
    use fiberlod_core::{metrics, reference};

    /// Rounds to the nearest `f16` mantissa (10 bits); normal range only,
    /// which every statistic here is in except values below 6e-5.
    fn to_f16(x: f32) -> f32 {
        f32::from_bits((x.to_bits() + 0x1000) & !0x1FFF)
    }

    /// Why the textures are f32: the same bake with every statistic rounded
    /// to f16, rendered on the CPU, against the exact reference.
    #[test]
    fn f16_storage_loses_accuracy() {
        let map =
            generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
                .unwrap();
        let b32 = Bake::new(&map, BakeOptions::default()).unwrap();
        let mut b16 = b32.clone();
        for l in &mut b16.levels {
            for v in l.mean.iter_mut().chain(l.clusters.iter_mut()) {
                *v = v.map(to_f16);
            }
            for v in l.m2.iter_mut().chain(l.cluster_m2.iter_mut()) {
                *v = v.map(to_f16);
            }
        }
        let p = Default::default();
        let f = Method::Vmf.filter(p);
        for lod in [0.0, 2.0, 4.0] {
            let (mut e32, mut e16) = (0.0f64, 0.0f64);
            for cfg in CONFIGS {
                let view = OrthoView { width: 32, height: 32, lod, offset: (0.0, 0.0) };
                let r = reference::render(&map, &p, &view, cfg.wi(), cfg.wo());
                let i32_ = scene::render(&b32, f.as_ref(), &view, cfg.wi(), cfg.wo()).unwrap();
                let i16_ = scene::render(&b16, f.as_ref(), &view, cfg.wi(), cfg.wo()).unwrap();
                e32 += metrics::rel_mse(&i32_, &r).unwrap().max(1e-30).ln() / 8.0;
                e16 += metrics::rel_mse(&i16_, &r).unwrap().max(1e-30).ln() / 8.0;
            }
            let (e32, e16) = (e32.exp(), e16.exp());
            eprintln!("LoD {lod}: vmf geometric-mean relative MSE, f32 storage {e32:.2e}, f16 storage {e16:.2e}");
            if lod == 0.0 {
                assert!(e16 > 1e3 * e32.max(1e-12), "f16 should visibly lose accuracy at LoD 0: {e16} vs {e32}");
            }
        }
    }
}
