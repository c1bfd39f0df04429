// #import uniforms
// #import shade
// #import light

// What every mesh pass shares: the scene uniforms, the vertex stage,
// lights, and the per-fragment shading frame and footprint. The bake's
// bindings (1–3) and the shading are `shade.wgsl`'s.

@group(0) @binding(0) var<uniform> u: SceneUniforms;
// Level 0 of layer 0 at full precision, for the references: layer 0
// (c·t, c), and with COLOUR layer 1 the yarn's linear (rgb, 0).
@group(0) @binding(4) var level0: texture_2d_array<f32>;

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
    var clip = u.view_proj * vec4<f32>(pos, 1.0);
    clip = vec4<f32>(clip.xy + u.jitter * clip.w, clip.zw);
    return VsOut(clip, pos, uv, t, b, n);
}

// wi in world space and the irradiance it brings, for light i at point p
// (MATH.md §2.7, `fiberlod_light_at`).
fn light_at(i: u32, p: vec3<f32>) -> array<vec3<f32>, 2> {
    let l = u.lights[i];
    return fiberlod_light_at(l.pos_or_dir, l.radiance.rgb, l.axis.xyz, l.cone.xy, p);
}

// The interpolated frame, re-orthonormalised (B keeps its side), as the
// rows of the world-to-local matrix.
fn to_local_frame(in: VsOut) -> mat3x3<f32> {
    return local_frame(in.t, in.b, in.n);
}

// The direction towards the camera: eye.w = 1 is a perspective eye point,
// 0 the direction towards an orthographic camera (the same everywhere).
fn to_eye(p: vec3<f32>) -> vec3<f32> {
    if (u.eye.w != 0.0) {
        return normalize(u.eye.xyz - p);
    }
    return normalize(u.eye.xyz);
}

// The fragment's footprint from its UV's screen derivatives. Takes
// derivatives: call it in uniform control flow.
fn footprint(uv: vec2<f32>) -> Footprint {
    return footprint_of(uv, dpdxFine(uv), dpdyFine(uv));
}
