//! What the commands share: argument parsers, the one-line form of clap's
//! errors, option names for library errors, and output paths.

use anyhow::{anyhow, bail};
use clap::Args;
use std::path::{Path, PathBuf};

/// `Result<T, String>` from the evaluation and scene crates, as `anyhow`.
pub trait OrMsg<T> {
    /// The error message as an [`anyhow::Error`].
    fn msg(self) -> anyhow::Result<T>;
}

impl<T> OrMsg<T> for Result<T, String> {
    fn msg(self) -> anyhow::Result<T> {
        self.map_err(anyhow::Error::msg)
    }
}

/// Where a tangent map comes from.
#[derive(Args, Clone)]
pub struct MapSource {
    /// Tangent map: a .png/.exr file (with its yarn colour from MAP's <stem>.colour.png beside it, if there is
    /// one), a .wif weave draft (woven at 256² with its thread colours), `builtin:knit|plain|twill|satin` for a
    /// default procedural map, or `builtin:shot-silk|tartan` for a coloured fabric.
    #[arg(value_name = "MAP")]
    pub map: String,
}

/// A library error, with a parameter error named by the command-line
/// option that sets it (`flags` maps library names to options), e.g.
/// `k: K = 0 …` becomes `-k: K = 0 …`.
pub fn err_opt(flags: &'static [(&'static str, &'static str)]) -> impl Fn(fiberlod::Error) -> anyhow::Error {
    move |e| match e {
        fiberlod::Error::Param { name, msg } => match flags.iter().find(|(n, _)| *n == name) {
            Some((_, flag)) => anyhow!("{flag}: {msg}"),
            None => anyhow!("{name}: {msg}"),
        },
        other => other.into(),
    }
}

/// Makes sure `path` can be written before any work: creates its folder
/// (and any missing parents), naming the path the user gave when that
/// fails. Every command calls this for each output before it computes.
pub fn prepare_output(path: &Path) -> anyhow::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| anyhow!("{}: cannot create its folder {}: {e}", path.display(), dir.display()))?;
    }
    Ok(())
}

/// [`prepare_output`] of an output that `flag` names, which must end in
/// one of `extensions` (`bake -o x.png` used to write a bake into a file
/// named `.png`).
pub fn prepare_output_as(flag: &str, path: &Path, extensions: &[&str]) -> anyhow::Result<()> {
    require_extension(flag, path, extensions)?;
    prepare_output(path)
}

/// Refuses an output path `flag` names unless it ends in one of
/// `extensions` (compared without case). A device or pipe that exists
/// (`-o /dev/null`, `-o /dev/stdout`) is taken as it is.
pub fn require_extension(flag: &str, path: &Path, extensions: &[&str]) -> anyhow::Result<()> {
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir()) {
        return Ok(());
    }
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    if !extensions.contains(&ext.as_str()) {
        let want: Vec<String> = extensions.iter().map(|e| format!(".{e}")).collect();
        bail!("{flag} {}: this output is written as {}; name it *{}", path.display(), want.join(" or "), want[0]);
    }
    Ok(())
}

/// `-k` names the cluster count.
pub const K_FLAG: &[(&str, &str)] = &[("k", "-k")];
/// The options of `fiberlod pattern`.
pub const PATTERN_FLAGS: &[(&str, &str)] = &[
    ("resolution", "--resolution"),
    ("repeats", "--repeats"),
    ("yarn_width", "--yarn-width"),
    ("ply_twist_deg", "--twist"),
    ("dip_deg", "--dip"),
];
/// The options of the sweeps.
pub const SWEEP_FLAGS: &[(&str, &str)] = &[("config", "--configs"), ("size", "--size"), ("k", "-k")];

/// `dir/stem.<ext>` beside `path`.
pub fn sibling(path: &Path, ext: &str) -> PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    path.with_file_name(format!("{stem}.{ext}"))
}

