//! The one record type of every sweep — `compare`, `demo`, `ablate` and
//! `eval` — with its one summary, its one CSV writer and its one Markdown
//! table (EVALUATION.md, "Summary statistics").
//!
//! A [`Record`] is one cell: one method on one scene, pattern, light/view
//! configuration and level, scored against its reference. A summary groups
//! records by *panel* (a pattern on plane-ortho, a scene and lighting in
//! `eval`) and level, and gives the geometric mean of relative MSE over the
//! panel's configurations, the worst one, and the mean ꟻLIP.

use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// One cell's scores: `cells/<id>.json` of `eval`, one row of every
/// `results.{json,csv}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// The cell's id, unique in its run.
    pub id: String,
    /// `plane-ortho`, `plane-persp`, `dress` or `tablecloth`.
    pub scene: String,
    /// The tangent map's pattern (`knit`, `plain`, …).
    #[serde(default)]
    pub pattern: String,
    /// `front` or `back`.
    pub lighting: String,
    /// plane-ortho: the configuration F1–B4; elsewhere `front` or `back`.
    pub config: String,
    /// `lod` (plane-ortho, exact) or `distance` (a factor on the scene's camera distance).
    pub level_kind: String,
    /// The LoD or the distance factor.
    pub level: f32,
    /// The method's (or ablation column's) name.
    pub method: String,
    /// Mean squared error on linear radiance, over pixels and RGB.
    pub mse: f64,
    /// MSE / mean(ref²) over every pixel and channel.
    pub rel_mse: f64,
    /// Mean ꟻLIP; on the mesh scenes over the pixels the cloth covers.
    pub flip: f32,
    /// Time of one frame: the median GPU frame, or the CPU render's wall time.
    pub frame_ms: f64,
    /// What rendered it: the GPU adapter, or `CPU (N threads)`.
    pub device: String,
    /// How `frame_ms` was measured.
    pub clock: String,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// `exact` or `supersampled`.
    pub reference: String,
    /// 0 for the exact reference.
    pub ref_spp: u32,
    /// Mean per-pixel standard error of the reference (over covered pixels and channels).
    pub ref_stderr: f64,
    /// The relative MSE an exact method would score against this reference
    /// from its noise alone: Σ stderr² / Σ ref². Smaller relative MSEs
    /// cannot be told apart.
    pub ref_noise_rel_mse: f64,
    /// Relative MSE against the MIP-kernel reference, where one was made.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rel_mse_mip: Option<f64>,
    /// The mean ꟻLIP an exact method would score from the reference's noise
    /// alone (`metrics::noise_flip_floor`); supersampled references only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ref_flip_floor: Option<f32>,
    /// The MIP-kernel reference scored against the pixel reference: what a
    /// filter exact over the MIP footprint would score (relative MSE, and
    /// mean ꟻLIP over the cloth). Mesh scenes only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub footprint_rel_mse: Option<f64>,
    /// The mean ꟻLIP of that comparison.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub footprint_flip: Option<f32>,
    /// Coloured plane-ortho cells: the relative MSE of the exact image with
    /// colour decorrelated from direction against the exact one
    /// (`reference::render_decorrelated`): how much of the cell the
    /// correlation holds, the floor of `separate`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour_correlation: Option<f64>,
}

impl Record {
    /// The level in words: `LoD 3` or `d ×2`.
    pub fn level_label(&self) -> String {
        level_label(&self.level_kind, self.level)
    }
}

/// A level in words: `LoD 3` (kind `lod`) or `d ×2` (a distance factor).
pub fn level_label(kind: &str, level: f32) -> String {
    if kind == "lod" {
        format!("LoD {level}")
    } else {
        format!("d ×{level}")
    }
}

/// Per (panel, method, level): the geometric mean of relative MSE over the
/// panel's configurations, the worst configuration, and the mean ꟻLIP.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SummaryRow {
    /// The panel (see the module docs).
    pub panel: String,
    /// The method.
    pub method: String,
    /// The level.
    pub level: f32,
    /// Geometric mean of the relative MSEs.
    pub geomean_rel_mse: f64,
    /// The largest relative MSE …
    pub worst_rel_mse: f64,
    /// … and its configuration.
    pub worst_config: String,
    /// Mean of the cells' mean ꟻLIP.
    pub mean_flip: f32,
    /// Largest of the cells' mean ꟻLIP.
    pub max_flip: f32,
}

/// Levels are keyed to 1/1000, which every level the sweeps take is.
fn level_key(level: f32) -> i64 {
    (level * 1000.0).round() as i64
}

