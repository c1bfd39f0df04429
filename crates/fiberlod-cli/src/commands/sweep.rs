//! The plane-ortho sweep commands: `compare`, `demo` and `ablate` (one sweep, three sets of columns).

use super::common::OrMsg;
use super::common::{err_opt, parse_lods, parse_square_size, SWEEP_FLAGS};
use anyhow::Result;
use clap::Args;
use fiberlod::texture::Pattern;
use fiberlod::Preset;
use fiberlod_eval::output::{self, create_dir, progress, Sheets};
use fiberlod_eval::sweep::{self, CompareSpec, Entry};
use std::path::{Path, PathBuf};

#[derive(Args, Clone)]
pub struct SweepArgs {
    /// Patterns, comma-separated.
    /// [default: knit,plain; none when --fabrics is given]
    #[arg(long, value_delimiter = ',')]
    pub patterns: Vec<Pattern>,
    /// Coloured maps, comma-separated, swept after the patterns, with the `separate` baseline (mean colour
    /// times vmf) added to the columns: built-in fabrics (shot-silk, tartan), .wif drafts, or maps with a
    /// <stem>.colour.png beside them [default: none; `demo` sweeps shot-silk and tartan].
    #[arg(long, value_delimiter = ',')]
    pub fabrics: Vec<String>,
    /// Configurations, comma-separated (F1–F4, B1–B4).
    #[arg(long, value_delimiter = ',', default_value = "F1,F2,F3,F4,B1,B2,B3,B4")]
    pub configs: Vec<String>,
    /// LoDs, comma-separated; ranges like 0-7 allowed.
    #[arg(long, default_value = "0-7", value_parser = parse_lods)]
    pub lods: std::vec::Vec<f32>,
    /// Image size in pixels (square: N or NxN).
    #[arg(long, default_value = "256", value_parser = parse_square_size)]
    pub size: u32,
    /// Clusters K for vmf (adaptive) and vmf-paper (fixed).
    #[arg(short, long = "k", default_value_t = 16, allow_negative_numbers = true)]
    pub k: usize,
    /// Seed for patterns and k-means; recorded in the outputs.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Material preset.
    #[arg(long, default_value = "demo")]
    pub material: Preset,
}

#[derive(Args)]
pub struct CompareArgs {
    #[command(flatten)]
    pub sweep: SweepArgs,
    /// Methods, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "naive,toksvig,moments,vmf-paper,vmf")]
    pub methods: Vec<fiberlod::filter::Method>,
    /// Also write every cell's EXR, PNG and ꟻLIP error map (large).
    #[arg(long)]
    pub images: bool,
    /// One figure sheet per pattern, a row per configuration and LoD (sheet_<pattern>.png), instead of one
    /// per pattern and configuration.
    #[arg(long)]
    pub one_sheet: bool,
    /// Output folder.
    #[arg(short, long, default_value = "fiberlod-out/compare")]
    pub output: PathBuf,
}

#[derive(Args)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(short, long, default_value = "fiberlod-out/demo")]
    pub output: PathBuf,
    /// Image size in pixels (square: N or NxN).
    #[arg(long, default_value = "256", value_parser = parse_square_size)]
    pub size: u32,
}

#[derive(Args)]
pub struct AblateArgs {
    #[command(flatten)]
    pub sweep: SweepArgs,
    /// Output folder.
    #[arg(short, long, default_value = "fiberlod-out/ablate")]
    pub output: PathBuf,
}

fn spec_from(s: &SweepArgs, mut entries: Vec<Entry>) -> CompareSpec {
    if !s.fabrics.is_empty() && !entries.iter().any(|e| e.filter == fiberlod::filter::SEPARATE) {
        entries.push(Entry::separate(s.k));
    }
    let patterns = match (&s.patterns[..], &s.fabrics[..]) {
        ([], []) => CompareSpec::default().patterns,
        (p, _) => p.to_vec(),
    };
    CompareSpec {
        patterns,
        fabrics: s.fabrics.clone(),
        configs: s.configs.clone(),
        lods: s.lods.clone(),
        entries,
        size: s.size,
        seed: s.seed,
        params: s.material.params(),
        ..CompareSpec::default()
    }
}

