// The page's own stages around the exported library (`export/shaders/
// fiberlod.wgsl`, prepended by fiberlod.js): what an engine writes. Group 0
// is the library's (uniforms, bake, sampler, base); group 1 the page's
// camera and lights.

struct PageLight {
    // xyz: the direction towards the light (w = 0) or its position (w = 1).
    pos_or_dir: vec4<f32>,
    // rgb: irradiance (directional) or intensity (point, falls off as 1/d²).
    radiance: vec4<f32>,
};

struct PageUniforms {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    lights: array<PageLight, 4>,
    n_lights: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
};

@group(1) @binding(0) var<uniform> page: PageUniforms;

struct Varyings {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) t: vec3<f32>,
    @location(3) b: vec3<f32>,
    @location(4) n: vec3<f32>,
};

@vertex
fn page_vs(@location(0) pos: vec3<f32>, @location(1) uv: vec2<f32>, @location(2) t: vec3<f32>,
           @location(3) b: vec3<f32>, @location(4) n: vec3<f32>) -> Varyings {
    return Varyings(page.view_proj * vec4<f32>(pos, 1.0), pos, uv, t, b, n);
}

// Linear radiance: the sum of fiberlod_shade over the lights. The loop's
// bound is a uniform, so the library's derivatives stay in uniform control
// flow.
@fragment
fn page_fs(v: Varyings) -> @location(0) vec4<f32> {
    let wo = normalize(page.eye.xyz - v.world);
    let duv_dx = dpdxFine(v.uv);
    let duv_dy = dpdyFine(v.uv);
    var rgb = vec3<f32>(0.0);
    for (var i = 0u; i < page.n_lights; i++) {
        let l = page.lights[i];
        var wi = normalize(l.pos_or_dir.xyz);
        var radiance = l.radiance.rgb;
        if (l.pos_or_dir.w != 0.0) {
            let d = l.pos_or_dir.xyz - v.world;
            let d2 = max(dot(d, d), 1e-8);
            wi = d / sqrt(d2);
            radiance = radiance / d2;
        }
        rgb += fiberlod_shade(v.uv, duv_dx, duv_dy, v.t, v.b, v.n, wi, wo, radiance);
    }
    return vec4<f32>(rgb, 1.0);
}
