// #import filter
// #import mesh_common

// Meshes under directional and point lights: each fragment builds its
// (T, B, N) frame, moves wi and wo into it, takes its LoD from the UV
// derivatives (implicit textureSample), and evaluates the chosen filter.

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let to_local = to_local_frame(in);
    let wo = to_local * to_eye(in.world);
    let mean = textureSample(stats, samp, in.uv, 0);
    let m2a = textureSample(stats, samp, in.uv, 1);
    let m2b = textureSample(stats, samp, in.uv, 2).xy;
    var out = vec3<f32>(0.0);
    if (u.method <= 2u) {
        for (var i = 0u; i < u.n_lights; i++) {
            let l = light_at(i, in.world);
            let wi = to_local * l[0].xyz;
            var f = vec3<f32>(0.0);
            if (u.method == 0u) {
                f = naive_eval(u.params, mean, wi, wo);
            } else if (u.method == 1u) {
                f = toksvig_eval(u.params, mean, wi, wo);
            } else {
                f = moments_eval(u.params, mean, m2a, m2b, wi, wo);
            }
            out += f * l[1].rgb;
        }
    } else {
        for (var j = 0u; j < u.k; j++) {
            let cl = textureSample(stats, samp, in.uv, 3u + j);
            // vmf-paper bakes carry no second moments; those layers are unused then.
            let ca = textureSample(stats, samp, in.uv, min(3u + u.k + 2u * j, textureNumLayers(stats) - 1u));
            let cb = textureSample(stats, samp, in.uv, min(4u + u.k + 2u * j, textureNumLayers(stats) - 1u)).xy;
            for (var i = 0u; i < u.n_lights; i++) {
                let l = light_at(i, in.world);
                let wi = to_local * l[0].xyz;
                var f = vec3<f32>(0.0);
                if (u.method == 3u) {
                    f = vmf_paper_cluster(u.params, cl, wi, wo);
                } else {
                    f = vmf_cluster(u.params, cl, ca, cb, wi, wo);
                }
                out += f * l[1].rgb;
            }
        }
    }
    return vec4<f32>(out, 1.0);
}
