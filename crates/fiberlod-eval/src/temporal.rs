//! Temporal stability of a moving image
//! (docs/EVALUATION.md, "Temporal stability"): per-frame error against a
//! per-frame reference, and the **flicker** of a sequence, how much its
//! frame-to-frame change differs from the reference's.
//!
//! With `X_t` the method's frames, `R_t` the reference's and `Δ` the step
//! from one frame to the next (the last frame stepping to the first, as the
//! camera paths are loops),
//!
//! ```text
//! flicker = mean_t mean_px |ΔX_t − ΔR_t|²  /  mean_t mean_px |R_t|²
//! ```
//!
//! the relative MSE of the temporal difference. A constant bias (a method
//! too dark in every frame) does not flicker; an error that changes from
//! frame to frame (aliasing that crawls as the camera moves, fresh noise
//! every frame) does. A reference with per-pixel standard error `σ_t` adds
//! `mean(σ_t² + σ_{t+1}²)` to the numerator of any method's score if its
//! noise is independent from frame to frame: [`Scores::noise_floor`]
//! reports that, the flicker of an exact method against this reference.
//!
//! The same sum over the pixels *inside* the silhouette only — lit in the
//! reference, with all eight neighbours lit, in both frames of a step — is
//! [`Scores::flicker_inside`]: the part of the flicker that the material's
//! filtering can change, the rest being the geometry's edge aliasing
//! (both are divided by the same whole-image normaliser, so they add up).
//!
//! What it cannot see: an error that moves *with* the surface (the same
//! texel too bright in every frame) is bias, not flicker, and is left to
//! the per-frame relative MSE and ꟻLIP.

use fiberlod::image::Image;
use fiberlod::metrics::{check_pair, mean_square, mse};
use fiberlod::Result;
use serde::{Deserialize, Serialize};

/// One sequence's scores, accumulated a frame at a time.
#[derive(Clone, Debug, Default)]
pub struct Sequence {
    first: Option<(Image, Image, Vec<bool>)>,
    prev: Option<(Image, Image, Vec<bool>)>,
    /// `mean_px |ΔX − ΔR|²` per step, in frame order (the loop's closing
    /// step last).
    steps: Vec<f64>,
    /// The same sum over the pixels inside the silhouette, over all pixels.
    steps_inside: Vec<f64>,
    rel_mse: Vec<f64>,
    flip: Vec<f32>,
    ref_sq: Vec<f64>,
}

/// The finished scores of one sequence.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scores {
    /// Frames scored.
    pub frames: usize,
    /// Mean over frames of the per-frame relative MSE.
    pub mean_rel_mse: f64,
    /// Mean over frames of the per-frame ꟻLIP (over the covered pixels);
    /// `None` where no ꟻLIP was given.
    pub mean_flip: Option<f64>,
    /// The flicker (module docs).
    pub flicker: f64,
    /// The part of `flicker` from the pixels inside the silhouette in both
    /// frames of each step (module docs); `flicker − flicker_inside` is
    /// the silhouette's.
    pub flicker_inside: f64,
    /// Each step's share: `mean_px |ΔX_t − ΔR_t|² / mean_t mean_px |R_t|²`,
    /// whose mean is `flicker`; step `t` goes from frame `t` to `t + 1`.
    pub flicker_per_step: Vec<f64>,
    /// Per-frame relative MSE.
    pub rel_mse_per_frame: Vec<f64>,
}

impl Sequence {
    /// An empty sequence.
    pub fn new() -> Sequence {
        Sequence::default()
    }

    /// Adds one frame: the method's image, the reference's, and the
    /// frame's ꟻLIP if measured. [`fiberlod::Error::Param`] if the sizes
    /// differ from each other or from the earlier frames'.
    pub fn push(&mut self, test: &Image, reference: &Image, flip: Option<f32>) -> Result<()> {
        check_pair(test, reference)?;
        if let Some((t0, _, _)) = &self.first {
            check_pair(test, t0)?;
        }
        let ref_sq = mean_square(reference);
        let err = mse(test, reference)?;
        self.rel_mse.push(if ref_sq == 0.0 { err } else { err / ref_sq });
        self.ref_sq.push(ref_sq);
        if let Some(f) = flip {
            self.flip.push(f);
        }
        let inside = interior(reference);
        if let Some((pt, pr, pm)) = &self.prev {
            let (all, ins) = step(pt, pr, pm, test, reference, &inside);
            self.steps.push(all);
            self.steps_inside.push(ins);
        }
        if self.first.is_none() {
            self.first = Some((test.clone(), reference.clone(), inside.clone()));
        }
        self.prev = Some((test.clone(), reference.clone(), inside));
        Ok(())
    }

