// #import contract

// von Mises–Fisher helpers (MATH.md §4): the GPU twin of `fiberlod::vmf`.

fn vmf_pdf(t: vec3<f32>, mu: vec3<f32>, kappa: f32) -> f32 {
    if (kappa < 1e-4) {
        return (1.0 / (4.0 * PI)) * (1.0 + kappa * dot(mu, t));
    }
    // κ/(2π(1−e^{−2κ})) exp(κ(μ·t − 1)), stable for large κ; 1 − e^{−2κ}
    // by its series where it would cancel (the CPU uses exp_m1).
    var one_minus = 1.0 - exp(-2.0 * kappa);
    if (kappa < 0.05) {
        let x = 2.0 * kappa;
        one_minus = x * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0))));
    }
    return kappa / (2.0 * 3.14159265358979 * one_minus) * exp(kappa * (dot(mu, t) - 1.0));
}

// A(κ) = coth κ − 1/κ. In f32 the closed form cancels below κ ≈ 0.5, where
// the series κ/3 − κ³/45 + 2κ⁵/945 − κ⁷/4725 is exact to 4e-8.
fn mean_resultant_length(kappa: f32) -> f32 {
    if (kappa < 0.5) {
        let k2 = kappa * kappa;
        return kappa * (1.0 / 3.0 - k2 * (1.0 / 45.0 - k2 * (2.0 / 945.0 - k2 / 4725.0)));
    }
    let e = exp(-2.0 * kappa);
    return (1.0 + e) / (1.0 - e) - 1.0 / kappa;
}

// Banerjee's inverse with r clamped to [0, 1 − R_EPS]; (1 − r)(1 + r) is
// exact near 1.
fn kappa_from_r(r_in: f32) -> f32 {
    var r = clamp(r_in, 0.0, 1.0 - R_EPS);
    if (r_in != r_in) {
        r = 0.0;
    }
    return (3.0 * r - r * r * r) / ((1.0 - r) * (1.0 + r));
}

struct VmfLobe {
    mu: vec3<f32>,
    kappa: f32,
};

fn vmf_from_mean(rbar: vec3<f32>) -> VmfLobe {
    let len = length(rbar);
    if (len <= 1e-12) {
        return VmfLobe(vec3<f32>(0.0, 0.0, 1.0), 0.0);
    }
    return VmfLobe(rbar / len, kappa_from_r(len));
}
