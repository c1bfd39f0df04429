// #import bcsdf
// #import vmf

// The filters (MATH.md §5–6): GPU twins of `fiberlod::filter`. Each
// takes a footprint's linear statistics as the textures deliver them:
// `mean = (mean c·t, mean c)`, a symmetric second moment as
// `m2a = (xx, yy, zz, xy)`, `m2b = (xz, yz)`, and per cluster
// `cl = (mean c·t·1_j, mean c·1_j)` with its second moment likewise.
//
// Yarn colour (MATH.md §2.6): each takes a `tint`, `.rgb` the footprint's
// mean c·rgb (the baselines) or the cluster's mean c·rgb·1_j (vmf-paper,
// vmf), and `.w` 1; R stays white, TT and D are weighed by the tint
// (`filter::coloured_lobes`). `.w` 0 is white yarn (`white()`), whose
// lobes combine exactly as they did before colour, weighed by c or W_j.

fn white() -> vec4<f32> {
    return vec4<f32>(0.0);
}

// One cluster's unit-albedo lobes `l` = (R, TT, D) with weight `w` and
// `tint`: `filter::coloured_lobes`.
fn coloured_lobes(p: BcsdfParams, l: vec3<f32>, w: f32, tint: vec4<f32>) -> vec3<f32> {
    if (tint.w == 0.0) {
        return (p.a_r.xyz * l.x + p.a_tt.xyz * l.y + eval_d(p) * l.z) * w;
    }
    return p.a_r.xyz * (l.x * w) + (p.a_tt.xyz * l.y + eval_d(p) * l.z) * tint.rgb;
}

// `separate`'s tint of a cluster of weight `w` (`filter::Separate`): the
// footprint's mean colour `mean c·rgb / mean c` times `w`.
fn separate_tint(mean_colour: vec3<f32>, mean_c: f32, w: f32) -> vec4<f32> {
    if (mean_c <= 0.0) {
        return vec4<f32>(0.0, 0.0, 0.0, 1.0);
    }
    return vec4<f32>(mean_colour / mean_c * w, 1.0);
}

// Cluster j's (xz, yz) from the layer it shares with its pair (see
// `fiberlod::bake::gpu_layout`): .xy for even j, .zw for odd.
fn pair_half(v: vec4<f32>, j: u32) -> vec2<f32> {
    if ((j & 1u) == 0u) {
        return v.xy;
    }
    return v.zw;
}

fn sym3_quad(m2a: vec4<f32>, m2b: vec2<f32>, g: vec3<f32>) -> f32 {
    return m2a.x * g.x * g.x + m2a.y * g.y * g.y + m2a.z * g.z * g.z
        + 2.0 * (m2a.w * g.x * g.y + m2b.x * g.x * g.z + m2b.y * g.y * g.z);
}

fn sym3_mul(m2a: vec4<f32>, m2b: vec2<f32>, g: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(
        m2a.x * g.x + m2a.w * g.y + m2b.x * g.z,
        m2a.w * g.x + m2a.y * g.y + m2b.y * g.z,
        m2b.x * g.x + m2b.y * g.y + m2a.z * g.z,
    );
}

fn unit_perp(w: vec3<f32>, t: vec3<f32>) -> vec3<f32> {
    let p = w - t * dot(w, t);
    let l = length(p);
    if (l > 1e-6) {
        return p / l;
    }
    return vec3<f32>(0.0);
}

// ∇θh at unit t, in the plane ⊥ t; its length is cos(φ/2).
fn grad_theta_h(t: vec3<f32>, wi: vec3<f32>, wo: vec3<f32>) -> vec3<f32> {
    return 0.5 * (unit_perp(wi, t) + unit_perp(wo, t));
}

fn with_betas(p: BcsdfParams, beta_r: f32, beta_tt: f32) -> BcsdfParams {
    var q = p;
    q.beta_r = beta_r;
    q.beta_tt = beta_tt;
    return q;
}

fn shade_single(p: BcsdfParams, c: f32, tint: vec4<f32>, t: vec3<f32>, wi: vec3<f32>, wo: vec3<f32>, beta_r: f32, beta_tt: f32) -> vec3<f32> {
    let q = with_betas(p, beta_r, beta_tt);
    let a = fiber_angles(t, wi, wo);
    if (tint.w == 0.0) {
        return (eval_r(q, a) + eval_tt(q, a) + eval_d(q)) * (c * a.cos_theta_i);
    }
    return (eval_r(q, a) * c + (eval_tt(q, a) + eval_d(q)) * tint.rgb) * a.cos_theta_i;
}

// Normalised mean tangent (xyz) and |t̄| (w); cancelled tangents shade the normal.
fn mean_tangent(mean: vec4<f32>) -> vec4<f32> {
    let c = mean.w;
    let len = length(mean.xyz);
    if (c <= 0.0 || len <= 1e-9 * c) {
        return vec4<f32>(0.0, 0.0, 1.0, 0.0);
    }
    return vec4<f32>(mean.xyz / len, min(len / c, 1.0));
}

