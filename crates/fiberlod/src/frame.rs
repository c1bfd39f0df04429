//! Frame-aware filtering (MATH.md §10): the shading frame's turn across a
//! pixel, folded into the footprint's statistics, so that one shading point
//! gives the mean over the pixel's frames.
//!
//! A filter reads tangents in the texture's (T, B, N) frame and shades
//! them in the frame of the pixel's centre. Where the surface curves, the
//! frame at an offset `x` from the centre is turned by a rotation `R(x)`:
//! a tangent `t` there is `R(x) t` in the centre's frame. The pixel's
//! effective BCSDF is then the centre frame's BCSDF of the *mixture* of
//! the turned distributions, and a mixture's linear statistics are the
//! means of the turned ones: `E[t] → mean R E[t]`, `E[t tᵀ] → mean R E[t tᵀ] Rᵀ`,
//! per cluster too. [`FrameSpread`] is that map, for the pixel's box, by
//! the 2 × 2 Gauss–Legendre rule over the box of exact rotations; the WGSL
//! twin is `frame.wgsl` beside this file.
//!
//! What this cannot do: it models the frame's turn as linear in the
//! screen offset (the derivatives of one 2 × 2 quad), so a pixel over a
//! crease or a silhouette gets only the linear part of its turn; it leaves
//! wo's and wi's own variation across the pixel out (a pixel subtends
//! 2–4e-3 rad in the evaluation's views, below every lobe width), and it
//! cannot give what the texture's footprint itself misses (the MIP kernel
//! against the pixel's box).

use crate::bake::{Stats, Sym3};
use glam::{Mat3, Vec3};

/// The 2-point Gauss–Legendre node on the pixel's `[-½, ½]`: `1/(2√3)`.
pub const FRAME_GL_NODE: f32 = 0.288_675_13;

/// The largest spread folded in: `tr C = (|w_x|² + |w_y|²)/12` of the
/// rotation vectors over the box, in rad². Beyond it (a pixel over a
/// silhouette or a crease, whose derivatives measure the jump rather than
/// a turn) the rotation vectors are scaled down to it: a turn of about
/// ±1.2 rad across the pixel, past which the mixture is near-isotropic
/// anyway.
pub const FRAME_SPREAD_MAX: f32 = 0.5;

/// The rotation vector `w` of the frame's turn along one screen axis: with
/// `frame` the rows (T, B, N) of the centre's world-to-local matrix and
/// `d` their derivatives along the axis, the turn `R = I + frame · dᵀ` to
/// first order, whose skew part is `[w]×`. Only the skew part is kept:
/// the symmetric part is the frame's loss of orthonormality, which a
/// rotation cannot carry.
pub fn frame_rotation(frame: [Vec3; 3], d: [Vec3; 3]) -> Vec3 {
    let [t, b, n] = frame;
    let [dt, db, dn] = d;
    0.5 * Vec3::new(n.dot(db) - b.dot(dn), t.dot(dn) - n.dot(dt), b.dot(dt) - t.dot(db))
}

/// `sin x / x`, by its series where that is more accurate.
fn sinc(x: f32) -> f32 {
    if x.abs() < 1e-2 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// The rotation by `|w|` about `w` (Rodrigues), in the stable form
/// `I + sinc θ [w]× + ½ sinc²(θ/2) [w]×²`, exact for small and large θ.
pub fn rotation(w: Vec3) -> Mat3 {
    let theta = w.length();
    let s = sinc(theta);
    let h = sinc(0.5 * theta);
    let c = 0.5 * h * h;
    let k = Mat3::from_cols(Vec3::new(0.0, w.z, -w.y), Vec3::new(-w.z, 0.0, w.x), Vec3::new(w.y, -w.x, 0.0));
    Mat3::IDENTITY + k * s + k * k * c
}

/// The mean over a pixel's box of the turned statistics (MATH.md §10.3): a
/// 3 × 3 map of first moments and a 6 × 6 one of second moments, in the
/// order `[xx, yy, zz, xy, xz, yz]` of [`Sym3`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameSpread {
    /// `mean R`: what `E[t]` becomes.
    pub first: Mat3,
    /// `M ↦ mean R M Rᵀ` on a [`Sym3`].
    pub second: [[f32; 6]; 6],
}

impl FrameSpread {
    /// No turn: the identity maps.
    pub const NONE: FrameSpread = FrameSpread {
        first: Mat3::IDENTITY,
        second: [
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        ],
    };