/// Summarises `records` by `panel(record)`, method and level, in the order
/// they first appear. Relative MSEs of exactly 0 are floored at 1e-30 so
/// the logarithm stays finite.
pub fn summarize(records: &[Record], panel: impl Fn(&Record) -> String) -> Vec<SummaryRow> {
    let mut keys: Vec<(String, String, i64)> = Vec::new();
    let mut members: Vec<Vec<&Record>> = Vec::new();
    for r in records {
        let key = (panel(r), r.method.clone(), level_key(r.level));
        match keys.iter().position(|k| *k == key) {
            Some(i) => members[i].push(r),
            None => {
                keys.push(key);
                members.push(vec![r]);
            }
        }
    }
    keys.into_iter()
        .zip(members)
        .map(|((panel, method, lk), cell)| {
            let n = cell.len() as f64;
            let geomean = (cell.iter().map(|r| r.rel_mse.max(1e-30).ln()).sum::<f64>() / n).exp();
            let worst = cell.iter().max_by(|a, b| a.rel_mse.total_cmp(&b.rel_mse)).expect("non-empty cell");
            SummaryRow {
                panel,
                method,
                level: lk as f32 / 1000.0,
                geomean_rel_mse: geomean,
                worst_rel_mse: worst.rel_mse,
                worst_config: worst.config.clone(),
                mean_flip: cell.iter().map(|r| r.flip).sum::<f32>() / n as f32,
                max_flip: cell.iter().map(|r| r.flip).fold(0.0, f32::max),
            }
        })
        .collect()
}

/// One line per record, with a header; `rel_mse_mip` and the floors are
/// columns only when some record has them. Text fields that may hold commas
/// (the device) are quoted.
pub fn records_csv(records: &[Record]) -> String {
    let mip = records.iter().any(|r| r.rel_mse_mip.is_some());
    let mut out = String::from("id,scene,pattern,lighting,config,level_kind,level,method,mse,rel_mse,");
    if mip {
        out += "rel_mse_mip,";
    }
    out += "flip,frame_ms,device,clock,width,height,reference,ref_spp,ref_stderr,ref_noise_rel_mse";
    out += if mip { ",ref_flip_floor,footprint_rel_mse,footprint_flip\n" } else { "\n" };
    let q = |s: &str| format!("\"{}\"", s.replace('"', "\"\""));
    for r in records {
        let _ = write!(
            out,
            "{},{},{},{},{},{},{},{},{:e},{:e},",
            q(&r.id),
            r.scene,
            r.pattern,
            r.lighting,
            r.config,
            r.level_kind,
            r.level,
            q(&r.method),
            r.mse,
            r.rel_mse
        );
        if mip {
            let _ = write!(out, "{},", r.rel_mse_mip.map_or(String::new(), |v| format!("{v:e}")));
        }
        let _ = write!(
            out,
            "{},{},{},{},{},{},{},{},{:e},{:e}",
            r.flip,
            r.frame_ms,
            q(&r.device),
            r.clock,
            r.width,
            r.height,
            r.reference,
            r.ref_spp,
            r.ref_stderr,
            r.ref_noise_rel_mse
        );
        if mip {
            let _ = write!(
                out,
                ",{},{},{}",
                r.ref_flip_floor.map_or(String::new(), |v| v.to_string()),
                r.footprint_rel_mse.map_or(String::new(), |v| format!("{v:e}")),
                r.footprint_flip.map_or(String::new(), |v| v.to_string())
            );
        }
        out.push('\n');
    }
    out
}

/// What one summary table shows (see [`summary_table`]).
pub struct Table<'a> {
    /// The panel summarised.
    pub panel: &'a str,
    /// The table's title after the panel's name, e.g. ": relative MSE".
    pub title: &'a str,
    /// The method columns, in order.
    pub methods: &'a [String],
    /// The levels, in order, with their labels.
    pub levels: &'a [(f32, String)],
    /// The configurations the geometric means run over (one: no "worst").
    pub configs: &'a [String],
    /// Extra columns: their headers, and the cells of one level.
    pub extra: (&'a [&'a str], &'a dyn Fn(f32) -> Vec<String>),
}

/// One panel's summary as a Markdown table: a row per level; a column per
/// method with its geometric-mean relative MSE (and the worst configuration
/// when there are several); how many times lower vmf's is than toksvig's
/// and moments' (where both are present); vmf's mean ꟻLIP and the largest
/// over the configurations; then the extra columns.
pub fn summary_table(summary: &[SummaryRow], t: &Table) -> String {
    let find = |m: &str, l: f32| {
        summary.iter().find(|s| s.panel == t.panel && s.method == m && level_key(s.level) == level_key(l))
    };
    let has = |m: &str| t.methods.iter().any(|x| x == m);
    let baselines: Vec<&str> =
        ["toksvig", "moments", "separate"].into_iter().filter(|b| has(b) && has("vmf")).collect();
    let mut out = String::new();
    let over = if t.configs.len() > 1 {
        format!(", geometric mean over {} (worst)", t.configs.join(", "))
    } else {
        String::new()
    };
    let _ = writeln!(out, "\n### {}{}{over}\n", t.panel, t.title);
    let mut header = vec!["level".to_string()];
    header.extend(t.methods.iter().cloned());
    header.extend(baselines.iter().map(|b| format!("{b} / vmf")));
    if has("vmf") {
        header.push("vmf mean ꟻLIP (max)".into());
    }
    header.extend(t.extra.0.iter().map(|s| s.to_string()));
    let _ = writeln!(out, "| {} |\n|{}", header.join(" | "), "---|".repeat(header.len()));
    for (l, label) in t.levels {
        let mut cells = vec![label.clone()];
        for m in t.methods {
            cells.push(find(m, *l).map_or("–".into(), |s| {
                if t.configs.len() > 1 {
                    format!("{:.2e} ({}: {:.1e})", s.geomean_rel_mse, s.worst_config, s.worst_rel_mse)
                } else {
                    format!("{:.2e}", s.geomean_rel_mse)
                }
            }));
        }
        for b in &baselines {
            cells.push(match (find(b, *l), find("vmf", *l)) {
                // Below 1e-6 both sit at f32 or f16 rounding (LoD 0 is exact
                // up to it); a ratio of rounding says nothing.
                (Some(x), Some(v)) if x.geomean_rel_mse < 1e-6 && v.geomean_rel_mse < 1e-6 => "both < 1e-6".into(),
                (Some(x), Some(v)) => format!("{:.1}×", x.geomean_rel_mse / v.geomean_rel_mse.max(1e-30)),
                _ => "–".into(),
            });
        }
        if has("vmf") {
            cells.push(find("vmf", *l).map_or("–".into(), |s| format!("{:.4} ({:.4})", s.mean_flip, s.max_flip)));
        }
        cells.extend((t.extra.1)(*l));
        let _ = writeln!(out, "| {} |", cells.join(" | "));
    }
    out
}

