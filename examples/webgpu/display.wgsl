// The page's display pass: the linear frame times the exposure, clipped,
// sRGB encoded, with the split view's divider drawn in white.
struct DisplayUniforms {
    exposure: f32,
    // The split view's divider in pixels from the left (negative: no split).
    divider: f32,
    _pad: vec2<f32>,
};

@group(0) @binding(0) var<uniform> display: DisplayUniforms;
@group(0) @binding(1) var hdr: texture_2d<f32>;

@vertex
fn display_vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let p = array<vec2<f32>, 3>(vec2<f32>(-1.0, -1.0), vec2<f32>(3.0, -1.0), vec2<f32>(-1.0, 3.0));
    return vec4<f32>(p[i], 0.0, 1.0);
}

fn srgb_encode(x: f32) -> f32 {
    let c = clamp(x, 0.0, 1.0);
    return select(1.055 * pow(c, 1.0 / 2.4) - 0.055, 12.92 * c, c <= 0.0031308);
}

@fragment
fn display_fs(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    if (display.divider >= 0.0 && abs(p.x - display.divider) < 1.0) {
        return vec4<f32>(1.0);
    }
    let c = textureLoad(hdr, vec2<i32>(p.xy), 0).rgb * display.exposure;
    return vec4<f32>(srgb_encode(c.r), srgb_encode(c.g), srgb_encode(c.b), 1.0);
}
