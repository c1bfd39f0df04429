//! The plane-ortho scene on the CPU (`fiberlod::ortho`) and its exact
//! reference (`fiberlod::reference`), as `fiberlod render-ortho` renders
//! them (commands/render_ortho.rs), returning the linear images instead of
//! writing them.

use fiberlod::bake::Bake;
use fiberlod::filter::Method;
use fiberlod::ortho::{self, OrthoView};
use fiberlod::{reference, Params, TangentMap};
use glam::Vec3;
use numpy::PyArrayDyn;
use pyo3::prelude::*;

use crate::args::{image_to_numpy, light_arg, map_arg_coloured, size_arg};
use crate::bake::{filter_arg, k_arg, PyBake};
use crate::errors::{value_err, OrPy};
use crate::material::material_arg;

/// The view of `fiberlod render-ortho`'s `--lod`, `--size` and `--offset`,
/// checked as it checks them against a map of side `n`.
fn view_arg(lod: f32, size: &Bound<'_, PyAny>, offset: (f32, f32), n: u32) -> PyResult<OrthoView> {
    let (w, h) = size_arg(size)?;
    if !offset.0.is_finite() || !offset.1.is_finite() {
        return Err(value_err(format!("offset: '{},{}' is not finite", offset.0, offset.1)));
    }
    if [offset.0, offset.1].iter().any(|o| o.abs() > 1e6) {
        return Err(value_err(format!(
            "offset {},{}: each offset must be within ±1e6 texels (the map tiles)",
            offset.0, offset.1
        )));
    }
    let max_lod = n.trailing_zeros() as f32;
    if lod.is_nan() || lod < 0.0 || lod > max_lod {
        return Err(value_err(format!("lod {lod}: outside this map's pyramid range 0..={max_lod}")));
    }
    Ok(OrthoView { width: w, height: h, lod, offset })
}

/// What the common arguments give: directions, material, view.
struct Scene {
    wi: Vec3,
    wo: Vec3,
    params: Params,
    view: OrthoView,
}

fn scene_args(
    config: &Bound<'_, PyAny>,
    lod: f32,
    size: &Bound<'_, PyAny>,
    offset: (f32, f32),
    material: Option<&Bound<'_, PyAny>>,
    n: u32,
) -> PyResult<Scene> {
    let (wi, wo, _) = light_arg(config)?;
    let view = view_arg(lod, size, offset, n)?;
    let params = material.map(material_arg).transpose()?.unwrap_or_default();
    Ok(Scene { wi, wo, params, view })
}

