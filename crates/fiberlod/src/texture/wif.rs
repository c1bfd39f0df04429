//! Weave drafts in the Weaving Information File format, WIF 1.1 (DESIGN.md,
//! "Weave drafts (WIF)").
//!
//! The format is the one described by the WIF 1.1 specification and guide
//! (Ravi Nielsen and the 1996–97 WIF developer groups; today's text in the
//! repository WIF-Format/WIFStandard, `v1.1/wif-format_v1_1.md`, CC BY 4.0).
//! A WIF is INI-like text: `[SECTION]` headers and `Key=Value` lines, names
//! without case, `;` comments (also after a value), indices from 1.
//!
//! # What is read
//!
//! - `[WIF] Version` must be 1.x if it is there (1.1 and 1.2 files read
//!   alike); a file without a `[WIF]` section is refused as not a WIF.
//! - `[WEAVING]` `Shafts`, `Treadles` (only needed with a tie-up) and
//!   `Rising Shed` (absent: rising).
//! - `[WARP]` / `[WEFT]` `Threads` (required), `Color`, `Spacing`,
//!   `Thickness`, `Units`.
//! - `[THREADING]` (end → shafts), and either `[TIEUP]` (treadle → shafts)
//!   with `[TREADLING]` (pick → treadles), or `[LIFTPLAN]` (pick → shafts).
//!   With all of them the tie-up and treadling win, as the specification
//!   says. Rows may be sparse: an end absent or on shaft 0 is on no shaft,
//!   a pick absent or on treadle 0 moves nothing.
//! - `[COLOR PALETTE]` `Entries` and `Range`, `[COLOR TABLE]`, `[WARP
//!   COLORS]` / `[WEFT COLORS]`, and the per-thread `[WARP SPACING]`,
//!   `[WEFT SPACING]`, `[WARP THICKNESS]`, `[WEFT THICKNESS]`.
//!
//! Leniency: `[CONTENTS]` is not read (the specification calls it advisory;
//! real files list sections that are absent and omit ones that are there);
//! every other unknown or private section is skipped whole. Blank lines,
//! spaces around names and values, CRLF or LF, a UTF-8 byte order mark and
//! ISO-8859-1 text are accepted; booleans are `true/false/yes/no/on/off/1/0`.
//! An empty section counts as absent. A key given twice with the same value
//! is accepted; with two values it is refused (the specification calls it an
//! error). Without a `[COLOR TABLE]` (or a thread's colour), warps are
//! [`DEFAULT_WARP`] grey and wefts [`DEFAULT_WEFT`] off-white. `Range`
//! absent means `0,255`, `Entries` absent means the table's largest index.
//!
//! # The shed
//!
//! With a rising shed (`Rising Shed=1`, the default) the shafts a pick's
//! treadles are tied to (or its lift-plan shafts) rise; with a sinking shed
//! they sink, so the raised shafts are all the others. An end is over the
//! pick where any shaft it is threaded on is raised; an end on no shaft is
//! never raised.
//!
//! # What it cannot do
//!
//! It reads no WIF 2 (JSON) file. Spacing and thickness are checked and
//! kept, but the generator does not use them: every yarn of a map shares the
//! pitch and `yarn_width` of [`crate::texture::PatternParams`]. It keeps no
//! title, notes or private data. It caps `Threads`, `Shafts` and `Treadles`
//! at [`MAX_THREADS`] and the file at [`MAX_WIF_BYTES`].
//!
//! # Errors
//!
//! A broken file is refused with one line that names the file, the section
//! and the key, e.g. `draft.wif: [THREADING] 7: shaft 9 is above Shafts =
//! 8` ([`Error::Format`]).

use super::drawdown::{Drawdown, MAX_THREADS};
use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The warp colour of a thread without one (8-bit sRGB).
pub const DEFAULT_WARP: [u8; 3] = [128, 128, 128];
/// The weft colour of a thread without one (8-bit sRGB).
pub const DEFAULT_WEFT: [u8; 3] = [235, 235, 230];
/// Largest WIF file read.
pub const MAX_WIF_BYTES: u64 = 16 << 20;
/// Most colours in a `[COLOR TABLE]`.
const MAX_COLOURS: i64 = 1 << 16;

/// How a draft says which shafts move at each pick.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Lifts {
    /// `[TIEUP]` (per treadle, the shafts tied) and `[TREADLING]` (per
    /// pick, the treadles pressed), 1-based numbers.
    Treadled {
        /// Per treadle, the shafts tied to it.
        tieup: Vec<Vec<u32>>,
        /// Per pick, the treadles pressed.
        treadling: Vec<Vec<u32>>,
    },
    /// `[LIFTPLAN]`: per pick, the shafts moved.
    Liftplan(Vec<Vec<u32>>),
}

/// What a draft says of each thread of one family (warp ends or weft
/// picks).
#[derive(Clone, Debug, PartialEq)]
pub struct Threads {
    /// Per thread, its colour (8-bit sRGB).
    pub colour: Vec<[u8; 3]>,
    /// Per thread, its centre-to-centre spacing in `units`, if given.
    pub spacing: Vec<Option<f64>>,
    /// Per thread, its thickness in `units`, if given.
    pub thickness: Vec<Option<f64>>,
    /// The units of spacing and thickness, as written (`Inches`, …).
    pub units: Option<String>,
}

/// A weave draft read from a WIF file.
#[derive(Clone, Debug, PartialEq)]
pub struct Draft {
    /// `[WEAVING] Shafts`.
    pub shafts: u32,
    /// `[WEAVING] Treadles` (0 when absent and unused).
    pub treadles: u32,
    /// `[WEAVING] Rising Shed`.
    pub rising_shed: bool,
    /// The warp ends.
    pub warp: Threads,
    /// The weft picks.
    pub weft: Threads,
    /// Per end, the shafts it is threaded on (empty: none).
    pub threading: Vec<Vec<u32>>,
    /// Which shafts move at each pick.
    pub lifts: Lifts,
}

impl Draft {
    /// Reads and parses a WIF file.
    pub fn load(path: &Path) -> Result<Draft> {
        let bytes = crate::fs::read_regular(path, MAX_WIF_BYTES)?;
        Draft::parse(&bytes, path)
    }

