//! How far can a filter get that knows only each cluster's first two moments?
//!
//! `vmf` (docs/MATH.md §5) estimates a footprint's mean BCSDF response from
//! per-cluster linear statistics alone: the weight `w_j = mean(c·1_j)`, the
//! first moment `mean(c·t·1_j)` and the second moment `mean(c·t·tᵀ·1_j)`
//! (`bake::Stats`). On the plane-ortho scene at B3 (grazing back light) its
//! relative MSE stays near 1e-2 at LoD 1–3 on the knit. This example asks
//! whether any two-moment filter could do much better, by measuring, against
//! the exact reference (`reference::render`), at integer LoDs with zero
//! offset (a pixel is then exactly one `2^L × 2^L` block of texels, and its
//! statistics one texel of MIP level L):
//!
//! 1. **vmf**: `ortho::render` with `Method::Vmf`.
//! 2. **Gaussian model**: every cluster taken as a Gaussian of its two
//!    moments in the tangent plane at `μ = normalize(first moment)`, with the
//!    covariance of `second moment / w` projected onto the plane, mapped to
//!    the sphere by the exponential map, and the texel response integrated
//!    over it along the principal axes, twice: by a 16×16 tensor
//!    Gauss–Hermite rule, and by adaptive cubature (converged; the response
//!    near grazing has features much narrower than a wide cluster, which the
//!    fixed rule samples erratically). This is the best a filter can do that
//!    models each cluster as the Gaussian of its moments.
//! 3. **Moment twins**: for each pixel and cluster, the two reweightings of
//!    the cluster's own texel tangents (measures `v ≥ 0` on them) with
//!    exactly the cluster's weight, first and second moments that make the
//!    response largest and smallest: a small linear programme, solved
//!    exactly (a crossover to a vertex, then the simplex method). The twins
//!    fall in the same clusters, so they bake to the same statistics, and a
//!    filter that sees only those returns one value `F` for both: then
//!    `max(|F − R₊|, |F − R₋|) ≥ |R₊ − R₋|/2` per pixel, and
//!    `mse(R₊, R₋)/4 / mean(ref²)` is a relative MSE that no two-moment
//!    filter can guarantee (a worst case over inputs with the same
//!    statistics, not the error on the pattern itself). The twins are
//!    measures, which a finer map would realise; a wider support (any unit
//!    tangents in the cluster's cell) could only raise the bound. At LoD 1 a
//!    cluster has at most 4 texels and its 9 moment constraints leave no
//!    freedom, so the bound there is 0: no information, not a guarantee.
//!
//! Also printed: the mean over pixels of the clusters' largest principal
//! standard deviation (degrees, weighted by `w_j`), how wide clusters are.
//!
//! Run: `cargo run --release -p fiberlod --example moment_floor`.

use std::error::Error;
use std::time::Instant;

use fiberlod::bake::{nearest, Channels, Stats, Sym3};
use fiberlod::bsdf::{response, Params};
use fiberlod::metrics::{mean_square, mse, rel_mse};
use fiberlod::ortho::{self, OrthoView};
use fiberlod::texture::{generate, Pattern, PatternParams};
use fiberlod::{reference, Bake, BakeOptions, Image, Method, TangentMap};
use glam::{DVec3, Vec3};
use rayon::prelude::*;

type Res<T> = Result<T, Box<dyn Error>>;

/// Points of the Gauss–Hermite rule per axis.
const GH_POINTS: usize = 16;
/// The smallest image side, in pixels. A view at LoD L is widened to
/// `n / 2^L` pixels where that is larger, so that every view covers the whole
/// `n`-texel tile (at LoD 1 a 64-pixel view would see only a quarter of it);
/// then the relative MSEs are those of `fiberlod demo`'s 256² views.
const VIEW_SIZE: u32 = 64;
/// The configurations compared: B3 is the hard one, F1 the contrast.
const CONFIG_IDS: [&str; 2] = ["B3", "F1"];
/// The LoDs of the tables.
const LODS: [u32; 4] = [1, 2, 3, 4];

