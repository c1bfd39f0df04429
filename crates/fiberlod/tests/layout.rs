//! The repository's layout, as a specification: it stands alone (no file
//! names a folder outside it, every citation of a section of MATH.md or
//! RESULTS.md and of a heading of DESIGN.md, HISTORY.md, EVALUATION.md or
//! the README resolves to a heading, and every relative Markdown link to a
//! file), its README stays short, and the crates keep their places in the
//! pipeline (the library pulls in no GPU, no ꟻLIP, no command-line or
//! report code; the scenes crate no GPU).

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

/// `text` with each line's indentation and comment marker (`//!`, `///`,
/// `//`, `#`) dropped and every run of white space one space, so that a
/// citation broken across lines, in prose or in a doc comment, reads whole.
fn folded(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let line = line.trim_start();
        let line = ["//!", "///", "//"].iter().find_map(|m| line.strip_prefix(m)).unwrap_or(line);
        out.push_str(line.trim_start_matches('#').trim());
        out.push(' ');
    }
    out.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The Markdown files whose sections are cited by name, and where they are.
const CITED_DOCS: [(&str, &str); 7] = [
    ("DESIGN", "docs/DESIGN.md"),
    ("HISTORY", "docs/HISTORY.md"),
    ("RESULTS", "docs/RESULTS.md"),
    ("EVALUATION", "docs/EVALUATION.md"),
    ("ENGINES", "docs/ENGINES.md"),
    ("VIEWER", "docs/VIEWER.md"),
    ("README", "README.md"),
];

/// A citation of a section: by its quoted title or by its number.
#[derive(Debug, PartialEq)]
enum Cite {
    Title(String),
    Number(String),
}

/// Every citation in folded `text` of a section of one of [`CITED_DOCS`],
/// as the repository writes them: `DESIGN.md, "Title"`, `DESIGN.md
/// "Title"`, `DESIGN "Title"`, `` `docs/DESIGN.md` ("Title") ``,
/// `[DESIGN.md](DESIGN.md) "Title"`, and `RESULTS §2.1`, `RESULTS.md §6`,
/// `(RESULTS §3–5)` (a range cites both ends).
fn citations(text: &str) -> Vec<(&'static str, Cite)> {
    let number = |s: &str| -> String {
        let n: String = s.chars().take_while(|c| c.is_ascii_digit() || *c == '.').collect();
        n.trim_end_matches('.').to_string()
    };
    let mut out = Vec::new();
    for (name, _) in CITED_DOCS {
        for (i, _) in text.match_indices(name) {
            if text[..i].chars().next_back().is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue;
            }
            let rest = &text[i + name.len()..];
            let rest = rest.strip_prefix(".md").unwrap_or(rest);
            let after = rest.trim_start_matches([' ', '`', ',', '(', ')']);
            let separated = after.len() < rest.len();
            if let Some(title) = after.strip_prefix('"').filter(|_| separated) {
                if let Some(end) = title.find('"').filter(|&e| e > 0 && e < 120) {
                    out.push((name, Cite::Title(title[..end].to_string())));
                }
            } else if let Some(num) = after.strip_prefix('§') {
                let first = number(num);
                if first.is_empty() {
                    continue;
                }
                if let Some(end) = num[first.len()..].strip_prefix('–').map(number).filter(|e| !e.is_empty()) {
                    out.push((name, Cite::Number(end)));
                }
                out.push((name, Cite::Number(first)));
            }
        }
    }
    out
}

/// Whether a heading is the one `title` names: the heading starts with it,
/// and what follows (if anything) is not a letter or digit, so
/// "The viewer" names "The viewer (`fiberlod view`) — `crates/fiberlod-view`".
fn heading_named(heading: &str, title: &str) -> bool {
    heading.strip_prefix(title).is_some_and(|rest| !rest.starts_with(|c: char| c.is_alphanumeric()))
}

