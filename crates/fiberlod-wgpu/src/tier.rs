//! The budget ladder: named shader configurations an engine picks per
//! platform (docs/DESIGN.md, "The budget ladder"). A tier fixes what
//! costs: the method, the clusters K, the statistics' layout and the
//! footprint taps; the material and the lights stay the scene's.
//! `fiberlod tiers` measures each tier's accuracy (`fiberlod demo`'s
//! sweep) and cost (layers per pixel, frame time, ACO's figures), and
//! `fiberlod export --tier` writes a tier's bake and shaders.
//!
//! What a tier cannot do: change K within one bake. The cost of vmf's
//! cluster loop is its trip count, K (or the clusters with weight), so a
//! cheaper tier needs its own bake, with its own memory.

use crate::bake_texture::Layout;
use fiberlod::filter::Method;

/// One rung of the ladder.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Tier {
    /// vmf as `fiberlod render` runs it by default: K = 16 in the compact
    /// layout (2.3 MiB for a 512² map), the accuracy of RESULTS §1.
    Vmf,
    /// The same filter and bake in the full layout: no packed level-0
    /// gather, so fewer registers and instructions on every chip, for 12×
    /// the texture memory. The same images to storage rounding.
    Desktop,
    /// vmf with K = 4 in the full layout: at most K + 2K = 12 layers per
    /// lookup, for the fill rate and bandwidth of a phone.
    Mobile,
}

impl Tier {
    pub const ALL: [Tier; 3] = [Tier::Vmf, Tier::Desktop, Tier::Mobile];

    pub fn name(self) -> &'static str {
        match self {
            Tier::Vmf => "vmf",
            Tier::Desktop => "desktop",
            Tier::Mobile => "mobile",
        }
    }

    /// The shading method.
    pub fn method(self) -> Method {
        Method::Vmf
    }

    /// Clusters per texel of the bake.
    pub fn k(self) -> usize {
        match self {
            Tier::Vmf | Tier::Desktop => 16,
            Tier::Mobile => 4,
        }
    }

    /// The statistics' layout.
    pub fn layout(self) -> Layout {
        match self {
            Tier::Vmf => Layout::Compact,
            Tier::Desktop | Tier::Mobile => Layout::Full,
        }
    }

    /// The most texture layers one footprint tap reads at any level
    /// (`passes::mesh::layers_fetched` with every cluster weighted).
    pub fn max_layers_per_lookup(self) -> u32 {
        let k = self.k() as u32;
        match self.layout() {
            // Below level 2: 16 packed level-0 texels, plus level 2's
            // layers between levels 1 and 2.
            Layout::Compact => 16 + 3 * k,
            Layout::Full => 3 * k,
        }
    }

    /// One line for `--help` and the tables.
    pub fn summary(self) -> &'static str {
        match self {
            Tier::Vmf => "vmf, K = 16, compact layout (the default render)",
            Tier::Desktop => "vmf, K = 16, full layout (fewer registers, 12× the memory)",
            Tier::Mobile => "vmf, K = 4, full layout (at most 12 layers per pixel)",
        }
    }
}

impl std::fmt::Display for Tier {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Tier {
    type Err = String;
    fn from_str(s: &str) -> Result<Tier, String> {
        Tier::ALL.into_iter().find(|t| t.name() == s).ok_or_else(|| {
            let names: Vec<&str> = Tier::ALL.iter().map(|t| t.name()).collect();
            format!("unknown tier '{s}' (expected one of {})", names.join(", "))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passes::mesh::layers_fetched;
    use fiberlod::bake::{Bake, Channels, Stats};
    use fiberlod::texture::{generate, Pattern, PatternParams};

    #[test]
    fn names_round_trip_and_unknown_ones_list_the_tiers() {
        for t in Tier::ALL {
            assert_eq!(t.name().parse::<Tier>().unwrap(), t);
        }
        let e = "phone".parse::<Tier>().unwrap_err();
        assert!(e.contains("phone") && e.contains("vmf, desktop, mobile"), "{e}");
    }

    /// The mobile tier's budget, at most 12 layers per lookup, holds on a
    /// real bake at every level, counted by the shader's CPU twin.
    #[test]
    fn mobile_reads_at_most_twelve_layers_at_every_level() {
        let t = Tier::Mobile;
        assert!(t.max_layers_per_lookup() <= 12);
        let map = generate(Pattern::Knit, &PatternParams::default_for(Pattern::Knit)).unwrap();
        let b = Bake::new(&map, t.method().bake_options(t.k(), 1)).unwrap();
        let mut worst = 0;
        let mut st = Stats::default();
        for l in 0..=b.max_lod() as u32 {
            for i in 0..64 * 64 {
                let (u, v) = ((i % 64) as f32 / 64.0, (i / 64) as f32 / 64.0);
                b.sample(u, v, l as f32, Channels::ALL, &mut st);
                worst = worst.max(layers_fetched(t.method(), t.k() as u32, &st, t.layout(), l as f32));
            }
        }
        assert!(worst <= t.max_layers_per_lookup(), "{worst} layers");
        assert!(worst > 4, "some texel has weighted clusters: {worst}");
    }

    #[test]
    fn the_vmf_tier_is_what_render_uploads_by_default() {
        let map = generate(Pattern::Knit, &PatternParams::default_for(Pattern::Knit)).unwrap();
        let b = Bake::new(&map, Method::Vmf.bake_options(16, 1)).unwrap();
        assert_eq!(Layout::default_for(Tier::Vmf.method(), &b), Tier::Vmf.layout());
        assert_eq!(Tier::Vmf.k(), 16);
    }
}
