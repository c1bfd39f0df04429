//! `fiberlod pattern`: a procedural tangent map and its false-colour
//! preview, the tangent map, preview and colour map of a WIF weave draft
//! (DESIGN.md, "Weave drafts (WIF)"), or those of a glTF material's
//! `KHR_materials_anisotropy` (`fiberlod_scene::gltf_material`).

use super::common::{err_opt, prepare_output, sibling, PATTERN_FLAGS};
use anyhow::Result;
use clap::Args;
use fiberlod::fs::Batch;
use fiberlod::texture::wif::Draft;
use fiberlod::texture::{generate, generate_weave, ColourMap, Drawdown, Pattern, PatternParams, TangentMap};
use std::path::PathBuf;

#[derive(Args)]
pub struct PatternArgs {
    /// Which pattern: knit (stockinette), plain, twill or satin (not with --wif or --gltf).
    #[arg(required_unless_present_any = ["wif", "gltf"], conflicts_with_all = ["wif", "gltf"])]
    pub pattern: Option<Pattern>,
    /// A weave draft (WIF 1.1, or 1.2) to weave instead of a built-in pattern: its whole draft is one
    /// repeat (ends along u, picks along v), repeated --repeats times across the tile [default: the
    /// most of 8, 4, 2, 1 leaving 2 texels per yarn]. Also writes the colour of the yarn on top at each
    /// texel, as an 8-bit sRGB PNG named OUTPUT with .colour.png (e.g. map.colour.png), which every
    /// command that reads OUTPUT reads with it.
    #[arg(long, value_name = "FILE")]
    pub wif: Option<PathBuf>,
    /// A glTF (.gltf or .glb) whose material's KHR_materials_anisotropy to read instead of a pattern: its
    /// anisotropyTexture's directions (red, green; turned by anisotropyRotation) run across the grooves, so each
    /// fibre is one turned by 90°; a texel without a direction (mid-grey) is a gap; the texture must be square with
    /// a power-of-two side; without one, the rotation's direction everywhere, --resolution texels a side. The
    /// strength (blue × anisotropyStrength) is not carried, only reported. Also writes the material's base colour
    /// (baseColorTexture × baseColorFactor, at the map's size) as OUTPUT with .colour.png.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["wif", "repeats", "yarn_width", "twist", "dip"])]
    pub gltf: Option<PathBuf>,
    /// With --gltf: the index of the material to read [default: the first with KHR_materials_anisotropy].
    #[arg(long, value_name = "N", requires = "gltf")]
    pub material: Option<usize>,
    /// Output tangent map: .png (16-bit, t = 2·rgb − 1, coverage in alpha) or .exr (float).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Tile resolution in texels (a power of two ≥ 8; with --gltf, the side of a map without an anisotropyTexture).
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
    if let Some(path) = &a.gltf {
        return run_gltf(&a, path);
    }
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

/// `--gltf`: a material's anisotropy as the tangent map, its preview, and
/// its base colour as the colour map, all or none.
fn run_gltf(a: &PatternArgs, path: &std::path::Path) -> Result<()> {
    if !(a.resolution >= 8 && a.resolution.is_power_of_two()) {
        anyhow::bail!("--resolution {}: use a power of two ≥ 8", a.resolution);
    }
    let m = fiberlod_scene::gltf_material::material_maps(path, a.material, a.resolution).map_err(anyhow::Error::msg)?;
    let preview = a.preview.clone().unwrap_or_else(|| sibling(&a.output, "preview.png"));
    let colour_path = sibling(&a.output, "colour.png");
    prepare_output(&a.output)?;
    prepare_output(&preview)?;
    let mut out = Batch::new();
    out.stage(&a.output, &m.map.encode(&a.output)?)?;
    out.stage(&preview, &m.map.encode_preview(&preview)?)?;
    out.stage(&colour_path, &m.colour.encode_png(&colour_path)?)?;
    out.commit()?;
    let from = if m.textured { "the anisotropyTexture" } else { "the anisotropyRotation alone" };
    fiberlod_eval::outln!(
        "wrote {} ({}×{}, coverage {:.3}, from {from} of {}; mean anisotropy strength {:.3}, not carried by the map), \
preview {} and colour map {}",
        a.output.display(),
        m.map.width(),
        m.map.height(),
        m.map.coverage_mean(),
        m.material,
        m.strength_mean,
        preview.display(),
        colour_path.display()
    );
    Ok(())
}
