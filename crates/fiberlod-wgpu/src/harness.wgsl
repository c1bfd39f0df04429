// #import uniforms
// #import filter
// #import footprint
// #import frame
// #import light

// Compute entry points that evaluate every WGSL function on arrays of
// inputs, so tests can compare them with the Rust core.

@group(0) @binding(0) var<uniform> u: HarnessUniforms;
@group(0) @binding(1) var<storage, read> inputs: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> clusters: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> outputs: array<vec4<f32>>;

// In: (t, c), wi, wo, (rgb, 0). Out: R, TT, D, S, ρ, ρ of yarn coloured rgb.
@compute @workgroup_size(64)
fn bcsdf_cases(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= u.n) {
        return;
    }
    let t = inputs[4u * i].xyz;
    let c = inputs[4u * i].w;
    let wi = inputs[4u * i + 1u].xyz;
    let wo = inputs[4u * i + 2u].xyz;
    let rgb = inputs[4u * i + 3u].xyz;
    let a = fiber_angles(t, wi, wo);
    outputs[6u * i] = vec4<f32>(eval_r(u.params, a), 0.0);
    outputs[6u * i + 1u] = vec4<f32>(eval_tt(u.params, a), 0.0);
    outputs[6u * i + 2u] = vec4<f32>(eval_d(u.params), 0.0);
    outputs[6u * i + 3u] = vec4<f32>(bcsdf_eval(u.params, t, wi, wo), 0.0);
    outputs[6u * i + 4u] = vec4<f32>(bcsdf_response(u.params, t, c, wi, wo), 0.0);
    outputs[6u * i + 5u] = vec4<f32>(bcsdf_response_coloured(u.params, t, c, rgb, wi, wo), 0.0);
}

// In: (t, κ), (μ, r). Out: (pdf, A(κ), κ(r), κ of the mean μ·r).
@compute @workgroup_size(64)
fn vmf_cases(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= u.n) {
        return;
    }
    let t = inputs[2u * i].xyz;
    let kappa = inputs[2u * i].w;
    let mu = inputs[2u * i + 1u].xyz;
    let r = inputs[2u * i + 1u].w;
    outputs[i] = vec4<f32>(
        vmf_pdf(t, mu, kappa),
        mean_resultant_length(kappa),
        kappa_from_r(r),
        vmf_from_mean(mu * r).kappa,
    );
}

// In: wi, wo, mean, m2a, m2b, the footprint's tint (mean c·rgb, 1; or
// `white()`); per cluster (cl, m2a, m2b, tint) in `clusters`, tints white
// exactly when the footprint's is. Out: naive, toksvig, moments, vmf-paper,
// vmf, separate (vmf with `separate_tint`s).
@compute @workgroup_size(64)
fn filter_cases(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= u.n) {
        return;
    }
    let wi = inputs[6u * i].xyz;
    let wo = inputs[6u * i + 1u].xyz;
    let mean = inputs[6u * i + 2u];
    let m2a = inputs[6u * i + 3u];
    let m2b = inputs[6u * i + 4u].xy;
    let tint = inputs[6u * i + 5u];
    var paper = vec3<f32>(0.0);
    var ours = vec3<f32>(0.0);
    var flat = vec3<f32>(0.0);
    for (var j = 0u; j < u.k; j++) {
        let base = 4u * (i * u.k + j);
        let cl = clusters[base];
        let ct = clusters[base + 3u];
        let ca = clusters[base + 1u];
        let cb = clusters[base + 2u].xy;
        paper += vmf_paper_cluster(u.params, cl, ct, wi, wo);
        ours += vmf_cluster(u.params, cl, ca, cb, ct, wi, wo, u.node_floor, u.swing_sigmas);
        var st = white();
        if (tint.w != 0.0) {
            st = separate_tint(tint.rgb, mean.w, cl.w);
        }
        flat += vmf_cluster(u.params, cl, ca, cb, st, wi, wo, u.node_floor, u.swing_sigmas);
    }
    outputs[6u * i] = vec4<f32>(naive_eval(u.params, mean, tint, wi, wo), 0.0);
    outputs[6u * i + 1u] = vec4<f32>(toksvig_eval(u.params, mean, tint, wi, wo), 0.0);
    outputs[6u * i + 2u] = vec4<f32>(moments_eval(u.params, mean, m2a, m2b, tint, wi, wo), 0.0);
    outputs[6u * i + 3u] = vec4<f32>(paper, 0.0);
    outputs[6u * i + 4u] = vec4<f32>(ours, 0.0);
    outputs[6u * i + 5u] = vec4<f32>(flat, 0.0);
}

