// #import shade
// #import light

// fiberlod's shading library, as `fiberlod export` writes it for engines
// (`shaders/fiberlod.wgsl`, and through naga GLSL, HLSL, MSL and SPIR-V):
// the filtered far-field BCSDF of a baked tangent map (MATH.md §4, §5, §6,
// §10), the same `shade_pixel` the renderer's mesh pass runs: for one light
// (`fiberlod_shade`) or for up to MAX_LIGHTS lights from one read of the
// footprint's statistics (`fiberlod_shade_lights`, MATH.md §2.7).
//
// Bind (group 0): 0 `fiberlod`, the uniforms below; 1 `stats`, the bake's
// `texture_2d_array<f32>` (`fiberlod.ktx2`, every mip level); 2 `samp`, a
// sampler with linear min/mag/mip filtering, repeat addressing and no
// anisotropy; 3 `base`, the compact layout's `rg32uint` level 0
// (`fiberlod_base.ktx2`), or any 1 × 1 `rg32uint` texture in the full
// layout. The overrides (METHOD, K, COMPACT, FRAME, SWING, TAPS, ANISO,
// COLOUR, SEPARATE)
// are set to the export's values; `manifest.json` names them.

@group(0) @binding(0) var<uniform> fiberlod: FiberlodUniforms;

// The light reflected towards `wo` at a surface point of the cloth, per
// unit of the light's `light_radiance` arriving from `wi` (a directional
// light's radiance, a point light's intensity / distance²).
// - `uv`: the point's texture coordinates; `duv_dx`, `duv_dy`: their
//   change per pixel along the screen's x and y (`dpdxFine(uv)`, `dpdyFine(uv)` in
//   a fragment shader; a ray cone's footprint elsewhere).
// - `t`, `b`, `n`: the surface's tangent frame in world space (the map's
//   +u, +v and the normal; they need not be orthonormal).
// - `wi`, `wo`: unit directions towards the light and towards the eye,
//   world space.
// With FRAME = 1 it takes the screen derivatives of (t, b, n): call it in
// uniform control flow of a fragment shader, or export with `--no-frame`.
fn fiberlod_shade(uv: vec2<f32>, duv_dx: vec2<f32>, duv_dy: vec2<f32>, t: vec3<f32>, b: vec3<f32>, n: vec3<f32>, wi: vec3<f32>, wo: vec3<f32>, light_radiance: vec3<f32>) -> vec3<f32> {
    let to_local = local_frame(t, b, n);
    var sp = frame_spread_none();
    if (FRAME != 0u) {
        sp = frame_spread(to_local);
    }
    var wis: array<vec3<f32>, MAX_LIGHTS>;
    var irr: array<vec3<f32>, MAX_LIGHTS>;
    wis[0] = to_local * wi;
    irr[0] = light_radiance;
    let fp = footprint_of(uv, duv_dx, duv_dy);
    return shade_pixel(fp, sp, fiberlod.params, fiberlod.node_floor, wis, irr, 1u, to_local * wo).rgb;
}

// The light reflected towards `wo` at world point `p` under the first
// `count` (at most MAX_LIGHTS) of `lights` (MATH.md §2.7: each a
// directional, point or spot `FiberlodLight`, whose wi and irradiance at `p`
// are `fiberlod_light_at`'s), the footprint's statistics read once for all
// of them: what the renderer's mesh pass does. The other arguments are
// `fiberlod_shade`'s. `lights` is passed by value (WGSL functions take no
// pointers into uniform or storage memory): pass a uniform's array, as
// `page.wgsl` does. Call it in uniform control flow as `fiberlod_shade`.
fn fiberlod_shade_lights(uv: vec2<f32>, duv_dx: vec2<f32>, duv_dy: vec2<f32>, t: vec3<f32>, b: vec3<f32>, n: vec3<f32>, wo: vec3<f32>, p: vec3<f32>, lights: array<FiberlodLight, MAX_LIGHTS>, count: u32) -> vec3<f32> {
    let to_local = local_frame(t, b, n);
    var sp = frame_spread_none();
    if (FRAME != 0u) {
        sp = frame_spread(to_local);
    }
    var wis: array<vec3<f32>, MAX_LIGHTS>;
    var irr: array<vec3<f32>, MAX_LIGHTS>;
    let m = min(count, MAX_LIGHTS);
    for (var i = 0u; i < m; i++) {
        let l = lights[i];
        let li = fiberlod_light_at(l.pos_or_dir, l.radiance.rgb, l.axis.xyz, l.cone.xy, p);
        wis[i] = to_local * li[0];
        irr[i] = li[1];
    }
    let fp = footprint_of(uv, duv_dx, duv_dy);
    return shade_pixel(fp, sp, fiberlod.params, fiberlod.node_floor, wis, irr, m, to_local * wo).rgb;
}