fn main() -> Res<()> {
    let start = Instant::now();
    println!("$ cargo run --release -p fiberlod --example moment_floor");
    let gh = GaussHermite::new(GH_POINTS)?;
    gh.print_check();
    let params = Params::default();
    let options = BakeOptions::default();
    println!("material: Params::default() = {}", params.describe());
    println!(
        "bake: BakeOptions::default() = K {}, {} clusters, covariance {}, k-means seed {}",
        options.k,
        options.mode.name(),
        options.covariance,
        options.seed
    );
    println!(
        "view: max({VIEW_SIZE}, n/2^L)² pixels for an n-texel tile (one whole tile or more), offset (0, 0); \
         a pixel at LoD L covers 2^L × 2^L texels exactly"
    );
    println!(
        "columns: relative MSE against the exact reference of vmf and of the per-cluster Gaussian model, \
         integrated by the {GH_POINTS}×{GH_POINTS} Gauss–Hermite rule and by adaptive cubature (estimated error \
         < {ADAPTIVE_TOL:.0e} of each cluster's integral, at most {ADAPTIVE_MAX_SPLITS} splits); twins bound = mse(R₊, R₋)/4 / mean(ref²) over the two reweightings of each \
         cluster's own tangents with its (w, first, second) moments that maximise and minimise the response, \
         a relative MSE that no two-moment filter can guarantee; σ_max = mean over pixels of the \
         w-weighted largest principal standard deviation of the clusters"
    );
    for pattern in [Pattern::Knit, Pattern::Plain] {
        let pp = PatternParams::default_for(pattern);
        let map = generate(pattern, &pp)?;
        let bake = Bake::new(&map, options)?;
        println!();
        println!(
            "## {pattern}: {}² texels, {} repeats, pattern seed {}, bake seed {}",
            pp.resolution, pp.repeats, pp.seed, options.seed
        );
        println!();
        for id in CONFIG_IDS {
            let cfg = ortho::config(id)?;
            let view = view_at(0, map.width());
            let exact = reference::render(&map, &params, &view, cfg.wi(), cfg.wo());
            let (hermite, _) = gaussian_model(&bake, &params, Rule::Hermite(&gh), &view, cfg.wi(), cfg.wo())?;
            let (adaptive, _) = gaussian_model(&bake, &params, Rule::Adaptive, &view, cfg.wi(), cfg.wo())?;
            println!(
                "LoD 0 check, {id}: Gaussian model vs exact reference, relative MSE {:.1e} (GH {GH_POINTS}²), \
                 {:.1e} (adaptive)",
                rel_mse(&hermite, &exact)?,
                rel_mse(&adaptive, &exact)?
            );
        }
        println!();
        println!(
            "| config | LoD | vmf rel MSE | Gaussian model, GH {GH_POINTS}² | Gaussian model, adaptive | \
             twins bound (own tangents) | σ_max (°) |"
        );
        println!("|---|---|---|---|---|---|---|");
        let mut worst_moment = 0f64;
        let mut worst_stats = 0f64;
        for id in CONFIG_IDS {
            let cfg = ortho::config(id)?;
            let (wi, wo) = (cfg.wi(), cfg.wo());
            for lod in LODS {
                let view = view_at(lod, map.width());
                let exact = reference::render(&map, &params, &view, wi, wo);
                let vmf = ortho::render(&bake, Method::Vmf.filter(params).as_ref(), &view, wi, wo)?;
                let (hermite, sigma_deg) = gaussian_model(&bake, &params, Rule::Hermite(&gh), &view, wi, wo)?;
                let (adaptive, _) = gaussian_model(&bake, &params, Rule::Adaptive, &view, wi, wo)?;
                let tw = twins(&map, &bake, &params, &view, wi, wo)?;
                worst_moment = worst_moment.max(tw.moment_error);
                worst_stats = worst_stats.max(tw.stats_error);
                let bound = mse(&tw.plus, &tw.minus)? / 4.0 / mean_square(&exact);
                println!(
                    "| {id} | {lod} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {sigma_deg:.2} |",
                    rel_mse(&vmf, &exact)?,
                    rel_mse(&hermite, &exact)?,
                    rel_mse(&adaptive, &exact)?,
                    bound
                );
            }
        }
        println!();
        println!(
            "checks: footprint texels reproduce the sampled cluster statistics to {worst_stats:.1e} (max abs); \
             the twins match every cluster's 10 moments to {worst_moment:.1e} (max abs, relative to w_j)"
        );
    }
    println!();
    println!("runtime: {:.1} s", start.elapsed().as_secs_f64());
    Ok(())
}

/// The square plane-ortho view at integer `lod`, zero offset, of an
/// `n`-texel map: [`VIEW_SIZE`] pixels, or a whole tile if that is more.
fn view_at(lod: u32, n: u32) -> OrthoView {
    let side = VIEW_SIZE.max(n >> lod);
    OrthoView { width: side, height: side, lod: lod as f32, offset: (0.0, 0.0) }
}

