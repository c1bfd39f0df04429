//! The light cut's error per lobe, and the TT estimate proposed to replace
//! it (MATH.md §11.4). Run with
//! `cargo test --release -p fiberlod --lib environment::study -- --ignored --nocapture --test-threads=1`;
//! it prints the tables the doc quotes (about a minute).

use crate::texture::{generate, Pattern, PatternParams};
use glam::{DVec3, Vec3};

/// The knit at 64², a 16² view at LoD 2 (4 × 4 texels a pixel), the demo
/// material with one lobe at a time, under both built-ins, against a
/// 4096-direction reference.
fn setup() -> (crate::TangentMap, crate::ortho::OrthoView, crate::Params) {
    let map = generate(Pattern::Knit, &PatternParams { resolution: 64, ..PatternParams::default_for(Pattern::Knit) })
        .expect("the knit");
    (map, crate::ortho::OrthoView { width: 16, height: 16, lod: 2.0, offset: (0.0, 0.0) }, crate::Preset::Demo.params())
}

/// The exact image under `lights` (the cut's own error, no filter's).
fn under_lights(
    map: &crate::TangentMap,
    p: &crate::Params,
    view: &crate::ortho::OrthoView,
    lights: &[super::EnvLight],
    wo: Vec3,
) -> crate::Image {
    let mut img = crate::Image::new(view.width, view.height);
    for l in lights {
        let one = crate::reference::render(map, p, view, l.direction, wo);
        img.data.iter_mut().zip(&one.data).for_each(|(c, v)| *c += *v * l.irradiance);
    }
    img
}

/// The studies' reference: 4096 directions, seed 1.
fn reference(
    map: &crate::TangentMap,
    p: &crate::Params,
    view: &crate::ortho::OrthoView,
    wo: Vec3,
    env: &super::Environment,
) -> super::reference::EnvReference {
    let directions = super::reference::Directions { count: 4096, seed: 1 };
    super::reference::render(map, p, view, wo, env, directions, |_, _| {}).expect("reference")
}

/// Per lobe (the other two albedos zeroed), the relative MSE of the
/// exact image under a cut of 4, 16 and 64 lights against the Monte Carlo
/// reference, and the ratio of their means. The cut holds D and R at 16
/// lights and loses TT until 64: TT looks through the cloth at the dim
/// half of the map, which a power-driven cut gives few, wide regions
/// whose one point each the narrow TT lobe misses.
#[test]
#[ignore = "a study: prints MATH.md §11.4's tables"]
fn per_lobe_error_of_the_cut() {
    let (map, view, base) = setup();
    let wo = crate::ortho::config("F1").expect("F1").wo();
    eprintln!("| environment | lobe | noise floor | 4 lights | 16 lights | 64 lights |");
    eprintln!("|---|---|---|---|---|---|");
    for name in super::builtin::NAMES {
        let env = super::builtin::by_name(name).expect("a built-in");
        for (lobe, p) in [
            ("R", crate::Params { a_tt: Vec3::ZERO, a_d: Vec3::ZERO, ..base }),
            ("TT", crate::Params { a_r: Vec3::ZERO, a_d: Vec3::ZERO, ..base }),
            ("D", crate::Params { a_r: Vec3::ZERO, a_tt: Vec3::ZERO, ..base }),
        ] {
            let mc = reference(&map, &p, &view, wo, &env);
            let mut row = format!("| {name} | {lobe} | {:.1e} |", mc.noise_floor());
            for m in [4, 16, 64] {
                let img = under_lights(&map, &p, &view, &super::cut(&env, m).expect("cut"), wo);
                let e = crate::metrics::rel_mse(&img, &mc.mean).expect("same size");
                row += &format!(" {e:.1e} (mean ×{:.2}) |", img.mean().x / mc.mean.mean().x);
                if lobe == "D" && m >= 16 {
                    assert!(e < 1e-3, "{name} D at {m} lights: {e}");
                }
            }
            eprintln!("{row}");
        }
    }
}

/// TT's peak is at `wi = −wo` whatever the fibre's direction (φ = π,
/// θi = −θo, with α_TT = 0), and each lobe integrates to its albedo over
/// the sphere (the furnace, MATH.md §2). So under light that is smooth at
/// the lobe's scale, a footprint's TT is about `A_TT · box(c·rgb) ·
/// L_σ(−wo)`, `L_σ` the map blurred by a Gaussian of σ. This prints its
/// relative MSE against the TT-only Monte Carlo reference for four views
/// and four σ: the estimate MATH.md §11.5 builds on (`super::shade`).
#[test]
#[ignore = "a study: prints MATH.md §11.4's tables"]
fn tt_from_the_blurred_map_at_minus_wo() {
    let (map, view, base) = setup();
    let p = crate::Params { a_r: Vec3::ZERO, a_d: Vec3::ZERO, ..base };
    let coverage: Vec<DVec3> = map.texels().iter().map(|t| DVec3::splat(f64::from(t.c))).collect();
    let cov = crate::reference::render_from(&crate::reference::PeriodicSat::new(64, &coverage), &view);
    let sigmas = [10.0f64, 15.0, 20.0, 25.0];
    eprintln!("| environment | wo (θ, φ) | noise floor | σ = 10° | 15° | 20° | 25° |");
    eprintln!("|---|---|---|---|---|---|---|");
    for name in super::builtin::NAMES {
        let env = super::builtin::by_name(name).expect("a built-in");
        for (th, ph) in [(30.0f32, 270.0f32), (60.0, 250.0), (10.0, 90.0), (75.0, 0.0)] {
            let wo = crate::bsdf::dir_from_deg(th, ph);
            let mc = reference(&map, &p, &view, wo, &env);
            let mut row = format!("| {name} | ({th}°, {ph}°) | {:.1e} |", mc.noise_floor());
            for s in sigmas {
                let l = env.blurred((-wo).as_dvec3(), s.to_radians());
                let img = crate::Image::from_fn(16, 16, |x, y| cov.get(x, y) * p.a_tt * l);
                let e = crate::metrics::rel_mse(&img, &mc.mean).expect("same size");
                row += &format!(" {e:.1e} |");
            }
            eprintln!("{row}");
        }
    }
}
