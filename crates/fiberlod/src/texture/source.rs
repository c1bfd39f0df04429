//! A map named as the command line and the Python package name one:
//! `builtin:<pattern>` (the pattern at its default parameters),
//! `builtin:<fabric>` (a shipped coloured WIF draft), a .png/.exr
//! file (with the colour map beside it, if there is one), or a WIF weave
//! draft (woven at 256², with its yarn colours).

use super::{fabrics, generate, wif::Draft, LoadReport, Pattern, PatternParams, TangentMap};
use crate::{Error, Result};
use std::path::Path;

/// Length errors up to this come from quantisation alone (8-bit PNG gives
/// `| |t| − 1 | ≲ 0.014`, 16-bit ≲ 6e-5), so renormalising them is not
/// worth a warning.
pub const QUANTISATION_LENGTH_ERROR: f32 = 0.015;

/// The side of the tile a `.wif` source is woven at (`fiberlod pattern
/// --wif`'s default).
pub const WIF_RESOLUTION: u32 = 256;

/// Loads `builtin:<pattern>` or `builtin:<fabric>` ([`fabrics::FABRICS`],
/// coloured; or the bare name: a map file always has an extension), a
/// .png/.exr file with its colour map
/// `<stem>.colour.png` (or `.exr`) when one is beside it
/// ([`super::colour_sidecar`]), or a `.wif` draft, woven at
/// [`WIF_RESOLUTION`]² with [`PatternParams::for_weave`] and coloured by
/// its yarns. Also returns a warning
/// when tangents were renormalised by more than quantisation explains
/// (`"<source>: renormalised N tangents (largest length error E)"`), for
/// the caller to show as it shows warnings. An unknown pattern is an
/// [`Error::Param`] named by the source.
pub fn load_source(source: &str) -> Result<(TangentMap, Option<String>)> {
    let builtin = source.strip_prefix("builtin:");
    let bare = Path::new(source).extension().is_none();
    if let Some(f) = fabrics::Fabric::named(builtin.unwrap_or(source)).filter(|_| builtin.is_some() || bare) {
        return Ok((f.weave()?, None));
    }
    if builtin.is_some() || (bare && source.parse::<Pattern>().is_ok()) {
        let p: Pattern = source.parse().map_err(|e: Error| {
            let fabrics: Vec<_> = fabrics::FABRICS.iter().map(|f| f.name).collect();
            Error::param(source, format!("{e}, or a coloured fabric: {}", fabrics.join(", ")))
        })?;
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
    fabrics::weave(&Draft::load(path)?, path, resolution, None)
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

    /// Colour arrives with the map: a built-in fabric, a `.wif` draft, and
    /// a map file with `<stem>.colour.png` beside it (sRGB-decoded), which
    /// must match its size.
    #[test]
    fn coloured_sources_bring_their_colour() {
        let (silk, _) = load_source("builtin:shot-silk").unwrap();
        assert!(silk.colour().is_some());
        let (bare, _) = load_source("tartan").unwrap();
        assert_eq!(bare.width(), 512);
        let dir = crate::texture::test_util::temp_path("coloured-sources");
        std::fs::create_dir_all(&dir).unwrap();
        let wif = dir.join("silk.wif");
        std::fs::write(&wif, super::fabrics::FABRICS[0].wif).unwrap();
        let (from_wif, _) = load_source(wif.to_str().unwrap()).unwrap();
        assert_eq!(from_wif.colour().unwrap().len(), 256 * 256);
        let map_path = dir.join("m.png");
        silk.save(&map_path).unwrap();
        let plain = load_source(map_path.to_str().unwrap()).unwrap().0;
        assert!(plain.colour().is_none(), "no colour map beside it yet");
        let red = image::RgbImage::from_pixel(256, 256, image::Rgb([255, 0, 188]));
        red.save(dir.join("m.colour.png")).unwrap();
        let (coloured, _) = load_source(map_path.to_str().unwrap()).unwrap();
        let c = coloured.colour_at(3, 4);
        assert!(
            (c.x - 1.0).abs() < 1e-6 && c.y == 0.0 && (c.z - 0.5029).abs() < 1e-4,
            "sRGB 188 is linear 0.5029: {c}"
        );
        image::RgbImage::new(8, 8).save(dir.join("m.colour.png")).unwrap();
        let e = load_source(map_path.to_str().unwrap()).unwrap_err().to_string();
        assert!(e.contains("m.colour.png") && e.contains("8×8") && e.contains("256×256"), "{e}");
        let e = load_source("builtin:tweed").unwrap_err().to_string();
        assert!(e.contains("shot-silk, tartan"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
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
