//! The procedural patterns of the evaluation (EVALUATION.md, "Patterns"):
//! a stockinette knit and three weaves, generated as seamless tiles; and
//! the woven tile of any drawdown (a WIF draft's, DESIGN.md, "Weave drafts
//! (WIF)").

mod knit;
mod woven;

use knit::knit_texel;
use woven::woven_texel;
pub use woven::Top;

use super::drawdown::Drawdown;
use super::map::{TangentMap, Texel};
use crate::error::{Error, Result};
use crate::rng::mix64;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::f32::consts::PI;
use std::fmt;
use std::str::FromStr;

/// Largest relative jitter of twist and dip.
const JITTER_SCALE: f32 = 0.1;
/// Largest `resolution` accepted by [`generate`].
const MAX_RESOLUTION: u32 = 8192;

/// The procedural patterns of EVALUATION.md.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Pattern {
    /// Stockinette (jersey), face side, knitted in the round.
    Knit,
    /// Plain weave (1/1).
    Plain,
    /// 2/2 twill.
    Twill,
    /// 5-harness warp-faced satin, move number 2.
    Satin,
}

impl Pattern {
    /// Every pattern.
    pub const ALL: [Pattern; 4] = [Pattern::Knit, Pattern::Plain, Pattern::Twill, Pattern::Satin];

    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Pattern::Knit => "knit",
            Pattern::Plain => "plain",
            Pattern::Twill => "twill",
            Pattern::Satin => "satin",
        }
    }

    /// Whether the pattern is a weave (as opposed to the knit).
    pub fn is_woven(self) -> bool {
        !matches!(self, Pattern::Knit)
    }
}

impl fmt::Display for Pattern {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Pattern {
    type Err = Error;
    /// `knit` or `builtin:knit` (the spelling map arguments use), any case.
    fn from_str(s: &str) -> Result<Self> {
        let s = s.trim();
        let name = s.strip_prefix("builtin:").unwrap_or(s);
        Pattern::ALL.into_iter().find(|p| p.name().eq_ignore_ascii_case(name)).ok_or_else(|| {
            Error::param(
                "pattern",
                format!("unknown pattern '{name}' (expected knit, plain, twill or satin, or builtin:knit …)"),
            )
        })
    }
}

/// Parameters of [`generate`].
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct PatternParams {
    /// The tile is `resolution × resolution` texels; a power of two ≥ 8.
    pub resolution: u32,
    /// Pattern cells across the tile: stitches (and as many courses) for the
    /// knit, weave repeats (2, 4 or 5 yarns each way) for the woven patterns.
    /// Must divide `resolution`, leaving at least 8 texels per stitch or 2 per
    /// yarn.
    pub repeats: u32,
    /// Yarn width as a fraction of its pitch, in (0, 1]. The pitch is the
    /// yarn spacing for the weaves and half a wale (one leg) for the knit.
    pub yarn_width: f32,
    /// Angle of the fibers around the yarn axis (ply twist), degrees, |·| < 90.
    /// The sign picks the handedness (S or Z twist); 0 gives untwisted yarns.
    pub ply_twist_deg: f32,
    /// Knit: how far the loops dip out of the plane; woven: the crimp angle.
    /// Degrees, in [0, 90).
    pub dip_deg: f32,
    /// Seed of the small deterministic jitter.
    pub seed: u64,
}

impl PatternParams {
    /// The defaults for one pattern.
    pub fn default_for(p: Pattern) -> Self {
        let knit = p == Pattern::Knit;
        Self {
            resolution: 256,
            repeats: if knit { 4 } else { 8 },
            yarn_width: 0.85,
            ply_twist_deg: 25.0,
            dip_deg: if knit { 30.0 } else { 12.0 },
            seed: 1,
        }
    }

    /// The woven defaults for a drawdown on a `resolution` tile: the most
    /// repeats, a power of two up to the built-ins' 8, that leave at least
    /// 2 texels per yarn (at least 1 repeat; [`generate_weave`] refuses a
    /// tile too small for even that).
    pub fn for_weave(weave: &Drawdown, resolution: u32) -> Self {
        let yarns = weave.width().max(weave.height());
        let mut repeats = 8;
        while repeats > 1 && (!resolution.is_multiple_of(repeats) || resolution / repeats < 2 * yarns) {
            repeats /= 2;
        }
        Self { resolution, repeats, ..Self::default_for(Pattern::Plain) }
    }

