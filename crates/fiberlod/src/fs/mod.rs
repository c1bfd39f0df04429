//! Files written whole or not at all, and files read only when they are
//! regular files of a bounded size.
//!
//! Every output of the library goes through [`write_atomic`] (or
//! [`write_atomic_with`], [`Batch`]): the bytes go to a temporary file
//! beside the target, which is renamed into place once complete, so a
//! failed or killed write leaves either the old file or none, never a
//! truncated one. A target that exists and is not a regular file is never
//! replaced: a character device (`/dev/null`, `/dev/stdout`, a terminal)
//! or a pipe that a process reads is written directly, and anything else
//! (a folder, a block device, a socket, a pipe nobody reads, which would
//! hang) is refused naming what it is. A symbolic link to a regular file
//! keeps its link: the file it names is replaced.
//!
//! Every input goes through [`read_regular`] (or [`read_text`]), which
//! refuses directories, devices and pipes (a symlink to `/dev/zero` would
//! otherwise be read until memory runs out, a FIFO would hang) and files
//! larger than the caller's bound.
//!
//! Output folders are [`folder`]'s: staged, listed, and replaced only when
//! every file in them is fiberlod's.

pub mod folder;

pub use folder::{check_replaceable, StagedFolder};

use crate::{Error, Result};
use std::fs::File;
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

/// Where the bytes for `path` go.
enum Target {
    /// A temporary file renamed over this path (the path itself, or the
    /// file a symbolic link names).
    Rename(PathBuf),
    /// An existing character device or read pipe, opened for writing.
    Direct(File),
}

/// What kind of thing `meta` describes, in words.
fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    if meta.is_dir() {
        return "a folder";
    }
    if meta.is_file() {
        return "a regular file";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = meta.file_type();
        if t.is_char_device() {
            return "a character device";
        } else if t.is_block_device() {
            return "a block device";
        } else if t.is_fifo() {
            return "a pipe";
        } else if t.is_socket() {
            return "a socket";
        }
    }
    "not a regular file"
}

/// How the output `path` is written: see the module's documentation.
fn target(path: &Path) -> Result<Target> {
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        // Absent, or a dangling link: a new file.
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Target::Rename(path.to_path_buf())),
        Err(e) => return Err(Error::io(path, e)),
    };
    if meta.is_file() {
        let is_link = std::fs::symlink_metadata(path).map(|m| m.file_type().is_symlink()).unwrap_or(false);
        let real = if is_link { std::fs::canonicalize(path).map_err(|e| Error::io(path, e))? } else { path.into() };
        return Ok(Target::Rename(real));
    }
    if meta.is_dir() {
        let e = std::io::Error::new(std::io::ErrorKind::IsADirectory, "Is a directory");
        return Err(Error::io(path, e));
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
        let t = meta.file_type();
        if t.is_char_device() {
            let f = std::fs::OpenOptions::new().write(true).open(path).map_err(|e| Error::io(path, e))?;
            return Ok(Target::Direct(f));
        }
        if t.is_fifo() {
            // Opened without blocking, so that a pipe nobody reads is an
            // error (ENXIO) rather than a wait for ever; then blocking again
            // for the writes.
            let f =
                std::fs::OpenOptions::new().write(true).custom_flags(libc::O_NONBLOCK).open(path).map_err(
                    |e| match e.raw_os_error() {
                        Some(libc::ENXIO) => Error::format(path, "is a pipe that no process is reading"),
                        _ => Error::io(path, e),
                    },
                )?;
            use std::os::fd::AsRawFd;
            let fd = f.as_raw_fd();
            // SAFETY: `fd` is an open descriptor owned by `f` for the
            // duration of both calls; F_GETFL/F_SETFL take no pointers.
            let ok = unsafe {
                let flags = libc::fcntl(fd, libc::F_GETFL);
                flags >= 0 && libc::fcntl(fd, libc::F_SETFL, flags & !libc::O_NONBLOCK) >= 0
            };
            if !ok {
                return Err(Error::io(path, std::io::Error::last_os_error()));
            }
            return Ok(Target::Direct(f));
        }
    }
    Err(Error::format(
        path,
        format!(
            "is {}: fiberlod writes regular files, character devices and pipes, and does not replace this",
            kind_of(&meta)
        ),
    ))
}

