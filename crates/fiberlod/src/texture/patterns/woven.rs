//! The weaves: plain, twill and satin.

use super::*;

// --- woven ------------------------------------------------------------------
//
// Warp yarns run along +v, weft yarns along +u, `harness` of each per weave
// repeat. At a crossing the weave decides which is on top (plain: (i + j)
// even → warp; 2/2 twill: (i − j) mod 4 < 2 → warp; satin: weft only where
// (i − 2j) mod 5 = 0). Between crossings each yarn is visible where it is not
// covered. Crimp: with the states σ_k = ±1 (over / under) at the crossing
// centres along a yarn, the yarn tilts by dip·(σ_{k+1} − σ_k)/2·sin(πf) at
// fraction f between crossings k and k+1 (height ∝ a cosine blend of the
// states): flat on floats, steepest where it passes between two cross yarns.
// Gaps (1 − yarn_width of the pitch on each axis) have c = 0 and carry the
// tangent of the nearer yarn.

/// Largest per-yarn shift of the yarn centre (in pitches).
const WOVEN_SHIFT: f32 = 0.03;

/// Whether warp `i` lies over weft `j`.
fn warp_up(pattern: Pattern, i: i64, j: i64) -> bool {
    match pattern {
        Pattern::Plain => (i + j).rem_euclid(2) == 0,
        Pattern::Twill => (i - j).rem_euclid(4) < 2,
        Pattern::Satin => (i - 2 * j).rem_euclid(5) != 0,
        Pattern::Knit => true,
    }
}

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

pub(super) fn woven_texel(pattern: Pattern, harness: u32, params: &PatternParams, x: u32, y: u32) -> Texel {
    let period = params.resolution / params.repeats;
    let h = i64::from(harness);
    let yarns = i64::from(params.repeats) * h;
    let scale = harness as f32 / period as f32;
    // Local positions in pitches inside the repeat, and the repeat's first yarn.
    let gu = ((x % period) as f32 + 0.5) * scale;
    let gv = ((y % period) as f32 + 0.5) * scale;
    let (base_u, base_v) = (i64::from(x / period) * h, i64::from(y / period) * h);

    let (warp, s_warp) = nearest_yarn(params, 0, base_u, gu, yarns);
    let (weft, s_weft) = nearest_yarn(params, 1, base_v, gv, yarns);
    let in_warp = s_warp.abs() <= 1.0;
    let in_weft = s_weft.abs() <= 1.0;
    let warp_on_top = match (in_warp, in_weft) {
        (true, true) => warp_up(pattern, warp, weft),
        (true, false) => true,
        (false, true) => false,
        // Gap: the nearer yarn lends its tangent.
        (false, false) => s_warp.abs() <= s_weft.abs(),
    };
    let c = if in_warp || in_weft { 1.0 } else { 0.0 };

    // Crimp of the visible yarn along its own length.
    let (index, s, along, along_base, axis) =
        if warp_on_top { (warp, s_warp, gv, base_v, 0) } else { (weft, s_weft, gu, base_u, 1) };
    let state = |k: i64| -> f32 {
        let over =
            if axis == 0 { warp_up(pattern, index, along_base + k) } else { !warp_up(pattern, along_base + k, index) };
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
    Texel { t, c }
}