// In: (k, j, layers, 0). Out: the contract's layers of cluster j at K = k
// (`fiberlod::bake::gpu_layout::LayerLayout`): (cluster, m2a, m2b, half),
// then of a coloured bake of `layers` layers (colour mean, cluster j's
// colour, 0, 0).
@compute @workgroup_size(64)
fn layout_cases(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= u.n) {
        return;
    }
    let k = u32(inputs[i].x);
    let j = u32(inputs[i].y);
    let layers = u32(inputs[i].z);
    outputs[2u * i] = vec4<f32>(
        f32(layer_cluster(k, j)),
        f32(layer_cluster_m2a(k, j)),
        f32(layer_cluster_m2b(k, j)),
        f32(j & 1u),
    );
    outputs[2u * i + 1u] = vec4<f32>(f32(layer_colour_mean(layers, k)), f32(layer_colour_cluster(layers, k, j)), 0.0, 0.0);
}

// In: (u, v, lod, s + 8n), (dx, dy). Out: the tap's (u, v, lod), 0.
@compute @workgroup_size(64)
fn footprint_tap_cases(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= u.n) {
        return;
    }
    let a = inputs[2u * i];
    let d = inputs[2u * i + 1u];
    let code = u32(a.w);
    outputs[i] = vec4<f32>(footprint_tap(a.xy, d.xy, d.zw, a.z, code % 8u, code / 8u), 0.0);
}

// In: (u, v, size, s + 64·(max + 32·(m − 1))), (dx, dy) in UV. Out: lookup
// s mod n·m² of the n = aniso_taps(dx, dy, max) pieces' m × m sub-boxes,
// (u, v, lod, n).
@compute @workgroup_size(64)
fn aniso_tap_cases(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= u.n) {
        return;
    }
    let a = inputs[2u * i];
    let d = inputs[2u * i + 1u];
    let code = u32(a.w);
    let rest = code / 64u;
    let m = rest / 32u + 1u;
    let n = aniso_taps(d.xy, d.zw, rest % 32u);
    outputs[i] = vec4<f32>(aniso_tap(a.xy, d.xy, d.zw, u32(a.z), (code % 64u) % (n * m * m), n, m), f32(n));
}

// In: (u, v, lod, size), (xi, 0), (dx, dy) in texels. Out: the drawn
// level-0 texel (x, y), the LoD of the derivatives, 0.
@compute @workgroup_size(64)
fn footprint_cases(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= u.n) {
        return;
    }
    let a = inputs[3u * i];
    let size = u32(a.w);
    let t = mip_kernel_texel(a.xy, a.z, size, inputs[3u * i + 1u].xyz);
    let d = inputs[3u * i + 2u];
    outputs[i] = vec4<f32>(f32(t.x), f32(t.y), lod_from_derivatives(d.xy, d.zw, size), 0.0);
}

// In: the frame's rows t, b, n; their derivatives along x (3) and y (3);
// a mean (E[c t], E[c]); a second moment (xx, yy, zz, xy), (xz, yz).
// Out: the rotation vectors wx and wy, then the turned mean and second
// moment (`fiberlod::frame`).
@compute @workgroup_size(64)
fn frame_cases(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= u.n) {
        return;
    }
    let b = 12u * i;
    let t = inputs[b].xyz;
    let bt = inputs[b + 1u].xyz;
    let n = inputs[b + 2u].xyz;
    let wx = frame_rotation(t, bt, n, inputs[b + 3u].xyz, inputs[b + 4u].xyz, inputs[b + 5u].xyz);
    let wy = frame_rotation(t, bt, n, inputs[b + 6u].xyz, inputs[b + 7u].xyz, inputs[b + 8u].xyz);
    let sp = frame_spread_over_pixel(wx, wy);
    let m2 = spread_m2(sp, Sym3(inputs[b + 10u], inputs[b + 11u].xy));
    outputs[5u * i] = vec4<f32>(wx, 0.0);
    outputs[5u * i + 1u] = vec4<f32>(wy, 0.0);
    outputs[5u * i + 2u] = spread_mean(sp, inputs[b + 9u]);
    outputs[5u * i + 3u] = m2.a;
    outputs[5u * i + 4u] = vec4<f32>(m2.b, 0.0, 0.0);
}

// In: a light's pos_or_dir, radiance, axis, cone (`FiberlodLight`), and
// the point p. Out: wi, the irradiance (`fiberlod::light::light_at`).
@compute @workgroup_size(64)
fn light_cases(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= u.n) {
        return;
    }
    let b = 5u * i;
    let l = fiberlod_light_at(inputs[b], inputs[b + 1u].rgb, inputs[b + 2u].xyz, inputs[b + 3u].xy, inputs[b + 4u].xyz);
    outputs[2u * i] = vec4<f32>(l[0], 0.0);
    outputs[2u * i + 1u] = vec4<f32>(l[1], 0.0);
}
