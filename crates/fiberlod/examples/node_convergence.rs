//! How many nodes does B3 need? vmf's seven lobe-conditioned nodes (docs/
//! MATH.md §5.6) take each lobe's slow factors over the cluster conditioned
//! on the lobe by a degree-5 rule. This replaces the seven by the n × n
//! tensor Gauss–Hermite rule (`vmf:gh<n>`, `filter::Nodes::Hermite`) and
//! prints the relative MSE against the exact reference on the knit at B3
//! (grazing back light), LoD 1–4, a whole tile at integer LoDs, as n grows:
//! the model's own limit, and how fast a fixed rule reaches it. The
//! per-cluster Gaussian model's exact answer (adaptive cubature) is `cargo
//! run --release -p fiberlod --example moment_floor`'s.
//!
//! Run: `cargo run --release -p fiberlod --example node_convergence` (about
//! a minute on two cores).

use std::error::Error;

use fiberlod::bsdf::Params;
use fiberlod::filter::by_name;
use fiberlod::metrics::rel_mse;
use fiberlod::ortho::{self, OrthoView};
use fiberlod::texture::{generate, Pattern, PatternParams};
use fiberlod::{reference, Bake, BakeOptions};
use glam::Vec3;
use rayon::prelude::*;

/// The rules' n, nodes per axis.
const ORDERS: [u8; 14] = [2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30, 35, 40];
const LODS: [u32; 4] = [1, 2, 3, 4];

fn main() -> Result<(), Box<dyn Error>> {
    println!("$ cargo run --release -p fiberlod --example node_convergence");
    let params = Params::default();
    let options = BakeOptions::default();
    let pp = PatternParams::default_for(Pattern::Knit);
    let map = generate(Pattern::Knit, &pp)?;
    let bake = Bake::new(&map, options)?;
    println!(
        "knit {}², pattern seed {}, K {} ({}), bake seed {}; material Params::default()",
        pp.resolution,
        pp.seed,
        options.k,
        options.mode.name(),
        options.seed,
    );
    let b3 = ortho::config("B3")?;
    // plane-persp's back light (scenes/plane-persp.toml: the light towards
    // (0, 0.6, −0.8)) and the view from its camera (0, −6, 1.5) of the
    // plane's nearest visible rows, at y ≈ −3.6, where the texture frame
    // is the world's (u along x, v along y); and mirrored in v.
    let (wi, wo) = (Vec3::new(0.0, 0.6, -0.8), Vec3::new(0.0, -2.4, 1.5).normalize());
    let mirror = Vec3::new(1.0, -1.0, 1.0);
    let cases = [
        (format!("B3: wi {:?}°, wo {:?}°", b3.wi_deg, b3.wo_deg), b3.wi(), b3.wo()),
        (format!("plane-persp's back light at its nearest rows: wi {wi:.2}, wo {wo:.2}"), wi, wo),
        ("the same, mirrored in v".to_string(), wi * mirror, wo * mirror),
    ];
    let views: Vec<OrthoView> = LODS
        .iter()
        .map(|&lod| {
            let side = map.width() >> lod;
            OrthoView { width: side, height: side, lod: lod as f32, offset: (0.0, 0.0) }
        })
        .collect();
    let mut rows: Vec<(String, String)> =
        vec![("vmf".into(), "1 + 3".into()), ("vmf:near".into(), "7 + 7 near the swing".into())];
    rows.push(("vmf:hex7".into(), "7 + 7".into()));
    rows.extend(ORDERS.iter().map(|n| (format!("vmf:gh{n}"), format!("{0} + {0}", u32::from(*n).pow(2)))));
    for (title, wi, wo) in cases {
        let exact: Vec<_> = views.par_iter().map(|v| reference::render(&map, &params, v, wi, wo)).collect();
        println!();
        println!("### {title}");
        println!();
        println!("| filter | slow-factor evaluations per cluster (R + TT) | LoD 1 | LoD 2 | LoD 3 | LoD 4 |");
        println!("|---|---|---|---|---|---|");
        for (name, evals) in &rows {
            let filter = by_name(name, params)?;
            let errs: Vec<f64> = views
                .par_iter()
                .zip(&exact)
                .map(|(v, e)| Ok(rel_mse(&ortho::render(&bake, filter.as_ref(), v, wi, wo)?, e)?))
                .collect::<Result<_, Box<dyn Error + Send + Sync>>>()
                .map_err(|e| e.to_string())?;
            let cells: Vec<String> = errs.iter().map(|e| format!("{e:.2e}")).collect();
            println!("| `{name}` | {evals} | {} |", cells.join(" | "));
        }
    }
    Ok(())
}
