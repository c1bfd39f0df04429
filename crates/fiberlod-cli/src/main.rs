//! `fiberlod`: bake tangent maps, render them with every filter on the CPU
//! and the GPU, and measure the filters against exact and supersampled
//! references. This file only dispatches; each command is one file of
//! `commands/`, which owns its arguments.

mod commands;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "fiberlod",
    version,
    about = "Far-field fiber BCSDF filtering with vMF tangent mixtures (Wei & Song 2025)",
    long_about = "fiberlod filters a fiber BCSDF (R, TT and D lobes) jointly with a tangent map, so that \
knitted and woven cloth shade correctly at every level of detail. It bakes tangent maps into linear \
MIP-mapped vMF cluster statistics, renders them with five filters, and scores every filter against an \
exact reference.\n\nStart with `fiberlod demo`."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Generate a procedural tangent map (knit, plain, twill or satin, or a WIF weave draft's) and a false-colour preview.
    Pattern(commands::pattern::PatternArgs),
    /// Bake a tangent map into cluster, mean and moment pyramids (a .flbake file).
    Bake(commands::bake::BakeArgs),
    /// Validate a tangent map (.png/.exr) or bake file (.flbake) and print what it holds.
    Inspect(commands::inspect::InspectArgs),
    /// Render the plane-ortho scene with one method; writes linear EXR and sRGB PNG.
    RenderOrtho(commands::render_ortho::RenderArgs),
    /// Sweep pattern × configuration × LoD × method against the exact reference.
    Compare(commands::sweep::CompareArgs),
    /// Run a default comparison on knit and plain weave, print the summary and write images.
    Demo(commands::sweep::DemoArgs),
    /// Measure the per-cluster integral F(μ, κ) of vmf and vmf-paper against brute-force quadrature.
    CheckLobes(commands::check_lobes::CheckLobesArgs),
    /// Ablation of vmf's parts: cluster placement, widening, covariance, sigma points and K.
    Ablate(commands::sweep::AblateArgs),
    /// Score one linear EXR against another: MSE, relative MSE and mean ꟻLIP, optionally the ꟻLIP map.
    Diff(commands::diff::DiffArgs),
    /// Render a scene file (mesh, camera, lights, material, map) on the GPU; writes EXR and PNG.
    Render(commands::render::SceneRenderArgs),
    /// GPU frame times of every method on a scene, their ratio to naive, the layers fetched per pixel, texture
    /// memory and texture-rate floors.
    Bench(commands::bench::BenchArgs),
    /// The budget ladder (vmf, desktop, mobile tiers, naive and moments): accuracy, memory, fetches, frame time and
    /// registers on real GPU compilers, in one table.
    #[command(long_about = commands::tiers::TIERS_ABOUT)]
    Tiers(commands::tiers::TiersArgs),
    /// The paper-style evaluation: every scene × lighting × level × method against its reference, with
    /// tables, images, figure sheets, plots and an HTML report. Resumable.
    #[command(long_about = commands::eval::EVAL_ABOUT)]
    Eval(commands::eval::EvalArgs),
    /// A camera path (dolly or orbit) for every method, a per-frame reference and stochastic supersampling:
    /// videos, frames, and per-frame error and flicker.
    #[command(long_about = commands::video::VIDEO_ABOUT)]
    Video(commands::video::VideoArgs),
    /// An interactive viewer: orbit, methods, a split view against the progressive reference, overlays, the
    /// material and render settings, timings, screenshots; scripted runs for tests.
    #[command(long_about = commands::view::VIEW_ABOUT)]
    View(commands::view::ViewArgs),
    /// Export a bake for an engine: KTX2 texture, manifest, and the shading library in WGSL, GLSL, HLSL, MSL and
    /// SPIR-V.
    #[command(long_about = commands::export::EXPORT_ABOUT)]
    Export(commands::export::ExportArgs),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            // --help, --version and a bare `fiberlod` print their text as clap does.
            if !e.use_stderr() || e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                e.exit();
            }
            eprintln!("{}", commands::common::one_line(&e));
            return ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2));
        }
    };
    let result = match cli.command {
        Command::Pattern(a) => commands::pattern::run(a),
        Command::Bake(a) => commands::bake::run(a),
        Command::Inspect(a) => commands::inspect::run(a),
        Command::RenderOrtho(a) => commands::render_ortho::run(a),
        Command::Compare(a) => commands::sweep::compare(a),
        Command::Demo(a) => commands::sweep::demo(a),
        Command::CheckLobes(a) => commands::check_lobes::run(a),
        Command::Ablate(a) => commands::sweep::ablate(a),
        Command::Diff(a) => commands::diff::run(a),
        Command::Render(a) => commands::render::run(a),
        Command::Bench(a) => commands::bench::run(a),
        Command::Tiers(a) => commands::tiers::run(a),
        Command::Video(a) => commands::video::run(a),
        Command::View(a) => commands::view::run(a),
        Command::Export(a) => commands::export::run(a),
        Command::Eval(a) => commands::eval::run(a),
    };
    match result {
        // The results are written; a standard output that failed on the way
        // is reported now (quietly for a closed pipe).
        Ok(()) => match fiberlod_eval::output::stdout_failure() {
            Some(e) => fiberlod_eval::output::exit_for_stdout(e),
            None => ExitCode::SUCCESS,
        },
        Err(e) => {
            eprintln!("error: {}", commands::common::error_line(&e));
            ExitCode::FAILURE
        }
    }
}