#[test]
fn every_cited_section_of_design_history_results_and_readme_exists() {
    let docs: Vec<(&str, Vec<String>, Vec<String>)> = CITED_DOCS
        .iter()
        .map(|(name, path)| {
            let (numbers, titles) = headings(&std::fs::read_to_string(root().join(path)).unwrap());
            (*name, numbers, titles.iter().map(|t| folded(t)).collect())
        })
        .collect();
    let mut cited = 0;
    let mut broken = Vec::new();
    // This file's own examples of the forms cite nothing.
    for (path, text) in all_sources().into_iter().filter(|(p, _)| !p.ends_with("tests/layout.rs")) {
        for (name, cite) in citations(&folded(&text)) {
            let (_, numbers, titles) = docs.iter().find(|(n, _, _)| *n == name).unwrap();
            cited += 1;
            match cite {
                Cite::Title(title) if !titles.iter().any(|h| heading_named(h, &title)) => {
                    broken.push(format!("{}: {name} has no section \"{title}\"", path.display()))
                }
                Cite::Number(n) if !numbers.contains(&n) => {
                    broken.push(format!("{}: {name} §{n} is not a numbered section of it", path.display()))
                }
                _ => {}
            }
        }
    }
    assert!(broken.is_empty(), "citations that resolve to no heading:\n{}", broken.join("\n"));
    assert!(cited > 60, "only {cited} citations of DESIGN, HISTORY, RESULTS and the README found");
}

#[test]
fn citations_are_read_as_the_repository_writes_them() {
    let t = |s: &str| citations(&folded(s));
    let title = |n: &'static str, s: &str| (n, Cite::Title(s.to_string()));
    assert_eq!(
        t("(docs/DESIGN.md, \"How many\n    /// nodes B3 needs\")"),
        [title("DESIGN", "How many nodes B3 needs")]
    );
    assert_eq!(t("`docs/DESIGN.md` (\"The viewer\")"), [title("DESIGN", "The viewer")]);
    assert_eq!(
        t("[DESIGN.md](DESIGN.md) \"Export and the WebGPU page\""),
        [title("DESIGN", "Export and the WebGPU page")]
    );
    assert_eq!(t("DESIGN \"Seven lobe-conditioned nodes\""), [title("DESIGN", "Seven lobe-conditioned nodes")]);
    assert_eq!(t("# cost (README, \"Checking a\n# hardware GPU\")."), [title("README", "Checking a hardware GPU")]);
    assert_eq!(
        t("(RESULTS\n§6's rows; docs/RESULTS.md §3–5)"),
        [
            ("RESULTS", Cite::Number("6".into())),
            ("RESULTS", Cite::Number("5".into())),
            ("RESULTS", Cite::Number("3".into()))
        ]
    );
    // A file name in code, not a citation.
    assert!(t("for f in [\"README.md\", \"manifest.json\"] {}").is_empty());
    assert!(t("the export's DIR/README.md.").is_empty());
    assert!(heading_named("The viewer (`fiberlod view`) — `crates/fiberlod-view`", "The viewer"));
    assert!(!heading_named("The viewers", "The viewer"));
}

/// GitHub's anchor for a heading: lower case, letters, digits, `-` and `_`
/// kept, spaces made `-`, the rest dropped.
fn anchor(heading: &str) -> String {
    heading
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

#[test]
fn every_relative_link_in_the_readme_and_docs_resolves() {
    let mut files = vec![root().join("README.md")];
    for entry in std::fs::read_dir(root().join("docs")).unwrap().flatten() {
        if entry.path().extension().is_some_and(|e| e == "md") {
            files.push(entry.path());
        }
    }
    let mut links = 0;
    let mut broken = Vec::new();
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        // Code blocks hold shell and code, not links.
        let prose: String = text.split("```").step_by(2).collect::<Vec<_>>().join("\n");
        for (i, _) in prose.match_indices("](") {
            let target = &prose[i + 2..];
            let Some(end) = target.find(')') else { continue };
            let target = target[..end].split_whitespace().next().unwrap_or("");
            if target.is_empty() || target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            links += 1;
            let (path, fragment) = target.split_once('#').unwrap_or((target, ""));
            let linked = if path.is_empty() { file.clone() } else { file.parent().unwrap().join(path) };
            if !linked.exists() {
                broken.push(format!("{}: the link ({target}) names no file", file.display()));
            } else if !fragment.is_empty() && linked.extension().is_some_and(|e| e == "md") {
                let (_, titles) = headings(&std::fs::read_to_string(&linked).unwrap());
                if !titles.iter().any(|h| anchor(h) == fragment) {
                    broken.push(format!("{}: the link ({target}) names no heading of its file", file.display()));
                }
            }
        }
    }
    assert!(broken.is_empty(), "links that resolve to nothing:\n{}", broken.join("\n"));
    assert!(links > 40, "only {links} relative links found");
}

#[test]
fn readme_is_short_enough_for_a_newcomer() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let n = readme.chars().count();
    assert!(
        n <= 15_000,
        "README.md has {n} characters, over 15,000: move detail to docs/ (DESIGN, RESULTS, ENGINES, VIEWER …) and link it"
    );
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
