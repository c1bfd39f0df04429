// The per-texel fiber BCSDF (MATH.md §2): the GPU twin of
// `fiberlod_core::bcsdf`, formula for formula.

const PI: f32 = 3.14159265358979;
const INV_SQRT_2PI: f32 = 0.3989422804;
// See `fiberlod_core::bcsdf::COS2_THETA_D_MIN`.
const COS2_THETA_D_MIN: f32 = 1e-4;

// RGB albedos are vec4 so the struct has no implicit padding.
struct BcsdfParams {
    beta_r: f32,
    alpha_r: f32,
    beta_tt: f32,
    alpha_tt: f32,
    gamma_tt: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
    a_r: vec4<f32>,
    a_tt: vec4<f32>,
    a_d: vec4<f32>,
};

struct Angles {
    sin_theta_i: f32,
    cos_theta_i: f32,
    theta_h: f32,
    cos2_theta_d: f32,
    phi: f32,
    cos_half_phi: f32,
};

// atan2 in (−π, π] to 4e-8 rad, with atan2(0, 0) = 0 as in Rust: the same
// polynomial as `fiberlod_core`'s vectorised kernel (`filter/lanes.rs`).
// Drivers may implement `atan2`/`acos` far more loosely (Vulkan allows
// 4096 ulp; lavapipe's errs by ~1e-4 rad, a 1e-3 error in N_TT).
fn fiber_atan2(y: f32, x: f32) -> f32 {
    let ax = abs(x);
    let ay = abs(y);
    let hi = max(ax, ay);
    var a = 0.0;
    if (hi > 0.0) {
        a = min(ax, ay) / hi;
    }
    let s = a * a;
    let p = 0.9999994368 + s * (-0.3333010668 + s * (0.1994850899 + s * (-0.1391580226 + s * (0.0965625647
        + s * (-0.05606317673 + s * (0.02194661103 + s * -0.004073309464))))));
    var r = a * p;
    if (ay > ax) {
        r = 0.5 * PI - r;
    }
    if (x < 0.0) {
        r = PI - r;
    }
    if (y < 0.0) {
        r = -r;
    }
    return r;
}

// acos on [−1, 1] through fiber_atan2, with √((1−c)(1+c)) exact near ±1.
fn fiber_acos(c: f32) -> f32 {
    return fiber_atan2(sqrt(max((1.0 - c) * (1.0 + c), 0.0)), c);
}

fn fiber_angles(t: vec3<f32>, wi: vec3<f32>, wo: vec3<f32>) -> Angles {
    let si = clamp(dot(wi, t), -1.0, 1.0);
    let so = clamp(dot(wo, t), -1.0, 1.0);
    // cos θ = |w × t|: well conditioned when w ∥ ±t.
    let ci = min(length(cross(wi, t)), 1.0);
    let co = min(length(cross(wo, t)), 1.0);
    let theta_h = 0.5 * fiber_atan2(si * co + ci * so, ci * co - si * so);
    let cs = cos_terms(si, so, ci, co, wi, wo);
    return Angles(si, ci, theta_h, cs.x, fiber_acos(cs.y), cs.z);
}

// (cos²θd, cos φ, cos(φ/2)) from the sines and cosines of θi and θo.
fn cos_terms(si: f32, so: f32, ci: f32, co: f32, wi: vec3<f32>, wo: vec3<f32>) -> vec3<f32> {
    let cos2d = max(0.5 * (1.0 + co * ci + so * si), COS2_THETA_D_MIN);
    let den = ci * co;
    var cos_phi = 1.0;
    if (den > 1e-6) {
        cos_phi = clamp((dot(wi, wo) - si * so) / den, -1.0, 1.0);
    }
    return vec3<f32>(cos2d, cos_phi, sqrt(max(0.5 * (1.0 + cos_phi), 0.0)));
}

// What R's slow factors need at t, without fiber_angles' θh and φ:
// (cos θi, cos²θd, cos(φ/2)), the same values fiber_angles returns.
fn fiber_cosines(t: vec3<f32>, wi: vec3<f32>, wo: vec3<f32>) -> vec3<f32> {
    let si = clamp(dot(wi, t), -1.0, 1.0);
    let so = clamp(dot(wo, t), -1.0, 1.0);
    let ci = min(length(cross(wi, t)), 1.0);
    let co = min(length(cross(wo, t)), 1.0);
    let cs = cos_terms(si, so, ci, co, wi, wo);
    return vec3<f32>(ci, cs.x, cs.z);
}

fn gaussian(beta: f32, x: f32) -> f32 {
    return INV_SQRT_2PI / beta * exp(-0.5 * x * x / (beta * beta));
}

fn wrapped_gaussian(gamma: f32, x: f32) -> f32 {
    return gaussian(gamma, x) + gaussian(gamma, x - 2.0 * PI) + gaussian(gamma, x + 2.0 * PI);
}

fn n_r(cos_half_phi: f32) -> f32 {
    return 0.25 * cos_half_phi;
}

fn n_tt(gamma_tt: f32, phi: f32) -> f32 {
    return wrapped_gaussian(gamma_tt, PI - phi);
}

fn eval_r(p: BcsdfParams, a: Angles) -> vec3<f32> {
    return p.a_r.xyz * (0.5 * gaussian(p.beta_r, a.theta_h - p.alpha_r) * n_r(a.cos_half_phi) / a.cos2_theta_d);
}

fn eval_tt(p: BcsdfParams, a: Angles) -> vec3<f32> {
    return p.a_tt.xyz * (0.5 * gaussian(p.beta_tt, a.theta_h - p.alpha_tt) * n_tt(p.gamma_tt, a.phi) / a.cos2_theta_d);
}

fn eval_d(p: BcsdfParams) -> vec3<f32> {
    return p.a_d.xyz / (PI * PI);
}

fn bcsdf_eval(p: BcsdfParams, t: vec3<f32>, wi: vec3<f32>, wo: vec3<f32>) -> vec3<f32> {
    let a = fiber_angles(t, wi, wo);
    return eval_r(p, a) + eval_tt(p, a) + eval_d(p);
}

// Texel response ρ = c · S · cos θi under unit irradiance.
fn bcsdf_response(p: BcsdfParams, t: vec3<f32>, c: f32, wi: vec3<f32>, wo: vec3<f32>) -> vec3<f32> {
    let a = fiber_angles(t, wi, wo);
    return (eval_r(p, a) + eval_tt(p, a) + eval_d(p)) * (c * a.cos_theta_i);
}
