//! Accuracy of the per-cluster integral `F(μ, κ) = ∫ vMF(t; μ, κ) ρ(t) dt`
//! (MATH.md §5): each vMF method's closed form against brute-force
//! quasi-Monte Carlo over the vMF, swept over κ, β and angles.

use fiberlod::bake::{Stats, Sym3};
use fiberlod::bsdf::{response, Params};
use fiberlod::filter::{self, Filter};
use fiberlod::vmf;
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// A single-cluster footprint holding exactly `vMF(μ, κ)`: mean `A(κ)μ`
/// and second moment `(A/κ) I + (1 − 3A/κ) μμᵀ`.
pub fn vmf_stats(mu: Vec3, kappa: f32) -> Stats {
    let a = vmf::mean_resultant_length(kappa);
    let iso = if kappa < 1e-3 { 1.0 / 3.0 } else { a / kappa };
    let along = 1.0 - 3.0 * iso;
    let m: Sym3 = [
        iso + along * mu.x * mu.x,
        iso + along * mu.y * mu.y,
        iso + along * mu.z * mu.z,
        along * mu.x * mu.y,
        along * mu.x * mu.z,
        along * mu.y * mu.z,
    ];
    let r = mu * a;
    let cl = [r.x, r.y, r.z, 1.0];
    Stats { mean: cl, m2: m, clusters: vec![cl], cluster_m2: vec![m], colour: None }
}

