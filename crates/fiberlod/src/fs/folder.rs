//! Output folders written whole or not at all, and replaced only when
//! every file in them is fiberlod's.
//!
//! A [`StagedFolder`] is filled beside its target (`.NAME.partial-PID`)
//! and renamed into place by [`StagedFolder::commit`], which first writes
//! [`LISTING`]: every file's size and FNV-1a hash. An existing target is
//! replaced only when it is empty, or when every file in it is listed
//! there unchanged ([`check_replaceable`]); a folder holding anything else
//! (a user's `index.html`, an edited file, a link) is refused untouched,
//! naming one such file. The current folder and those above it are never
//! targets: replacing them would take the user's files with them.
//!
//! A staging folder left by a killed process is removed by the next run
//! that stages the same target, once its process is gone.
//!
//! What it cannot do: tell a file written by another fiberlod from the same
//! bytes written by a user (the hash is FNV-1a, which catches accidents,
//! not forgeries); folders written before [`LISTING`] existed are refused.

use super::{kind_of, process_alive};
use crate::hash::{fnv1a64_extend, FNV_OFFSET};
use crate::{Error, Result};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Component, Path, PathBuf};

/// The file in each output folder listing what fiberlod wrote there.
pub const LISTING: &str = "fiberlod-files.txt";

/// `(bytes, FNV-1a 64)` of each file under a folder, by relative path with
/// `/` separators.
type Files = BTreeMap<String, (u64, u64)>;

/// The size and FNV-1a 64 hash of a regular file, streamed.
fn fingerprint(path: &Path) -> std::io::Result<(u64, u64)> {
    let mut f = std::fs::File::open(path)?;
    let (mut h, mut n) = (FNV_OFFSET, 0u64);
    let mut buf = vec![0u8; 1 << 20];
    loop {
        match f.read(&mut buf)? {
            0 => return Ok((n, h)),
            k => {
                h = fnv1a64_extend(h, &buf[..k]);
                n += k as u64;
            }
        }
    }
}

