//! Named materials (MATH.md §2.5): the demo material and Khungurn et al.
//! 2015's fits, with the albedo rescaling rule.

use super::Params;
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Named parameter sets: the demo material and Khungurn et al. 2015's fits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// EVALUATION.md's demo material (β_R = 6°, β_TT = 10°, grey albedos).
    #[default]
    Demo,
    /// Silk (β_R = 1°).
    Silk,
    /// Cotton.
    Cotton,
    /// Polyester.
    Polyester,
    /// Fleece.
    Fleece,
    /// Gabardine.
    Gabardine,
}

impl Preset {
    /// Every preset.
    pub const ALL: [Preset; 6] =
        [Preset::Demo, Preset::Silk, Preset::Cotton, Preset::Polyester, Preset::Fleece, Preset::Gabardine];

    /// The preset's CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Demo => "demo",
            Preset::Silk => "silk",
            Preset::Cotton => "cotton",
            Preset::Polyester => "polyester",
            Preset::Fleece => "fleece",
            Preset::Gabardine => "gabardine",
        }
    }

    /// The parameters. The fitted albedos sum above 1 because the fits carry
    /// Fresnel and normalisation factors this model lacks, so they are
    /// rescaled: a diffuse albedo of 0.05 (grey) is added, and all three
    /// lobes are multiplied by one factor so that the brightest channel of
    /// `A_R + A_TT + A_D` is 0.95 (energy-conserving with margin). Tilts are
    /// `α_R = −3°` and `α_TT = +1.5°` (Marschner's `α_TT = −α_R/2`).
    pub fn params(self) -> Params {
        let fit = |a_r: [f32; 3], a_tt: [f32; 3], b_r: f32, b_tt: f32, g_tt: f32| {
            let (a_r, a_tt, a_d) = (Vec3::from(a_r), Vec3::from(a_tt), Vec3::splat(0.05));
            let s = 0.95 / (a_r + a_tt + a_d).max_element();
            Params {
                beta_r: b_r.to_radians(),
                alpha_r: (-3f32).to_radians(),
                beta_tt: b_tt.to_radians(),
                alpha_tt: 1.5f32.to_radians(),
                gamma_tt: g_tt.to_radians(),
                a_r: a_r * s,
                a_tt: a_tt * s,
                a_d: a_d * s,
            }
        };
        match self {
            Preset::Demo => Params::default(),
            Preset::Silk => fit([0.745, 0.008, 0.070], [0.620, 0.553, 0.562], 1.0, 10.0, 19.8),
            Preset::Cotton => fit([0.989, 0.959, 0.874], [0.999, 0.999, 0.999], 1.0, 27.2, 38.3),
            Preset::Polyester => fit([0.7, 0.7, 0.7], [0.6, 0.0, 0.8], 5.2, 10.0, 25.0),
            Preset::Fleece => fit([0.040, 0.087, 0.087], [0.452, 0.725, 0.948], 7.2, 10.0, 26.0),
            Preset::Gabardine => fit([0.185, 0.047, 0.069], [0.999, 0.330, 0.354], 2.1, 10.0, 23.5),
        }
    }
}

impl std::str::FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Preset::ALL.into_iter().find(|p| p.name() == s).ok_or_else(|| {
            let names: Vec<_> = Preset::ALL.iter().map(|p| p.name()).collect();
            format!("unknown material preset '{s}' (expected one of {})", names.join(", "))
        })
    }
}