/// Writes `bytes` to `path` through a temporary file beside it, renamed
/// into place when complete. On any error the temporary file is removed and
/// `path` is left as it was. Does not create missing folders. A character
/// device or a read pipe at `path` is written directly (see the module).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// [`write_atomic`] of what `write` writes, streamed through a buffer so
/// that a large output is never held whole in memory.
pub fn write_atomic_with(path: &Path, write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<()> {
    let real = match target(path)? {
        Target::Rename(real) => real,
        Target::Direct(f) => {
            let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
            return write(&mut w).and_then(|()| w.flush()).map_err(|e| Error::io(path, e));
        }
    };
    let tmp = temp_path(&real);
    let result = (|| {
        let f = File::create(&tmp)?;
        let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
        write(&mut w)?;
        let f = w.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        std::fs::rename(&tmp, &real)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// One output of a [`Batch`].
enum Staged {
    /// A temporary file and the path it is renamed to.
    File { tmp: PathBuf, path: PathBuf },
    /// A character device or pipe, written at the commit.
    Direct { file: File, path: PathBuf, bytes: Vec<u8> },
}

/// Several outputs written together, all or none: each is staged in a
/// temporary file beside its target, and [`Batch::commit`] renames them all
/// into place. A batch dropped without a commit (an error on the way)
/// removes what it staged, so no output of a failed command is left.
/// Targets that are character devices or pipes are written at the commit,
/// after the renames.
#[derive(Default)]
pub struct Batch {
    staged: Vec<Staged>,
}

impl Batch {
    /// An empty batch.
    pub fn new() -> Batch {
        Batch::default()
    }

    /// Stages `bytes` for `path` (written now, to a temporary file). A
    /// folder or another target that cannot be written is refused here,
    /// before anything moves.
    pub fn stage(&mut self, path: &Path, bytes: &[u8]) -> Result<()> {
        let real = match target(path)? {
            Target::Rename(real) => real,
            Target::Direct(file) => {
                self.staged.push(Staged::Direct { file, path: path.into(), bytes: bytes.to_vec() });
                return Ok(());
            }
        };
        let tmp = temp_path(&real);
        let result = (|| {
            let mut f = File::create(&tmp)?;
            f.write_all(bytes)?;
            f.sync_all()
        })();
        match result {
            Ok(()) => {
                self.staged.push(Staged::File { tmp, path: real });
                Ok(())
            }
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                Err(Error::io(path, e))
            }
        }
    }

    /// Renames every staged file into place, then writes the direct
    /// targets. If one step fails, the files already renamed are removed
    /// again, so that the batch's outputs exist all together or not at all.
    pub fn commit(mut self) -> Result<()> {
        let (mut pairs, mut direct) = (Vec::new(), Vec::new());
        for s in std::mem::take(&mut self.staged) {
            match s {
                Staged::File { tmp, path } => pairs.push((tmp, path)),
                Staged::Direct { file, path, bytes } => direct.push((file, path, bytes)),
            }
        }
        let mut placed: Vec<&Path> = Vec::new();
        let undo = |placed: &[&Path], rest: &[(PathBuf, PathBuf)]| {
            for p in placed {
                let _ = std::fs::remove_file(p);
            }
            for (t, _) in rest {
                let _ = std::fs::remove_file(t);
            }
        };
        for (i, (tmp, path)) in pairs.iter().enumerate() {
            if let Err(e) = std::fs::rename(tmp, path) {
                undo(&placed, &pairs[i..]);
                return Err(Error::io(path, e));
            }
            placed.push(path);
        }
        for (mut file, path, bytes) in direct {
            if let Err(e) = file.write_all(&bytes).and_then(|()| file.flush()) {
                undo(&placed, &[]);
                return Err(Error::io(path, e));
            }
        }
        Ok(())
    }
}

impl Drop for Batch {
    fn drop(&mut self) {
        for s in &self.staged {
            if let Staged::File { tmp, .. } = s {
                let _ = std::fs::remove_file(tmp);
            }
        }
    }
}

/// Reads a regular file of at most `max_len` bytes whole. Anything else
/// (a directory, a device, a pipe, a larger file) is refused with an error
/// that names the path and says what it is.
pub fn read_regular(path: &Path, max_len: u64) -> Result<Vec<u8>> {
    let (mut f, len) = open_regular(path, max_len)?;
    let mut out = Vec::with_capacity(len as usize);
    // Read one byte past the bound, so a file that grows meanwhile is caught.
    Read::by_ref(&mut f).take(max_len + 1).read_to_end(&mut out).map_err(|e| Error::io(path, e))?;
    if out.len() as u64 > max_len {
        return Err(Error::format(path, format!("the file grew past the {max_len} bytes allowed while being read")));
    }
    Ok(out)
}

/// Opens a regular file of at most `max_len` bytes for reading, and says
/// how long it is; refuses anything else as [`read_regular`] does. For
/// readers that stream; they must still read no more than `max_len`.
pub fn open_regular(path: &Path, max_len: u64) -> Result<(File, u64)> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    check_regular(path, &meta)?;
    if meta.len() > max_len {
        return Err(Error::format(
            path,
            format!("the file has {} bytes, more than the {} allowed", meta.len(), describe_bytes(max_len)),
        ));
    }
    let f = File::open(path).map_err(|e| Error::io(path, e))?;
    Ok((f, meta.len()))
}

/// [`read_regular`] of a UTF-8 text file; a file that is not UTF-8 is
/// refused naming the byte where it stops being text.
pub fn read_text(path: &Path, max_len: u64) -> Result<String> {
    String::from_utf8(read_regular(path, max_len)?)
        .map_err(|e| Error::format(path, format!("is not UTF-8 text (byte {} is not)", e.utf8_error().valid_up_to())))
}

/// `n` bytes in words: "1.5 GiB", "94 MiB", "100 bytes".
pub fn describe_bytes(n: u64) -> String {
    if n >= 1 << 30 {
        format!("{:.1} GiB", n as f64 / (1u64 << 30) as f64)
    } else if n >= 1 << 20 {
        format!("{:.0} MiB", n as f64 / (1u64 << 20) as f64)
    } else {
        format!("{n} bytes")
    }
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
    Err(Error::format(path, format!("is {}, not a regular file", kind_of(meta))))
}

/// Whether process `pid` runs. On Unix a signal-0 `kill` asks the system;
/// elsewhere every process counts as running, so nothing of another run is
/// taken for stale.
pub fn process_alive(pid: u32) -> bool {
    #[cfg(unix)]
    {
        let Ok(pid) = libc::pid_t::try_from(pid) else { return false };
        // SAFETY: signal 0 sends nothing; it only checks that `pid` exists.
        let r = unsafe { libc::kill(pid, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// The largest input file any reader accepts: 4 GiB.
pub const MAX_INPUT: u64 = 4 << 30;

/// The largest text input (a scene, a script, a camera path, a manifest,
/// a folder's listing): 64 MiB.
pub const MAX_TEXT: u64 = 64 << 20;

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

    /// A target that exists and is not a regular file is never replaced:
    /// a pipe with a reader and a character device are written directly, a
    /// pipe nobody reads is refused at once (no hang), a socket or folder is
    /// refused; each stays what it was. A link to a regular file stays a
    /// link and its file gets the bytes.
    #[cfg(unix)]
    #[test]
    fn special_targets_are_written_directly_or_refused_never_replaced() {
        use std::os::unix::fs::FileTypeExt;
        let d = dir("special");
        let fifo = d.join("out.flbake");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let is_fifo = |p: &Path| std::fs::symlink_metadata(p).unwrap().file_type().is_fifo();
        // Nobody reads: refused, the pipe stays.
        let e = write_atomic(&fifo, b"bytes").unwrap_err().to_string();
        assert!(e.contains("out.flbake") && e.contains("no process is reading"), "{e}");
        let mut batch = Batch::new();
        assert!(batch.stage(&fifo, b"x").unwrap_err().to_string().contains("no process is reading"));
        drop(batch);
        assert!(is_fifo(&fifo), "the pipe was replaced");
        // A reader: the bytes go through the pipe, and it stays a pipe.
        for how in ["write_atomic", "write_atomic_with", "batch"] {
            let f2 = fifo.clone();
            let reader = std::thread::spawn(move || std::fs::read(&f2).unwrap());
            // Wait until the reader has the pipe open (a write end opened
            // before then would see no reader).
            let mut tries = 0;
            let result = loop {
                let r = match how {
                    "write_atomic" => write_atomic(&fifo, b"through the pipe"),
                    "write_atomic_with" => write_atomic_with(&fifo, |w| w.write_all(b"through the pipe")),
                    _ => {
                        let mut b = Batch::new();
                        b.stage(&fifo, b"through the pipe").and_then(|()| b.commit())
                    }
                };
                match r {
                    Err(e) if e.to_string().contains("no process is reading") && tries < 500 => {
                        tries += 1;
                        std::thread::sleep(std::time::Duration::from_millis(10));
                    }
                    r => break r,
                }
            };
            result.unwrap();
            assert_eq!(reader.join().unwrap(), b"through the pipe", "{how}");
            assert!(is_fifo(&fifo), "{how} replaced the pipe");
        }
        // A character device is written, not replaced.
        write_atomic(Path::new("/dev/null"), b"discarded").unwrap();
        assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
        let e = write_atomic(Path::new("/dev/full"), b"x").unwrap_err().to_string();
        assert!(e.starts_with("/dev/full: ") && e.contains("space"), "{e}");
        // A socket and a folder are refused.
        let sock = d.join("s.exr");
        let _listener = std::os::unix::net::UnixListener::bind(&sock).unwrap();
        let e = write_atomic(&sock, b"x").unwrap_err().to_string();
        assert!(e.contains("s.exr") && e.contains("is a socket"), "{e}");
        assert!(std::fs::symlink_metadata(&sock).unwrap().file_type().is_socket());
        assert!(write_atomic(&d, b"x").unwrap_err().to_string().contains("Is a directory"));
        // A link to a regular file: the file is replaced, the link stays.
        let real = d.join("real.json");
        std::fs::write(&real, b"old").unwrap();
        let link = d.join("link.json");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        write_atomic(&link, b"new").unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read(&real).unwrap(), b"new");
        std::fs::remove_dir_all(&d).ok();
    }

    /// Text inputs are bounded regular files of UTF-8; a FIFO is refused at
    /// once rather than waited on.
    #[cfg(unix)]
    #[test]
    fn text_inputs_are_bounded_utf8_regular_files() {
        let d = dir("text");
        let p = d.join("scene.toml");
        std::fs::write(&p, "a = 1\n").unwrap();
        assert_eq!(read_text(&p, MAX_TEXT).unwrap(), "a = 1\n");
        std::fs::write(&p, [b'a', 0xff, b'b']).unwrap();
        let e = read_text(&p, MAX_TEXT).unwrap_err().to_string();
        assert!(e.contains("scene.toml") && e.contains("byte 1"), "{e}");
        let fifo = d.join("pipe.toml");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = read_text(&fifo, MAX_TEXT).unwrap_err().to_string();
        assert!(e.contains("pipe.toml") && e.contains("is a pipe"), "{e}");
        let e = read_regular(Path::new("/dev/urandom"), MAX_INPUT).unwrap_err().to_string();
        assert!(e.contains("character device"), "{e}");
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
