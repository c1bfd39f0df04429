//! Tangent maps: the procedural patterns (`fiberlod pattern`), PNG/EXR
//! files, and the exact per-texel response.

use std::path::PathBuf;

use fiberlod::texture::{generate, Pattern, PatternParams};
use fiberlod::{bsdf, TangentMap};
use numpy::PyArrayDyn;
use pyo3::prelude::*;
use rayon::prelude::*;

use crate::args::{
    colour_to_numpy, dirs_arg, map_arg, map_arg_coloured, map_to_numpy, seed_arg, shape_str, tangents_arg, to_numpy,
    uint_arg,
};
use crate::errors::{value_err, OrPy};
use crate::material::material_arg;

/// The library's names of the pattern parameters → this module's
/// arguments (`fiberlod-cli`'s `PATTERN_FLAGS`, with Python names).
const PATTERN_ARGS: &[(&str, &str)] = &[("ply_twist_deg", "twist"), ("dip_deg", "dip")];

/// A procedural tangent map: ``fiberlod pattern NAME`` without its files
/// (``fiberlod.texture.generate``). ``name`` is knit (stockinette), plain,
/// twill or satin; ``resolution`` a power of two in 8..=8192; ``repeats``
/// the pattern cells across the tile (default 4 for knit, 8 for the
/// weaves); ``yarn_width`` the yarn's share of its pitch, in (0, 1];
/// ``twist`` the ply twist and ``dip`` the knit's loop dip or the weave's
/// crimp, in degrees; ``seed`` seeds the pattern's small jitter.
/// Deterministic: the same arguments give the same map, bit for bit. The
/// coloured built-in fabrics (``FABRICS``) are not patterns: they load as
/// ``load_map("builtin:shot-silk")`` and ``load_colour(...)``.
///
/// Returns float32 unit tangents of shape (H, W, 3), in the map's
/// (T, B, N) frame (x along u to the right, y along v down, z the normal),
/// row ``y`` first: ``t[y, x]``. With ``coverage=True``, shape
/// (H, W, 4) with the coverage (1 on a yarn, 0 in the gaps) in the fourth
/// channel: the layout of the map's EXR file, and what ``bake``,
/// ``reference_ortho`` and ``save_map`` take to keep the gaps.
#[pyfunction]
#[pyo3(
    text_signature = "(name, resolution=256, seed=1, *, repeats=None, yarn_width=None, twist=None, dip=None, coverage=False)"
)]
#[pyo3(signature = (name, resolution = None, seed = None, *, repeats = None, yarn_width = None, twist = None, dip = None, coverage = false))]
#[allow(clippy::too_many_arguments)]
pub fn pattern<'py>(
    py: Python<'py>,
    name: &str,
    resolution: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
    repeats: Option<&Bound<'py, PyAny>>,
    yarn_width: Option<f32>,
    twist: Option<f32>,
    dip: Option<f32>,
    coverage: bool,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    if fiberlod::texture::fabrics::Fabric::named(name).is_some() {
        return Err(value_err(format!(
            "name: '{name}' is a coloured fabric, not a procedural pattern: load_map(\"builtin:{name}\") gives its \
             tangents and load_colour(\"builtin:{name}\") its colour"
        )));
    }
    // `fiberlod pattern`'s own steps (commands/pattern.rs), in its order.
    let p: Pattern = name.parse().py()?;
    let mut params = PatternParams::default_for(p);
    if let Some(v) = resolution {
        params.resolution = uint_arg::<u32>(v, "resolution", &u32::MAX.to_string())?;
    }
    params.seed = seed.map(seed_arg).transpose()?.unwrap_or(1);
    if let Some(v) = repeats {
        params.repeats = uint_arg::<u32>(v, "repeats", &u32::MAX.to_string())?;
    }
    if let Some(v) = yarn_width {
        params.yarn_width = v;
    }
    if let Some(v) = twist {
        params.ply_twist_deg = v;
    }
    if let Some(v) = dip {
        params.dip_deg = v;
    }
    let map = py.detach(|| generate(p, &params)).py_named(PATTERN_ARGS)?;
    map_to_numpy(py, &map, coverage)
}

