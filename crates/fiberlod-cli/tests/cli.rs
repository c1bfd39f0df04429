//! End-to-end tests of the `fiberlod` binary: bad input must fail with one
//! `error: ` line that names the file, field or texel and what is wrong, and
//! never panic; a few fast commands must produce what they promise.

mod common;

use common::{assert_error, fails, stderr, stdout, succeeds, Tmp};
use image::{ImageBuffer, Luma, Rgba};
use std::path::Path;
use std::process::Command;

// ---------------------------------------------------------------------------
// Writing test maps.

/// Writes a float RGBA EXR of unit tangents (1, 0, 0) with coverage 1, with
/// `bad` at texel (bx, by).
fn write_exr(path: &Path, size: u32, (bx, by): (u32, u32), bad: [f32; 4]) {
    let img = ImageBuffer::<Rgba<f32>, Vec<f32>>::from_fn(size, size, |x, y| {
        if (x, y) == (bx, by) {
            Rgba(bad)
        } else {
            Rgba([1.0, 0.0, 0.0, 1.0])
        }
    });
    img.save(path).expect("write EXR");
}

/// Writes a 16-bit RGBA PNG whose every tangent is `t` (stored as (t + 1)/2).
fn write_png16(path: &Path, width: u32, height: u32, t: [f32; 3]) {
    let q = |v: f32| (((v + 1.0) * 0.5).clamp(0.0, 1.0) * 65535.0).round() as u16;
    let img = ImageBuffer::<Rgba<u16>, Vec<u16>>::from_pixel(width, height, Rgba([q(t[0]), q(t[1]), q(t[2]), 65535]));
    img.save(path).expect("write PNG");
}

/// Deterministic pseudo-random bytes (xorshift).
fn garbage(n: usize) -> Vec<u8> {
    let mut s: u64 = 0x9e37_79b9_7f4a_7c15;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 24) as u8
        })
        .collect()
}

// ---------------------------------------------------------------------------
// 1–3: missing, unreadable and unknown files.

#[test]
fn missing_file() {
    let tmp = Tmp::new("missing");
    fails(&tmp, &["inspect", "/nonexistent.png"], &["/nonexistent.png", "No such file"]);
    fails(&tmp, &["inspect", "/nonexistent.flbake"], &["/nonexistent.flbake", "No such file"]);
    // `fails` also refuses a cause written twice, as these two once did.
    fails(&tmp, &["diff", "/nonexistent.exr", "/nonexistent.exr"], &["/nonexistent.exr", "No such file"]);
    fails(&tmp, &["bake", "missing.exr", "-o", "x.flbake"], &["missing.exr", "No such file"]);
    fails(&tmp, &["render-ortho", "missing.png", "--size", "8"], &["missing.png", "No such file"]);
    assert!(!tmp.path("x.flbake").exists());
}

#[test]
fn unreadable_file() {
    let tmp = Tmp::new("unreadable");
    // A directory where a file is expected (permissions do not bite as root).
    std::fs::create_dir(tmp.path("dir.png")).unwrap();
    std::fs::create_dir(tmp.path("dir.flbake")).unwrap();
    fails(&tmp, &["inspect", "dir.png"], &["dir.png", "Is a directory"]);
    fails(&tmp, &["inspect", "dir.flbake"], &["dir.flbake", "Is a directory"]);
    fails(&tmp, &["bake", "dir.png", "-o", "x.flbake"], &["dir.png", "Is a directory"]);
    // An output that cannot be written: its folder cannot be made, as a
    // file stands where it would go (a missing folder is created).
    std::fs::write(tmp.path("nodir"), b"a file").unwrap();
    fails(&tmp, &["bake", "builtin:plain", "-k", "2", "-o", "nodir/x.flbake"], &["nodir/x.flbake", "cannot create"]);
    fails(&tmp, &["pattern", "plain", "--resolution", "32", "-o", "nodir/p.png"], &["nodir/p.png", "cannot create"]);
}

#[test]
fn unknown_format_and_garbage() {
    let tmp = Tmp::new("format");
    std::fs::write(tmp.path("notes.txt"), "not a map\n").unwrap();
    std::fs::write(tmp.path("map.tga"), garbage(256)).unwrap();
    std::fs::write(tmp.path("noise.png"), garbage(4096)).unwrap();
    std::fs::write(tmp.path("noise.exr"), garbage(4096)).unwrap();
    std::fs::write(tmp.path("noise.flbake"), garbage(4096)).unwrap();
    fails(&tmp, &["inspect", "notes.txt"], &["notes.txt", "unknown file type '.txt'"]);
    fails(&tmp, &["inspect", "noext"], &["noext", "no extension"]);
    fails(&tmp, &["bake", "map.tga", "-o", "x.flbake"], &["map.tga", "'.tga'", "expected .png or .exr"]);
    fails(&tmp, &["bake", "noext", "-o", "x.flbake"], &["noext", "no extension"]);
    fails(&tmp, &["inspect", "noise.png"], &["noise.png", "cannot decode Png"]);
    fails(&tmp, &["bake", "noise.png", "-o", "x.flbake"], &["noise.png", "cannot decode Png"]);
    fails(&tmp, &["inspect", "noise.exr"], &["noise.exr", "cannot decode OpenExr"]);
    fails(&tmp, &["inspect", "noise.flbake"], &["noise.flbake", "bad magic"]);
    // A tangent map given where a bake is expected.
    write_png16(&tmp.path("unit.png"), 8, 8, [1.0, 0.0, 0.0]);
    fails(
        &tmp,
        &["render-ortho", "unit.png", "--bake", "unit.png", "--size", "8", "--lod", "1"],
        &["unit.png", "bad magic"],
    );
    assert!(!tmp.path("x.flbake").exists());
}

// ---------------------------------------------------------------------------
// 4–5: bad image contents.

#[test]
fn wrong_channel_count() {
    let tmp = Tmp::new("channels");
    ImageBuffer::<Luma<u8>, Vec<u8>>::from_pixel(16, 16, Luma([128])).save(tmp.path("grey.png")).unwrap();
    let line = fails(&tmp, &["bake", "grey.png", "-o", "x.flbake"], &["grey.png", "1 channel", "RGB or RGBA"]);
    assert!(line.contains("grey"), "{line}");
    fails(&tmp, &["inspect", "grey.png"], &["grey.png", "1 channel"]);
    image::DynamicImage::ImageLumaA8(ImageBuffer::from_pixel(16, 16, image::LumaA([128, 255])))
        .save(tmp.path("greyalpha.png"))
        .unwrap();
    fails(&tmp, &["bake", "greyalpha.png", "-o", "x.flbake"], &["greyalpha.png", "2 channels"]);
}

#[test]
fn bad_texels_name_their_coordinates() {
    let tmp = Tmp::new("texels");
    /// File name, bad texel, its RGBA value, what the error must say.
    type Case = (&'static str, (u32, u32), [f32; 4], &'static str);
    let cases: &[Case] = &[
        ("nan.exr", (3, 5), [f32::NAN, 0.0, 0.0, 1.0], "tangent is NaN"),
        ("inf.exr", (0, 7), [0.0, f32::INFINITY, 0.0, 1.0], "tangent is infinite"),
        ("zero.exr", (6, 1), [0.0, 0.0, 0.0, 1.0], "zero length"),
        ("long.exr", (2, 4), [2.0, 0.0, 0.0, 1.0], "tangent length 2 is not unit"),
        ("short.exr", (7, 0), [0.5, 0.0, 0.0, 1.0], "tangent length 0.5 is not unit"),
        ("cover.exr", (5, 6), [0.0, 1.0, 0.0, 1.5], "coverage 1.5 is outside [0, 1]"),
        ("covnan.exr", (1, 2), [0.0, 1.0, 0.0, f32::NAN], "coverage is NaN"),
    ];
    for &(name, (x, y), bad, what) in cases {
        write_exr(&tmp.path(name), 8, (x, y), bad);
        let texel = format!("texel ({x}, {y})");
        fails(&tmp, &["bake", name, "-o", "x.flbake"], &[name, &texel, what]);
        fails(&tmp, &["inspect", name], &[name, &texel, what]);
        fails(&tmp, &["render-ortho", name, "--size", "8", "--lod", "1"], &[name, &texel, what]);
    }
    assert!(!tmp.path("x.flbake").exists());
    assert!(!tmp.path("render.exr").exists());
}

#[test]
fn slightly_non_unit_png16_is_renormalised_with_a_warning() {
    let tmp = Tmp::new("renorm");
    // Length ≈ 1.05, within the 0.9..1.1 load tolerance.
    let s = 1.05 / 3f32.sqrt();
    write_png16(&tmp.path("long.png"), 16, 16, [s, s, s]);
    let out = succeeds(&tmp, &["bake", "long.png", "-k", "2", "-o", "long.flbake"]);
    let err = stderr(&out);
    let line = err.strip_suffix('\n').unwrap_or(&err);
    assert!(!line.contains('\n'), "one warning line expected:\n{err}");
    assert!(line.starts_with("warning: long.png: renormalised 256 tangents"), "{line}");
    assert!(line.contains("largest length error 0.05"), "{line}");
    assert!(tmp.path("long.flbake").exists());
    let out = succeeds(&tmp, &["inspect", "long.png"]);
    assert!(stdout(&out).contains("renormalised    256 tangents"), "{}", stdout(&out));

    // Exactly unit up to 16-bit quantisation (as `pattern` writes): no warning.
    succeeds(&tmp, &["pattern", "plain", "--resolution", "32", "-o", "plain.png"]);
    let out = succeeds(&tmp, &["bake", "plain.png", "-k", "2", "-o", "plain.flbake"]);
    assert_eq!(stderr(&out), "", "quantisation alone must not warn");
}

// ---------------------------------------------------------------------------
// 6: bake files.

#[test]
fn damaged_bake_files() {
    let tmp = Tmp::new("bakefile");
    succeeds(&tmp, &["bake", "builtin:knit", "-k", "4", "-o", "good.flbake"]);
    let good = std::fs::read(tmp.path("good.flbake")).unwrap();
    let out = succeeds(&tmp, &["inspect", "good.flbake"]);
    for want in [
        "K = 4",
        "format version 2",
        "the full pyramid:",
        "GPU layout      one texture_2d_array, 13 layers",
        "vmf 6.67 MiB",
    ] {
        assert!(stdout(&out).contains(want), "{want:?} in {}", stdout(&out));
    }

    let n = good.len();
    for cut in [0, 5, 8, 11, 12, 30, 43, 44, 100, n / 2, n - 8, n - 1] {
        let name = format!("cut{cut}.flbake");
        std::fs::write(tmp.path(&name), &good[..cut]).unwrap();
        fails(&tmp, &["inspect", &name], &[&name, "truncated"]);
    }
    let mut long = good.clone();
    long.extend_from_slice(b"tail");
    std::fs::write(tmp.path("long.flbake"), &long).unwrap();
    fails(&tmp, &["inspect", "long.flbake"], &["long.flbake", "trailing bytes"]);

    let mut flipped = good.clone();
    flipped[n / 2] ^= 0x10;
    std::fs::write(tmp.path("flipped.flbake"), &flipped).unwrap();
    fails(&tmp, &["inspect", "flipped.flbake"], &["flipped.flbake", "checksum"]);

    let mut v3 = good.clone();
    v3[8] = 3;
    std::fs::write(tmp.path("v3.flbake"), &v3).unwrap();
    fails(&tmp, &["inspect", "v3.flbake"], &["v3.flbake", "version 3", "version 2"]);
    // Version 1 (every level in full) is refused with what to do.
    v3[8] = 1;
    std::fs::write(tmp.path("v1.flbake"), &v3).unwrap();
    fails(&tmp, &["inspect", "v1.flbake"], &["v1.flbake", "version 1", "re-bake the map with `fiberlod bake`"]);
    // A damaged bake given to render-ortho fails the same way.
    fails(
        &tmp,
        &["render-ortho", "builtin:knit", "--bake", "flipped.flbake", "--size", "8", "--lod", "1"],
        &["flipped.flbake", "checksum"],
    );
}

