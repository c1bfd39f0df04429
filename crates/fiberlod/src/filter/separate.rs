//! `separate`: the footprint's mean yarn colour times the uncoloured `vmf`
//! (MATH.md §6.1), what a renderer gets from a base-colour MIP chain beside
//! a filtered BCSDF.

use super::{Filter, Vmf};
use crate::bake::{Channels, Stats};
use crate::bsdf::Rgb;
use glam::Vec3;

/// `separate`: `vmf`'s lobes with every cluster's colour replaced by the
/// footprint's mean colour `mean(c·rgb) / mean(c)`. R stays white, as in
/// every method; only the correlation of colour with direction is lost.
/// On an uncoloured bake it is `vmf`.
pub struct Separate(pub Vmf);

impl Filter for Separate {
    fn channels(&self) -> Channels {
        self.0.channels()
    }

    fn eval(&self, s: &Stats, wi: Vec3, wo: Vec3) -> Rgb {
        let Some(colour) = &s.colour else { return self.0.eval(s, wi, wo) };
        if s.mean[3] <= 0.0 {
            return Rgb::ZERO;
        }
        let mean = Vec3::from(colour.mean) / s.mean[3];
        let mut flat = s.clone();
        if let Some(c) = &mut flat.colour {
            for (t, cl) in c.clusters.iter_mut().zip(&s.clusters) {
                *t = (mean * cl[3]).to_array();
            }
        }
        self.0.eval(&flat, wi, wo)
    }
}