/// The distinct values of `key` over `records`, in first-seen order.
pub fn distinct<T: PartialEq>(records: &[Record], key: impl Fn(&Record) -> T) -> Vec<T> {
    let mut out: Vec<T> = Vec::new();
    for r in records {
        let k = key(r);
        if !out.contains(&k) {
            out.push(k);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(panel: &str, config: &str, level: f32, method: &str, rel_mse: f64, flip: f32) -> Record {
        Record {
            id: format!("{panel}_{config}_{level}_{method}"),
            scene: "plane-ortho".into(),
            pattern: panel.into(),
            lighting: if config.starts_with('B') { "back" } else { "front" }.into(),
            config: config.into(),
            level_kind: "lod".into(),
            level,
            method: method.into(),
            mse: rel_mse,
            rel_mse,
            flip,
            frame_ms: 1.0,
            device: "CPU, 2 threads".into(),
            clock: "wall".into(),
            width: 8,
            height: 8,
            reference: "exact".into(),
            ref_spp: 0,
            ref_stderr: 0.0,
            ref_noise_rel_mse: 0.0,
            rel_mse_mip: None,
            ref_flip_floor: None,
            footprint_rel_mse: None,
            footprint_flip: None,
            colour_correlation: None,
        }
    }

    /// The geometric mean over configurations, the worst one, and the ꟻLIP
    /// mean and maximum, per panel, method and level.
    #[test]
    fn summary_is_the_geometric_mean_and_the_worst() {
        let rs = vec![
            record("knit", "F1", 1.0, "vmf", 1e-4, 0.01),
            record("knit", "B1", 1.0, "vmf", 1e-2, 0.03),
            record("knit", "F1", 1.0, "toksvig", 1e-1, 0.2),
            record("knit", "B1", 1.0, "toksvig", 1e-1, 0.4),
            record("plain", "F1", 1.0, "vmf", 0.0, 0.0),
        ];
        let s = summarize(&rs, |r| r.pattern.clone());
        assert_eq!(s.len(), 3);
        let v = &s[0];
        assert_eq!((v.panel.as_str(), v.method.as_str(), v.level), ("knit", "vmf", 1.0));
        assert!((v.geomean_rel_mse - 1e-3).abs() < 1e-15);
        assert_eq!((v.worst_rel_mse, v.worst_config.as_str()), (1e-2, "B1"));
        assert!((v.mean_flip - 0.02).abs() < 1e-7 && v.max_flip == 0.03);
        assert!((s[2].geomean_rel_mse / 1e-30 - 1.0).abs() < 1e-12);
        let methods = ["toksvig".to_string(), "vmf".to_string()];
        let configs = ["F1".to_string(), "B1".to_string()];
        let none: &dyn Fn(f32) -> Vec<String> = &|_| Vec::new();
        let md = summary_table(
            &s,
            &Table {
                panel: "knit",
                title: ": relative MSE",
                methods: &methods,
                levels: &[(1.0, "LoD 1".into())],
                configs: &configs,
                extra: (&[], none),
            },
        );
        assert!(
            md.contains("| LoD 1 | 1.00e-1 (B1: 1.0e-1) | 1.00e-3 (B1: 1.0e-2) | 100.0× | 0.0200 (0.0300) |"),
            "{md}"
        );
    }

    #[test]
    fn csv_has_a_header_and_one_quoted_line_per_record() {
        let mut r = record("knit", "F1", 2.0, "vmf", 1e-3, 0.01);
        r.device = "GPU \"x\", 2".into();
        let csv = records_csv(&[r.clone(), r]);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 3);
        assert!(lines[0].starts_with("id,scene,pattern,lighting,config,level_kind,level,method,mse,rel_mse,flip"));
        assert!(lines[1].contains(",\"GPU \"\"x\"\", 2\","), "{}", lines[1]);
        assert!(!lines[0].contains("rel_mse_mip"));
    }
}
