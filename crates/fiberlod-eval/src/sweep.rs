//! The plane-ortho comparison sweep: pattern × configuration × LoD × method,
//! each cell scored against the exact reference (EVALUATION.md).

use crate::metrics;
use crate::record::{self, Record};
use fiberlod::bake::{Bake, BakeOptions, ClusterMode};
use fiberlod::bsdf::Params;
use fiberlod::filter::{self, Method};
use fiberlod::image::Image;
use fiberlod::ortho::{self, LightView, OrthoView};
use fiberlod::texture::{generate, Pattern, PatternParams};
use fiberlod::{reference, Result};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Everything that determines a sweep's numbers; written into its outputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CompareSpec {
    pub patterns: Vec<Pattern>,
    /// Coloured maps, by source (`builtin:shot-silk`, a `.wif` draft, a map
    /// with its colour map beside it; [`fiberlod::texture::load_source`]),
    /// swept after the patterns. Their panels are named by the source's
    /// name (`shot-silk`) or file stem.
    #[serde(default)]
    pub fabrics: Vec<String>,
    pub configs: Vec<String>,
    pub lods: Vec<f32>,
    /// What is compared: a filter and the bake it reads.
    pub entries: Vec<Entry>,
    /// Image width and height in pixels.
    pub size: u32,
    pub seed: u64,
    pub params: Params,
    pub ppd: f32,
}

impl Default for CompareSpec {
    fn default() -> Self {
        CompareSpec {
            patterns: vec![Pattern::Knit, Pattern::Plain],
            fabrics: Vec::new(),
            configs: ortho::CONFIGS.iter().map(|c| c.id.to_string()).collect(),
            lods: (0..8).map(|l| l as f32).collect(),
            entries: Method::ALL.iter().map(|&m| Entry::method(m, 16)).collect(),
            size: 256,
            seed: 1,
            params: Params::default(),
            ppd: metrics::DEFAULT_PPD,
        }
    }
}

/// One compared column: a filter (see [`filter::by_name`]) and its bake.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Entry {
    /// The column's name in the outputs.
    pub name: String,
    pub filter: String,
    pub k: usize,
    pub clusters: ClusterMode,
    pub covariance: bool,
}

impl Entry {
    /// A method with the bake it is defined on: fixed clusters without
    /// covariance for `vmf-paper` (as in the paper), adaptive clusters with
    /// covariance for `vmf`. The baselines read only the mean and moment
    /// pyramids, which every bake has, so they share `vmf`'s.
    pub fn method(m: Method, k: usize) -> Entry {
        let o = m.bake_options(k, 0);
        Entry { name: m.name().into(), filter: m.name().into(), k, clusters: o.mode, covariance: o.covariance }
    }

    /// The `separate` baseline (MATH.md §6.1) on vmf's bake.
    pub fn separate(k: usize) -> Entry {
        let o = Method::Vmf.bake_options(k, 0);
        Entry {
            name: filter::SEPARATE.into(),
            filter: filter::SEPARATE.into(),
            k,
            clusters: o.mode,
            covariance: o.covariance,
        }
    }

    fn bake_options(&self, seed: u64) -> BakeOptions {
        BakeOptions { k: self.k, mode: self.clusters, covariance: self.covariance, seed }
    }
}

/// The columns of `fiberlod ablate`: each of vmf's parts switched off or
/// varied one at a time, beside `vmf-paper` and `vmf` itself.
pub fn ablation_entries(k: usize) -> Vec<Entry> {
    let e = |name: &str, filter: &str, k: usize, clusters, covariance| Entry {
        name: name.into(),
        filter: filter.into(),
        k,
        clusters,
        covariance,
    };
    use ClusterMode::{Adaptive, Fixed};
    vec![
        e("vmf-paper", "vmf-paper", k, Fixed, false),
        e("fixed+cov", "vmf", k, Fixed, true),
        e("adaptive,no-widen", "vmf:none", k, Adaptive, true),
        e("adaptive+iso", "vmf:iso", k, Adaptive, false),
        e("vmf,no-tilt", "vmf:no-tilt", k, Adaptive, true),
        e("vmf,tt-at-mu", "vmf:tt-mu", k, Adaptive, true),
        e("vmf", "vmf", k, Adaptive, true),
        e("vmf+swing-nodes", "vmf:near", k, Adaptive, true),
        e("vmf+tilt-tt", "vmf:tilt-tt", k, Adaptive, true),
        e("vmf+seven-nodes", "vmf:hex7", k, Adaptive, true),
        e("vmf+sigma", "vmf:sigma", k, Adaptive, true),
        e("vmf K=4", "vmf", 4, Adaptive, true),
        e("vmf K=8", "vmf", 8, Adaptive, true),
        e("vmf K=32", "vmf", 32, Adaptive, true),
    ]
}