pub fn parse_pair(s: &str) -> Result<(f32, f32), String> {
    let (a, b) = s.split_once(',').ok_or_else(|| format!("expected two numbers 'a,b', got '{s}'"))?;
    let num = |x: &str| x.trim().parse::<f32>().map_err(|_| format!("'{x}' is not a number"));
    let (a, b) = (num(a)?, num(b)?);
    if !a.is_finite() || !b.is_finite() {
        return Err(format!("'{s}' is not finite"));
    }
    Ok((a, b))
}

pub fn parse_angles(s: &str) -> Result<(f32, f32), String> {
    let (t, p) = parse_pair(s)?;
    if !(0.0..=180.0).contains(&t) {
        return Err(format!("θ = {t}° is outside 0..=180"));
    }
    Ok((t, p))
}

/// A square image's side, written as every `--size` is (`256` or
/// `256x256`); a `WxH` that is not square is refused saying why.
pub fn parse_square_size(s: &str) -> Result<u32, String> {
    let (w, h) = parse_size(s)?;
    if w != h {
        return Err(format!("{w}x{h}: the plane-ortho sweeps' images are square; give one number or NxN"));
    }
    Ok(w)
}

/// `--size`: `W` (a square) or `WxH`, each 1..=16384.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).unwrap_or((s, s));
    let num = |x: &str| match x.trim().parse::<u32>() {
        Ok(v) if (1..=16384).contains(&v) => Ok(v),
        _ => Err(format!("'{x}' is not a size in 1..=16384")),
    };
    Ok((num(w)?, num(h)?))
}

/// The largest LoD a list may name: level 16 is a 1×1 level of a 65536²
/// map, more than any map fiberlod bakes; each command then holds the list
/// to its own maps' pyramids.
pub const LOD_LIMIT: u32 = 16;

/// A list of LoDs, `0-7` or `0,2.5,4`: ranges of whole levels and single
/// levels, each checked against [`LOD_LIMIT`] before a range is expanded.
pub fn parse_lods(s: &str) -> Result<Vec<f32>, String> {
    let mut out = Vec::new();
    for part in s.split(',') {
        let part = part.trim();
        if let Some((a, b)) = part.split_once('-').filter(|(a, _)| !a.is_empty()) {
            let (a, b) = (
                a.parse::<u32>().map_err(|_| format!("bad LoD range '{part}'"))?,
                b.parse::<u32>().map_err(|_| format!("bad LoD range '{part}'"))?,
            );
            if a > b {
                return Err(format!("empty LoD range '{part}'"));
            }
            if b > LOD_LIMIT {
                return Err(format!("LoD range '{part}' runs past LoD {LOD_LIMIT}, more levels than any map has"));
            }
            out.extend((a..=b).map(|l| l as f32));
        } else {
            let l = part.parse::<f32>().map_err(|_| format!("'{part}' is not a LoD"))?;
            if l.is_nan() || l < 0.0 {
                return Err(format!("LoD {l} is below 0"));
            }
            if l > LOD_LIMIT as f32 {
                return Err(format!("LoD {l} is past LoD {LOD_LIMIT}, more levels than any map has"));
            }
            out.push(l);
        }
    }
    Ok(out)
}

/// An error and its causes on one line, `outer: cause: …`, as anyhow's
/// `{:#}` writes them, but without a cause whose text the line already
/// ends with: the library's errors print their source themselves (`path:
/// os error`), so `{:#}` would write it twice.
pub fn error_line(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.ends_with(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

/// A clap usage error as one line: the message, its indented list items
/// (joined with commas) and tips (after semicolons), without the usage
/// synopsis and the "For more information" footer.
pub fn one_line(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let mut out = String::new();
    let mut in_list = false;
    for line in text.lines() {
        let l = line.trim();
        if l.is_empty() {
            in_list = false;
            continue;
        }
        if l.starts_with("Usage:") || l.starts_with("For more information") {
            break;
        }
        if out.is_empty() {
            out.push_str(l);
        } else if out.ends_with(':') {
            out.push(' ');
            out.push_str(l);
            in_list = true;
        } else if in_list {
            out.push_str(", ");
            out.push_str(l);
        } else {
            out.push_str("; ");
            out.push_str(l);
        }
    }
    if out.starts_with("error: ") {
        out
    } else {
        format!("error: {out}")
    }
}
