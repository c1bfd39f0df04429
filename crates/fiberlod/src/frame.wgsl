// #import contract

// Frame-aware filtering (MATH.md §10): the GPU twin of `fiberlod::frame`,
// operation for operation.

// The mean over a pixel's box of the turned statistics: `first` maps
// E[c t], and the 6 × 6 map of E[c t tᵀ] stands in 3 × 3 blocks between its
// diagonal part (xx, yy, zz) and its off-diagonal part (xy, xz, yz):
// diag' = dd·diag + dof·off, off' = od·diag + oo·off.
struct FrameSpread {
    first: mat3x3<f32>,
    dd: mat3x3<f32>,
    dof: mat3x3<f32>,
    od: mat3x3<f32>,
    oo: mat3x3<f32>,
};

// A second moment as the textures store it: (xx, yy, zz, xy) and (xz, yz).
struct Sym3 {
    a: vec4<f32>,
    b: vec2<f32>,
};

// The rotation vector of the frame's turn along one screen axis, from the
// frame's rows (t, b, n) and their derivatives: `frame::frame_rotation`.
fn frame_rotation(t: vec3<f32>, b: vec3<f32>, n: vec3<f32>, dt: vec3<f32>, db: vec3<f32>, dn: vec3<f32>) -> vec3<f32> {
    return 0.5 * vec3<f32>(dot(n, db) - dot(b, dn), dot(t, dn) - dot(n, dt), dot(b, dt) - dot(t, db));
}

fn frame_sinc(x: f32) -> f32 {
    if (abs(x) < 1e-2) {
        return 1.0 - x * x / 6.0;
    }
    return sin(x) / x;
}

// Rodrigues' rotation in its stable form: `frame::rotation`.
fn frame_rotation_matrix(w: vec3<f32>) -> mat3x3<f32> {
    let theta = length(w);
    let s = frame_sinc(theta);
    let h = frame_sinc(0.5 * theta);
    let c = 0.5 * h * h;
    let k = mat3x3<f32>(vec3<f32>(0.0, w.z, -w.y), vec3<f32>(-w.z, 0.0, w.x), vec3<f32>(w.y, -w.x, 0.0));
    let id = mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0));
    return id + k * s + (k * k) * c;
}

fn frame_spread_none() -> FrameSpread {
    let id = mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0));
    let zero = mat3x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    return FrameSpread(id, id, zero, zero, id);
}

// Adds one rotation's share w to the maps (`FrameSpread::mean_of`). With
// R_ab = r[b][a]: the diagonal entry (a, a) of R M Rᵀ takes R_ac² from
// M_cc and 2 R_ac R_ad from M_cd; an off-diagonal entry (a, b) takes
// R_ac R_bc from M_cc and R_ac R_bd + R_ad R_bc from M_cd.
fn frame_accumulate(acc: ptr<function, FrameSpread>, r: mat3x3<f32>, w: f32) {
    (*acc).first += r * w;
    // Rows of R as vectors: row a is (R_a0, R_a1, R_a2).
    let rt = transpose(r);
    let r0 = rt[0];
    let r1 = rt[1];
    let r2 = rt[2];
    // Off-diagonal pairs (c, d): (0, 1), (0, 2), (1, 2).
    let d0 = r0 * r0;
    let d1 = r1 * r1;
    let d2 = r2 * r2;
    // Diagonal part from the diagonal: row a is (R_a0², R_a1², R_a2²).
    (*acc).dd += transpose(mat3x3<f32>(d0, d1, d2)) * w;
    let o0 = 2.0 * vec3<f32>(r0.x * r0.y, r0.x * r0.z, r0.y * r0.z);
    let o1 = 2.0 * vec3<f32>(r1.x * r1.y, r1.x * r1.z, r1.y * r1.z);
    let o2 = 2.0 * vec3<f32>(r2.x * r2.y, r2.x * r2.z, r2.y * r2.z);
    (*acc).dof += transpose(mat3x3<f32>(o0, o1, o2)) * w;
    // Off-diagonal entries (a, b) = (0, 1), (0, 2), (1, 2).
    let c01 = r0 * r1;
    let c02 = r0 * r2;
    let c12 = r1 * r2;
    (*acc).od += transpose(mat3x3<f32>(c01, c02, c12)) * w;
    let e01 = vec3<f32>(r0.x * r1.y + r0.y * r1.x, r0.x * r1.z + r0.z * r1.x, r0.y * r1.z + r0.z * r1.y);
    let e02 = vec3<f32>(r0.x * r2.y + r0.y * r2.x, r0.x * r2.z + r0.z * r2.x, r0.y * r2.z + r0.z * r2.y);
    let e12 = vec3<f32>(r1.x * r2.y + r1.y * r2.x, r1.x * r2.z + r1.z * r2.x, r1.y * r2.z + r1.z * r2.y);
    (*acc).oo += transpose(mat3x3<f32>(e01, e02, e12)) * w;
}

// The spread over a pixel whose frame turns by wx and wy per pixel:
// `FrameSpread::over_pixel`.
fn frame_spread_over_pixel(wx_in: vec3<f32>, wy_in: vec3<f32>) -> FrameSpread {
    let tr = (dot(wx_in, wx_in) + dot(wy_in, wy_in)) / 12.0;
    // tr == tr rejects NaN; the bound rejects infinity.
    if (!(tr > 0.0) || tr != tr || tr > 3.0e38) {
        return frame_spread_none();
    }
    var scale = 1.0;
    if (tr > FRAME_SPREAD_MAX) {
        scale = sqrt(FRAME_SPREAD_MAX / tr);
    }
    let wx = wx_in * (scale * FRAME_GL_NODE);
    let wy = wy_in * (scale * FRAME_GL_NODE);
    let zero = mat3x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    var acc = FrameSpread(zero, zero, zero, zero, zero);
    frame_accumulate(&acc, frame_rotation_matrix(-wx - wy), 0.25);
    frame_accumulate(&acc, frame_rotation_matrix(wx - wy), 0.25);
    frame_accumulate(&acc, frame_rotation_matrix(-wx + wy), 0.25);
    frame_accumulate(&acc, frame_rotation_matrix(wx + wy), 0.25);
    return acc;
}

// (E[c t], E[c]) turned: `FrameSpread::apply_mean`.
fn spread_mean(s: FrameSpread, m: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(s.first * m.xyz, m.w);
}

// E[c t tᵀ] turned: `FrameSpread::apply_m2`.
fn spread_m2(s: FrameSpread, m: Sym3) -> Sym3 {
    let diag = m.a.xyz;
    let off = vec3<f32>(m.a.w, m.b);
    let d = s.dd * diag + s.dof * off;
    let o = s.od * diag + s.oo * off;
    return Sym3(vec4<f32>(d, o.x), o.yz);
}