/// The images of one (pattern, configuration, LoD) cell, for callers that
/// save or lay them out.
pub struct CellImages<'a> {
    /// The pattern's or fabric's name.
    pub pattern: &'a str,
    pub config: &'a LightView,
    pub lod: f32,
    pub reference: &'a Image,
    pub exposure: f32,
    /// `(entry name, image, FLIP result)` in `spec.entries` order.
    pub methods: &'a [(String, Image, metrics::FlipResult)],
}

/// Runs the sweep. Every entry's filter name is checked before any work.
/// `on_cell` is called after every (pattern, config, LoD)
/// cell with its images (for progress and for writing pictures).
pub fn run(spec: &CompareSpec, mut on_cell: impl FnMut(&CellImages) -> Result<()>) -> Result<Vec<Record>> {
    let configs: Vec<LightView> = spec.configs.iter().map(|c| ortho::config(c)).collect::<Result<_>>()?;
    if spec.entries.is_empty() || spec.map_count() == 0 || configs.is_empty() || spec.lods.is_empty() {
        return Err(fiberlod::Error::param("sweep", "needs at least one pattern, configuration, LoD and method"));
    }
    if spec.size == 0 || spec.size > 4096 {
        return Err(fiberlod::Error::param("size", format!("image size {} is outside 1..=4096", spec.size)));
    }
    let filters: Vec<Box<dyn filter::Filter>> =
        spec.entries.iter().map(|e| filter::by_name(&e.filter, spec.params)).collect::<Result<_>>()?;
    for e in &spec.entries {
        e.bake_options(spec.seed).validate()?;
    }
    let device = format!("CPU, {} threads", rayon::current_num_threads());
    let mut rows = Vec::new();
    // Fabrics are loaded (and refused) before any work.
    let mut fabrics = Vec::with_capacity(spec.fabrics.len());
    for f in &spec.fabrics {
        fabrics.push((fabric_name(f), fiberlod::texture::load_source(f)?.0));
    }
    let patterns = spec.patterns.iter().map(|&pattern| -> Result<(String, fiberlod::TangentMap)> {
        let mut pp = PatternParams::default_for(pattern);
        pp.seed = spec.seed;
        Ok((pattern.to_string(), generate(pattern, &pp)?))
    });
    for item in patterns.chain(fabrics.into_iter().map(Ok)) {
        let (pattern, map) = item?;
        let pattern = pattern.as_str();
        // One bake per distinct bake option set, shared by the entries.
        let mut bakes: Vec<(BakeOptions, Bake)> = Vec::new();
        for e in &spec.entries {
            let o = e.bake_options(spec.seed);
            if !bakes.iter().any(|(b, _)| *b == o) {
                bakes.push((o, Bake::new(&map, o)?));
            }
        }
        let bake_of = |e: &Entry| &bakes.iter().find(|(o, _)| *o == e.bake_options(spec.seed)).expect("baked above").1;
        for cfg in &configs {
            let (wi, wo) = (cfg.wi(), cfg.wo());
            // The texel responses depend on the light and view, not the LoD.
            let sat = reference::responses_sat(&map, &spec.params, wi, wo);
            let decorrelated = reference::Decorrelated::new(&map, &spec.params, wi, wo);
            for &lod in &spec.lods {
                let view = OrthoView { width: spec.size, height: spec.size, lod, offset: (0.0, 0.0) };
                bakes[0].1.check_lod(lod)?;
                let refimg = reference::render_from(&sat, &view);
                let exposure = metrics::exposure_for(&refimg);
                let correlation = match &decorrelated {
                    Some(d) => Some(metrics::rel_mse(&d.render(&view), &refimg)?),
                    None => None,
                };
                let mut images = Vec::with_capacity(spec.entries.len());
                for (e, filter) in spec.entries.iter().zip(&filters) {
                    let t0 = Instant::now();
                    let img = ortho::render(bake_of(e), filter.as_ref(), &view, wi, wo)?;
                    let frame_ms = t0.elapsed().as_secs_f64() * 1e3;
                    let flip = metrics::flip(&img, &refimg, exposure, spec.ppd)?;
                    rows.push(Record {
                        id: format!("{pattern}_{}_lod{lod}_{}", cfg.id, e.name),
                        scene: "plane-ortho".into(),
                        pattern: pattern.to_string(),
                        lighting: if cfg.is_back() { "back" } else { "front" }.into(),
                        config: cfg.id.into(),
                        level_kind: "lod".into(),
                        level: lod,
                        method: e.name.clone(),
                        mse: metrics::mse(&img, &refimg)?,
                        rel_mse: metrics::rel_mse(&img, &refimg)?,
                        flip: flip.mean,
                        frame_ms,
                        device: device.clone(),
                        clock: "wall".into(),
                        width: spec.size,
                        height: spec.size,
                        reference: "exact".into(),
                        ref_spp: 0,
                        ref_stderr: 0.0,
                        ref_noise_rel_mse: 0.0,
                        rel_mse_mip: None,
                        ref_flip_floor: None,
                        footprint_rel_mse: None,
                        footprint_flip: None,
                        colour_correlation: correlation,
                    });
                    images.push((e.name.clone(), img, flip));
                }
                on_cell(&CellImages { pattern, config: cfg, lod, reference: &refimg, exposure, methods: &images })?;
            }
        }
    }
    Ok(rows)
}

