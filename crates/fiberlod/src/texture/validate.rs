//! The validation policy of a loaded or built map (see the module docs of
//! [`crate::texture`]): what is refused, what is renormalised, and how.

use super::map::Texel;
use crate::error::{Error, Result};
use glam::{DVec3, Vec3};
use std::path::Path;

/// Tangents shorter than this are refused as having zero length.
pub const ZERO_LENGTH: f32 = 0.05;
/// On load, tangents with `| |t| − 1 |` up to this are renormalised; longer or
/// shorter ones are refused.
pub const LOAD_LENGTH_TOLERANCE: f32 = 0.1;
/// [`TangentMap::new`] refuses tangents with `| |t| − 1 |` above this.
pub const NEW_LENGTH_TOLERANCE: f32 = 1e-3;
/// Tangents further than this from unit length count as renormalised in a
/// [`LoadReport`].
pub(crate) const RENORM_EPS: f32 = 1e-6;

/// What [`TangentMap::load_with_report`] did to the file's tangents.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LoadReport {
    /// Texels whose tangent was rescaled to unit length.
    pub renormalised: usize,
    /// The largest `| |t| − 1 |` in the file, before renormalisation.
    pub max_length_error: f32,
}

/// A number with at most 4 decimals and no trailing zeros, for messages.
pub(crate) fn fmt_num(x: f32) -> String {
    let s = format!("{x:.4}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Checks one texel under the policy of the module docs. Returns the stored
/// tangent, its length error and whether it was renormalised.
fn check_texel(t: DVec3, c: f32, tolerance: f32) -> std::result::Result<(Vec3, f32, bool), String> {
    if t.is_nan() {
        return Err("tangent is NaN".into());
    }
    if !t.is_finite() {
        return Err("tangent is infinite".into());
    }
    let len = t.length() as f32;
    if len < ZERO_LENGTH {
        return Err(format!("tangent has zero length (|t| = {} < {})", fmt_num(len), fmt_num(ZERO_LENGTH)));
    }
    let err = (len - 1.0).abs();
    if err > tolerance {
        return Err(format!(
            "tangent length {} is not unit (allowed {}..{})",
            fmt_num(len),
            fmt_num(1.0 - tolerance),
            fmt_num(1.0 + tolerance)
        ));
    }
    if c.is_nan() {
        return Err("coverage is NaN".into());
    }
    if !(0.0..=1.0).contains(&c) {
        return Err(format!("coverage {} is outside [0, 1]", fmt_num(c)));
    }
    Ok((unit64(t), err, err > RENORM_EPS))
}

/// `t / |t|`, formed in `f64` and rounded once, so that every stored
/// tangent is as close to unit length as `f32` allows: the angle formulas
/// of MATH.md §2.1 assume `|t| = 1`, and a tangent 1e-6 off moves φ and
/// `cos²θd` where `wi ≈ −wo`. A tangent already within 2⁻²³ of unit length
/// (what rounding a unit vector to `f32` leaves, 2⁻²⁴ at most) is returned
/// as it is, so `unit(unit(t)) == unit(t)` bit for bit.
pub fn unit(t: Vec3) -> Vec3 {
    unit64(t.as_dvec3())
}

/// [`unit`] of a tangent decoded in `f64` (a PNG's `2·v − 1`): rounded to
/// `f32` once, after the normalisation.
pub(crate) fn unit64(d: DVec3) -> Vec3 {
    let len = d.length();
    let t = d.as_vec3();
    if (len - 1.0).abs() <= f64::from(f32::EPSILON) && t.as_dvec3() == d {
        t
    } else {
        (d / len).as_vec3()
    }
}

/// A texel as decoded, before validation: the tangent in `f64`.
pub(crate) struct RawTexel {
    pub t: DVec3,
    pub c: f32,
}

/// Validates and renormalises every texel.
pub(crate) fn check_all(path: &Path, width: u32, raw: &[RawTexel], tolerance: f32) -> Result<(Vec<Texel>, LoadReport)> {
    let mut report = LoadReport::default();
    let mut texels = Vec::with_capacity(raw.len());
    for (i, r) in raw.iter().enumerate() {
        match check_texel(r.t, r.c, tolerance) {
            Ok((t, err, renormed)) => {
                texels.push(Texel { t, c: r.c });
                report.max_length_error = report.max_length_error.max(err);
                report.renormalised += usize::from(renormed);
            }
            Err(msg) => {
                let w = width as usize;
                return Err(Error::Texel { path: path.to_path_buf(), x: (i % w) as u32, y: (i / w) as u32, msg });
            }
        }
    }
    Ok((texels, report))
}
