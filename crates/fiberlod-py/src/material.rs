//! `fiberlod.Material`: a named preset ([`fiberlod::Preset`]) with optional
//! overrides, angles in degrees and albedos as one grey value or RGB, as a
//! scene file's `[material]` table gives them, checked by the same
//! functions (`fiberlod::bsdf::width_from_deg`, `tilt_from_deg`,
//! `check_albedo`).

use fiberlod::{Params, Preset};
use glam::Vec3;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::errors::value_err;

/// The BCSDF's material: R, TT and D lobes (`fiberlod.bsdf.Params`).
///
/// ``Material(preset="demo", *, beta_r=None, alpha_r=None, beta_tt=None,
/// alpha_tt=None, gamma_tt=None, a_r=None, a_tt=None, a_d=None)`` starts from
/// a preset (``fiberlod.PRESETS``: demo, silk, cotton, polyester, fleece,
/// gabardine) and replaces the parameters given: the longitudinal widths
/// ``beta_r``, ``beta_tt`` and the azimuthal width ``gamma_tt`` in degrees
/// (0.5..=90), the tilts ``alpha_r``, ``alpha_tt`` in degrees (-30..=30), and
/// the albedos ``a_r``, ``a_tt``, ``a_d`` as one grey value or three RGB
/// values (finite, non-negative). These are the ranges a scene file's
/// ``[material]`` table accepts.
///
/// Wherever a function takes ``material=``, a preset name works too.
#[pyclass(name = "Material", module = "fiberlod", frozen)]
pub struct Material {
    /// The preset the parameters start from.
    pub preset: Preset,
    /// The parameters (radians).
    pub params: Params,
}