/// What stands at a relative path inside a folder, as [`walk`] finds it.
enum Entry {
    File(u64, u64),
    /// A link, device, pipe or socket: never fiberlod's.
    Other(&'static str),
}

/// Every file under `dir` (not following links), by relative path.
fn walk(dir: &Path) -> Result<BTreeMap<String, Entry>> {
    fn go(root: &Path, rel: &str, out: &mut BTreeMap<String, Entry>) -> Result<()> {
        let here = if rel.is_empty() { root.to_path_buf() } else { root.join(rel) };
        let mut names: Vec<_> = std::fs::read_dir(&here)
            .map_err(|e| Error::io(&here, e))?
            .map(|e| e.map(|e| e.file_name()))
            .collect::<std::io::Result<_>>()
            .map_err(|e| Error::io(&here, e))?;
        names.sort();
        for name in names {
            let name = name.to_string_lossy();
            let r = if rel.is_empty() { name.to_string() } else { format!("{rel}/{name}") };
            let p = root.join(&r);
            let meta = std::fs::symlink_metadata(&p).map_err(|e| Error::io(&p, e))?;
            if meta.file_type().is_symlink() {
                out.insert(r, Entry::Other("a symbolic link"));
            } else if meta.is_dir() {
                go(root, &r, out)?;
            } else if meta.is_file() {
                let (n, h) = fingerprint(&p).map_err(|e| Error::io(&p, e))?;
                out.insert(r, Entry::File(n, h));
            } else {
                out.insert(r, Entry::Other(kind_of(&meta)));
            }
        }
        Ok(())
    }
    let mut out = BTreeMap::new();
    go(dir, "", &mut out)?;
    Ok(out)
}

/// [`LISTING`]'s text for `files`: two comment lines, then one line per
/// file, `BYTES HASH PATH`.
fn listing_text(files: &Files, what: &str) -> String {
    let mut s = format!(
        "# The files {what} wrote into this folder: size in bytes, FNV-1a 64 hash, path.\n\
         # fiberlod replaces this folder only while every file in it is listed here unchanged.\n"
    );
    for (path, (n, h)) in files {
        s += &format!("{n} {h:016x} {path}\n");
    }
    s
}

/// The files a [`LISTING`] names; `None` for text that is not one.
fn parse_listing(text: &str) -> Option<Files> {
    let mut out = Files::new();
    for line in text.lines().filter(|l| !l.starts_with('#') && !l.is_empty()) {
        let mut parts = line.splitn(3, ' ');
        let n = parts.next()?.parse().ok()?;
        let h = u64::from_str_radix(parts.next()?, 16).ok()?;
        out.insert(parts.next()?.to_string(), (n, h));
    }
    Some(out)
}

/// Whether `path` is the current folder or one of its ancestors (or names
/// one through `.` or `..`).
fn holds_the_current_folder(path: &Path) -> bool {
    if matches!(path.components().next_back(), None | Some(Component::CurDir | Component::ParentDir)) {
        return true;
    }
    let (Ok(real), Ok(cwd)) = (std::fs::canonicalize(path), std::env::current_dir().and_then(std::fs::canonicalize))
    else {
        return false;
    };
    cwd.starts_with(&real)
}

/// Refuses an output folder that must not be replaced: the current folder
/// or one above it, something that is not a folder, or a folder holding a
/// file fiberlod did not write there (see the module). An absent or empty
/// folder may be written.
pub fn check_replaceable(out: &Path) -> Result<()> {
    if holds_the_current_folder(out) {
        return Err(Error::format(
            out,
            "is the current folder or one above it: an output folder is replaced whole, so name a folder of its own \
(e.g. -o out)",
        ));
    }
    let meta = match std::fs::metadata(out) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(Error::io(out, e)),
    };
    if !meta.is_dir() {
        return Err(Error::format(out, format!("exists and is {}, not a folder", kind_of(&meta))));
    }
    let found = walk(out)?;
    if found.is_empty() {
        // Empty, or empty folders only: nothing to lose.
        return Ok(());
    }
    let refuse = |rel: &str, why: String| {
        Err(Error::format(
            out,
            format!(
                "holds {rel}, {why}; fiberlod replaces a folder only when every file in it is one it wrote there (listed \
unchanged in {LISTING}): choose another folder, or move {rel} out of this one"
            ),
        ))
    };
    let listed = match found.get(LISTING) {
        Some(Entry::File(..)) => {
            let text = super::read_text(&out.join(LISTING), super::MAX_TEXT)?;
            parse_listing(&text).ok_or_else(|| Error::format(out.join(LISTING), "is not a list of fiberlod's files"))?
        }
        _ => {
            let first = found.keys().next().cloned().unwrap_or_default();
            let more = found.len().saturating_sub(1);
            let more = if more > 0 { format!(" (and {more} more)") } else { String::new() };
            return Err(Error::format(
                out,
                format!(
                    "holds {first}{more} and no {LISTING}, so it is not a folder fiberlod wrote, and fiberlod replaces only \
its own: choose another folder, or empty this one"
                ),
            ));
        }
    };
    for (rel, entry) in &found {
        if rel == LISTING {
            continue;
        }
        match (entry, listed.get(rel)) {
            (Entry::Other(kind), _) => return refuse(rel, format!("{kind} that fiberlod did not write")),
            (Entry::File(..), None) => return refuse(rel, "which fiberlod did not write there".into()),
            (Entry::File(n, h), Some(&(ln, lh))) if (*n, *h) != (ln, lh) => {
                return refuse(rel, "which was changed since fiberlod wrote it".into())
            }
            _ => {}
        }
    }
    Ok(())
}

/// An output folder staged beside its target: see the module.
pub struct StagedFolder {
    dir: PathBuf,
    out: PathBuf,
    what: String,
    committed: bool,
}

