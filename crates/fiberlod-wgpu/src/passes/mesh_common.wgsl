// #import uniforms
// #import bcsdf
// #import footprint
// #import frame

// What every mesh pass shares: the scene uniforms and bindings, the vertex
// stage, lights, and the per-fragment shading frame.

// Footprint taps per pixel or per anisotropic piece, 1 or 4 (the 2×2
// quarters: `footprint_tap`, or `aniso_tap`'s sub-boxes); compiled in per
// pipeline, so one tap costs no loop.
override TAPS: u32 = 1u;
// Anisotropic filtering: at most this many pieces along the footprint's
// major axis (`aniso_tap`), each taking TAPS lookups, when above 1.
override ANISO: u32 = 1u;

@group(0) @binding(0) var<uniform> u: SceneUniforms;
@group(0) @binding(1) var stats: texture_2d_array<f32>;
@group(0) @binding(2) var samp: sampler;
// Level 0 of layer 0 at full precision, for the references.
@group(0) @binding(3) var level0: texture_2d<f32>;
// The compact layout's level 0 (MATH.md §4.5): `(t, c, id)` packed
// (`gpu_layout::pack_base`; `unpack_base` reads it).
@group(0) @binding(4) var base: texture_2d<u32>;

// The map's level-0 size in texels (`stats` starts at level DENSE_FROM in
// the compact layout; `level0` is level 0 in both).
fn map_size() -> vec2<u32> {
    return textureDimensions(level0);
}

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

// The interpolated frame, re-orthonormalised (B keeps its side), as the
// rows of the world-to-local matrix.
fn to_local_frame(in: VsOut) -> mat3x3<f32> {
    let n = normalize(in.n);
    let t = normalize(in.t - n * dot(in.t, n));
    let b = cross(n, t) * select(-1.0, 1.0, dot(cross(n, t), in.b) >= 0.0);
    return transpose(mat3x3<f32>(t, b, n));
}

// The frame's turn across the pixel (`fiberlod::frame`), from the screen
// derivatives of the rows of `to_local`: the rotation vectors per pixel
// along x and y, folded into the box's mean by the four-point rule. Takes
// derivatives: call it in uniform control flow.
fn frame_spread(to_local: mat3x3<f32>) -> FrameSpread {
    let f = transpose(to_local);
    let wx = frame_rotation(f[0], f[1], f[2], dpdx(f[0]), dpdx(f[1]), dpdx(f[2]));
    let wy = frame_rotation(f[0], f[1], f[2], dpdy(f[0]), dpdy(f[1]), dpdy(f[2]));
    return frame_spread_over_pixel(wx, wy);
}

// The direction towards the camera: eye.w = 1 is a perspective eye point,
// 0 the direction towards an orthographic camera (the same everywhere).
fn to_eye(p: vec3<f32>) -> vec3<f32> {
    if (u.eye.w != 0.0) {
        return normalize(u.eye.xyz - p);
    }
    return normalize(u.eye.xyz);
}

// Where a fragment's lookups read: its UV, its UV derivatives, the
// isotropic LoD of those derivatives, and with anisotropy their axes in
// texels (`footprint_axes`), once for all the fragment's lookups.
struct Footprint {
    uv: vec2<f32>,
    dx: vec2<f32>,
    dy: vec2<f32>,
    lod: f32,
    axes: vec4<f32>,
};

// Takes derivatives: call it in uniform control flow.
fn footprint(uv: vec2<f32>) -> Footprint {
    let dx = dpdx(uv);
    let dy = dpdy(uv);
    let size = map_size();
    let lod = lod_from_derivatives(dx * vec2<f32>(size), dy * vec2<f32>(size), size.x);
    var axes = vec4<f32>(0.0);
    if (ANISO > 1u) {
        let scale = f32(size.x);
        axes = footprint_axes(dx * scale, dy * scale);
    }
    return Footprint(uv, dx, dy, lod, axes);
}

// How many lookups the fragment's footprint takes: TAPS, or TAPS for each
// of as many pieces as its anisotropy asks for, up to ANISO.
fn tap_count(f: Footprint) -> u32 {
    if (ANISO > 1u) {
        return aniso_count(f.axes, ANISO) * TAPS;
    }
    return TAPS;
}

// The sub-boxes per side of each anisotropic piece.
fn piece_side() -> u32 {
    return select(1u, 2u, TAPS == 4u);
}

// Tap s of n (`tap_count`) over the fragment's footprint. Only uv and lod
// are read after this; the derivatives stay the pixel's.
fn tap(f: Footprint, s: u32, n: u32) -> Footprint {
    if (ANISO > 1u) {
        let m = piece_side();
        let t = aniso_lookup(f.uv, f.axes, map_size().x, s, n / (m * m), m);
        return Footprint(t.xy, f.dx, f.dy, t.z, f.axes);
    }
    let t = footprint_tap(f.uv, f.dx, f.dy, f.lod, s, n);
    return Footprint(t.xy, f.dx, f.dy, t.z, f.axes);
}
