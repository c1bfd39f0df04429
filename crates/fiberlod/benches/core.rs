//! Criterion benchmarks: ns per shaded pixel for every method at LoD 0, 3
//! and 6, and bake time for a 256² map. After the runs it prints the cost
//! ratios of each method to `toksvig` from this same run.
//!
//! `cargo bench -p fiberlod --bench core`

use criterion::{black_box, BenchmarkId, Criterion, Throughput};
use fiberlod::bake::{Bake, BakeOptions, ClusterMode, Stats};
use fiberlod::bsdf::Params;
use fiberlod::filter::Method;
use fiberlod::ortho::{OrthoView, CONFIGS};
use fiberlod::texture::{generate, Pattern, PatternParams};
use std::time::Duration;

const LODS: [f32; 3] = [0.0, 3.0, 6.0];
/// Pixels shaded per iteration: a 64×64 block of the plane-ortho image.
const BLOCK: u32 = 64;

fn shade(c: &mut Criterion) {
    let map = generate(Pattern::Knit, &PatternParams::default_for(Pattern::Knit)).expect("knit");
    let params = Params::default();
    let cfg = CONFIGS[4]; // B1: back-lit, where TT dominates
    let (wi, wo) = (cfg.wi(), cfg.wo());
    let mut g = c.benchmark_group("shade");
    g.throughput(Throughput::Elements((BLOCK * BLOCK) as u64));
    g.measurement_time(Duration::from_secs(2)).warm_up_time(Duration::from_millis(500)).sample_size(20);
    for m in Method::ALL {
        let bake = Bake::new(&map, m.bake_options(16, 1)).expect("bake");
        let f = m.filter(params);
        for lod in LODS {
            let view = OrthoView { width: BLOCK, height: BLOCK, lod, offset: (0.0, 0.0) };
            let n = bake.levels[0].width;
            let mut stats = Stats::default();
            let channels = f.channels();
            g.bench_with_input(BenchmarkId::new(m.name(), lod), &lod, |b, &lod| {
                b.iter(|| {
                    let mut acc = glam::Vec3::ZERO;
                    for y in 0..BLOCK {
                        for x in 0..BLOCK {
                            let (u, v) = view.uv(x, y, n);
                            bake.sample(u, v, lod, channels, &mut stats);
                            acc += f.eval(&stats, wi, wo);
                        }
                    }
                    black_box(acc)
                })
            });
        }
    }
    g.finish();
}

fn bake(c: &mut Criterion) {
    let map = generate(Pattern::Knit, &PatternParams::default_for(Pattern::Knit)).expect("knit");
    let mut g = c.benchmark_group("bake256");
    g.measurement_time(Duration::from_secs(3)).sample_size(10);
    for mode in [ClusterMode::Fixed, ClusterMode::Adaptive] {
        for k in [8, 16, 32] {
            let opts = BakeOptions { k, mode, covariance: true, seed: 1 };
            g.bench_with_input(BenchmarkId::new(mode.name(), k), &opts, |b, o| {
                b.iter(|| black_box(Bake::new(&map, *o).expect("bake")))
            });
        }
    }
    g.finish();
}

/// Criterion's median estimate (ns per iteration) of one benchmark.
fn median_ns(dir: &std::path::Path, group: &str, func: &str, param: &str) -> Option<f64> {
    let path = dir.join(group).join(func).join(param).join("new/estimates.json");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()?;
    v["median"]["point_estimate"].as_f64()
}

fn report(dir: &std::path::Path) {
    println!(
        "\nns per shaded pixel (median) and ratio to toksvig, K = 16, one run; vmf's kernel: the {} build \
         (FIBERLOD_SIMD=sse2|avx2 picks a narrower one):",
        fiberlod::filter::simd().name()
    );
    println!("| method | LoD 0 | LoD 3 | LoD 6 |\n|---|---|---|---|");
    let px = (BLOCK * BLOCK) as f64;
    for m in Method::ALL {
        let mut line = format!("| {} |", m.name());
        for lod in LODS {
            let p = format!("{lod}");
            match (median_ns(dir, "shade", m.name(), &p), median_ns(dir, "shade", "toksvig", &p)) {
                (Some(a), Some(t)) => line += &format!(" {:.0} ns ({:.2}×) |", a / px, a / t),
                _ => line += " – |",
            }
        }
        println!("{line}");
    }
    println!("\nbake of a 256² knit with every pyramid (median):");
    for mode in ["fixed", "adaptive"] {
        for k in ["8", "16", "32"] {
            if let Some(ns) = median_ns(dir, "bake256", mode, k) {
                println!("  {mode:<8} K = {k:<2}  {:.1} ms", ns / 1e6);
            }
        }
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    shade(&mut c);
    bake(&mut c);
    c.final_summary();
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target"));
    report(&target.join("criterion"));
}
