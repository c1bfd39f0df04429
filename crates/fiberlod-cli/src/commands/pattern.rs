//! `fiberlod pattern`: a procedural tangent map and its false-colour
//! preview, or the tangent map, preview and colour map of a WIF weave draft
//! (DESIGN.md, "Weave drafts (WIF)").

use super::common::{err_opt, prepare_output, sibling, PATTERN_FLAGS};
use anyhow::Result;
use clap::Args;
use fiberlod::fs::Batch;
use fiberlod::texture::wif::Draft;
use fiberlod::texture::{generate, generate_weave, ColourMap, Drawdown, Pattern, PatternParams, TangentMap};
use std::path::PathBuf;

#[derive(Args)]
pub struct PatternArgs {
    /// Which pattern: knit (stockinette), plain, twill or satin (not with --wif).
    #[arg(required_unless_present = "wif", conflicts_with = "wif")]
    pub pattern: Option<Pattern>,
    /// A weave draft (WIF 1.1, or 1.2) to weave instead of a built-in pattern: its whole draft is one
    /// repeat (ends along u, picks along v), repeated --repeats times across the tile [default: the
    /// most of 8, 4, 2, 1 leaving 2 texels per yarn]. Also writes the colour of the yarn on top at each
    /// texel, as an 8-bit sRGB PNG named OUTPUT with .colour.png (e.g. map.colour.png, which a scene
    /// naming map.png, and fiberlod render, pick up beside it: the yarn colour, docs/MATH.md §4.6).
    #[arg(long, value_name = "FILE")]
    pub wif: Option<PathBuf>,
    /// Output tangent map: .png (16-bit, t = 2·rgb − 1, coverage in alpha) or .exr (float).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Tile resolution in texels (a power of two ≥ 8).
    #[arg(long, default_value_t = 256)]
    pub resolution: u32,
    /// Pattern cells across the tile [default: 4 for knit, 8 for woven; see --wif for a draft].
    #[arg(long)]
    pub repeats: Option<u32>,
    /// Yarn width as a fraction of the yarn pitch, in (0, 1]; the rest is gap (coverage 0).
    #[arg(long)]
    pub yarn_width: Option<f32>,
    /// Ply/fiber twist angle around the yarn axis, in degrees.
    #[arg(long)]
    pub twist: Option<f32>,
    /// Knit loop dip out of the plane, or woven crimp angle, in degrees.
    #[arg(long)]
    pub dip: Option<f32>,
    /// Seed of the pattern's small deterministic jitter.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Where to write the false-colour preview PNG [default: OUTPUT with .preview.png].
    #[arg(long)]
    pub preview: Option<PathBuf>,
}

/// What the tile is woven from.
enum Source {
    /// A WIF draft and its drawdown.
    Draft(Box<(Draft, Drawdown)>),
    /// A built-in pattern.
    Builtin(Pattern),
}

pub fn run(a: PatternArgs) -> Result<()> {
    // A draft is read (and refused) before any work.
    let source = match (&a.wif, a.pattern) {
        (Some(path), _) => {
            let draft = Draft::load(path)?;
            let weave = draft.drawdown();
            Source::Draft(Box::new((draft, weave)))
        }
        (None, Some(pattern)) => Source::Builtin(pattern),
        (None, None) => anyhow::bail!("give a pattern (knit, plain, twill or satin) or --wif FILE"),
    };
    let mut p = match &source {
        Source::Draft(d) => PatternParams::for_weave(&d.1, a.resolution),
        Source::Builtin(pattern) => PatternParams::default_for(*pattern),
    };
    p.resolution = a.resolution;
    p.seed = a.seed;
    if let Some(v) = a.repeats {
        p.repeats = v;
    }
    if let Some(v) = a.yarn_width {
        p.yarn_width = v;
    }
    if let Some(v) = a.twist {
        p.ply_twist_deg = v;
    }
    if let Some(v) = a.dip {
        p.dip_deg = v;
    }
    let preview = a.preview.clone().unwrap_or_else(|| sibling(&a.output, "preview.png"));
    let colour_path = matches!(source, Source::Draft(..)).then(|| sibling(&a.output, "colour.png"));
    prepare_output(&a.output)?;
    prepare_output(&preview)?;
    let (map, colours): (TangentMap, Option<ColourMap>) = match &source {
        Source::Draft(d) => {
            let (draft, weave) = &**d;
            let (map, tops) = generate_weave(weave, &p).map_err(err_opt(PATTERN_FLAGS))?;
            let colours = ColourMap::of_weave(p.resolution, &tops, &draft.warp.colour, &draft.weft.colour)?;
            (map, Some(colours))
        }
        Source::Builtin(pattern) => (generate(*pattern, &p).map_err(err_opt(PATTERN_FLAGS))?, None),
    };
    // The map and its preview (and a draft's colour map), all or none.
    let mut out = Batch::new();
    out.stage(&a.output, &map.encode(&a.output)?)?;
    out.stage(&preview, &map.encode_preview(&preview)?)?;
    if let (Some(colours), Some(path)) = (&colours, &colour_path) {
        out.stage(path, &colours.encode_png(path)?)?;
    }
    out.commit()?;
    let colour_note = match (&colour_path, &source) {
        (Some(path), Source::Draft(d)) => {
            format!(", colour map {} (a {}×{} draft, {} repeats)", path.display(), d.0.ends(), d.0.picks(), p.repeats)
        }
        _ => String::new(),
    };
    fiberlod_eval::outln!(
        "wrote {} ({}×{}, coverage {:.3}) and preview {}{colour_note}",
        a.output.display(),
        map.width(),
        map.height(),
        map.coverage_mean(),
        preview.display()
    );
    Ok(())
}
