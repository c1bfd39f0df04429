//! The report of `fiberlod eval`, made from the cell records alone:
//! `results.{json,csv,md}`, figure sheets, plots and `index.html`.

use super::spec::{EvalSpec, Group};
use super::store::{Layout, RefRecord};
use crate::output::{create_dir, write_file};
use crate::plot::{esc, text_width, Canvas, Plot, Series, XTicks};
use crate::record::{self, level_label, Record as Row, SummaryRow, Table};
use crate::video_study::{self, VideoReport};
use fiberlod::image::save_rgb8_png;
use std::fmt::Write as _;
use std::path::Path;

/// Fixed colours per method, in `Method::ALL` order, shared by plots and page.
pub fn method_colour(m: &str) -> [u8; 3] {
    match m {
        "naive" => [120, 120, 120],
        "toksvig" => [230, 140, 20],
        "moments" => [40, 150, 60],
        "vmf-paper" => [40, 90, 200],
        "vmf" => [210, 30, 40],
        _ => [140, 60, 160],
    }
}

/// `scene, lighting`: the unit of summaries and plots.
fn panel(scene: &str, lighting: &str) -> String {
    format!("{scene}, {lighting}")
}

/// Per panel (scene and lighting), method and level: the geometric mean of
/// relative MSE over the panel's configurations (plane-ortho: F* or B*;
/// elsewhere one), the worst configuration and the mean ꟻLIP.
pub fn summarize(rows: &[Row]) -> Vec<SummaryRow> {
    record::summarize(rows, |r| panel(&r.scene, &r.lighting))
}

fn panels(groups: &[Group]) -> Vec<(String, String, bool)> {
    let mut out: Vec<(String, String, bool)> = Vec::new();
    for g in groups {
        let p = (g.scene.clone(), g.lighting().to_string(), g.is_ortho());
        if !out.contains(&p) {
            out.push(p);
        }
    }
    out
}

/// The distinct devices the rows were measured on, in first-seen order: a
/// run resumed elsewhere mixes them, and its frame times do not compare.
pub fn devices(rows: &[Row]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for r in rows {
        if !out.contains(&r.device) {
            out.push(r.device.clone());
        }
    }
    out
}

/// Writes every output; returns the Markdown summary for the terminal.
#[allow(clippy::too_many_arguments)]
pub fn write(
    spec: &EvalSpec,
    lay: &Layout,
    groups: &[Group],
    rows: &[Row],
    refs: &[RefRecord],
    temporal: &[(String, VideoReport)],
    device: &str,
    embed_mb: f64,
) -> Result<String, String> {
    let dir = &lay.dir;
    let command: Vec<String> = std::env::args().collect();
    let command = command.join(" ");
    let clock = rows.first().map(|r| r.clock.clone()).unwrap_or_default();
    let meta = serde_json::json!({
        "fiberlod_version": env!("CARGO_PKG_VERSION"),
        "command": command,
        "seed": spec.seed,
        "device": device,
        "devices": devices(rows),
        "clock": clock,
        "spec": spec,
    });
    let json = serde_json::json!({ "meta": meta, "rows": rows, "references": refs });
    write_file(&dir.join("results.json"), serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?)?;
    write_file(&dir.join("results.csv"), record::records_csv(rows))?;
    let summary = summarize(rows);
    let mut summary_md = summary_markdown(spec, groups, rows, &summary, "", true);
    // The same against the MIP-kernel reference, where the rows have it.
    let mip_rows: Vec<Row> = rows.iter().filter_map(|r| Some(Row { rel_mse: r.rel_mse_mip?, ..r.clone() })).collect();
    if !mip_rows.is_empty() {
        let mip_groups: Vec<Group> =
            groups.iter().filter(|g| mip_rows.iter().any(|r| r.scene == g.scene)).cloned().collect();
        // Drawn at the methods' shading points, the MIP-kernel reference
        // reads the same footprints: the error is the filter's alone. At
        // more points it also holds what the fewer points miss.
        let title = if spec.mip_ssaa == spec.ssaa {
            " against the MIP-kernel reference (the filter's error alone)".to_string()
        } else {
            format!(
                " against the MIP-kernel reference at {} shading points per pixel (the filter's error and what {} point{} per pixel miss{})",
                ssaa_text(spec.mip_ssaa),
                ssaa_text(spec.ssaa),
                if spec.ssaa > 1 { "s" } else { "" },
                if spec.ssaa > 1 { "" } else { "es" },
            )
        };
        summary_md += &summary_markdown(spec, &mip_groups, &mip_rows, &summarize(&mip_rows), &title, false);
    }
    let all = devices(rows);
    let device_text = if all.len() > 1 {
        format!("{} devices (a resumed run; frame times do not compare across them): {}", all.len(), all.join("; "))
    } else {
        device.to_string()
    };
    let temporal_md = temporal_markdown(temporal);
    let md =
        format!("{}{summary_md}{temporal_md}{}", md_header(spec, &command, &device_text, &clock), rows_markdown(rows));
    write_file(&dir.join("results.md"), &md)?;
    let sheets = write_sheets(spec, lay, groups)?;
    let plots = write_plots(spec, dir, groups, rows, &summary)?;
    let html = index_html(spec, lay, &command, device, rows, refs, &sheets, &plots, &summary_md, temporal, embed_mb)?;
    write_file(&dir.join("index.html"), html)?;
    Ok(summary_md)
}