/// How many (pattern, configuration, LoD, entry) cells the sweep scores.
pub fn cell_count(spec: &CompareSpec) -> usize {
    spec.map_count() * spec.configs.len() * spec.lods.len() * spec.entries.len()
}

/// Where a cell's colour correlation (`Record::colour_correlation`) is at
/// least this, the correlation of colour with direction *shows*: an exact
/// BCSDF filter fed the footprint's mean colour is off by at least this
/// relative MSE.
pub const CORRELATION_SHOWS: f64 = 1e-3;

/// A coloured panel's table of `separate` against `vmf` where the
/// correlation shows: per LoD, the configurations whose colour correlation
/// is at least [`CORRELATION_SHOWS`], and over them the geometric means of
/// each one's relative MSE and their ratio.
fn correlation_table(panel: &str, spec: &CompareSpec, records: &[Record]) -> String {
    use std::fmt::Write;
    let names = |m: &str| spec.entries.iter().any(|e| e.name == m);
    if !names("vmf") || !names(filter::SEPARATE) {
        return String::new();
    }
    let mut out = format!(
        "\n### {panel}: where colour correlates with direction (decorrelated exact ≥ {CORRELATION_SHOWS:.0e} relative MSE)\n\n\
| level | configurations | decorrelated exact | separate | vmf | separate / vmf |\n|---|---|---|---|---|---|\n"
    );
    for &lod in &spec.lods {
        let cell = |m: &str, c: &str| {
            records.iter().find(|r| r.pattern == panel && r.level == lod && r.config == c && r.method == m)
        };
        let shows: Vec<&String> = spec
            .configs
            .iter()
            .filter(|c| cell("vmf", c).and_then(|r| r.colour_correlation).is_some_and(|x| x >= CORRELATION_SHOWS))
            .collect();
        if shows.is_empty() {
            let _ = writeln!(out, "| LoD {lod} | none | – | – | – | – |");
            continue;
        }
        let geo = |f: &dyn Fn(&Record) -> f64, m: &str| {
            let logs: f64 = shows.iter().filter_map(|c| cell(m, c)).map(|r| f(r).max(1e-30).ln()).sum();
            (logs / shows.len() as f64).exp()
        };
        let (corr, sep, vmf) = (
            geo(&|r| r.colour_correlation.unwrap_or(0.0), "vmf"),
            geo(&|r| r.rel_mse, filter::SEPARATE),
            geo(&|r| r.rel_mse, "vmf"),
        );
        let list: Vec<&str> = shows.iter().map(|c| c.as_str()).collect();
        let _ = writeln!(
            out,
            "| LoD {lod} | {} | {corr:.2e} | {sep:.2e} | {vmf:.2e} | {:.1}× |",
            list.join(" "),
            sep / vmf.max(1e-30)
        );
    }
    out
}

/// A fabric's panel name: a built-in's name, or a file's stem.
pub fn fabric_name(source: &str) -> String {
    match source.strip_prefix("builtin:") {
        Some(name) => name.to_string(),
        None => {
            std::path::Path::new(source).file_stem().map_or(source.to_string(), |s| s.to_string_lossy().into_owned())
        }
    }
}

impl CompareSpec {
    /// The maps swept: patterns and fabrics.
    pub fn map_count(&self) -> usize {
        self.patterns.len() + self.fabrics.len()
    }

    /// The panels' names, patterns first.
    pub fn panels(&self) -> Vec<String> {
        self.patterns.iter().map(|p| p.to_string()).chain(self.fabrics.iter().map(|f| fabric_name(f))).collect()
    }
}

