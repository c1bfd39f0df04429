// #import filter

// Meshes under directional and point lights: each fragment builds its
// (T, B, N) frame, moves wi and wo into it, takes its LoD from the UV
// derivatives (implicit textureSample), and evaluates the chosen filter.

struct Light {
    // xyz: direction towards the light (w = 0) or its position (w = 1).
    pos_or_dir: vec4<f32>,
    // rgb: irradiance (directional) or intensity (point, falls off as 1/d²).
    radiance: vec4<f32>,
};

struct SceneUniforms {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    params: BcsdfParams,
    lights: array<Light, 4>,
    n_lights: u32,
    method: u32,
    k: u32,
    _pad: u32,
};

@group(0) @binding(0) var<uniform> u: SceneUniforms;
@group(0) @binding(1) var stats: texture_2d_array<f32>;
@group(0) @binding(2) var samp: sampler;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) t: vec3<f32>,
    @location(3) b: vec3<f32>,
    @location(4) n: vec3<f32>,
};

@vertex
fn vs_main(
    @location(0) pos: vec3<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) t: vec3<f32>,
    @location(3) b: vec3<f32>,
    @location(4) n: vec3<f32>,
) -> VsOut {
    return VsOut(u.view_proj * vec4<f32>(pos, 1.0), pos, uv, t, b, n);
}

// wi in world space and the irradiance it brings, for light i at point p.
fn light_at(i: u32, p: vec3<f32>) -> array<vec4<f32>, 2> {
    let l = u.lights[i];
    if (l.pos_or_dir.w == 0.0) {
        return array<vec4<f32>, 2>(vec4<f32>(normalize(l.pos_or_dir.xyz), 0.0), l.radiance);
    }
    let d = l.pos_or_dir.xyz - p;
    let d2 = max(dot(d, d), 1e-8);
    return array<vec4<f32>, 2>(vec4<f32>(d / sqrt(d2), 0.0), l.radiance / d2);
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    // Re-orthonormalise the interpolated frame; keep B's side.
    let n = normalize(in.n);
    let t = normalize(in.t - n * dot(in.t, n));
    let b = cross(n, t) * select(-1.0, 1.0, dot(cross(n, t), in.b) >= 0.0);
    let to_local = transpose(mat3x3<f32>(t, b, n));
    // eye.w = 1: a perspective eye point; 0: the direction towards an
    // orthographic camera, the same at every pixel.
    var to_eye = normalize(u.eye.xyz);
    if (u.eye.w != 0.0) {
        to_eye = normalize(u.eye.xyz - in.world);
    }
    let wo = to_local * to_eye;
    let mean = textureSample(stats, samp, in.uv, 0);
    let m2a = textureSample(stats, samp, in.uv, 1);
    let m2b = textureSample(stats, samp, in.uv, 2).xy;
    var out = vec3<f32>(0.0);
    if (u.method <= 2u) {
        for (var i = 0u; i < u.n_lights; i++) {
            let l = light_at(i, in.world);
            let wi = to_local * l[0].xyz;
            var f = vec3<f32>(0.0);
            if (u.method == 0u) {
                f = naive_eval(u.params, mean, wi, wo);
            } else if (u.method == 1u) {
                f = toksvig_eval(u.params, mean, wi, wo);
            } else {
                f = moments_eval(u.params, mean, m2a, m2b, wi, wo);
            }
            out += f * l[1].rgb;
        }
    } else {
        for (var j = 0u; j < u.k; j++) {
            let cl = textureSample(stats, samp, in.uv, 3u + j);
            // vmf-paper bakes carry no second moments; those layers are unused then.
            let ca = textureSample(stats, samp, in.uv, min(3u + u.k + 2u * j, textureNumLayers(stats) - 1u));
            let cb = textureSample(stats, samp, in.uv, min(4u + u.k + 2u * j, textureNumLayers(stats) - 1u)).xy;
            for (var i = 0u; i < u.n_lights; i++) {
                let l = light_at(i, in.world);
                let wi = to_local * l[0].xyz;
                var f = vec3<f32>(0.0);
                if (u.method == 3u) {
                    f = vmf_paper_cluster(u.params, cl, wi, wo);
                } else {
                    f = vmf_cluster(u.params, cl, ca, cb, wi, wo);
                }
                out += f * l[1].rgb;
            }
        }
    }
    return vec4<f32>(out, 1.0);
}