    /// The spread over a pixel whose frame turns by `wx` and `wy` per
    /// pixel along the screen's axes ([`frame_rotation`]): the frame at
    /// offset `(x, y) ∈ [-½, ½]²` is `R(x wx + y wy)`, and the box's mean
    /// is taken at the four Gauss–Legendre points `(±g, ±g)`,
    /// `g` = [`FRAME_GL_NODE`], of exact rotations, exact for every
    /// moment of the rotation vector up to the third. Spreads beyond
    /// [`FRAME_SPREAD_MAX`] are scaled down to it; non-finite ones give
    /// [`FrameSpread::NONE`].
    pub fn over_pixel(wx: Vec3, wy: Vec3) -> FrameSpread {
        let tr = (wx.length_squared() + wy.length_squared()) / 12.0;
        if !tr.is_finite() || tr <= 0.0 {
            return FrameSpread::NONE;
        }
        let scale = if tr > FRAME_SPREAD_MAX { (FRAME_SPREAD_MAX / tr).sqrt() } else { 1.0 };
        let (wx, wy) = (wx * (scale * FRAME_GL_NODE), wy * (scale * FRAME_GL_NODE));
        let rotations = [rotation(-wx - wy), rotation(wx - wy), rotation(-wx + wy), rotation(wx + wy)];
        Self::mean_of(&rotations)
    }

    /// The maps of the mixture of `rotations`, equally weighted (summed in
    /// `f64`, so that a mean over many agrees with the four-point one).
    pub fn mean_of(rotations: &[Mat3]) -> FrameSpread {
        let n = rotations.len() as f64;
        let mut first = [0.0f64; 9];
        let mut second = [[0.0f64; 6]; 6];
        // (row, column) of each Sym3 entry.
        const IJ: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
        for r in rotations {
            for (f, v) in first.iter_mut().zip(r.to_cols_array()) {
                *f += f64::from(v);
            }
            // R_ab as r[column b][row a] in glam's column-major storage.
            let at = |a: usize, b: usize| f64::from(r.col(b)[a]);
            for (p, &(a, b)) in IJ.iter().enumerate() {
                for (q, &(c, d)) in IJ.iter().enumerate() {
                    // (R M Rᵀ)_ab = Σ_cd R_ac R_bd M_cd; an off-diagonal
                    // M_cd stands for both M_cd and M_dc.
                    second[p][q] +=
                        if c == d { at(a, c) * at(b, c) } else { at(a, c) * at(b, d) + at(a, d) * at(b, c) };
                }
            }
        }
        FrameSpread {
            first: Mat3::from_cols_array(&first.map(|v| (v / n) as f32)),
            second: second.map(|row| row.map(|v| (v / n) as f32)),
        }
    }

    /// `(E[c t], E[c])` turned: the first moment through `first`, the
    /// weight unchanged.
    pub fn apply_mean(&self, m: [f32; 4]) -> [f32; 4] {
        let v = self.first * Vec3::new(m[0], m[1], m[2]);
        [v.x, v.y, v.z, m[3]]
    }

    /// `E[c t tᵀ]` turned.
    pub fn apply_m2(&self, m: &Sym3) -> Sym3 {
        let mut out = [0.0f32; 6];
        for (o, row) in out.iter_mut().zip(&self.second) {
            *o = row.iter().zip(m).map(|(a, b)| a * b).sum();
        }
        out
    }

