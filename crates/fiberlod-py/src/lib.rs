//! `fiberlod` for Python: the library on numpy arrays (`fiberlod._fiberlod`,
//! re-exported by the `fiberlod` package of `python/`).
//!
//! Every function wraps one path of the library or of the command line,
//! named in its docs, and returns what the command line would write: the
//! same images, value for value, and the same numbers. Errors are Python
//! exceptions with the command line's messages ([`errors`]).
//!
//! Conventions (docs/python.md):
//! - images are float32 `(H, W, 3)` linear RGB, row `y` first;
//! - tangent maps are float32 `(H, W, 3)` unit tangents, or `(H, W, 4)` with
//!   the coverage in the fourth channel (the EXR file's RGBA layout);
//! - directions are unit 3-vectors in the map's frame (x along u, y along
//!   v, z the normal); angles are degrees.

use pyo3::prelude::*;
use pyo3::types::PyDict;

mod args;
mod bake;
mod errors;
mod images;
mod maps;
mod material;
mod render;

/// The extension module; `python/fiberlod/__init__.py` re-exports it.
#[pymodule]
#[pyo3(name = "_fiberlod")]
fn fiberlod_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<material::Material>()?;
    m.add_class::<bake::PyBake>()?;
    m.add_function(wrap_pyfunction!(maps::pattern, m)?)?;
    m.add_function(wrap_pyfunction!(maps::load_map, m)?)?;
    m.add_function(wrap_pyfunction!(maps::load_colour, m)?)?;
    m.add_function(wrap_pyfunction!(maps::save_map, m)?)?;
    m.add_function(wrap_pyfunction!(maps::texel_response, m)?)?;
    m.add_function(wrap_pyfunction!(maps::direction, m)?)?;
    m.add_function(wrap_pyfunction!(bake::bake, m)?)?;
    m.add_function(wrap_pyfunction!(bake::bake_options, m)?)?;
    m.add_function(wrap_pyfunction!(bake::load_bake, m)?)?;
    m.add_function(wrap_pyfunction!(render::render_ortho, m)?)?;
    m.add_function(wrap_pyfunction!(render::reference_ortho, m)?)?;
    m.add_function(wrap_pyfunction!(images::rel_mse, m)?)?;
    m.add_function(wrap_pyfunction!(images::mse, m)?)?;
    m.add_function(wrap_pyfunction!(images::flip, m)?)?;
    m.add_function(wrap_pyfunction!(images::exposure_for, m)?)?;
    m.add_function(wrap_pyfunction!(images::to_srgb8, m)?)?;
    m.add_function(wrap_pyfunction!(images::save_image, m)?)?;
    m.add_function(wrap_pyfunction!(images::load_image, m)?)?;

    // The names the arguments take (`fiberlod::Method::ALL`, `Preset::ALL`,
    // `Pattern::ALL`, `texture::fabrics::FABRICS`, `ortho::CONFIGS`).
    let methods: Vec<&str> = fiberlod::Method::ALL.iter().map(|m| m.name()).collect();
    m.add("METHODS", pyo3::types::PyTuple::new(py, &methods)?)?;
    // Every filter name without its variants: the methods and the baseline
    // `separate` (`filter::by_name`); METHODS stays the five methods.
    let filters: Vec<&str> = methods.iter().copied().chain([fiberlod::filter::SEPARATE]).collect();
    m.add("FILTERS", pyo3::types::PyTuple::new(py, filters)?)?;
    let presets: Vec<&str> = fiberlod::Preset::ALL.iter().map(|p| p.name()).collect();
    m.add("PRESETS", pyo3::types::PyTuple::new(py, presets)?)?;
    let patterns: Vec<&str> = fiberlod::texture::Pattern::ALL.iter().map(|p| p.name()).collect();
    m.add("PATTERNS", pyo3::types::PyTuple::new(py, patterns)?)?;
    let fabrics: Vec<&str> = fiberlod::texture::fabrics::FABRICS.iter().map(|f| f.name).collect();
    m.add("FABRICS", pyo3::types::PyTuple::new(py, fabrics)?)?;
    let configs = PyDict::new(py);
    for c in fiberlod::ortho::CONFIGS {
        configs.set_item(c.id, (c.wi_deg, c.wo_deg))?;
    }
    m.add("CONFIGS", configs)?;
    m.add("K_MAX", fiberlod::bake::K_MAX)?;
    m.add("DEFAULT_PPD", images::DEFAULT_PPD)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
