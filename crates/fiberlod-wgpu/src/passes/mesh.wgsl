// #import mesh_common

// Meshes under directional, point and spot lights: each fragment builds its
// (T, B, N) frame, moves wi and wo into it, takes its LoD from the UV
// derivatives (`footprint`, the rule the MIP-kernel reference shares), and
// evaluates the chosen filter (`shade.wgsl`'s `shade_pixel`).

// The scene's light count (1 to MAX_LIGHTS), compiled in: the loops over
// lights get a fixed length (`mesh::scene_overrides`).
override LIGHTS: u32 = 4u;

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let to_local = to_local_frame(in);
    let wo = to_local * to_eye(in.world);
    let fp = footprint(in.uv);
    var sp = frame_spread_none();
    if (FRAME != 0u) {
        sp = frame_spread(to_local);
    }
    // Each light's wi and irradiance, once for all taps and clusters.
    var wis: array<vec3<f32>, MAX_LIGHTS>;
    var irr: array<vec3<f32>, MAX_LIGHTS>;
    for (var i = 0u; i < LIGHTS; i++) {
        let l = light_at(i, in.world);
        wis[i] = to_local * l[0];
        irr[i] = l[1];
    }
    let r = shade_pixel(fp, sp, u.params, u.node_floor, wis, irr, LIGHTS, wo);
    if (COUNT != 0u) {
        let n = f32(tap_count(fp));
        return vec4<f32>(f32(fetched), 1.0, r.w, f32(clusters_read) / n);
    }
    return vec4<f32>(r.rgb, 1.0);
}