/// Evaluates `f(x, y)` for every pixel of `view`, computing each distinct
/// footprint once: at integer LoD L and zero offset the footprints repeat
/// every `n / 2^L` pixels on an `n`-texel map.
fn per_footprint<T: Send + Sync + Clone>(view: &OrthoView, n: u32, f: impl Fn(u32, u32) -> T + Sync) -> Res<Vec<T>> {
    let lod = view.lod as u32;
    if view.lod != lod as f32 || view.offset != (0.0, 0.0) || (1u32 << lod) > n {
        return Err(format!("per_footprint needs an integer LoD ≤ log2({n}) and zero offset, got {view:?}").into());
    }
    let period = n >> lod;
    let (pw, ph) = (view.width.min(period), view.height.min(period));
    let unique: Vec<T> = (0..pw * ph).into_par_iter().map(|i| f(i % pw, i / pw)).collect();
    let (w, h) = (view.width, view.height);
    Ok((0..w * h).map(|i| unique[(((i / w) % ph) * pw + (i % w) % pw) as usize].clone()).collect())
}

/// The image of per-pixel radiances.
fn image(view: &OrthoView, data: Vec<Vec3>) -> Image {
    Image { width: view.width, height: view.height, data }
}

/// The Gauss–Hermite rule for the standard normal: `E[f(ξ)] ≈ Σ w_i f(x_i)`,
/// exact for polynomials of degree up to `2n − 1`.
struct GaussHermite {
    nodes: Vec<f64>,
    weights: Vec<f64>,
}

impl GaussHermite {
    /// Newton's method on the orthonormal Hermite recurrence (weight
    /// `e^{−x²}`), started from the usual asymptotic guesses, then rescaled
    /// to the standard normal (`x → √2 x`, `w → w/√π`).
    fn new(n: usize) -> Res<GaussHermite> {
        let pim4 = std::f64::consts::PI.powf(-0.25);
        let nf = n as f64;
        let mut x = vec![0f64; n];
        let mut w = vec![0f64; n];
        let mut z = 0f64;
        for i in 0..n.div_ceil(2) {
            z = match i {
                0 => (2.0 * nf + 1.0).sqrt() - 1.85575 * (2.0 * nf + 1.0).powf(-1.0 / 6.0),
                1 => z - 1.14 * nf.powf(0.426) / z,
                2 => 1.86 * z - 0.86 * x[0],
                3 => 1.91 * z - 0.91 * x[1],
                _ => 2.0 * z - x[i - 2],
            };
            let mut converged = false;
            let mut pp = 0f64;
            for _ in 0..100 {
                let (mut p1, mut p2) = (pim4, 0f64);
                for j in 1..=n {
                    let jf = j as f64;
                    let p3 = p2;
                    p2 = p1;
                    p1 = z * (2.0 / jf).sqrt() * p2 - ((jf - 1.0) / jf).sqrt() * p3;
                }
                pp = (2.0 * nf).sqrt() * p2;
                let dz = p1 / pp;
                z -= dz;
                if dz.abs() <= 1e-15 * z.abs().max(1.0) {
                    converged = true;
                    break;
                }
            }
            if !converged {
                return Err(format!("Gauss–Hermite node {i} of {n} did not converge").into());
            }
            x[i] = z;
            x[n - 1 - i] = -z;
            w[i] = 2.0 / (pp * pp);
            w[n - 1 - i] = w[i];
        }
        let (s2, spi) = (std::f64::consts::SQRT_2, std::f64::consts::PI.sqrt());
        Ok(GaussHermite { nodes: x.iter().map(|x| x * s2).collect(), weights: w.iter().map(|w| w / spi).collect() })
    }

    /// `E[ξ^k]` by the rule.
    fn moment(&self, k: i32) -> f64 {
        self.nodes.iter().zip(&self.weights).map(|(x, w)| w * x.powi(k)).sum()
    }

    /// Prints the rule's errors on the normal's moments 0, 2, 4 and the
    /// highest it integrates exactly, `2n − 2` (`(2n − 3)!!`).
    fn print_check(&self) {
        let n = self.nodes.len() as i32;
        let double_factorial = |k: i32| (1..=k).rev().step_by(2).map(f64::from).product::<f64>();
        let err = |k: i32| (self.moment(k) - double_factorial(k - 1).max(1.0)).abs() / double_factorial(k - 1).max(1.0);
        let (e0, e2, e4, eh) = (err(0), err(2), err(4), err(2 * n - 2));
        println!(
            "Gauss–Hermite {n}-point rule, relative errors on E[ξ^k] of the standard normal: \
             k=0 {e0:.1e}, k=2 {e2:.1e}, k=4 {e4:.1e}, k={} {eh:.1e}",
            2 * n - 2
        );
        debug_assert!(e0.max(e2).max(e4).max(eh) < 1e-12, "Gauss–Hermite rule is inexact");
    }
}

