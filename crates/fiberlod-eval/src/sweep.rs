//! The plane-ortho comparison sweep: pattern × configuration × LoD × method,
//! each cell scored against the exact reference (EVALUATION.md).

use crate::metrics;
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

/// One cell of the sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub scene: String,
    pub pattern: String,
    pub config: String,
    pub lod: f32,
    pub method: String,
    pub mse: f64,
    pub rel_mse: f64,
    pub flip: f32,
    /// CPU time per shaded pixel: the render's wall time × threads / pixels.
    pub eval_ns_per_pixel: f64,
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
        e("vmf+tilt-tt", "vmf:tilt-tt", k, Adaptive, true),
        e("vmf+sigma", "vmf:sigma", k, Adaptive, true),
        e("vmf K=4", "vmf", 4, Adaptive, true),
        e("vmf K=8", "vmf", 8, Adaptive, true),
        e("vmf K=32", "vmf", 32, Adaptive, true),
    ]
}

/// The images of one (pattern, configuration, LoD) cell, for callers that
/// save or lay them out.
pub struct CellImages<'a> {
    pub pattern: Pattern,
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
pub fn run(spec: &CompareSpec, mut on_cell: impl FnMut(&CellImages) -> Result<()>) -> Result<Vec<Row>> {
    let configs: Vec<LightView> = spec.configs.iter().map(|c| ortho::config(c)).collect::<Result<_>>()?;
    if spec.entries.is_empty() || spec.patterns.is_empty() || configs.is_empty() || spec.lods.is_empty() {
        return Err(fiberlod::Error::param("sweep", "needs at least one pattern, configuration, LoD and method"));
    }
    if spec.size == 0 || spec.size > 4096 {
        return Err(fiberlod::Error::param("size", format!("image size {} is outside 1..=4096", spec.size)));
    }
    let filters: Vec<Box<dyn filter::Filter>> = spec
        .entries
        .iter()
        .map(|e| filter::by_name(&e.filter, spec.params).map_err(|msg| fiberlod::Error::param("filter", msg)))
        .collect::<Result<_>>()?;
    for e in &spec.entries {
        e.bake_options(spec.seed).validate()?;
    }
    let threads = rayon::current_num_threads() as f64;
    let mut rows = Vec::new();
    for &pattern in &spec.patterns {
        let mut pp = PatternParams::default_for(pattern);
        pp.seed = spec.seed;
        let map = generate(pattern, &pp)?;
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
            for &lod in &spec.lods {
                let view = OrthoView { width: spec.size, height: spec.size, lod, offset: (0.0, 0.0) };
                bakes[0].1.check_lod(lod)?;
                let refimg = reference::render_from(&sat, &view);
                let exposure = metrics::exposure_for(&refimg);
                let mut images = Vec::with_capacity(spec.entries.len());
                for (e, filter) in spec.entries.iter().zip(&filters) {
                    let t0 = Instant::now();
                    let img = ortho::render(bake_of(e), filter.as_ref(), &view, wi, wo)?;
                    let ns = t0.elapsed().as_nanos() as f64 * threads / (spec.size as f64 * spec.size as f64);
                    let flip = metrics::flip(&img, &refimg, exposure, spec.ppd)?;
                    rows.push(Row {
                        scene: "plane-ortho".into(),
                        pattern: pattern.to_string(),
                        config: cfg.id.into(),
                        lod,
                        method: e.name.clone(),
                        mse: metrics::mse(&img, &refimg)?,
                        rel_mse: metrics::rel_mse(&img, &refimg)?,
                        flip: flip.mean,
                        eval_ns_per_pixel: ns,
                    });
                    images.push((e.name.clone(), img, flip));
                }
                on_cell(&CellImages { pattern, config: cfg, lod, reference: &refimg, exposure, methods: &images })?;
            }
        }
    }
    Ok(rows)
}

/// Per (pattern, method, LoD): geometric-mean relative MSE over the
/// configurations, the worst configuration, and the mean ꟻLIP.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SummaryRow {
    pub pattern: String,
    pub method: String,
    pub lod: f32,
    pub geomean_rel_mse: f64,
    pub worst_rel_mse: f64,
    pub worst_config: String,
    pub mean_flip: f32,
    pub max_flip: f32,
}

/// Relative MSEs of exactly 0 are floored at 1e-30 so the log stays finite.
pub fn summarize(rows: &[Row]) -> Vec<SummaryRow> {
    let mut keys: Vec<(String, String, i64)> = Vec::new();
    for r in rows {
        let key = (r.pattern.clone(), r.method.clone(), (r.lod * 1000.0).round() as i64);
        if !keys.contains(&key) {
            keys.push(key);
        }
    }
    keys.into_iter()
        .map(|(pattern, method, lod_key)| {
            let cell: Vec<&Row> = rows
                .iter()
                .filter(|r| r.pattern == pattern && r.method == method && (r.lod * 1000.0).round() as i64 == lod_key)
                .collect();
            let n = cell.len() as f64;
            let geomean = (cell.iter().map(|r| r.rel_mse.max(1e-30).ln()).sum::<f64>() / n).exp();
            let worst = cell.iter().max_by(|a, b| a.rel_mse.total_cmp(&b.rel_mse)).expect("non-empty cell");
            SummaryRow {
                pattern,
                method,
                lod: lod_key as f32 / 1000.0,
                geomean_rel_mse: geomean,
                worst_rel_mse: worst.rel_mse,
                worst_config: worst.config.clone(),
                mean_flip: cell.iter().map(|r| r.flip).sum::<f32>() / n as f32,
                max_flip: cell.iter().map(|r| r.flip).fold(0.0, f32::max),
            }
        })
        .collect()
}

