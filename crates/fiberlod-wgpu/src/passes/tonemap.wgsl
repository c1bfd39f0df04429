// #import uniforms
// #import display

// The tonemapping pass: linear HDR to 8-bit sRGB display values, the GPU
// twin of `fiberlod::image::tonemap` (`display`'s encoding). It writes a
// unorm target, whose conversion rounds to nearest as `quantise8` does.

@group(0) @binding(0) var<uniform> tu: ToneUniforms;
@group(0) @binding(1) var hdr: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let p = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(p * 2.0 - 1.0, 0.0, 1.0);
}

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let v = textureLoad(hdr, vec2<i32>(pos.xy), 0).rgb;
    return vec4<f32>(tonemap_rgb(v, tu.exposure), 1.0);
}
