//! The stockinette knit.

use super::*;

// --- knit -------------------------------------------------------------------
//
// Stockinette face, one stitch per square cell (ξ across, η down, both in
// [0, 1) per cell; `repeats` wales and `repeats` courses per tile). Each stitch
// is a loop of one course, all courses running to +u (knitted in the round):
//
// - front layer: the two legs of the V. They run from the apex (bottom
//   centre, η = KNIT_ETA1 > 1, reaching into the notch of the V below) up to
//   the top corners (η = KNIT_ETA0 < 0, beside the apex of the V above); a V
//   is 1.5 courses tall, so the V's of a wale nest. A leg's distance from the
//   wale centre grows as (distance from the apex)^1.5: the two legs lie side
//   by side low down and splay out at the top (about 20° from v there). The
//   apex ends are rounded. The yarn goes *up* the left leg (tangent ≈ (−x, −y)
//   in (u, v)) and *down* the right leg (≈ (−x, +y)). Along a leg the yarn
//   emerges from the back at its start and dives back at its end: the tilt is
//   dip·cos(πλ) for the travelled fraction λ ∈ [0, 1] (height ∝ sin(πλ)).
// - back layer, visible only in the openings between legs: the loop head,
//   an upward arc joining the tops of the two legs (travel +u), and the
//   sinker, a downward arc joining this stitch's right apex to the next
//   wale's left apex (travel +u). Both have tilt −dip·cos(πτ), continuing the
//   dive of the leg before and the rise of the leg after.
//
// Where two segments of one layer overlap, the one whose centreline is
// nearer wins (legs pressed side by side). Gap texels (c = 0) carry the
// tangent of the nearest segment, so a consumer that ignores coverage still
// sees plausible directions.

/// Top end of the legs (η, in cells), above the cell.
const KNIT_ETA0: f32 = -0.25;
/// Bottom end (apex) of the legs, below the cell: a V is taller than a
/// course, so the V's of consecutive courses nest.
const KNIT_ETA1: f32 = 1.25;
/// Horizontal distance of a leg's top from the wale centre (in cells).
const KNIT_TOP_SPREAD: f32 = 0.47;
/// Shape of a leg: its distance from the wale centre grows as the power
/// KNIT_LEG_CURVE of the distance from the apex, so the legs of a V lie close
/// together low down and splay out at the top, around the apex of the V above.
const KNIT_LEG_CURVE: f32 = 1.5;
/// Depth of the rounding of a leg's apex end (in cells).
const KNIT_APEX_ROUND: f32 = 0.12;
/// Height of the head and sinker arcs (in cells).
const KNIT_ARC: f32 = 0.12;
/// Largest per-stitch horizontal shift (in cells).
const KNIT_SHIFT: f32 = 0.015;

#[derive(Clone, Copy, Debug, PartialEq)]
enum KnitSeg {
    LeftLeg,
    RightLeg,
    Head,
    Sinker,
}

/// One stitch's geometry, with its jitter.
struct Stitch {
    /// Yarn half-width across the wale (horizontal, in cells).
    b: f32,
    /// Half-distance between the leg centres at the apex.
    g: f32,
    /// How far a leg's top lies further out than its apex.
    spread: f32,
    shift: f32,
    twist: f32,
    dip: f32,
}

impl Stitch {
    fn new(params: &PatternParams, wale: i64, course: i64) -> Self {
        let reps = i64::from(params.repeats);
        let (i, r) = (wale.rem_euclid(reps) as u64, course.rem_euclid(reps) as u64);
        let seed = params.seed;
        let b = params.yarn_width / 4.0;
        let g = 0.5 * b;
        Self {
            b,
            g,
            spread: KNIT_TOP_SPREAD - g,
            shift: KNIT_SHIFT * jitter(seed, 1, i, r),
            twist: params.ply_twist_deg.to_radians() * (1.0 + JITTER_SCALE * jitter(seed, 2, i, r)),
            dip: params.dip_deg.to_radians() * (1.0 + JITTER_SCALE * jitter(seed, 3, i, r)),
        }
    }

    /// The span of the head (ξ at the leg tops).
    fn head_span(&self) -> (f32, f32) {
        let half = self.g + self.spread;
        (0.5 + self.shift - half, 0.5 + self.shift + half)
    }

    /// The span of the sinker (this right apex to the next wale's left apex).
    fn sinker_span(&self) -> (f32, f32) {
        (0.5 + self.shift + self.g, 1.5 + self.shift - self.g)
    }

    /// Where the point (ξ, η) lies relative to segment `seg`: the signed
    /// offset `s` across the yarn (1 = its edge), or None outside the
    /// segment's length.
    fn offset(&self, seg: KnitSeg, xi: f32, eta: f32) -> Option<f32> {
        match seg {
            KnitSeg::LeftLeg | KnitSeg::RightLeg => {
                if !(KNIT_ETA0..=KNIT_ETA1).contains(&eta) {
                    return None;
                }
                let (centre, _) = self.leg(seg, eta);
                let s = (xi - centre) / self.b;
                // The apex end is rounded, as the leg bends away to the back.
                let cut = KNIT_APEX_ROUND * (1.0 - (1.0 - s * s).max(0.0).sqrt());
                (eta <= KNIT_ETA1 - cut).then_some(s)
            }
            KnitSeg::Head | KnitSeg::Sinker => {
                let (lo, hi) = if seg == KnitSeg::Head { self.head_span() } else { self.sinker_span() };
                if !(lo..=hi).contains(&xi) {
                    return None;
                }
                let (centre, _) = self.arc(seg, (xi - lo) / (hi - lo), hi - lo);
                Some((eta - centre) / self.b)
            }
        }
    }

