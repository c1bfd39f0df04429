//! Reading Python arguments: float32 arrays of a stated shape, unit
//! directions, tangent maps (an array, a file or a built-in pattern),
//! images, sizes and seeds. Every error names the argument, and where the
//! command line has the same check, words it as the command line does.

use std::path::PathBuf;

use fiberlod::texture::{unit, Texel};
use fiberlod::{Image, TangentMap};
use glam::Vec3;
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyString, PyTuple};

use crate::errors::{to_py, value_err, OrPy};

/// An array argument read as float32 (anything numpy's
/// `asarray(x, dtype=float32)` takes): its shape and values, row-major.
pub struct F32Array {
    /// numpy's shape.
    pub shape: Vec<usize>,
    /// The values, row-major.
    pub data: Vec<f32>,
}

impl F32Array {
    /// `obj` as float32, named `name` in errors.
    pub fn new(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<F32Array> {
        let py = obj.py();
        let np = py.import("numpy")?;
        let kwargs = pyo3::types::PyDict::new(py);
        kwargs.set_item("dtype", np.getattr("float32")?)?;
        let arr = np
            .call_method("asarray", (obj,), Some(&kwargs))
            .map_err(|e| value_err(format!("{name}: cannot be read as a float32 array ({})", e.value(py))))?;
        // `asarray` keeps a scalar's shape (); `ascontiguousarray` would make it (1,).
        let shape = arr.cast::<PyArrayDyn<f32>>().map_err(|e| value_err(format!("{name}: {e}")))?.shape().to_vec();
        let flat = np.call_method1("ascontiguousarray", (arr,))?;
        let flat = flat.cast_into::<PyArrayDyn<f32>>().map_err(|e| value_err(format!("{name}: {e}")))?;
        let ro = flat.readonly();
        let data = ro.as_slice().map_err(|e| value_err(format!("{name}: {e}")))?.to_vec();
        Ok(F32Array { shape, data })
    }

    /// The shape as numpy prints it: `(5, 3)`.
    pub fn shape_str(&self) -> String {
        shape_str(&self.shape)
    }
}

/// A shape as numpy prints it.
pub fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// A new numpy array of `shape` holding `data` (row-major).
pub fn to_numpy<'py, T: numpy::Element>(
    py: Python<'py>,
    data: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    PyArray1::from_vec(py, data).reshape(shape)
}

/// An image `(H, W, 3)` as a numpy array.
pub fn image_to_numpy<'py>(py: Python<'py>, img: &Image) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    let data = img.data.iter().flat_map(|v| v.to_array()).collect();
    to_numpy(py, data, &[img.height as usize, img.width as usize, 3])
}

/// A tangent map as `(H, W, 3)` tangents, or `(H, W, 4)` with the coverage
/// in the fourth channel when `coverage` is set.
pub fn map_to_numpy<'py>(py: Python<'py>, map: &TangentMap, coverage: bool) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    let (w, h) = (map.width() as usize, map.height() as usize);
    let data: Vec<f32> = if coverage {
        map.texels().iter().flat_map(|t| [t.t.x, t.t.y, t.t.z, t.c]).collect()
    } else {
        map.texels().iter().flat_map(|t| t.t.to_array()).collect()
    };
    to_numpy(py, data, &[h, w, if coverage { 4 } else { 3 }])
}

/// A linear RGB image argument of shape `(H, W, 3)`. With `finite`, every
/// value must be finite (the check of `fiberlod diff`, which names the file
/// where this names the argument: `test: pixel (3, 5) is NaN, not a finite
/// radiance`).
pub fn image_arg(obj: &Bound<'_, PyAny>, name: &str, finite: bool) -> PyResult<Image> {
    let a = F32Array::new(obj, name)?;
    let [h, w, 3] = a.shape[..] else {
        return Err(value_err(format!("{name}: expected an image of shape (H, W, 3), got shape {}", a.shape_str())));
    };
    if h == 0 || w == 0 {
        return Err(value_err(format!("{name}: the image is empty, shape {}", a.shape_str())));
    }
    let (w32, h32) = (dim(w, name)?, dim(h, name)?);
    let data = a.data.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
    let img = Image { width: w32, height: h32, data };
    if let Some((x, y, v)) = img.first_non_finite().filter(|_| finite) {
        return Err(value_err(format!("{name}: pixel ({x}, {y}) is {v}, not a finite radiance")));
    }
    Ok(img)
}