/// Loads a tangent map as ``fiberlod`` reads a MAP argument: a .png
/// (8 or 16 bit, ``t = 2·rgb − 1``, coverage in alpha) or .exr (float, t
/// itself and coverage in A) file, a .wif weave draft (woven at 256²),
/// ``"builtin:knit"`` (plain, twill, satin) for a default procedural map,
/// or ``"builtin:shot-silk"`` (tartan; ``FABRICS``) for a coloured
/// built-in fabric. ``load_colour`` gives its colour. Every texel is validated and
/// renormalised as the library loads files; a map whose tangents needed
/// more renormalising than quantisation explains gives a ``UserWarning``
/// (the command line's ``warning:`` line).
///
/// Returns (H, W, 3) float32 tangents, or (H, W, 4) with the coverage in the
/// fourth channel when ``coverage=True``. Raises ``OSError``
/// (``FileNotFoundError``, …) when the file cannot be read and
/// ``ValueError`` when its contents are not a tangent map, with the
/// command line's message (``nan.exr: texel (3, 5): tangent is NaN``).
#[pyfunction]
#[pyo3(signature = (path, *, coverage = false))]
pub fn load_map<'py>(path: &Bound<'py, PyAny>, coverage: bool) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    let (map, _) = map_arg_path(path)?;
    map_to_numpy(path.py(), &map, coverage)
}

/// The yarn colour a map source brings, as ``fiberlod`` loads it with the
/// map: for ``m.png`` or ``m.exr`` the colour map beside it,
/// ``m.colour.png`` (sRGB, decoded) or else ``m.colour.exr`` (linear); a
/// .wif draft's or a ``builtin:`` fabric's yarn colours. ``path`` is what
/// ``load_map`` takes. Returns (H, W, 3) float32 linear RGB in [0, 1]
/// (``colour[y, x]``, the map's texel order), or ``None`` when the source
/// has no colour (a procedural pattern, a map file with no colour map
/// beside it). A colour map of another size than its tangent map, or with
/// a channel outside [0, 1], is a ``ValueError`` naming the file.
#[pyfunction]
pub fn load_colour<'py>(path: &Bound<'py, PyAny>) -> PyResult<Option<Bound<'py, PyArrayDyn<f32>>>> {
    let (map, _) = map_arg_path(path)?;
    colour_to_numpy(path.py(), &map)
}

/// [`map_arg`] for an argument that must be a path.
fn map_arg_path(path: &Bound<'_, PyAny>) -> PyResult<(TangentMap, String)> {
    if !crate::args::is_path(path) {
        return Err(value_err(
            "path: expected a path (str or os.PathLike), \"builtin:<pattern>\" or \"builtin:<fabric>\"",
        ));
    }
    map_arg(path, "path")
}

/// Saves a tangent map by its extension, whole or not at all
/// (``TangentMap::save``): .png as 16-bit RGBA (``rgb = (t + 1)/2``,
/// coverage in alpha), .exr as float RGBA (bit-exact on reload).
/// ``tangents`` is (H, W, 3) (coverage 1) or (H, W, 4) with the coverage in
/// the fourth channel; each tangent must be unit within 1e-3 (it is
/// renormalised) and each coverage in [0, 1]. With ``preview``, also writes
/// the false-colour preview PNG that ``fiberlod pattern`` writes beside a
/// map. Folders are not created.
#[pyfunction]
#[pyo3(signature = (path, tangents, *, preview = None))]
pub fn save_map(py: Python<'_>, path: PathBuf, tangents: &Bound<'_, PyAny>, preview: Option<PathBuf>) -> PyResult<()> {
    let map = tangents_arg(tangents, "tangents")?;
    // Both files, or neither, as `fiberlod pattern` writes them.
    py.detach(|| -> fiberlod::Result<()> {
        let mut out = fiberlod::fs::Batch::new();
        out.stage(&path, &map.encode(&path)?)?;
        if let Some(preview) = &preview {
            out.stage(preview, &map.encode_preview(preview)?)?;
        }
        out.commit()
    })
    .py()
}