    /// Parses the bytes of a WIF file; `path` names it in errors.
    pub fn parse(bytes: &[u8], path: &Path) -> Result<Draft> {
        let text = decode(bytes);
        let ini = Ini::parse(&text, path)?;
        Reader { ini: &ini, path }.draft()
    }

    /// The warp ends (the drawdown's width).
    pub fn ends(&self) -> u32 {
        self.threading.len() as u32
    }

    /// The weft picks (the drawdown's height).
    pub fn picks(&self) -> u32 {
        self.weft.colour.len() as u32
    }

    /// The shafts raised at pick `j` (0-based), as a mask indexed by shaft
    /// number (entry 0 unused).
    fn raised(&self, j: usize) -> Vec<bool> {
        let mut moved = vec![false; self.shafts as usize + 1];
        let mut move_all = |shafts: &[u32]| shafts.iter().for_each(|&s| moved[s as usize] = true);
        match &self.lifts {
            Lifts::Treadled { tieup, treadling } => {
                for &t in &treadling[j] {
                    move_all(&tieup[t as usize - 1]);
                }
            }
            Lifts::Liftplan(plan) => move_all(&plan[j]),
        }
        if !self.rising_shed {
            for m in &mut moved[1..] {
                *m = !*m;
            }
        }
        moved
    }

    /// The drawdown: warp `i` is over weft `j` where a shaft that end `i`
    /// is threaded on is raised at pick `j` (module docs, "The shed").
    pub fn drawdown(&self) -> Drawdown {
        let (w, h) = (self.ends() as usize, self.picks() as usize);
        let mut bits = Vec::with_capacity(w * h);
        for j in 0..h {
            let raised = self.raised(j);
            bits.extend(self.threading.iter().map(|shafts| shafts.iter().any(|&s| raised[s as usize])));
        }
        Drawdown::new(w as u32, h as u32, bits).expect("the reader bounds Threads to 1..=MAX_THREADS")
    }
}

/// UTF-8 if it is, else ISO-8859-1 (each byte one character), without a
/// byte order mark.
fn decode(bytes: &[u8]) -> String {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    match std::str::from_utf8(bytes) {
        Ok(s) => s.to_owned(),
        Err(_) => bytes.iter().map(|&b| char::from(b)).collect(),
    }
}

/// The sections this reader uses; every other one is skipped.
const KNOWN: [&str; 16] = [
    "WIF",
    "WEAVING",
    "WARP",
    "WEFT",
    "THREADING",
    "TIEUP",
    "TREADLING",
    "LIFTPLAN",
    "COLOR PALETTE",
    "COLOR TABLE",
    "WARP COLORS",
    "WEFT COLORS",
    "WARP SPACING",
    "WEFT SPACING",
    "WARP THICKNESS",
    "WEFT THICKNESS",
];

/// A name without case or extra spaces: `Rising  shed` → `RISING SHED`.
fn canonical(name: &str) -> String {
    name.split_whitespace().collect::<Vec<_>>().join(" ").to_ascii_uppercase()
}

/// At most 40 characters of a piece of the file, quoted, for a message.
fn quote(s: &str) -> String {
    let short: String = s.chars().take(40).collect();
    let more = if s.chars().count() > 40 { "…" } else { "" };
    format!("{:?}", format!("{short}{more}"))
}

/// One `Key=Value` line of a known section.
#[derive(Debug)]
struct Entry {
    /// The key as written (trimmed), for messages.
    key: String,
    /// The value, trimmed, without a `;` comment.
    value: String,
}

/// The known sections of the file, each a map from canonical key to entry
/// (a section given twice is merged).
struct Ini {
    sections: BTreeMap<&'static str, BTreeMap<String, Entry>>,
}

impl Ini {
    fn parse(text: &str, path: &Path) -> Result<Ini> {
        let mut sections: BTreeMap<&'static str, BTreeMap<String, Entry>> = BTreeMap::new();
        // The known section being read; None outside one (skipped lines).
        let mut current: Option<&'static str> = None;
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with(';') {
                continue;
            }
            if let Some(rest) = line.strip_prefix('[') {
                let name = rest.strip_suffix(']').ok_or_else(|| {
                    Error::format(path, format!("line {}: the section header {} has no ']'", n + 1, quote(line)))
                })?;
                let name = canonical(name);
                current = KNOWN.iter().copied().find(|k| *k == name);
                if let Some(k) = current {
                    sections.entry(k).or_default();
                }
                continue;
            }
            let Some(section) = current else { continue };
            let (key, value) = line.split_once('=').ok_or_else(|| {
                Error::format(path, format!("[{section}] line {}: {} is not Key=Value", n + 1, quote(line)))
            })?;
            let value = value.split(';').next().unwrap_or("").trim().to_owned();
            let key = key.trim();
            let entries = sections.entry(section).or_default();
            match entries.get(&canonical(key)) {
                Some(old) if old.value != value => {
                    return Err(Error::format(
                        path,
                        format!("[{section}] {key}: given twice, as {} and {}", quote(&old.value), quote(&value)),
                    ))
                }
                Some(_) => {}
                None => {
                    entries.insert(canonical(key), Entry { key: key.to_owned(), value });
                }
            }
        }
        // An empty section is absent.
        sections.retain(|_, entries| !entries.is_empty());
        Ok(Ini { sections })
    }
}

/// Reads the draft out of the sections, naming the file in every error.
struct Reader<'a> {
    ini: &'a Ini,
    path: &'a Path,
}