fn dim(n: usize, name: &str) -> PyResult<u32> {
    u32::try_from(n).map_err(|_| value_err(format!("{name}: {n} pixels is too large")))
}

/// `(H, W, 3)` tangents (coverage 1) or `(H, W, 4)` with coverage in the
/// fourth channel, as a [`TangentMap`] under the library's in-memory policy
/// ([`TangentMap::new`]: tangents within 1e-3 of unit length, coverage in
/// [0, 1], nothing NaN). Its texel errors name the argument where the
/// library names `<memory>`: `tangents: texel (3, 5): tangent is NaN`
/// (column 3, row 5: `tangents[5, 3]`).
pub fn tangents_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<TangentMap> {
    let a = F32Array::new(obj, name)?;
    let (h, w, ch) = match a.shape[..] {
        [h, w, ch @ (3 | 4)] => (h, w, ch),
        _ => {
            return Err(value_err(format!(
                "{name}: expected tangents of shape (H, W, 3), or (H, W, 4) with coverage in the fourth channel, got shape {}",
                a.shape_str()
            )))
        }
    };
    let texels = a
        .data
        .chunks_exact(ch)
        .map(|c| Texel { t: Vec3::new(c[0], c[1], c[2]), c: if ch == 4 { c[3] } else { 1.0 } })
        .collect();
    TangentMap::new(dim(w, name)?, dim(h, name)?, texels).map_err(|e| match e {
        fiberlod::Error::Texel { x, y, msg, .. } => value_err(format!("{name}: texel ({x}, {y}): {msg}")),
        fiberlod::Error::Param { msg, .. } => value_err(format!("{name}: {msg}")),
        other => to_py(other, &[]),
    })
}

/// A `colour=` argument for a `w × h` map: float32 linear RGB of shape
/// `(H, W, 3)`, every channel finite and in [0, 1] (what
/// [`TangentMap::with_colour`] takes), row-major as the map's texels. Its
/// errors name the argument and, for a bad value, the texel as
/// [`tangents_arg`] names it: `colour: texel (3, 5): channel G is 1.5, not
/// in [0, 1]` (column 3, row 5: `colour[5, 3]`).
pub fn colour_arg(obj: &Bound<'_, PyAny>, name: &str, w: u32, h: u32) -> PyResult<Vec<Vec3>> {
    let a = F32Array::new(obj, name)?;
    let want = [h as usize, w as usize, 3];
    if a.shape != want {
        let [_, _, 3] = a.shape[..] else {
            return Err(value_err(format!(
                "{name}: expected linear RGB of shape (H, W, 3), got shape {}",
                a.shape_str()
            )));
        };
        return Err(value_err(format!(
            "{name}: shape {} does not match the tangent map's {} (one linear RGB colour per texel)",
            a.shape_str(),
            shape_str(&want)
        )));
    }
    let colour: Vec<Vec3> = a.data.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
    for (i, c) in colour.iter().enumerate() {
        if let Some((ch, v)) = ["R", "G", "B"].iter().zip(c.to_array()).find(|(_, v)| !(0.0..=1.0).contains(v)) {
            let (x, y) = (i % w as usize, i / w as usize);
            return Err(value_err(format!(
                "{name}: texel ({x}, {y}): channel {ch} is {v}, not in [0, 1] (linear RGB)"
            )));
        }
    }
    Ok(colour)
}

/// `map` with the colour of a `colour=` argument ([`colour_arg`]) in place
/// of any it had; `map` as it is when `colour` is `None`.
pub fn with_colour_arg(map: TangentMap, colour: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<TangentMap> {
    let Some(obj) = colour else { return Ok(map) };
    let rgb = colour_arg(obj, name, map.width(), map.height())?;
    // `colour_arg` has checked what `with_colour` checks; an error here
    // would be a disagreement between the two, still named.
    map.with_colour(rgb).map_err(|e| value_err(format!("{name}: {e}")))
}

/// The map's colour as `(H, W, 3)` linear float32, or `None` when it has none.
pub fn colour_to_numpy<'py>(py: Python<'py>, map: &TangentMap) -> PyResult<Option<Bound<'py, PyArrayDyn<f32>>>> {
    let Some(rgb) = map.colour() else { return Ok(None) };
    let data = rgb.iter().flat_map(|c| c.to_array()).collect();
    to_numpy(py, data, &[map.height() as usize, map.width() as usize, 3]).map(Some)
}