// ---------------------------------------------------------------------------
// 7–10: parameters.

#[test]
fn cluster_count_out_of_range() {
    let tmp = Tmp::new("k");
    for k in ["0", "65"] {
        let want = format!("-k: K = {k}");
        fails(&tmp, &["bake", "builtin:knit", "-k", k, "-o", "x.flbake"], &[&want, "1..=64"]);
        fails(&tmp, &["render-ortho", "builtin:knit", "-k", k, "--size", "8", "--lod", "1"], &[&want, "1..=64"]);
    }
    fails(&tmp, &["bake", "builtin:knit", "-k", "-3", "-o", "x.flbake"], &["'-3'", "-k <K>"]);
    fails(&tmp, &["bake", "builtin:knit", "-k", "many", "-o", "x.flbake"], &["'many'", "-k <K>"]);
    assert!(!tmp.path("x.flbake").exists());
    assert!(!tmp.path("render.exr").exists());
}

#[test]
fn non_power_of_two_map() {
    let tmp = Tmp::new("pow2");
    write_png16(&tmp.path("m24.png"), 24, 24, [0.0, 1.0, 0.0]);
    write_png16(&tmp.path("m16x8.png"), 16, 8, [0.0, 1.0, 0.0]);
    fails(&tmp, &["bake", "m24.png", "-o", "x.flbake"], &["m24.png", "24×24", "not a square power of two"]);
    fails(&tmp, &["render-ortho", "m24.png", "--size", "8", "--lod", "1"], &["m24.png", "24×24", "power of two"]);
    fails(&tmp, &["bake", "m16x8.png", "-o", "x.flbake"], &["m16x8.png", "16×8", "not a square power of two"]);
    // It still loads, and inspect says it is not bakeable.
    let out = succeeds(&tmp, &["inspect", "m24.png"]);
    assert!(stdout(&out).contains("no: not a square power of two"), "{}", stdout(&out));
    assert!(!tmp.path("x.flbake").exists());
}

#[test]
fn lod_outside_the_pyramid() {
    let tmp = Tmp::new("lod");
    for lod in ["--lod=-1", "--lod=-0.5", "--lod=9", "--lod=8.01"] {
        fails(&tmp, &["render-ortho", "builtin:knit", lod, "--size", "8"], &["--lod", "outside", "0..=8"]);
    }
    // A negative LoD as a separate word is a number, not a flag.
    fails(&tmp, &["render-ortho", "builtin:knit", "--lod", "-1", "--size", "8"], &["--lod -1", "0..=8"]);
    fails(&tmp, &["render-ortho", "builtin:knit", "--lod", "NaN", "--size", "8"], &["--lod NaN", "0..=8"]);
    fails(&tmp, &["render-ortho", "builtin:knit", "--lod", "abc"], &["'abc'", "--lod"]);
    fails(&tmp, &["compare", "--lods", "5-2", "-o", "out"], &["--lods", "empty LoD range '5-2'"]);
    fails(&tmp, &["compare", "--lods=-1", "-o", "out"], &["--lods", "below 0"]);
    assert!(!tmp.path("render.exr").exists());
    assert!(!tmp.path("out").exists());
}

#[test]
fn unknown_names_and_bad_sizes() {
    let tmp = Tmp::new("names");
    let knit = ["render-ortho", "builtin:knit", "--size", "8", "--lod", "1"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> { knit.iter().chain(extra).copied().collect() };
    fails(&tmp, &with(&["--method", "foo"]), &["--method", "unknown method 'foo'", "vmf"]);
    fails(&tmp, &with(&["--config", "Z9"]), &["--config: unknown configuration 'Z9'", "B1"]);
    fails(&tmp, &with(&["--material", "velvet"]), &["--material", "velvet"]);
    fails(&tmp, &with(&["-o", "r.png"]), &["r.png", "must be an .exr"]);
    fails(&tmp, &with(&["--wi", "200,0", "--wo", "0,0"]), &["--wi", "outside 0..=180"]);
    fails(&tmp, &with(&["--wi", "10,0"]), &["required", "--wo"]);
    fails(&tmp, &with(&["--offset", "1"]), &["--offset", "'a,b'"]);
    fails(&tmp, &with(&["--frobnicate"]), &["unexpected argument '--frobnicate'"]);
    fails(&tmp, &["pattern", "velvet", "-o", "x.png"], &["'velvet'", "unknown pattern", "knit"]);
    fails(&tmp, &["pattern", "knit", "--resolution", "24", "-o", "x.png"], &["--resolution: 24", "power of two"]);
    // The default 8 repeats of plain weave do not fit 16 texels: name the option to change.
    fails(&tmp, &["pattern", "plain", "--resolution", "16", "-o", "x.png"], &["--repeats: 8 repeats", "at least 4"]);
    fails(&tmp, &["pattern", "knit", "--yarn-width", "0", "-o", "x.png"], &["--yarn-width: 0", "(0, 1]"]);
    fails(&tmp, &["pattern", "knit", "--twist", "90", "-o", "x.png"], &["--twist: 90"]);
    fails(&tmp, &["pattern", "knit", "--dip=-5", "-o", "x.png"], &["--dip: -5"]);
    fails(&tmp, &["pattern", "knit", "-o", "x.tga"], &["x.tga", "'.tga'"]);
    fails(&tmp, &["bake", "builtin:velvet", "-o", "x.flbake"], &["builtin:velvet", "unknown pattern 'velvet'"]);
    fails(&tmp, &["bake", "builtin:knit", "--clusters", "x", "-o", "x.flbake"], &["--clusters", "'x'"]);
    for size in ["0", "0x8", "8x0", "99999", "big"] {
        let args = ["render-ortho", "builtin:knit", "--size", size];
        let quoted = format!("'{size}'");
        fails(&tmp, &args, &["--size", &quoted]);
    }
    fails(&tmp, &["compare", "--methods", "foo", "-o", "out"], &["--methods", "'foo'"]);
    fails(&tmp, &["compare", "--patterns", "velvet", "-o", "out"], &["--patterns", "'velvet'"]);
    // Sweeps: bad values are refused before anything is written.
    let sweep = ["--patterns", "plain", "--lods", "1", "--size", "8", "-o", "out"];
    let with_sweep = |cmd: &'static str, extra: &[&'static str]| -> Vec<&'static str> {
        [cmd].iter().chain(&sweep).chain(extra).copied().collect()
    };
    fails(&tmp, &with_sweep("compare", &["--configs", "Z9"]), &["--configs: unknown configuration 'Z9'"]);
    fails(&tmp, &with_sweep("compare", &["--configs", "B1", "-k", "0"]), &["-k: K = 0"]);
    fails(&tmp, &with_sweep("ablate", &["--configs", "B1", "-k", "65"]), &["-k: K = 65"]);
    fails(&tmp, &["compare", "--size", "0", "-o", "out"], &["--size", "'0' is not a size in 1..=16384"]);
    fails(&tmp, &["compare", "--size", "5000", "-o", "out"], &["--size: image size 5000", "1..=4096"]);
    fails(&tmp, &["demo", "--size", "0", "-o", "out"], &["--size", "'0' is not a size"]);
    fails(&tmp, &["check-lobes", "--methods", "foo"], &["--methods", "unknown method 'foo'"]);
    fails(&tmp, &["check-lobes", "--samples", "10"], &["--samples 10", "1024"]);
    fails(&tmp, &["frob"], &["unrecognized subcommand 'frob'"]);
    fails(&tmp, &["bake"], &["required", "--output <OUTPUT>", "<MAP>"]);
    for f in ["x.png", "x.flbake", "render.exr", "out"] {
        assert!(!tmp.path(f).exists(), "{f} was written");
    }
}

// ---------------------------------------------------------------------------
// Positive smoke tests.

#[test]
fn pattern_writes_map_and_preview() {
    let tmp = Tmp::new("pattern");
    let out = succeeds(&tmp, &["pattern", "knit", "-o", "k.png"]);
    assert!(stdout(&out).contains("wrote k.png (256×256"), "{}", stdout(&out));
    assert!(tmp.path("k.png").is_file() && tmp.path("k.preview.png").is_file());
    let map = image::open(tmp.path("k.png")).unwrap();
    assert_eq!((map.width(), map.height()), (256, 256));
    let out = succeeds(&tmp, &["inspect", "k.png"]);
    assert!(stdout(&out).contains("bakeable        yes"), "{}", stdout(&out));
}

/// A 4-shaft 2/2 twill in two colours (navy warps, cream wefts), as a WIF
/// file with CRLF line ends and yes/no booleans.
const TWILL_WIF: &str = "[WIF]\r\nVersion=1.1\r\nSource Program=fiberlod tests\r\n\r\n\
    [COLOR PALETTE]\r\nEntries=2\r\nRange=0,255\r\n[COLOR TABLE]\r\n1=30,50,120\r\n2=240,235,220\r\n\
    [WEAVING]\r\nShafts=4\r\nTreadles=4\r\nRising Shed=yes\r\n\
    [WARP]\r\nThreads=4\r\nColor=1\r\n[WEFT]\r\nThreads=4\r\nColor=2\r\n\
    [THREADING]\r\n1=1\r\n2=2\r\n3=3\r\n4=4\r\n[TIEUP]\r\n1=1,2\r\n2=2,3\r\n3=3,4\r\n4=4,1\r\n\
    [TREADLING]\r\n1=1\r\n2=2\r\n3=3\r\n4=4\r\n";

