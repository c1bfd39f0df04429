//! Where a run's records live on disk, and how they are written and read:
//! every file whole or not at all, so that an interrupted run resumes.

use super::spec::{EvalSpec, Group};
use crate::output::{create_dir, write_file};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A group's reference: `cells/<group>_reference.json` beside its images.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RefRecord {
    pub id: String,
    pub kind: String,
    pub spp: u32,
    pub seed: u64,
    pub kernel: String,
    /// The one exposure of every PNG and ꟻLIP comparison of the group.
    pub exposure: f32,
    pub stderr_mean: f64,
    pub noise_rel_mse: f64,
    /// Fraction of pixels the cloth covers in the reference.
    pub coverage: f64,
    pub seconds: f64,
}

/// The seed of one group's reference jitter: the run's seed mixed with the
/// group id, so groups are independent and a resumed run draws the same samples.
pub fn reference_seed(seed: u64, group_id: &str) -> u64 {
    seed ^ fiberlod::hash::fnv1a64(group_id.as_bytes())
}

/// Where a run's files go.
pub struct Layout {
    pub dir: PathBuf,
}

impl Layout {
    pub fn cells(&self) -> PathBuf {
        self.dir.join("cells")
    }
    pub fn images(&self) -> PathBuf {
        self.dir.join("images")
    }
    pub fn cell_json(&self, id: &str) -> PathBuf {
        self.cells().join(format!("{id}.json"))
    }
    pub fn ref_json(&self, g: &Group) -> PathBuf {
        self.cells().join(format!("{}_reference.json", g.id()))
    }
    pub fn ref_mip_json(&self, g: &Group) -> PathBuf {
        self.cells().join(format!("{}_reference_mip.json", g.id()))
    }
    pub fn image(&self, stem: &str, ext: &str) -> PathBuf {
        self.images().join(format!("{stem}.{ext}"))
    }
}

/// Writes through a temporary file and a rename, so a record exists only
/// once it is complete.
pub(super) fn write_atomic(path: &Path, contents: &str) -> Result<(), String> {
    write_file(path, contents)
}

/// The lock of a run's folder: `DIR/.lock` holds the pid of the process
/// that writes into it, and is removed when that process's run ends. A
/// second run on the same folder is refused, naming the holder; a lock
/// whose process is gone (killed) is taken over.
pub struct FolderLock {
    path: PathBuf,
}

impl FolderLock {
    /// Takes the lock of `dir`, which must exist.
    pub fn acquire(dir: &Path) -> Result<FolderLock, String> {
        use std::io::Write;
        let path = dir.join(".lock");
        for _ in 0..2 {
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    write!(f, "{}", std::process::id()).map_err(|e| format!("{}: {e}", path.display()))?;
                    return Ok(FolderLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = fiberlod::fs::read_text(&path, 64).ok().and_then(|s| s.trim().parse::<u32>().ok());
                    match holder {
                        Some(pid) if fiberlod::fs::process_alive(pid) => {
                            return Err(format!(
                                "{}: another fiberlod eval (pid {pid}) is writing into this folder; wait for it to \
finish, or remove {} if that process is gone",
                                dir.display(),
                                path.display()
                            ))
                        }
                        // Its process is gone: a stale lock.
                        _ => std::fs::remove_file(&path).map_err(|e| format!("{}: {e}", path.display()))?,
                    }
                }
                Err(e) => return Err(format!("{}: cannot lock the folder: {e}", path.display())),
            }
        }
        Err(format!("{}: cannot take the folder's lock", path.display()))
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

pub(super) fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Option<T> {
    serde_json::from_str(&fiberlod::fs::read_text(path, fiberlod::fs::MAX_TEXT).ok()?).ok()
}

/// Checks `params.json` against `spec`: a new folder gets one; a folder
/// from another run is refused unless `fresh`, which clears it first.
pub(super) fn prepare_folder(spec: &EvalSpec, lay: &Layout, fresh: bool) -> Result<FolderLock, String> {
    let dir = &lay.dir;
    create_dir(dir).map_err(|e| format!("-o {}: {e}", dir.display()))?;
    let lock = FolderLock::acquire(dir)?;
    let params = dir.join("params.json");
    if fresh {
        for sub in ["cells", "images", "sheets", "plots", "temporal"] {
            let p = dir.join(sub);
            if p.exists() {
                std::fs::remove_dir_all(&p).map_err(|e| format!("--fresh: {}: {e}", p.display()))?;
            }
        }
        for f in ["params.json", "results.json", "results.csv", "results.md", "index.html"] {
            let _ = std::fs::remove_file(dir.join(f));
        }
    } else if params.exists() {
        let text = fiberlod::fs::read_text(&params, fiberlod::fs::MAX_TEXT).map_err(|e| e.to_string())?;
        let old: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| format!("{}: not a parameter record: {e}", params.display()))?;
        let new = serde_json::to_value(spec).map_err(|e| e.to_string())?;
        let diff = spec_diff(&old, &new);
        if !diff.is_empty() {
            return Err(format!(
                "{}: this folder holds a run with other parameters ({}); rerun with --fresh to discard it, or choose \
another -o",
                params.display(),
                diff.join("; ")
            ));
        }
    }
    for sub in [lay.cells(), lay.images()] {
        create_dir(&sub).map_err(|e| format!("-o {}: {e}", dir.display()))?;
    }
    let json = serde_json::to_string_pretty(spec).map_err(|e| e.to_string())?;
    write_file(&params, json).map_err(|e| format!("-o {}: {e}", dir.display()))?;
    Ok(lock)
}

/// `field: old → new` for every top-level field that differs.
pub fn spec_diff(old: &serde_json::Value, new: &serde_json::Value) -> Vec<String> {
    let (Some(o), Some(n)) = (old.as_object(), new.as_object()) else {
        return vec!["not a parameter record".into()];
    };
    let mut keys: Vec<&String> = o.keys().chain(n.keys()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .filter(|k| o.get(*k) != n.get(*k))
        .map(|k| {
            let show = |v: Option<&serde_json::Value>| v.map_or("(none)".to_string(), |v| v.to_string());
            let why = if k == "code_digest" { " (other code computed its cells)" } else { "" };
            format!("{k}: {} → {}{why}", show(o.get(k)), show(n.get(k)))
        })
        .collect()
}
