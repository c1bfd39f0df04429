// The page's own stages around the exported library (`export/shaders/
// fiberlod.wgsl`, prepended by fiberlod.js): what an engine writes. Group 0
// is the library's (uniforms, bake, sampler, base); group 1 the page's
// camera and lights.

// The lights are the library's `FiberlodLight`s (pos_or_dir: xyz a
// direction towards the light, w = 0, or a position, w = 1 point, 2 spot;
// radiance rgb; a spot's axis and cone), up to MAX_LIGHTS of them.
struct PageUniforms {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    lights: array<FiberlodLight, MAX_LIGHTS>,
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

// Linear radiance under all the lights, from one call: the library reads
// the footprint's statistics once and evaluates every light
// (`fiberlod_shade_lights`). Its derivatives are taken in uniform control
// flow.
@fragment
fn page_fs(v: Varyings) -> @location(0) vec4<f32> {
    let wo = normalize(page.eye.xyz - v.world);
    let rgb = fiberlod_shade_lights(v.uv, dpdxFine(v.uv), dpdyFine(v.uv), v.t, v.b, v.n, wo, v.world, page.lights, page.n_lights);
    return vec4<f32>(rgb, 1.0);
}
