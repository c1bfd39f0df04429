//! Fingerprints the sources that decide `fiberlod eval`'s cells — the core,
//! the GPU crate with its shaders, and `src/eval.rs` — as
//! `FIBERLOD_CELLS_DIGEST` (FNV-1a 64 over each file's path and bytes, in
//! path order), so that eval refuses to resume a run that other code began.

use std::path::{Path, PathBuf};

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            collect(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs" || e == "wgsl") {
            out.push(path);
        }
    }
}

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let roots =
        [manifest.join("../fiberlod-core/src"), manifest.join("../fiberlod-gpu/src"), manifest.join("src/eval.rs")];
    let mut files = Vec::new();
    for root in &roots {
        println!("cargo:rerun-if-changed={}", root.display());
        if root.is_dir() {
            collect(root, &mut files);
        } else {
            files.push(root.clone());
        }
    }
    let rel = |p: &Path| p.strip_prefix(&manifest).unwrap_or(p).to_string_lossy().replace('\\', "/");
    files.sort_by_key(|p| rel(p));
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for f in &files {
        let bytes = std::fs::read(f).unwrap_or_default();
        for b in rel(f).bytes().chain([0u8]).chain(bytes) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    println!("cargo:rustc-env=FIBERLOD_CELLS_DIGEST={h:016x}");
}
