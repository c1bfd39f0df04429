//! End-to-end tests of `fiberlod eval`: a sweep sized for a test, its resume and
//! refusal of changed parameters, determinism, bad input, and the HTML
//! report checked in headless Chromium (Debian package `chromium`).

mod common;

use common::{fails, say, succeeds, Tmp};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn results(dir: &Path) -> serde_json::Value {
    let p = dir.join("results.json");
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).unwrap()
}

fn rows(dir: &Path) -> Vec<serde_json::Value> {
    results(dir)["rows"].as_array().expect("rows").clone()
}

/// The summary value of `(scene, lighting, level, method)`: the geometric
/// mean of relative MSE over the matching rows.
fn geomean(rows: &[serde_json::Value], scene: &str, lighting: &str, level: f64, method: &str) -> f64 {
    let v: Vec<f64> = rows
        .iter()
        .filter(|r| r["scene"] == scene && r["lighting"] == lighting && r["level"] == level && r["method"] == method)
        .map(|r| r["rel_mse"].as_f64().unwrap().max(1e-30).ln())
        .collect();
    assert!(!v.is_empty(), "no rows for {scene} {lighting} {level} {method}");
    (v.iter().sum::<f64>() / v.len() as f64).exp()
}

/// Runs headless Chromium on `page` with `args`, killing it after `limit`.
/// Its output goes to files beside the profile (a dumped DOM of several
/// megabytes would fill a pipe that is read only at the end).
fn run_chromium(profile: &Path, page: &Path, args: &[&str], limit: Duration) -> Output {
    run_chromium_url(profile, &format!("file://{}", page.display()), args, limit)
}

