//! Writing results: stdout lines ([`outln!`]), result files written whole
//! ([`write_file`]), progress bars, and a sweep's JSON, CSV, Markdown and
//! contact sheets.

use crate::record::{self, Record};
use crate::sweep::{self, CellImages, CompareSpec};
use fiberlod::image::{save_rgb8_png, tile_rgb8};
use indicatif::{ProgressBar, ProgressStyle};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Writes a result file whole or not at all ([`fiberlod::fs::write_atomic`]).
pub fn write_file(path: &Path, contents: impl AsRef<[u8]>) -> Result<(), String> {
    fiberlod::fs::write_atomic(path, contents.as_ref()).map_err(|e| e.to_string())
}

/// Refuses a `--json` file whose folder does not exist, before any work.
pub fn check_json_folder(json: Option<&Path>) -> Result<(), String> {
    match json.and_then(|p| p.parent()).filter(|d| !d.as_os_str().is_empty()) {
        Some(dir) if !dir.is_dir() => Err(format!("--json: the folder {} does not exist", dir.display())),
        _ => Ok(()),
    }
}

/// Writes `value` as pretty JSON with a closing newline, whole or not at all.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), String> {
    let text = serde_json::to_string_pretty(value).map_err(|e| e.to_string())? + "\n";
    write_file(path, text)
}

/// One line of the program's output on stdout, as `crate::outln!` prints it,
/// but the way Unix tools treat stdout, and without losing results: when
/// standard output fails (a closed pipe, `fiberlod eval … | head -1`, or a
/// full disk, `> /dev/full`), printing stops and the command goes on to
/// write its result files; at the end [`stdout_failure`] tells the caller
/// (a closed pipe ends with status 0, any other failure with a one-line
/// error and status 1). A command whose only output is what it prints
/// ([`printing_only`]) ends at once instead: nothing is left to save.
#[macro_export]
macro_rules! outln {
    () => {
        $crate::output::write_stdout(format_args!(""))
    };
    ($($arg:tt)*) => {
        $crate::output::write_stdout(format_args!($($arg)*))
    };
}

/// The first failure of standard output, once there was one.
static STDOUT_FAILED: std::sync::OnceLock<std::io::Error> = std::sync::OnceLock::new();

/// Whether the running command writes nothing but standard output.
static PRINTING_ONLY: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Declares that the running command writes nothing but standard output
/// (`inspect`, `diff` without `--map`, …): when stdout fails it ends at
/// once, quietly for a closed pipe and with a one-line error otherwise.
pub fn printing_only(yes: bool) {
    PRINTING_ONLY.store(yes, std::sync::atomic::Ordering::Relaxed);
}

/// How standard output failed, if it did: a command that writes files
/// finishes them first, then its caller reports this.
pub fn stdout_failure() -> Option<&'static std::io::Error> {
    STDOUT_FAILED.get()
}

/// Ends the process for a failed standard output: status 0 for a closed
/// pipe, status 1 with one error line otherwise.
pub fn exit_for_stdout(e: &std::io::Error) -> ! {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        std::process::exit(0);
    }
    eprintln!("error: cannot write to standard output: {e}");
    std::process::exit(1);
}

/// What [`outln!`] does with one formatted line.
pub fn write_stdout(args: std::fmt::Arguments) {
    use std::io::Write;
    if STDOUT_FAILED.get().is_some() {
        return;
    }
    let mut out = std::io::stdout().lock();
    let result = out.write_fmt(args).and_then(|()| out.write_all(b"\n")).and_then(|()| out.flush());
    if let Err(e) = result {
        if PRINTING_ONLY.load(std::sync::atomic::Ordering::Relaxed) {
            exit_for_stdout(&e);
        }
        let _ = STDOUT_FAILED.set(e);
    }
}

/// [`outln!`] of a block of text that ends in its own newline.
pub fn write_stdout_block(text: &str) {
    write_stdout(format_args!("{}", text.strip_suffix('\n').unwrap_or(text)));
}

pub fn create_dir(path: &Path) -> Result<(), String> {
    std::fs::create_dir_all(path).map_err(|e| format!("{}: cannot create folder: {e}", path.display()))
}

pub fn progress(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{msg:>10} [{elapsed_precise}] {wide_bar} {pos}/{len} (eta {eta})")
            .expect("valid template")
            .with_key("eta", |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = w.write_str(&eta_text(eta_at_average_rate(s.elapsed(), s.pos(), s.len().unwrap_or(0))));
            }),
    );
    bar.set_message(what.to_string());
    bar
}