/// A cluster taken as the Gaussian of its two moments in the tangent plane.
struct ClusterGauss {
    /// `w_j = mean(c·1_j)`.
    w: f64,
    /// The unit mean direction.
    mu: DVec3,
    /// The principal axes (unit, ⊥ μ) and their variances (rad²), largest first.
    axes: [(DVec3, f64); 2],
}

impl ClusterGauss {
    /// From a cluster's `(Σ c·t, Σ c)` and `Σ c·t·tᵀ` (any common scale),
    /// in `f64`. `None` for an empty cluster or one whose tangents cancel.
    fn new(first: DVec3, w: f64, m2: [f64; 6]) -> Option<ClusterGauss> {
        let len = first.length();
        if w <= 0.0 || len <= 1e-12 * w {
            return None;
        }
        let mu = first / len;
        let (b1, _) = fiberlod::vmf::basis(mu.as_vec3());
        let b1 = b1.as_dvec3();
        let e1 = (b1 - mu * mu.dot(b1)).normalize();
        let e2 = mu.cross(e1);
        let s = m2.map(|v| v / w);
        let quad = |a: DVec3, b: DVec3| {
            s[0] * a.x * b.x
                + s[1] * a.y * b.y
                + s[2] * a.z * b.z
                + s[3] * (a.x * b.y + a.y * b.x)
                + s[4] * (a.x * b.z + a.z * b.x)
                + s[5] * (a.y * b.z + a.z * b.y)
        };
        let (a, b, c) = (quad(e1, e1), quad(e2, e2), quad(e1, e2));
        let (mid, half) = (0.5 * (a + b), 0.5 * (a - b));
        let disc = (half * half + c * c).sqrt();
        let theta = 0.5 * (2.0 * c).atan2(a - b);
        let (st, ct) = theta.sin_cos();
        let u1 = e1 * ct + e2 * st;
        let u2 = e2 * ct - e1 * st;
        Some(ClusterGauss { w, mu, axes: [(u1, (mid + disc).max(0.0)), (u2, (mid - disc).max(0.0))] })
    }

    /// From the sampled statistics' cluster `j`.
    fn from_stats(stats: &Stats, j: usize) -> Option<ClusterGauss> {
        let cl = stats.clusters[j];
        let m2: Sym3 = stats.cluster_m2[j];
        ClusterGauss::new(DVec3::new(cl[0].into(), cl[1].into(), cl[2].into()), cl[3].into(), m2.map(f64::from))
    }

    /// `E[response(t, c = 1)]` over the Gaussian (without the weight `w`).
    fn mean_response(&self, rule: Rule, p: &Params, wi: Vec3, wo: Vec3) -> DVec3 {
        let [(u1, l1), (u2, l2)] = self.axes;
        let (s1, s2) = (l1.sqrt(), l2.sqrt());
        let f = |x: f64, y: f64| response(p, exp_map(self.mu, u1 * (s1 * x) + u2 * (s2 * y)).as_vec3(), 1.0, wi, wo);
        match rule {
            Rule::Hermite(gh) => {
                let mut sum = DVec3::ZERO;
                for (x, wx) in gh.nodes.iter().zip(&gh.weights) {
                    for (y, wy) in gh.nodes.iter().zip(&gh.weights) {
                        sum += f(*x, *y).as_dvec3() * (wx * wy);
                    }
                }
                sum
            }
            Rule::Adaptive => adaptive_normal_2d(|x, y| f(x, y).as_dvec3()),
        }
    }
}

/// How the Gaussian model integrates the response over a cluster.
#[derive(Clone, Copy)]
enum Rule<'a> {
    /// The tensor Gauss–Hermite rule along the principal axes.
    Hermite(&'a GaussHermite),
    /// [`adaptive_normal_2d`].
    Adaptive,
}

/// 5-point Gauss–Legendre rule on [−1, 1]: (node, weight).
const GL5: [(f64, f64); 5] = [
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.0, 0.568_888_888_888_888_9),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];
/// 3-point Gauss–Legendre rule on [−1, 1], the error estimate's companion.
const GL3: [(f64, f64); 3] =
    [(-0.774_596_669_241_483_4, 5.0 / 9.0), (0.0, 8.0 / 9.0), (0.774_596_669_241_483_4, 5.0 / 9.0)];
