//! `fiberlod bench`: GPU frame times of every method, and vmf's equal-error
//! speedup over the supersampled reference.
//!
//! The equal-error estimate avoids comparing noisy images with a noisy
//! truth. The truth is two independent halves `T₁`, `T₂`, so its own error
//! is `mse(T₁, T₂)/4`; vmf's error is its MSE against `(T₁ + T₂)/2` less
//! that. A reference of n spp errs by `mse(A, B)/2` for two independent
//! n-spp images A and B, which needs no truth at all. Both are relative to
//! `mean(truth²)`, as `metrics::rel_mse` is.

use crate::metrics;
use crate::output::progress;
use fiberlod::filter::Method;
use fiberlod::image::Image;
use fiberlod_scene::scene_file::{RenderSpec, SceneFile};
use fiberlod_scene::texture::SceneTexture;
use fiberlod_wgpu::bake_texture::GpuBake;
use fiberlod_wgpu::bake_texture::Storage;
use fiberlod_wgpu::passes::mesh::{Frame, Kernel, MeshRenderer};
use fiberlod_wgpu::Gpu;
use std::path::PathBuf;

type Res = Result<(), String>;

fn gpu_err(e: fiberlod_wgpu::GpuError) -> String {
    e.to_string()
}

fn core_err(e: fiberlod::Error) -> String {
    e.to_string()
}

/// What `fiberlod bench` measures.
#[derive(Clone, Debug)]
pub struct BenchArgs {
    /// The scene file.
    pub scene: PathBuf,
    /// Frame size for the frame times.
    pub size: (u32, u32),
    /// Timed frames per method, after one warm-up frame.
    pub frames: usize,
    /// Image size of the equal-error comparison.
    pub eq_size: (u32, u32),
    /// Samples per pixel of the truth (two independent halves).
    pub truth_spp: u32,
    /// The reference kernel of the equal-error comparison (`None`: both).
    pub kernel: Option<Kernel>,
    /// The bakes' texture storage.
    pub storage: Storage,
}

/// A render switch whose cost on vmf `fiberlod bench` times.
struct Switch {
    /// Reads it.
    get: fn(&RenderSpec) -> bool,
    /// Sets it.
    set: fn(&mut RenderSpec, bool),
    /// Its table row, after "vmf, ".
    row: &'static str,
    /// Its cost line's opening.
    line: &'static str,
    /// Its cost line's verb before the percentage.
    costs: &'static str,
}

/// Frame-aware filtering (docs/MATH.md §10) and vmf's swing nodes (§5.6).
const SWITCHES: [Switch; 2] = [
    Switch {
        get: |r| r.frame_aware,
        set: |r, on| r.frame_aware = on,
        row: "frame-aware",
        line: "\nframe-aware filtering (render.frame_aware)",
        costs: "on vmf it costs",
    },
    Switch {
        get: |r| r.swing_nodes,
        set: |r, on| r.swing_nodes = on,
        row: "swing nodes",
        line: "vmf's seven swing nodes (render.swing_nodes)",
        costs: "they cost",
    },
];

