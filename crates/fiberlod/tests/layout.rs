//! The repository's layout, as a specification: it stands alone (no file
//! names a folder outside it, and every citation of a section of MATH.md or
//! a heading of EVALUATION.md resolves to a heading in `docs/`), and the
//! crates keep their places in the pipeline (the library pulls in no GPU,
//! no ꟻLIP, no command-line or report code; the scenes crate no GPU).

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap()
}

/// Every text file the repository tracks that code or docs live in.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let p = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') && name != ".ci" || name == "target" || name == "fiberlod-out" {
            continue;
        }
        if p.is_dir() {
            sources(&p, out);
        } else if ["rs", "wgsl", "md", "toml", "sh", "js", "html", "py", "pyi", "yml"]
            .iter()
            .any(|e| p.extension().is_some_and(|x| x == *e))
            || p.file_name().is_some_and(|n| n == "run")
        {
            out.push(p);
        }
    }
}

fn all_sources() -> Vec<(PathBuf, String)> {
    let mut files = Vec::new();
    sources(&root(), &mut files);
    files.into_iter().map(|p| (p.clone(), std::fs::read_to_string(&p).unwrap_or_default())).collect()
}

/// The section numbers (`2`, `2.1`, …) of a Markdown file's headings that
/// start with one, and every heading's text.
fn headings(md: &str) -> (Vec<String>, Vec<String>) {
    let mut numbers = Vec::new();
    let mut titles = Vec::new();
    for line in md.lines().filter(|l| l.starts_with('#')) {
        let title = line.trim_start_matches('#').trim();
        titles.push(title.to_string());
        let num: String = title.chars().take_while(|c| c.is_ascii_digit() || *c == '.').collect();
        let num = num.trim_end_matches('.');
        if !num.is_empty() {
            numbers.push(num.to_string());
        }
    }
    (numbers, titles)
}

#[test]
fn no_file_names_a_folder_outside_the_repository() {
    // The design notes the project started from lived in a sibling folder;
    // nothing may depend on it.
    let needle = ["shared", "/design"].concat();
    let parent = ["../", "shared"].concat();
    for (path, text) in all_sources() {
        assert!(
            !text.contains(&needle) && !text.contains(&parent),
            "{} names the design notes' folder",
            path.display()
        );
    }
}

#[test]
fn every_citation_resolves_to_a_section_of_docs() {
    let docs = root().join("docs");
    let (math, _) = headings(&std::fs::read_to_string(docs.join("MATH.md")).unwrap());
    let (_, eval) = headings(&std::fs::read_to_string(docs.join("EVALUATION.md")).unwrap());
    let mut cited = 0;
    for (path, text) in all_sources() {
        for marker in ["MATH.md §", "MATH §"] {
            for (i, _) in text.match_indices(marker) {
                let rest = &text[i + marker.len()..];
                let num: String = rest.chars().take_while(|c| c.is_ascii_digit() || *c == '.').collect();
                let num = num.trim_end_matches('.');
                if num.is_empty() {
                    continue;
                }
                cited += 1;
                assert!(
                    math.iter().any(|h| h == num),
                    "{}: MATH.md §{num} is not a section of docs/MATH.md",
                    path.display()
                );
                // A range "§5–6" cites its end too.
                if let Some(end) = rest[num.len()..].strip_prefix('–') {
                    let end: String = end.chars().take_while(|c| c.is_ascii_digit() || *c == '.').collect();
                    let end = end.trim_end_matches('.');
                    assert!(math.iter().any(|h| h == end), "{}: MATH.md §{end} is not a section", path.display());
                }
            }
        }
        for (i, _) in text.match_indices("EVALUATION.md, \"") {
            let rest = &text[i + "EVALUATION.md, \"".len()..];
            let title = &rest[..rest.find('"').unwrap_or(0)];
            cited += 1;
            assert!(eval.iter().any(|h| h == title), "{}: EVALUATION.md has no section \"{title}\"", path.display());
        }
    }
    assert!(cited > 50, "only {cited} citations found");
}

/// The crates' dependencies keep each one to its stage.
#[test]
fn crates_depend_only_on_their_stages() {
    let manifest = |c: &str| std::fs::read_to_string(root().join("crates").join(c).join("Cargo.toml")).unwrap();
    let deps = |text: &str| -> Vec<String> {
        let mut out = Vec::new();
        let mut in_deps = false;
        for line in text.lines() {
            if line.starts_with('[') {
                in_deps = line == "[dependencies]";
                continue;
            }
            if in_deps {
                if let Some((name, _)) = line.split_once('=') {
                    out.push(name.trim().to_string());
                }
            }
        }
        out
    };
    let lib = deps(&manifest("fiberlod"));
    for banned in ["nv-flip", "wgpu", "indicatif", "clap", "anyhow", "serde_json", "fiberlod-eval"] {
        assert!(!lib.iter().any(|d| d == banned), "the library depends on {banned}");
    }
    let scene = deps(&manifest("fiberlod-scene"));
    for banned in ["wgpu", "nv-flip", "fiberlod-wgpu", "fiberlod-eval"] {
        assert!(!scene.iter().any(|d| d == banned), "fiberlod-scene depends on {banned}");
    }
    let gpu = deps(&manifest("fiberlod-wgpu"));
    for banned in ["nv-flip", "fiberlod-eval", "indicatif"] {
        assert!(!gpu.iter().any(|d| d == banned), "fiberlod-wgpu depends on {banned}");
    }
}