/// The time left at the run's average rate so far, `elapsed · left / done`;
/// `None` before the first step. Steadier than a recent-rate estimate when
/// steps differ in cost (a sweep's reference passes against its timed
/// cells), which swings by hours between them.
pub fn eta_at_average_rate(elapsed: std::time::Duration, done: u64, len: u64) -> Option<std::time::Duration> {
    (done > 0).then(|| elapsed.mul_f64(len.saturating_sub(done) as f64 / done as f64))
}

/// `12m05s`, `1h02m`, or `?` when unknown.
pub fn eta_text(eta: Option<std::time::Duration>) -> String {
    match eta.map(|d| d.as_secs()) {
        Some(s) if s >= 3600 => format!("{}h{:02}m", s / 3600, s / 60 % 60),
        Some(s) => format!("{}m{:02}s", s / 60, s % 60),
        None => "?".into(),
    }
}

/// Sheet cells are cropped to this many pixels from the top-left corner.
const SHEET_CELL: u32 = 128;

fn crop_rgb8(w: u32, h: u32, data: &[u8], size: u32) -> Rgb8 {
    let (cw, ch) = (w.min(size), h.min(size));
    let mut out = Vec::with_capacity((cw * ch * 3) as usize);
    for y in 0..ch {
        let row = (y * w * 3) as usize;
        out.extend_from_slice(&data[row..row + (cw * 3) as usize]);
    }
    (cw, ch, out)
}

/// Collects, per (pattern, configuration), one sheet row per LoD (or, with
/// `per_pattern`, per pattern one row per configuration and LoD, in sweep
/// order): the reference, each method, then each method's ꟻLIP map.
/// An RGB8 image: width, height, bytes.
type Rgb8 = (u32, u32, Vec<u8>);

#[derive(Default)]
pub struct Sheets {
    rows: Vec<(String, Vec<Rgb8>)>,
    /// One sheet per pattern instead of per (pattern, configuration).
    pub per_pattern: bool,
}

impl Sheets {
    pub fn add(&mut self, cell: &CellImages, images_dir: Option<&Path>) -> Result<(), String> {
        let stem_key = format!("{}_{}", cell.pattern, cell.config.id);
        let key = if self.per_pattern { cell.pattern.to_string() } else { stem_key.clone() };
        let r = cell.reference;
        let mut tiles = vec![crop_rgb8(r.width, r.height, &r.to_srgb8(cell.exposure), SHEET_CELL)];
        for (_, img, _) in cell.methods {
            tiles.push(crop_rgb8(img.width, img.height, &img.to_srgb8(cell.exposure), SHEET_CELL));
        }
        for (_, _, flip) in cell.methods {
            let rgb = flip.error_map_rgb8();
            tiles.push(crop_rgb8(flip.width, flip.height, &rgb, SHEET_CELL));
        }
        if let Some(dir) = images_dir {
            let stem = format!("{stem_key}_lod{}", cell.lod);
            let e = |e: fiberlod::Error| e.to_string();
            r.save_exr(&dir.join(format!("{stem}_reference.exr"))).map_err(e)?;
            r.save_png(&dir.join(format!("{stem}_reference.png")), cell.exposure).map_err(e)?;
            for (name, img, flip) in cell.methods {
                let name = name.replace([':', ' ', '=', ',', '+'], "_");
                img.save_exr(&dir.join(format!("{stem}_{name}.exr"))).map_err(e)?;
                img.save_png(&dir.join(format!("{stem}_{name}.png")), cell.exposure).map_err(e)?;
                flip.save_error_map_png(&dir.join(format!("{stem}_{name}_flip.png"))).map_err(e)?;
            }
        }
        match self.rows.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.extend(tiles),
            None => self.rows.push((key, tiles)),
        }
        Ok(())
    }

    /// Writes `sheet_<pattern>_<config>.png` files (`sheet_<pattern>.png`
    /// with `per_pattern`); returns their paths.
    pub fn write(&self, dir: &Path, columns: u32) -> Result<Vec<PathBuf>, String> {
        let mut paths = Vec::new();
        for (key, tiles) in &self.rows {
            let (w, h, rgb) = tile_rgb8(tiles, columns, 2).map_err(|e| e.to_string())?;
            let path = dir.join(format!("sheet_{key}.png"));
            save_rgb8_png(&path, w, h, &rgb).map_err(|e| e.to_string())?;
            paths.push(path);
        }
        Ok(paths)
    }
}