/// Times every method on the scene and prints the tables.
pub fn run(a: BenchArgs) -> Res {
    let scene = SceneFile::load(&a.scene)?;
    if a.frames == 0 || a.truth_spp < 16 {
        return Err("--frames must be at least 1 and --truth-spp at least 16".into());
    }
    let texture = SceneTexture::load(&a.scene, &scene)?;
    let mesh = scene.mesh().map_err(|e| format!("{}: mesh: {e}", a.scene.display()))?;
    let gpu = Gpu::new().map_err(gpu_err)?;
    crate::outln!("GPU: {gpu}");
    let renderer = MeshRenderer::new(&gpu).map_err(gpu_err)?;
    let mut bakes = Vec::new();
    for m in Method::ALL {
        bakes.push(GpuBake::with_storage(&gpu, &*texture.bake_for(m, scene.texture.k)?, a.storage).map_err(gpu_err)?);
    }
    crate::outln!(
        "\n{} at {}×{}, {} storage, median of {} frames:\n",
        a.scene.display(),
        a.size.0,
        a.size.1,
        a.storage,
        a.frames
    );
    crate::outln!("| method | frame time | ratio to naive |\n|---|---|---|");
    // After the methods, vmf with each render switch flipped, so that the
    // switch's cost is measured in the same rounds.
    let flipped: Vec<SceneFile> = SWITCHES
        .iter()
        .map(|sw| {
            let mut v = scene.clone();
            (sw.set)(&mut v.render, !(sw.get)(&scene.render));
            v
        })
        .collect();
    let vmf_bake = &bakes[Method::Vmf.index()];
    let mut jobs: Vec<_> = Method::ALL
        .iter()
        .zip(&bakes)
        .map(|(m, b)| (Frame { scene: &scene, mesh: &mesh, bake: b, size: a.size }, *m))
        .collect();
    jobs.extend(flipped.iter().map(|v| (Frame { scene: v, mesh: &mesh, bake: vmf_bake, size: a.size }, Method::Vmf)));
    let times = renderer.time_methods(&gpu, &jobs, a.frames).map_err(gpu_err)?;
    let on_off = |on: bool| if on { "on" } else { "off" };
    for (i, t) in times.iter().enumerate() {
        let name = match Method::ALL.get(i) {
            Some(m) => m.to_string(),
            None => {
                let k = i - Method::ALL.len();
                format!("vmf, {} {}", SWITCHES[k].row, on_off((SWITCHES[k].get)(&flipped[k].render)))
            }
        };
        crate::outln!("| {name} | {:.2} ms | {:.2}× |", t.median_ms, t.median_ms / times[0].median_ms);
    }
    let t_scene = times[Method::Vmf.index()].median_ms;
    for (k, sw) in SWITCHES.iter().enumerate() {
        let t_flipped = times[Method::ALL.len() + k].median_ms;
        let on = (sw.get)(&scene.render);
        let (t_on, t_off) = if on { (t_scene, t_flipped) } else { (t_flipped, t_scene) };
        crate::outln!(
            "{}: {} in the rows above; {} {:+.0} %",
            sw.line,
            on_off(on),
            sw.costs,
            100.0 * (t_on / t_off - 1.0)
        );
    }
    crate::outln!("\nclock: {}; methods timed in turn, one frame each per round", times[0].clock);
    let reference = MeshRenderer::reference(&gpu).map_err(gpu_err)?;
    let kernels = match a.kernel {
        Some(k) => vec![k],
        None => Kernel::ALL.to_vec(),
    };
    let ctx = Ctx { gpu: &gpu, renderer: &renderer, reference: &reference, scene: &scene, mesh: &mesh, a: &a };
    for kernel in kernels {
        ctx.equal_error(&bakes, kernel)?;
    }
    Ok(())
}

struct Ctx<'a> {
    gpu: &'a Gpu,
    renderer: &'a MeshRenderer,
    reference: &'a MeshRenderer,
    scene: &'a SceneFile,
    mesh: &'a fiberlod_scene::mesh::Mesh,
    a: &'a BenchArgs,
}

impl Ctx<'_> {
    fn frame<'b>(&'b self, bake: &'b GpuBake) -> Frame<'b> {
        Frame { scene: self.scene, mesh: self.mesh, bake, size: self.a.eq_size }
    }

    fn supersample(&self, bake: &GpuBake, spp: u32, seed: u64, kernel: Kernel, bar: bool) -> Result<Image, String> {
        let pb = bar.then(|| progress(spp as u64, "truth spp"));
        let (img, _) = self
            .reference
            .supersample(self.gpu, &self.frame(bake), spp, seed, kernel, |d, _| {
                if let Some(b) = &pb {
                    b.set_position(d as u64)
                }
            })
            .map_err(gpu_err)?;
        if let Some(b) = pb {
            b.finish_and_clear();
        }
        Ok(img)
    }

    /// Every method's error against one kernel's reference, and how many of
    /// that reference's samples per pixel match vmf's error.
    fn equal_error(&self, bakes: &[GpuBake], kernel: Kernel) -> Res {
        let a = self.a;
        let vmf_bake = bakes.last().expect("one bake per method");
        let half = a.truth_spp / 2;
        let t1 = self.supersample(vmf_bake, half, 1, kernel, true)?;
        let t2 = self.supersample(vmf_bake, half, 2, kernel, true)?;
        let truth = average(&t1, &t2);
        let norm = metrics::mean_square(&truth).max(f64::MIN_POSITIVE);
        let rel = |x: &Image, y: &Image| metrics::mse(x, y).map(|e| e / norm).map_err(core_err);
        let e_truth = rel(&t1, &t2)? / 4.0;
        crate::outln!(
            "\n{} kernel reference at {}×{}, {} spp (its own relative MSE {e_truth:.2e}; seeds: the truth's halves 1 \
and 2, an n-spp pair 100 + n and 200 + n):\n",
            kernel,
            a.eq_size.0,
            a.eq_size.1,
            a.truth_spp
        );
        crate::outln!("| method | relative MSE | less the reference's own |\n|---|---|---|");
        let mut e_vmf = 0.0;
        for (m, b) in Method::ALL.iter().zip(bakes) {
            let img = self.renderer.render(self.gpu, &self.frame(b), *m).map_err(gpu_err)?;
            let e = rel(&img, &truth)?;
            crate::outln!("| {m} | {e:.2e} | {:.2e} |", e - e_truth);
            e_vmf = e - e_truth;
        }
        let frame = self.frame(vmf_bake);
        let t_vmf = self.renderer.time_frames(self.gpu, &frame, Method::Vmf, a.frames).map_err(gpu_err)?.median_ms;
        let t_pass = self.reference.time_reference_pass(self.gpu, &frame, kernel, a.frames).map_err(gpu_err)?.median_ms;
        if e_vmf < e_truth {
            crate::outln!(
                "equal-error speedup ({kernel}): unresolved — vmf's error ({e_vmf:.2e}) is below the truth's own \
({e_truth:.2e}); raise --truth-spp"
            );
            return Ok(());
        }
        // The reference's error at n spp, from pairs of independent images.
        let mut curve = Vec::new();
        let mut n = 1;
        while n <= a.truth_spp / 8 {
            let x = self.supersample(vmf_bake, n, 100 + n as u64, kernel, false)?;
            let y = self.supersample(vmf_bake, n, 200 + n as u64, kernel, false)?;
            let e = rel(&x, &y)? / 2.0;
            crate::outln!("  reference {n:>5} spp: relative MSE {e:.2e}");
            curve.push((n as f64, e));
            if e <= e_vmf {
                break;
            }
            n *= 2;
        }
        curve.push((half as f64, 2.0 * e_truth));
        let (n_eq, how) = equal_error_spp(&curve, e_vmf);
        let speedup = n_eq * t_pass / t_vmf;
        crate::outln!(
            "equal-error speedup ({kernel}): {n_eq:.0} spp ({how}) × {t_pass:.2} ms per pass / {t_vmf:.2} ms for vmf \
= {speedup:.1}×"
        );
        Ok(())
    }
}

