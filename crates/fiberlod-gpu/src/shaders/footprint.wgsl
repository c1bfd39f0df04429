// The footprint a MIP-mapped lookup integrates over: the GPU twin of
// `fiberlod_core::footprint`, operation for operation.

fn clamp_lod(lod: f32, size: u32) -> f32 {
    let top = log2(f32(max(size, 1u)));
    if (lod != lod) {
        return 0.0;
    }
    return clamp(lod, 0.0, top);
}

// The LoD whose trilinear kernel has the pixel box's variance,
// h² = (|dx|² + |dy|²)/6 in texels, clamped to 0 ..= log2(size).
fn lod_from_derivatives(dx: vec2<f32>, dy: vec2<f32>, size: u32) -> f32 {
    return clamp_lod(0.5 * log2((dot(dx, dx) + dot(dy, dy)) / 6.0), size);
}

// Tap s of n (1 or 4) over a pixel whose UV derivatives are dx, dy: n = 1
// is the pixel itself; n = 4 its 2×2 quarters, each looked up at its centre
// one LoD finer. Returns (uv, lod). `footprint::tap` is the twin.
fn footprint_tap(uv: vec2<f32>, dx: vec2<f32>, dy: vec2<f32>, lod: f32, s: u32, n: u32) -> vec3<f32> {
    if (n <= 1u) {
        return vec3<f32>(uv, lod);
    }
    let ox = select(-0.25, 0.25, (s & 1u) == 1u);
    let oy = select(-0.25, 0.25, (s & 2u) == 2u);
    return vec3<f32>(uv + ox * dx + oy * dy, max(lod - 1.0, 0.0));
}

// One axis: invert the bilinear tent's CDF, then pick the texel within the
// chosen tap's block of `block` level-0 texels.
fn kernel_axis(coord: f32, size_l: u32, block: u32, xi: f32) -> u32 {
    let x = coord * f32(size_l) - 0.5;
    let x0 = floor(x);
    let f = x - x0;
    var tap = x0;
    var v = xi / (1.0 - f);
    if (xi >= 1.0 - f) {
        tap = x0 + 1.0;
        v = (xi - (1.0 - f)) / f;
    }
    // Repeat addressing; size_l is a power of two, so a mask wraps.
    let t = u32(i32(tap) & i32(size_l - 1u));
    let sub = min(u32(v * f32(block)), block - 1u);
    return t * block + sub;
}

// The level-0 texel of a size² map that xi ∈ [0, 1)³ draws from the
// trilinear kernel at (uv, lod): xi.z picks the level, xi.xy the texel.
fn mip_kernel_texel(uv: vec2<f32>, lod_in: f32, size: u32, xi: vec3<f32>) -> vec2<u32> {
    let lod = clamp_lod(lod_in, size);
    var level = floor(lod);
    if (xi.z < lod - level) {
        level += 1.0;
    }
    let size_l = max(size >> u32(level), 1u);
    let block = size / size_l;
    return vec2<u32>(kernel_axis(uv.x, size_l, block, xi.x), kernel_axis(uv.y, size_l, block, xi.y));
}
