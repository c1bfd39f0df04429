// #import contract

// Lights (MATH.md §2.7), the WGSL twin of `light.rs` beside this file:
// the direction towards a light and the irradiance it brings to a point.

// The kinds (FIBERLOD_LIGHT_*) and LIGHT_D2_FLOOR are the contract's.

// A spot's smooth cone: the cubic Hermite step of cos θ from cos θ_outer
// (0) to cos θ_inner (1).
fn fiberlod_spot_falloff(cos_theta: f32, cos_inner: f32, cos_outer: f32) -> f32 {
    let s = clamp((cos_theta - cos_outer) / (cos_inner - cos_outer), 0.0, 1.0);
    return s * s * (3.0 - 2.0 * s);
}

// wi towards the light (xyz of [0]) and the irradiance it brings (rgb of
// [1]) at point p, for a light of kind pos_or_dir.w (0 directional, 1
// point, 2 spot) with rgb radiance, a spot's unit axis and (cos θ_inner,
// cos θ_outer).
fn fiberlod_light_at(pos_or_dir: vec4<f32>, radiance: vec3<f32>, axis: vec3<f32>, cone: vec2<f32>, p: vec3<f32>) -> array<vec3<f32>, 2> {
    if (pos_or_dir.w == FIBERLOD_LIGHT_DIRECTIONAL) {
        return array<vec3<f32>, 2>(normalize(pos_or_dir.xyz), radiance);
    }
    let d = pos_or_dir.xyz - p;
    let d2 = max(dot(d, d), LIGHT_D2_FLOOR);
    let wi = d / sqrt(d2);
    var e = radiance / d2;
    if (pos_or_dir.w == FIBERLOD_LIGHT_SPOT) {
        e *= fiberlod_spot_falloff(-dot(wi, axis), cone.x, cone.y);
    }
    return array<vec3<f32>, 2>(wi, e);
}