/// `∫ vMF ρ` by a rank-1 (Fibonacci) lattice of `n` points pushed through
/// the inverse-CDF vMF sampler, with a fixed Cranley–Patterson shift.
pub fn brute_force(p: &Params, mu: Vec3, kappa: f32, wi: Vec3, wo: Vec3, n: usize) -> Vec3 {
    let g = 0.618_033_988_749_894_9_f64;
    let sum: DVec3 = (0..n)
        .into_par_iter()
        .with_min_len(4096)
        .map(|i| {
            let u1 = ((i as f64 + 0.5) / n as f64) as f32;
            let u2 = ((i as f64 * g + 0.25) % 1.0) as f32;
            response(p, vmf::sample(mu, kappa, u1, u2), 1.0, wi, wo).as_dvec3()
        })
        .sum();
    (sum / n as f64).as_vec3()
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LobeCase {
    pub kappa: f32,
    pub beta_deg: f32,
    pub grazing: bool,
    pub truth: f32,
    /// Relative error `|F − truth| / truth` per method, in `methods` order.
    pub rel_err: Vec<f32>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LobeSpec {
    pub kappas: Vec<f32>,
    pub betas_deg: Vec<f32>,
    /// Random (μ, wi, wo) triples per (κ, β); a quarter of them grazing.
    pub angles: usize,
    pub samples: usize,
    pub seed: u64,
    /// Filter names for [`filter::by_name`].
    pub methods: Vec<String>,
}

impl Default for LobeSpec {
    fn default() -> Self {
        LobeSpec {
            kappas: vec![1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1e3, 1e4],
            betas_deg: vec![2.0, 6.0, 10.0, 15.0],
            angles: 48,
            samples: 1 << 17,
            seed: 1,
            methods: vec!["vmf-paper".into(), "vmf".into()],
        }
    }
}

/// Runs the sweep. The material is the demo one with `β_R = β` and
/// `β_TT = 1.5β` (the demo's ratio). A grazing case puts `wi` within
/// 5.7° of ±μ (|wi·μ| ≥ 0.995), where `cos θi → 0`. Cases whose truth
/// is below 1e-4 of the sweep's median are dropped: relative error of
/// a value that small says nothing about the image.
pub fn run(spec: &LobeSpec, mut progress: impl FnMut(usize, usize)) -> Result<Vec<LobeCase>, String> {
    let mut rng = fiberlod::rng::SplitMix64::new(spec.seed);
    let mut u = move || rng.next_f32();
    let total = spec.kappas.len() * spec.betas_deg.len() * spec.angles;
    let mut cases = Vec::with_capacity(total);
    for &kappa in &spec.kappas {
        for &beta in &spec.betas_deg {
            let params = Params { beta_r: beta.to_radians(), beta_tt: (1.5 * beta).to_radians(), ..Params::default() };
            let filters: Vec<Box<dyn Filter>> = spec
                .methods
                .iter()
                .map(|m| filter::by_name(m, params))
                .collect::<fiberlod::Result<_>>()
                .map_err(|e| e.to_string())?;
            for a in 0..spec.angles {
                let mu = vmf::sample(Vec3::Z, 0.0, u(), u());
                let grazing = a % 4 == 3;
                let wi = if grazing {
                    let (e1, _) = vmf::basis(mu);
                    let sign = if u() < 0.5 { 1.0 } else { -1.0 };
                    (mu * sign * (0.995 + 0.005 * u()) + e1 * 0.09).normalize()
                } else {
                    vmf::sample(Vec3::Z, 0.0, u(), u())
                };
                let wo = vmf::sample(Vec3::Z, 0.0, u(), u());
                let truth = brute_force(&params, mu, kappa, wi, wo, spec.samples).element_sum();
                let stats = vmf_stats(mu, kappa);
                let rel_err = filters
                    .iter()
                    .map(|f| (f.eval(&stats, wi, wo).element_sum() - truth).abs() / truth.max(1e-30))
                    .collect();
                cases.push(LobeCase { kappa, beta_deg: beta, grazing, truth, rel_err });
                progress(cases.len(), total);
            }
        }
    }
    let mut truths: Vec<f32> = cases.iter().map(|c| c.truth).collect();
    truths.sort_by(f32::total_cmp);
    let floor = 1e-4 * truths.get(truths.len() / 2).copied().unwrap_or(0.0);
    cases.retain(|c| c.truth > floor);
    Ok(cases)
}

/// `Σ|F − truth| / Σ truth` of method `mi` over some cases.
pub fn weighted_error(cases: &[&LobeCase], mi: usize) -> f32 {
    let abs: f64 = cases.iter().map(|c| (c.rel_err[mi] * c.truth) as f64).sum();
    let total: f64 = cases.iter().map(|c| c.truth as f64).sum();
    (abs / total.max(1e-30)) as f32
}

/// Percentile by nearest rank of a sorted slice.
pub fn percentile(sorted: &[f32], q: f64) -> f32 {
    if sorted.is_empty() {
        return f32::NAN;
    }
    let i = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted[i]
}

/// A Markdown table of error percentiles per method: overall, per κ, and
/// for the grazing cases. `weighted` is `Σ|F − truth| / Σ truth`: the error
/// weighted by how much each case contributes, which is what an image sees.
pub fn report(spec: &LobeSpec, cases: &[LobeCase]) -> String {
    let mut out =
        String::from("| method | cases | p50 | p90 | p99 | max | weighted |\n|---|---|---|---|---|---|---|\n");
    type Keep = Box<dyn Fn(&LobeCase) -> bool>;
    let mut groups: Vec<(String, Keep)> = vec![("all".into(), Box::new(|_| true))];
    for &k in &spec.kappas {
        groups.push((format!("κ = {k}"), Box::new(move |c: &LobeCase| c.kappa == k)));
    }
    groups.push(("grazing".into(), Box::new(|c: &LobeCase| c.grazing)));
    for (mi, m) in spec.methods.iter().enumerate() {
        for (name, keep) in &groups {
            let group: Vec<&LobeCase> = cases.iter().filter(|c| keep(c)).collect();
            let mut e: Vec<f32> = group.iter().map(|c| c.rel_err[mi]).collect();
            e.sort_by(f32::total_cmp);
            if e.is_empty() {
                // No case of this group survived (too few angles): say so, print no NaN.
                out += &format!("| {m} ({name}) | 0 | – | – | – | – | – |\n");
                continue;
            }
            out += &format!(
                "| {m} ({name}) | {} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} |\n",
                e.len(),
                percentile(&e, 0.5),
                percentile(&e, 0.9),
                percentile(&e, 0.99),
                e.last().copied().unwrap_or(f32::NAN),
                weighted_error(&group, mi)
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The QMC truth converges: 2^14 and 2^17 points agree to 1% on a
    /// moderately wide lobe (the lattice error falls roughly as 1/N).
    #[test]
    fn brute_force_converges() {
        let p = Params::default();
        let (mu, wi, wo) = (Vec3::X, Vec3::new(0.3, 0.2, 0.93).normalize(), Vec3::new(-0.4, 0.1, 0.9).normalize());
        for kappa in [3.0, 100.0] {
            let a = brute_force(&p, mu, kappa, wi, wo, 1 << 14).element_sum();
            let b = brute_force(&p, mu, kappa, wi, wo, 1 << 17).element_sum();
            assert!((a - b).abs() < 0.01 * b, "κ={kappa}: {a} vs {b}");
        }
    }

    /// A reduced sweep (96 cases). Its measured values: vmf median 0.060,
    /// weighted 0.14 (vmf-paper 0.27); for κ ≥ 1e3 medians 0.003 (vmf) and
    /// 0.017 (vmf-paper). The bounds allow 1.5× for the small sample and
    /// assert the ordering: vmf's closed form beats the paper's.
    #[test]
    fn per_cluster_integral_is_accurate() {
        let spec = LobeSpec {
            kappas: vec![3.0, 30.0, 1e3],
            betas_deg: vec![6.0],
            angles: 32,
            samples: 1 << 15,
            ..LobeSpec::default()
        };
        let cases = run(&spec, |_, _| {}).unwrap();
        let sorted = |mi: usize, keep: &dyn Fn(&LobeCase) -> bool| {
            let mut e: Vec<f32> = cases.iter().filter(|c| keep(c)).map(|c| c.rel_err[mi]).collect();
            e.sort_by(f32::total_cmp);
            e
        };
        let all: Vec<&LobeCase> = cases.iter().collect();
        let (w_vmf, w_paper) = (weighted_error(&all, 1), weighted_error(&all, 0));
        assert!(percentile(&sorted(1, &|_| true), 0.5) < 0.09);
        assert!(w_vmf < 0.2 && w_vmf < 0.75 * w_paper, "weighted: vmf {w_vmf}, vmf-paper {w_paper}");
        assert!(percentile(&sorted(1, &|c| c.kappa >= 1e3), 0.5) < 5e-3);
        assert!(percentile(&sorted(0, &|c| c.kappa >= 1e3), 0.5) < 3e-2);
    }
}
