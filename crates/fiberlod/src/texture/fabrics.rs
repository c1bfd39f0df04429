//! The built-in coloured fabrics: WIF drafts the repository ships in
//! `scenes/` (DESIGN.md, "Yarn colour"), woven with their yarn colours.
//! `builtin:shot-silk` and `builtin:tartan` name them wherever a map is
//! named ([`super::load_source`]).

use super::{generate_weave, wif::Draft, ColourMap, PatternParams, TangentMap};
use crate::{Error, Result};
use std::path::Path;

/// A built-in fabric: its name, its draft's text and the tile it is woven on.
#[derive(Clone, Copy, Debug)]
pub struct Fabric {
    /// The name after `builtin:`.
    pub name: &'static str,
    /// The draft's file in the repository, for messages and docs.
    pub file: &'static str,
    /// The WIF text.
    pub wif: &'static str,
    /// The tile's side in texels.
    pub resolution: u32,
    /// Weave repeats across the tile.
    pub repeats: u32,
}

/// Shot silk: crimson warps crossing emerald wefts in a plain weave; 16
/// texels per yarn. Tartan: a 2/2 twill of a 16-thread sett (6 navy, 2
/// red, 6 green, 2 yellow) in warp and weft; 8 texels per yarn.
pub const FABRICS: [Fabric; 2] = [
    Fabric {
        name: "shot-silk",
        file: "scenes/shot-silk.wif",
        wif: include_str!("../../../../scenes/shot-silk.wif"),
        resolution: 256,
        repeats: 8,
    },
    Fabric {
        name: "tartan",
        file: "scenes/tartan.wif",
        wif: include_str!("../../../../scenes/tartan.wif"),
        resolution: 512,
        repeats: 4,
    },
];

impl Fabric {
    /// The fabric named `name`, if there is one.
    pub fn named(name: &str) -> Option<Fabric> {
        FABRICS.into_iter().find(|f| f.name == name)
    }

    /// The woven, coloured map.
    pub fn weave(&self) -> Result<TangentMap> {
        let draft = Draft::parse(self.wif.as_bytes(), Path::new(self.file))?;
        weave(&draft, Path::new(self.file), self.resolution, Some(self.repeats))
    }
}

/// A draft woven on a `resolution²` tile (`repeats` across it, or
/// [`PatternParams::for_weave`]'s) with its yarn colours; `path` names the
/// draft in errors.
pub fn weave(draft: &Draft, path: &Path, resolution: u32, repeats: Option<u32>) -> Result<TangentMap> {
    let weave = draft.drawdown();
    let mut params = PatternParams::for_weave(&weave, resolution);
    if let Some(r) = repeats {
        params.repeats = r;
    }
    let (map, tops) = generate_weave(&weave, &params).map_err(|e| Error::format(path, e.to_string()))?;
    let colours = ColourMap::of_weave(resolution, &tops, &draft.warp.colour, &draft.weft.colour)
        .map_err(|e| Error::format(path, e.to_string()))?;
    map.with_colour(colours.to_linear())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::{Drawdown, Pattern};

    /// The shipped drafts read, weave the structures they claim (a plain
    /// weave; a 2/2 twill repeated over the sett) and carry their colours:
    /// shot silk's warps crimson and wefts emerald, tartan's sett the same
    /// both ways.
    #[test]
    fn the_shipped_fabrics_are_the_drafts_they_claim() {
        let silk = Draft::parse(FABRICS[0].wif.as_bytes(), Path::new("s.wif")).unwrap();
        assert_eq!(silk.drawdown(), Drawdown::builtin(Pattern::Plain).unwrap());
        assert_eq!((silk.warp.colour[0], silk.weft.colour[0]), ([190, 20, 45], [15, 150, 85]));
        let tartan = Draft::parse(FABRICS[1].wif.as_bytes(), Path::new("t.wif")).unwrap();
        let twill = Drawdown::builtin(Pattern::Twill).unwrap();
        let d = tartan.drawdown();
        assert_eq!((d.width(), d.height()), (16, 16));
        for (i, j) in (0..16).flat_map(|i| (0..16).map(move |j| (i, j))) {
            assert_eq!(d.warp_up(i, j), twill.warp_up(i % 4, j % 4), "end {i}, pick {j}");
        }
        assert_eq!(tartan.warp.colour, tartan.weft.colour);
        let navy = tartan.warp.colour[0];
        assert_eq!(tartan.warp.colour.iter().filter(|c| **c == navy).count(), 6);
        for f in FABRICS {
            let map = f.weave().unwrap();
            assert_eq!(map.width(), f.resolution);
            assert!(map.colour().is_some() && Fabric::named(f.name).is_some());
        }
    }
}
