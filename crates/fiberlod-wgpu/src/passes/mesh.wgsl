// #import filter
// #import mesh_common

// Meshes under directional and point lights: each fragment builds its
// (T, B, N) frame, moves wi and wo into it, takes its LoD from the UV
// derivatives (`footprint`, the rule the MIP-kernel reference shares), and
// evaluates the chosen filter.

// The method (`Method::index`) and the bake's K, compiled in per pipeline.
override METHOD: u32 = 4u;
override K: u32 = 16u;
// Frame-aware filtering (`render.frame_aware`): 1 folds the frame's turn
// across the pixel into every statistic read (`frame_spread`), 0 does not.
override FRAME: u32 = 1u;
// vmf's swing nodes: `filter::SWING_SIGMAS` when `render.swing_nodes`, 0 (compiled out) otherwise.
override SWING: f32 = 0.0;
// `fiberlod bench`'s fetch count: 1 makes the fragment write, instead of
// radiance, `(layers fetched, 1, 0)`: every `stat` call this fragment made,
// over all its taps and clusters (0, the default, compiles the count out).
override COUNT: u32 = 0u;

var<private> fetched: u32 = 0u;

// One layer of the statistics over the footprint (tap): one trilinear
// fetch, the only texture read of this shader.
fn stat(f: Footprint, layer: u32) -> vec4<f32> {
    fetched += 1u;
    return textureSampleLevel(stats, samp, f.uv, layer, f.lod);
}

// A first moment (E[c t], E[c]) as the pixel's frames see it.
fn turned_mean(sp: FrameSpread, m: vec4<f32>) -> vec4<f32> {
    if (FRAME == 0u) {
        return m;
    }
    return spread_mean(sp, m);
}

// A second moment as the pixel's frames see it.
fn turned_m2(sp: FrameSpread, a: vec4<f32>, b: vec2<f32>) -> Sym3 {
    if (FRAME == 0u) {
        return Sym3(a, b);
    }
    return spread_m2(sp, Sym3(a, b));
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let to_local = to_local_frame(in);
    let wo = to_local * to_eye(in.world);
    let fp = footprint(in.uv);
    var sp = frame_spread_none();
    if (FRAME != 0u) {
        sp = frame_spread(to_local);
    }
    let n = tap_count(fp);
    var out = vec3<f32>(0.0);
    for (var s = 0u; s < n; s++) {
        out += shade(tap(fp, s, n), sp, in, to_local, wo);
    }
    if (COUNT != 0u) {
        return vec4<f32>(f32(fetched), 1.0, 0.0, 1.0);
    }
    return vec4<f32>(out / f32(n), 1.0);
}

// The filter over one footprint (tap), its statistics turned by the
// pixel's frame spread `sp`, under every light.
fn shade(fp: Footprint, sp: FrameSpread, in: VsOut, to_local: mat3x3<f32>, wo: vec3<f32>) -> vec3<f32> {
    var out = vec3<f32>(0.0);
    if (METHOD <= METHOD_MOMENTS) {
        let mean = turned_mean(sp, stat(fp, LAYER_MEAN));
        // Only moments reads the second moments.
        var m2a = vec4<f32>(0.0);
        var m2b = vec2<f32>(0.0);
        if (METHOD == METHOD_MOMENTS) {
            let m2 = turned_m2(sp, stat(fp, LAYER_M2A), stat(fp, LAYER_M2B).xy);
            m2a = m2.a;
            m2b = m2.b;
        }
        for (var i = 0u; i < u.n_lights; i++) {
            let l = light_at(i, in.world);
            let wi = to_local * l[0].xyz;
            var f = vec3<f32>(0.0);
            if (METHOD == METHOD_NAIVE) {
                f = naive_eval(u.params, mean, wi, wo);
            } else if (METHOD == METHOD_TOKSVIG) {
                f = toksvig_eval(u.params, mean, wi, wo);
            } else {
                f = moments_eval(u.params, mean, m2a, m2b, wi, wo);
            }
            out += f * l[1].rgb;
        }
    } else {
        // Each light's wi and irradiance, once for all clusters.
        var wis: array<vec3<f32>, 4>;
        var irr: array<vec3<f32>, 4>;
        for (var i = 0u; i < u.n_lights; i++) {
            let l = light_at(i, in.world);
            wis[i] = to_local * l[0].xyz;
            irr[i] = l[1].rgb;
        }
        for (var j = 0u; j < K; j++) {
            let raw = stat(fp, layer_cluster(K, j));
            // A cluster absent from every tap contributes nothing (both
            // cluster functions return 0 for it): skip its reads too.
            if (raw.w <= 0.0) {
                continue;
            }
            let cl = turned_mean(sp, raw);
            var ca = vec4<f32>(0.0);
            var cb = vec2<f32>(0.0);
            // vmf-paper bakes carry no second moments.
            if (METHOD == METHOD_VMF) {
                let m2 = turned_m2(sp, stat(fp, layer_cluster_m2a(K, j)), pair_half(stat(fp, layer_cluster_m2b(K, j)), j));
                ca = m2.a;
                cb = m2.b;
            }
            for (var i = 0u; i < u.n_lights; i++) {
                var f = vec3<f32>(0.0);
                if (METHOD == METHOD_VMF_PAPER) {
                    f = vmf_paper_cluster(u.params, cl, wis[i], wo);
                } else {
                    f = vmf_cluster(u.params, cl, ca, cb, wis[i], wo, u.node_floor, SWING);
                }
                out += f * irr[i];
            }
        }
    }
    return out;
}