/// [`run_chromium`] on any URL (a page with a `#fragment`).
fn run_chromium_url(profile: &Path, url: &str, args: &[&str], limit: Duration) -> Output {
    let (so, se) = (profile.with_extension("stdout"), profile.with_extension("stderr"));
    let file = |p: &Path| std::fs::File::create(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let mut child = Command::new(common::chromium("the HTML report check"))
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run"])
        .arg("--virtual-time-budget=10000")
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .arg(url)
        .stdout(Stdio::from(file(&so)))
        .stderr(Stdio::from(file(&se)))
        .spawn()
        .expect("start chromium");
    let t0 = Instant::now();
    let read = |p: &Path| std::fs::read(p).unwrap_or_default();
    loop {
        if let Some(status) = child.try_wait().expect("wait for chromium") {
            return Output { status, stdout: read(&so), stderr: read(&se) };
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish within {limit:?}: {}", text(&read(&se)));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// What the page reported: its status marker from the DOM after load, and
/// every console line Chromium logged that looks like an error.
fn page_check(profile: &Path, page: &Path) -> (String, Vec<String>) {
    let out =
        run_chromium(profile, page, &["--dump-dom", "--enable-logging=stderr", "--v=0"], Duration::from_secs(120));
    let dom = text(&out.stdout);
    let status = dom
        .split("id=\"fl-status\"")
        .nth(1)
        .and_then(|s| s.split("data-status=\"").nth(1))
        .and_then(|s| s.split('"').next())
        .unwrap_or("(no status marker in the DOM)")
        .to_string();
    (status, common::console_errors(&text(&out.stderr)))
}

/// Luminance standard deviation and distinct colours of a screenshot.
fn screenshot_stats(png: &Path) -> (f64, usize) {
    let img = image::open(png).unwrap_or_else(|e| panic!("{}: {e}", png.display())).into_rgb8();
    let lum: Vec<f64> =
        img.pixels().map(|p| 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64).collect();
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    let var = lum.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / lum.len() as f64;
    let mut colours: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    colours.sort();
    colours.dedup();
    (var.sqrt(), colours.len())
}

/// The test sweep: every cell recorded with its images; the report's files;
/// vmf ahead of toksvig and moments on plane-ortho; a rerun recomputes
/// nothing and changes nothing; changed parameters are refused; and the
/// HTML page loads in Chromium without errors and draws something.
/// A sweep sized for a test: every scene, both lightings and every method,
/// at tiny sizes (144 cells, about a minute on two cores). The quick run
/// (`--quick`, 276 cells at 128×96) is `.ci/run`'s.
const SWEEP: &[&str] = &[
    "eval",
    "--configs",
    "F1,B1",
    "--lods",
    "0,3",
    "--distances",
    "1,2",
    "--size",
    "48x36",
    "--spp",
    "32",
    "--frames",
    "1",
    "--temporal-frames",
    "3",
    "--temporal-size",
    "32x18",
    "--temporal-spp",
    "8",
    "-o",
    "eval",
];

#[test]
fn eval_report_resume_and_browser_check() {
    let tmp = Tmp::new("sweep");
    let dir = tmp.path("eval");
    let t0 = Instant::now();
    say("eval: the test sweep (144 cells on every scene), its report and the browser check…");
    let out = succeeds(&tmp, SWEEP);
    say(&format!("eval: the sweep took {:.1} s", t0.elapsed().as_secs_f64()));
    let so = text(&out.stdout);
    // 2 configurations × 2 LoDs + 5 scenes × 2 lightings × 2 distances, × 5
    // methods and separate.
    assert!(so.contains("24 groups × 6 methods = 144 cells, 0 already recorded, 144 to compute"), "{so}");
    let rs = rows(&dir);
    assert_eq!(rs.len(), 144);
    for r in &rs {
        let id = r["id"].as_str().unwrap();
        for f in [format!("{id}.exr"), format!("{id}.png"), format!("{id}_flip.png")] {
            assert!(dir.join("images").join(&f).is_file(), "missing images/{f}");
        }
        assert!(r["rel_mse"].as_f64().unwrap().is_finite() && r["mse"].as_f64().unwrap() >= 0.0, "{r}");
        let flip = r["flip"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&flip), "{r}");
        assert!(r["frame_ms"].as_f64().unwrap() > 0.0 && !r["device"].as_str().unwrap().is_empty(), "{r}");
        let mesh = r["scene"] != "plane-ortho";
        assert_eq!(r["ref_spp"], if mesh { 32 } else { 0 }, "{r}");
        assert_eq!(r["ref_stderr"].as_f64().unwrap() > 0.0, mesh, "{r}");
        // The mesh scenes also score against the MIP-kernel reference.
        assert_eq!(r["rel_mse_mip"].as_f64().is_some_and(f64::is_finite), mesh, "{r}");
        // And carry the group's floors: ꟻLIP of the reference's noise, and
        // the MIP footprint (the mip reference against the pixel one).
        for k in ["ref_flip_floor", "footprint_flip"] {
            assert_eq!(r[k].as_f64().is_some_and(|v| (0.0..=1.0).contains(&v)), mesh, "{k}: {r}");
        }
        assert_eq!(r["footprint_rel_mse"].as_f64().is_some_and(|v| v.is_finite() && v > 0.0), mesh, "{r}");
    }
    assert_eq!(results(&dir)["meta"]["spec"]["msaa"], 4, "eval's default on the mesh scenes");
    assert_eq!(results(&dir)["meta"]["spec"]["anisotropy"], 16, "eval's default on the perspective scenes");
    // The real-time setting by default: one frame-aware shading point per
    // pixel, scored against a mip reference drawn at 4 × 4 points.
    let spec = &results(&dir)["meta"]["spec"];
    assert_eq!((spec["ssaa"].as_u64(), spec["mip_ssaa"].as_u64()), (Some(1), Some(4)), "{spec}");
    assert_eq!(spec["frame_aware"], true, "{spec}");
    let mip_rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("cells/dress_back_d1_reference_mip.json")).unwrap())
            .unwrap();
    assert_eq!(
        (mip_rec["kernel"].as_str(), mip_rec["spp"].as_u64()),
        (Some("mip at 4×4 points"), Some(32)),
        "{mip_rec}"
    );
    let meta = &results(&dir)["meta"];
    assert_eq!(meta["seed"], 1);
    assert!(meta["command"].as_str().unwrap().contains("eval --configs F1,B1"));
    for f in ["results.csv", "results.md", "index.html", "params.json"] {
        assert!(dir.join(f).is_file(), "missing {f}");
    }
    let csv = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 145);
    assert!(csv
        .starts_with("id,scene,pattern,lighting,config,level_kind,level,method,mse,rel_mse,rel_mse_mip,flip,frame_ms"));
    assert!(csv.lines().next().unwrap().ends_with(",ref_flip_floor,footprint_rel_mse,footprint_flip"));
    let md = std::fs::read_to_string(dir.join("results.md")).unwrap();
    assert!(md.contains("### dress, back: relative MSE") && md.contains("## Every cell"));
    assert!(md.contains("### dress, back: relative MSE against the MIP-kernel reference"));
    // The coloured scenes have the separate baseline in their tables.
    assert!(md.contains("### shot-silk, back: relative MSE") && md.contains("| separate / vmf |"), "{md}");
    assert!(rs.iter().any(|r| r["scene"] == "tartan" && r["method"] == "separate"));
    for scene in ["plane-ortho", "plane-persp", "dress", "tablecloth", "shot-silk", "tartan"] {
        for l in ["front", "back"] {
            for ext in ["svg", "png"] {
                assert!(dir.join(format!("plots/relmse_{scene}_{l}.{ext}")).is_file(), "plot {scene} {l} {ext}");
            }
        }
    }
    // The temporal section: dress and plane-persp × front, back × dolly, orbit.
    assert!(md.contains("## Temporal stability") && md.contains("### dress_back_dolly"), "{md}");
    let runs = std::fs::read_dir(dir.join("temporal")).unwrap().count();
    assert_eq!(runs, 8, "temporal runs");
    let t: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("temporal/plane-persp_front_orbit/temporal.json")).unwrap(),
    )
    .unwrap();
    assert_eq!((t["frames"].as_u64(), t["reference_spp"].as_u64(), t["msaa"].as_u64()), (Some(3), Some(8), Some(4)));
    // The reference, five methods, four stochastic baselines, and one more
    // at each equal cost the run measured (lavapipe's frame time, ACO's
    // throughput) that is not among them.
    let costs = t["equal_cost"].as_array().unwrap();
    assert_eq!(costs.len(), 2, "{:?}", t["equal_cost_notes"]);
    let mut extra: Vec<u64> =
        costs.iter().map(|c| c["spp"].as_u64().unwrap()).filter(|n| ![1, 4, 16, 64].contains(n)).collect();
    extra.dedup();
    assert_eq!(
        t["sequences"].as_array().unwrap().len(),
        1 + 5 + 4 + extra.len(),
        "reference, five methods, stochastic"
    );
    assert!(md.contains("At equal cost: vmf at one shading point"), "the temporal section's equal-cost table");
    let sheets = std::fs::read_dir(dir.join("sheets")).unwrap().count();
    assert_eq!(sheets, 2 + 5 * 2, "one sheet per plane-ortho configuration and per mesh scene × lighting");
    // The filtering claim on plane-ortho, with margin for the test's sizes.
    for l in ["front", "back"] {
        for lod in [3.0] {
            let v = geomean(&rs, "plane-ortho", l, lod, "vmf");
            for b in ["toksvig", "moments"] {
                let x = geomean(&rs, "plane-ortho", l, lod, b);
                assert!(x > 10.0 * v, "plane-ortho {l} LoD {lod}: {b} {x:.2e} vs vmf {v:.2e}");
            }
        }
    }

    // Resume: nothing left to compute, the same rows.
    let t1 = Instant::now();
    let again = succeeds(&tmp, SWEEP);
    assert!(text(&again.stdout).contains("144 already recorded, 0 to compute"), "{}", text(&again.stdout));
    assert!(!text(&again.stdout).contains("GPU:"), "a finished run needs no device");
    assert_eq!(rows(&dir), rs);
    eprintln!("resumed (nothing to do) in {:.1} s", t1.elapsed().as_secs_f64());
    // Other parameters into the same folder are refused, naming what changed.
    let mut other = SWEEP.to_vec();
    let spp = other.iter().position(|a| *a == "32").unwrap();
    other[spp] = "16";
    fails(&tmp, &other, &["params.json", "spp: 32 → 16", "--fresh"]);
    assert_eq!(rows(&dir), rs, "a refused run leaves the records alone");
    // So is a folder that other code began (its params.json's digest differs).
    let params = std::fs::read_to_string(dir.join("params.json")).unwrap();
    let digest = results(&dir)["meta"]["spec"]["code_digest"].as_str().unwrap().to_string();
    assert_eq!(digest.len(), 16, "{digest}");
    std::fs::write(dir.join("params.json"), params.replace(&digest, "0123456789abcdef")).unwrap();
    fails(&tmp, SWEEP, &["code_digest", "other code", "--fresh"]);
    std::fs::write(dir.join("params.json"), params).unwrap();

    // The page in Chromium.
    let page = dir.join("index.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.contains("data:image/png;base64,") && html.contains("<svg"), "small pages embed their images");
    say("eval: the page in headless Chromium…");
    let (status, console) = page_check(&tmp.path("profile"), &page);
    assert_eq!(status, "ok", "the page reported errors; console: {console:?}");
    assert!(console.is_empty(), "console errors: {console:?}");
    let shot = tmp.path("shot.png");
    let shot_arg = format!("--screenshot={}", shot.display());
    run_chromium(&tmp.path("profile"), &page, &[&shot_arg, "--window-size=1280,1600"], Duration::from_secs(120));
    let (sd, colours) = screenshot_stats(&shot);
    eprintln!("screenshot: luminance standard deviation {sd:.1}, {colours} colours");
    assert!(sd > 10.0 && colours > 200, "the screenshot looks blank: sd {sd:.1}, {colours} colours");

    // Every section renders when linked directly: the page's script has
    // filled it once the browser lands on its fragment. (Headless
    // Chromium's --screenshot of any URL with a fragment is blank, a plain
    // static page's included, so the DOM is checked instead.)
    // The temporal section's eight videos decode, and those in view play
    // (Chromium pauses muted autoplay videos out of view).
    let url = format!("file://{}#temporal", page.display());
    let out = run_chromium_url(&tmp.path("profile"), &url, &["--dump-dom"], Duration::from_secs(120));
    let dom = text(&out.stdout);
    assert!(dom.contains("data-status=\"ok\""), "#temporal: the page reported errors");
    let videos = dom.matches("<video class=\"temporal\"").count();
    let decoded = dom.matches("data-decoded=\"1\"").count();
    let playing = dom.matches("data-playing=\"1\"").count();
    assert_eq!((videos, decoded), (8, 8), "temporal videos in the DOM, and decoded");
    assert!(playing >= 1, "no temporal video played");
    for (fragment, needle) in [
        ("viewer", "<select id=\"v-scene\"><option>"),
        ("plots", "<svg"),
        ("sheets", "<figure class=\"sheet\"><img"),
        ("summary", "<table class=\"summary\">"),
        ("table", "<tr data-id=\""),
    ] {
        let url = format!("file://{}#{fragment}", page.display());
        let out = run_chromium_url(&tmp.path("profile"), &url, &["--dump-dom"], Duration::from_secs(120));
        let dom = text(&out.stdout);
        assert!(dom.contains("data-status=\"ok\""), "#{fragment}: the page reported errors");
        assert!(dom.contains(needle), "#{fragment}: no {needle:?} in the DOM");
    }

    // The check itself can fail: a script error on the page is caught.
    let broken = dir.join("broken.html");
    let bad = html.replacen("\ntable();\n", "\ntable();noSuchFunction();\n", 1);
    assert_ne!(bad, html, "the page's start-up call moved; update this test");
    std::fs::write(&broken, bad).unwrap();
    let (status, _) = page_check(&tmp.path("profile"), &broken);
    assert_eq!(status, "errors", "a thrown error must be reported");
}

