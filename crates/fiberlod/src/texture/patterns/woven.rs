//! The weaves: plain, twill, satin and any drawdown (a WIF draft's).

use super::*;
use crate::texture::Drawdown;

// --- woven ------------------------------------------------------------------
//
// Warp yarns run along +v, weft yarns along +u: a drawdown's `width` warps
// and `height` wefts per weave repeat, the repeat `resolution / repeats`
// texels square (so a drawdown that is not square has different warp and
// weft pitches). At a crossing the drawdown decides which is on top (the
// built-ins, `Drawdown::builtin`: plain: (i + j) even → warp; 2/2 twill:
// (i − j) mod 4 < 2 → warp; satin: weft only where (i − 2j) mod 5 = 0). Between crossings each yarn is visible where it is not
// covered. Crimp: with the states σ_k = ±1 (over / under) at the crossing
// centres along a yarn, the yarn tilts by dip·(σ_{k+1} − σ_k)/2·sin(πf) at
// fraction f between crossings k and k+1 (height ∝ a cosine blend of the
// states): flat on floats, steepest where it passes between two cross yarns.
// Gaps (1 − yarn_width of the pitch on each axis) have c = 0 and carry the
// tangent of the nearer yarn.

/// Largest per-yarn shift of the yarn centre (in pitches).
const WOVEN_SHIFT: f32 = 0.03;

/// Per-yarn jitter: (centre shift, twist scale, dip scale). `axis` 0 = warp,
/// 1 = weft; `index` is taken modulo the yarns per tile.
fn yarn_jitter(params: &PatternParams, axis: u64, index: i64, yarns: i64) -> (f32, f32, f32) {
    let k = index.rem_euclid(yarns) as u64;
    let s = params.seed;
    (
        WOVEN_SHIFT * jitter(s, 10 + axis, k, 0),
        1.0 + JITTER_SCALE * jitter(s, 12 + axis, k, 0),
        1.0 + JITTER_SCALE * jitter(s, 14 + axis, k, 0),
    )
}

/// The nearest yarn of one family to position `g` (in pitches, local to the
/// repeat starting at yarn `base`): (global index, signed offset s).
fn nearest_yarn(params: &PatternParams, axis: u64, base: i64, g: f32, yarns: i64) -> (i64, f32) {
    let half = 0.5 * params.yarn_width;
    let k0 = g.floor() as i64;
    let mut best = (base + k0, f32::INFINITY);
    for dk in -1..=1 {
        let k = k0 + dk;
        let (shift, _, _) = yarn_jitter(params, axis, base + k, yarns);
        let s = (g - (k as f32 + 0.5 + shift)) / half;
        if s.abs() < best.1.abs() {
            best = (base + k, s);
        }
    }
    best
}

/// The yarn on top at a texel (in a gap, the nearer yarn): a warp or a
/// weft, and its index in the drawdown's repeat.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Top {
    /// Warp `i` of the repeat (`0..width`).
    Warp(u32),
    /// Weft `j` of the repeat (`0..height`).
    Weft(u32),
}

pub(super) fn woven_texel(weave: &Drawdown, params: &PatternParams, x: u32, y: u32) -> (Texel, Top) {
    let period = params.resolution / params.repeats;
    let (w, h) = (i64::from(weave.width()), i64::from(weave.height()));
    let (yarns_u, yarns_v) = (i64::from(params.repeats) * w, i64::from(params.repeats) * h);
    let scale_u = weave.width() as f32 / period as f32;
    let scale_v = weave.height() as f32 / period as f32;
    // Local positions in pitches inside the repeat, and the repeat's first yarn.
    let gu = ((x % period) as f32 + 0.5) * scale_u;
    let gv = ((y % period) as f32 + 0.5) * scale_v;
    let (base_u, base_v) = (i64::from(x / period) * w, i64::from(y / period) * h);

    let (warp, s_warp) = nearest_yarn(params, 0, base_u, gu, yarns_u);
    let (weft, s_weft) = nearest_yarn(params, 1, base_v, gv, yarns_v);
    let in_warp = s_warp.abs() <= 1.0;
    let in_weft = s_weft.abs() <= 1.0;
    let warp_on_top = match (in_warp, in_weft) {
        (true, true) => weave.warp_up(warp, weft),
        (true, false) => true,
        (false, true) => false,
        // Gap: the nearer yarn lends its tangent.
        (false, false) => s_warp.abs() <= s_weft.abs(),
    };
    let c = if in_warp || in_weft { 1.0 } else { 0.0 };

    // Crimp of the visible yarn along its own length.
    let (index, s, along, along_base, axis, yarns) =
        if warp_on_top { (warp, s_warp, gv, base_v, 0, yarns_u) } else { (weft, s_weft, gu, base_u, 1, yarns_v) };
    let state = |k: i64| -> f32 {
        let over = if axis == 0 { weave.warp_up(index, along_base + k) } else { !weave.warp_up(along_base + k, index) };
        if over {
            1.0
        } else {
            -1.0
        }
    };
    let k = (along - 0.5).floor();
    let f = along - 0.5 - k;
    let k = k as i64;
    let slope = 0.5 * (state(k + 1) - state(k)) * (PI * f).sin();
    let (_, twist_scale, dip_scale) = yarn_jitter(params, axis, index, yarns);
    let theta = params.dip_deg.to_radians() * dip_scale * slope;
    let (d, cross) = if axis == 0 { (Vec2::Y, Vec3::X) } else { (Vec2::X, Vec3::Y) };
    let a = tilted_axis(d, theta);
    let t = ply_fiber(a, cross, s, params.ply_twist_deg.to_radians() * twist_scale);
    let top = if axis == 0 { Top::Warp(index.rem_euclid(w) as u32) } else { Top::Weft(index.rem_euclid(h) as u32) };
    (Texel { t, c }, top)
}
