// #import mesh_common

// The supersampled reference (MATH.md §7): one jittered pass of the mesh;
// each fragment is one sample, which takes the nearest level-0 texel and
// evaluates the full per-texel response with its own wi and wo.

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let to_local = to_local_frame(in);
    let wo = to_local * to_eye(in.world);
    let size = textureDimensions(stats, 0);
    let texel = vec2<i32>(floor(fract(in.uv) * vec2<f32>(size)));
    let m = textureLoad(stats, min(texel, vec2<i32>(size) - 1), 0, 0);
    var out = vec3<f32>(0.0);
    if (m.w > 0.0) {
        let t = normalize(m.xyz / m.w);
        for (var i = 0u; i < u.n_lights; i++) {
            let l = light_at(i, in.world);
            out += bcsdf_response(u.params, t, m.w, to_local * l[0].xyz, wo) * l[1].rgb;
        }
    }
    return vec4<f32>(out, 1.0);
}