impl Reader<'_> {
    /// `file: [SECTION] key: msg`, one line (a control character in the key
    /// is shown as `?`).
    fn err(&self, section: &str, key: &str, msg: impl std::fmt::Display) -> Error {
        let key: String = key.chars().map(|c| if c.is_control() { '?' } else { c }).collect();
        Error::format(PathBuf::from(self.path), format!("[{section}] {key}: {msg}"))
    }

    fn section(&self, name: &str) -> Option<&BTreeMap<String, Entry>> {
        self.ini.sections.get(name)
    }

    fn get(&self, section: &str, key: &str) -> Option<&Entry> {
        self.section(section).and_then(|s| s.get(key))
    }

    fn int(&self, section: &str, e: &Entry) -> Result<i64> {
        e.value
            .parse::<i64>()
            .map_err(|_| self.err(section, &e.key, format!("{} is not a whole number", quote(&e.value))))
    }

    fn list(&self, section: &str, e: &Entry) -> Result<Vec<i64>> {
        if e.value.is_empty() {
            return Ok(Vec::new());
        }
        e.value
            .split(',')
            .map(|v| {
                v.trim().parse::<i64>().map_err(|_| {
                    self.err(section, &e.key, format!("{} is not a list of whole numbers", quote(&e.value)))
                })
            })
            .collect()
    }

    fn decimal(&self, section: &str, e: &Entry) -> Result<f64> {
        match e.value.parse::<f64>() {
            Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
            _ => Err(self.err(section, &e.key, format!("{} is not a decimal ≥ 0", quote(&e.value)))),
        }
    }

    fn bool(&self, section: &str, e: &Entry) -> Result<bool> {
        match e.value.to_ascii_lowercase().as_str() {
            "true" | "yes" | "on" | "1" => Ok(true),
            "false" | "no" | "off" | "0" => Ok(false),
            _ => {
                Err(self.err(section, &e.key, format!("{} is not true/false, yes/no, on/off or 1/0", quote(&e.value))))
            }
        }
    }

    /// A required count in `1..=max` (`key` canonical: `SHAFTS`; messages
    /// spell it as the specification does: `Shafts`).
    fn count(&self, section: &str, key: &str, max: i64) -> Result<u32> {
        let name: String = key.chars().take(1).chain(key.chars().skip(1).map(|c| c.to_ascii_lowercase())).collect();
        let key = name.as_str();
        let e = self.get(section, &key.to_ascii_uppercase()).ok_or_else(|| {
            if self.section(section).is_some() {
                self.err(section, key, "missing")
            } else {
                Error::format(PathBuf::from(self.path), format!("[{section}]: missing (it gives {key})"))
            }
        })?;
        let n = self.int(section, e)?;
        if !(1..=max).contains(&n) {
            return Err(self.err(section, &e.key, format!("{n} is not in 1..={max}")));
        }
        Ok(n as u32)
    }

    /// The rows of a row section: per number `1..=n` (`what` names them),
    /// the entry, in order; absent numbers are None.
    fn rows(&self, section: &str, n: u32, what: &str, limit: &str) -> Result<Vec<Option<&Entry>>> {
        let mut rows: Vec<Option<&Entry>> = vec![None; n as usize];
        for e in self.section(section).into_iter().flat_map(|s| s.values()) {
            let k =
                e.key.parse::<i64>().map_err(|_| self.err(section, &e.key, format!("the key is not {what} number")))?;
            if k < 1 || k > i64::from(n) {
                return Err(self.err(section, &e.key, format!("{what} {k} is not in 1..={n} ({limit} = {n})")));
            }
            let slot = &mut rows[k as usize - 1];
            if let Some(old) = *slot {
                if old.value != e.value {
                    return Err(self.err(section, &e.key, format!("given twice (also as {})", old.key)));
                }
            }
            *slot = Some(e);
        }
        Ok(rows)
    }

    /// A row section of lists of numbers in `0..=max` (0 dropped: unused).
    fn lists(
        &self,
        section: &str,
        n: u32,
        what: &str,
        limit: &str,
        item: &str,
        max: (&str, u32),
    ) -> Result<Vec<Vec<u32>>> {
        self.rows(section, n, what, limit)?
            .into_iter()
            .map(|row| {
                let Some(e) = row else { return Ok(Vec::new()) };
                let mut out = Vec::new();
                for v in self.list(section, e)? {
                    if v < 0 {
                        return Err(self.err(section, &e.key, format!("{item} {v} is negative")));
                    }
                    if v > i64::from(max.1) {
                        return Err(self.err(section, &e.key, format!("{item} {v} is above {} = {}", max.0, max.1)));
                    }
                    if v > 0 {
                        out.push(v as u32);
                    }
                }
                Ok(out)
            })
            .collect()
    }

    fn draft(&self) -> Result<Draft> {
        if self.section("WIF").is_none() {
            return Err(Error::format(PathBuf::from(self.path), "[WIF]: missing: this is not a WIF file"));
        }
        if let Some(e) = self.get("WIF", "VERSION") {
            if !e.value.starts_with("1.") {
                return Err(self.err(
                    "WIF",
                    &e.key,
                    format!("{} is not a version 1.x this reader knows", quote(&e.value)),
                ));
            }
        }
        let max = i64::from(MAX_THREADS);
        let shafts = self.count("WEAVING", "SHAFTS", max)?;
        let rising_shed = match self.get("WEAVING", "RISING SHED") {
            Some(e) => self.bool("WEAVING", e)?,
            None => true,
        };
        let ends = self.count("WARP", "THREADS", max)?;
        let picks = self.count("WEFT", "THREADS", max)?;
        if self.section("THREADING").is_none() {
            return Err(Error::format(PathBuf::from(self.path), "[THREADING]: missing: the draft has no threading"));
        }
        let shaft_limit = ("Shafts", shafts);
        let threading = self.lists("THREADING", ends, "end", "[WARP] Threads", "shaft", shaft_limit)?;
        let treadled = self.section("TIEUP").is_some() && self.section("TREADLING").is_some();
        let (lifts, treadles) = if treadled {
            let treadles = self.count("WEAVING", "TREADLES", max)?;
            let tieup = self.lists("TIEUP", treadles, "treadle", "[WEAVING] Treadles", "shaft", shaft_limit)?;
            let treadling =
                self.lists("TREADLING", picks, "pick", "[WEFT] Threads", "treadle", ("Treadles", treadles))?;
            (Lifts::Treadled { tieup, treadling }, treadles)
        } else if self.section("LIFTPLAN").is_some() {
            let plan = self.lists("LIFTPLAN", picks, "pick", "[WEFT] Threads", "shaft", shaft_limit)?;
            let treadles = match self.get("WEAVING", "TREADLES") {
                Some(e) => self.int("WEAVING", e)?.clamp(0, max) as u32,
                None => 0,
            };
            (Lifts::Liftplan(plan), treadles)
        } else {
            return Err(Error::format(
                PathBuf::from(self.path),
                "[LIFTPLAN]: missing, and no [TIEUP] with [TREADLING]: the draft has no weave",
            ));
        };
        let table = self.colour_table()?;
        let warp = self.threads("WARP", ends, &table, DEFAULT_WARP)?;
        let weft = self.threads("WEFT", picks, &table, DEFAULT_WEFT)?;
        Ok(Draft { shafts, treadles, rising_shed, warp, weft, threading, lifts })
    }

    /// `[COLOR TABLE]` scaled to 8 bits by `[COLOR PALETTE]`: per index
    /// (1-based; entry 0 unused), the colour if the table gives it.
    fn colour_table(&self) -> Result<Vec<Option<[u8; 3]>>> {
        let Some(table) = self.section("COLOR TABLE") else { return Ok(Vec::new()) };
        let (lo, hi) = match self.get("COLOR PALETTE", "RANGE") {
            Some(e) => match self.list("COLOR PALETTE", e)?[..] {
                [lo, hi] if lo < hi => (lo, hi),
                _ => {
                    return Err(self.err(
                        "COLOR PALETTE",
                        &e.key,
                        format!("{} is not min,max with min < max", quote(&e.value)),
                    ))
                }
            },
            None => (0, 255),
        };
        let entries = match self.get("COLOR PALETTE", "ENTRIES") {
            Some(_) => self.count("COLOR PALETTE", "ENTRIES", MAX_COLOURS)?,
            None => {
                let keys = table.values().filter_map(|e| e.key.parse::<i64>().ok());
                keys.max().unwrap_or(1).clamp(1, MAX_COLOURS) as u32
            }
        };
        let mut out = vec![None; entries as usize + 1];
        for (k, row) in self.rows("COLOR TABLE", entries, "colour", "[COLOR PALETTE] Entries")?.into_iter().enumerate()
        {
            let Some(e) = row else { continue };
            let rgb = self.list("COLOR TABLE", e)?;
            let [r, g, b] = rgb[..] else {
                return Err(self.err("COLOR TABLE", &e.key, format!("{} is not R,G,B", quote(&e.value))));
            };
            let mut c = [0u8; 3];
            for (slot, v) in c.iter_mut().zip([r, g, b]) {
                if !(lo..=hi).contains(&v) {
                    return Err(self.err("COLOR TABLE", &e.key, format!("{v} is outside the Range {lo},{hi}")));
                }
                // (v − min)·255 / (max − min), rounded.
                let (num, den) = (i128::from(v - lo) * 255, i128::from(hi - lo));
                *slot = ((2 * num + den) / (2 * den)) as u8;
            }
            out[k + 1] = Some(c);
        }
        Ok(out)
    }

    /// A colour index (the first value of a list, as older files write
    /// `index,R,G,B`) looked up in the table.
    fn colour(&self, section: &str, e: &Entry, table: &[Option<[u8; 3]>]) -> Result<[u8; 3]> {
        let index = *self.list(section, e)?.first().ok_or_else(|| self.err(section, &e.key, "no colour index"))?;
        if table.is_empty() {
            return Err(self.err(section, &e.key, format!("colour {index}, but the file has no [COLOR TABLE]")));
        }
        usize::try_from(index)
            .ok()
            .and_then(|i| table.get(i).copied().flatten())
            .ok_or_else(|| self.err(section, &e.key, format!("colour {index} is not in the [COLOR TABLE]")))
    }

    /// The threads of `family` (`WARP` or `WEFT`).
    fn threads(&self, family: &str, n: u32, table: &[Option<[u8; 3]>], fallback: [u8; 3]) -> Result<Threads> {
        let default = match self.get(family, "COLOR") {
            Some(e) => self.colour(family, e, table)?,
            None => fallback,
        };
        let colours = format!("{family} COLORS");
        let limit = format!("[{family}] Threads");
        let what = if family == "WARP" { "end" } else { "pick" };
        let colour = self
            .rows(&colours, n, what, &limit)?
            .into_iter()
            .map(|row| row.map_or(Ok(default), |e| self.colour(&colours, e, table)))
            .collect::<Result<Vec<_>>>()?;
        let per_thread = |key: &str, section: String| -> Result<Vec<Option<f64>>> {
            let default = self.get(family, key).map(|e| self.decimal(family, e)).transpose()?;
            self.rows(&section, n, what, &limit)?
                .into_iter()
                .map(|row| row.map_or(Ok(default), |e| self.decimal(&section, e).map(Some)))
                .collect()
        };
        let spacing = per_thread("SPACING", format!("{family} SPACING"))?;
        let thickness = per_thread("THICKNESS", format!("{family} THICKNESS"))?;
        let units = self.get(family, "UNITS").map(|e| e.value.clone());
        Ok(Threads { colour, spacing, thickness, units })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use crate::texture::patterns::{generate_weave, Pattern, PatternParams};
    use crate::texture::test_util::gen;

    fn parse(text: &str) -> Result<Draft> {
        Draft::parse(text.as_bytes(), Path::new("draft.wif"))
    }

    fn error(text: &str) -> String {
        match parse(text) {
            Ok(d) => panic!("accepted: {d:?}\n{text}"),
            Err(e) => e.to_string(),
        }
    }

    /// `[NAME]` and `1=rows[0]`, `2=rows[1]`, … (an empty row is left out).
    fn section(name: &str, rows: &[String]) -> String {
        let mut s = format!("[{name}]\n");
        for (k, r) in rows.iter().enumerate().filter(|(_, r)| !r.is_empty()) {
            s += &format!("{}={r}\n", k + 1);
        }
        s
    }

    fn strings(rows: &[&str]) -> Vec<String> {
        rows.iter().map(|r| r.to_string()).collect()
    }

    /// A draft with a tie-up and treadling, no colours.
    fn treadled(shafts: u32, rising: bool, threading: &[&str], tieup: &[&str], treadling: &[&str]) -> String {
        format!(
            "[WIF]\nVersion=1.1\nSource Program=fiberlod tests\n\n[WEAVING]\nShafts={shafts}\nTreadles={}\nRising Shed={}\n\
             [WARP]\nThreads={}\n[WEFT]\nThreads={}\n{}{}{}",
            tieup.len(),
            u8::from(rising),
            threading.len(),
            treadling.len(),
            section("THREADING", &strings(threading)),
            section("TIEUP", &strings(tieup)),
            section("TREADLING", &strings(treadling)),
        )
    }

    /// A draft with a lift plan, no colours.
    fn lifted(shafts: u32, rising: bool, threading: &[&str], plan: &[&str]) -> String {
        format!(
            "[WIF]\nVersion=1.1\n[WEAVING]\nShafts={shafts}\nRising Shed={}\n[WARP]\nThreads={}\n[WEFT]\nThreads={}\n{}{}",
            if rising { "yes" } else { "no" },
            threading.len(),
            plan.len(),
            section("THREADING", &strings(threading)),
            section("LIFTPLAN", &strings(plan)),
        )
    }

    /// The example of the WIF 1.1 specification (Appendix A, CC BY 4.0,
    /// WIF-Format/WIFStandard): a 2/2 twill on 4 shafts, dark and light
    /// ends and picks alternating.
    const SPEC_EXAMPLE: &str = "[WIF]\nVersion=1.1\nSource Program=Example\nDate=March 3, 1996\n\n\
        [CONTENTS]\nCOLOR PALETTE=1\nCOLOR TABLE=1\nWEAVING=1\nWARP=1\nWEFT=1\nTHREADING=1\nTIEUP=1\nTREADLING=1\n\
        LIFTPLAN=1\nWARP COLORS=1\nWEFT COLORS=1\n\n[COLOR PALETTE]\nEntries=2\nRange=0,255\n\n\
        [COLOR TABLE]\n1=32,32,32       ;dark\n2=240,240,240    ;light\n\n\
        [WEAVING]\nShafts=4\nTreadles=4\nRising Shed=1\n\n\
        [WARP]\nThreads=8\nColor=1\nUnits=Inches\nSpacing=0.05\n\n[WEFT]\nThreads=8\nColor=2\nUnits=Inches\nSpacing=0.05\n\n\
        [THREADING]\n1=1\n2=2\n3=3\n4=4\n5=1\n6=2\n7=3\n8=4\n\n[TIEUP]\n1=1,2\n2=2,3\n3=3,4\n4=1,4\n\n\
        [TREADLING]\n1=1\n2=2\n3=3\n4=4\n5=1\n6=2\n7=3\n8=4\n\n\
        [LIFTPLAN]\n1=1,2\n2=2,3\n3=3,4\n4=1,4\n5=1,2\n6=2,3\n7=3,4\n8=1,4\n\n\
        [WARP COLORS]\n2=2\n4=2\n6=2\n8=2\n\n[WEFT COLORS]\n1=1\n3=1\n5=1\n7=1\n";

    /// The built-in weaves as drafts, some in more than one way: the
    /// drawdown each must give.
    fn builtin_drafts() -> Vec<(Pattern, &'static str, String)> {
        let twill_tieup = ["1,2", "2,3", "3,4", "4,1"];
        // Satin, move 2: at pick j the weft is over end 2j mod 5 only.
        let satin_weft_end = |t: usize| (2 * t) % 5 + 1;
        let satin_rising: Vec<String> = (0..5)
            .map(|t| (1..=5).filter(|&s| s != satin_weft_end(t)).map(|s| s.to_string()).collect::<Vec<_>>().join(","))
            .collect();
        let satin_sinking: Vec<String> = (0..5).map(|t| satin_weft_end(t).to_string()).collect();
        let five = ["1", "2", "3", "4", "5"];
        vec![
            (Pattern::Plain, "plain", treadled(2, true, &["1", "2"], &["1", "2"], &["1", "2"])),
            (Pattern::Plain, "plain, lift plan", lifted(2, true, &["1", "2"], &["1", "2"])),
            (
                Pattern::Twill,
                "2/2 twill",
                treadled(4, true, &["1", "2", "3", "4"], &twill_tieup, &["1", "2", "3", "4"]),
            ),
            (Pattern::Twill, "spec example", SPEC_EXAMPLE.to_string()),
            (
                Pattern::Satin,
                "satin, rising shed",
                treadled(5, true, &five, &satin_rising.iter().map(String::as_str).collect::<Vec<_>>(), &five),
            ),
            (
                Pattern::Satin,
                "satin, sinking shed",
                treadled(5, false, &five, &satin_sinking.iter().map(String::as_str).collect::<Vec<_>>(), &five),
            ),
            (
                Pattern::Satin,
                "satin, sinking lift plan",
                lifted(5, false, &five, &satin_sinking.iter().map(String::as_str).collect::<Vec<_>>()),
            ),
        ]
    }

    /// The drawdown straight from the definition, one crossing at a time:
    /// warp i is over pick j when one of its shafts is raised, and a shaft
    /// is raised when the pick moves it on a rising shed or leaves it on a
    /// sinking one.
    fn brute_force(d: &Draft, i: usize, j: usize) -> bool {
        let moved = |s: u32| match &d.lifts {
            Lifts::Treadled { tieup, treadling } => treadling[j].iter().any(|&t| tieup[t as usize - 1].contains(&s)),
            Lifts::Liftplan(plan) => plan[j].contains(&s),
        };
        d.threading[i].iter().any(|&s| moved(s) == d.rising_shed)
    }

    fn assert_brute_force(d: &Draft, what: &str) {
        let dd = d.drawdown();
        assert_eq!((dd.width(), dd.height()), (d.ends(), d.picks()), "{what}");
        for j in 0..d.picks() as usize {
            for i in 0..d.ends() as usize {
                assert_eq!(dd.warp_up(i as i64, j as i64), brute_force(d, i, j), "{what}: end {i}, pick {j}");
            }
        }
    }

    /// Random drafts written as WIF text: the reader gives back what was
    /// written, and the drawdown is the brute force's.
    fn random_drafts() -> Vec<(String, Draft)> {
        let mut rng = SplitMix64::new(0x1F);
        let mut n = |k: u64| (rng.next_u64() % k) as u32;
        let mut out = Vec::new();
        for case in 0..200 {
            let (shafts, treadles) = (1 + n(8), 1 + n(8));
            let (ends, picks) = (1 + n(12), 1 + n(12));
            let mut pick = |k: u32, max: u32| -> Vec<u32> { (0..k).map(|_| n(u64::from(max) + 1)).collect() };
            let threading: Vec<Vec<u32>> = (0..ends).map(|_| pick(1 + u32::from(case % 7 == 0), shafts)).collect();
            let tieup: Vec<Vec<u32>> = (0..treadles).map(|_| pick(3, shafts)).collect();
            let treadling: Vec<Vec<u32>> = (0..picks).map(|_| pick(1 + u32::from(case % 5 == 0), treadles)).collect();
            let plan: Vec<Vec<u32>> = (0..picks).map(|_| pick(3, shafts)).collect();
            let rising = case % 3 != 0;
            let join = |rows: &[Vec<u32>]| -> Vec<String> {
                rows.iter().map(|r| r.iter().map(u32::to_string).collect::<Vec<_>>().join(",")).collect()
            };
            let drop0 = |rows: &[Vec<u32>]| -> Vec<Vec<u32>> {
                rows.iter().map(|r| r.iter().copied().filter(|&v| v > 0).collect()).collect()
            };
            let head = format!(
                "[WIF]\nVersion=1.1\n[WEAVING]\nShafts={shafts}\nTreadles={treadles}\nRising Shed={}\n[WARP]\nThreads={ends}\n[WEFT]\nThreads={picks}\n",
                if rising { "true" } else { "false" }
            );
            let use_plan = case % 4 == 0;
            let text = if use_plan {
                head + &section("THREADING", &join(&threading)) + &section("LIFTPLAN", &join(&plan))
            } else {
                head + &section("THREADING", &join(&threading))
                    + &section("TIEUP", &join(&tieup))
                    + &section("TREADLING", &join(&treadling))
            };
            let d = parse(&text).unwrap_or_else(|e| panic!("case {case}: {e}\n{text}"));
            assert_eq!(d.threading, drop0(&threading), "case {case}");
            assert_eq!(d.rising_shed, rising);
            let want = if use_plan {
                Lifts::Liftplan(drop0(&plan))
            } else {
                Lifts::Treadled { tieup: drop0(&tieup), treadling: drop0(&treadling) }
            };
            assert_eq!(d.lifts, want, "case {case}");
            out.push((format!("random draft {case}"), d));
        }
        out
    }

    #[test]
    fn the_specification_example_reads_whole() {
        let d = parse(SPEC_EXAMPLE).unwrap();
        assert_eq!((d.shafts, d.treadles, d.rising_shed, d.ends(), d.picks()), (4, 4, true, 8, 8));
        assert_eq!(d.threading, (0..8).map(|i| vec![i % 4 + 1]).collect::<Vec<_>>());
        let (dark, light) = ([32; 3], [240; 3]);
        assert_eq!(d.warp.colour, [dark, light, dark, light, dark, light, dark, light]);
        assert_eq!(d.weft.colour, [dark, light, dark, light, dark, light, dark, light]);
        assert_eq!(d.warp.spacing, vec![Some(0.05); 8]);
        assert_eq!(d.weft.thickness, vec![None; 8]);
        assert_eq!(d.warp.units.as_deref(), Some("Inches"));
        // The tie-up and treadling are used, not the lift plan.
        assert!(matches!(d.lifts, Lifts::Treadled { .. }));
        assert_eq!(d.drawdown().to_text(), "##..##..\n.##..##.\n..##..##\n#..##..#\n".repeat(2));
    }

    /// The draft given in full in DESIGN.md, "Weave drafts (WIF)", reads
    /// and weaves as the text says.
    #[test]
    fn the_design_notes_draft_weaves() {
        let design = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/DESIGN.md")).unwrap();
        let section = &design[design.find("## Weave drafts (WIF)").expect("the section")..];
        let start = section.find("```ini\n").expect("an ini block") + "```ini\n".len();
        let text = &section[start..start + section[start..].find("```").unwrap()];
        let d = parse(text).unwrap();
        assert_eq!((d.shafts, d.ends(), d.picks()), (4, 8, 8));
        let (navy, ochre, cream) = ([30, 50, 120], [200, 170, 90], [240, 235, 220]);
        assert_eq!(d.warp.colour, [navy, navy, navy, navy, ochre, ochre, ochre, ochre]);
        assert_eq!(d.weft.colour, vec![cream; 8]);
        let twill = Drawdown::builtin(Pattern::Twill).unwrap();
        let dd = d.drawdown();
        assert_eq!(dd, Drawdown::from_fn(8, 8, |i, j| twill.warp_up(i64::from(i), i64::from(j))).unwrap());
        let params = PatternParams::for_weave(&dd, 256);
        assert_eq!(params.repeats, 8);
        assert!(generate_weave(&dd, &params).is_ok());
    }

    #[test]
    fn drawdowns_are_the_brute_force() {
        let mut drafts: Vec<(String, Draft)> =
            builtin_drafts().into_iter().map(|(_, what, text)| (what.to_string(), parse(&text).unwrap())).collect();
        drafts.extend(random_drafts());
        for (what, text) in lenient_drafts() {
            drafts.push((what.to_string(), parse(&text).unwrap()));
        }
        for (what, d) in &drafts {
            assert_brute_force(d, what);
        }
        assert!(drafts.len() > 200);
    }

    /// The built-in plain, twill and satin are the drafts' drawdowns, and
    /// their maps are the drafts' maps texel for texel.
    #[test]
    fn builtin_weaves_are_wif_drafts() {
        for (p, what, text) in builtin_drafts() {
            let d = parse(&text).unwrap();
            let mut dd = d.drawdown();
            if what == "spec example" {
                // 8×8: two repeats of the 4×4 twill each way.
                assert_eq!(
                    dd.to_text(),
                    Drawdown::from_fn(8, 8, |i, j| dd.warp_up(i64::from(i % 4), i64::from(j % 4))).unwrap().to_text()
                );
                dd = Drawdown::from_fn(4, 4, |i, j| dd.warp_up(i64::from(i), i64::from(j))).unwrap();
            }
            assert_eq!(dd, Drawdown::builtin(p).unwrap(), "{what}:\n{}", dd.to_text());
            let (map, _) = generate_weave(&dd, &PatternParams::default_for(p)).unwrap();
            assert_eq!(map, gen(p), "{what}");
        }
    }

    /// Drafts as real files write them, each read as the plain one is.
    fn lenient_drafts() -> Vec<(&'static str, String)> {
        let base = treadled(4, true, &["1", "2", "3", "4"], &["1,2", "2,3", "3,4", "4,1"], &["1", "2", "3", "4"]);
        vec![
            ("CRLF", base.replace('\n', "\r\n")),
            ("version 1.2", base.replace("Version=1.1", "Version=1.2")),
            ("yes for true", base.replace("Rising Shed=1", "Rising Shed=yes")),
            ("on for true", base.replace("Rising Shed=1", "rising  shed = On")),
            ("no Rising Shed", base.replace("Rising Shed=1\n", "")),
            ("lower case", base.to_lowercase()),
            ("trailing spaces and tabs", base.replace('\n', "  \t\n")),
            ("blank lines and comments", base.replace('\n', "\n\n; a comment\n   ;another\n")),
            ("inline comments", base.replace("Shafts=4", "Shafts=4 ; four").replace("1=1,2", "1 = 1, 2 ;first")),
            (
                "a [CONTENTS] that lies",
                base.replace("[WEAVING]", "[CONTENTS]\nCOLOR TABLE=1\nTHREADING=0\nLIFTPLAN=true\n[WEAVING]"),
            ),
            ("an empty lift plan", base.clone() + "[LIFTPLAN]\n\n"),
            ("a private section", base.clone() + "[PRIVATE FOO BAR]\nno equals sign here\nx=1\n[TEXT]\nTitle=t\n"),
            ("a byte order mark", format!("\u{FEFF}{base}")),
            ("a key given twice alike", base.replace("[THREADING]\n", "[THREADING]\n1=1\n")),
            ("a section given twice", base.clone() + "[THREADING]\n1=1\n"),
            (
                "sparse rows and shaft 0",
                base.replace("2=2\n3=3", "2=0\n3=3").replace("[THREADING]\n1=1", "[THREADING]"),
            ),
        ]
    }

    #[test]
    fn real_files_quirks_are_accepted() {
        let plain = parse(&lenient_drafts()[0].1).unwrap();
        for (what, text) in lenient_drafts() {
            let d = parse(&text).unwrap_or_else(|e| panic!("{what}: {e}"));
            if what.starts_with("sparse") {
                assert_eq!(d.threading, vec![vec![], vec![], vec![3], vec![4]]);
                // Pick 2 is on treadle 0 too: nothing rises.
                assert!(matches!(&d.lifts, Lifts::Treadled { treadling, .. } if treadling[1].is_empty()));
                assert_eq!(d.drawdown().to_text(), "....\n....\n..##\n...#\n", "{what}");
            } else {
                assert_eq!(d, plain, "{what}");
            }
        }
        // ISO-8859-1 text (a title with é as one byte) reads too.
        let mut bytes = b"[TEXT]\nTitle=Caf\xE9\n".to_vec();
        bytes.extend(lenient_drafts()[0].1.as_bytes());
        assert_eq!(Draft::parse(&bytes, Path::new("latin1.wif")).unwrap(), plain);
    }

    #[test]
    fn colours_default_and_scale() {
        // No colours at all: grey warps, off-white wefts.
        let d = parse(&builtin_drafts()[0].2).unwrap();
        assert_eq!(d.warp.colour, vec![DEFAULT_WARP; 2]);
        assert_eq!(d.weft.colour, vec![DEFAULT_WEFT; 2]);
        // A range of 0..=999 scales to 8 bits, rounded; the old
        // `index,R,G,B` form reads its first value; no Entries: the table's
        // largest index.
        let text = builtin_drafts()[0].2.clone()
            + "[COLOR PALETTE]\nRange=0,999\n[COLOR TABLE]\n1=999,0,500\n3=2,998,1\n\
               [WARP]\nColor=3,0,0,0\n[WEFT COLORS]\n2=1\n";
        let d = parse(&text).unwrap();
        assert_eq!(d.warp.colour, vec![[1, 255, 0]; 2]);
        assert_eq!(d.weft.colour, vec![DEFAULT_WEFT, [255, 0, 128]]);
    }

    #[test]
    fn broken_files_are_refused_naming_section_and_key() {
        let base = treadled(8, true, &["1", "2", "3", "4", "5", "6", "7", "8"], &["1", "2"], &["1", "2"]);
        let colours = "[COLOR PALETTE]\nEntries=2\nRange=0,255\n[COLOR TABLE]\n1=0,0,0\n2=255,255,255\n";
        let cases: Vec<(String, &str)> = vec![
            (base.replace("7=7", "7=9"), "draft.wif: [THREADING] 7: shaft 9 is above Shafts = 8"),
            (base.replace("7=7", "7=-1"), "[THREADING] 7: shaft -1 is negative"),
            (base.replace("7=7", "7=x"), "[THREADING] 7: \"x\" is not a list of whole numbers"),
            (base.replace("7=7", "9=7"), "[THREADING] 9: end 9 is not in 1..=8 ([WARP] Threads = 8)"),
            (base.replace("7=7", "seven=7"), "[THREADING] seven: the key is not end number"),
            (base.replace("7=7", "7=7\n7=6"), "[THREADING] 7: given twice, as \"7\" and \"6\""),
            (base.replace("7=7", "7=7\n07=6"), "[THREADING] 7: given twice (also as 07)"),
            (base.replace("7=7", "7 7"), "[THREADING] line"),
            (base.replace("[TIEUP]\n1=1", "[TIEUP]\n1=1,9"), "[TIEUP] 1: shaft 9 is above Shafts = 8"),
            (base.replace("[TIEUP]\n1=1", "[TIEUP]\n3=1"), "[TIEUP] 3: treadle 3 is not in 1..=2"),
            (base.replace("[TREADLING]\n1=1", "[TREADLING]\n1=3"), "[TREADLING] 1: treadle 3 is above Treadles = 2"),
            (base.replace("Treadles=2\n", ""), "[WEAVING] Treadles: missing"),
            (base.replace("Shafts=8", "Shafts=0"), "[WEAVING] Shafts: 0 is not in 1..=4096"),
            (
                base.replace("Shafts=8", "Shafts=99999999999999999999"),
                "[WEAVING] Shafts: \"99999999999999999999\" is not a whole number",
            ),
            (base.replace("Rising Shed=1", "Rising Shed=maybe"), "[WEAVING] Rising Shed: \"maybe\" is not true/false"),
            (base.replace("[WARP]\nThreads=8", "[WARP]\nThreads=5000"), "[WARP] Threads: 5000 is not in 1..=4096"),
            (base.replace("[WEFT]\nThreads=2\n", "[WEFT]\n"), "[WEFT]: missing (it gives Threads)"),
            (base.replace("[WIF]", "[WIF"), "line 1: the section header \"[WIF\" has no ']'"),
            (base.replace("[WIF]\nVersion=1.1", "[WIF]\nVersion=2.0"), "[WIF] Version: \"2.0\" is not a version 1.x"),
            (base.replace("[WIF]", "[TEXT]"), "[WIF]: missing: this is not a WIF file"),
            (base.replace("[THREADING]", "[THREADS]"), "[THREADING]: missing"),
            (base.replace("[TIEUP]", "[TIE UP]"), "[LIFTPLAN]: missing, and no [TIEUP] with [TREADLING]"),
            (base.clone() + "[WARP]\nColor=1\n", "[WARP] Color: colour 1, but the file has no [COLOR TABLE]"),
            (base.clone() + colours + "[WARP COLORS]\n3=7\n", "[WARP COLORS] 3: colour 7 is not in the [COLOR TABLE]"),
            (base.clone() + colours + "[WEFT COLORS]\n3=1\n", "[WEFT COLORS] 3: pick 3 is not in 1..=2"),
            (
                base.clone() + &colours.replace("2=255,255,255", "2=256,0,0"),
                "[COLOR TABLE] 2: 256 is outside the Range 0,255",
            ),
            (base.clone() + &colours.replace("2=255,255,255", "3=1,1,1"), "[COLOR TABLE] 3: colour 3 is not in 1..=2"),
            (base.clone() + &colours.replace("2=255,255,255", "2=1,1"), "[COLOR TABLE] 2: \"1,1\" is not R,G,B"),
            (
                base.clone() + &colours.replace("Range=0,255", "Range=5,5"),
                "[COLOR PALETTE] Range: \"5,5\" is not min,max",
            ),
            (base.clone() + "[WARP SPACING]\n2=-0.1\n", "[WARP SPACING] 2: \"-0.1\" is not a decimal ≥ 0"),
            (base.clone() + "[WEFT]\nThickness=NaN\n", "[WEFT] Thickness: \"NaN\" is not a decimal ≥ 0"),
        ];
        for (text, want) in cases {
            let e = error(&text);
            assert!(e.starts_with("draft.wif: ") && e.contains(want), "expected {want:?} in {e:?}");
            assert!(!e.contains('\n'), "{e}");
        }
        // A control character in a key is not printed as such.
        let e = error(&base.replace("7=7", "7\u{8}=7"));
        assert!(e.contains("[THREADING] 7?: the key is not end number"), "{e}");
    }

    /// Seeded mutation fuzzing of the reader: 3000 damaged copies of two
    /// valid drafts (lines deleted, duplicated, swapped or cut, bytes
    /// flipped, digits changed, junk inserted). None may panic; every
    /// refusal is one line naming the file; every draft accepted has a
    /// drawdown of its thread counts that is the brute force's.
    #[test]
    fn mutated_wif_files_never_panic() {
        let goods = [SPEC_EXAMPLE.replace('\n', "\r\n"), builtin_drafts()[4].2.clone()];
        let path = Path::new("fuzz.wif");
        let mut rng = SplitMix64::new(0x3F1F);
        let (mut accepted, mut refused) = (0, 0);
        for case in 0..3000 {
            let good = &goods[case % 2];
            let at = |rng: &mut SplitMix64, len: usize| (rng.next_u64() % len.max(1) as u64) as usize;
            let mut lines: Vec<String> = good.split_inclusive('\n').map(str::to_owned).collect();
            match case % 7 {
                0 => {
                    lines.remove(at(&mut rng, lines.len()));
                }
                1 => {
                    let i = at(&mut rng, lines.len());
                    lines.insert(at(&mut rng, lines.len()), lines[i].clone());
                }
                2 => {
                    let (i, j) = (at(&mut rng, lines.len()), at(&mut rng, lines.len()));
                    lines.swap(i, j);
                }
                3 => {
                    let i = at(&mut rng, lines.len());
                    let cut = at(&mut rng, lines[i].len());
                    lines[i] = lines[i].chars().take(cut).collect();
                }
                _ => {}
            }
            let mut bytes: Vec<u8> = lines.concat().into_bytes();
            match case % 7 {
                4 => {
                    for _ in 0..1 + rng.next_u64() % 3 {
                        let i = at(&mut rng, bytes.len());
                        bytes[i] ^= 1 << (rng.next_u64() % 8);
                    }
                }
                5 => {
                    let digits: Vec<usize> = (0..bytes.len()).filter(|&i| bytes[i].is_ascii_digit()).collect();
                    let i = digits[at(&mut rng, digits.len())];
                    bytes[i] = b"0123456789-,;=[]"[at(&mut rng, 16)];
                }
                6 => {
                    let i = at(&mut rng, bytes.len());
                    let junk: Vec<u8> = (0..1 + rng.next_u64() % 8).map(|_| rng.next_u64() as u8).collect();
                    bytes.splice(i..i, junk);
                }
                _ => {}
            }
            match Draft::parse(&bytes, path) {
                Err(e) => {
                    refused += 1;
                    let e = e.to_string();
                    assert!(e.starts_with("fuzz.wif: ") && !e.contains('\n'), "case {case}: {e}");
                }
                Ok(d) => {
                    accepted += 1;
                    assert_brute_force(&d, &format!("case {case}"));
                }
            }
        }
        assert!(accepted > 300 && refused > 300, "{accepted} accepted, {refused} refused");
    }
}
