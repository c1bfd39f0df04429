//! Tangent maps: per-texel fiber tangents and coverage (MATH.md §1), the
//! procedural patterns of the evaluation protocol (EVALUATION.md, "Patterns"),
//! and PNG / EXR input and output.
//!
//! # Layout
//!
//! A [`TangentMap`] is a row-major `width × height` grid of [`Texel`]s; `x`
//! runs along `u` (to the right) and `y` along `v` (down). Each texel holds a
//! unit fiber tangent `t` in the shading frame `(T, B, N)` (x along `u`, y
//! along `v`, z along the surface normal) and a coverage `c ∈ [0, 1]`, where 0
//! is a gap with no fiber. `t` and `-t` are different tangents (MATH.md §1),
//! so every generator keeps the sign consistent along a yarn. Maps tile:
//! [`TangentMap::at`] wraps any integer coordinate.
//!
//! # Files
//!
//! - **PNG** (8- or 16-bit, RGB or RGBA): `t = 2·rgb − 1` with `rgb ∈ [0, 1]`,
//!   coverage in alpha (an RGB file has `c = 1` everywhere). Grey and
//!   grey-alpha files are refused. [`TangentMap::save`] writes 16-bit RGBA,
//!   [`TangentMap::save_png8`] 8-bit RGBA.
//! - **EXR** (32-bit float, channels R, G, B and optional A): the channels hold
//!   `t` itself, signed and unscaled, and the coverage (A absent: `c = 1`).
//!   Saving and loading an EXR is bit-exact.
//!
//! The format is chosen by the extension (`.png` / `.exr`, any case).
//!
//! # Validation policy
//!
//! Every texel of a loaded file is checked, whatever its coverage:
//!
//! - a NaN or infinite tangent component is refused (`Error::Texel`);
//! - a tangent shorter than [`ZERO_LENGTH`] (0.05) is refused as having zero
//!   length. The threshold is far below any unit vector yet above 8-bit
//!   mid-grey (`|t| ≈ 0.007`), the usual way to paint "no direction";
//! - a tangent whose length is within [`LOAD_LENGTH_TOLERANCE`] of 1
//!   (`0.9 ≤ |t| ≤ 1.1`) is accepted and silently renormalised. Quantisation
//!   alone gives `| |t| − 1 | ≲ 0.014` at 8 bits and `≲ 6e-5` at 16 bits, and
//!   the slack above that admits hand-painted maps. Lengths further off are
//!   refused, since they point at a map in another convention (e.g. a normal
//!   map in `[0, 1]` without the `2·rgb − 1` remap);
//! - a coverage that is NaN or outside `[0, 1]` is refused.
//!
//! Every accepted tangent is renormalised with [`unit`] (in `f64`, rounded
//! once), since the angle formulas assume `|t| = 1`; a unit tangent comes
//! back unchanged, so our EXRs round-trip bit for bit. Use
//! [`TangentMap::load_with_report`] to learn how many texels were more than
//! 1e-6 off unit length and by how much, e.g. to warn the user.
//!
//! [`TangentMap::new`] (maps built in memory) is strict: it refuses tangents
//! with `| |t| − 1 | > 1e-3` and renormalises the rest. Its texel errors
//! name the path `<memory>`.
//!
//! Any size ≥ 1×1 loads. The MIP pyramid needs a square power of two; the bake
//! checks that with [`TangentMap::require_pow2_square`].

mod colour;
mod drawdown;
pub mod fabrics;
mod io;
mod map;
pub mod patterns;
mod source;
mod validate;
pub mod wif;

pub use colour::{load_linear as load_colour, sidecar as colour_sidecar, srgb_to_linear, ColourMap};
pub use drawdown::{Drawdown, MAX_THREADS};
pub use map::{TangentMap, Texel};
pub use patterns::{generate, generate_weave, Pattern, PatternParams, Top};
pub use source::{load_source, weave_draft, QUANTISATION_LENGTH_ERROR, WIF_RESOLUTION};
pub use validate::{unit, LoadReport, LOAD_LENGTH_TOLERANCE, NEW_LENGTH_TOLERANCE, ZERO_LENGTH};

/// What the texture tests share: temp paths, the default maps and the
/// parts of an error.
#[cfg(test)]
pub(crate) mod test_util {
    use super::*;
    use crate::error::Error;
    use image::{ImageBuffer, ImageFormat, Rgba};
    use std::path::{Path, PathBuf};

    pub fn temp_path(name: &str) -> PathBuf {
        use std::sync::atomic::{AtomicU64, Ordering};
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        std::env::temp_dir().join(format!("fiberlod-tmap-{}-{n}-{name}", std::process::id()))
    }

    pub fn gen(p: Pattern) -> TangentMap {
        match generate(p, &PatternParams::default_for(p)) {
            Ok(m) => m,
            Err(e) => panic!("generate {p}: {e}"),
        }
    }

    pub fn texel_error(e: Error) -> (PathBuf, u32, u32, String) {
        match e {
            Error::Texel { path, x, y, msg } => (path, x, y, msg),
            other => panic!("expected Error::Texel, got {other:?}"),
        }
    }

    pub fn format_error(e: Error) -> (PathBuf, String) {
        match e {
            Error::Format { path, msg } => (path, msg),
            other => panic!("expected Error::Format, got {other:?}"),
        }
    }

    pub fn param_error(e: Error) -> (String, String) {
        match e {
            Error::Param { name, msg } => (name, msg),
            other => panic!("expected Error::Param, got {other:?}"),
        }
    }

    /// A small float RGBA EXR with every texel (1, 0, 0, 1) except one.
    pub fn write_exr_with(path: &Path, at: (u32, u32), px: [f32; 4]) {
        let img = ImageBuffer::<Rgba<f32>, Vec<f32>>::from_fn(8, 8, |x, y| {
            if (x, y) == at {
                Rgba(px)
            } else {
                Rgba([1.0, 0.0, 0.0, 1.0])
            }
        });
        img.save_with_format(path, ImageFormat::OpenExr).unwrap();
    }
}