impl StagedFolder {
    /// Checks that `out` may be replaced ([`check_replaceable`]), creates
    /// its parent, removes the staging folders that killed runs left for
    /// it, and makes an empty staging folder. `what` names the writer in
    /// the listing (`fiberlod export`).
    pub fn new(out: &Path, what: &str) -> Result<StagedFolder> {
        check_replaceable(out)?;
        let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
        let parent = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        remove_dead_staging(parent, &name);
        let dir = parent.join(format!(".{name}.partial-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir(&dir).map_err(|e| Error::io(&dir, e))?;
        Ok(StagedFolder { dir, out: out.to_path_buf(), what: what.into(), committed: false })
    }

    /// The staging folder, for writers that make files there themselves
    /// (an encoder's MP4).
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Makes folder `rel` (and its parents) in the staging folder.
    pub fn mkdir(&self, rel: &Path) -> Result<()> {
        let p = self.dir.join(rel);
        std::fs::create_dir_all(&p).map_err(|e| Error::io(&p, e))
    }

    /// Writes file `rel` of the staging folder, making its folders.
    pub fn write(&self, rel: &Path, bytes: &[u8]) -> Result<()> {
        let p = self.dir.join(rel);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        }
        std::fs::write(&p, bytes).map_err(|e| Error::io(&p, e))
    }

    /// Writes [`LISTING`], checks the target again (it may have changed
    /// while the folder was staged), moves an earlier output aside, renames
    /// the staging folder into its place and removes the earlier one. On
    /// an error the target is as it was.
    pub fn commit(mut self) -> Result<()> {
        let mut files = Files::new();
        for (rel, entry) in walk(&self.dir)? {
            match entry {
                Entry::File(n, h) => {
                    files.insert(rel, (n, h));
                }
                Entry::Other(kind) => {
                    return Err(Error::format(self.dir.join(&rel), format!("is {kind}; an output folder holds files")))
                }
            }
        }
        let listing = self.dir.join(LISTING);
        std::fs::write(&listing, listing_text(&files, &self.what)).map_err(|e| Error::io(&listing, e))?;
        check_replaceable(&self.out)?;
        let target = std::fs::canonicalize(&self.out).unwrap_or_else(|_| self.out.clone());
        let name = self.out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let old = self.dir.with_file_name(format!(".{name}.old-{}", std::process::id()));
        let had = target.exists();
        if had {
            std::fs::rename(&target, &old).map_err(|e| Error::io(&self.out, e))?;
        }
        if let Err(e) = std::fs::rename(&self.dir, &target) {
            if had {
                let _ = std::fs::rename(&old, &target);
            }
            return Err(Error::io(&self.out, e));
        }
        self.committed = true;
        if had {
            let _ = std::fs::remove_dir_all(&old);
        }
        Ok(())
    }
}

impl Drop for StagedFolder {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// Removes `.NAME.partial-PID` and `.NAME.old-PID` folders in `parent`
/// whose process is gone: what a killed run left.
fn remove_dead_staging(parent: &Path, name: &str) {
    let Ok(entries) = std::fs::read_dir(parent) else { return };
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        let pid = [".partial-", ".old-"]
            .iter()
            .find_map(|tag| file.strip_prefix(&format!(".{name}{tag}")).and_then(|p| p.parse::<u32>().ok()));
        if let Some(pid) = pid {
            if pid != std::process::id() && !process_alive(pid) {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("fiberlod-folder-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn stage(out: &Path, files: &[(&str, &str)]) -> Result<()> {
        let s = StagedFolder::new(out, "fiberlod test")?;
        for (rel, text) in files {
            s.write(Path::new(rel), text.as_bytes())?;
        }
        s.commit()
    }

    fn names(d: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    /// A folder is written whole with its listing, and replaced by the next
    /// run while every file in it is one that was listed, unchanged.
    #[test]
    fn own_folders_are_written_listed_and_replaced() {
        let d = dir("own");
        let out = d.join("export");
        stage(&out, &[("manifest.json", "{}"), ("shaders/a.wgsl", "fn f() {}")]).unwrap();
        assert_eq!(names(&out), ["fiberlod-files.txt", "manifest.json", "shaders"]);
        let listing = std::fs::read_to_string(out.join(LISTING)).unwrap();
        assert!(listing.contains("fiberlod test") && listing.contains(" shaders/a.wgsl\n"), "{listing}");
        stage(&out, &[("manifest.json", "{\"v\": 2}")]).unwrap();
        assert_eq!(names(&out), ["fiberlod-files.txt", "manifest.json"]);
        assert_eq!(names(&d), ["export"], "no staging folder is left");
        std::fs::remove_dir_all(&d).ok();
    }

    /// Anything fiberlod did not write is refused untouched, naming one such
    /// file: a foreign file beside an earlier output (the export used to
    /// delete a user's `index.html` beside a `manifest.json`), an edited
    /// file, a link, a folder without a listing.
    #[test]
    fn folders_with_foreign_files_are_refused_untouched() {
        let d = dir("foreign");
        let out = d.join("site");
        stage(&out, &[("manifest.json", "{}")]).unwrap();
        std::fs::create_dir_all(out.join("src")).unwrap();
        std::fs::write(out.join("src/app.js"), "user code").unwrap();
        let e = stage(&out, &[("manifest.json", "{}")]).unwrap_err().to_string();
        assert!(e.contains("site: holds src/app.js, which fiberlod did not write there"), "{e}");
        assert_eq!(std::fs::read_to_string(out.join("src/app.js")).unwrap(), "user code");
        std::fs::remove_dir_all(out.join("src")).unwrap();
        std::fs::write(out.join("manifest.json"), "{\"edited\": true}").unwrap();
        let e = stage(&out, &[("manifest.json", "{}")]).unwrap_err().to_string();
        assert!(e.contains("holds manifest.json, which was changed since fiberlod wrote it"), "{e}");
        #[cfg(unix)]
        {
            std::fs::write(out.join("manifest.json"), "{}").unwrap();
            std::os::unix::fs::symlink("/etc/hostname", out.join("link")).unwrap();
            let e = stage(&out, &[("manifest.json", "{}")]).unwrap_err().to_string();
            assert!(e.contains("holds link, a symbolic link that fiberlod did not write"), "{e}");
        }
        let mine = d.join("mine");
        std::fs::create_dir_all(&mine).unwrap();
        std::fs::write(mine.join("manifest.json"), "{}").unwrap();
        std::fs::write(mine.join("index.html"), "<html>").unwrap();
        let e = stage(&mine, &[("manifest.json", "{}")]).unwrap_err().to_string();
        assert!(e.contains("mine: holds index.html (and 1 more) and no fiberlod-files.txt"), "{e}");
        assert_eq!(names(&mine), ["index.html", "manifest.json"]);
        let file = d.join("file");
        std::fs::write(&file, "x").unwrap();
        assert!(stage(&file, &[]).unwrap_err().to_string().contains("is a regular file, not a folder"));
        assert!(names(&d).iter().all(|n| !n.contains("partial")), "{:?}", names(&d));
        std::fs::remove_dir_all(&d).ok();
    }

    /// The current folder and its ancestors are never targets, by `.`,
    /// `..`, a path ending in them, or their own names.
    #[test]
    fn the_current_folder_and_its_ancestors_are_refused() {
        let cwd = std::env::current_dir().unwrap();
        for p in [Path::new("."), Path::new(".."), Path::new("a/.."), Path::new("./"), &cwd, cwd.parent().unwrap()] {
            let e = check_replaceable(p).unwrap_err().to_string();
            assert!(e.contains("is the current folder or one above it"), "{}: {e}", p.display());
        }
        assert!(check_replaceable(&cwd.join("no-such-folder-here")).is_ok());
    }

    /// A staging folder whose process is gone is removed by the next run
    /// for the same target; one of a running process is left alone.
    #[test]
    fn dead_staging_folders_are_removed() {
        let d = dir("dead");
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        for n in [format!(".out.partial-{dead}"), format!(".out.old-{dead}"), ".out.partial-1".into()] {
            std::fs::create_dir_all(d.join(&n).join("frames")).unwrap();
        }
        std::fs::create_dir_all(d.join(format!(".other.partial-{dead}"))).unwrap();
        stage(&d.join("out"), &[("a.txt", "a")]).unwrap();
        // pid 1 runs; another target's staging is not this run's to clear.
        assert_eq!(
            names(&d),
            [".other.partial-".to_string() + &dead.to_string(), ".out.partial-1".into(), "out".into()]
        );
        std::fs::remove_dir_all(&d).ok();
    }
}
