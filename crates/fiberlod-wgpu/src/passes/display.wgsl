// Display encoding shared by the tonemapping and composite passes: the GPU
// twin of `fiberlod::image::tonemap` and `linear_to_srgb` (exposure, clamp
// to [0, 1], the sRGB OETF; NaN becomes 0).

fn linear_to_srgb(x: f32) -> f32 {
    if (x <= 0.0031308) {
        return 12.92 * x;
    }
    if (x == 1.0) {
        return 1.0;
    }
    return 1.055 * pow(x, 1.0 / 2.4) - 0.055;
}

fn tonemap_channel(x: f32, exposure: f32) -> f32 {
    let y = x * exposure;
    // NaN compares unequal to itself; the CPU twin maps it to 0.
    if (!(y == y)) {
        return 0.0;
    }
    return linear_to_srgb(clamp(y, 0.0, 1.0));
}

fn tonemap_rgb(v: vec3<f32>, exposure: f32) -> vec3<f32> {
    return vec3<f32>(tonemap_channel(v.r, exposure), tonemap_channel(v.g, exposure), tonemap_channel(v.b, exposure));
}