/// The adaptive rule covers `[−6, 6]²` standard deviations: the normal's
/// mass outside is 4e-9.
const ADAPTIVE_HALF_WIDTH: f64 = 6.0;
/// Its target: estimated error below this fraction of the integral (a
/// pixel off by 1e-3 adds at most 1e-6 to a relative MSE; 1e-4 moves the
/// tables' entries by under 1%).
const ADAPTIVE_TOL: f64 = 1e-3;
/// Its budget of cells split per integral.
const ADAPTIVE_MAX_SPLITS: usize = 200;
/// Its starting grid, cells per side.
const ADAPTIVE_START: usize = 3;

/// One square cell of [`adaptive_normal_2d`], ordered by its error estimate.
struct Cell {
    x0: f64,
    y0: f64,
    side: f64,
    value: DVec3,
    /// The rule's integral of the density alone over the cell.
    mass: f64,
    err: f64,
}

impl PartialEq for Cell {
    fn eq(&self, other: &Self) -> bool {
        self.err.total_cmp(&other.err).is_eq()
    }
}
impl Eq for Cell {}
impl PartialOrd for Cell {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Cell {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.err.total_cmp(&other.err)
    }
}

/// `E[f(ξ1, ξ2)]` for independent standard normals `ξ1, ξ2`, by globally
/// adaptive cubature: `[−6, 6]²` in 3×3 cells, each integrated by the 5×5
/// Gauss–Legendre rule with the 3×3 rule's difference as its error
/// estimate, always splitting the cell of largest error into four, until
/// the summed estimate is below [`ADAPTIVE_TOL`] of the integral. The
/// response has features far narrower than a wide cluster (near grazing the
/// azimuth φ turns through 180° close to t = ±wi, ±wo), which a fixed
/// Gauss–Hermite rule samples erratically.
fn adaptive_normal_2d(f: impl Fn(f64, f64) -> DVec3) -> DVec3 {
    let density = |x: f64| (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let cell = |x0: f64, y0: f64, side: f64| {
        let r = 0.5 * side;
        let (cx, cy) = (x0 + r, y0 + r);
        let rule = |nodes: &[(f64, f64)]| {
            let (mut sum, mut mass) = (DVec3::ZERO, 0f64);
            for (a, wa) in nodes {
                for (b, wb) in nodes {
                    let (x, y) = (cx + r * a, cy + r * b);
                    let w = wa * wb * r * r * density(x) * density(y);
                    sum += f(x, y) * w;
                    mass += w;
                }
            }
            (sum, mass)
        };
        let (value, mass) = rule(&GL5);
        Cell { x0, y0, side, value, mass, err: (value - rule(&GL3).0).abs().element_sum() }
    };
    let side = 2.0 * ADAPTIVE_HALF_WIDTH / ADAPTIVE_START as f64;
    let start = |i: usize| -ADAPTIVE_HALF_WIDTH + side * i as f64;
    let mut cells: std::collections::BinaryHeap<Cell> = (0..ADAPTIVE_START * ADAPTIVE_START)
        .map(|i| cell(start(i % ADAPTIVE_START), start(i / ADAPTIVE_START), side))
        .collect();
    let (mut total, mut err) = cells.iter().fold((DVec3::ZERO, 0f64), |(t, e), c| (t + c.value, e + c.err));
    for _ in 0..ADAPTIVE_MAX_SPLITS {
        if err <= ADAPTIVE_TOL * total.element_sum().abs() + 1e-12 {
            break;
        }
        let Some(c) = cells.pop() else { break };
        let (mut value, mut e) = (-c.value, -c.err);
        let h = 0.5 * c.side;
        for (dx, dy) in [(0.0, 0.0), (h, 0.0), (0.0, h), (h, h)] {
            let child = cell(c.x0 + dx, c.y0 + dy, h);
            value += child.value;
            e += child.err;
            cells.push(child);
        }
        total += value;
        err += e;
    }
    // The sum afresh, free of the running sums' rounding, over the rule's
    // own mass (1 up to the truncation and the rule's error on the density),
    // so that a constant integrates exactly.
    let (value, mass) = cells.iter().fold((DVec3::ZERO, 0f64), |(v, m), c| (v + c.value, m + c.mass));
    value / mass
}

/// The point at geodesic offset `d` (⊥ μ) from μ.
fn exp_map(mu: DVec3, d: DVec3) -> DVec3 {
    let l = d.length();
    if l < 1e-12 {
        return mu;
    }
    (mu * l.cos() + d * (l.sin() / l)).normalize()
}

/// The Gaussian-model image, and the mean over pixels of the clusters'
/// largest principal standard deviation in degrees, weighted by `w_j`.
/// Each pixel reads its statistics as `ortho::render` does: `bake.sample`
/// at the pixel's centre `view.uv` and the view's LoD.
fn gaussian_model(bake: &Bake, p: &Params, rule: Rule, view: &OrthoView, wi: Vec3, wo: Vec3) -> Res<(Image, f64)> {
    bake.check_lod(view.lod)?;
    let n = bake.levels[0].width;
    let px = per_footprint(view, n, |x, y| {
        let (u, v) = view.uv(x, y, n);
        let mut stats = Stats::default();
        bake.sample(u, v, view.lod, Channels::ALL, &mut stats);
        let (mut radiance, mut sigma, mut weight) = (DVec3::ZERO, 0f64, 0f64);
        for j in 0..stats.clusters.len() {
            if let Some(g) = ClusterGauss::from_stats(&stats, j) {
                radiance += g.mean_response(rule, p, wi, wo) * g.w;
                sigma += g.w * g.axes[0].1.sqrt().to_degrees();
                weight += g.w;
            }
        }
        (radiance.as_vec3(), if weight > 0.0 { Some(sigma / weight) } else { None })
    })?;
    let sigmas: Vec<f64> = px.iter().filter_map(|p| p.1).collect();
    let mean_sigma = sigmas.iter().sum::<f64>() / sigmas.len().max(1) as f64;
    Ok((image(view, px.into_iter().map(|p| p.0).collect()), mean_sigma))
}

/// The moment functions a two-moment filter sees of a unit tangent, less
/// `zz` (`= 1 − xx − yy` for a unit vector): `1, t, and t tᵀ`.
const MOMENTS: usize = 9;

/// The [`MOMENTS`] moment functions at `t`.
fn moment_row(t: DVec3) -> [f64; MOMENTS] {
    [1.0, t.x, t.y, t.z, t.x * t.x, t.y * t.y, t.x * t.y, t.x * t.z, t.y * t.z]
}

/// The 10 moments `(Σ v, Σ v t, Σ v t tᵀ)` of a weighted point set.
fn moments(ts: &[DVec3], v: &[f64]) -> [f64; 10] {
    let mut m = [0f64; 10];
    for (t, v) in ts.iter().zip(v) {
        let r = [1.0, t.x, t.y, t.z, t.x * t.x, t.y * t.y, t.z * t.z, t.x * t.y, t.x * t.z, t.y * t.z];
        for (m, r) in m.iter_mut().zip(r) {
            *m += v * r;
        }
    }
    m
}

/// An orthonormal basis (modified Gram–Schmidt, twice) of the span of
/// `vectors`, dropping those whose residual is below `1e-9` of their norm.
fn orthonormal(vectors: impl Iterator<Item = Vec<f64>>) -> Vec<Vec<f64>> {
    let mut basis: Vec<Vec<f64>> = Vec::new();
    for mut q in vectors {
        let norm0 = dot(&q, &q).sqrt();
        for _ in 0..2 {
            for b in &basis {
                let d = dot(&q, b);
                q.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
            }
        }
        let norm = dot(&q, &q).sqrt();
        if norm > 1e-9 * norm0 && norm > 0.0 {
            q.iter_mut().for_each(|x| *x /= norm);
            basis.push(q);
        }
    }
    basis
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `x` with `m x = b` for the `r × r` matrix `m[i][j]` (`r ≤ MOMENTS`), by
/// Gaussian elimination with partial pivoting; `None` if singular.
fn solve(mut m: [[f64; MOMENTS]; MOMENTS], mut b: [f64; MOMENTS], r: usize) -> Option<[f64; MOMENTS]> {
    for c in 0..r {
        let p = (c..r).max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))?;
        if m[p][c].abs() < 1e-300 {
            return None;
        }
        m.swap(c, p);
        b.swap(c, p);
        let pivot = m[c];
        for i in c + 1..r {
            let f = m[i][c] / pivot[c];
            m[i][c..r].iter_mut().zip(&pivot[c..r]).for_each(|(x, p)| *x -= f * p);
            b[i] -= f * b[c];
        }
    }
    let mut x = [0f64; MOMENTS];
    for c in (0..r).rev() {
        let s: f64 = (c + 1..r).map(|j| m[c][j] * x[j]).sum();
        x[c] = (b[c] - s) / m[c][c];
    }
    Some(x)
}