const TINY: &[&str] = &[
    "eval",
    "--scenes",
    "plane-ortho,dress",
    "--methods",
    "naive,vmf",
    "--configs",
    "B1",
    "--lods",
    "3",
    "--distances",
    "2",
    "--size",
    "32x24",
    "--frames",
    "1",
    "--temporal-frames",
    "0",
];

/// Two runs with the same parameters give the same numbers (frame times
/// aside); a lost cell is recomputed alone; a page that links its images
/// loads them; --fresh discards a folder's records and runs the new
/// parameters.
#[test]
fn eval_is_deterministic_and_fresh_starts_over() {
    let tmp = Tmp::new("det");
    let run = |out: &str, extra: &[&str]| {
        let mut a: Vec<&str> = TINY.to_vec();
        a.extend_from_slice(extra);
        a.extend_from_slice(&["-o", out]);
        succeeds(&tmp, &a)
    };
    run("a", &["--spp", "8"]);
    run("b", &["--spp", "8"]);
    let (ra, rb) = (rows(&tmp.path("a")), rows(&tmp.path("b")));
    assert_eq!(ra.len(), 2 + 2 * 2, "plane-ortho B1 LoD 3 and dress front/back d 2, × 2 methods");
    for (x, y) in ra.iter().zip(&rb) {
        for k in
            ["id", "mse", "rel_mse", "flip", "ref_stderr", "ref_noise_rel_mse", "ref_flip_floor", "footprint_rel_mse"]
        {
            assert_eq!(x[k], y[k], "{k} differs between identical runs");
        }
    }
    // An interrupted run: one cell's record is gone (its images may be half
    // written); the rerun recomputes that cell alone, to the same numbers.
    let lost = ra[3]["id"].as_str().unwrap().to_string();
    std::fs::remove_file(tmp.path(&format!("a/cells/{lost}.json"))).unwrap();
    std::fs::write(tmp.path(&format!("a/images/{lost}.png")), "truncated").unwrap();
    let out = run("a", &["--spp", "8"]);
    assert!(text(&out.stdout).contains("5 already recorded, 1 to compute"), "{}", text(&out.stdout));
    let resumed = rows(&tmp.path("a"));
    for (x, y) in ra.iter().zip(&resumed) {
        for k in ["id", "mse", "rel_mse", "flip", "ref_stderr"] {
            assert_eq!(x[k], y[k], "{k} differs after resuming");
        }
    }
    assert!(image::open(tmp.path(&format!("a/images/{lost}.png"))).is_ok(), "the lost cell's image is rewritten");
    // A page that links its images instead of embedding them works too.
    let out = run("a", &["--spp", "8", "--embed-mb", "0"]);
    assert!(text(&out.stdout).contains("6 already recorded, 0 to compute"), "{}", text(&out.stdout));
    let page = tmp.path("a/index.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(!html.contains("data:image/png") && html.contains("src=\"sheets/sheet_dress_back.png\""));
    assert!(html.contains("\"img\":\"images/dress_back_d2_vmf.png\""));
    let (status, console) = page_check(&tmp.path("profile"), &page);
    assert_eq!(status, "ok", "linked images must load; console: {console:?}");
    // A run resumed on another device says so: frame times do not compare.
    let cell = tmp.path(&format!("a/cells/{lost}.json"));
    let mut rec: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&cell).unwrap()).unwrap();
    rec["device"] = "another GPU".into();
    std::fs::write(&cell, rec.to_string()).unwrap();
    let out = run("a", &["--spp", "8"]);
    assert!(
        text(&out.stderr).contains("warning: the recorded cells were measured on 2 devices"),
        "{}",
        text(&out.stderr)
    );
    assert!(std::fs::read_to_string(tmp.path("a/results.md")).unwrap().contains("2 devices (a resumed run"));
    assert_eq!(results(&tmp.path("a"))["meta"]["devices"].as_array().unwrap().len(), 2);
    let out = run("a", &["--fresh", "--spp", "16"]);
    assert!(text(&out.stdout).contains("0 already recorded"), "{}", text(&out.stdout));
    let r = rows(&tmp.path("a"));
    assert!(r.iter().filter(|r| r["scene"] == "dress").all(|r| r["ref_spp"] == 16));
    let params: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path("a/params.json")).unwrap()).unwrap();
    assert_eq!(params["spp"], 16);
}

