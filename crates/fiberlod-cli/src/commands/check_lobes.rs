//! `fiberlod check-lobes`: the per-cluster integral F(μ, κ) of vmf and vmf-paper against brute-force quadrature.

use super::common::{err_opt, prepare_output_as, OrMsg};
use anyhow::{bail, Result};
use clap::Args;
use fiberlod::filter;
use fiberlod_eval::lobes;
use fiberlod_eval::output::{progress, write_file};
use std::path::PathBuf;

#[derive(Args)]
pub struct CheckLobesArgs {
    /// Quasi-Monte Carlo samples per brute-force integral.
    #[arg(long, default_value_t = 1 << 17)]
    pub samples: usize,
    /// Random (μ, wi, wo) triples per (κ, β) pair; a quarter are grazing.
    #[arg(long, default_value_t = 48)]
    pub angles: usize,
    /// Seed of the angle sweep.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Filters to check, comma-separated (vmf-paper, vmf, or a variant: vmf:none, vmf:iso, vmf:sigma, vmf:no-tilt, vmf:tilt-tt, vmf:tt-mu, vmf:near, vmf:hex7).
    #[arg(long, value_delimiter = ',', default_value = "vmf-paper,vmf")]
    pub methods: Vec<String>,
    /// Also write every case as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

pub fn run(a: CheckLobesArgs) -> Result<()> {
    fiberlod_eval::output::printing_only(a.json.is_none());
    if let Some(path) = &a.json {
        prepare_output_as("--json", path, &["json"])?;
    }
    for m in &a.methods {
        filter::by_name(m, Default::default()).map_err(err_opt(&[("method", "--methods")]))?;
    }
    if a.angles == 0 {
        bail!("--angles 0: use at least 1 angle triple per (κ, β) pair");
    }
    if a.samples < 1024 {
        bail!("--samples {}: use at least 1024 for a meaningful brute force", a.samples);
    }
    // 2²⁴ is 128 times the default; the sweep's time grows with samples × angles.
    if a.samples > 1 << 24 {
        bail!("--samples {}: at most 16777216 (2^24, 128 times the default) per integral", a.samples);
    }
    if a.angles > 4096 {
        bail!("--angles {}: at most 4096 angle triples per (κ, β) pair", a.angles);
    }
    let spec = lobes::LobeSpec {
        samples: a.samples,
        angles: a.angles,
        seed: a.seed,
        methods: a.methods,
        ..Default::default()
    };
    let total = spec.kappas.len() * spec.betas_deg.len() * spec.angles;
    let bar = progress(total as u64, "cases");
    let cases = lobes::run(&spec, |done, _| bar.set_position(done as u64)).msg()?;
    bar.finish_and_clear();
    fiberlod_eval::outln!(
        "Relative error of F(μ, κ) = ∫ vMF ρ against {}-point quasi-Monte Carlo; κ ∈ {:?}, β_R ∈ {:?}° (β_TT = 1.5 β_R), \
{} angle triples each (a quarter grazing), seed {}.\n",
        spec.samples, spec.kappas, spec.betas_deg, spec.angles, spec.seed
    );
    fiberlod_eval::outln!("{}", lobes::report(&spec, &cases));
    if let Some(path) = a.json {
        let json = serde_json::to_string_pretty(&serde_json::json!({ "spec": spec, "cases": cases }))
            .map_err(|e| e.to_string())
            .msg()?;
        write_file(&path, json).msg()?;
        fiberlod_eval::outln!("wrote {}", path.display());
    }
    Ok(())
}