fn albedo(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec3> {
    let rgb = if let Ok(g) = obj.extract::<f32>() {
        Vec3::splat(g)
    } else if let Ok(v) = obj.extract::<Vec<f32>>() {
        match v[..] {
            [r, g, b] => Vec3::new(r, g, b),
            _ => {
                return Err(value_err(format!("{name}: expected one grey value or three RGB values, got {}", v.len())))
            }
        }
    } else {
        return Err(value_err(format!("{name}: expected one grey value or three RGB values")));
    };
    fiberlod::bsdf::check_albedo(name, rgb).map_err(value_err)
}

/// Degrees for display: rounded to 1e-6, so that a preset's 6° reads 6.0
/// rather than the 6.0000001 its `f32` radians give back.
fn degrees(rad: f32) -> f64 {
    (f64::from(rad).to_degrees() * 1e6).round() / 1e6
}

/// A number as Python would write it, without a needless `.0`.
fn num(x: f64) -> String {
    let s = format!("{}", (x * 1e4).round() / 1e4);
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

fn rgb_repr(v: Vec3) -> String {
    if v.x == v.y && v.y == v.z {
        format!("{}", v.x)
    } else {
        format!("({}, {}, {})", v.x, v.y, v.z)
    }
}

#[pymethods]
impl Material {
    #[new]
    #[pyo3(signature = (preset = "demo", *, beta_r = None, alpha_r = None, beta_tt = None, alpha_tt = None, gamma_tt = None, a_r = None, a_tt = None, a_d = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        preset: &str,
        beta_r: Option<f32>,
        alpha_r: Option<f32>,
        beta_tt: Option<f32>,
        alpha_tt: Option<f32>,
        gamma_tt: Option<f32>,
        a_r: Option<&Bound<'_, PyAny>>,
        a_tt: Option<&Bound<'_, PyAny>>,
        a_d: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let preset: Preset = preset.parse().map_err(|e: String| value_err(format!("preset: {e}")))?;
        let mut p = preset.params();
        for (name, v, field) in [
            ("beta_r", beta_r, &mut p.beta_r),
            ("beta_tt", beta_tt, &mut p.beta_tt),
            ("gamma_tt", gamma_tt, &mut p.gamma_tt),
        ] {
            if let Some(v) = v {
                *field = fiberlod::bsdf::width_from_deg(name, v).map_err(value_err)?;
            }
        }
        for (name, v, field) in [("alpha_r", alpha_r, &mut p.alpha_r), ("alpha_tt", alpha_tt, &mut p.alpha_tt)] {
            if let Some(v) = v {
                *field = fiberlod::bsdf::tilt_from_deg(name, v).map_err(value_err)?;
            }
        }
        for (name, v, field) in [("a_r", a_r, &mut p.a_r), ("a_tt", a_tt, &mut p.a_tt), ("a_d", a_d, &mut p.a_d)] {
            if let Some(v) = v {
                *field = albedo(v, name)?;
            }
        }
        Ok(Material { preset, params: p })
    }

    /// The preset names, in order.
    #[staticmethod]
    fn presets() -> Vec<&'static str> {
        Preset::ALL.iter().map(|p| p.name()).collect()
    }

    /// The preset this material started from.
    #[getter]
    fn preset(&self) -> &'static str {
        self.preset.name()
    }

    /// β_R, the R lobe's longitudinal width, degrees.
    #[getter]
    fn beta_r(&self) -> f64 {
        degrees(self.params.beta_r)
    }

    /// α_R, the R lobe's longitudinal shift, degrees.
    #[getter]
    fn alpha_r(&self) -> f64 {
        degrees(self.params.alpha_r)
    }

    /// β_TT, the TT lobe's longitudinal width, degrees.
    #[getter]
    fn beta_tt(&self) -> f64 {
        degrees(self.params.beta_tt)
    }

    /// α_TT, the TT lobe's longitudinal shift, degrees.
    #[getter]
    fn alpha_tt(&self) -> f64 {
        degrees(self.params.alpha_tt)
    }

    /// γ_TT, the TT lobe's azimuthal width, degrees.
    #[getter]
    fn gamma_tt(&self) -> f64 {
        degrees(self.params.gamma_tt)
    }

    /// A_R, the R lobe's RGB albedo.
    #[getter]
    fn a_r(&self) -> (f32, f32, f32) {
        self.params.a_r.into()
    }

    /// A_TT, the TT lobe's RGB albedo.
    #[getter]
    fn a_tt(&self) -> (f32, f32, f32) {
        self.params.a_tt.into()
    }

    /// A_D, the D lobe's RGB albedo.
    #[getter]
    fn a_d(&self) -> (f32, f32, f32) {
        self.params.a_d.into()
    }

    /// The parameters exactly as the library holds them (`Params`): angles
    /// in radians (float32 values), albedos as RGB tuples.
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = &self.params;
        let d = PyDict::new(py);
        for (k, v) in [
            ("beta_r", p.beta_r),
            ("alpha_r", p.alpha_r),
            ("beta_tt", p.beta_tt),
            ("alpha_tt", p.alpha_tt),
            ("gamma_tt", p.gamma_tt),
        ] {
            d.set_item(k, v)?;
        }
        for (k, v) in [("a_r", p.a_r), ("a_tt", p.a_tt), ("a_d", p.a_d)] {
            d.set_item(k, <(f32, f32, f32)>::from(v))?;
        }
        Ok(d)
    }

    /// One line in degrees, as reports print a material (`Params::describe`).
    fn describe(&self) -> String {
        self.params.describe()
    }

    fn __str__(&self) -> String {
        format!("{} ({})", self.preset.name(), self.params.describe())
    }

    fn __repr__(&self) -> String {
        let p = &self.params;
        format!(
            "Material('{}', beta_r={}, alpha_r={}, beta_tt={}, alpha_tt={}, gamma_tt={}, a_r={}, a_tt={}, a_d={})",
            self.preset.name(),
            num(degrees(p.beta_r)),
            num(degrees(p.alpha_r)),
            num(degrees(p.beta_tt)),
            num(degrees(p.alpha_tt)),
            num(degrees(p.gamma_tt)),
            rgb_repr(p.a_r),
            rgb_repr(p.a_tt),
            rgb_repr(p.a_d)
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<Material>().is_ok_and(|o| o.get().params == self.params)
    }

    fn __hash__(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        let p = &self.params;
        for v in [p.beta_r, p.alpha_r, p.beta_tt, p.alpha_tt, p.gamma_tt] {
            v.to_bits().hash(&mut h);
        }
        for v in [p.a_r, p.a_tt, p.a_d] {
            v.to_array().map(f32::to_bits).hash(&mut h);
        }
        h.finish()
    }
}

/// A `material=` argument: a [`Material`] or a preset name (the
/// command line's `--material`, worded as its error is).
pub fn material_arg(obj: &Bound<'_, PyAny>) -> PyResult<Params> {
    if let Ok(m) = obj.cast::<Material>() {
        return Ok(m.get().params);
    }
    if let Ok(s) = obj.cast::<PyString>() {
        let preset: Preset = s.to_cow()?.parse().map_err(|e: String| value_err(format!("material: {e}")))?;
        return Ok(preset.params());
    }
    let ty = obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
    Err(value_err(format!("material: expected a fiberlod.Material or a preset name, got {ty}")))
}
