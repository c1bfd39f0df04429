//! `naive`: shade once at the normalised mipmapped mean tangent (MATH.md §6).

use super::{mean_tangent, shade_single, Filter};
use crate::bake::{Channels, Stats};
use crate::bsdf::{Params, Rgb};
use glam::Vec3;

/// `naive`: shade once at the normalised mipmapped mean tangent (MATH.md §6).
pub struct Naive(pub Params);

impl Filter for Naive {
    fn channels(&self) -> Channels {
        Channels::MEAN_ONLY
    }

    fn eval(&self, s: &Stats, wi: Vec3, wo: Vec3) -> Rgb {
        let (t, _) = mean_tangent(s);
        shade_single(&self.0, s.mean[3], s.tint(), t, wi, wo, self.0.beta_r, self.0.beta_tt)
    }
}
