// #import mesh_common

// The supersampled references (MATH.md §7): one pass of the mesh, each
// fragment one sample, which takes one level-0 texel and evaluates the
// full per-texel response.
// - 0, the pixel kernel: the pass is jittered within the pixel, each
//   sample has its own surface point, wi and wo, and takes the nearest
//   texel;
// - 1, the MIP kernel: the pass is not jittered; the texel is drawn
//   from the trilinear lookup's kernel at the fragment's footprint (at its
//   tap `u.xi.w · n` when the filters take n) by this pass's
//   `u.xi` (see `fiberlod::footprint`).
// KERNEL selects which.

// 0: the pixel kernel, 1: the MIP kernel; compiled in per pipeline.
override KERNEL: u32 = 0u;

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let whole = footprint(in.uv);
    let n = tap_count(whole);
    let fp = tap(whole, min(u32(u.xi.w * f32(n)), n - 1u), n);
    let to_local = to_local_frame(in);
    let wo = to_local * to_eye(in.world);
    let size = map_size();
    var texel = vec2<i32>(floor(fract(in.uv) * vec2<f32>(size)));
    if (KERNEL == 1u) {
        texel = vec2<i32>(mip_kernel_texel(fp.uv, fp.lod, size.x, u.xi.xyz));
    }
    let at = min(texel, vec2<i32>(size) - 1);
    let m = textureLoad(level0, at, 0, 0);
    var out = vec3<f32>(0.0);
    if (m.w > 0.0) {
        let t = normalize(m.xyz / m.w);
        // The yarn's colour (COLOUR, `bsdf::response_coloured`), or white.
        var rgb = vec3<f32>(1.0);
        if (COLOUR != 0u) {
            rgb = textureLoad(level0, at, 1, 0).rgb;
        }
        for (var i = 0u; i < u.n_lights; i++) {
            let l = light_at(i, in.world);
            var r = vec3<f32>(0.0);
            if (COLOUR != 0u) {
                r = bcsdf_response_coloured(u.params, t, m.w, rgb, to_local * l[0], wo);
            } else {
                r = bcsdf_response(u.params, t, m.w, to_local * l[0], wo);
            }
            out += r * l[1];
        }
    }
    return vec4<f32>(out, 1.0);
}