/// `builtin:<pattern>`, `builtin:<fabric>` (coloured), a .png/.exr file
/// (with its colour map beside it, if any) or a .wif draft, as the command
/// line loads a `MAP` argument ([`fiberlod::texture::load_source`]), with its warning
/// about renormalised tangents raised as a Python `UserWarning`.
pub fn load_map_source(py: Python<'_>, source: &str) -> PyResult<TangentMap> {
    let (map, warning) = py.detach(|| fiberlod::texture::load_source(source)).py()?;
    if let Some(msg) = warning {
        let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
        PyErr::warn(py, category.as_any(), &std::ffi::CString::new(msg).unwrap_or_default(), 1)?;
    }
    Ok(map)
}

/// Whether `obj` names a file: a `str` or an `os.PathLike`.
pub fn is_path(obj: &Bound<'_, PyAny>) -> bool {
    obj.is_instance_of::<PyString>() || obj.hasattr("__fspath__").unwrap_or(false)
}

/// A path argument as text (a `str` or an `os.PathLike`).
pub fn path_text(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<String> {
    let p: PathBuf = obj.extract().map_err(|_| value_err(format!("{name}: expected a path (str or os.PathLike)")))?;
    Ok(p.to_string_lossy().into_owned())
}

/// A tangent map argument: an array ([`tangents_arg`]), a file path or
/// `builtin:<pattern>` ([`load_map_source`]), or a [`crate::bake::PyBake`]
/// (its level 0, the map it was baked from). Also returns what names the
/// map in messages: the path, or the argument's name.
pub fn map_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(TangentMap, String)> {
    map_arg_coloured(obj, name, None)
}

/// [`map_arg`] with a `colour=` argument: given, it replaces whatever
/// colour the source brought (a colour map beside the file, a fabric's
/// yarns, a bake's colour) or colours an uncoloured map
/// ([`with_colour_arg`]).
pub fn map_arg_coloured(
    obj: &Bound<'_, PyAny>,
    name: &str,
    colour: Option<&Bound<'_, PyAny>>,
) -> PyResult<(TangentMap, String)> {
    let (map, label) = map_arg_plain(obj, name)?;
    Ok((with_colour_arg(map, colour, "colour")?, label))
}

fn map_arg_plain(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(TangentMap, String)> {
    if let Ok(b) = obj.cast::<crate::bake::PyBake>() {
        return Ok((b.get().map()?, name.to_string()));
    }
    if is_path(obj) {
        let source = path_text(obj, name)?;
        let map = load_map_source(obj.py(), &source)?;
        return Ok((map, source));
    }
    Ok((tangents_arg(obj, name)?, name.to_string()))
}

/// How far a direction's length may be from 1: the library's tolerance for
/// tangents built in memory ([`fiberlod::texture::NEW_LENGTH_TOLERANCE`]).
const DIRECTION_TOLERANCE: f32 = fiberlod::texture::NEW_LENGTH_TOLERANCE;

/// Below this length error a direction is used as given: float32 rounding
/// of a unit vector (what `bsdf::dir_from_deg` returns, and what the
/// command line uses as it is) stays well inside it. The library's own
/// threshold for counting a tangent as renormalised (`RENORM_EPS`).
const DIRECTION_AS_GIVEN: f32 = 1e-6;

/// One unit direction: used as given within [`DIRECTION_AS_GIVEN`] of unit
/// length (so `direction(θ, φ)` is the command line's `--wi θ,φ` bit for
/// bit), renormalised with [`unit`] up to [`DIRECTION_TOLERANCE`], refused
/// beyond. `what` names it in errors.
pub fn unit_dir(v: Vec3, what: &str) -> PyResult<Vec3> {
    if !v.is_finite() {
        return Err(value_err(format!("{what}: ({}, {}, {}) is not finite", v.x, v.y, v.z)));
    }
    let len = v.length();
    if (len - 1.0).abs() > DIRECTION_TOLERANCE {
        return Err(value_err(format!(
            "{what}: ({}, {}, {}) has length {len}, not 1 (a direction must be a unit vector within {DIRECTION_TOLERANCE}; \
             fiberlod.direction(theta, phi) makes one from angles)",
            v.x, v.y, v.z
        )));
    }
    Ok(if (len - 1.0).abs() <= DIRECTION_AS_GIVEN { v } else { unit(v) })
}

/// Unit directions: one `(3,)` or any `(..., 3)`; also returns the
/// leading shape (empty for one direction).
pub fn dirs_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<Vec3>, Vec<usize>)> {
    let a = F32Array::new(obj, name)?;
    if a.shape.last() != Some(&3) {
        return Err(value_err(format!(
            "{name}: expected a direction of shape (3,) or (N, 3), got shape {}",
            a.shape_str()
        )));
    }
    let lead = a.shape[..a.shape.len() - 1].to_vec();
    let one = lead.is_empty();
    let dirs = a
        .data
        .chunks_exact(3)
        .enumerate()
        .map(|(i, c)| {
            let what = if one { name.to_string() } else { format!("{name}: row {i}") };
            unit_dir(Vec3::new(c[0], c[1], c[2]), &what)
        })
        .collect::<PyResult<Vec<_>>>()?;
    Ok((dirs, lead))
}

/// A non-negative integer argument that fits `T`, or a `ValueError` naming
/// it (pyo3 alone raises `OverflowError` for a negative one).
pub fn uint_arg<'py, T: pyo3::conversion::FromPyObjectOwned<'py>>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    max: &str,
) -> PyResult<T> {
    obj.extract::<T>().map_err(|_| {
        let shown = obj.repr().map(|r| r.to_string()).unwrap_or_else(|_| "?".into());
        value_err(format!("{name}: {shown} is not an integer in 0..={max}"))
    })
}