#[test]
fn bad_eval_input_is_one_line_naming_the_option() {
    let tmp = Tmp::new("bad");
    fails(&tmp, &["eval", "--scenes", "plane-ortho,moon"], &["--scenes", "moon", "dress"]);
    fails(&tmp, &["eval", "--methods", "vmf,fancy"], &["--methods", "fancy"]);
    fails(&tmp, &["eval", "--configs", "Z9"], &["--configs", "Z9"]);
    fails(&tmp, &["eval", "--lods", "9"], &["--lods", "9"]);
    fails(&tmp, &["eval", "--distances", "0"], &["--distances"]);
    fails(&tmp, &["eval", "--spp", "1"], &["--spp"]);
    fails(&tmp, &["eval", "--quick", "--embed-mb=-1", "-o", "x"], &["--embed-mb"]);
    fails(&tmp, &["eval", "--methods", "vmf,naive,vmf"], &["--methods", "'vmf' is listed twice"]);
    fails(&tmp, &["eval", "--lods", "0-3,2"], &["--lods", "'2' is listed twice"]);
    fails(&tmp, &["eval", "--size", "0x10"], &["--size"]);
    fails(&tmp, &["eval", "--taps", "3"], &["--taps 3", "1 or 4"]);
    fails(&tmp, &["eval", "--anisotropy", "17"], &["--anisotropy 17", "1..=16"]);
    fails(&tmp, &["eval", "-k", "0"], &["-k 0", "1..=64"]);
    fails(&tmp, &["eval", "--msaa", "8"], &["--msaa 8", "1 or 4"]);
    fails(&tmp, &["eval", "--ssaa", "5"], &["--ssaa 5", "1, 2, 3 or 4"]);
    fails(&tmp, &["eval", "--mip-ssaa", "0"], &["--mip-ssaa 0", "1, 2, 3 or 4"]);
    fails(&tmp, &["eval", "--size", "2500x100", "--mip-ssaa", "4"], &["--mip-ssaa", "2500x100 × ssaa 4"]);
    fails(&tmp, &["eval", "--frame-aware", "maybe"], &["--frame-aware", "maybe"]);
    fails(&tmp, &["eval", "--size", "2500x100", "--ssaa", "4"], &["--size 2500x100 × ssaa 4", "8192"]);
    std::fs::write(tmp.path("file"), "not a folder").unwrap();
    fails(&tmp, &["eval", "--quick", "-o", "file/out"], &["-o", "file/out"]);
    fails(&tmp, &["eval", "--quick", "-o", "/proc/fiberlod-eval"], &["-o", "/proc/fiberlod-eval"]);
    // A damaged parameter record is named, not trusted.
    std::fs::create_dir_all(tmp.path("damaged")).unwrap();
    std::fs::write(tmp.path("damaged/params.json"), "{ not json").unwrap();
    fails(&tmp, &["eval", "--quick", "-o", "damaged"], &["damaged/params.json"]);
    assert!(!tmp.path("fiberlod-out").exists(), "no output folder for refused runs");
}

