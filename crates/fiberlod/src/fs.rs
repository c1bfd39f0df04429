//! Files written whole or not at all, and files read only when they are
//! regular files of a bounded size.
//!
//! Every output of the library goes through [`write_atomic`]: the bytes go
//! to a temporary file beside the target, which is renamed into place once
//! complete, so a failed or killed write leaves either the old file or
//! none, never a truncated one. Every input goes through [`read_regular`],
//! which refuses directories, devices and pipes (a symlink to `/dev/zero`
//! would otherwise be read until memory runs out) and files larger than the
//! caller's bound.

use crate::{Error, Result};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The temporary file of an atomic write to `path`: hidden, beside it, and
/// unique to this process and write.
fn temp_path(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}-{n}", std::process::id()))
}

/// Writes `bytes` to `path` through a temporary file beside it, renamed
/// into place when complete. On any error the temporary file is removed and
/// `path` is left as it was. Does not create missing folders.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temp_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// [`write_atomic`] of what `write` writes, streamed through a buffer so
/// that a large output is never held whole in memory.
pub fn write_atomic_with(path: &Path, write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<()> {
    let tmp = temp_path(path);
    let result = (|| {
        let f = std::fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
        write(&mut w)?;
        let f = w.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// Several outputs written together, all or none: each is staged in a
/// temporary file beside its target, and [`Batch::commit`] renames them all
/// into place. A batch dropped without a commit (an error on the way)
/// removes what it staged, so no output of a failed command is left.
#[derive(Default)]
pub struct Batch {
    staged: Vec<(PathBuf, PathBuf)>,
}

impl Batch {
    /// An empty batch.
    pub fn new() -> Batch {
        Batch::default()
    }

    /// Stages `bytes` for `path` (written now, to a temporary file). A
    /// folder in the target's place is refused here, before anything moves.
    pub fn stage(&mut self, path: &Path, bytes: &[u8]) -> Result<()> {
        if path.is_dir() {
            let e = std::io::Error::new(std::io::ErrorKind::IsADirectory, "Is a directory");
            return Err(Error::io(path, e));
        }
        let tmp = temp_path(path);
        let result = (|| {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(bytes)?;
            f.sync_all()
        })();
        match result {
            Ok(()) => {
                self.staged.push((tmp, path.to_path_buf()));
                Ok(())
            }
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                Err(Error::io(path, e))
            }
        }
    }

    /// Renames every staged file into place. If one rename fails, the
    /// files already renamed are removed again, so that the batch's outputs
    /// exist all together or not at all.
    pub fn commit(mut self) -> Result<()> {
        let staged = std::mem::take(&mut self.staged);
        let mut placed: Vec<&Path> = Vec::new();
        for (i, (tmp, path)) in staged.iter().enumerate() {
            if let Err(e) = std::fs::rename(tmp, path) {
                for p in placed {
                    let _ = std::fs::remove_file(p);
                }
                for (t, _) in &staged[i..] {
                    let _ = std::fs::remove_file(t);
                }
                return Err(Error::io(path, e));
            }
            placed.push(path);
        }
        Ok(())
    }
}

impl Drop for Batch {
    fn drop(&mut self) {
        for (tmp, _) in &self.staged {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

/// Reads a regular file of at most `max_len` bytes whole. Anything else
/// (a directory, a device, a pipe, a larger file) is refused with an error
/// that names the path and says what it is.
pub fn read_regular(path: &Path, max_len: u64) -> Result<Vec<u8>> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    check_regular(path, &meta)?;
    if meta.len() > max_len {
        return Err(Error::format(path, format!("the file has {} bytes, more than the {max_len} allowed", meta.len())));
    }
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut out = Vec::with_capacity(meta.len() as usize);
    // Read one byte past the bound, so a file that grows meanwhile is caught.
    Read::by_ref(&mut f).take(max_len + 1).read_to_end(&mut out).map_err(|e| Error::io(path, e))?;
    if out.len() as u64 > max_len {
        return Err(Error::format(path, format!("the file grew past the {max_len} bytes allowed while being read")));
    }
    Ok(out)
}

/// Refuses anything but a regular file, saying what `path` is.
pub fn check_regular(path: &Path, meta: &std::fs::Metadata) -> Result<()> {
    if meta.is_file() {
        return Ok(());
    }
    if meta.is_dir() {
        let e = std::io::Error::new(std::io::ErrorKind::IsADirectory, "Is a directory");
        return Err(Error::io(path, e));
    }
    let what = if meta.is_dir() {
        "a folder"
    } else {
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt;
            let t = meta.file_type();
            if t.is_char_device() {
                "a character device"
            } else if t.is_block_device() {
                "a block device"
            } else if t.is_fifo() {
                "a pipe"
            } else if t.is_socket() {
                "a socket"
            } else {
                "not a regular file"
            }
        }
        #[cfg(not(unix))]
        {
            "not a regular file"
        }
    };
    Err(Error::format(path, format!("is {what}, not a regular file")))
}

/// The largest input file any reader accepts: 4 GiB.
pub const MAX_INPUT: u64 = 4 << 30;

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("fiberlod-fs-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn atomic_writes_replace_whole_or_leave_the_old_file() {
        let d = dir("atomic");
        let p = d.join("a.bin");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second");
        // A write into a missing folder fails naming the target, and leaves nothing.
        let missing = d.join("no/such/folder/b.bin");
        let e = write_atomic(&missing, b"x").unwrap_err().to_string();
        assert!(e.contains("no/such/folder/b.bin"), "{e}");
        // No temporary files are left behind.
        let names: Vec<String> =
            std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        assert_eq!(names, ["a.bin"]);
        std::fs::remove_dir_all(&d).ok();
    }

    /// A batch writes all its files, or, dropped before its commit, none.
    #[test]
    fn batches_commit_all_or_nothing() {
        let d = dir("batch");
        let (a, b) = (d.join("a.exr"), d.join("a.png"));
        let mut batch = Batch::new();
        batch.stage(&a, b"exr").unwrap();
        assert!(batch.stage(&d.join("missing/a.png"), b"png").is_err());
        drop(batch);
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0, "a failed batch leaves nothing");
        let mut batch = Batch::new();
        batch.stage(&a, b"exr").unwrap();
        batch.stage(&b, b"png").unwrap();
        assert!(!a.exists(), "nothing appears before the commit");
        batch.commit().unwrap();
        assert_eq!((std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap()), (b"exr".to_vec(), b"png".to_vec()));
        // A rename that fails (a folder appears at the second target after
        // staging) takes the first output back out.
        let (c, e) = (d.join("c.exr"), d.join("c.png"));
        let mut batch = Batch::new();
        batch.stage(&c, b"exr").unwrap();
        batch.stage(&e, b"png").unwrap();
        std::fs::create_dir(&e).unwrap();
        std::fs::write(e.join("keep"), b"x").unwrap();
        assert!(batch.commit().is_err());
        assert!(!c.exists(), "a failed commit leaves none of its outputs");
        std::fs::remove_dir_all(&d).ok();
    }

    #[test]
    fn only_bounded_regular_files_are_read() {
        let d = dir("regular");
        let p = d.join("a.bin");
        std::fs::write(&p, [7u8; 100]).unwrap();
        assert_eq!(read_regular(&p, 100).unwrap().len(), 100);
        let e = read_regular(&p, 99).unwrap_err().to_string();
        assert!(e.contains("100 bytes") && e.contains("a.bin"), "{e}");
        let e = read_regular(&d, 100).unwrap_err().to_string();
        assert!(e.contains("Is a directory"), "{e}");
        #[cfg(unix)]
        {
            let link = d.join("zero.flbake");
            std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
            let e = read_regular(&link, MAX_INPUT).unwrap_err().to_string();
            assert!(e.contains("zero.flbake") && e.contains("character device"), "{e}");
        }
        std::fs::remove_dir_all(&d).ok();
    }
}