fn naive_eval(p: BcsdfParams, mean: vec4<f32>, tint: vec4<f32>, wi: vec3<f32>, wo: vec3<f32>) -> vec3<f32> {
    let t = mean_tangent(mean);
    return shade_single(p, mean.w, tint, t.xyz, wi, wo, p.beta_r, p.beta_tt);
}

fn toksvig_eval(p: BcsdfParams, mean: vec4<f32>, tint: vec4<f32>, wi: vec3<f32>, wo: vec3<f32>) -> vec3<f32> {
    let t = mean_tangent(mean);
    var v = 1e4;
    if (t.w > 0.0) {
        v = (1.0 - t.w) / t.w;
    }
    return shade_single(p, mean.w, tint, t.xyz, wi, wo, sqrt(p.beta_r * p.beta_r + v), sqrt(p.beta_tt * p.beta_tt + v));
}

fn moments_eval(p: BcsdfParams, mean: vec4<f32>, m2a: vec4<f32>, m2b: vec2<f32>, tint: vec4<f32>, wi: vec3<f32>, wo: vec3<f32>) -> vec3<f32> {
    let c = mean.w;
    if (c <= 0.0) {
        return vec3<f32>(0.0);
    }
    let t = mean_tangent(mean).xyz;
    let e = mean.xyz / c;
    let g = grad_theta_h(t, wi, wo);
    let eg = dot(e, g);
    let v = max(sym3_quad(m2a / c, m2b / c, g) - eg * eg, 0.0);
    return shade_single(p, c, tint, t, wi, wo, sqrt(p.beta_r * p.beta_r + v), sqrt(p.beta_tt * p.beta_tt + v));
}

// The paper's SG longitudinal term convolved with vMF(μ, κ); see
// `fiberlod::filter::sg_longitudinal` for the choice of v and λ.
fn sg_longitudinal(beta: f32, alpha: f32, theta_h: f32, grad_len: f32, kappa: f32) -> f32 {
    let lambda = grad_len * grad_len / (beta * beta);
    var delta = 0.0;
    if (grad_len > 1e-6) {
        delta = clamp((alpha - theta_h) / grad_len, -0.5 * PI, 0.5 * PI);
    }
    let s = sin(0.5 * delta);
    let one_minus_cos = 2.0 * s * s;
    let x = theta_h - alpha;
    let denom = max(kappa + lambda, 1e-20);
    let e = -0.5 * x * x / (beta * beta) + lambda * lambda / denom * one_minus_cos;
    return INV_SQRT_2PI / beta * kappa / denom * exp(e);
}

// One cluster of `vmf-paper`, weighted by its coverage and `tint`.
fn vmf_paper_cluster(p: BcsdfParams, cl: vec4<f32>, tint: vec4<f32>, wi: vec3<f32>, wo: vec3<f32>) -> vec3<f32> {
    let w = cl.w;
    if (w <= 0.0) {
        return vec3<f32>(0.0);
    }
    let lobe = vmf_from_mean(cl.xyz / w);
    let a = fiber_angles(lobe.mu, wi, wo);
    let s = a.cos_theta_i / a.cos2_theta_d;
    let mr = sg_longitudinal(p.beta_r, p.alpha_r, a.theta_h, a.cos_half_phi, lobe.kappa);
    let mtt = sg_longitudinal(p.beta_tt, p.alpha_tt, a.theta_h, a.cos_half_phi, lobe.kappa);
    let l = vec3<f32>(0.5 * mr * s * n_r(a.cos_half_phi), 0.5 * mtt * s * n_tt(p.gamma_tt, a.phi), a.cos_theta_i);
    return coloured_lobes(p, l, w, tint);
}

fn exp_map(mu: vec3<f32>, d: vec3<f32>) -> vec3<f32> {
    let l = length(d);
    if (l < 1e-9) {
        return mu;
    }
    return normalize(mu * cos(l) + d * (sin(l) / l));
}

// The principal axes of a cluster's tangent-plane covariance m2/w (valid
// ⊥ mu), in Duff et al.'s basis of mu: `filter::principal_axes`.
struct Axes {
    u1: vec3<f32>,
    l1: f32,
    u2: vec3<f32>,
    l2: f32,
};