#[test]
fn eval_help_explains_the_run() {
    let tmp = Tmp::new("help");
    let out = succeeds(&tmp, &["eval", "--help"]);
    let h = text(&out.stdout);
    for needle in ["--quick", "--fresh", "--scenes", "--methods", "--spp", "--size", "--seed", "index.html", "skips"] {
        assert!(h.contains(needle), "eval --help lacks '{needle}':\n{h}");
    }
}

/// One run per folder: a second `eval` on a folder whose lock is held by a
/// live process is refused at once, naming the holder's pid (two runs used
/// to compute every cell twice and collide on their temporary files); a
/// lock left by a process that is gone is taken over, and removed when the
/// run ends.
#[test]
fn a_locked_folder_is_refused_and_a_stale_lock_taken_over() {
    let tmp = Tmp::new("lock");
    std::fs::create_dir(tmp.path("o")).unwrap();
    let me = std::process::id().to_string();
    std::fs::write(tmp.path("o/.lock"), &me).unwrap();
    let small =
        ["eval", "--scenes", "plane-ortho", "--methods", "naive", "--configs", "F1", "--lods", "2", "--size", "8"];
    let mut a: Vec<&str> = small.to_vec();
    a.extend_from_slice(&["-o", "o"]);
    fails(&tmp, &a, &["another fiberlod eval", &format!("pid {me}"), ".lock"]);
    assert!(!tmp.path("o/params.json").exists(), "the refused run wrote nothing");
    // A pid that no process has (above Linux's pid_max).
    std::fs::write(tmp.path("o/.lock"), "4294967295").unwrap();
    succeeds(&tmp, &a);
    assert!(tmp.path("o/results.json").is_file());
    assert!(!tmp.path("o/.lock").exists(), "the lock is removed when the run ends");
}