/// Runs a sweep with a progress bar, writes every output into `dir`, and
/// returns the Markdown summary.
/// Ends with the run's elapsed time, so a stated time can be checked.
fn run_sweep(spec: &CompareSpec, dir: &Path, images: bool, one_sheet: bool, title: &str) -> Result<String> {
    let t0 = std::time::Instant::now();
    let images_dir = dir.join("images");
    let fresh = !dir.exists();
    let result = sweep_into(spec, dir, &images_dir, images, one_sheet, title);
    if result.is_err() && fresh {
        // Do not leave behind the empty folders of a sweep that failed
        // (remove_dir only removes empty ones).
        let _ = std::fs::remove_dir(&images_dir);
        let _ = std::fs::remove_dir(dir);
    }
    result.map(|md| format!("{md}\n{} cells in {:.1} s", sweep::cell_count(spec), t0.elapsed().as_secs_f64()))
}

fn sweep_into(
    spec: &CompareSpec,
    dir: &Path,
    images_dir: &Path,
    images: bool,
    one_sheet: bool,
    title: &str,
) -> Result<String> {
    create_dir(dir).msg()?;
    if images {
        create_dir(images_dir).msg()?;
    }
    let cells = spec.map_count() * spec.configs.len() * spec.lods.len();
    let bar = progress(cells as u64, "cells");
    let mut sheets = Sheets::default();
    sheets.per_pattern = one_sheet;
    let rows = sweep::run(spec, |cell| {
        sheets.add(cell, images.then_some(images_dir)).map_err(|m| fiberlod::Error::param("output", m))?;
        bar.set_message(format!("{} {}", cell.pattern, cell.config.id));
        bar.inc(1);
        Ok(())
    })
    .map_err(err_opt(SWEEP_FLAGS))?;
    bar.finish_and_clear();
    let columns = 1 + 2 * spec.entries.len() as u32;
    sheets.write(dir, columns).msg()?;
    output::write_results(dir, spec, &rows, title).msg()
}

pub fn compare(a: CompareArgs) -> Result<()> {
    let entries = a.methods.iter().map(|&m| Entry::method(m, a.sweep.k)).collect();
    let spec = spec_from(&a.sweep, entries);
    let md = run_sweep(&spec, &a.output, a.images, a.one_sheet, "fiberlod compare: plane-ortho")?;
    fiberlod_eval::outln!("{md}");
    fiberlod_eval::outln!(
        "wrote results.json, results.csv, summary.md, meta.json and sheets to {}",
        a.output.display()
    );
    Ok(())
}

/// The coloured fabrics `fiberlod demo` sweeps.
pub const DEMO_FABRICS: [&str; 2] = ["builtin:shot-silk", "builtin:tartan"];

pub fn demo(a: DemoArgs) -> Result<()> {
    let mut spec =
        CompareSpec { size: a.size, fabrics: DEMO_FABRICS.map(String::from).to_vec(), ..CompareSpec::default() };
    spec.entries.push(Entry::separate(16));
    fiberlod_eval::outln!(
        "fiberlod demo: knit and plain weave, shot silk and tartan in colour, 8 light/view configurations × LoD 0–7 × \
5 methods and the separate baseline, {}² images",
        a.size
    );
    let md = run_sweep(&spec, &a.output, false, false, "fiberlod demo: plane-ortho")?;
    fiberlod_eval::outln!("{md}");
    fiberlod_eval::outln!("wrote results and sheet_<pattern>_<config>.png figure sheets to {}", a.output.display());
    Ok(())
}

pub fn ablate(a: AblateArgs) -> Result<()> {
    let spec = spec_from(&a.sweep, sweep::ablation_entries(a.sweep.k));
    let md = run_sweep(&spec, &a.output, false, false, "fiberlod ablate: the parts of vmf")?;
    fiberlod_eval::outln!("{md}");
    fiberlod_eval::outln!("wrote results to {}", a.output.display());
    Ok(())
}