/// The plane-ortho scene rendered with one method on the CPU
/// (``fiberlod.ortho::render``): an orthographic camera over the tiled
/// plane, pixel (x, y) covering texels ``[x·2^lod + ox, (x+1)·2^lod + ox)``
/// (likewise in y), each shaded from the bake's trilinear lookup at its
/// centre and ``lod``. ``fiberlod render-ortho``'s image, value for value.
///
/// ``bake`` is a ``Bake``, or a map (array, path or ``"builtin:<pattern>"``)
/// baked on the fly as the command line does (``bake_options(method, k)``,
/// seed 1). ``method`` is naive, toksvig, moments, vmf-paper, vmf, the
/// baseline separate (the footprint's mean colour times uncoloured vmf; vmf
/// on an uncoloured bake), a vmf variant (vmf:near, …) or "reference" (the
/// exact reference of the bake's map). ``config`` is a standard configuration id (``fiberlod.CONFIGS``:
/// F1–F4 front-lit, B1–B4 back-lit) or a pair of unit directions
/// ``(wi, wo)``. ``size`` is N or (W, H). ``colour`` (linear RGB, (H, W,
/// 3) in [0, 1]) colours a map given as an array, path or name, replacing
/// any colour it brought, before it is baked; a ``Bake`` keeps the colour
/// it was baked with, and ``colour`` with a ``Bake`` is refused (bake the
/// map with ``colour=``). Returns (H, W, 3) float32 linear radiance under
/// unit irradiance.
#[pyfunction]
#[pyo3(signature = (bake, method, config = None, lod = 3.0, size = None, *, offset = (0.0, 0.0), material = None, k = None, colour = None))]
#[pyo3(
    text_signature = "(bake, method, config='B1', lod=3.0, size=256, *, offset=(0.0, 0.0), material='demo', k=16, colour=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn render_ortho<'py>(
    py: Python<'py>,
    bake: &Bound<'py, PyAny>,
    method: &str,
    config: Option<&Bound<'py, PyAny>>,
    lod: f32,
    size: Option<&Bound<'py, PyAny>>,
    offset: (f32, f32),
    material: Option<&Bound<'py, PyAny>>,
    k: Option<&Bound<'py, PyAny>>,
    colour: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    let (config, size) = defaults(py, config, size)?;
    // The source: a bake as given, or a map to bake (as without --bake).
    let given = bake.cast::<PyBake>().ok().map(|b| b.get().bake.clone());
    if given.is_some() && colour.is_some() {
        return Err(value_err(
            "colour: a Bake keeps the colour it was baked with; bake the map with colour= (fiberlod.bake(tangents, colour=...))",
        ));
    }
    let map = match &given {
        Some(_) => None,
        None => {
            let (map, label) = map_arg_coloured(bake, "bake", colour)?;
            map.require_pow2_square(std::path::Path::new(&label)).py()?;
            Some(map)
        }
    };
    let n = given.as_ref().map_or_else(|| map.as_ref().map_or(0, |m| m.width()), |b| b.size());
    let s = scene_args(&config, lod, &size, offset, material, n)?;
    let img = if method == "reference" {
        let map = match map {
            Some(m) => m,
            None => bake.cast::<PyBake>().map_err(|e| value_err(e.to_string()))?.get().map()?,
        };
        py.detach(|| reference::render(&map, &s.params, &s.view, s.wi, s.wo))
    } else {
        let f = filter_arg(method, s.params)?;
        let owned;
        let b: &Bake = match (&given, &map) {
            (Some(b), _) => b,
            (None, Some(m)) => {
                let kk = k.map(k_arg).transpose()?.unwrap_or(16);
                let opts = method
                    .parse::<Method>()
                    .map_or(fiberlod::BakeOptions { k: kk, ..Default::default() }, |m| m.bake_options(kk, 1));
                opts.validate().py()?;
                owned = py.detach(|| Bake::new(m, opts)).py()?;
                &owned
            }
            (None, None) => unreachable!("a map was read when no bake was given"),
        };
        let f: &dyn fiberlod::Filter = f.as_ref();
        py.detach(|| ortho::render(b, f, &s.view, s.wi, s.wo)).py()?
    };
    image_to_numpy(py, &img)
}

/// `config="B1"` and `size=256`, `fiberlod render-ortho`'s defaults.
fn defaults<'py>(
    py: Python<'py>,
    config: Option<&Bound<'py, PyAny>>,
    size: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let config = match config {
        Some(c) => c.clone(),
        None => "B1".into_pyobject(py)?.into_any(),
    };
    let size = match size {
        Some(s) => s.clone(),
        None => 256u32.into_pyobject(py)?.into_any(),
    };
    Ok((config, size))
}

/// The exact reference of the plane-ortho scene (``fiberlod.reference::render``):
/// each pixel the exact mean of the texel responses over its footprint,
/// with fractional weights for texels it covers in part, summed in f64.
/// ``tangents`` is an array ((H, W, 3), or (H, W, 4) with coverage), a map
/// path, ``"builtin:<pattern>"`` or ``"builtin:<fabric>"`` or a ``Bake``
/// (its level 0, with its colour). A coloured map's texels respond with
/// their yarn's colour in TT and D (``bsdf::response_coloured``);
/// ``colour`` (linear RGB, (H, W, 3) in [0, 1]) replaces any colour the
/// source brought. Other arguments as ``render_ortho``'s. Returns (H, W, 3)
/// float32 linear radiance; ``fiberlod render-ortho --method reference``'s
/// image, value for value.
#[pyfunction]
#[pyo3(signature = (tangents, config = None, lod = 3.0, size = None, *, offset = (0.0, 0.0), material = None, colour = None))]
#[pyo3(
    text_signature = "(tangents, config='B1', lod=3.0, size=256, *, offset=(0.0, 0.0), material='demo', colour=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn reference_ortho<'py>(
    py: Python<'py>,
    tangents: &Bound<'py, PyAny>,
    config: Option<&Bound<'py, PyAny>>,
    lod: f32,
    size: Option<&Bound<'py, PyAny>>,
    offset: (f32, f32),
    material: Option<&Bound<'py, PyAny>>,
    colour: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    let (config, size) = defaults(py, config, size)?;
    let (map, label): (TangentMap, String) = map_arg_coloured(tangents, "tangents", colour)?;
    map.require_pow2_square(std::path::Path::new(&label)).py()?;
    let s = scene_args(&config, lod, &size, offset, material, map.width())?;
    let img = py.detach(|| reference::render(&map, &s.params, &s.view, s.wi, s.wo));
    image_to_numpy(py, &img)
}