    /// The scores, the loop closed by the step from the last frame back
    /// to the first. A sequence of fewer than two frames has no step and a
    /// flicker of 0.
    pub fn finish(mut self) -> Scores {
        if let (Some((ft, fr, fm)), Some((pt, pr, pm))) = (&self.first, &self.prev) {
            if self.rel_mse.len() > 1 {
                let (all, ins) = step(pt, pr, pm, ft, fr, fm);
                self.steps.push(all);
                self.steps_inside.push(ins);
            }
        }
        let frames = self.rel_mse.len();
        let mean = |v: &[f64]| if v.is_empty() { 0.0 } else { v.iter().sum::<f64>() / v.len() as f64 };
        let norm = mean(&self.ref_sq);
        let per_step: Vec<f64> = self.steps.iter().map(|&s| if norm > 0.0 { s / norm } else { s }).collect();
        Scores {
            frames,
            mean_rel_mse: mean(&self.rel_mse),
            mean_flip: (!self.flip.is_empty() && self.flip.len() == frames)
                .then(|| self.flip.iter().map(|&f| f as f64).sum::<f64>() / frames as f64),
            flicker: mean(&per_step),
            flicker_inside: if norm > 0.0 { mean(&self.steps_inside) / norm } else { mean(&self.steps_inside) },
            flicker_per_step: per_step,
            rel_mse_per_frame: self.rel_mse,
        }
    }
}

/// `mean_px |(b − a) − (rb − ra)|²` over pixels and RGB, in `f64`, and the
/// same sum over the pixels inside both masks (divided by all pixels).
fn step(a: &Image, ra: &Image, ma: &[bool], b: &Image, rb: &Image, mb: &[bool]) -> (f64, f64) {
    let (mut all, mut inside) = (0.0f64, 0.0f64);
    for (i, (((x0, r0), x1), r1)) in a.data.iter().zip(&ra.data).zip(&b.data).zip(&rb.data).enumerate() {
        let d = (x1.as_dvec3() - x0.as_dvec3()) - (r1.as_dvec3() - r0.as_dvec3());
        let e = d.length_squared();
        all += e;
        if ma[i] && mb[i] {
            inside += e;
        }
    }
    let n = (3 * a.data.len().max(1)) as f64;
    (all / n, inside / n)
}

/// The pixels inside the silhouette: lit (any channel > 0) with all eight
/// neighbours lit; a pixel on the image border is not inside.
pub fn interior(reference: &Image) -> Vec<bool> {
    let (w, h) = (reference.width as usize, reference.height as usize);
    let lit: Vec<bool> = reference.data.iter().map(|p| p.max_element() > 0.0).collect();
    let mut out = vec![false; w * h];
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            out[y * w + x] = (y - 1..=y + 1).all(|yy| (x - 1..=x + 1).all(|xx| lit[yy * w + xx]));
        }
    }
    out
}

/// The reference's own floors, from its per-frame standard error images
/// and means: what an exact method would score against it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NoiseFloor {
    /// `mean_t mean_px σ_t² / mean_t mean_px R_t²`: the relative MSE floor.
    pub rel_mse: f64,
    /// `2 mean_t mean_px σ_t² / mean_t mean_px R_t²`: the flicker floor,
    /// for reference noise independent from frame to frame (correlated
    /// noise, as a fixed sample pattern on a still region gives, lowers it).
    pub flicker: f64,
}

/// Accumulates [`NoiseFloor`] a frame at a time.
#[derive(Clone, Debug, Default)]
pub struct NoiseFloorSum {
    var: f64,
    sq: f64,
}

impl NoiseFloorSum {
    /// Adds one reference frame and its standard error image.
    pub fn push(&mut self, reference: &Image, stderr: &Image) -> Result<()> {
        check_pair(stderr, reference)?;
        self.var += mean_square(stderr);
        self.sq += mean_square(reference);
        Ok(())
    }