fn principal_axes(m2a: vec4<f32>, m2b: vec2<f32>, w: f32, mu: vec3<f32>) -> Axes {
    let sgn = select(-1.0, 1.0, mu.z >= 0.0);
    let ba = -1.0 / (sgn + mu.z);
    let bb = mu.x * mu.y * ba;
    let e1 = vec3<f32>(1.0 + sgn * mu.x * mu.x * ba, sgn * bb, -sgn * mu.x);
    let e2 = vec3<f32>(bb, sgn + mu.y * mu.y * ba, -mu.y);
    let eig = sym2_eigen(sym3_quad(m2a, m2b, e1) / w, sym3_quad(m2a, m2b, e2) / w, dot(sym3_mul(m2a, m2b, e2), e1) / w);
    return Axes(e1 * eig.x + e2 * eig.y, eig.z, e2 * eig.x - e1 * eig.y, eig.w);
}

// The symmetric 2×2 matrix [[a, c], [c, b]]'s unit eigenvector of the
// larger eigenvalue (xy) and its eigenvalues λ1 ≥ λ2 floored at 0 (zw):
// `filter::vmf::sym2_eigen`.
fn sym2_eigen(a: f32, b: f32, c: f32) -> vec4<f32> {
    let mid = 0.5 * (a + b);
    let half = 0.5 * (a - b);
    let disc = sqrt(half * half + c * c);
    var e = select(vec2<f32>(c, disc - half), vec2<f32>(half + disc, c), half >= 0.0);
    let n = length(e);
    e = select(vec2<f32>(1.0, 0.0), e / n, n > 1e-30);
    return vec4<f32>(e, max(mid + disc, 0.0), max(mid - disc, 0.0));
}

// TT's integrand at one node (its angles), without A_TT/2, and cos θi
// for D.
fn tt_at(p: BcsdfParams, a: Angles, vtt: f32) -> vec2<f32> {
    let f = gaussian(sqrt(vtt), a.theta_h - p.alpha_tt) * a.cos_theta_i / a.cos2_theta_d * n_tt(p.gamma_tt, a.phi);
    return vec2<f32>(f, a.cos_theta_i);
}

// A cluster's Gaussian in the plane ⊥ mu, split for the nodes:
// `filter::ClusterPlane`.
struct ClusterPlane {
    u1: vec3<f32>,
    a1: f32,
    u2: vec3<f32>,
    a2: f32,
    widen: f32,
    g1: f32,
    g2: f32,
};

fn cluster_plane(ax: Axes, g: vec3<f32>, floor: f32) -> ClusterPlane {
    let g1 = dot(g, ax.u1);
    let g2 = dot(g, ax.u2);
    let widen = min(ax.l1, floor) * g1 * g1 + min(ax.l2, floor) * g2 * g2;
    return ClusterPlane(ax.u1, max(ax.l1 - floor, 0.0), ax.u2, max(ax.l2 - floor, 0.0), widen, g1, g2);
}

// The slow factors at one node: (S_R, S_TT) = (N_R, N_TT) cos θi / cos²θd.
fn slow_factors(p: BcsdfParams, a: Angles) -> vec2<f32> {
    let s = a.cos_theta_i / a.cos2_theta_d;
    return s * vec2<f32>(n_r(a.cos_half_phi), n_tt(p.gamma_tt, a.phi));
}

// One lobe `g(β; θh − α)` of a cluster by the seven-node rule over the
// cluster conditioned on the lobe: `filter::conditioned_nodes` and
// `conditioned_lobes`. `pick` selects R (0) or TT (1); returns the lobe
// without A/2's A.
fn conditioned_lobe(p: BcsdfParams, pl: ClusterPlane, mu: vec3<f32>, theta_h: f32, beta: f32, alpha: f32, pick: u32, wi: vec3<f32>, wo: vec3<f32>) -> f32 {
    let x = theta_h - alpha;
    let s1 = pl.a1 * pl.g1;
    let s2 = pl.a2 * pl.g2;
    let spread = s1 * pl.g1 + s2 * pl.g2;
    let v = beta * beta + pl.widen + spread;
    var k = x / v;
    let mahal = abs(k) * sqrt(spread);
    if (mahal > TILT_MAX_SIGMA) {
        k = k * (TILT_MAX_SIGMA / mahal);
    }
    let m = vec2<f32>(-s1 * k, -s2 * k);
    let eig = sym2_eigen(max(pl.a1 - s1 * s1 / v, 0.0), max(pl.a2 - s2 * s2 / v, 0.0), -s1 * s2 / v);
    let e = eig.xy;
    let r1 = sqrt(eig.z);
    let r2 = sqrt(eig.w);
    var mean = 0.0;
    for (var i = 0u; i < 7u; i = i + 1u) {
        let node = HEX_RULE[i];
        let a = node.x * r1;
        let b = node.y * r2;
        var d = pl.u1 * (m.x + a * e.x - b * e.y) + pl.u2 * (m.y + a * e.y + b * e.x);
        let l = length(d);
        if (l > 0.5 * PI) {
            d = d * (0.5 * PI / l);
        }
        let f = slow_factors(p, fiber_angles(exp_map(mu, d), wi, wo));
        mean = mean + node.z * select(f.x, f.y, pick == 1u);
    }
    return 0.5 * gaussian(sqrt(v), x) * mean;
}