/// The largest `Σ v_k g_k` over measures `v ≥ 0` on the given points with
/// the moments `Σ v_k a_k` of `v0` (the rows `a_k`): a linear programme.
/// First a crossover from `v0` to a vertex (steps within the constraints'
/// null space on the support, each up the objective where it can, until a
/// weight reaches 0), then the revised simplex method (Dantzig's entering
/// rule, Bland's after a run of degenerate pivots, against cycling) on the
/// moment rows reduced to an orthonormal basis of their span. Every iterate
/// is feasible, so stopping early (the iteration cap, or a pivot undone for
/// rounding) can only make the maximum smaller.
fn extreme(rows: &[[f64; MOMENTS]], g: &[f64], v0: &[f64]) -> Vec<f64> {
    let n = rows.len();
    let mut v = v0.to_vec();
    let gmax = g.iter().fold(0f64, |a, b| a.max(b.abs()));
    // Crossover: shrink the support until its columns are independent.
    let mut support: Vec<usize> = (0..n).filter(|&k| v[k] > 0.0).collect();
    loop {
        let basis = orthonormal((0..MOMENTS).map(|r| support.iter().map(|&k| rows[k][r]).collect()));
        if basis.len() >= support.len() {
            break;
        }
        let project = |mut d: Vec<f64>| {
            for _ in 0..2 {
                for b in &basis {
                    let c = dot(&d, b);
                    d.iter_mut().zip(b).for_each(|(x, y)| *x -= c * y);
                }
            }
            d
        };
        // Up the objective, or, where it is flat on the face, along any
        // direction that stays in the null space.
        let mut delta = project(support.iter().map(|&k| g[k]).collect());
        if delta.iter().all(|d| d.abs() <= 1e-9 * gmax) {
            let e = (0..support.len()).map(|i| (0..support.len()).map(|j| f64::from(u8::from(i == j))).collect());
            delta = e.map(project).max_by(|a, b| dot(a, a).total_cmp(&dot(b, b))).unwrap_or_default();
        }
        let blocking = support
            .iter()
            .zip(&delta)
            .enumerate()
            .filter(|(_, (_, &d))| d < 0.0)
            .map(|(i, (&k, &d))| (v[k] / -d, i))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let Some((step, i)) = blocking else { break };
        for (&k, &d) in support.iter().zip(&delta) {
            v[k] = (v[k] + step * d).max(0.0);
        }
        v[support[i]] = 0.0;
        support.remove(i);
    }
    // The moment rows reduced to an orthonormal basis of their span: the
    // constraints `A v = b` with `A` of full row rank r.
    let a_rows = orthonormal((0..MOMENTS).map(|r| rows.iter().map(|row| row[r]).collect()));
    let r = a_rows.len();
    let col = |k: usize| -> [f64; MOMENTS] { std::array::from_fn(|i| if i < r { a_rows[i][k] } else { 0.0 }) };
    let b: [f64; MOMENTS] = std::array::from_fn(|i| if i < r { dot(&a_rows[i], v0) } else { 0.0 });
    // A basis: the vertex's support, completed by independent columns.
    let mut basis = support.clone();
    {
        let mut span = orthonormal(basis.iter().map(|&k| col(k)[..r].to_vec()));
        for k in (0..n).filter(|k| !support.contains(k)) {
            if basis.len() >= r {
                break;
            }
            let before = span.len();
            span = orthonormal(span.into_iter().chain(std::iter::once(col(k)[..r].to_vec())));
            if span.len() > before {
                basis.push(k);
            }
        }
    }
    if basis.len() != r {
        return v;
    }
    let matrix = |basis: &[usize], transpose: bool| -> [[f64; MOMENTS]; MOMENTS] {
        let mut m = [[0f64; MOMENTS]; MOMENTS];
        for (j, &k) in basis.iter().enumerate() {
            let c = col(k);
            for i in 0..r {
                if transpose {
                    m[j][i] = c[i];
                } else {
                    m[i][j] = c[i];
                }
            }
        }
        m
    };
    let mut degenerate = 0;
    for _ in 0..8 * n + 64 {
        let Some(y) = solve(matrix(&basis, true), std::array::from_fn(|j| if j < r { g[basis[j]] } else { 0.0 }), r)
        else {
            break;
        };
        let reduced = |k: usize| g[k] - (0..r).map(|i| y[i] * col(k)[i]).sum::<f64>();
        let candidates = (0..n).filter(|k| !basis.contains(k)).map(|k| (reduced(k), k)).filter(|c| c.0 > 1e-10 * gmax);
        let entering =
            if degenerate > 8 { candidates.min_by_key(|c| c.1) } else { candidates.max_by(|a, b| a.0.total_cmp(&b.0)) };
        let Some((_, k)) = entering else { break };
        let Some(u) = solve(matrix(&basis, false), col(k), r) else { break };
        let umax = u[..r].iter().fold(0f64, |a, b| a.max(b.abs()));
        // The ratio test; among (near) ties the largest pivot, for stability.
        let ratios: Vec<(f64, usize)> =
            (0..r).filter(|&i| u[i] > 1e-7 * umax).map(|i| (v[basis[i]] / u[i], i)).collect();
        let Some(theta) = ratios.iter().map(|c| c.0).min_by(f64::total_cmp) else { break };
        let tie = theta + 1e-12 * b[0].abs() / umax;
        let Some(&(_, i)) = ratios.iter().filter(|c| c.0 <= tie).max_by(|a, b| u[a.1].total_cmp(&u[b.1])) else {
            break;
        };
        degenerate = if theta > 1e-14 * b[0].abs() { 0 } else { degenerate + 1 };
        let leaving = basis[i];
        basis[i] = k;
        // The basic weights afresh from the constraints, so that no error
        // accumulates over the pivots; a pivot that loses feasibility to
        // rounding is undone, and the search stops there.
        let x = solve(matrix(&basis, false), b, r).filter(|x| x[..r].iter().all(|&x| x >= -1e-9 * b[0].abs()));
        let Some(x) = x else {
            basis[i] = leaving;
            break;
        };
        v[leaving] = 0.0;
        for (j, &k) in basis.iter().enumerate() {
            v[k] = x[j].max(0.0);
        }
    }
    v
}

