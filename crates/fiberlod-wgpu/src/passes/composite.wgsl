// #import uniforms
// #import display

// The viewer's composite pass (`composite.rs` beside this file is its CPU
// twin, `composite_pixel`): the frame a window shows, in 8-bit sRGB. Left of
// the divider: a method's radiance, or an overlay over it (ꟻLIP against
// the reference, the LoD or the clusters read, in false colour); right of
// it: a second method's radiance or the progressive reference's running
// mean. Inputs drawn at a lower resolution (while the camera moves) are
// read at the nearest texel. `blit` copies the result to the window.

@group(0) @binding(0) var<uniform> cu: CompositeUniforms;
@group(0) @binding(1) var left: texture_2d<f32>;
@group(0) @binding(2) var right: texture_2d<f32>;
@group(0) @binding(3) var<storage, read> reference: array<vec4<f32>>;
@group(0) @binding(4) var overlay: texture_2d<f32>;
@group(0) @binding(5) var<storage, read> lut: array<vec4<f32>>;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let p = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(p * 2.0 - 1.0, 0.0, 1.0);
}

// The texel of an input `size` texels large under view pixel `p`.
fn texel_of(p: vec2<u32>, size: vec2<u32>) -> vec2<i32> {
    let s = (vec2<f32>(p) + 0.5) * vec2<f32>(size) / vec2<f32>(cu.view);
    return vec2<i32>(min(vec2<u32>(s), size - 1u));
}

// Entry `i` of colour map `map` (LUT_MAGMA or LUT_TURBO) for `v` in [0, 1].
fn colour_map(map: u32, v: f32) -> vec3<f32> {
    var x = v;
    if (!(x == x)) {
        x = 1.0;
    }
    let i = u32(clamp(x, 0.0, 1.0) * f32(LUT_SIZE - 1u) + 0.5);
    return lut[map * LUT_SIZE + i].rgb;
}

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<u32>(pos.xy);
    let x = f32(p.x) + 0.5;
    if (abs(x - cu.split) < 1.0) {
        return vec4<f32>(1.0, 1.0, 1.0, 1.0);
    }
    if (x > cu.split) {
        var v = vec3<f32>(0.0);
        if (cu.right_kind == RIGHT_REFERENCE) {
            v = reference[p.y * cu.view.x + p.x].rgb;
        } else {
            v = textureLoad(right, texel_of(p, cu.right_size), 0).rgb;
        }
        return vec4<f32>(tonemap_rgb(v, cu.exposure), 1.0);
    }
    if (cu.overlay == OVERLAY_FLIP) {
        let e = textureLoad(overlay, texel_of(p, cu.overlay_size), 0).r;
        return vec4<f32>(colour_map(LUT_MAGMA, e), 1.0);
    }
    if (cu.overlay == OVERLAY_LOD || cu.overlay == OVERLAY_CLUSTERS) {
        let d = textureLoad(overlay, texel_of(p, cu.overlay_size), 0);
        if (d.y <= 0.0) {
            return vec4<f32>(0.0, 0.0, 0.0, 1.0);
        }
        let v = select(d.w, d.z, cu.overlay == OVERLAY_LOD) / d.y;
        return vec4<f32>(colour_map(LUT_TURBO, v / cu.overlay_max), 1.0);
    }
    let v = textureLoad(left, texel_of(p, cu.left_size), 0).rgb;
    return vec4<f32>(tonemap_rgb(v, cu.exposure), 1.0);
}

@fragment
fn blit(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(left, vec2<i32>(pos.xy), 0);
}
