//! `toksvig`: the mean tangent with both longitudinal widths widened by
//! Toksvig's variance (MATH.md §6).

use super::{mean_tangent, shade_single, Filter};
use crate::bake::{Channels, Stats};
use crate::bsdf::{Params, Rgb};
use glam::Vec3;

/// `toksvig`: widen both longitudinal lobes by `σ² = (1−|t̄|)/|t̄|` (MATH.md §6).
pub struct Toksvig(pub Params);

impl Filter for Toksvig {
    fn channels(&self) -> Channels {
        Channels::MEAN_ONLY
    }

    fn eval(&self, s: &Stats, wi: Vec3, wo: Vec3) -> Rgb {
        let (t, len) = mean_tangent(s);
        let var = if len > 0.0 { (1.0 - len) / len } else { 1e4 };
        let p = &self.0;
        let (br, btt) = ((p.beta_r * p.beta_r + var).sqrt(), (p.beta_tt * p.beta_tt + var).sqrt());
        shade_single(p, s.mean[3], s.tint(), t, wi, wo, br, btt)
    }
}
