//! A map named as the command line and the Python package name one:
//! `builtin:<pattern>` (the pattern at its default parameters), a .png/.exr
//! file (with the colour map beside it, if there is one), or a WIF weave
//! draft (woven at 256², with its yarn colours).

use super::{generate, generate_weave, wif::Draft, ColourMap, LoadReport, Pattern, PatternParams, TangentMap};
use crate::{Error, Result};
use std::path::Path;

/// Length errors up to this come from quantisation alone (8-bit PNG gives
/// `| |t| − 1 | ≲ 0.014`, 16-bit ≲ 6e-5), so renormalising them is not
/// worth a warning.
pub const QUANTISATION_LENGTH_ERROR: f32 = 0.015;

/// The side of the tile a `.wif` source is woven at (`fiberlod pattern
/// --wif`'s default).
pub const WIF_RESOLUTION: u32 = 256;

/// Loads `builtin:<pattern>` (or the bare pattern name: a map file always
/// has an extension), a .png/.exr file with its colour map
/// `<stem>.colour.png` (or `.exr`) when one is beside it
/// ([`super::colour_sidecar`]), or a `.wif` draft, woven at
/// [`WIF_RESOLUTION`]² with [`PatternParams::for_weave`] and coloured by
/// its yarns. Also returns a warning
/// when tangents were renormalised by more than quantisation explains
/// (`"<source>: renormalised N tangents (largest length error E)"`), for
/// the caller to show as it shows warnings. An unknown pattern is an
/// [`Error::Param`] named by the source.
pub fn load_source(source: &str) -> Result<(TangentMap, Option<String>)> {
    let bare = Path::new(source).extension().is_none() && source.parse::<Pattern>().is_ok();
    if source.starts_with("builtin:") || bare {
        let p: Pattern = source.parse().map_err(|e: Error| Error::param(source, e.to_string()))?;
        return Ok((generate(p, &PatternParams::default_for(p))?, None));
    }
    let path = Path::new(source);
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("wif")) {
        return Ok((weave_draft(path, WIF_RESOLUTION)?, None));
    }
    let (map, report) = TangentMap::load_with_report(path)?;
    let map = match super::colour_sidecar(path) {
        Some(colour) => {
            let rgb = super::load_colour(&colour, map.width(), map.height())?;
            map.with_colour(rgb).map_err(|e| Error::format(&colour, e.to_string()))?
        }
        None => map,
    };
    Ok((map, renormalised_warning(source, &report)))
}

/// A WIF draft woven on a `resolution²` tile with its yarn colours.
pub fn weave_draft(path: &Path, resolution: u32) -> Result<TangentMap> {
    let draft = Draft::load(path)?;
    let weave = draft.drawdown();
    let params = PatternParams::for_weave(&weave, resolution);
    let (map, tops) = generate_weave(&weave, &params).map_err(|e| Error::format(path, e.to_string()))?;
    let colours = ColourMap::of_weave(resolution, &tops, &draft.warp.colour, &draft.weft.colour)
        .map_err(|e| Error::format(path, e.to_string()))?;
    map.with_colour(colours.to_linear())
}

fn renormalised_warning(source: &str, report: &LoadReport) -> Option<String> {
    (report.renormalised > 0 && report.max_length_error > QUANTISATION_LENGTH_ERROR).then(|| {
        format!(
            "{source}: renormalised {} tangents (largest length error {:.4})",
            report.renormalised, report.max_length_error
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A built-in pattern is the generator's at its defaults, with no
    /// warning; an unknown one names the source; a missing file names it.
    #[test]
    fn sources_load_or_say_what_is_wrong() {
        let (map, warning) = load_source("builtin:twill").unwrap();
        let want = generate(Pattern::Twill, &PatternParams::default_for(Pattern::Twill)).unwrap();
        assert_eq!((map.width(), map.height(), warning), (want.width(), want.height(), None));
        assert_eq!(map.texels(), want.texels());
        let (bare, _) = load_source("twill").unwrap();
        assert_eq!(bare.texels(), want.texels(), "the bare name is the built-in pattern");
        let e = load_source("builtin:tweed").unwrap_err().to_string();
        assert!(e.starts_with("builtin:tweed: ") && e.contains("tweed"), "{e}");
        let e = load_source("/no/such/map.png").unwrap_err().to_string();
        assert!(e.starts_with("/no/such/map.png: "), "{e}");
    }

    /// The warning appears only above quantisation's length error.
    #[test]
    fn renormalising_more_than_quantisation_warns() {
        let report = |renormalised, max_length_error| LoadReport { renormalised, max_length_error };
        assert_eq!(renormalised_warning("m.png", &report(10, 0.014)), None);
        assert_eq!(renormalised_warning("m.png", &report(0, 0.05)), None);
        assert_eq!(
            renormalised_warning("m.png", &report(3, 0.05)).as_deref(),
            Some("m.png: renormalised 3 tangents (largest length error 0.0500)")
        );
    }
}