/// The two moment twins of every pixel, as images, and the checks.
struct Twins {
    plus: Image,
    minus: Image,
    /// Largest twin-vs-footprint moment mismatch, relative to `w_j`.
    moment_error: f64,
    /// Largest footprint-texel-vs-sampled statistic mismatch.
    stats_error: f64,
}

/// The moment twins (module docs, 3.) of every pixel of `view`.
fn twins(map: &TangentMap, bake: &Bake, p: &Params, view: &OrthoView, wi: Vec3, wo: Vec3) -> Res<Twins> {
    let n = map.width();
    let s = 1i64 << view.lod as u32;
    let k = bake.k();
    let px = per_footprint(view, n, |x, y| {
        // The footprint's texels, by cluster, with weights c (in texels).
        let mut groups: Vec<(Vec<DVec3>, Vec<f64>, Vec<DVec3>)> = vec![(vec![], vec![], vec![]); k];
        for dy in 0..s {
            for dx in 0..s {
                let tx = map.at(i64::from(x) * s + dx, i64::from(y) * s + dy);
                if tx.c > 0.0 {
                    let g = &mut groups[nearest(&bake.dirs, tx.t)];
                    g.0.push(tx.t.as_dvec3().normalize());
                    g.1.push(tx.c.into());
                    g.2.push(response(p, tx.t, 1.0, wi, wo).as_dvec3());
                }
            }
        }
        // Check: the texels' cluster weights and first moments against the
        // statistics the filters sample.
        let (u, v) = view.uv(x, y, n);
        let mut stats = Stats::default();
        bake.sample(u, v, view.lod, Channels::ALL, &mut stats);
        let area = (s * s) as f64;
        let mut stats_error = 0f64;
        for (j, (ts, cs, _)) in groups.iter().enumerate() {
            let m = moments(ts, cs);
            for (c, want) in [m[0], m[1], m[2], m[3]].into_iter().zip([3, 0, 1, 2]) {
                stats_error = stats_error.max((c / area - f64::from(stats.clusters[j][want])).abs());
            }
        }
        let (mut plus, mut minus, mut moment_error) = (DVec3::ZERO, DVec3::ZERO, 0f64);
        for (ts, v0, rho) in groups {
            if ts.is_empty() {
                continue;
            }
            let m0 = moments(&ts, &v0);
            let rows: Vec<[f64; MOMENTS]> = ts.iter().map(|&t| moment_row(t)).collect();
            let g: Vec<f64> = rho.iter().map(|r| r.x + r.y + r.z).collect();
            let neg: Vec<f64> = g.iter().map(|x| -x).collect();
            for (twin, objective) in [(&mut plus, &g), (&mut minus, &neg)] {
                let v = extreme(&rows, objective, &v0);
                let m = moments(&ts, &v);
                let err = m.iter().zip(&m0).fold(0f64, |a, (x, y)| a.max((x - y).abs())) / m0[0];
                moment_error = moment_error.max(err);
                *twin += rho.iter().zip(&v).map(|(r, v)| *r * *v).sum::<DVec3>() / area;
            }
        }
        (plus.as_vec3(), minus.as_vec3(), moment_error, stats_error)
    })?;
    let fold = |f: fn(&(Vec3, Vec3, f64, f64)) -> f64| px.iter().map(f).fold(0f64, f64::max);
    Ok(Twins {
        moment_error: fold(|p| p.2),
        stats_error: fold(|p| p.3),
        plus: image(view, px.iter().map(|p| p.0).collect()),
        minus: image(view, px.iter().map(|p| p.1).collect()),
    })
}