/// Writes results.json (an array of rows), results.csv, summary.md and
/// meta.json (the spec, seed, version and command line).
pub fn write_results(dir: &Path, spec: &CompareSpec, rows: &[Record], title: &str) -> Result<String, String> {
    let json = serde_json::to_string_pretty(rows).map_err(|e| e.to_string())?;
    write_file(&dir.join("results.json"), json)?;
    write_file(&dir.join("results.csv"), record::records_csv(rows))?;
    let command: Vec<String> = std::env::args().collect();
    let meta = serde_json::json!({
        "fiberlod_version": env!("CARGO_PKG_VERSION"),
        "command": command.join(" "),
        "seed": spec.seed,
        "spec": spec,
        "threads": rayon::current_num_threads(),
    });
    write_file(&dir.join("meta.json"), serde_json::to_string_pretty(&meta).map_err(|e| e.to_string())?)?;
    let mut md = String::new();
    let _ = writeln!(md, "# {title}\n");
    let _ = writeln!(md, "Command: `{}`  ", command.join(" "));
    let _ = writeln!(
        md,
        "fiberlod {}, seed {}, image {}², {}, material: {}.  ",
        env!("CARGO_PKG_VERSION"),
        spec.seed,
        spec.size,
        k_text(spec),
        spec.params.describe()
    );
    let _ = writeln!(
        md,
        "Relative MSE is MSE / mean(ref²) against the exact plane-ortho reference; the geometric mean is over the \
configurations {}. ꟻLIP is LDR ꟻLIP at {} pixels per degree, one exposure per cell taken from the reference.",
        spec.configs.join(", "),
        spec.ppd
    );
    md += &sweep::summary_markdown(spec, rows);
    let cols: Vec<&str> = spec.entries.iter().map(|e| e.name.as_str()).collect();
    let _ = writeln!(
        md,
        "\nSheets (`sheet_<pattern>_<config>.png`): one row per LoD (`compare --one-sheet`: `sheet_<pattern>.png`, one \
row per configuration and LoD); columns: reference, {}, then the ꟻLIP map of each in the same order. Each cell is the \
top-left {SHEET_CELL}×{SHEET_CELL} pixels.",
        cols.join(", ")
    );
    write_file(&dir.join("summary.md"), &md)?;
    Ok(md)
}

/// The sweep's cluster count: `K = 16`, or, when columns differ (the
/// ablation's `vmf K=4`), the most common one and a note.
fn k_text(spec: &CompareSpec) -> String {
    let ks: Vec<usize> = spec.entries.iter().map(|e| e.k).collect();
    let common = ks.iter().copied().max_by_key(|k| (ks.iter().filter(|x| *x == k).count(), std::cmp::Reverse(*k)));
    match common {
        None => "no methods".into(),
        Some(k) if ks.iter().all(|x| *x == k) => format!("K = {k}"),
        Some(k) => format!("K = {k} (a column named `K=n` uses n)"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn eta_follows_the_average_rate() {
        let e = |secs, done, len| eta_at_average_rate(Duration::from_secs(secs), done, len);
        assert_eq!(e(60, 1, 4), Some(Duration::from_secs(180)));
        assert_eq!(e(60, 4, 4), Some(Duration::ZERO));
        assert_eq!(e(60, 0, 4), None);
        assert_eq!(e(60, 5, 4), Some(Duration::ZERO));
        assert_eq!(eta_text(e(60, 1, 4)), "3m00s");
        assert_eq!(eta_text(Some(Duration::from_secs(3725))), "1h02m");
        assert_eq!(eta_text(None), "?");
    }

    /// The header names the sweep's K, and says so when the ablation's
    /// columns bake with other K (its `K = 32` column once made the header
    /// read `K = 32`).
    #[test]
    fn the_header_names_the_common_k() {
        assert_eq!(k_text(&CompareSpec::default()), "K = 16");
        let ablation = CompareSpec { entries: sweep::ablation_entries(16), ..CompareSpec::default() };
        assert_eq!(k_text(&ablation), "K = 16 (a column named `K=n` uses n)");
    }
}