    /// A leg's centre ξ and dξ/dη at height η.
    fn leg(&self, seg: KnitSeg, eta: f32) -> (f32, f32) {
        let side = if seg == KnitSeg::LeftLeg { -1.0 } else { 1.0 };
        let span = KNIT_ETA1 - KNIT_ETA0;
        let q = (eta - KNIT_ETA0) / span;
        let rise = (1.0 - q).max(0.0);
        let centre = 0.5 + self.shift + side * (self.g + self.spread * rise.powf(KNIT_LEG_CURVE));
        let deriv = -side * self.spread * KNIT_LEG_CURVE * rise.powf(KNIT_LEG_CURVE - 1.0) / span;
        (centre, deriv)
    }

    /// An arc's centre η and dη/dξ at fraction τ of its span of width `w`.
    fn arc(&self, seg: KnitSeg, tau: f32, w: f32) -> (f32, f32) {
        let (base, dir) = if seg == KnitSeg::Head { (KNIT_ETA0, -1.0) } else { (KNIT_ETA1, 1.0) };
        let centre = base + dir * KNIT_ARC * (PI * tau).sin();
        let deriv = dir * KNIT_ARC * PI / w * (PI * tau).cos();
        (centre, deriv)
    }

    /// The fiber tangent of segment `seg` at (ξ, η), offset `s` across it.
    fn tangent(&self, seg: KnitSeg, xi: f32, eta: f32, s: f32) -> Vec3 {
        let (d, lambda, cross_axis, tilt_sign) = match seg {
            KnitSeg::LeftLeg | KnitSeg::RightLeg => {
                let (_, deriv) = self.leg(seg, eta);
                let q = (eta - KNIT_ETA0) / (KNIT_ETA1 - KNIT_ETA0);
                if seg == KnitSeg::LeftLeg {
                    // Travels up: from the apex (η = 1) to the top.
                    (-Vec2::new(deriv, 1.0), 1.0 - q, Vec2::X, 1.0)
                } else {
                    (Vec2::new(deriv, 1.0), q, Vec2::X, 1.0)
                }
            }
            KnitSeg::Head | KnitSeg::Sinker => {
                let (lo, hi) = if seg == KnitSeg::Head { self.head_span() } else { self.sinker_span() };
                let tau = ((xi - lo) / (hi - lo)).clamp(0.0, 1.0);
                let (_, deriv) = self.arc(seg, tau, hi - lo);
                (Vec2::new(1.0, deriv), tau, Vec2::Y, -1.0)
            }
        };
        let d = d.normalize_or(Vec2::Y);
        let theta = tilt_sign * self.dip * (PI * lambda).cos();
        let a = tilted_axis(d, theta);
        ply_fiber(a, perp_toward(d, cross_axis), s, self.twist)
    }
}

/// A candidate segment at one texel.
struct KnitHit {
    /// 0: on a front yarn, 1: on a back yarn, 2: outside any yarn.
    layer: u8,
    wale: i64,
    course: i64,
    seg: KnitSeg,
    xi: f32,
    eta: f32,
    s: f32,
}

pub(super) fn knit_texel(params: &PatternParams, x: u32, y: u32) -> Texel {
    let cell = params.resolution / params.repeats;
    let (wale0, course0) = (i64::from(x / cell), i64::from(y / cell));
    // Cell-local texel position, in texels, so every cell sees the same
    // coordinates bit for bit.
    let (lx, ly) = (i64::from(x % cell), i64::from(y % cell));
    let cellf = cell as f32;
    let mut best: Option<KnitHit> = None;
    for dc in -1i64..=1 {
        for dw in -1i64..=1 {
            let (wale, course) = (wale0 + dw, course0 + dc);
            let stitch = Stitch::new(params, wale, course);
            let xi = ((lx - dw * i64::from(cell)) as f32 + 0.5) / cellf;
            let eta = ((ly - dc * i64::from(cell)) as f32 + 0.5) / cellf;
            for seg in [KnitSeg::LeftLeg, KnitSeg::RightLeg, KnitSeg::Head, KnitSeg::Sinker] {
                let Some(s) = stitch.offset(seg, xi, eta) else {
                    continue;
                };
                let front = matches!(seg, KnitSeg::LeftLeg | KnitSeg::RightLeg);
                let layer = if s.abs() > 1.0 {
                    2
                } else if front {
                    0
                } else {
                    1
                };
                let better = match &best {
                    None => true,
                    Some(b) => layer < b.layer || (layer == b.layer && s.abs() < b.s.abs()),
                };
                if better {
                    best = Some(KnitHit { layer, wale, course, seg, xi, eta, s });
                }
            }
        }
    }
    match best {
        Some(hit) => {
            let stitch = Stitch::new(params, hit.wale, hit.course);
            Texel { t: stitch.tangent(hit.seg, hit.xi, hit.eta, hit.s), c: if hit.layer < 2 { 1.0 } else { 0.0 } }
        }
        None => Texel { t: Vec3::Y, c: 0.0 },
    }
}