/// The sweep's summary: one table per pattern ([`record::summary_table`]),
/// a row per LoD, a column per entry, over the spec's configurations.
pub fn summary_markdown(spec: &CompareSpec, records: &[Record]) -> String {
    let summary = record::summarize(records, |r| r.pattern.clone());
    let methods: Vec<String> = spec.entries.iter().map(|e| e.name.clone()).collect();
    let levels: Vec<(f32, String)> = spec.lods.iter().map(|&l| (l, format!("LoD {l}"))).collect();
    let none: &dyn Fn(f32) -> Vec<String> = &|_| Vec::new();
    let mut out = String::new();
    for (i, p) in spec.panels().into_iter().enumerate() {
        out += &record::summary_table(
            &summary,
            &record::Table {
                panel: &p,
                title: ": relative MSE",
                methods: &methods,
                levels: &levels,
                configs: &spec.configs,
                extra: (&[], none),
            },
        );
        // Fabrics follow the patterns.
        if i >= spec.patterns.len() {
            out += &correlation_table(&p, spec, records);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small sweep: one row per cell and method with finite metrics, and
    /// the central claim at LoD 3 on knit (the full sweep is `fiberlod demo`).
    #[test]
    fn small_sweep_rows_and_central_claim() {
        let spec = CompareSpec {
            patterns: vec![Pattern::Knit],
            configs: vec!["F1".into(), "B1".into()],
            lods: vec![0.0, 3.0],
            size: 32,
            ..CompareSpec::default()
        };
        let mut cells = 0;
        let rows = run(&spec, |c| {
            cells += 1;
            assert_eq!(c.methods.len(), 5);
            Ok(())
        })
        .unwrap();
        assert_eq!(cells, 4);
        assert_eq!(rows.len(), 4 * 5);
        assert!(rows.iter().all(|r| r.rel_mse.is_finite() && r.flip.is_finite() && r.scene == "plane-ortho"));
        let s = record::summarize(&rows, |r| r.pattern.clone());
        let g = |m: &str, l: f32| s.iter().find(|r| r.method == m && r.level == l).unwrap().geomean_rel_mse;
        assert!(g("vmf", 0.0) < 1e-8 && g("vmf-paper", 0.0) < 1e-4);
        for b in ["toksvig", "moments"] {
            assert!(g(b, 3.0) > 100.0 * g("vmf", 3.0), "{b}: {} vs vmf {}", g(b, 3.0), g("vmf", 3.0));
        }
        let md = summary_markdown(&spec, &rows);
        assert!(md.contains("### knit: relative MSE") && md.contains("both < 1e-6"), "{md}");
    }

    /// A coloured fabric in the sweep: its panel is named by the fabric, it
    /// gets the `separate` column, and where the correlation of colour with
    /// direction shows (grazing back light B3, LoD 3) `vmf` is within 1e-3 of the
    /// exact reference and at least 30× below `separate` (the full sweep:
    /// `fiberlod demo`, RESULTS.md §11). An unknown fabric is refused by
    /// name before any work.
    #[test]
    fn coloured_fabrics_are_swept_with_the_separate_baseline() {
        let spec = CompareSpec {
            patterns: vec![],
            fabrics: vec!["builtin:shot-silk".into()],
            configs: vec!["B3".into()],
            lods: vec![3.0],
            size: 32,
            entries: vec![Entry::method(Method::Vmf, 16), Entry::separate(16)],
            ..CompareSpec::default()
        };
        let rows = run(&spec, |c| {
            assert_eq!(c.pattern, "shot-silk");
            Ok(())
        })
        .unwrap();
        let get = |m: &str| rows.iter().find(|r| r.method == m).unwrap().rel_mse;
        assert!(get("vmf") < 1e-3, "vmf {}", get("vmf"));
        assert!(get("separate") > 30.0 * get("vmf"), "separate {} vs vmf {}", get("separate"), get("vmf"));
        let md = summary_markdown(&spec, &rows);
        assert!(md.contains("### shot-silk: relative MSE") && md.contains("| LoD 3 | B3 |"), "{md}");
        assert!(rows.iter().all(|r| r.colour_correlation.is_some_and(|c| c >= CORRELATION_SHOWS)));
        let bad = CompareSpec { fabrics: vec!["builtin:tweed".into()], ..spec };
        let e = run(&bad, |_| panic!("no cell before the fabrics load")).unwrap_err().to_string();
        assert!(e.contains("builtin:tweed"), "{e}");
    }

    #[test]
    fn bad_specs_are_refused_before_any_work() {
        let bad = CompareSpec { configs: vec!["Z9".into()], ..CompareSpec::default() };
        assert!(run(&bad, |_| Ok(())).unwrap_err().to_string().contains("Z9"));
        let empty = CompareSpec { entries: vec![], ..CompareSpec::default() };
        assert!(run(&empty, |_| Ok(())).is_err());
        let mut typo = CompareSpec { size: 8, lods: vec![1.0], ..CompareSpec::default() };
        typo.entries[0].filter = "vmf:typo".into();
        assert!(run(&typo, |_| Ok(())).unwrap_err().to_string().contains("vmf:typo"));
    }
}