fn average(x: &Image, y: &Image) -> Image {
    let mut out = x.clone();
    for (o, v) in out.data.iter_mut().zip(&y.data) {
        *o = 0.5 * (*o + *v);
    }
    out
}

/// The spp at which a reference's error curve `(spp, relative MSE)`
/// (ascending spp) falls to `target`: log-log interpolation between the
/// points around it, or extrapolation along the last two points' slope
/// when the curve never gets there. Says which it did.
pub fn equal_error_spp(curve: &[(f64, f64)], target: f64) -> (f64, &'static str) {
    let ln = |(n, e): (f64, f64)| (n.ln(), e.max(f64::MIN_POSITIVE).ln());
    if let Some(&(n0, e0)) = curve.first() {
        if e0 <= target {
            return (n0, "at most");
        }
    }
    for w in curve.windows(2) {
        if w[1].1 <= target {
            let ((x0, y0), (x1, y1)) = (ln(w[0]), ln(w[1]));
            let t = if y1 == y0 { 0.0 } else { (target.ln() - y0) / (y1 - y0) };
            return ((x0 + t * (x1 - x0)).exp(), "interpolated");
        }
    }
    match curve {
        [.., p0, p1] => {
            let ((x0, y0), (x1, y1)) = (ln(*p0), ln(*p1));
            // Monte Carlo error never falls slower than 1/n once stratification's gain is spent.
            let slope = ((y1 - y0) / (x1 - x0)).min(-1.0);
            ((x1 + (target.ln() - y1) / slope).exp(), "extrapolated")
        }
        _ => (f64::NAN, "no data"),
    }
}

#[cfg(test)]
mod tests {
    use super::equal_error_spp;

    #[test]
    fn equal_error_spp_interpolates_and_extrapolates_in_log_log() {
        let curve = [(1.0, 1e-1), (4.0, 2.5e-2), (16.0, 6.25e-3)];
        let (n, how) = equal_error_spp(&curve, 5e-2);
        assert_eq!(how, "interpolated");
        assert!((n - 2.0).abs() < 1e-9, "{n}");
        let (n, how) = equal_error_spp(&curve, 1e-4);
        assert_eq!(how, "extrapolated");
        assert!((n - 1000.0).abs() < 1e-6, "{n}");
        assert_eq!(equal_error_spp(&curve, 0.5), (1.0, "at most"));
        // A curve flatter than 1/n is extrapolated at 1/n.
        let (n, _) = equal_error_spp(&[(1.0, 1e-1), (2.0, 0.08)], 0.008);
        assert!((n - 20.0).abs() < 1e-6, "{n}");
    }
}