/// `--anisotropy` in words.
fn aniso_text(n: u16) -> String {
    if n > 1 {
        format!("up to {n} lookups along each pixel's footprint")
    } else {
        "off".into()
    }
}

fn ssaa_text(s: u32) -> String {
    if s > 1 {
        format!("{s}×{s}")
    } else {
        "1".into()
    }
}

fn md_header(spec: &EvalSpec, command: &str, device: &str, clock: &str) -> String {
    format!(
        "# fiberlod eval\n\nCommand: `{command}`  \nfiberlod {}, seed {}, images {}×{}, device: {device}, frame-time \
clock: {clock} (median of {} frames after one warm-up), footprint taps per pixel on the perspective scenes: {}, anisotropic filtering there: {}, geometry samples per pixel (MSAA) on the mesh scenes: {}, shading points per pixel (SSAA) on the perspective scenes: {}, frame-aware filtering on the mesh scenes: {}, vmf's swing nodes there: {}.\n\nReferences: plane-ortho is scored against the exact \
reference (every texel of each pixel's box); the other scenes against a {}-spp supersampled GPU reference \
(stratified jitter over the pixel box, nearest level-0 texel), whose mean per-pixel standard error and noise floor \
(Σ stderr² / Σ ref², the relative MSE an exact method would score) are given per row, with its ꟻLIP floor \
(the mean ꟻLIP an exact method would score: the reference against itself plus Gaussian noise of its standard \
error; a mean ꟻLIP below it cannot be judged at this sample count) and the MIP footprint floor (a second, \
MIP-kernel reference, exact over the footprint the filters' lookups read, scored against the pixel reference: \
what a perfect filter of that footprint would score), drawn at {} shading points per pixel, each with its own frame, wi and wo. Relative MSE is \
MSE / mean(ref²). Mean ꟻLIP is LDR ꟻLIP at {} pixels per degree with one exposure per reference; on the mesh \
scenes it is averaged over the pixels the cloth covers. plane-ortho levels are exact LoDs; the other scenes' \
levels are camera-distance factors d (each doubling adds about one LoD; plane-persp scales its tiling by d, which \
on an unbounded plane is the same image).\n",
        spec.version, spec.seed, spec.size[0], spec.size[1], spec.frames, spec.taps, aniso_text(spec.anisotropy), spec.msaa, ssaa_text(spec.ssaa), if spec.frame_aware { "on" } else { "off" }, if spec.swing_nodes { "on" } else { "off" }, spec.spp, ssaa_text(spec.mip_ssaa), spec.ppd
    )
}

/// Per panel: the summary table ([`record::summary_table`]), with the
/// reference's noise floor, ꟻLIP floor and the MIP footprint's scores as
/// extra columns on the supersampled scenes of the primary table.
fn summary_markdown(
    spec: &EvalSpec,
    groups: &[Group],
    rows: &[Row],
    summary: &[SummaryRow],
    label: &str,
    // The primary table (against the pixel reference) also shows the
    // reference's floors, which belong to that reference.
    with_noise: bool,
) -> String {
    let mut out = String::new();
    for (scene, lighting, ortho) in panels(groups) {
        let p = panel(&scene, &lighting);
        let in_panel = |g: &&Group| g.scene == scene && g.lighting() == lighting;
        let mut levels: Vec<(f32, String)> = Vec::new();
        for g in groups.iter().filter(in_panel) {
            if !levels.iter().any(|(l, _)| *l == g.level) {
                levels.push((g.level, level_label(if ortho { "lod" } else { "distance" }, g.level)));
            }
        }
        let mut configs: Vec<String> = groups.iter().filter(in_panel).map(|g| g.config.clone()).collect();
        configs.sort();
        configs.dedup();
        let noise = with_noise && !ortho;
        let headers: &[&str] =
            if noise { &["ref. noise floor", "ref. ꟻLIP floor", "MIP footprint: rel. MSE, ꟻLIP"] } else { &[] };
        let extra = |l: f32| -> Vec<String> {
            if !noise {
                return Vec::new();
            }
            let g = groups.iter().find(|g| g.scene == scene && g.lighting() == lighting && g.level == l);
            let r = g.and_then(|g| group_row(rows, g));
            let n = g.and_then(|g| noise_floor(rows, g)).map_or("–".to_string(), |v| format!("{v:.1e}"));
            let f = r.and_then(|r| r.ref_flip_floor).map_or("–".to_string(), |v| format!("{v:.4}"));
            let fp = match r.and_then(|r| r.footprint_rel_mse.zip(r.footprint_flip)) {
                Some((m, f)) => format!("{m:.2e}, {f:.4}"),
                None => "–".to_string(),
            };
            vec![n, f, fp]
        };
        out += &record::summary_table(
            summary,
            &Table {
                panel: &p,
                title: &format!(": relative MSE{label}"),
                methods: &spec.methods,
                levels: &levels,
                configs: &configs,
                extra: (headers, &extra),
            },
        );
    }
    out
}

/// One row of the group, for what every row of it shares (the reference's
/// noise and the footprint floors).
fn group_row<'a>(rows: &'a [Row], g: &Group) -> Option<&'a Row> {
    rows.iter().find(|r| r.scene == g.scene && r.config == g.config && r.level == g.level)
}