/// The summary as a Markdown table per pattern: one row per LoD, one column
/// per method, each `geomean (worst config)`.
pub fn summary_markdown(summary: &[SummaryRow]) -> String {
    let mut patterns: Vec<&str> = Vec::new();
    let mut methods: Vec<&str> = Vec::new();
    let mut lods: Vec<f32> = Vec::new();
    for s in summary {
        if !patterns.contains(&s.pattern.as_str()) {
            patterns.push(&s.pattern);
        }
        if !methods.contains(&s.method.as_str()) {
            methods.push(&s.method);
        }
        if !lods.contains(&s.lod) {
            lods.push(s.lod);
        }
    }
    let mut out = String::new();
    for p in patterns {
        let find = |m: &str, l: f32| summary.iter().find(|s| s.pattern == p && s.method == m && s.lod == l);
        out += &lod_table(
            &format!("{p}: relative MSE, geometric mean over configurations (worst)"),
            &methods,
            &lods,
            |m, l| {
                find(m, l).map(|s| format!("{:.2e} ({}: {:.1e})", s.geomean_rel_mse, s.worst_config, s.worst_rel_mse))
            },
        );
        let baselines: Vec<&str> = ["naive", "toksvig", "moments", "vmf-paper"]
            .into_iter()
            .filter(|b| methods.contains(b) && methods.contains(&"vmf"))
            .collect();
        if !baselines.is_empty() {
            let columns: Vec<String> = baselines.iter().map(|b| format!("{b} / vmf")).collect();
            let columns: Vec<&str> = columns.iter().map(String::as_str).collect();
            out += &lod_table(
                &format!("{p}: how many times lower vmf's geometric-mean relative MSE is"),
                &columns,
                &lods,
                |c, l| {
                    let b = c.trim_end_matches(" / vmf");
                    let (x, v) = (find(b, l)?.geomean_rel_mse, find("vmf", l)?.geomean_rel_mse);
                    // Below 1e-10 both are exact up to f32 rounding; a ratio of noise says nothing.
                    Some(if x < 1e-10 && v < 1e-10 {
                        "both exact".into()
                    } else {
                        format!("{:.0}×", x / v.max(1e-30))
                    })
                },
            );
        }
        out += &lod_table(&format!("{p}: mean ꟻLIP (max over configurations)"), &methods, &lods, |m, l| {
            find(m, l).map(|s| format!("{:.4} ({:.4})", s.mean_flip, s.max_flip))
        });
    }
    out
}

/// A Markdown table with one row per LoD and one column per name; missing
/// cells print as "–".
fn lod_table(title: &str, columns: &[&str], lods: &[f32], cell: impl Fn(&str, f32) -> Option<String>) -> String {
    let mut out = format!("\n### {title}\n\n| LoD |");
    for c in columns {
        out += &format!(" {c} |");
    }
    out += "\n|---|";
    out += &"---|".repeat(columns.len());
    out += "\n";
    for &l in lods {
        out += &format!("| {l} |");
        for c in columns {
            out += &format!(" {} |", cell(c, l).unwrap_or_else(|| "–".into()));
        }
        out += "\n";
    }
    out
}

/// Rows as CSV with a header line.
pub fn rows_csv(rows: &[Row]) -> String {
    let mut out = String::from("scene,pattern,config,lod,method,mse,rel_mse,flip,eval_ns_per_pixel\n");
    for r in rows {
        out += &format!(
            "{},{},{},{},{},{:e},{:e},{},{:.1}\n",
            r.scene, r.pattern, r.config, r.lod, r.method, r.mse, r.rel_mse, r.flip, r.eval_ns_per_pixel
        );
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
        let s = summarize(&rows);
        let g = |m: &str, l: f32| s.iter().find(|r| r.method == m && r.lod == l).unwrap().geomean_rel_mse;
        assert!(g("vmf", 0.0) < 1e-8 && g("vmf-paper", 0.0) < 1e-4);
        for b in ["toksvig", "moments"] {
            assert!(g(b, 3.0) > 100.0 * g("vmf", 3.0), "{b}: {} vs vmf {}", g(b, 3.0), g("vmf", 3.0));
        }
        let md = summary_markdown(&s);
        assert!(md.contains("### knit: relative MSE") && md.contains("both exact"));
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