/// The exact response of every texel, ``ρ = c · S(t; wi, wo) · cos θi``
/// under unit irradiance (``fiberlod.bsdf.response``): what the exact
/// reference averages over each pixel's footprint. ``tangents`` is an
/// array ((H, W, 3) or (H, W, 4) with coverage), a map file or
/// ``"builtin:<pattern>"``; ``wi`` (towards the light) and ``wo`` (towards
/// the camera) are unit 3-vectors in the map's frame; ``material`` a
/// ``Material`` or a preset name. A coloured map (``colour=``, linear RGB
/// (H, W, 3) in [0, 1], or the colour its source brought) gives
/// ``c · (S_R + rgb ⊙ (S_TT + S_D)) · cos θi`` (``bsdf::response_coloured``:
/// R stays white). Returns (H, W, 3) float32 linear RGB.
#[pyfunction]
#[pyo3(text_signature = "(tangents, wi, wo, material='demo', *, colour=None)")]
#[pyo3(signature = (tangents, wi, wo, material = None, *, colour = None))]
pub fn texel_response<'py>(
    py: Python<'py>,
    tangents: &Bound<'py, PyAny>,
    wi: &Bound<'py, PyAny>,
    wo: &Bound<'py, PyAny>,
    material: Option<&Bound<'py, PyAny>>,
    colour: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    let (map, _) = map_arg_coloured(tangents, "tangents", colour)?;
    let wi = one_dir(wi, "wi")?;
    let wo = one_dir(wo, "wo")?;
    let params = material.map(material_arg).transpose()?.unwrap_or_default();
    let data: Vec<f32> = py.detach(|| match map.colour() {
        None => {
            map.texels().par_iter().flat_map_iter(|x| bsdf::response(&params, x.t, x.c, wi, wo).to_array()).collect()
        }
        Some(rgb) => map
            .texels()
            .par_iter()
            .zip(rgb)
            .flat_map_iter(|(x, c)| bsdf::response_coloured(&params, x.t, x.c, *c, wi, wo).to_array())
            .collect(),
    });
    to_numpy(py, data, &[map.height() as usize, map.width() as usize, 3])
}

/// One unit direction of shape (3,).
pub fn one_dir(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<glam::Vec3> {
    let (d, lead) = dirs_arg(obj, name)?;
    if !lead.is_empty() {
        let shape = [&lead[..], &[3]].concat();
        return Err(value_err(format!(
            "{name}: expected one direction of shape (3,), got shape {}",
            shape_str(&shape)
        )));
    }
    Ok(d[0])
}

/// The unit direction at ``theta`` degrees from the normal and azimuth
/// ``phi`` degrees, ``(sin θ cos φ, sin θ sin φ, cos θ)`` in float32
/// (``fiberlod.bsdf.dir_from_deg``): exactly what ``fiberlod render-ortho
/// --wi θ,φ`` uses. θ > 90 points below the plane (a light behind the
/// cloth). Returns shape (3,).
#[pyfunction]
pub fn direction(py: Python<'_>, theta: f32, phi: f32) -> PyResult<Bound<'_, PyArrayDyn<f32>>> {
    // `fiberlod-cli`'s `parse_angles`: finite, θ in 0..=180.
    if !theta.is_finite() || !phi.is_finite() {
        return Err(value_err(format!("direction: '{theta},{phi}' is not finite")));
    }
    if !(0.0..=180.0).contains(&theta) {
        return Err(value_err(format!("theta: θ = {theta}° is outside 0..=180")));
    }
    to_numpy(py, bsdf::dir_from_deg(theta, phi).to_array().to_vec(), &[3])
}
