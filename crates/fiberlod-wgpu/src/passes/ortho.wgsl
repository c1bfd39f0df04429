// #import uniforms
// #import filter

// The plane-ortho scene on the GPU: a full-screen pass whose pixel (x, y)
// covers texels [x·s + ox, (x+1)·s + ox) of the tiled map, so the sampler's
// implicit LoD (from the UV derivatives) is log2(s). Every statistic comes
// from one texture array with full mips (`fiberlod::bake::gpu_layout`).

// The method (`Method::index`) and the bake's K, compiled in per pipeline
// (see `mesh.wgsl`).
override METHOD: u32 = 4u;
override K: u32 = 16u;
// Yarn colour and the `separate` baseline, as `shade.wgsl`'s COLOUR and
// SEPARATE.
override COLOUR: u32 = 0u;
override SEPARATE: u32 = 0u;

@group(0) @binding(0) var<uniform> u: OrthoUniforms;
@group(0) @binding(1) var stats: texture_2d_array<f32>;
@group(0) @binding(2) var samp: sampler;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    // One triangle covering the viewport.
    let p = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(p * 2.0 - 1.0, 0.0, 1.0);
}

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    // pos.xy is the pixel centre (x + ½, y + ½); no wrap here, the sampler
    // repeats, and a wrapped UV would break the derivatives at the seam.
    let uv = (pos.xy * u.pixel_size + u.offset) / u.map_size;
    let wi = u.wi.xyz;
    let wo = u.wo.xyz;
    let mean = textureSample(stats, samp, uv, LAYER_MEAN);
    let m2a = textureSample(stats, samp, uv, LAYER_M2A);
    let m2b = textureSample(stats, samp, uv, LAYER_M2B).xy;
    let layers = textureNumLayers(stats);
    var tint = white();
    if (COLOUR != 0u) {
        tint = vec4<f32>(textureSample(stats, samp, uv, layer_colour_mean(layers, K)).rgb, 1.0);
    }
    var out = vec3<f32>(0.0);
    if (METHOD == METHOD_NAIVE) {
        out = naive_eval(u.params, mean, tint, wi, wo);
    } else if (METHOD == METHOD_TOKSVIG) {
        out = toksvig_eval(u.params, mean, tint, wi, wo);
    } else if (METHOD == METHOD_MOMENTS) {
        out = moments_eval(u.params, mean, m2a, m2b, tint, wi, wo);
    } else {
        for (var j = 0u; j < K; j++) {
            let cl = textureSample(stats, samp, uv, layer_cluster(K, j));
            var ct = white();
            if (COLOUR != 0u && SEPARATE != 0u) {
                ct = separate_tint(tint.rgb, mean.w, cl.w);
            } else if (COLOUR != 0u) {
                ct = vec4<f32>(textureSample(stats, samp, uv, layer_colour_cluster(layers, K, j)).rgb, 1.0);
            }
            if (METHOD == METHOD_VMF_PAPER) {
                out += vmf_paper_cluster(u.params, cl, ct, wi, wo);
            } else {
                let ca = textureSample(stats, samp, uv, layer_cluster_m2a(K, j));
                let cb = pair_half(textureSample(stats, samp, uv, layer_cluster_m2b(K, j)), j);
                out += vmf_cluster(u.params, cl, ca, cb, ct, wi, wo, u.node_floor, 0.0);
            }
        }
    }
    return vec4<f32>(out, 1.0);
}