    /// The floors over the frames pushed.
    pub fn finish(&self) -> NoiseFloor {
        if self.sq > 0.0 {
            NoiseFloor { rel_mse: self.var / self.sq, flicker: 2.0 * self.var / self.sq }
        } else {
            NoiseFloor::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fiberlod::rng::SplitMix64;
    use glam::Vec3;

    /// A stripe pattern moving one pixel per frame: the reference.
    fn moving(t: usize, n: u32) -> Image {
        let data = (0..n * n)
            .map(|i| {
                let (x, y) = ((i % n) as f32, (i / n) as f32);
                Vec3::splat(1.0 + 0.8 * ((x + 0.3 * y - t as f32) * 0.4).sin())
            })
            .collect();
        Image { width: n, height: n, data }
    }

    fn score(frames: usize, f: impl Fn(usize, &Image) -> Image) -> Scores {
        let mut s = Sequence::new();
        for t in 0..frames {
            let r = moving(t, 64);
            s.push(&f(t, &r), &r, None).unwrap();
        }
        s.finish()
    }

    /// The reference against itself does not flicker; a constant bias (the
    /// same image 20 % dark) has a per-frame error but almost no flicker;
    /// per-frame noise of deviation σ flickers by `2σ²/mean R²` (within
    /// 10 %: 64² pixels × 3 channels × 16 steps average out the noise's own
    /// spread, a few per cent) and is told from the biased sequence by
    /// more than a factor of 10, though its per-frame error is smaller.
    #[test]
    fn flicker_separates_noise_from_bias() {
        let exact = score(16, |_, r| r.clone());
        assert_eq!((exact.flicker, exact.mean_rel_mse), (0.0, 0.0));
        let biased = score(16, |_, r| Image { data: r.data.iter().map(|p| *p * 0.8).collect(), ..r.clone() });
        let sigma = 0.1f32;
        let noisy = score(16, |t, r| {
            let mut rng = SplitMix64::new(t as u64 + 1);
            let data =
                r.data.iter().map(|p| *p + Vec3::new(rng.normal(), rng.normal(), rng.normal()) * sigma).collect();
            Image { data, ..r.clone() }
        });
        let ref_sq: f64 = (0..16).map(|t| mean_square(&moving(t, 64))).sum::<f64>() / 16.0;
        let want = 2.0 * (sigma as f64).powi(2) / ref_sq;
        assert!((noisy.flicker / want - 1.0).abs() < 0.1, "noise: {} vs 2σ²/R² = {want}", noisy.flicker);
        assert!(noisy.flicker > 10.0 * biased.flicker, "noise {} vs bias {}", noisy.flicker, biased.flicker);
        assert!(noisy.mean_rel_mse < biased.mean_rel_mse);
        assert_eq!(noisy.flicker_per_step.len(), 16);
        let mean: f64 = noisy.flicker_per_step.iter().sum::<f64>() / 16.0;
        assert!((mean - noisy.flicker).abs() < 1e-12);
    }

    /// The loop is closed: against a still reference, a method that brightens
    /// by 1 % a frame over 8 frames steps by 0.01 seven times and then back
    /// by 0.07, so its flicker is `(7·0.01² + 0.07²)/8`, not `0.01²`.
    #[test]
    fn the_closing_step_counts() {
        let r = moving(0, 16);
        let mut s = Sequence::new();
        for t in 0..8 {
            let k = 1.0 + 0.01 * t as f32;
            s.push(&Image { data: r.data.iter().map(|p| *p * k).collect(), ..r.clone() }, &r, None).unwrap();
        }
        let got = s.finish().flicker;
        let want = (7.0 * 0.01f64.powi(2) + 0.07f64.powi(2)) / 8.0;
        assert!((got / want - 1.0).abs() < 1e-4, "{got} vs {want}");
    }

    /// An error only on the silhouette (a disc whose edge pixels jitter)
    /// flickers, but not inside; noise everywhere flickers inside too, by
    /// its share of the inside pixels.
    #[test]
    fn flicker_inside_leaves_out_the_silhouette() {
        let n = 32u32;
        let disc = |t: usize| {
            let r = 10.0 + 0.5 * (t % 2) as f32;
            let data = (0..n * n)
                .map(|i| {
                    let (x, y) = ((i % n) as f32 - 15.5, (i / n) as f32 - 15.5);
                    if (x * x + y * y).sqrt() < r {
                        Vec3::ONE
                    } else {
                        Vec3::ZERO
                    }
                })
                .collect();
            Image { width: n, height: n, data }
        };
        let still = disc(0);
        let mut s = Sequence::new();
        for t in 0..4 {
            s.push(&disc(t), &still, None).unwrap();
        }
        let edge = s.finish();
        assert!(edge.flicker > 0.0 && edge.flicker_inside == 0.0, "{} {}", edge.flicker, edge.flicker_inside);
        let mut s = Sequence::new();
        for t in 0..4 {
            let data = still.data.iter().map(|p| *p * (1.0 + 0.1 * (t % 2) as f32)).collect();
            s.push(&Image { data, ..still.clone() }, &still, None).unwrap();
        }
        let all = s.finish();
        let inside = interior(&still).iter().filter(|&&b| b).count() as f64;
        let lit = still.data.iter().filter(|p| p.x > 0.0).count() as f64;
        assert!((all.flicker_inside / all.flicker - inside / lit).abs() < 1e-9);
    }

    /// The floors are the reference's mean σ² over its mean square.
    #[test]
    fn noise_floor_is_the_reference_variance() {
        let r = moving(0, 8);
        let se = Image { data: vec![Vec3::splat(0.1); 64], ..r.clone() };
        let mut f = NoiseFloorSum::default();
        f.push(&r, &se).unwrap();
        f.push(&r, &se).unwrap();
        let floor = f.finish();
        // σ = 0.1 in f32, squared in f64: 1e-8 of room.
        let want = 0.01 / mean_square(&r);
        assert!((floor.rel_mse / want - 1.0).abs() < 1e-6 && (floor.flicker / (2.0 * want) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn mismatched_frames_are_refused() {
        let mut s = Sequence::new();
        s.push(&moving(0, 8), &moving(0, 8), None).unwrap();
        assert!(s.push(&moving(1, 16), &moving(1, 16), None).is_err());
        assert!(s.push(&moving(1, 8), &moving(1, 16), None).is_err());
    }
}