// One cluster of `vmf` (default options), weighted by its coverage and
// `tint`: covariance widening along ∇θh,
// R's slow factors at the lobe-tilted point, TT and D by the three-node
// Gauss–Hermite rule along the major axis (`filter::tt_d_at_nodes`), whose
// variance less `floor` (`VmfOptions::node_floor`: the stored moments'
// rounding variance, set per texture format) places the nodes; near the
// azimuth's swing (`swing` major deviations, `filter::SWING_SIGMAS`; 0
// for none, which a constant argument compiles out), seven lobe-conditioned
// nodes for R and TT instead.
fn vmf_cluster(p: BcsdfParams, cl: vec4<f32>, m2a: vec4<f32>, m2b: vec2<f32>, tint: vec4<f32>, wi: vec3<f32>, wo: vec3<f32>, floor: f32, swing: f32) -> vec3<f32> {
    if (cl.w <= 0.0) {
        return vec3<f32>(0.0);
    }
    return vmf_cluster_lit(p, vmf_cluster_prep(cl, m2a, m2b, floor), m2a, m2b, tint, wi, wo, floor, swing);
}

// What `vmf_cluster` computes of a cluster (weight w > 0) before it sees a
// light (MATH.md §2.7: one set-up for all of a pixel's lights): its mean
// direction, principal axes and the two TT/D nodes off mu.
struct VmfPrep {
    mu: vec3<f32>,
    w: f32,
    ax: Axes,
    t_plus: vec3<f32>,
    t_minus: vec3<f32>,
};

fn vmf_cluster_prep(cl: vec4<f32>, m2a: vec4<f32>, m2b: vec2<f32>, floor: f32) -> VmfPrep {
    let w = cl.w;
    let mu = vmf_from_mean(cl.xyz / w).mu;
    let ax = principal_axes(m2a, m2b, w, mu);
    let step = ax.u1 * min(sqrt(3.0 * max(ax.l1 - floor, 0.0)), 0.5 * PI);
    return VmfPrep(mu, w, ax, exp_map(mu, step), exp_map(mu, -step));
}

// `vmf_cluster` of a prepared cluster under one light.
fn vmf_cluster_lit(p: BcsdfParams, c: VmfPrep, m2a: vec4<f32>, m2b: vec2<f32>, tint: vec4<f32>, wi: vec3<f32>, wo: vec3<f32>, floor: f32, swing: f32) -> vec3<f32> {
    let w = c.w;
    let mu = c.mu;
    let a = fiber_angles(mu, wi, wo);
    let g = grad_theta_h(mu, wi, wo);
    let ax = c.ax;
    // Near the azimuth's swing: seven lobe-conditioned nodes for R and TT,
    // D at mu (`filter::near_swing_at`, `filter::conditioned_lobes`).
    let so = dot(wo, mu);
    if (swing > 0.0 && min(a.cos_theta_i, sqrt(max(1.0 - so * so, 0.0))) < swing * sqrt(ax.l1)) {
        let pl = cluster_plane(ax, g, floor);
        let r = conditioned_lobe(p, pl, mu, a.theta_h, p.beta_r, p.alpha_r, 0u, wi, wo);
        let tt = conditioned_lobe(p, pl, mu, a.theta_h, p.beta_tt, p.alpha_tt, 1u, wi, wo);
        return coloured_lobes(p, vec3<f32>(r, tt, a.cos_theta_i), w, tint);
    }
    let v = max(sym3_quad(m2a, m2b, g) / w, 0.0);
    let vr = p.beta_r * p.beta_r + v;
    let xr = a.theta_h - p.alpha_r;
    var sg = sym3_mul(m2a, m2b, g) / w;
    sg = sg - mu * dot(sg, mu);
    var k = xr / vr;
    let m = abs(k) * sqrt(v);
    if (m > TILT_MAX_SIGMA) {
        k = k * (TILT_MAX_SIGMA / m);
    }
    let at = fiber_cosines(exp_map(mu, sg * -k), wi, wo);
    let sr = at.x / at.y * n_r(at.z);
    let g2 = dot(g, ax.u2);
    let vtt = p.beta_tt * p.beta_tt + ax.l2 * g2 * g2;
    let plus = tt_at(p, fiber_angles(c.t_plus, wi, wo), vtt);
    let minus = tt_at(p, fiber_angles(c.t_minus, wi, wo), vtt);
    let nodes = (2.0 / 3.0) * tt_at(p, a, vtt) + (1.0 / 6.0) * (plus + minus);
    return coloured_lobes(p, vec3<f32>(0.5 * gaussian(sqrt(vr), xr) * sr, 0.5 * nodes.x, nodes.y), w, tint);
}
