// #import contract

// The footprint a MIP-mapped lookup integrates over: the GPU twin of
// `fiberlod::footprint`, operation for operation.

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

// The footprint's principal axes: (λ₁, λ₂, axis of λ₁) of dx dxᵀ + dy dyᵀ,
// λ₂ as the Gram determinant over λ₁. `footprint::footprint_axes` is the twin.
fn footprint_axes(dx: vec2<f32>, dy: vec2<f32>) -> vec4<f32> {
    let a = dx.x * dx.x + dy.x * dy.x;
    let b = dx.x * dx.y + dy.x * dy.y;
    let c = dx.y * dx.y + dy.y * dy.y;
    let half = 0.5 * (a - c);
    let l1 = 0.5 * (a + c) + sqrt(half * half + b * b);
    let cr = dx.x * dy.y - dx.y * dy.x;
    var l2 = 0.0;
    if (l1 > 0.0) {
        l2 = min(cr * cr / l1, l1);
    }
    var v = vec2<f32>(b, l1 - a);
    if (a >= c) {
        v = vec2<f32>(l1 - c, b);
    }
    let len = length(v);
    var axis = vec2<f32>(1.0, 0.0);
    // len == len rejects NaN; the bound rejects infinity.
    if (len > 0.0 && len == len && len < 3.0e38) {
        axis = v / len;
    }
    return vec4<f32>(l1, l2, axis);
}

// Lookups along the major axis, at most max: √(λ₁/λ₂) rounded to the
// nearest integer, clamped to 1..=max. `footprint::aniso_taps` is the twin.
fn aniso_taps(dx: vec2<f32>, dy: vec2<f32>, max_taps: u32) -> u32 {
    return aniso_count(footprint_axes(dx, dy), max_taps);
}

// `aniso_taps` of a footprint whose axes (`footprint_axes`) are known.
// `footprint::aniso_count` is the twin.
fn aniso_count(ax: vec4<f32>, max_taps: u32) -> u32 {
    let m = max(max_taps, 1u);
    if (!(ax.x > 0.0)) {
        return 1u;
    }
    let ratio = floor(sqrt(ax.x / ax.y) + 0.5);
    if (ratio != ratio || ratio >= f32(m)) {
        return m;
    }
    return max(u32(ratio), 1u);
}

// Lookup s of n·m² over a size² map's footprint (UV derivatives dx, dy):
// the major axis cut into n pieces, each into m × m sub-boxes (piece
// s / m², sub-box s mod m² at (j mod m, j / m) along and across the axis),
// each at the isotropic LoD of its box plus the bias for m. Returns
// (uv, lod). `footprint::aniso_tap` is the twin.
fn aniso_tap(uv: vec2<f32>, dx: vec2<f32>, dy: vec2<f32>, size: u32, s: u32, n: u32, m: u32) -> vec3<f32> {
    let scale = f32(size);
    return aniso_lookup(uv, footprint_axes(dx * scale, dy * scale), size, s, n, m);
}

// `aniso_tap` of a footprint whose axes in texels (`footprint_axes` of the
// derivatives times size) are known, so a pixel computes them once for all
// its lookups. `footprint::aniso_lookup` is the twin.
fn aniso_lookup(uv: vec2<f32>, ax: vec4<f32>, size: u32, s: u32, n: u32, m_in: u32) -> vec3<f32> {
    let scale = f32(size);
    let m = max(m_in, 1u);
    let piece = s / (m * m);
    let j = s % (m * m);
    let along = f32(max(n, 1u) * m);
    let offset = ((f32(piece * m + j % m) + 0.5) / along - 0.5) * sqrt(ax.x) / scale;
    var at = uv + ax.zw * offset;
    var bias = ANISO_LOD_BIAS;
    if (m > 1u) {
        let across = ((f32(j / m) + 0.5) / f32(m) - 0.5) * sqrt(ax.y) / scale;
        at += vec2<f32>(-ax.w, ax.z) * across;
        bias = GRID_LOD_BIAS;
    }
    let lod = 0.5 * log2((ax.x / (along * along) + ax.y / f32(m * m)) / 6.0) + bias;
    return vec3<f32>(at, clamp_lod(lod, size));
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