/// A draft's colour travels with its map: `bake` says so, `render-ortho`
/// of vmf is closer to the coloured exact reference than `separate` where
/// warp and weft shine differently (B3), a bake without colour is refused
/// for the coloured map, and `compare --fabrics … --one-sheet` writes one
/// sheet with the separate column.
#[test]
fn a_drafts_colour_map_is_read_with_its_map() {
    let tmp = Tmp::new("colour");
    std::fs::write(tmp.path("twill.wif"), TWILL_WIF).unwrap();
    succeeds(&tmp, &["pattern", "--wif", "twill.wif", "--resolution", "64", "-o", "t.png"]);
    let out = succeeds(&tmp, &["bake", "t.png", "-o", "t.flbake"]);
    assert!(stdout(&out).contains("yarn colour yes"), "{}", stdout(&out));
    let rel = |method: &str| -> f64 {
        let args = ["render-ortho", "t.png", "--method", method, "--config", "B3", "--lod", "3", "--size", "16"];
        let out = succeeds(&tmp, &[&args[..], &["-o", &format!("{method}.exr")]].concat());
        let text = stdout(&out);
        let at = text.find("relative MSE ").expect("a relative MSE") + "relative MSE ".len();
        text[at..].split(',').next().unwrap().parse().unwrap()
    };
    let (vmf, separate) = (rel("vmf"), rel("separate"));
    assert!(vmf < 1e-3 && separate > 10.0 * vmf, "vmf {vmf}, separate {separate}");
    succeeds(&tmp, &["pattern", "twill", "--resolution", "64", "-o", "w.png"]);
    succeeds(&tmp, &["bake", "w.png", "-o", "w.flbake"]);
    fails(
        &tmp,
        &["render-ortho", "t.png", "--bake", "w.flbake", "-o", "x.exr"],
        &["w.flbake: the bake has no yarn colour but the map has one"],
    );
    let out = succeeds(
        &tmp,
        &[
            "compare",
            "--fabrics",
            "twill.wif",
            "--configs",
            "F1,B3",
            "--lods",
            "2",
            "--size",
            "16",
            "--methods",
            "vmf",
            "--one-sheet",
            "-o",
            "cmp",
        ],
    );
    assert!(stdout(&out).contains("| separate / vmf |"), "{}", stdout(&out));
    assert!(tmp.path("cmp/sheet_twill.png").is_file() && !tmp.path("cmp/sheet_twill_B3.png").exists());
    let sheet = image::open(tmp.path("cmp/sheet_twill.png")).unwrap();
    assert!(sheet.height() > sheet.width() / 3, "two rows of five: {}×{}", sheet.width(), sheet.height());
}

#[test]
fn pattern_weaves_a_wif_draft_with_its_colours() {
    let tmp = Tmp::new("wif");
    std::fs::write(tmp.path("twill.wif"), TWILL_WIF).unwrap();
    let out = succeeds(&tmp, &["pattern", "--wif", "twill.wif", "--resolution", "64", "-o", "t.png"]);
    assert!(stdout(&out).contains("colour map t.colour.png (a 4×4 draft, 8 repeats)"), "{}", stdout(&out));
    let map = image::open(tmp.path("t.png")).unwrap();
    assert_eq!((map.width(), map.height()), (64, 64));
    assert!(tmp.path("t.preview.png").is_file());
    let colours = image::open(tmp.path("t.colour.png")).unwrap();
    assert_eq!(colours.color(), image::ColorType::Rgb8);
    assert_eq!((colours.width(), colours.height()), (64, 64));
    // The draft is the built-in twill: the same tangent map, and each texel
    // has the colour of the family whose direction it has (t = 2·rgb − 1).
    succeeds(&tmp, &["pattern", "twill", "--resolution", "64", "-o", "b.png"]);
    assert_eq!(std::fs::read(tmp.path("t.png")).unwrap(), std::fs::read(tmp.path("b.png")).unwrap());
    let (map, colours) = (map.to_rgba16(), colours.to_rgb8());
    for (t, c) in map.pixels().zip(colours.pixels()) {
        let warp = t.0[1] > t.0[0];
        assert_eq!(c.0, if warp { [30, 50, 120] } else { [240, 235, 220] });
    }
    // A broken draft: one line naming the file, the section and the key,
    // and nothing written.
    std::fs::write(tmp.path("bad.wif"), TWILL_WIF.replace("3=3\r\n4=4\r\n[TIEUP]", "3=9\r\n4=4\r\n[TIEUP]")).unwrap();
    fails(
        &tmp,
        &["pattern", "--wif", "bad.wif", "-o", "x.png"],
        &["bad.wif: [THREADING] 3: shaft 9 is above Shafts = 4"],
    );
    fails(&tmp, &["pattern", "--wif", "missing.wif", "-o", "x.png"], &["missing.wif", "No such file"]);
    // A tile too small for the draft names the option.
    fails(
        &tmp,
        &["pattern", "--wif", "twill.wif", "--resolution", "8", "--repeats", "2", "-o", "x.png"],
        &["--repeats", "at least 8"],
    );
    // A colour map that cannot be written: the map and preview are not
    // left behind either.
    std::fs::create_dir(tmp.path("blocked.colour.png")).unwrap();
    fails(&tmp, &["pattern", "--wif", "twill.wif", "--resolution", "64", "-o", "blocked.png"], &["blocked.colour.png"]);
    assert!(!tmp.path("blocked.png").exists() && !tmp.path("blocked.preview.png").exists());
    // A pattern and a draft, or neither: refused.
    fails(&tmp, &["pattern", "twill", "--wif", "twill.wif", "-o", "x.png"], &["cannot be used with"]);
    fails(&tmp, &["pattern", "-o", "x.png"], &["required", "<PATTERN>"]);
    for f in ["x.png", "x.preview.png", "x.colour.png"] {
        assert!(!tmp.path(f).exists(), "{f} was written");
    }
}

/// An 8-bit RGB PNG of `w × h` row-major pixels.
fn png_bytes(w: u32, h: u32, px: &[[u8; 3]]) -> Vec<u8> {
    let img = image::RgbImage::from_raw(w, h, px.concat()).unwrap();
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::Png).unwrap();
    bytes.into_inner()
}

/// A GLB whose images (PNG bytes) lie in buffer views of its binary chunk,
/// texture i showing image i, with `materials` (JSON).
fn glb(materials: &str, images: &[Vec<u8>]) -> Vec<u8> {
    glb_with_quads(materials, images, &[])
}

