//! `fiberlod diff`: MSE, relative MSE and mean ꟻLIP of one linear EXR against another.

use super::common::prepare_output_as;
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
    fiberlod_eval::output::printing_only(a.map.is_none());
    if let Some(map) = &a.map {
        prepare_output_as("--map", map, &["png"])?;
    }
    if !metrics::PPD_RANGE.contains(&a.ppd) {
        bail!("--ppd {}: must be within {:?} pixels per degree", a.ppd, metrics::PPD_RANGE);
    }
    let test = Image::load_exr(&a.test)?;
    let refimg = Image::load_exr(&a.reference)?;
    for (path, img) in [(&a.test, &test), (&a.reference, &refimg)] {
        if let Some((x, y, v)) = img.first_non_finite() {
            bail!("{}: pixel ({x}, {y}) is {v}, not a finite radiance", path.display());
        }
    }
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
    fiberlod_eval::outln!("test         {} ({}×{})", a.test.display(), test.width, test.height);
    fiberlod_eval::outln!("reference    {}", a.reference.display());
    fiberlod_eval::outln!("MSE          {mse:.4e}");
    fiberlod_eval::outln!("relative MSE {rel:.4e}  (MSE / mean(reference²))");
    fiberlod_eval::outln!(
        "mean ꟻLIP    {:.4}  (LDR ꟻLIP at {} ppd, exposure {exposure:.3} from the reference)",
        flip.mean,
        a.ppd
    );
    let lit = metrics::covered(&test, &refimg);
    let share = lit.iter().filter(|&&k| k).count() as f64 / lit.len() as f64;
    fiberlod_eval::outln!(
        "  lit pixels {:.4}  (over the {:.1} % of pixels where either image has light)",
        flip.mean_over(&lit),
        100.0 * share
    );
    if let Some(map) = &a.map {
        flip.save_error_map_png(map)?;
        fiberlod_eval::outln!("wrote the ꟻLIP error map to {}", map.display());
    }
    Ok(())
}