/// A seed: any integer in `0..=u64::MAX`.
pub fn seed_arg(obj: &Bound<'_, PyAny>) -> PyResult<u64> {
    uint_arg::<u64>(obj, "seed", &u64::MAX.to_string())
}

/// An image size: `N` or `(W, H)`, each in 1..=16384, as `fiberlod-cli`'s
/// `parse_size` takes `--size` (and words its error).
pub fn size_arg(obj: &Bound<'_, PyAny>) -> PyResult<(u32, u32)> {
    let one = |o: &Bound<'_, PyAny>| -> PyResult<u32> {
        let bad = || {
            let shown = o.str().map(|r| r.to_string()).unwrap_or_else(|_| "?".into());
            value_err(format!("size: '{shown}' is not a size in 1..=16384"))
        };
        match o.extract::<i64>() {
            Ok(v) if (1..=16384).contains(&v) => Ok(v as u32),
            _ => Err(bad()),
        }
    };
    if let Ok(t) = obj.cast::<PyTuple>() {
        if t.len() != 2 {
            return Err(value_err(format!("size: expected N or (W, H), got a tuple of {}", t.len())));
        }
        return Ok((one(&t.get_item(0)?)?, one(&t.get_item(1)?)?));
    }
    if let Ok(l) = obj.cast::<pyo3::types::PyList>() {
        if l.len() == 2 {
            return Ok((one(&l.get_item(0)?)?, one(&l.get_item(1)?)?));
        }
    }
    let n = one(obj)?;
    Ok((n, n))
}

/// `(wi, wo)` and a label: a standard configuration by id
/// ([`fiberlod::ortho::config`], e.g. `"B1"`), or a pair of unit
/// directions `(wi, wo)`.
pub fn light_arg(obj: &Bound<'_, PyAny>) -> PyResult<(Vec3, Vec3, String)> {
    if let Ok(s) = obj.cast::<PyString>() {
        let id = s.to_cow()?;
        let c = fiberlod::ortho::config(&id).py()?;
        return Ok((c.wi(), c.wo(), c.id.to_string()));
    }
    let pair: Vec<Bound<'_, PyAny>> = obj.extract().map_err(|_| {
        value_err("config: expected a configuration id such as \"B1\" or a pair of unit directions (wi, wo)")
    })?;
    if pair.len() != 2 {
        return Err(value_err(format!(
            "config: expected a pair of unit directions (wi, wo), got {} items",
            pair.len()
        )));
    }
    let one = |o: &Bound<'_, PyAny>, name: &str| -> PyResult<Vec3> {
        let (d, lead) = dirs_arg(o, name)?;
        if !lead.is_empty() {
            return Err(value_err(format!(
                "{name}: expected one direction of shape (3,), got shape {}",
                shape_str(&[&lead[..], &[3]].concat())
            )));
        }
        Ok(d[0])
    };
    Ok((one(&pair[0], "wi")?, one(&pair[1], "wo")?, "explicit".into()))
}