/// The group's reference noise floor (`Row::ref_noise_rel_mse`), if it has one.
fn noise_floor(rows: &[Row], g: &Group) -> Option<f64> {
    group_row(rows, g).map(|r| r.ref_noise_rel_mse).filter(|v| *v > 0.0)
}

fn rows_markdown(rows: &[Row]) -> String {
    let mip = rows.iter().any(|r| r.rel_mse_mip.is_some());
    let mut out = String::from("\n## Every cell\n\n| scene | lighting | config | level | method | MSE | rel. MSE |");
    if mip {
        out += " rel. MSE (MIP ref.) |";
    }
    out += " mean ꟻLIP | frame ms | device | clock | ref. spp | ref. stderr | ref. noise rel. MSE |";
    if mip {
        out += " ref. ꟻLIP floor | MIP footprint rel. MSE | MIP footprint ꟻLIP |";
    }
    out += "\n|";
    out += &"---|".repeat(if mip { 18 } else { 14 });
    out += "\n";
    for r in rows {
        let _ = write!(
            out,
            "| {} | {} | {} | {} | {} | {:.3e} | {:.3e} |",
            r.scene,
            r.lighting,
            r.config,
            level_label(&r.level_kind, r.level),
            r.method,
            r.mse,
            r.rel_mse
        );
        if mip {
            let _ = write!(out, " {} |", r.rel_mse_mip.map_or("–".into(), |v| format!("{v:.3e}")));
        }
        // The exact reference has no samples, no standard error, no noise.
        let (spp, se, noise) = if r.reference == "exact" {
            ("exact".to_string(), "exact".to_string(), "exact".to_string())
        } else {
            (r.ref_spp.to_string(), format!("{:.2e}", r.ref_stderr), format!("{:.2e}", r.ref_noise_rel_mse))
        };
        let _ =
            write!(out, " {:.4} | {:.3} | {} | {} | {spp} | {se} | {noise} |", r.flip, r.frame_ms, r.device, r.clock);
        if mip {
            let _ = write!(
                out,
                " {} | {} | {} |",
                r.ref_flip_floor.map_or("–".into(), |v| format!("{v:.4}")),
                r.footprint_rel_mse.map_or("–".into(), |v| format!("{v:.3e}")),
                r.footprint_flip.map_or("–".into(), |v| format!("{v:.4}"))
            );
        }
        out.push('\n');
    }
    out
}

fn load_rgb8(path: &Path) -> Result<(u32, u32, Vec<u8>), String> {
    let bytes = fiberlod::fs::read_regular(path, fiberlod::fs::MAX_INPUT).map_err(|e| e.to_string())?;
    let img = image::load_from_memory(&bytes).map_err(|e| format!("{}: {e}", path.display()))?.into_rgb8();
    Ok((img.width(), img.height(), img.into_raw()))
}

/// The zoomed inset: the centre square of side `min(w, h) / 8`, magnified
/// 3× into the bottom-right corner (clear of the square itself) with a white frame, and its source
/// outlined in yellow.
fn with_inset(w: u32, h: u32, rgb: &[u8]) -> Vec<u8> {
    let c = (w.min(h) / 8).max(2);
    let mag = 3;
    let (cx, cy) = ((w - c) / 2, (h - c) / 2);
    let mut canvas = Canvas { w, h, px: rgb.to_vec() };
    let (iw, ih) = ((c * mag).min(w - 2), (c * mag).min(h - 2));
    let (x0, y0) = (w - iw - 1, h - ih - 1);
    for y in 0..ih {
        for x in 0..iw {
            let (sx, sy) = (cx + x / mag, cy + y / mag);
            let i = ((sy * w + sx) * 3) as usize;
            canvas.set((x0 + x) as i32, (y0 + y) as i32, [rgb[i], rgb[i + 1], rgb[i + 2]]);
        }
    }
    canvas.rect_outline(x0 as i32 - 1, y0 as i32 - 1, (x0 + iw) as i32, (y0 + ih) as i32, [255; 3]);
    canvas.rect_outline(cx as i32 - 1, cy as i32 - 1, (cx + c) as i32, (cy + c) as i32, [255, 220, 0]);
    canvas.px
}

