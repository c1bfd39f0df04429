// #import api

// Whole fragment stages around `fiberlod_shade` and `fiberlod_shade_lights`,
// for the languages whose files cannot be included (`fiberlod export`'s
// `fiberlod.spv`): every input a varying, the frame and directions in
// world space; the many-light stage's lights in a uniform at binding 4.
struct FiberlodVaryings {
    @location(0) uv: vec2<f32>,
    @location(1) t: vec3<f32>,
    @location(2) b: vec3<f32>,
    @location(3) n: vec3<f32>,
    @location(4) wi: vec3<f32>,
    @location(5) wo: vec3<f32>,
    @location(6) light_radiance: vec3<f32>,
};

@fragment
fn fiberlod_fragment(v: FiberlodVaryings) -> @location(0) vec4<f32> {
    let rgb = fiberlod_shade(v.uv, dpdxFine(v.uv), dpdyFine(v.uv), v.t, v.b, v.n, normalize(v.wi), normalize(v.wo), v.light_radiance);
    return vec4<f32>(rgb, 1.0);
}

@group(0) @binding(4) var<uniform> fiberlod_lights: FiberlodLights;

struct FiberlodLightsVaryings {
    @location(0) uv: vec2<f32>,
    @location(1) t: vec3<f32>,
    @location(2) b: vec3<f32>,
    @location(3) n: vec3<f32>,
    @location(4) p: vec3<f32>,
    @location(5) wo: vec3<f32>,
};

@fragment
fn fiberlod_fragment_lights(v: FiberlodLightsVaryings) -> @location(0) vec4<f32> {
    let rgb = fiberlod_shade_lights(v.uv, dpdxFine(v.uv), dpdyFine(v.uv), v.t, v.b, v.n, normalize(v.wo), v.p, fiberlod_lights.lights, fiberlod_lights.count);
    return vec4<f32>(rgb, 1.0);
}
