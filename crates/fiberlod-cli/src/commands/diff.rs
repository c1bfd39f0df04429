//! `fiberlod diff`: MSE, relative MSE and mean ꟻLIP of one linear EXR against another.

use anyhow::{bail, Result};
use clap::Args;
use fiberlod::Image;
use fiberlod_eval::metrics;
use std::path::PathBuf;

#[derive(Args)]
pub struct DiffArgs {
    /// The image to score (linear EXR), e.g. a cell of `fiberlod eval`.
    pub test: PathBuf,
    /// The reference (linear EXR) of the same size.
    pub reference: PathBuf,
    /// Also write the ꟻLIP error map (magma PNG) here.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// ꟻLIP's viewing condition in pixels per degree.
    #[arg(long, default_value_t = metrics::DEFAULT_PPD)]
    pub ppd: f32,
}

/// `fiberlod diff`: the metrics of MATH.md §8 between two linear EXRs, the
/// exposure for ꟻLIP taken from the reference as everywhere else. ꟻLIP is
/// given over the whole image and over the lit pixels (what `eval` reports
/// for the mesh scenes, whose cloth covers only part of the frame).
pub fn run(a: DiffArgs) -> Result<()> {
    if !(a.ppd.is_finite() && a.ppd > 0.0) {
        bail!("--ppd {}: must be a positive number of pixels per degree", a.ppd);
    }
    let test = Image::load_exr(&a.test)?;
    let refimg = Image::load_exr(&a.reference)?;
    if (test.width, test.height) != (refimg.width, refimg.height) {
        bail!(
            "{} is {}×{} but the reference {} is {}×{}",
            a.test.display(),
            test.width,
            test.height,
            a.reference.display(),
            refimg.width,
            refimg.height
        );
    }
    let mse = metrics::mse(&test, &refimg)?;
    let rel = metrics::rel_mse(&test, &refimg)?;
    let exposure = metrics::exposure_for(&refimg);
    let flip = metrics::flip(&test, &refimg, exposure, a.ppd)?;
    println!("test         {} ({}×{})", a.test.display(), test.width, test.height);
    println!("reference    {}", a.reference.display());
    println!("MSE          {mse:.4e}");
    println!("relative MSE {rel:.4e}  (MSE / mean(reference²))");
    println!("mean ꟻLIP    {:.4}  (LDR ꟻLIP at {} ppd, exposure {exposure:.3} from the reference)", flip.mean, a.ppd);
    let lit = metrics::covered(&test, &refimg);
    let share = lit.iter().filter(|&&k| k).count() as f64 / lit.len() as f64;
    println!(
        "  lit pixels {:.4}  (over the {:.1} % of pixels where either image has light)",
        flip.mean_over(&lit),
        100.0 * share
    );
    if let Some(map) = &a.map {
        flip.save_error_map_png(map)?;
        println!("wrote the ꟻLIP error map to {}", map.display());
    }
    Ok(())
}
