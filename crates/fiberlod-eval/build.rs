//! Fingerprints the sources that decide `fiberlod eval`'s cells — the
//! library, the scenes crate, the GPU crate with its shaders, and
//! `src/eval/run.rs`, `spec.rs`, `store.rs`, `src/metrics.rs` and the
//! temporal section's `src/temporal.rs`, `video.rs`, `video_study.rs` — as
//! `FIBERLOD_CELLS_DIGEST` (FNV-1a 64 over each file's path and bytes, in
//! path order), so that eval refuses to resume a run that other code began.

use std::path::{Path, PathBuf};

#[path = "../fiberlod/src/hash.rs"]
#[allow(dead_code)]
mod hash;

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
    let roots = [
        manifest.join("../fiberlod/src"),
        manifest.join("../fiberlod-scene/src"),
        manifest.join("../fiberlod-wgpu/src"),
        manifest.join("src/eval/run.rs"),
        manifest.join("src/eval/spec.rs"),
        manifest.join("src/eval/store.rs"),
        manifest.join("src/metrics.rs"),
        manifest.join("src/temporal.rs"),
        manifest.join("src/video.rs"),
        manifest.join("src/video_study.rs"),
    ];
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
    let mut h = hash::FNV_OFFSET;
    for f in &files {
        h = hash::fnv1a64_extend(h, rel(f).as_bytes());
        h = hash::fnv1a64_extend(h, &[0]);
        h = hash::fnv1a64_extend(h, &std::fs::read(f).unwrap_or_default());
    }
    println!("cargo:rustc-env=FIBERLOD_CELLS_DIGEST={h:016x}");
}