    /// Checks the parameters for the knit (`yarns` None) or a weave of
    /// `yarns` yarns each way (the larger of a drawdown's two counts).
    fn validate(&self, yarns: Option<u32>) -> Result<()> {
        let r = self.resolution;
        if !(8..=MAX_RESOLUTION).contains(&r) || !r.is_power_of_two() {
            return Err(Error::param("resolution", format!("{r} is not a power of two in 8..={MAX_RESOLUTION}")));
        }
        if r.checked_rem(self.repeats) != Some(0) {
            return Err(Error::param("repeats", format!("{} does not divide the resolution {r}", self.repeats)));
        }
        let period = r / self.repeats;
        // Knit: a stitch of at least 8 texels; woven: a yarn pitch of at
        // least 2 texels.
        let min_period = yarns.map_or(8, |y| 2 * y);
        if period < min_period {
            return Err(Error::param(
                "repeats",
                match yarns {
                    Some(y) => format!(
                        "{} repeats leave {period} texels per weave repeat; at least {min_period} are needed \
                         (2 per yarn of the {y}-yarn repeat: raise the resolution or lower the repeats)",
                        self.repeats
                    ),
                    None => format!("{} repeats leave {period} texels per stitch; at least 8 are needed", self.repeats),
                },
            ));
        }
        if !(self.yarn_width > 0.0 && self.yarn_width <= 1.0) {
            return Err(Error::param("yarn_width", format!("{} is not in (0, 1]", self.yarn_width)));
        }
        if self.ply_twist_deg.is_nan() || self.ply_twist_deg.abs() >= 90.0 {
            return Err(Error::param("ply_twist_deg", format!("{} is not in (-90, 90)", self.ply_twist_deg)));
        }
        if !(0.0..90.0).contains(&self.dip_deg) {
            return Err(Error::param("dip_deg", format!("{} is not in [0, 90)", self.dip_deg)));
        }
        Ok(())
    }
}

/// Generates a tile of `pattern`. Deterministic: the same parameters give a
/// bit-identical map. The tile is seamless: the pattern period divides the
/// resolution and the jitter is periodic over the tile.
///
/// Coverage is binary: 1 on a yarn, 0 in the gaps. Every fiber tangent is the
/// local yarn axis (tilted out of the plane by the knit's dip or the weave's
/// crimp) with the ply twist applied as described at `ply_fiber` in the source:
/// the helix tangent on the round yarn surface seen from above. The knit is a
/// stockinette face knitted in the round (legs of the V's, with the loop heads
/// and sinkers behind); the weaves have warps along +v and wefts along +u.
/// Directions keep one sign along a yarn. The source documents each model in
/// detail.
pub fn generate(pattern: Pattern, params: &PatternParams) -> Result<TangentMap> {
    match Drawdown::builtin(pattern) {
        Some(weave) => generate_weave(&weave, params).map(|(map, _)| map),
        None => {
            params.validate(None)?;
            tile(params, (), |x, y| (knit_texel(params, x, y), ())).map(|(map, _)| map)
        }
    }
}

/// Generates the woven tile of any drawdown, as [`generate`] does for the
/// built-in weaves (their drawdowns, [`Drawdown::builtin`], give the same
/// maps bit for bit), and says which yarn is on top at each texel
/// (row-major; in a gap, the nearer yarn, whose tangent the gap carries).
///
/// The weave repeat is `resolution / repeats` texels square and holds the
/// drawdown's `width` warps and `height` wefts, so each yarn pitch is at
/// least 2 texels on both axes or the parameters are refused (`repeats`).
pub fn generate_weave(weave: &Drawdown, params: &PatternParams) -> Result<(TangentMap, Vec<Top>)> {
    params.validate(Some(weave.width().max(weave.height())))?;
    tile(params, Top::Warp(0), |x, y| woven_texel(weave, params, x, y))
}

/// The `resolution²` tile of `texel` (row-major, rows in parallel, written
/// in place) and what it says of each texel besides (`init` until then).
fn tile<T: Copy + Send + Sync>(
    params: &PatternParams,
    init: T,
    texel: impl Fn(u32, u32) -> (Texel, T) + Sync,
) -> Result<(TangentMap, Vec<T>)> {
    let n = params.resolution as usize;
    let mut texels = vec![Texel { t: Vec3::Y, c: 0.0 }; n * n];
    let mut extra = vec![init; n * n];
    texels.par_chunks_mut(n).zip(extra.par_chunks_mut(n)).enumerate().for_each(|(y, (row, row_extra))| {
        for (x, (t, e)) in row.iter_mut().zip(row_extra).enumerate() {
            (*t, *e) = texel(x as u32, y as u32);
        }
    });
    Ok((TangentMap::new(params.resolution, params.resolution, texels)?, extra))
}

/// The texel at (x, y) of the (infinitely tiled) pattern: the pattern
/// function is periodic in x and y with the period `resolution`.
#[cfg(test)]
fn pattern_texel(pattern: Pattern, params: &PatternParams, x: u32, y: u32) -> Texel {
    match Drawdown::builtin(pattern) {
        None => knit_texel(params, x, y),
        Some(weave) => woven_texel(&weave, params, x, y).0,
    }
}

/// A deterministic number in [-1, 1) from the seed and three keys.
fn jitter(seed: u64, tag: u64, a: u64, b: u64) -> f32 {
    let h = mix64(mix64(mix64(mix64(seed) ^ tag) ^ a) ^ b);
    ((h >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
}

/// The fiber tangent of a twisted yarn seen from above.
///
/// Model: the fibers are helices around the yarn axis `a` at the ply twist
/// angle `twist`. The point seen at signed offset `s ∈ [-1, 1]` across the
/// yarn (along `cross`, an in-plane direction perpendicular to the yarn) lies
/// on the yarn's round surface, whose normal there is
/// `m = s·cross + √(1 − s²)·up` (`up` is the surface normal made
/// perpendicular to `a`). The helix tangent at that point is `a` rotated
/// about `m` by `twist`: `t = a·cos(twist) + (m × a)·sin(twist)`. On the yarn's
/// crest (`s = 0`) the fibers slant in the plane; at its flanks (`s = ±1`)
/// they tilt out of the plane by ±twist, with opposite signs on the two
/// flanks. All yarns share one twist handedness.
fn ply_fiber(a: Vec3, cross: Vec3, s: f32, twist: f32) -> Vec3 {
    let up = (Vec3::Z - a * a.z).normalize_or(Vec3::Z);
    let cross = (cross - a * cross.dot(a)).normalize_or(cross);
    let s = s.clamp(-1.0, 1.0);
    let m = cross * s + up * (1.0 - s * s).max(0.0).sqrt();
    (a * twist.cos() + m.cross(a) * twist.sin()).normalize_or(a)
}

/// Yarn axis from an in-plane travel direction `d` (unit) and a tilt `theta`
/// out of the plane (positive toward +N).
fn tilted_axis(d: Vec2, theta: f32) -> Vec3 {
    let (s, c) = theta.sin_cos();
    Vec3::new(d.x * c, d.y * c, s)
}

/// The in-plane unit perpendicular of `d` whose component along `along` is
/// positive (`along` is the axis the caller measures its offset on).
fn perp_toward(d: Vec2, along: Vec2) -> Vec3 {
    let p = Vec2::new(-d.y, d.x);
    let p = if p.dot(along) < 0.0 { -p } else { p };
    p.extend(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::test_util::*;
    use crate::texture::unit;

    /// The built-in maps' bits at the defaults, hashed (FNV-1a of the
    /// little-endian t.x, t.y, t.z, c of every texel): the values the
    /// generator gave before it took drawdowns. The whole project's results
    /// rest on these maps; a change here must be deliberate.
    #[test]
    fn builtin_maps_are_pinned() {
        let pins = [
            (Pattern::Knit, 0x1c14609e133301de_u64),
            (Pattern::Plain, 0xd3e2d9f4a352419c),
            (Pattern::Twill, 0x498c9213d75ae0b9),
            (Pattern::Satin, 0x73b492a6c97522f7),
        ];
        for (p, pin) in pins {
            let m = gen(p);
            let bytes: Vec<u8> =
                m.texels().iter().flat_map(|t| [t.t.x, t.t.y, t.t.z, t.c]).flat_map(f32::to_le_bytes).collect();
            assert_eq!(crate::hash::fnv1a64(&bytes), pin, "{p}: the map moved");
        }
    }
    /// A built-in weave and its drawdown give the same map, and the yarn
    /// said to be on top is the one whose direction the texel has.
    #[test]
    fn builtin_weaves_are_their_drawdowns() {
        for p in [Pattern::Plain, Pattern::Twill, Pattern::Satin] {
            let params = PatternParams::default_for(p);
            let (m, tops) = generate_weave(&Drawdown::builtin(p).unwrap(), &params).unwrap();
            assert_eq!(m, gen(p), "{p}");
            let h = Drawdown::builtin(p).unwrap().width();
            for (t, top) in m.texels().iter().zip(&tops) {
                match *top {
                    Top::Warp(i) => assert!(t.t.y > t.t.x && i < h, "{p}: {t:?} {top:?}"),
                    Top::Weft(j) => assert!(t.t.x > t.t.y && j < h, "{p}: {t:?} {top:?}"),
                }
            }
        }
    }
    /// A drawdown that is not square: 3 warps × 2 wefts per repeat, each
    /// axis with its own pitch; the defaults fit the repeats to the tile.
    #[test]
    fn rectangular_drawdowns_tile() {
        let weave = Drawdown::from_fn(3, 2, |i, j| (i + j) % 2 == 0).unwrap();
        let params = PatternParams::for_weave(&weave, 64);
        assert_eq!(params.repeats, 8);
        let (m, tops) = generate_weave(&weave, &params).unwrap();
        // 8 texels a repeat: warps 8/3 texels apart along u, wefts 4 along v.
        let warps_in_first_row: std::collections::BTreeSet<u32> =
            tops[..8].iter().filter_map(|t| if let Top::Warp(i) = t { Some(*i) } else { None }).collect();
        assert_eq!(warps_in_first_row.into_iter().collect::<Vec<_>>(), vec![0, 2]);
        assert_eq!(m.width(), 64);
        // Too many yarns for the tile: refused naming the repeats.
        let wide = Drawdown::from_fn(40, 4, |i, _| i % 2 == 0).unwrap();
        let p = PatternParams::for_weave(&wide, 64);
        assert_eq!(p.repeats, 1);
        let (name, msg) = param_error(generate_weave(&wide, &p).unwrap_err());
        assert_eq!(name, "repeats");
        assert!(msg.contains("at least 80 are needed"), "{msg}");
        assert!(generate_weave(&wide, &PatternParams::for_weave(&wide, 128)).is_ok());
    }
    #[test]
    fn generate_is_deterministic() {
        for p in Pattern::ALL {
            let (a, b) = (gen(p), gen(p));
            assert_eq!(a.texels().len(), b.texels().len());
            for (ta, tb) in a.texels().iter().zip(b.texels()) {
                assert_eq!(ta.t.to_array().map(f32::to_bits), tb.t.to_array().map(f32::to_bits));
                assert_eq!(ta.c.to_bits(), tb.c.to_bits());
            }
            // The seed matters.
            let mut params = PatternParams::default_for(p);
            params.seed = 2;
            let c = generate(p, &params).unwrap();
            assert_ne!(a, c, "{p}: the seed changes nothing");
        }
    }
    #[test]
    fn tangents_are_unit_and_coverage_binary() {
        for p in Pattern::ALL {
            let m = gen(p);
            assert_eq!((m.width(), m.height()), (256, 256));
            for t in m.texels() {
                assert!((t.t.length() - 1.0).abs() <= 1e-5, "{p}: |t| = {}", t.t.length());
                assert!(t.c == 0.0 || t.c == 1.0, "{p}: c = {}", t.c);
            }
        }
    }

    /// Mean absolute difference between texel (x, y) and its neighbour
    /// (x + dx, y + dy), averaged over the line through (x, y) across the
    /// direction of (dx, dy).
    fn line_diff(m: &TangentMap, k: i64, vertical: bool) -> f32 {
        let n = i64::from(m.width());
        let mut sum = 0.0;
        for j in 0..n {
            let (a, b) = if vertical { (m.at(k, j), m.at(k + 1, j)) } else { (m.at(j, k), m.at(j, k + 1)) };
            sum += (a.t - b.t).length() + (a.c - b.c).abs();
        }
        sum / n as f32
    }
    #[test]
    fn tiles_are_seamless() {
        for p in Pattern::ALL {
            let params = PatternParams::default_for(p);
            let m = generate(p, &params).unwrap();
            let n = i64::from(params.resolution);
            // The pattern function itself has the tile as its period, so the
            // neighbours across the seam are the ones the pattern continues
            // with (bit for bit).
            let nu = params.resolution;
            for y in 0..nu {
                for x in 0..nu {
                    let t = *m.at(i64::from(x), i64::from(y));
                    for (dx, dy) in [(nu, 0), (0, nu), (nu, nu), (2 * nu, 3 * nu)] {
                        let raw = pattern_texel(p, &params, x + dx, y + dy);
                        assert_eq!(Texel { t: unit(raw.t), ..raw }, t, "{p} ({x}, {y})");
                    }
                }
            }
            // And statistically: the jump across the seam is like the jumps
            // at the same place in the pattern inside the tile (which vary
            // with the jitter).
            let period = n / i64::from(params.repeats);
            for vertical in [true, false] {
                let seam = line_diff(&m, n - 1, vertical);
                // The same place in the pattern, one period inside the tile.
                let same_phase_max = (1..i64::from(params.repeats))
                    .map(|r| line_diff(&m, r * period - 1, vertical))
                    .fold(0.0f32, f32::max);
                assert!(seam <= 1.5 * same_phase_max + 1e-3, "{p}: seam {seam} vs same phase {same_phase_max}");
            }
        }
    }
    #[test]
    fn coverage_is_sensible() {
        for p in Pattern::ALL {
            let m = gen(p);
            let c = m.coverage_mean();
            let (lo, hi) = if p == Pattern::Knit {
                (0.80, 0.995)
            } else {
                // 1 − (1 − 0.85)² ≈ 0.978, give or take the jitter.
                (0.94, 0.995)
            };
            assert!((lo..=hi).contains(&c), "{p}: coverage {c}");
        }
        // Thinner yarns leave more gap.
        let mut params = PatternParams::default_for(Pattern::Plain);
        params.yarn_width = 0.5;
        let c = generate(Pattern::Plain, &params).unwrap().coverage_mean();
        assert!((0.70..=0.80).contains(&c), "plain at yarn width 0.5: {c}");
    }
    #[test]
    fn knit_dips_out_of_plane() {
        let params = PatternParams::default_for(Pattern::Knit);
        let m = generate(Pattern::Knit, &params).unwrap();
        let bound = (params.dip_deg.to_radians() / 2.0).sin();
        let steep = m.texels().iter().filter(|t| t.c > 0.0 && t.t.z.abs() > bound).count();
        assert!(steep as f32 > 0.02 * m.texels().len() as f32, "only {steep} texels with |z| > {bound}");
        // The dip tilts both ways: into and out of the fabric.
        assert!(m.texels().iter().any(|t| t.c > 0.0 && t.t.z > bound));
        assert!(m.texels().iter().any(|t| t.c > 0.0 && t.t.z < -bound));
        // Both legs of the V are present, with their consistent directions:
        // up the left leg and down the right one. (The twist turns one more
        // upright and the other more slanted, so they do not mirror exactly.)
        let count = |f: &dyn Fn(Vec3) -> bool| m.texels().iter().filter(|t| t.c > 0.0 && f(t.t)).count();
        let (up, down) = (count(&|t| t.y < -0.5), count(&|t| t.y > 0.5));
        assert!(up > 15_000 && down > 15_000, "{up} {down}");
    }
    #[test]
    fn woven_directions_and_crimp() {
        for p in [Pattern::Plain, Pattern::Twill, Pattern::Satin] {
            let params = PatternParams::default_for(p);
            let m = generate(p, &params).unwrap();
            // Warps run to +v, wefts to +u: the travel component is positive.
            for t in m.texels().iter().filter(|t| t.c > 0.0) {
                assert!(t.t.x.max(t.t.y) > 0.5, "{p}: {:?}", t.t);
            }
            // Crimp tilts the yarns, and with the twist some texels leave the
            // plane by more than the crimp angle.
            let dip = params.dip_deg.to_radians().sin();
            assert!(m.texels().iter().any(|t| t.t.z > dip));
            assert!(m.texels().iter().any(|t| t.t.z < -dip));
        }
    }
    #[test]
    fn weaves_differ() {
        let plain = gen(Pattern::Plain);
        for p in [Pattern::Twill, Pattern::Satin] {
            let other = gen(p);
            let differing =
                plain.texels().iter().zip(other.texels()).filter(|(a, b)| (a.t - b.t).length() > 0.1).count();
            assert!(
                differing as f32 > 0.1 * plain.texels().len() as f32,
                "{p} differs from plain in only {differing} texels"
            );
        }
        // Twill has a diagonal: the visible-warp mask shifted by one yarn
        // right and one down matches itself better than plain's does.
        let warp = |m: &TangentMap, x: i64, y: i64| m.at(x, y).t.y > m.at(x, y).t.x;
        let diag_match = |m: &TangentMap| {
            let yarn = 256 / (8 * 4);
            let mut same = 0;
            for y in 0..256 {
                for x in 0..256 {
                    same += usize::from(warp(m, x, y) == warp(m, x + yarn, y + yarn));
                }
            }
            same
        };
        let twill = gen(Pattern::Twill);
        assert!(diag_match(&twill) > diag_match(&plain));
    }
    #[test]
    fn bad_params_are_refused() {
        let p = PatternParams::default_for(Pattern::Knit);
        let cases: Vec<(&str, PatternParams)> = vec![
            ("resolution", PatternParams { resolution: 100, ..p.clone() }),
            ("resolution", PatternParams { resolution: 4, ..p.clone() }),
            ("resolution", PatternParams { resolution: 1 << 20, ..p.clone() }),
            ("yarn_width", PatternParams { yarn_width: 0.0, ..p.clone() }),
            ("yarn_width", PatternParams { yarn_width: 1.2, ..p.clone() }),
            ("yarn_width", PatternParams { yarn_width: f32::NAN, ..p.clone() }),
            ("repeats", PatternParams { repeats: 0, ..p.clone() }),
            ("repeats", PatternParams { repeats: 3, ..p.clone() }),
            ("repeats", PatternParams { repeats: 64, ..p.clone() }),
            ("ply_twist_deg", PatternParams { ply_twist_deg: 90.0, ..p.clone() }),
            ("dip_deg", PatternParams { dip_deg: -1.0, ..p.clone() }),
            ("dip_deg", PatternParams { dip_deg: f32::NAN, ..p.clone() }),
        ];
        for (field, params) in cases {
            let (name, msg) = param_error(generate(Pattern::Knit, &params).unwrap_err());
            assert_eq!(name, field, "{msg}");
        }
        // Satin needs 5 yarns of at least 2 texels per repeat.
        let satin = PatternParams { resolution: 64, repeats: 8, ..PatternParams::default_for(Pattern::Satin) };
        param_error(generate(Pattern::Satin, &satin).unwrap_err());
        assert!(generate(Pattern::Plain, &satin).is_ok());
    }
    #[test]
    fn small_and_large_tiles() {
        for p in Pattern::ALL {
            let params = PatternParams {
                resolution: if p.is_woven() { 16 } else { 8 },
                repeats: 1,
                ..PatternParams::default_for(p)
            };
            let m = generate(p, &params).unwrap();
            assert_eq!(m.width(), params.resolution);
        }
        let params = PatternParams { resolution: 1024, ..PatternParams::default_for(Pattern::Knit) };
        let m = generate(Pattern::Knit, &params).unwrap();
        // Same stitch count, finer sampling: about the same coverage.
        let c0 = gen(Pattern::Knit).coverage_mean();
        assert!((m.coverage_mean() - c0).abs() < 0.01);
    }
    #[test]
    fn pattern_names() {
        for p in Pattern::ALL {
            assert_eq!(p.to_string().parse::<Pattern>().unwrap(), p);
            let json = serde_json::to_string(&p).unwrap();
            assert_eq!(json, format!("\"{p}\""));
            assert_eq!(serde_json::from_str::<Pattern>(&json).unwrap(), p);
        }
        assert_eq!("Twill".parse::<Pattern>().unwrap(), Pattern::Twill);
        let (name, msg) = param_error("herringbone".parse::<Pattern>().unwrap_err());
        assert_eq!(name, "pattern");
        assert!(msg.contains("herringbone"));
        let d = PatternParams::default_for(Pattern::Knit);
        assert_eq!((d.resolution, d.repeats, d.dip_deg), (256, 4, 30.0));
        let d = PatternParams::default_for(Pattern::Satin);
        assert_eq!((d.repeats, d.dip_deg, d.yarn_width, d.ply_twist_deg, d.seed), (8, 12.0, 0.85, 25.0, 1));
        let json = serde_json::to_string(&d).unwrap();
        assert_eq!(serde_json::from_str::<PatternParams>(&json).unwrap(), d);
    }
}
