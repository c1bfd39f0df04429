//! What the CLI test suites share: a temp folder that runs the binary, and
//! the checks of a command's outcome. Each suite uses a different subset.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A fresh folder under the system temp dir, removed on drop.
pub struct Tmp(pub PathBuf);

impl Tmp {
    pub fn new(name: &str) -> Self {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("fiberlod-test-{name}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create temp dir");
        Tmp(dir)
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// Runs `fiberlod args…` inside this folder.
    pub fn run(&self, args: &[&str]) -> Output {
        Command::new(env!("CARGO_BIN_EXE_fiberlod"))
            .args(args)
            .current_dir(&self.0)
            .env_remove("RUST_BACKTRACE")
            .output()
            .expect("run fiberlod")
    }
}

impl Drop for Tmp {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A line on the terminal while a long test runs: written to stderr
/// directly, past the test harness's capture of `eprintln!`, so that a
/// suite that takes more than a minute says what it is doing.
pub fn say(msg: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "    {msg}");
}

pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

pub fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Asserts a failure with exactly one `error: ` line on stderr that contains
/// every one of `needles`; returns that line.
pub fn assert_error(out: &Output, args: &[&str], needles: &[&str]) -> String {
    let err = stderr(out);
    assert!(!err.contains("panicked"), "{args:?} panicked:\n{err}");
    assert!(!out.status.success(), "{args:?} succeeded; stderr:\n{err}");
    let line = err.strip_suffix('\n').unwrap_or(&err);
    assert!(!line.contains('\n'), "{args:?}: stderr is not one line:\n{err}");
    assert!(line.starts_with("error: "), "{args:?}: stderr does not start with 'error: ': {line}");
    for n in needles {
        assert!(line.contains(n), "{args:?}: expected {n:?} in: {line}");
    }
    // No cause written twice in a row (`…: No such file (os error 2): No such file (os error 2)`).
    let parts: Vec<&str> = line.split(": ").collect();
    for n in 1..=parts.len() / 2 {
        for w in parts.windows(2 * n) {
            assert!(w[..n] != w[n..], "{args:?}: {:?} is repeated in: {line}", w[..n].join(": "));
        }
    }
    line.to_string()
}

/// Runs a command that must fail; see [`assert_error`].
pub fn fails(tmp: &Tmp, args: &[&str], needles: &[&str]) -> String {
    assert_error(&tmp.run(args), args, needles)
}

/// Runs a command that must succeed, without panicking; returns stdout.
pub fn succeeds(tmp: &Tmp, args: &[&str]) -> Output {
    let out = tmp.run(args);
    let err = stderr(&out);
    assert!(!err.contains("panicked"), "{args:?} panicked:\n{err}");
    assert!(out.status.success(), "{args:?} failed:\n{err}");
    out
}

/// Chromium's path (Debian package `chromium`), or a failure naming the
/// package; `what` says which check needs it.
pub fn chromium(what: &str) -> PathBuf {
    let path = std::env::var_os("PATH").unwrap_or_default();
    for dir in std::env::split_paths(&path) {
        for name in ["chromium", "chromium-browser"] {
            let p = dir.join(name);
            if p.is_file() {
                return p;
            }
        }
    }
    panic!(
        "chromium not found on PATH: {what} needs headless Chromium; install the Debian package `chromium` \
(apt-get install -y chromium; .ci/run installs it when missing)"
    );
}

/// The console lines in a Chromium log (`--enable-logging=stderr`) that
/// report an error: an uncaught exception or a line saying "error".
pub fn console_errors(log: &str) -> Vec<String> {
    log.lines()
        .filter(|l| l.contains("CONSOLE") && (l.contains("Uncaught") || l.to_lowercase().contains("error")))
        .map(String::from)
        .collect()
}

/// `fiberlod args…` started in `tmp` with its standard output and error
/// piped.
fn spawn(tmp: &Tmp, args: &[&str]) -> std::process::Child {
    use std::process::Stdio;
    Command::new(env!("CARGO_BIN_EXE_fiberlod"))
        .args(args)
        .current_dir(&tmp.0)
        .env_remove("RUST_BACKTRACE")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run fiberlod")
}

/// Runs `fiberlod args…` in `tmp` with its standard output a pipe whose
/// reading end is closed before the command starts printing (`… | head
/// -0`).
pub fn run_with_closed_stdout(tmp: &Tmp, args: &[&str]) -> Output {
    let mut child = spawn(tmp, args);
    drop(child.stdout.take());
    child.wait_with_output().expect("wait for fiberlod")
}

/// Runs `fiberlod args…` in `tmp`, killing it after `secs` seconds: `None`
/// when it had to be killed (it hung).
pub fn run_with_timeout(tmp: &Tmp, args: &[&str], secs: u64) -> Option<Output> {
    let mut child = spawn(tmp, args);
    let t0 = std::time::Instant::now();
    while t0.elapsed().as_secs() < secs {
        if child.try_wait().expect("wait").is_some() {
            return Some(child.wait_with_output().expect("output"));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

/// A named pipe at `path` (`mkfifo`).
#[cfg(unix)]
pub fn mkfifo(path: &std::path::Path) {
    let ok = Command::new("mkfifo").arg(path).status().expect("run mkfifo").success();
    assert!(ok, "mkfifo {}", path.display());
}