/// [`glb`] with a mesh of one primitive per `(x0, x1, material)`: the
/// quad x0..x1 × −1..1 in the z = 0 plane, its UVs 0..1 across it.
fn glb_with_quads(materials: &str, images: &[Vec<u8>], quads: &[(f32, f32, usize)]) -> Vec<u8> {
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut push = |bytes: &[u8], bin: &mut Vec<u8>| {
        views.push(format!(r#"{{"buffer":0,"byteOffset":{},"byteLength":{}}}"#, bin.len(), bytes.len()));
        bin.extend_from_slice(bytes);
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.len() - 1
    };
    for img in images {
        push(img, &mut bin);
    }
    let (mut accessors, mut prims) = (Vec::new(), Vec::new());
    for &(x0, x1, material) in quads {
        let pos: Vec<f32> = vec![x0, -1.0, 0.0, x1, -1.0, 0.0, x1, 1.0, 0.0, x0, 1.0, 0.0];
        let uv: Vec<f32> = vec![0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
        let idx: Vec<u16> = vec![0, 1, 2, 0, 2, 3];
        let f = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let vp = push(&f(&pos), &mut bin);
        let vu = push(&f(&uv), &mut bin);
        let vi = push(&idx.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>(), &mut bin);
        let a = accessors.len();
        accessors.push(format!(
            r#"{{"bufferView":{vp},"componentType":5126,"count":4,"type":"VEC3","min":[{x0},-1,0],"max":[{x1},1,0]}}"#
        ));
        accessors.push(format!(r#"{{"bufferView":{vu},"componentType":5126,"count":4,"type":"VEC2"}}"#));
        accessors.push(format!(r#"{{"bufferView":{vi},"componentType":5123,"count":6,"type":"SCALAR"}}"#));
        prims.push(format!(
            r#"{{"attributes":{{"POSITION":{a},"TEXCOORD_0":{}}},"indices":{},"material":{material}}}"#,
            a + 1,
            a + 2
        ));
    }
    let geometry = match quads {
        [] => String::new(),
        _ => format!(
            r#","scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],"meshes":[{{"name":"Garment","primitives":[{}]}}],"accessors":[{}]"#,
            prims.join(","),
            accessors.join(",")
        ),
    };
    let textures: Vec<String> = (0..images.len()).map(|i| format!(r#"{{"source":{i}}}"#)).collect();
    let imgs: Vec<String> =
        (0..images.len()).map(|i| format!(r#"{{"bufferView":{i},"mimeType":"image/png"}}"#)).collect();
    let mut json = format!(
        r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["KHR_materials_anisotropy"],"materials":{materials},
"textures":[{}],"images":[{}],"bufferViews":[{}],"buffers":[{{"byteLength":{}}}]{geometry}}}"#,
        textures.join(","),
        imgs.join(","),
        views.join(","),
        bin.len()
    )
    .into_bytes();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// `texture.map = "materials"` (or `render --map materials`) draws each
/// primitive of a glTF mesh with its own material's KHR_materials_anisotropy
/// and base colour, in one frame: a garment of three quads whose first
/// material ('Buttons') has no anisotropy (skipped, named in a warning,
/// black), a red 'Denim' and a green 'Silk' whose directions are turned
/// 90° from each other. Each quad's third of the image takes its own
/// material's colour (its mean red or green above the other's by 1.5×;
/// measured ≥ 5×), every method and the reference draw it, and a map
/// that is only the Denim material's (`pattern --gltf --material 1`)
/// draws every quad red. `materials` on a mesh that is not glTF, or on a
/// glTF none of whose drawn primitives has a material with anisotropy, is
/// one line naming the scene and why.
#[test]
fn render_each_primitive_with_its_own_material() {
    let tmp = Tmp::new("materials");
    let materials = r#"[{"name":"Buttons","pbrMetallicRoughness":{"baseColorFactor":[0.9,0.9,0.9,1]}},
{"name":"Denim","pbrMetallicRoughness":{"baseColorFactor":[0.8,0.05,0.05,1]},
"extensions":{"KHR_materials_anisotropy":{"anisotropyStrength":0.8}}},
{"name":"Silk","pbrMetallicRoughness":{"baseColorFactor":[0.05,0.8,0.05,1]},
"extensions":{"KHR_materials_anisotropy":{"anisotropyStrength":0.8,"anisotropyRotation":1.5707964}}}]"#;
    let quads = [(-3.0, -1.0, 0), (-1.0, 1.0, 1), (1.0, 3.0, 2)];
    std::fs::write(tmp.path("garment.glb"), glb_with_quads(materials, &[], &quads)).unwrap();
    let scene = "[mesh]\nkind = \"file\"\npath = \"garment.glb\"\n[camera]\nkind = \"orthographic\"\n\
eye = [0.0, -1.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nheight = 2.6\n[[light]]\n\
kind = \"directional\"\ntowards = [0.3, 0.5, -0.8]\nirradiance = 1.0\n[material]\npreset = \"demo\"\n\
[texture]\nmap = \"materials\"\ntiles = 8\nk = 8\n[render]\nmethod = \"vmf\"\nsize = [96, 32]\n";
    std::fs::write(tmp.path("garment.toml"), scene).unwrap();
    let load = |f: &str| fiberlod::Image::load_exr(&tmp.path(f)).unwrap();
    // Mean radiance over columns x0..x1 of the 96-wide image.
    let third = |img: &fiberlod::Image, t: usize| {
        let mut sum = glam::Vec3::ZERO;
        for y in 0..32 {
            for x in 32 * t + 4..32 * t + 28 {
                sum += img.data[y * 96 + x];
            }
        }
        sum / (24.0 * 32.0)
    };
    for m in ["naive", "vmf", "separate", "reference"] {
        let out = format!("{m}.exr");
        let mut args = vec!["render", "garment.toml", "--method", m, "-o", &out];
        if m == "reference" {
            args.extend(["--spp", "4"]);
        }
        let run = succeeds(&tmp, &args);
        let (text, err) = (stdout(&run), stderr(&run));
        assert!(
            text.contains("2 primitives drawn, each with its material's map: material 1 'Denim', material 2 'Silk'"),
            "{m}: {text}"
        );
        let warnings: Vec<&str> = err.lines().filter(|l| l.starts_with("warning: ")).collect();
        assert_eq!(
            warnings,
            ["warning: skipped mesh 0 'Garment' primitive 0: its material 0 'Buttons' has no \
KHR_materials_anisotropy, so no fibre direction"],
            "{m}: {err}"
        );
        let img = load(&out);
        let (buttons, denim, silk) = (third(&img, 0), third(&img, 1), third(&img, 2));
        eprintln!("{m}: buttons {buttons}, denim {denim}, silk {silk}");
        assert_eq!(buttons, glam::Vec3::ZERO, "{m}: the skipped primitive is not drawn");
        assert!(denim.x > 1.5 * silk.x && silk.y > 1.5 * denim.y, "{m}: denim {denim}, silk {silk}");
        assert!(denim.x > 1.5 * denim.y && silk.y > 1.5 * silk.x, "{m}: denim {denim}, silk {silk}");
    }
    // One material's map on every primitive: all three quads are Denim's.
    succeeds(&tmp, &["pattern", "--gltf", "garment.glb", "--material", "1", "--resolution", "256", "-o", "denim.png"]);
    succeeds(&tmp, &["render", "garment.toml", "--map", "denim.png", "-o", "denim.exr"]);
    let one = load("denim.exr");
    for t in 0..3 {
        let c = third(&one, t);
        assert!(c.x > 1.5 * c.y, "quad {t} drawn with the Denim map: {c}");
    }
    // Bad uses: one line naming the scene and why, nothing written.
    quad_scene(&tmp, "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\n");
    fails(
        &tmp,
        &["render", "quad.toml", "--map", "materials", "-o", "x.exr"],
        &["quad.toml", "texture.map", "quad.obj is not .gltf or .glb"],
    );
    let plane = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/plane-persp.toml");
    fails(
        &tmp,
        &["render", plane.to_str().unwrap(), "--map", "materials", "-o", "x.exr"],
        &["plane-persp.toml", "texture.map", "procedural"],
    );
    std::fs::write(tmp.path("plain.glb"), glb_with_quads(materials, &[], &[(-1.0, 1.0, 0)])).unwrap();
    std::fs::write(tmp.path("plain.toml"), scene.replace("garment.glb", "plain.glb")).unwrap();
    fails(
        &tmp,
        &["render", "plain.toml", "-o", "x.exr"],
        &["plain.toml", "no drawn primitive's material has KHR_materials_anisotropy", "'Buttons'"],
    );
    let buttons = r#"[{"name":"Buttons"}]"#;
    std::fs::write(tmp.path("none.glb"), glb_with_quads(buttons, &[], &[(-1.0, 1.0, 0)])).unwrap();
    std::fs::write(tmp.path("none.toml"), scene.replace("garment.glb", "none.glb")).unwrap();
    fails(
        &tmp,
        &["render", "none.toml", "-o", "x.exr"],
        &["none.toml", "texture.map", "none.glb", "no material has KHR_materials_anisotropy (1 materials)"],
    );
    assert!(!tmp.path("x.exr").exists() && !tmp.path("x.png").exists());
}

/// `pattern --gltf` reads a GLB material's KHR_materials_anisotropy into
/// the tangent map (each fibre the texture's across-the-grooves direction
/// turned by 90°, in the map's v-down frame; mid-grey a gap) and its base
/// colour into `.colour.png`; the material is chosen by --material; bad
/// choices are one line and write nothing.
#[test]
fn pattern_reads_a_gltf_materials_anisotropy() {
    let tmp = Tmp::new("gltf-pattern");
    // Directions (1, 0), (0, 1); none; (−1, 0): blue is the strength.
    let aniso = png_bytes(2, 2, &[[255, 128, 255], [128, 255, 255], [128, 128, 0], [0, 128, 255]]);
    let colour = png_bytes(2, 2, &[[200, 100, 50], [10, 20, 30], [40, 50, 60], [70, 80, 90]]);
    let materials = r#"[{"name":"Cotton"},{"name":"Satin","pbrMetallicRoughness":{"baseColorTexture":{"index":1}},
"extensions":{"KHR_materials_anisotropy":{"anisotropyStrength":1.0,"anisotropyTexture":{"index":0}}}}]"#;
    std::fs::write(tmp.path("dress.glb"), glb(materials, &[aniso, colour])).unwrap();
    let out = succeeds(&tmp, &["pattern", "--gltf", "dress.glb", "-o", "a.png"]);
    let text = stdout(&out);
    assert!(
        text.contains("wrote a.png (2×2, coverage 0.750, from the anisotropyTexture of material 1 'Satin';"),
        "{text}"
    );
    assert!(text.contains("mean anisotropy strength 0.750") && text.contains("colour map a.colour.png"), "{text}");
    assert!(tmp.path("a.preview.png").is_file());
    let map = image::open(tmp.path("a.png")).unwrap().to_rgba16();
    let t = |x: u32, y: u32| {
        let p = map.get_pixel(x, y).0;
        ([0, 1, 2].map(|k| 2.0 * f32::from(p[k]) / 65535.0 - 1.0), f32::from(p[3]) / 65535.0)
    };
    let near = |(t, c): ([f32; 3], f32), want: [f32; 3], cov: f32| {
        t.iter().zip(want).all(|(a, b)| (a - b).abs() < 0.02) && (c - cov).abs() < 1e-4
    };
    assert!(near(t(0, 0), [0.0, -1.0, 0.0], 1.0), "{:?}", t(0, 0));
    assert!(near(t(1, 0), [-1.0, 0.0, 0.0], 1.0), "{:?}", t(1, 0));
    assert_eq!(t(0, 1).1, 0.0, "mid-grey is a gap");
    assert!(near(t(1, 1), [0.0, 1.0, 0.0], 1.0), "{:?}", t(1, 1));
    let colours = image::open(tmp.path("a.colour.png")).unwrap().to_rgb8();
    assert_eq!(colours.get_pixel(0, 0).0, [200, 100, 50]);
    assert_eq!(colours.get_pixel(1, 1).0, [70, 80, 90]);
    fails(
        &tmp,
        &["pattern", "--gltf", "dress.glb", "--material", "0", "-o", "x.png"],
        &["dress.glb: material 0 'Cotton' has no KHR_materials_anisotropy"],
    );
    fails(&tmp, &["pattern", "--gltf", "dress.glb", "--material", "2", "-o", "x.png"], &["material 2", "2 materials"]);
    fails(&tmp, &["pattern", "--material", "1", "-o", "x.png"], &["--gltf"]);
    fails(&tmp, &["pattern", "--gltf", "dress.glb", "--repeats", "2", "-o", "x.png"], &["cannot be used with"]);
    fails(&tmp, &["pattern", "knit", "--gltf", "dress.glb", "-o", "x.png"], &["cannot be used with"]);
    fails(&tmp, &["pattern", "--gltf", "missing.glb", "-o", "x.png"], &["missing.glb"]);
    for f in ["x.png", "x.preview.png", "x.colour.png"] {
        assert!(!tmp.path(f).exists(), "{f} was written");
    }
}

#[test]
fn bake_then_inspect() {
    let tmp = Tmp::new("bake");
    let out = succeeds(&tmp, &["bake", "builtin:plain", "-k", "8", "-o", "p.flbake"]);
    assert!(stdout(&out).contains("K = 8"), "{}", stdout(&out));
    let out = succeeds(&tmp, &["inspect", "p.flbake"]);
    let text = stdout(&out);
    assert!(text.contains("K = 8"), "{text}");
    assert!(text.contains("256×256, 9 levels"), "{text}");
    assert_eq!(text.lines().filter(|l| l.trim_start().starts_with(|c: char| c.is_ascii_digit())).count(), 8);
}

#[test]
fn render_ortho_writes_exr_and_png() {
    let tmp = Tmp::new("render");
    let out = succeeds(
        &tmp,
        &["render-ortho", "builtin:knit", "--method", "vmf", "--lod", "4", "--size", "32", "-o", "r.exr"],
    );
    assert!(stdout(&out).contains("relative MSE"), "{}", stdout(&out));
    let exr = image::open(tmp.path("r.exr")).unwrap();
    let png = image::open(tmp.path("r.png")).unwrap();
    assert_eq!((exr.width(), exr.height()), (32, 32));
    assert_eq!((png.width(), png.height()), (32, 32));
}

/// `render-ortho --environment` lights the plane with a built-in or an
/// equirectangular file: `reference` is the Monte Carlo estimate with its
/// standard error beside it, a method is scored against it with the
/// reference's noise floor and the cut's own error; the seed is recorded;
/// more lights bring vmf nearer; TT comes from the blurred map unless
/// `--env-tt lights`; `--wo` alone gives the view; a map that is not 2:1, a negative texel,
/// an unknown built-in or format, or a missing file is one line naming
/// it, and nothing is written.
#[test]
fn render_ortho_under_an_environment() {
    let tmp = Tmp::new("environment");
    let base = ["render-ortho", "builtin:knit", "--lod", "3", "--size", "16", "--spp", "64", "--environment"];
    let run = |env: &str, extra: &[&str], out: &str| {
        let args: Vec<&str> = [&base[..], &[env], extra, &["-o", out]].concat();
        stdout(&succeeds(&tmp, &args))
    };
    let text = run("builtin:studio", &["--method", "reference", "--seed", "5"], "mc.exr");
    assert!(
        text.contains("Monte Carlo reference under builtin:studio") && text.contains("64 directions, seed 5"),
        "{text}"
    );
    assert!(tmp.path("mc.stderr.exr").is_file() && tmp.path("mc.png").is_file());
    let score = |text: &str| -> f64 {
        let at = text.find("relative MSE ").expect("a score") + "relative MSE ".len();
        text[at..].split(';').next().unwrap().trim().parse().unwrap()
    };
    let few = run("builtin:studio", &["--method", "vmf", "--env-lights", "4"], "v4.exr");
    let many = run("builtin:studio", &["--method", "vmf", "--env-lights", "64"], "v64.exr");
    assert!(few.contains("vmf under builtin:studio as 4 lights") && few.contains("noise floor"), "{few}");
    assert!(score(&many) < score(&few), "64 lights {many} vs 4 lights {few}");
    // TT from the blurred map (the default) or from the lights; the view
    // alone with --wo.
    assert!(few.contains("for R and D, TT from the blurred map at -wo"), "{few}");
    let lights = run("builtin:studio", &["--method", "vmf", "--env-tt", "lights", "--wo", "60,250"], "vl.exr");
    assert!(lights.contains("as 16 lights at LoD 3 (view wo 60,250)"), "{lights}");
    fails(
        &tmp,
        &["render-ortho", "builtin:knit", "--wo", "60,250", "-o", "x.exr"],
        &["--wo needs --wi", "--environment"],
    );
    // An equirectangular file, and bad ones.
    let write = |name: &str, w: u32, h: u32, v: f32| {
        let img = image::Rgb32FImage::from_raw(w, h, vec![v; (w * h * 3) as usize]).unwrap();
        image::DynamicImage::ImageRgb32F(img).save(tmp.path(name)).unwrap();
    };
    write("grey.exr", 64, 32, 0.5);
    let text = run("grey.exr", &["--method", "naive"], "grey-out.exr");
    assert!(text.contains("naive under") && text.contains("grey.exr"), "{text}");
    write("square.exr", 32, 32, 0.5);
    write("negative.exr", 8, 4, -1.0);
    for (env, needles) in [
        ("square.exr", &["square.exr", "2:1", "32×32"][..]),
        ("negative.exr", &["negative.exr", "texel (0, 0)", "negative"]),
        ("builtin:moon", &["--environment", "'moon'", "sky or studio"]),
        ("sky.png", &["sky.png", ".exr or .hdr"]),
        ("missing.hdr", &["missing.hdr"]),
    ] {
        let args: Vec<&str> = [&base[..], &[env, "-o", "x.exr"]].concat();
        fails(&tmp, &args, needles);
    }
    fails(
        &tmp,
        &[&base[..], &["builtin:sky", "--env-lights", "0", "-o", "x.exr"]].concat(),
        &["--env-lights", "1..=256"],
    );
    fails(&tmp, &["render-ortho", "builtin:knit", "--spp", "64", "-o", "x.exr"], &["--environment"]);
    assert!(!tmp.path("x.exr").exists() && !tmp.path("x.png").exists());
}

#[test]
fn diff_scores_two_renders_and_names_mismatched_files() {
    let tmp = Tmp::new("diff");
    for (m, out) in [("vmf", "a.exr"), ("naive", "b.exr")] {
        succeeds(&tmp, &["render-ortho", "builtin:knit", "--method", m, "--lod", "3", "--size", "32", "-o", out]);
    }
    let same = stdout(&succeeds(&tmp, &["diff", "a.exr", "a.exr"]));
    assert!(same.contains("relative MSE 0.0000e0"), "{same}");
    let out = stdout(&succeeds(&tmp, &["diff", "b.exr", "a.exr", "--map", "m.png"]));
    let rel: f64 = out
        .lines()
        .find_map(|l| l.strip_prefix("relative MSE "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no relative MSE in {out}"));
    assert!(rel > 1e-4 && rel.is_finite(), "{out}");
    assert_eq!(image::open(tmp.path("m.png")).unwrap().width(), 32);
    succeeds(&tmp, &["render-ortho", "builtin:knit", "--lod", "3", "--size", "16", "-o", "c.exr"]);
    fails(&tmp, &["diff", "c.exr", "a.exr"], &["c.exr", "16×16", "a.exr", "32×32"]);
    fails(&tmp, &["diff", "missing.exr", "a.exr"], &["missing.exr"]);
}

#[test]
fn compare_writes_results_json() {
    let tmp = Tmp::new("compare");
    succeeds(&tmp, &["compare", "--patterns", "knit", "--configs", "B1", "--lods", "2", "--size", "32", "-o", "out"]);
    let text = std::fs::read_to_string(tmp.path("out/results.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let rows = json.as_array().expect("results.json is an array");
    assert_eq!(rows.len(), 5, "one row per method");
    // The one record of every sweep (`fiberlod_eval::record::Record`).
    let fields = ["scene", "pattern", "config", "level_kind", "level", "method", "mse", "rel_mse", "flip", "frame_ms"];
    for row in rows {
        for f in fields {
            assert!(row.get(f).is_some(), "row lacks {f}: {row}");
        }
        assert_eq!(row["pattern"], "knit");
        assert_eq!(row["config"], "B1");
        assert_eq!((row["level_kind"].as_str(), row["level"].as_f64()), (Some("lod"), Some(2.0)));
        for f in ["mse", "rel_mse", "flip", "frame_ms"] {
            assert!(row[f].as_f64().is_some_and(|v| v.is_finite() && v >= 0.0), "{f} in {row}");
        }
    }
    let mut methods: Vec<&str> = rows.iter().map(|r| r["method"].as_str().unwrap()).collect();
    methods.sort_unstable();
    assert_eq!(methods, ["moments", "naive", "toksvig", "vmf", "vmf-paper"]);
    for f in ["results.csv", "summary.md", "meta.json", "sheet_knit_B1.png"] {
        assert!(tmp.path("out").join(f).is_file(), "{f} missing");
    }
}

#[test]
fn help_of_every_subcommand() {
    let tmp = Tmp::new("help");
    let common = ["--patterns", "--configs", "--lods", "--size", "-k", "--seed", "--material"];
    let subcommands: &[(&str, &[&str])] = &[
        (
            "pattern",
            &[
                "[PATTERN]",
                "--wif",
                ".colour.png",
                "--output",
                "--resolution",
                "--repeats",
                "--yarn-width",
                "--twist",
                "--dip",
                "--seed",
                "--preview",
            ],
        ),
        ("bake", &["<MAP>", "-k", "--clusters", "--no-covariance", "--seed", "--output"]),
        ("inspect", &["<FILE>"]),
        ("diff", &["<TEST>", "<REFERENCE>", "--map", "--ppd"]),
        (
            "render-ortho",
            &[
                "<MAP>",
                "--method",
                "--config",
                "--wi",
                "--wo",
                "--lod",
                "--size",
                "--offset",
                "-k",
                "--bake",
                "--material",
                "--output",
            ],
        ),
        ("compare", &["--methods", "--images", "--output"]),
        ("demo", &["--output", "--size"]),
        ("check-lobes", &["--samples", "--angles", "--seed", "--methods", "--json"]),
        ("ablate", &["--output"]),
        (
            "video",
            &[
                "<SCENE>",
                "--path",
                "--frames",
                "--size",
                "--methods",
                "--spp",
                "--stochastic",
                "--light",
                "--msaa",
                "--fps",
                "--seed",
                "--ppd",
                "--output",
            ],
        ),
    ];
    let out = succeeds(&tmp, &["--help"]);
    for (name, _) in subcommands {
        assert!(stdout(&out).contains(name), "top-level help lacks {name}");
    }
    for &(name, options) in subcommands {
        let out = succeeds(&tmp, &[name, "--help"]);
        let text = stdout(&out);
        assert!(text.contains("--help"), "{name}: {text}");
        let sweep = matches!(name, "compare" | "ablate");
        for opt in options.iter().chain(if sweep { &common[..] } else { &[] }) {
            assert!(text.contains(opt), "{name} --help does not mention {opt}:\n{text}");
        }
    }
    let out = succeeds(&tmp, &["--version"]);
    assert!(stdout(&out).starts_with("fiberlod "), "{}", stdout(&out));
}

/// A twill woven from a WIF draft with red warp and blue weft, rendered on
/// the GPU: the colour map beside the tangent map (`pattern --wif` writes
/// it, the scene's loader picks it up) colours every method, `separate`
/// and the supersampled reference: TT and D take the yarn's colour, so the
/// back-lit plane's mean red and blue each exceed its green by 1.6×
/// (measured 2.1–3.2×; white yarn would give them equal); vmf keeps the
/// colour with each yarn's direction and `separate` (the mean colour) does
/// not, so their images differ, and vmf's blue-to-red ratio is nearer the
/// reference's (measured 1.176 and 1.068 against 1.164).
#[test]
fn render_a_coloured_weave() {
    let tmp = Tmp::new("colour");
    let wif = "[WIF]\nVersion=1.1\nDate=April 20, 1997\nDevelopers=wif@mhsoft.com\nSource Program=test\n\
               [CONTENTS]\nCOLOR PALETTE=yes\nWEAVING=yes\nWARP=yes\nWEFT=yes\nTHREADING=yes\nTIEUP=yes\n\
               TREADLING=yes\nCOLOR TABLE=yes\n[COLOR PALETTE]\nEntries=2\nRange=0,255\n[COLOR TABLE]\n\
               1=200,30,20\n2=20,40,210\n[WEAVING]\nShafts=4\nTreadles=4\n[WARP]\nThreads=4\nColor=1\n\
               [WEFT]\nThreads=4\nColor=2\n[THREADING]\n1=1\n2=2\n3=3\n4=4\n[TIEUP]\n1=1,2\n2=2,3\n3=3,4\n\
               4=4,1\n[TREADLING]\n1=1\n2=2\n3=3\n4=4\n";
    std::fs::write(tmp.path("twill.wif"), wif).unwrap();
    succeeds(&tmp, &["pattern", "--wif", "twill.wif", "--resolution", "64", "-o", "map.png"]);
    assert!(tmp.path("map.colour.png").exists());
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/plane-persp.toml");
    let text = std::fs::read_to_string(scene).unwrap();
    let map = tmp.path("map.png");
    let text =
        text.replace("\"builtin:knit\"", &format!("{:?}", map.to_str().unwrap())).replace("tiles = 160", "tiles = 40");
    std::fs::write(tmp.path("twill.toml"), text).unwrap();
    let scene = tmp.path("twill.toml");
    let scene = scene.to_str().unwrap();
    let load = |f: &str| fiberlod::Image::load_exr(&tmp.path(f)).unwrap();
    let mean = |img: &fiberlod::Image| img.data.iter().fold(glam::Vec3::ZERO, |a, v| a + *v);
    for m in ["naive", "moments", "vmf-paper", "vmf", "separate", "reference"] {
        let out = format!("{m}.exr");
        let mut args = vec!["render", scene, "--method", m, "--size", "48x27", "-o", &out];
        if m == "reference" {
            args.extend(["--spp", "16"]);
        }
        let run = tmp.run(&args);
        assert!(run.status.success(), "{m}: {}", stderr(&run));
        let c = mean(&load(&out));
        eprintln!("{m}: mean radiance {c}");
        assert!(c.x > 1.6 * c.y && c.z > 1.6 * c.y, "{m}: {c}");
    }
    let ratio = |f: &str| {
        let c = mean(&load(f));
        c.z / c.x
    };
    let (r, v, s) = (ratio("reference.exr"), ratio("vmf.exr"), ratio("separate.exr"));
    assert!((v - r).abs() < (s - r).abs(), "blue/red: vmf {v}, separate {s}, reference {r}");
    let (vmf, separate) = (load("vmf.exr"), load("separate.exr"));
    let differ = vmf
        .data
        .iter()
        .zip(&separate.data)
        .filter(|(a, b)| (**a - **b).abs().max_element() > 1e-3 * a.max_element())
        .count();
    assert!(differ > vmf.data.len() / 20, "separate differs from vmf in only {differ} pixels");
    // `--map` puts the woven map (and its colour map) on a shipped scene:
    // the same image as the scene file that names it.
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/plane-persp.toml");
    let args = ["render", shipped.to_str().unwrap(), "--map", "map.png", "--tiles", "40", "--size", "48x27"];
    succeeds(&tmp, &[&args[..], &["-o", "flag.exr"]].concat());
    assert_eq!(load("flag.exr").data, vmf.data, "render --map draws what texture.map draws");
    fails(&tmp, &[&args[..2], &["--map", "none.png", "-o", "x.exr"]].concat(), &["none.png"]);
}

/// `fiberlod render` on a shipped scene: prints the adapter, writes EXR and
/// PNG; a bad scene names the file and the field (before any GPU work).
#[test]
fn render_a_shipped_scene() {
    let tmp = Tmp::new("render");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/dress.toml");
    let scene = scene.to_str().unwrap();
    let args = ["render", scene, "--size", "48x40", "-o", "dress.exr"];
    let out = tmp.run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stdout(&out).contains("GPU: "), "{}", stdout(&out));
    assert!(tmp.path("dress.exr").exists() && tmp.path("dress.png").exists());
    let args = ["render", scene, "--method", "reference", "--spp", "4", "--size", "24x20", "-o", "ref.exr"];
    let out = tmp.run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(tmp.path("ref.exr").exists() && tmp.path("ref.stderr.exr").exists() && tmp.path("ref.png").exists());
    assert!(stdout(&out).contains("4 spp, seed 1"), "{}", stdout(&out));
    let args = ["render", scene, "--size", "48x40", "--msaa", "4", "-o", "dress4.exr"];
    let out = tmp.run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(tmp.path("dress4.exr").exists());
    let args = ["render", scene, "--msaa", "2"];
    assert_error(&tmp.run(&args), &args, &["--msaa 2"]);
    let args = ["render", scene, "--size", "48x40", "--anisotropy", "16", "-o", "dress-aniso.exr"];
    let out = tmp.run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(tmp.path("dress-aniso.exr").exists());
    let args = ["render", scene, "--anisotropy", "17"];
    assert_error(&tmp.run(&args), &args, &["--anisotropy 17", "1..=16"]);
    let text = std::fs::read_to_string(scene).unwrap().replace("[render]\n", "[render]\ntaps = 4\n");
    std::fs::write(tmp.path("taps4.toml"), text).unwrap();
    let args = ["render", "taps4.toml", "--size", "48x40", "--anisotropy", "8", "-o", "dress-taps4-aniso.exr"];
    let out = tmp.run(&args);
    assert!(out.status.success(), "taps and anisotropy compose: {}", stderr(&out));
    assert!(tmp.path("dress-taps4-aniso.exr").exists());
    let args = ["render", scene, "--taps", "3"];
    assert_error(&tmp.run(&args), &args, &["--taps 3", "1 or 4"]);
    let args = ["render", scene, "--size", "24x20", "--ssaa", "2", "-o", "dress-ssaa.exr"];
    let out = tmp.run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(tmp.path("dress-ssaa.exr").exists());
    let args = ["render", scene, "--ssaa", "0"];
    assert_error(&tmp.run(&args), &args, &["--ssaa 0", "1, 2, 3 or 4"]);
    // Frame-aware filtering is the scene's default; the flag turns it off,
    // which changes the folded dress's image.
    let args = ["render", scene, "--size", "48x40", "--frame-aware", "false", "-o", "dress-flat.exr"];
    let out = tmp.run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let load = |f: &str| fiberlod::Image::load_exr(&tmp.path(f)).unwrap();
    let (on, off) = (load("dress.exr"), load("dress-flat.exr"));
    assert_ne!(on.data, off.data, "frame-aware filtering changes a folded mesh");
    // f32 storage: vmf's statistics without f16 rounding (and without its
    // node floor) change the image, by little.
    let args = ["render", scene, "--size", "48x40", "--storage", "f32", "-o", "dress-f32.exr"];
    let out = tmp.run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let f32 = load("dress-f32.exr");
    assert_ne!(on.data, f32.data, "f32 storage changes the image");
    let err = fiberlod::metrics::rel_mse(&f32, &on).unwrap();
    assert!(err < 1e-2, "f32 against f16 storage: relative MSE {err:.2e}");
    let args = ["render", scene, "--storage", "f8"];
    assert_error(&tmp.run(&args), &args, &["f8", "f16 or f32"]);
    let args = ["render", scene, "--frame-aware", "maybe"];
    assert_error(&tmp.run(&args), &args, &["--frame-aware", "maybe"]);
    let args = ["render", scene, "--size", "3000x20", "--ssaa", "3"];
    assert_error(&tmp.run(&args), &args, &["--size 3000x20 × ssaa 3"]);
    let args = ["render", scene, "--method", "reference", "--spp", "0"];
    assert_error(&tmp.run(&args), &args, &["--spp 0"]);
    // One sample has no standard error to write beside the image.
    let args = ["render", scene, "--method", "reference", "--spp", "1"];
    assert_error(&tmp.run(&args), &args, &["--spp 1", "2..=65536"]);
    let text = std::fs::read_to_string(scene).unwrap().replace("fov_deg = 35.0", "fov_deg = 0.0");
    std::fs::write(tmp.path("bad.toml"), text).unwrap();
    let args = ["render", "bad.toml", "-o", "x.exr"];
    assert_error(&tmp.run(&args), &args, &["bad.toml", "camera.fov_deg"]);
    let args = ["render", "missing.toml"];
    assert_error(&tmp.run(&args), &args, &["missing.toml"]);
    // A mesh file, relative to the scene file; a broken one names both files.
    quad_scene(&tmp, "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n");
    let args = ["render", "quad.toml", "--size", "32x18", "-o", "quad.exr"];
    let out = tmp.run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    std::fs::write(tmp.path("quad.obj"), "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n").unwrap();
    assert_error(&tmp.run(&args), &args, &["quad.toml", "quad.obj", "texture coordinates"]);
}

/// Writes `quad.obj` (the given OBJ text) and `quad.toml`, plane-persp
/// with the plane replaced by that mesh file; returns the scene's text.
fn quad_scene(tmp: &Tmp, obj: &str) -> String {
    std::fs::write(tmp.path("quad.obj"), obj).unwrap();
    let plane =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/plane-persp.toml")).unwrap();
    let quad = plane.replace("kind = \"plane\"\nsize = 40.0", "kind = \"file\"\npath = \"quad.obj\"");
    assert_ne!(quad, plane);
    std::fs::write(tmp.path("quad.toml"), &quad).unwrap();
    quad
}

/// `render --tiles` and `--rotate` replace the scene's texture.tiles and
/// texture.rotation_deg: each changes the image of a mesh file, `--rotate`
/// draws exactly what the same turn in the scene file draws, and bad
/// values are refused naming the flag or the field. A mesh whose
/// belt has no UVs draws the rest with a warning naming it; a Draco file
/// is refused in one line saying what to do.
#[test]
fn render_tiles_and_turns_the_map_and_reports_skipped_parts() {
    let tmp = Tmp::new("render-map");
    let quad = quad_scene(
        &tmp,
        "o cloth\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n\
o belt\nv -1 -2 0\nv 1 -2 0\nv 1 -1.5 0\nf 5 6 7\n",
    );
    let render = |args: &[&str]| {
        let out = tmp.run(args);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
        out
    };
    let out = render(&["render", "quad.toml", "--size", "32x18", "-o", "quad.exr"]);
    let err = stderr(&out);
    let warnings: Vec<&str> = err.lines().filter(|l| l.starts_with("warning: ")).collect();
    assert!(
        !warnings.is_empty()
            && warnings
                .iter()
                .all(|l| l.ends_with("quad.obj: skipped object 'belt': it has no texture coordinates (vt)")),
        "{err}"
    );
    render(&["render", "quad.toml", "--size", "32x18", "--tiles", "3", "-o", "tiled.exr"]);
    render(&["render", "quad.toml", "--size", "32x18", "--rotate", "-30", "-o", "turned.exr"]);
    let load = |f: &str| fiberlod::Image::load_exr(&tmp.path(f)).unwrap();
    let base = load("quad.exr");
    assert_ne!(base.data, load("tiled.exr").data, "--tiles changes the image");
    assert_ne!(base.data, load("turned.exr").data, "--rotate changes the image");
    let turned_in_file = quad.replace("tiles = ", "rotation_deg = -30.0\ntiles = ");
    assert_ne!(turned_in_file, quad);
    std::fs::write(tmp.path("turned.toml"), &turned_in_file).unwrap();
    render(&["render", "turned.toml", "--size", "32x18", "-o", "turned-file.exr"]);
    assert_eq!(load("turned.exr").data, load("turned-file.exr").data, "--rotate is texture.rotation_deg");
    for (flag, value, needles) in [
        ("--tiles", "0", ["--tiles = 0", "positive"]),
        ("--tiles", "inf", ["--tiles = inf", "positive"]),
        ("--rotate", "nan", ["--rotate = NaN", "±360"]),
        ("--rotate", "400", ["--rotate = 400", "±360"]),
    ] {
        let args = ["render", "quad.toml", flag, value, "-o", "x.exr"];
        assert_error(&tmp.run(&args), &args, &needles);
    }
    std::fs::write(tmp.path("bad.toml"), quad.replace("tiles = ", "rotation_deg = nan\ntiles = ")).unwrap();
    let args = ["render", "bad.toml", "-o", "x.exr"];
    assert_error(&tmp.run(&args), &args, &["bad.toml", "texture.rotation_deg"]);
    // A Draco-compressed glTF: one line naming the file, the extension and a fix.
    std::fs::write(
        tmp.path("coat.gltf"),
        r#"{"asset":{"version":"2.0"},"extensionsUsed":["KHR_draco_mesh_compression"],
"extensionsRequired":["KHR_draco_mesh_compression"],"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0,"TEXCOORD_0":1},"indices":2,"extensions":
{"KHR_draco_mesh_compression":{"bufferView":0,"attributes":{"POSITION":0,"TEXCOORD_0":1}}}}]}],
"buffers":[{"byteLength":4,"uri":"data:application/octet-stream;base64,AAAAAA=="}],
"bufferViews":[{"buffer":0,"byteLength":4}],
"accessors":[{"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
{"componentType":5126,"count":3,"type":"VEC2"},{"componentType":5123,"count":3,"type":"SCALAR"}]}"#,
    )
    .unwrap();
    std::fs::write(tmp.path("coat.toml"), quad.replace("quad.obj", "coat.gltf")).unwrap();
    let args = ["render", "coat.toml", "-o", "x.exr"];
    assert_error(&tmp.run(&args), &args, &["coat.toml", "coat.gltf", "KHR_draco_mesh_compression", "gltf-transform"]);
}

/// A scene may name a `.flbake` (relative to itself) instead of a map, and
/// replace material parameters; errors name the scene and the field.
#[test]
fn render_a_scene_from_a_bake_file_with_material_overrides() {
    let tmp = Tmp::new("render-bake");
    let out = tmp.run(&["bake", "builtin:plain", "-k", "4", "-o", "plain.flbake"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let plane =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/plane-persp.toml")).unwrap();
    let baked = plane
        .replace("map = \"builtin:knit\"", "bake = \"plain.flbake\"")
        .replace("preset = \"demo\"", "preset = \"demo\"\nbeta_r_deg = 8.0\na_d = [0.1, 0.05, 0.02]");
    assert_ne!(baked, plane);
    std::fs::write(tmp.path("baked.toml"), &baked).unwrap();
    let args = ["render", "baked.toml", "--size", "32x18", "-o", "baked.exr"];
    let out = tmp.run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(tmp.path("baked.exr").exists() && tmp.path("baked.png").exists());
    std::fs::write(tmp.path("gone.toml"), baked.replace("plain.flbake", "gone.flbake")).unwrap();
    let args = ["render", "gone.toml", "-o", "x.exr"];
    assert_error(&tmp.run(&args), &args, &["gone.toml", "texture.bake", "gone.flbake"]);
    std::fs::write(tmp.path("both.toml"), baked.replace("bake = ", "map = \"builtin:knit\"\nbake = ")).unwrap();
    let args = ["render", "both.toml", "-o", "x.exr"];
    assert_error(&tmp.run(&args), &args, &["both.toml", "texture.map", "texture.bake"]);
    std::fs::write(tmp.path("cold.toml"), baked.replace("beta_r_deg = 8.0", "beta_r_deg = 0.0")).unwrap();
    let args = ["render", "cold.toml", "-o", "x.exr"];
    assert_error(&tmp.run(&args), &args, &["cold.toml", "material.beta_r_deg"]);
}

/// `fiberlod bench` at toy sizes: the timing table with the shader's layer
/// counts and each method's texture memory, the texture-rate floors, the
/// same in `--json`, and its input checks. The still-frame equal-error
/// comparison it used to print is gone (`fiberlod video`'s temporal table
/// replaced it), and its flags with it.
#[test]
fn bench_reports_ratios_fetches_and_memory() {
    let tmp = Tmp::new("bench");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/plane-persp.toml");
    let scene = scene.to_str().unwrap();
    let args = ["bench", scene, "--size", "32x18", "--frames", "1", "--json", "bench.json"];
    let out = succeeds(&tmp, &args);
    let text = stdout(&out);
    let wants = [
        "| vmf |",
        "layers fetched per pixel",
        "texture memory (its layers)",
        "RTX 2070: 144 TMUs × 1620 MHz = 233.3 GTexel/s → vmf ≥",
        "| vmf, frame-aware off |",
        "frame-aware filtering (render.frame_aware): on",
        "ratio to naive",
    ];
    for want in wants {
        assert!(text.contains(want), "expected {want:?} in:\n{text}");
    }
    assert!(!text.contains("equal-error"), "{text}");
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(tmp.path("bench.json")).unwrap()).unwrap();
    let methods = json["methods"].as_array().unwrap();
    let names: Vec<&str> = methods.iter().map(|m| m["method"].as_str().unwrap()).collect();
    assert_eq!(names, ["naive", "toksvig", "moments", "vmf-paper", "vmf"]);
    let layers: Vec<f64> = methods.iter().map(|m| m["layers_per_pixel"].as_f64().unwrap()).collect();
    // plane-persp's anisotropic lookups: more than one per pixel.
    assert!(layers[0] >= 1.0 && layers[2] == 3.0 * layers[0] && layers[4] > 16.0 * layers[0], "{layers:?}");
    for m in methods {
        assert!(m["frame_ms"].as_f64().unwrap() > 0.0 && m["ratio_to_naive"].as_f64().unwrap() > 0.0, "{m}");
    }
    // The built-in 256² knit at K = 16 in the compact layout: 40 rgba16float layers from 64² down, and level
    // 0 packed in 8 bytes per texel; in the full layout 40 layers from 256².
    assert_eq!(methods[4]["texture_bytes"].as_u64(), Some(40 * 5_461 * 8 + 256 * 256 * 8));
    assert!(json.get("equal_error").is_none(), "{json}");
    let variants = json["variants"].as_array().unwrap();
    assert_eq!(variants.len(), 5);
    assert_eq!(variants[2]["variant"], "full layout");
    assert_eq!(variants[2]["texture_bytes"].as_u64(), Some(40 * 87_381 * 8));
    // vmf under one light and eight (plane-persp's one, then seven
    // directional ones): the same layers fetched, the ratio reported.
    assert_eq!((&variants[3]["variant"], &variants[4]["variant"]), (&"1 light".into(), &"8 lights".into()));
    assert_eq!(variants[3]["layers_per_pixel"], variants[4]["layers_per_pixel"]);
    assert!(json["eight_lights_x_one"].as_f64().unwrap() > 0.0, "{json}");
    assert!(text.contains("| vmf, 8 lights |") && text.contains("× one light's frame"), "{text}");
    let args = ["bench", scene, "--json", "no/such/dir/b.json"];
    assert_error(&tmp.run(&args), &args, &["--json", "no/such/dir"]);
    let args = ["bench", scene, "--frames", "0"];
    assert_error(&tmp.run(&args), &args, &["--frames"]);
    let args = ["bench", scene, "--storage", "f8"];
    assert_error(&tmp.run(&args), &args, &["f8", "f16 or f32"]);
}

/// `fiberlod bench --isa`: every method's mesh-pass and exported fragment
/// shader compiled by ACO on the five RADV null devices, with its figures
/// and ratios to naive, in a table and in `--json`; naive is the cheapest
/// by instructions on every chip, and vmf the dearest. Without RADV it says
/// so in one line and fails.
#[test]
fn bench_isa_compiles_every_method_on_five_chips() {
    let tmp = Tmp::new("isa");
    let out = succeeds(&tmp, &["bench", "--isa", "--json", "isa.json"]);
    let text = stdout(&out);
    for chip in ["gfx1100 (RDNA3)", "navi21 (RDNA2)", "navi10 (RDNA1)", "vega10 (GCN5)", "polaris10 (GCN4)"] {
        assert!(text.contains(chip), "{chip} missing:\n{text}");
    }
    assert!(text.contains("| export | vmf |") && text.contains("| mesh | naive |"), "{text}");
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(tmp.path("isa.json")).unwrap()).unwrap();
    let chips = json["chips"].as_array().unwrap();
    assert_eq!(chips.len(), 5);
    for c in chips {
        let rows = c["rows"].as_array().unwrap();
        assert_eq!(rows.len(), 10, "{}", c["chip"]);
        for shader in ["mesh", "export"] {
            let of = |m: &str| rows.iter().find(|r| r["shader"] == shader && r["method"] == m).unwrap();
            let instr = |m: &str| of(m)["stats"]["instructions"].as_f64().unwrap();
            assert_eq!(of("naive")["instructions_x_naive"].as_f64(), Some(1.0));
            for m in ["toksvig", "moments", "vmf-paper", "vmf"] {
                assert!(instr(m) >= instr("naive"), "{} {shader}: {m} below naive", c["chip"]);
            }
            assert!(instr("vmf") > 2.0 * instr("naive"), "{} {shader}", c["chip"]);
            let s = &of("vmf")["stats"];
            assert!(s["vgprs"].as_f64().unwrap() > 0.0 && s["waves_per_simd"].as_f64().unwrap() >= 1.0, "{s}");
        }
        // vmf's mesh pass compiled for 1 and 8 lights: the loop over lights
        // costs code, and the one-light row is the ratios' base.
        let lights = c["lights"].as_array().unwrap();
        assert_eq!(
            lights.iter().map(|r| r["shader"].as_str().unwrap()).collect::<Vec<_>>(),
            ["mesh, 1 light", "mesh, 8 lights"]
        );
        assert_eq!(lights[0]["instructions_x_naive"].as_f64(), Some(1.0));
        assert!(lights[1]["instructions_x_naive"].as_f64().unwrap() > 1.0, "{}", c["chip"]);
    }
    // No Vulkan driver at all: one line naming what to install.
    let out = Command::new(env!("CARGO_BIN_EXE_fiberlod"))
        .args(["bench", "--isa"])
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .current_dir(&tmp.0)
        .output()
        .unwrap();
    assert_error(&out, &["bench", "--isa"], &["no RADV null device for gfx1100", "mesa-vulkan-drivers"]);
}

/// `fiberlod tiers`, small: every tier and both baselines, each tier's
/// accuracy on the demo's sweep against the vmf tier's (desktop reads the
/// same bake, so the same numbers; mobile's K = 4 loses), the mobile
/// tier's 12 layers counted by the shader, ACO's figures on five chips,
/// and the budget check in the table.
#[test]
fn tiers_measures_every_rung_of_the_ladder() {
    let tmp = Tmp::new("tiers");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/plane-persp.toml");
    let scene = scene.to_str().unwrap();
    let args = ["tiers", scene, "--size", "64x36", "--frames", "1", "--sweep-size", "16", "--json", "t.json"];
    let out = succeeds(&tmp, &args);
    let text = stdout(&out);
    assert!(text.contains("| mobile | vmf, K = 4, full layout") && text.contains("The mobile tier's budget"), "{text}");
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(tmp.path("t.json")).unwrap()).unwrap();
    let rungs = json["rungs"].as_array().unwrap();
    let names: Vec<&str> = rungs.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["vmf", "desktop", "mobile", "moments", "naive"]);
    let rung = |n: &str| rungs.iter().find(|r| r["name"] == n).unwrap();
    let rel = |n: &str, i: usize| rung(n)["accuracy"][i]["rel_mse"].as_f64().unwrap();
    for i in 0..2 {
        assert_eq!(rung("vmf")["accuracy"][i]["x_vmf"].as_f64(), Some(1.0));
        assert_eq!(rel("desktop", i), rel("vmf", i));
        assert!(rel("vmf", i) < rel("mobile", i) && rel("mobile", i) < rel("moments", i), "pattern {i}");
    }
    let mobile = rung("mobile");
    assert_eq!((mobile["k"].as_u64(), mobile["layout"].as_str()), (Some(4), Some("full")));
    assert_eq!(mobile["max_layers_per_lookup"].as_u64(), Some(12));
    let layers = mobile["layers_per_pixel"].as_f64().unwrap();
    assert!(layers > 4.0 && layers <= 12.0, "{layers}");
    assert_eq!(rung("naive")["layers_per_pixel"].as_f64(), Some(1.0));
    for r in rungs {
        let chips = r["chips"].as_array().unwrap();
        assert_eq!(chips.len(), 5, "{}: {:?}", r["name"], json["notes"]);
        for c in chips {
            assert!(
                c["export"]["vgprs"].as_f64().unwrap() > 0.0 && c["mesh"]["waves_per_simd"].as_f64().unwrap() >= 1.0
            );
        }
    }
    // desktop drops the compact gather: fewer registers than vmf on navi21.
    let vgprs = |n: &str| rung(n)["chips"][1]["export"]["vgprs"].as_f64().unwrap();
    assert_eq!(rung("vmf")["chips"][1]["chip"], "navi21");
    assert!(vgprs("desktop") < vgprs("vmf"), "{} vs {}", vgprs("desktop"), vgprs("vmf"));
    let bad = ["tiers", scene, "--frames", "0"];
    assert_error(&tmp.run(&bad), &bad, &["--frames 0", "1 to"]);
    let bad = ["tiers", "nowhere.toml", "--sweep-size", "8"];
    assert_error(&tmp.run(&bad), &bad, &["nowhere.toml"]);
}

/// `fiberlod export --tier`: the tier's method, K and layout, written; the
/// flags it sets cannot be given beside it.
#[test]
fn export_writes_a_tier() {
    let tmp = Tmp::new("export-tier");
    let out = succeeds(&tmp, &["export", "builtin:knit", "--tier", "mobile", "-o", "m"]);
    assert!(stdout(&out).contains("at tier mobile (K = 4, full layout"), "{}", stdout(&out));
    let manifest = std::fs::read_to_string(tmp.path("m/manifest.json")).unwrap();
    let manifest: serde_json::Value = serde_json::from_str(&manifest).unwrap();
    assert_eq!((manifest["layout"].as_str(), manifest["bake"]["k"].as_u64()), (Some("full"), Some(4)), "{manifest}");
    let bad = ["export", "builtin:knit", "--tier", "mobile", "-k", "8", "-o", "x"];
    assert_error(&tmp.run(&bad), &bad, &["--tier", "--k"]);
    let bad = ["export", "builtin:knit", "--tier", "phone", "-o", "x"];
    assert_error(&tmp.run(&bad), &bad, &["phone", "vmf, desktop, mobile"]);
    // A bake keeps its K: one of another K than the tier's is refused.
    succeeds(&tmp, &["bake", "builtin:knit", "-k", "16", "-o", "k16.flbake"]);
    let bad = ["export", "k16.flbake", "--tier", "mobile", "-o", "x"];
    assert_error(&tmp.run(&bad), &bad, &["--tier mobile needs K = 4", "k16.flbake", "K = 16"]);
    assert!(!tmp.path("x").exists());
}

/// Every option of every subcommand, as `--help` lists it: `(subcommand,
/// short letter if any, long name)`.
fn all_options(tmp: &Tmp) -> Vec<(String, Option<char>, String)> {
    let subcommands = [
        "pattern",
        "bake",
        "inspect",
        "render-ortho",
        "compare",
        "demo",
        "check-lobes",
        "ablate",
        "diff",
        "render",
        "bench",
        "tiers",
        "eval",
        "video",
        "view",
        "export",
    ];
    let mut out = Vec::new();
    for sub in subcommands {
        let help = String::from_utf8_lossy(&succeeds(tmp, &[sub, "--help"]).stdout).into_owned();
        for line in help.lines().map(str::trim_start).filter(|l| l.starts_with('-')) {
            let mut short = None;
            let mut rest = line;
            if let Some(r) = line.strip_prefix('-').filter(|r| !r.starts_with('-')) {
                short = r.chars().next();
                rest = r[1..].trim_start_matches(',').trim_start();
            }
            if let Some(long) = rest.strip_prefix("--") {
                let name: String = long.chars().take_while(|c| c.is_alphanumeric() || *c == '-').collect();
                out.push((sub.to_string(), short, name));
            }
        }
    }
    out
}

/// Flags that mean the same thing are spelled the same in every
/// subcommand: a long name always has the same short letter (or none), a
/// short letter always stands for the same long name, and the cluster
/// count is `-k`/`--k` wherever it is taken (eval's was `--k` alone).
#[test]
fn flags_are_spelled_the_same_everywhere() {
    let tmp = Tmp::new("flags");
    let opts = all_options(&tmp);
    assert!(opts.len() > 60, "{} options found", opts.len());
    for (sub, short, long) in &opts {
        for (sub2, short2, long2) in &opts {
            if long == long2 {
                assert_eq!(short, short2, "--{long}: -{short:?} in {sub} but -{short2:?} in {sub2}");
            }
            if short.is_some() && short == short2 {
                assert_eq!(long, long2, "-{}: --{long} in {sub} but --{long2} in {sub2}", short.unwrap());
            }
        }
    }
    for sub in ["bake", "render-ortho", "compare", "ablate", "eval"] {
        assert!(
            opts.iter().any(|(s, short, long)| s == sub && *short == Some('k') && long == "k"),
            "{sub} does not take the cluster count as -k/--k"
        );
        for spelling in ["-k", "--k"] {
            let mut args = vec![sub];
            if matches!(sub, "bake" | "render-ortho") {
                args.push("builtin:knit");
            }
            args.extend([spelling, "0"]);
            if sub == "bake" {
                args.extend(["-o", "x.flbake"]);
            }
            let line = fails(&tmp, &args, &[]);
            assert!(line.contains("-k") && line.contains("1..=64"), "{args:?}: {line}");
        }
    }
}

/// Values that mean the same thing are written the same in every
/// subcommand (issue 27, 9): every `--size` takes `N` and `NxN` (compare
/// took `128` but refused `128x128`), and a pattern is `knit` or
/// `builtin:knit` wherever one is named (`pattern` refused the second).
/// Each value is parsed and the command stopped by a flag that does not
/// exist, so the test runs nothing.
#[test]
fn values_are_spelled_the_same_everywhere() {
    let tmp = Tmp::new("values");
    let opts = all_options(&tmp);
    let parses = |args: &[&str]| {
        let mut a = args.to_vec();
        a.push("--no-such-flag");
        let err = stderr(&tmp.run(&a));
        assert!(err.contains("unexpected argument '--no-such-flag'"), "{args:?} did not parse: {err}");
    };
    let sized: Vec<&String> = opts.iter().filter(|(_, _, long)| long == "size").map(|(s, _, _)| s).collect();
    assert!(sized.len() >= 7, "{sized:?}");
    for sub in sized {
        for v in ["16", "16x16", "16X16"] {
            parses(&[sub, "--size", v]);
        }
    }
    for v in ["knit", "builtin:knit", "Knit"] {
        parses(&["pattern", v]);
    }
    let patterned: Vec<&String> = opts.iter().filter(|(_, _, long)| long == "patterns").map(|(s, _, _)| s).collect();
    assert_eq!(patterned, ["compare", "ablate"]);
    for sub in patterned {
        parses(&[sub, "--patterns", "builtin:knit,plain,builtin:satin"]);
    }
}

/// `fiberlod video` on plane-persp, tiny: every sequence's video, frames
/// and scores; stochastic supersampling at 1 spp flickers far more than at
/// 16 (its noise variance is 16 times larger: held to 8×, for the
/// reference's floor in both); the folder is replaced whole by a rerun and
/// never left half-written; bad input is refused before any work.
#[test]
fn video_writes_videos_frames_and_the_temporal_table() {
    let tmp = Tmp::new("video");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/plane-persp.toml");
    let scene = scene.to_str().unwrap();
    let args = [
        "video",
        scene,
        "--frames",
        "6",
        "--size",
        "64x36",
        "--spp",
        "64",
        "--stochastic",
        "1,16",
        "--methods",
        "naive,vmf",
        "-o",
        "v",
    ];
    let out = succeeds(&tmp, &args);
    assert!(stdout(&out).contains("| stochastic 16 spp |"), "{}", stdout(&out));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path("v/temporal.json")).unwrap()).unwrap();
    let seqs = json["sequences"].as_array().unwrap();
    let names: Vec<&str> = seqs.iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(names[..5], ["reference", "naive", "vmf", "ss1", "ss16"]);
    // vmf's cost over naive's, measured twice in the run (lavapipe's frame
    // time, ACO's throughput estimate on navi21), each with the stochastic
    // baseline of that many samples per pixel, and the table comparing them.
    let costs = json["equal_cost"].as_array().unwrap();
    assert_eq!(costs.len(), 2, "{:?}", json["equal_cost_notes"]);
    for c in costs {
        let (ratio, spp) = (c["ratio"].as_f64().unwrap(), c["spp"].as_u64().unwrap());
        assert!(ratio > 1.0 && spp == ratio.ceil() as u64, "{c}");
        assert!(names.contains(&format!("ss{spp}").as_str()), "{names:?} lacks ss{spp}");
    }
    let added: Vec<String> = costs.iter().map(|c| format!("ss{}", c["spp"])).collect();
    assert!(names[5..].iter().all(|n| added.iter().any(|a| a == n)), "{names:?}: only the equal-cost tracks follow");
    let md = std::fs::read_to_string(tmp.path("v/temporal.md")).unwrap();
    assert!(md.contains("At equal cost") && md.contains("| vmf lower on both |"), "{md}");
    assert_eq!(json["frames"], 6);
    assert_eq!(json["seed"], 1);
    let flicker = |i: usize| seqs[i]["flicker"].as_f64().unwrap();
    let floor = json["noise_floor"]["flicker"].as_f64().unwrap();
    assert!(floor > 0.0 && flicker(4) > floor, "ss16 {} floor {floor}", flicker(4));
    assert!(flicker(3) > 8.0 * flicker(4), "ss1 {} vs ss16 {}", flicker(3), flicker(4));
    for s in seqs {
        assert_eq!(s["flicker_per_step"].as_array().unwrap().len(), 6);
        assert!(s["mean_flip"].as_f64().is_some());
        let video = s["video"].as_str().unwrap();
        assert!(tmp.path("v").join(video).is_file(), "{video}");
        let name = s["name"].as_str().unwrap();
        let frame = image::open(tmp.path("v/frames").join(name).join("00005.png")).unwrap();
        assert_eq!((frame.width(), frame.height()), (64, 36));
    }
    for f in ["temporal.md", "flicker.svg", "flicker.png"] {
        assert!(tmp.path("v").join(f).is_file(), "{f}");
    }
    assert!(tmp.path("v").join(json["side_by_side"].as_str().unwrap()).is_file());
    // A rerun replaces the folder; nothing is left beside it.
    succeeds(&tmp, &args);
    let left: Vec<String> =
        std::fs::read_dir(&tmp.0).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
    assert_eq!(left, ["v"], "staging folders left behind");
    // Bad input.
    let bad = ["video", scene, "--frames", "1", "-o", "w"];
    assert_error(&tmp.run(&bad), &bad, &["--frames 1", "two frames"]);
    let bad = ["video", scene, "--methods", "vmf,naive,vmf", "-o", "w"];
    assert_error(&tmp.run(&bad), &bad, &["--methods", "'vmf' is listed twice"]);
    let bad = ["video", scene, "--path", "spiral", "-o", "w"];
    assert_error(&tmp.run(&bad), &bad, &["spiral", "dolly or orbit"]);
    std::fs::create_dir(tmp.path("mine")).unwrap();
    std::fs::write(tmp.path("mine/notes.txt"), "keep").unwrap();
    let bad = ["video", scene, "--frames", "2", "--size", "16x9", "-o", "mine"];
    assert_error(&tmp.run(&bad), &bad, &["mine: holds ", "and no fiberlod-files.txt"]);
    assert_eq!(std::fs::read_to_string(tmp.path("mine/notes.txt")).unwrap(), "keep");
    assert!(!tmp.path("w").exists());
}
