// #import filter

// The plane-ortho scene on the GPU: a full-screen pass whose pixel (x, y)
// covers texels [x·s + ox, (x+1)·s + ox) of the tiled map, so the sampler's
// implicit LoD (from the UV derivatives) is log2(s). Every statistic comes
// from one texture array with full mips (see `bake_gpu.rs` for the layers).

struct OrthoUniforms {
    params: BcsdfParams,
    wi: vec4<f32>,
    wo: vec4<f32>,
    map_size: f32,
    pixel_size: f32,
    offset_x: f32,
    offset_y: f32,
    _pad: vec4<u32>,
};

// The method (`Method::index`) and the bake's K, compiled in per pipeline
// (see `scene.wgsl`).
override METHOD: u32 = 4u;
override K: u32 = 16u;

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
    let uv = (pos.xy * u.pixel_size + vec2<f32>(u.offset_x, u.offset_y)) / u.map_size;
    let wi = u.wi.xyz;
    let wo = u.wo.xyz;
    let mean = textureSample(stats, samp, uv, 0);
    let m2a = textureSample(stats, samp, uv, 1);
    let m2b = textureSample(stats, samp, uv, 2).xy;
    var out = vec3<f32>(0.0);
    if (METHOD == 0u) {
        out = naive_eval(u.params, mean, wi, wo);
    } else if (METHOD == 1u) {
        out = toksvig_eval(u.params, mean, wi, wo);
    } else if (METHOD == 2u) {
        out = moments_eval(u.params, mean, m2a, m2b, wi, wo);
    } else {
        for (var j = 0u; j < K; j++) {
            let cl = textureSample(stats, samp, uv, 3u + j);
            if (METHOD == 3u) {
                out += vmf_paper_cluster(u.params, cl, wi, wo);
            } else {
                let ca = textureSample(stats, samp, uv, 3u + K + j);
                let cb = pair_half(textureSample(stats, samp, uv, 3u + 2u * K + j / 2u), j);
                out += vmf_cluster(u.params, cl, ca, cb, wi, wo);
            }
        }
    }
    return vec4<f32>(out, 1.0);
}
