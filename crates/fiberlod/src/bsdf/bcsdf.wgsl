// #import contract

// The per-texel fiber BCSDF (MATH.md §2): the GPU twin of
// `fiberlod::bsdf`, formula for formula.


struct Angles {
    sin_theta_i: f32,
    cos_theta_i: f32,
    theta_h: f32,
    cos2_theta_d: f32,
    phi: f32,
    cos_half_phi: f32,
};

// atan2 in (−π, π] to 4e-8 rad, with atan2(0, 0) = 0 as in Rust: the same
// polynomial as `fiberlod`'s vectorised kernel (`filter/lanes.rs`).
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

// w's projection onto the plane ⊥ t from the chord toward ±t
// (`bsdf::project`); its length is cos θ, precise when w ∥ ±t.
fn project_perp(w: vec3<f32>, t: vec3<f32>, s: f32) -> vec3<f32> {
    var d = w + t;
    if (s >= 0.0) {
        d = w - t;
    }
    return d - t * dot(t, d);
}

fn fiber_angles(t: vec3<f32>, wi: vec3<f32>, wo: vec3<f32>) -> Angles {
    let si = clamp(dot(wi, t), -1.0, 1.0);
    let so = clamp(dot(wo, t), -1.0, 1.0);
    let ui = project_perp(wi, t, si);
    let uo = project_perp(wo, t, so);
    let ci = min(length(ui), 1.0);
    let co = min(length(uo), 1.0);
    let theta_h = 0.5 * fiber_atan2(si * co + ci * so, ci * co - si * so);
    let az = azimuth(ui, uo, ci, co);
    return Angles(si, ci, theta_h, cos2_half_difference(si, so, ci, co), fiber_atan2(az.y, az.x), az.z);
}

// cos²θd without cancellation (`bsdf::cos2_half_difference`).
fn cos2_half_difference(si: f32, so: f32, ci: f32, co: f32) -> f32 {
    let cos_diff = co * ci + so * si;
    var v = 0.5 * (1.0 + cos_diff);
    if (cos_diff < 0.0) {
        let sin_diff = so * ci - co * si;
        v = 0.5 * sin_diff * sin_diff / (1.0 - cos_diff);
    }
    return max(v, COS2_THETA_D_MIN);
}

// (cos φ, sin φ, cos(φ/2)) from the projections (`bsdf::Azimuth`).
fn azimuth(ui: vec3<f32>, uo: vec3<f32>, ci: f32, co: f32) -> vec3<f32> {
    let den = ci * co;
    if (den > AZIMUTH_DEN_MIN) {
        let inv = 1.0 / den;
        return vec3<f32>(
            clamp(dot(ui, uo) * inv, -1.0, 1.0),
            min(length(cross(ui, uo)) * inv, 1.0),
            min(0.5 * length(ui / ci + uo / co), 1.0),
        );
    }
    return vec3<f32>(1.0, 0.0, 1.0);
}

// What R's slow factors need at t, without fiber_angles' θh and φ:
// (cos θi, cos²θd, cos(φ/2)), the same values fiber_angles returns.
fn fiber_cosines(t: vec3<f32>, wi: vec3<f32>, wo: vec3<f32>) -> vec3<f32> {
    let si = clamp(dot(wi, t), -1.0, 1.0);
    let so = clamp(dot(wo, t), -1.0, 1.0);
    let ui = project_perp(wi, t, si);
    let uo = project_perp(wo, t, so);
    let ci = min(length(ui), 1.0);
    let co = min(length(uo), 1.0);
    return vec3<f32>(ci, cos2_half_difference(si, so, ci, co), azimuth(ui, uo, ci, co).z);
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

// The texel response of yarn of linear colour `rgb` (MATH.md §2.6,
// `bsdf::response_coloured`): R white, TT and D times `rgb`.
fn bcsdf_response_coloured(p: BcsdfParams, t: vec3<f32>, c: f32, rgb: vec3<f32>, wi: vec3<f32>, wo: vec3<f32>) -> vec3<f32> {
    let a = fiber_angles(t, wi, wo);
    return (eval_r(p, a) + (eval_tt(p, a) + eval_d(p)) * rgb) * (c * a.cos_theta_i);
}