/// `sheets/sheet_<scene>_<config>.png`: one row per level; columns: the
/// reference, every method, then every method's ꟻLIP map; each image
/// with a zoomed inset of its centre. Returns `(title, relative path)`.
fn write_sheets(spec: &EvalSpec, lay: &Layout, groups: &[Group]) -> Result<Vec<(String, String)>, String> {
    let dir = lay.dir.join("sheets");
    create_dir(&dir)?;
    let mut keys: Vec<(String, String)> = Vec::new();
    for g in groups {
        let k = (g.scene.clone(), g.config.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let (w, h) = (spec.size[0], spec.size[1]);
    let pad = 2u32;
    let head = 16u32;
    let left = 64u32;
    let mut cols: Vec<String> = vec!["reference".into()];
    cols.extend(spec.methods.iter().cloned());
    cols.extend(spec.methods.iter().map(|m| format!("flip {m}")));
    let mut out = Vec::new();
    for (scene, config) in keys {
        let rows: Vec<&Group> = groups.iter().filter(|g| g.scene == scene && g.config == config).collect();
        let sw = left + cols.len() as u32 * (w + pad) + pad;
        let sh = head + rows.len() as u32 * (h + pad) + pad;
        let mut c = Canvas::new(sw, sh, [255; 3]);
        for (j, name) in cols.iter().enumerate() {
            let scale = if text_width(name, 2) + 8 <= w { 2 } else { 1 };
            let x = (left + pad + j as u32 * (w + pad) + w / 2) as i32;
            c.text_centred(x, 3, name, scale, [0; 3]);
        }
        for (i, g) in rows.iter().enumerate() {
            let y0 = head + pad + i as u32 * (h + pad);
            let label = if g.is_ortho() { format!("LOD {}", g.level) } else { format!("D {}", g.level) };
            let scale = if text_width(&label, 2) <= left - 4 { 2 } else { 1 };
            c.text(2, (y0 + h / 2) as i32 - 5, &label, scale, [0; 3]);
            let gid = g.id();
            let mut paths = vec![lay.image(&format!("{gid}_reference"), "png")];
            paths.extend(spec.methods.iter().map(|m| lay.image(&g.cell_id(m), "png")));
            paths.extend(spec.methods.iter().map(|m| lay.image(&format!("{}_flip", g.cell_id(m)), "png")));
            for (j, p) in paths.iter().enumerate() {
                let (iw, ih, rgb) = load_rgb8(p)?;
                let x0 = left + pad + j as u32 * (w + pad);
                c.blit(x0 as i32, y0 as i32, iw, ih, &with_inset(iw, ih, &rgb));
            }
        }
        let name = format!("sheet_{scene}_{config}.png");
        save_rgb8_png(&dir.join(&name), c.w, c.h, &c.px).map_err(|e| e.to_string())?;
        out.push((format!("{scene}, {config}"), format!("sheets/{name}")));
    }
    Ok(out)
}

/// `plots/relmse_<scene>_<lighting>.{svg,png}`: relative MSE against level
/// per method, log y. Returns `(title, svg text, png path)`.
fn write_plots(
    spec: &EvalSpec,
    dir: &Path,
    groups: &[Group],
    rows: &[Row],
    summary: &[SummaryRow],
) -> Result<Vec<(String, String, String)>, String> {
    let pdir = dir.join("plots");
    create_dir(&pdir)?;
    let mut out = Vec::new();
    for (scene, lighting, ortho) in panels(groups) {
        let p = panel(&scene, &lighting);
        let mine: Vec<&Group> = groups.iter().filter(|g| g.scene == scene && g.lighting() == lighting).collect();
        let mut configs: Vec<&str> = mine.iter().map(|g| g.config.as_str()).collect();
        configs.sort();
        configs.dedup();
        let mut series: Vec<Series> = spec
            .methods
            .iter()
            .map(|m| {
                let mut points: Vec<(f64, f64)> = Vec::new();
                for g in &mine {
                    if points.iter().any(|q| q.0 == g.x()) {
                        continue;
                    }
                    if let Some(s) = summary.iter().find(|s| s.panel == p && &s.method == m && s.level == g.level) {
                        points.push((g.x(), s.geomean_rel_mse));
                    }
                }
                Series { name: m.clone(), colour: method_colour(m), points, dashed: false }
            })
            .collect();
        if !ortho {
            let points = mine.iter().filter_map(|g| Some((g.x(), noise_floor(rows, g)?))).collect();
            series.push(Series { name: "ref. noise".into(), colour: [90, 90, 90], points, dashed: true });
            let points = mine.iter().filter_map(|g| Some((g.x(), group_row(rows, g)?.footprint_rel_mse?))).collect();
            series.push(Series { name: "MIP footprint".into(), colour: [170, 120, 40], points, dashed: true });
        }
        let title = if configs.len() > 1 {
            format!("{p}: relative MSE (geometric mean over {})", configs.join(", "))
        } else {
            format!("{p}: relative MSE")
        };
        let plot = Plot {
            title,
            x_label: if ortho {
                "LoD (a pixel covers 2 to the L texels across)".into()
            } else {
                "camera distance, as a multiple of the scene's".into()
            },
            x_ticks: if ortho { XTicks::Value } else { XTicks::Factor },
            y_label: "relative MSE".into(),
            series,
        };
        let stem = format!("relmse_{scene}_{lighting}");
        let svg = plot.svg();
        write_file(&pdir.join(format!("{stem}.svg")), &svg)?;
        let (w, h, px) = plot.png();
        save_rgb8_png(&pdir.join(format!("{stem}.png")), w, h, &px).map_err(|e| e.to_string())?;
        out.push((p, svg, format!("plots/{stem}.png")));
    }
    Ok(out)
}

/// Standard base64 (RFC 4648, padded).
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for i in 0..4 {
            if i <= c.len() {
                s.push(A[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// `--embed-mb`'s default. Images are embedded as data URIs while their
/// files total at most this many megabytes, so a quick run's page is one
/// portable file; a full run's images, many times larger, are linked as
/// relative files instead.
pub const EMBED_MB: f64 = 24.0;

/// A `src` for `rel` (relative to the run's folder): a data URI, or the path.
fn src(dir: &Path, rel: &str, embed: bool) -> Result<String, String> {
    if embed {
        let p = dir.join(rel);
        let bytes = fiberlod::fs::read_regular(&p, fiberlod::fs::MAX_INPUT).map_err(|e| e.to_string())?;
        Ok(format!("data:image/png;base64,{}", base64(&bytes)))
    } else {
        Ok(rel.to_string())
    }
}

/// A JSON value safe inside a `<script>` element.
fn script_json(v: &serde_json::Value) -> String {
    v.to_string().replace("</", "<\\/")
}

#[allow(clippy::too_many_arguments)]
fn index_html(
    spec: &EvalSpec,
    lay: &Layout,
    command: &str,
    device: &str,
    rows: &[Row],
    refs: &[RefRecord],
    sheets: &[(String, String)],
    plots: &[(String, String, String)],
    summary_md: &str,
    temporal: &[(String, VideoReport)],
    embed_mb: f64,
) -> Result<String, String> {
    let dir = &lay.dir;
    let mut image_paths: Vec<String> = refs.iter().map(|r| format!("images/{}.png", r.id)).collect();
    for r in rows {
        image_paths.push(format!("images/{}.png", r.id));
        image_paths.push(format!("images/{}_flip.png", r.id));
    }
    let sheet_paths: Vec<&str> = sheets.iter().map(|s| s.1.as_str()).collect();
    let total: u64 = image_paths
        .iter()
        .map(String::as_str)
        .chain(sheet_paths.iter().copied())
        .map(|p| std::fs::metadata(dir.join(p)).map(|m| m.len()).unwrap_or(0))
        .sum();
    let embed = total as f64 <= embed_mb * 1e6;
    let mut ref_uris = serde_json::Map::new();
    for r in refs {
        let gid = r.id.trim_end_matches("_reference").to_string();
        ref_uris.insert(gid, src(dir, &format!("images/{}.png", r.id), embed)?.into());
    }
    let mut cells = Vec::new();
    for r in rows {
        let gid = r.id.trim_end_matches(&format!("_{}", r.method)).to_string();
        let mut v = serde_json::to_value(r).map_err(|e| e.to_string())?;
        let o = v.as_object_mut().expect("a row is an object");
        o.insert("group".into(), gid.into());
        o.insert("img".into(), src(dir, &format!("images/{}.png", r.id), embed)?.into());
        o.insert("flipimg".into(), src(dir, &format!("images/{}_flip.png", r.id), embed)?.into());
        cells.push(v);
    }
    let spec_json = serde_json::to_string_pretty(spec).map_err(|e| e.to_string())?;
    let mut h = String::new();
    h += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>fiberlod eval</title>\n";
    h += "<script>window.__flErrors=[];window.__flReady=false;\
window.addEventListener('error',function(e){var t=e.target;\
window.__flErrors.push(t&&t.tagName?('failed to load '+t.tagName.toLowerCase()):String(e.message));},true);\
(function(){var o=console.error;console.error=function(){window.__flErrors.push(Array.prototype.slice.call(arguments).join(' '));\
o.apply(console,arguments);};})();\
window.addEventListener('load',function(){if(!window.__flReady)window.__flErrors.push('the page script did not finish');\
var s=document.getElementById('fl-status'),n=window.__flErrors.length;s.setAttribute('data-status',n?'errors':'ok');\
s.textContent=n?('page errors: '+window.__flErrors.join('; ')):'page loaded without errors';});</script>\n";
    h += STYLE;
    h += "</head><body>\n<div id=\"fl-status\" data-status=\"pending\">loading…</div>\n";
    let _ = writeln!(h, "<h1>fiberlod eval</h1>\n<p class=\"meta\">Command: <code>{}</code><br>", esc(command));
    let _ = writeln!(
        h,
        "fiberlod {}, seed {}, {} cells, images {}×{}, reference {} spp (mesh scenes; plane-ortho exact), device: {}<br>\
Images are {} (all images together {:.1} MB).</p>",
        esc(&spec.version),
        spec.seed,
        rows.len(),
        spec.size[0],
        spec.size[1],
        spec.spp,
        esc(device),
        if embed {
            "embedded as data URIs, so this page is self-contained"
        } else {
            "linked from images/ and sheets/ beside this page (more than --embed-mb to embed)"
        },
        total as f64 / 1e6
    );
    let _ = writeln!(h, "<details><summary>Parameters (params.json)</summary><pre>{}</pre></details>", esc(&spec_json));
    h += "<nav><a href=\"#viewer\">Compare images</a> · <a href=\"#plots\">Plots</a> · <a href=\"#sheets\">Figure sheets</a> · <a href=\"#summary\">Summary</a> · <a href=\"#temporal\">Temporal stability</a> · <a href=\"#table\">All cells</a></nav>\n";
    h += VIEWER;
    h += "<h2 id=\"plots\">Relative MSE against level</h2>\n<div class=\"plots\">\n";
    for (title, svg, png) in plots {
        let _ = writeln!(
            h,
            "<figure>{svg}<figcaption>{} (<a href=\"{}\">PNG</a>)</figcaption></figure>",
            esc(title),
            esc(png)
        );
    }
    h += "</div>\n<h2 id=\"sheets\">Figure sheets</h2>\n<p>Rows: level. Columns: reference, each method, then each method's ꟻLIP map (black: no error). Insets: the centre, magnified 3×.</p>\n";
    for (title, path) in sheets {
        let _ = writeln!(
            h,
            "<figure class=\"sheet\"><img alt=\"{0}\" src=\"{1}\"><figcaption>{0}</figcaption></figure>",
            esc(title),
            src(dir, path, embed)?
        );
    }
    let _ = writeln!(h, "<h2 id=\"summary\">Summary</h2>\n{}", markdown_html(summary_md));
    h += &temporal_html(dir, temporal, embed)?;
    h += "<h2 id=\"table\">All cells</h2>\n<p>Click a header to sort, a row to open it in the comparison above. <input id=\"filter\" placeholder=\"filter, e.g. dress back\"></p>\n<table id=\"cells\"><thead></thead><tbody></tbody></table>\n";
    let _ = writeln!(
        h,
        "<script>const REFS={};\nconst CELLS={};\n</script>",
        script_json(&serde_json::Value::Object(ref_uris)),
        script_json(&serde_json::Value::Array(cells))
    );
    h += SCRIPT;
    h += "</body></html>\n";
    Ok(h)
}

/// The temporal section of `results.md`: per run, its table.
fn temporal_markdown(temporal: &[(String, VideoReport)]) -> String {
    if temporal.is_empty() {
        return String::new();
    }
    let mut s = String::from(
        "\n## Temporal stability\n\n`fiberlod video` per scene, light and camera path (docs/EVALUATION.md, \
         \"Temporal stability\"); videos and frames in temporal/<id>/.\n\n",
    );
    for (id, r) in temporal {
        let _ = writeln!(s, "### {id}\n");
        let md = video_study::markdown(r);
        // The run's table and notes, without its own title and command.
        let body: Vec<&str> = md.lines().skip_while(|l| !l.starts_with('|')).collect();
        let _ = writeln!(
            s,
            "{} frames at {}×{}, reference {} spp, the methods at {}× MSAA.\n\n{}\n",
            r.frames,
            r.size[0],
            r.size[1],
            r.reference_spp,
            r.msaa,
            body.join("\n")
        );
    }
    s
}

/// The temporal section of `index.html`: per run, the side-by-side video
/// (HTML5, muted, looping), its table and its flicker plot.
fn temporal_html(dir: &Path, temporal: &[(String, VideoReport)], embed: bool) -> Result<String, String> {
    let mut h = String::from("<h2 id=\"temporal\">Temporal stability</h2>\n");
    if temporal.is_empty() {
        h += "<p>Not run (<code>--temporal-frames 0</code>).</p>\n";
        return Ok(h);
    }
    h += "<p>Each camera path rendered for every method, a per-frame reference and stochastic supersampling; \
flicker is the relative MSE of the frame-to-frame change against the reference's (docs/EVALUATION.md). \
Videos play from <code>temporal/</code> beside this page.</p>\n";
    for (id, r) in temporal {
        let video = format!("temporal/{id}/{}", r.side_by_side);
        let mime = if video.ends_with(".mp4") { "video/mp4" } else { "image/apng" };
        let _ = writeln!(h, "<h3 id=\"temporal-{0}\">{0}</h3>", esc(id));
        if mime == "video/mp4" {
            let _ = writeln!(
                h,
                "<video class=\"temporal\" data-run=\"{}\" controls autoplay muted loop playsinline><source src=\"{}\" \
type=\"{mime}\"></video>",
                esc(id),
                esc(&video)
            );
        } else {
            let _ = writeln!(h, "<img class=\"temporal\" alt=\"{0}\" src=\"{1}\">", esc(id), esc(&video));
        }
        // Each of the run's tables (the sequences, then the equal-cost
        // comparison) as its own HTML table.
        let md = video_study::markdown(r);
        let mut tables: Vec<Vec<&str>> = Vec::new();
        let mut in_table = false;
        for l in md.lines() {
            let row = l.starts_with('|');
            if row && !in_table {
                tables.push(Vec::new());
            }
            if row {
                tables.last_mut().expect("pushed above").push(l);
            }
            in_table = row;
        }
        for t in &tables {
            h += &markdown_html(&t.join("\n"));
        }
        let _ = writeln!(
            h,
            "<figure><img alt=\"flicker of {0}\" src=\"{1}\"><figcaption>flicker per frame step, {0}</figcaption></figure>",
            esc(id),
            src(dir, &format!("temporal/{id}/flicker.png"), embed)?
        );
    }
    // Each video marks itself once it has decoded a frame and once it
    // plays (the browser test reads both; browsers pause muted autoplay
    // videos that are out of view, so only those in view play).
    h += "<script>document.querySelectorAll('video.temporal').forEach(function(v){\
v.addEventListener('loadeddata',function(){v.setAttribute('data-decoded','1');});\
if(v.readyState>=2)v.setAttribute('data-decoded','1');\
v.addEventListener('timeupdate',function(){if(v.currentTime>0)v.setAttribute('data-playing','1');});});</script>\n";
    Ok(h)
}

/// The summary's Markdown as HTML: `###` headings, pipe tables, and
/// paragraphs of the rest (all the summary writer emits).
fn markdown_html(md: &str) -> String {
    let mut out = String::new();
    let mut lines = md.lines().peekable();
    while let Some(line) = lines.next() {
        let l = line.trim();
        if let Some(title) = l.strip_prefix("### ") {
            let _ = writeln!(out, "<h3>{}</h3>", esc(title));
        } else if l.starts_with('|') {
            let cells =
                |row: &str| -> Vec<String> { row.trim().trim_matches('|').split('|').map(|c| esc(c.trim())).collect() };
            let head = cells(l);
            // The separator row.
            if lines.peek().is_some_and(|n| n.trim().starts_with("|---")) {
                lines.next();
            }
            let _ = write!(out, "<table class=\"summary\"><thead><tr>");
            for c in &head {
                let _ = write!(out, "<th>{c}</th>");
            }
            let _ = write!(out, "</tr></thead><tbody>");
            while let Some(row) = lines.peek().filter(|r| r.trim().starts_with('|')) {
                let _ = write!(out, "<tr>");
                for c in cells(row) {
                    let _ = write!(out, "<td>{c}</td>");
                }
                let _ = write!(out, "</tr>");
                lines.next();
            }
            let _ = writeln!(out, "</tbody></table>");
        } else if !l.is_empty() {
            let _ = writeln!(out, "<p>{}</p>", esc(l));
        }
    }
    out
}

const STYLE: &str = r#"<style>
body{font-family:system-ui,sans-serif;margin:1.5em;color:#222;max-width:1400px}
code,pre{font-family:ui-monospace,monospace;font-size:12px}
pre{background:#f6f6f6;padding:.6em;overflow:auto}
.meta{font-size:13px}
#fl-status{font-size:11px;color:#888}
table{border-collapse:collapse;font-size:12px}
th,td{border:1px solid #ddd;padding:2px 6px;text-align:right}
th{background:#eee;cursor:pointer;position:sticky;top:0}
td:nth-child(-n+5){text-align:left}
table.summary{margin-bottom:1em}
table.summary td:first-child{text-align:left}
tbody tr:hover{background:#fff6d8;cursor:pointer}
.plots{display:flex;flex-wrap:wrap;gap:8px}
.plots svg{width:560px;height:auto}
figure{margin:4px}
.sheet img{max-width:100%;image-rendering:pixelated}
#stage{position:relative;display:inline-block;user-select:none}
#stage img{display:block;image-rendering:pixelated}
#v-img{position:absolute;left:0;top:0}
#v-line{position:absolute;top:0;bottom:0;width:2px;background:#ff0}
.tag{position:absolute;top:4px;background:rgba(0,0,0,.6);color:#fff;font-size:12px;padding:1px 4px}
#viewer .row{display:flex;gap:12px;align-items:flex-start;flex-wrap:wrap}
</style>
"#;

const VIEWER: &str = r#"<h2 id="viewer">Compare a method with its reference</h2>
<p>Scene <select id="v-scene"></select> configuration <select id="v-config"></select>
level <select id="v-level"></select> method <select id="v-method"></select>
· <label><input type="radio" name="mode" value="slide" checked> slide</label>
<label><input type="radio" name="mode" value="flip"> flip (click the image or press F)</label>
· zoom <select id="v-zoom"><option>1</option><option selected>2</option><option>3</option><option>4</option></select></p>
<div class="row"><div><div id="stage"><img id="v-ref" alt="reference"><img id="v-img" alt="method"><div id="v-line"></div>
<span class="tag" id="tag-l" style="left:4px">method</span><span class="tag" id="tag-r" style="right:4px">reference</span></div>
<br><input type="range" id="v-slider" min="0" max="100" value="50"></div>
<div><img id="v-flip" alt="FLIP error map" style="image-rendering:pixelated"><div>ꟻLIP error map</div><pre id="v-info"></pre></div></div>
"#;

const SCRIPT: &str = r#"<script>
(function(){
const $=id=>document.getElementById(id);
const uniq=a=>a.filter((v,i)=>a.indexOf(v)===i);
const COLS=[['scene','scene'],['lighting','lighting'],['config','config'],['level','level'],['method','method'],
['mse','MSE'],['rel_mse','rel. MSE'],['rel_mse_mip','rel. MSE (MIP ref.)'],['flip','mean ꟻLIP'],['frame_ms','frame ms'],
['clock','clock'],['device','device'],['ref_spp','ref. spp'],['ref_stderr','ref. stderr'],['ref_noise_rel_mse','ref. noise rel. MSE'],
['ref_flip_floor','ref. ꟻLIP floor'],['footprint_rel_mse','MIP footprint rel. MSE'],['footprint_flip','MIP footprint ꟻLIP']]
.filter(c=>CELLS.some(r=>r[c[0]]!==undefined&&r[c[0]]!==null))
.filter(c=>c[0]!=='device'||uniq(CELLS.map(r=>r.device)).length>1);
const EXACT=['ref_spp','ref_stderr','ref_noise_rel_mse'];
const cellText=(k,r)=>(r.reference==='exact'&&EXACT.includes(k))?'exact':fmt(k,r[k]);
const fmt=(k,v)=>{if(v===undefined||v===null)return'–';if(typeof v!=='number')return String(v);
if(k==='level'||k==='ref_spp')return String(v);if(k==='flip'||k==='ref_flip_floor'||k==='footprint_flip')return v.toFixed(4);if(k==='frame_ms')return v.toFixed(3);return v.toExponential(2);};
let sortKey=null,sortDir=1;
function table(){
  const head=$('cells').tHead,body=$('cells').tBodies[0];
  head.innerHTML='<tr>'+COLS.map(c=>'<th data-k="'+c[0]+'">'+c[1]+(sortKey===c[0]?(sortDir>0?' ▲':' ▼'):'')+'</th>').join('')+'</tr>';
  const q=$('filter').value.toLowerCase().split(/\s+/).filter(Boolean);
  let rows=CELLS.filter(r=>{const s=(r.scene+' '+r.lighting+' '+r.config+' '+r.method).toLowerCase();return q.every(w=>s.includes(w));});
  if(sortKey){rows=rows.slice().sort((a,b)=>{const x=a[sortKey],y=b[sortKey];return (x<y?-1:x>y?1:0)*sortDir;});}
  body.innerHTML=rows.map(r=>'<tr data-id="'+r.id+'">'+COLS.map(c=>'<td>'+cellText(c[0],r)+'</td>').join('')+'</tr>').join('');
}
$('cells').addEventListener('click',e=>{
  const th=e.target.closest('th');if(th){const k=th.dataset.k;sortDir=(sortKey===k)?-sortDir:1;sortKey=k;table();return;}
  const tr=e.target.closest('tr[data-id]');if(tr){show(CELLS.find(r=>r.id===tr.dataset.id));$('viewer').scrollIntoView();}
});
$('filter').addEventListener('input',table);
function fill(sel,vals,keep){const old=sel.value;sel.innerHTML=vals.map(v=>'<option>'+v+'</option>').join('');
  if(keep&&vals.map(String).includes(old))sel.value=old;}
function refresh(){
  const s=$('v-scene').value;fill($('v-config'),uniq(CELLS.filter(r=>r.scene===s).map(r=>r.config)),true);
  const c=$('v-config').value;fill($('v-level'),uniq(CELLS.filter(r=>r.scene===s&&r.config===c).map(r=>r.level)),true);
  fill($('v-method'),uniq(CELLS.filter(r=>r.scene===s&&r.config===c).map(r=>r.method)),true);
  const l=$('v-level').value,m=$('v-method').value;
  const found=CELLS.find(r=>r.scene===s&&r.config===c&&String(r.level)===l&&r.method===m);if(found)draw(found);
}
let flipped=false;
function draw(cell){
  const z=+$('v-zoom').value;
  $('v-ref').src=REFS[cell.group];$('v-img').src=cell.img;$('v-flip').src=cell.flipimg;
  for(const im of [$('v-ref'),$('v-img'),$('v-flip')]){im.width=cell.width*z;im.height=cell.height*z;}
  $('v-slider').style.width=(cell.width*z)+'px';
  $('tag-l').textContent=cell.method;
  $('v-info').textContent=['scene '+cell.scene+' · '+cell.config+' · '+cell.level_kind+' '+cell.level,'method '+cell.method,
   'rel. MSE '+fmt('rel_mse',cell.rel_mse),'MSE '+fmt('mse',cell.mse),'mean ꟻLIP '+fmt('flip',cell.flip),
   'frame '+fmt('frame_ms',cell.frame_ms)+' ms ('+cell.clock+')','reference '+cell.reference+(cell.ref_spp?' '+cell.ref_spp+' spp, stderr '+fmt('x',cell.ref_stderr):'')].join('\n');
  mode();
}
function show(cell){if(!cell)return;$('v-scene').value=cell.scene;refresh();$('v-config').value=cell.config;refresh();
  $('v-level').value=String(cell.level);$('v-method').value=cell.method;refresh();}
function mode(){
  const slide=document.querySelector('input[name=mode]:checked').value==='slide';
  const v=+$('v-slider').value,img=$('v-img');
  $('v-slider').style.display=slide?'':'none';$('v-line').style.display=slide?'':'none';
  if(slide){img.style.visibility='visible';img.style.clipPath='inset(0 '+(100-v)+'% 0 0)';$('v-line').style.left=v+'%';
    $('tag-l').style.display='';$('tag-r').style.display='';}
  else{img.style.clipPath='none';img.style.visibility=flipped?'hidden':'visible';
    $('tag-l').style.display=flipped?'none':'';$('tag-r').style.display=flipped?'':'none';}
}
fill($('v-scene'),uniq(CELLS.map(r=>r.scene)),false);
for(const id of ['v-scene','v-config','v-level','v-method','v-zoom'])$(id).addEventListener('change',refresh);
$('v-slider').addEventListener('input',mode);
for(const r of document.querySelectorAll('input[name=mode]'))r.addEventListener('change',mode);
$('stage').addEventListener('click',()=>{flipped=!flipped;mode();});
document.addEventListener('keydown',e=>{if(e.key==='f'||e.key==='F'){flipped=!flipped;mode();}});
table();
show(CELLS.find(r=>r.method==='vmf'&&r.lighting==='back'&&r.level>1)||CELLS[0]);
window.__flReady=true;
})();
</script>
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn script_json_cannot_close_the_script() {
        let v = serde_json::json!({"a": "</script><b>"});
        assert!(!script_json(&v).contains("</script"));
    }

    /// The inset keeps the image size, copies the centre magnified into the
    /// corner, and outlines its source.
    #[test]
    fn inset_magnifies_the_centre() {
        let (w, h) = (64u32, 64u32);
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        // One red pixel at the centre crop's top-left (crop side 8 at (28, 28)).
        let i = ((28 * w + 28) * 3) as usize;
        rgb[i] = 255;
        let out = with_inset(w, h, &rgb);
        assert_eq!(out.len(), rgb.len());
        // The inset is 24×24 at (39, 39); its top-left 3×3 block is red.
        let at = |x: u32, y: u32| &out[((y * w + x) * 3) as usize..((y * w + x) * 3 + 3) as usize];
        assert_eq!(at(39, 39), &[255, 0, 0]);
        assert_eq!(at(41, 41), &[255, 0, 0]);
        assert_eq!(at(42, 42), &[0, 0, 0]);
        assert_eq!(at(27, 30), &[255, 220, 0]);
        assert_eq!(at(28, 28), &[255, 0, 0]);
    }
}