    /// Every statistic of a footprint turned: the mixture's statistics.
    pub fn apply(&self, s: &Stats) -> Stats {
        Stats {
            mean: self.apply_mean(s.mean),
            m2: self.apply_m2(&s.m2),
            clusters: s.clusters.iter().map(|c| self.apply_mean(*c)).collect(),
            cluster_m2: s.cluster_m2.iter().map(|m| self.apply_m2(m)).collect(),
            colour: s.colour.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::sym3_outer;
    use crate::rng::SplitMix64;

    #[test]
    fn rotations_are_orthonormal_and_turn_about_their_axis() {
        let mut rng = SplitMix64::new(7);
        for _ in 0..200 {
            let axis = rng.unit_vector();
            let theta = 3.0 * rng.next_f32() + 1e-6 * rng.next_f32();
            let r = rotation(axis * theta);
            assert!((r * r.transpose() - Mat3::IDENTITY).abs().to_cols_array().iter().all(|e| *e < 1e-5));
            assert!((r.determinant() - 1.0).abs() < 1e-5);
            assert!((r * axis - axis).length() < 1e-5, "the axis stays put");
            let p = axis.any_orthonormal_vector();
            assert!((p.dot(r * p) - theta.cos()).abs() < 1e-5, "turned by θ = {theta}");
        }
        assert_eq!(rotation(Vec3::ZERO), Mat3::IDENTITY);
    }

    /// A frame whose world axes turn by `R(x w) B` along the screen: the
    /// turn from offset x back to the centre's frame is `R(x Bᵀw)` in
    /// local coordinates, and [`frame_rotation`] of the rows' central
    /// differences gives back `Bᵀw` (to the differences' O(h²)).
    #[test]
    fn the_rotation_vector_is_read_from_the_frames_derivatives() {
        let mut rng = SplitMix64::new(11);
        for _ in 0..100 {
            let base = rotation(rng.unit_vector() * 2.0 * rng.next_f32());
            let w = rng.unit_vector() * 0.3 * rng.next_f32();
            let rows = |x: f32| {
                let m = (rotation(w * x) * base).transpose();
                [m.row(0), m.row(1), m.row(2)]
            };
            let h = 1e-2;
            let (a, b) = (rows(h), rows(-h));
            let d = [0, 1, 2].map(|i| (a[i] - b[i]) / (2.0 * h));
            let got = frame_rotation(rows(0.0), d);
            let want = base.transpose() * w;
            assert!((got - want).length() < 1e-4, "{got} vs {want}");
        }
    }

    /// The box mean of exact rotations, by the four-point rule, against a
    /// 200 × 200 midpoint grid over the box, for turns of up to 1 rad per
    /// pixel: the rule's error is of the fourth order in the turn, and held
    /// to 5e-3 of its fourth power (plus 1e-5 for f32 rounding).
    #[test]
    fn the_four_point_rule_is_the_box_mean() {
        let mut rng = SplitMix64::new(3);
        for scale in [0.1f32, 0.4, 1.0] {
            let mut worst = 0.0f32;
            for _ in 0..10 {
                let (wx, wy) = (rng.unit_vector() * scale, rng.unit_vector() * scale * rng.next_f32());
                let rule = FrameSpread::over_pixel(wx, wy);
                let n = 200;
                let grid: Vec<Mat3> = (0..n * n)
                    .map(|i| {
                        let x = ((i % n) as f32 + 0.5) / n as f32 - 0.5;
                        let y = ((i / n) as f32 + 0.5) / n as f32 - 0.5;
                        rotation(wx * x + wy * y)
                    })
                    .collect();
                let exact = FrameSpread::mean_of(&grid);
                let e1 = (rule.first - exact.first).abs().to_cols_array().into_iter().fold(0.0, f32::max);
                let e2 = rule
                    .second
                    .iter()
                    .flatten()
                    .zip(exact.second.iter().flatten())
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f32::max);
                worst = worst.max(e1).max(e2);
            }
            eprintln!("turn {scale} rad/pixel: worst entry error {worst:.1e}");
            let bound = 5e-3 * scale.powi(4) + 1e-5;
            assert!(worst <= bound, "turn {scale} rad/pixel: worst entry error {worst:e} > {bound:e}");
        }
    }

    /// The turned statistics are those of a mixture: the weight is kept,
    /// the mean shrinks, the second moment stays positive semi-definite
    /// with its trace (the weight, for unit tangents) kept.
    #[test]
    fn turned_statistics_are_a_mixtures() {
        let mut rng = SplitMix64::new(5);
        for _ in 0..200 {
            let t = rng.unit_vector();
            let c = 0.2 + rng.next_f32();
            let spread =
                FrameSpread::over_pixel(rng.unit_vector() * rng.next_f32() * 2.0, rng.unit_vector() * rng.next_f32());
            let mean = spread.apply_mean([c * t.x, c * t.y, c * t.z, c]);
            assert_eq!(mean[3], c);
            assert!(Vec3::new(mean[0], mean[1], mean[2]).length() <= c * (1.0 + 1e-5));
            let m2 = spread.apply_m2(&sym3_outer(t, c));
            assert!((m2[0] + m2[1] + m2[2] - c).abs() < 1e-5 * c);
            let m = Mat3::from_cols(
                Vec3::new(m2[0], m2[3], m2[4]),
                Vec3::new(m2[3], m2[1], m2[5]),
                Vec3::new(m2[4], m2[5], m2[2]),
            );
            for _ in 0..10 {
                let g = rng.unit_vector();
                assert!(g.dot(m * g) >= -1e-6 * c, "PSD");
            }
        }
    }

    #[test]
    fn no_turn_and_bad_derivatives_change_nothing() {
        assert_eq!(FrameSpread::over_pixel(Vec3::ZERO, Vec3::ZERO), FrameSpread::NONE);
        assert_eq!(FrameSpread::over_pixel(Vec3::splat(f32::NAN), Vec3::ZERO), FrameSpread::NONE);
        assert_eq!(FrameSpread::over_pixel(Vec3::splat(f32::INFINITY), Vec3::ZERO), FrameSpread::NONE);
        let s = Stats {
            mean: [0.1, 0.2, 0.3, 0.5],
            m2: [0.1, 0.2, 0.2, 0.01, 0.02, 0.03],
            clusters: vec![[0.0, 0.1, 0.0, 0.1]],
            cluster_m2: vec![[0.0, 0.1, 0.0, 0.0, 0.0, 0.0]],
            colour: None,
        };
        assert_eq!(FrameSpread::NONE.apply(&s), s);
    }

    /// A huge turn (a silhouette's derivatives) is capped at
    /// [`FRAME_SPREAD_MAX`]: the same spread as a turn just at the cap.
    #[test]
    fn spreads_beyond_the_cap_are_capped() {
        let w = Vec3::new(0.0, 0.0, 1.0);
        let at_cap = (12.0 * FRAME_SPREAD_MAX).sqrt();
        let a = FrameSpread::over_pixel(w * at_cap, Vec3::ZERO);
        let b = FrameSpread::over_pixel(w * 1e6, Vec3::ZERO);
        assert!((a.first - b.first).abs().to_cols_array().iter().all(|e| *e < 1e-5));
    }
}
