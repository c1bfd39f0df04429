// #import shade_uniforms
// #import filter
// #import frame
// #import footprint

// The filtered shading of one pixel from a bake (MATH.md §4, §5, §6 and §10): its
// bindings, its footprint and taps, the statistics' lookups in the full
// and the compact layouts, and the filters under up to MAX_LIGHTS lights.
// The mesh pass (`mesh.wgsl`) and the exported library (`api.wgsl`,
// `fiberlod export`) are both built on it, so an engine runs the shading
// `fiberlod render` runs. Every function here that takes derivatives
// (`frame_spread`) must be called in uniform control flow.

// Footprint taps per pixel or per anisotropic piece, 1 or 4 (the 2×2
// quarters: `footprint_tap`, or `aniso_tap`'s sub-boxes); compiled in per
// pipeline, so one tap costs no loop.
override TAPS: u32 = 1u;
// Anisotropic filtering: at most this many pieces along the footprint's
// major axis (`aniso_tap`), each taking TAPS lookups, when above 1.
override ANISO: u32 = 1u;

// The method (`Method::index`) and the bake's K, compiled in per pipeline.
override METHOD: u32 = 4u;
override K: u32 = 16u;
// Frame-aware filtering (`render.frame_aware`): 1 folds the frame's turn
// across the pixel into every statistic read (`frame_spread`), 0 does not.
override FRAME: u32 = 1u;
// vmf's swing nodes: `filter::SWING_SIGMAS` when `render.swing_nodes`, 0 (compiled out) otherwise.
override SWING: f32 = 0.0;
// `fiberlod bench`'s fetch count and the viewer's overlays: 1 makes the
// fragment write, instead of radiance, `(layers fetched, 1, mean LoD, clusters
// read)`: every `stat` call this fragment made over all its taps and
// clusters, the taps' mean LoD, and the clusters with weight per tap
// (vmf-paper, vmf; 0 otherwise), averaged over the taps (0, the default,
// compiles the count out).
override COUNT: u32 = 0u;

// The bake's layout (`GpuBake::layout`): 0 every level is in `stats`; 1
// compact (MATH.md §4.5): `stats` holds the levels from DENSE_FROM, and a
// lookup below it reads level 0's texels (`gather`).
override COMPACT: u32 = 0u;

// Yarn colour (MATH.md §2.6, §4.4–4.5; `GpuBake::colour`): 1 when the bake
// carries it, and TT and D take each cluster's tint (the baselines the
// footprint's mean colour) from the colour layers, the last 1 + K of
// `stats` (`layer_colour_*`), and below DENSE_FROM in the compact layout
// from `base`'s `.zw` (`unpack_colour`); 0 for white yarn, which reads no
// colour and shades exactly as before colour (`white()`).
override COLOUR: u32 = 0u;
// The `separate` baseline (`filter::SEPARATE`): 1 replaces vmf's cluster
// tints by W_j times the footprint's mean colour (`separate_tint`); only
// with METHOD_VMF and COLOUR = 1 does it change anything.
override SEPARATE: u32 = 0u;

var<private> fetched: u32 = 0u;
// The clusters with weight that `shade` read, over all taps (COUNT).
var<private> clusters_read: u32 = 0u;

// One layer of the statistics over the footprint (tap): one trilinear
// fetch. In the compact layout the levels start at DENSE_FROM, and between
// DENSE_FROM − 1 and DENSE_FROM it is level DENSE_FROM's bilinear fetch
// alone, weighted by `g_dense` (the rest is gathered).
fn stat(f: Footprint, layer: u32) -> vec4<f32> {
    fetched += 1u;
    if (COMPACT == 0u) {
        return textureSampleLevel(stats, samp, f.uv, layer, f.lod);
    }
    // One fetch either way, so that no SIMD lane pays for two.
    let first = f32(DENSE_FROM);
    let w = select(g_dense, 1.0, f.lod >= first);
    return w * textureSampleLevel(stats, samp, f.uv, layer, max(f.lod - first, 0.0));
}

// The compact layout's lookup below level DENSE_FROM = 2 (MATH.md §4.5;
// `Bake::sample` is the CPU twin): the 4 × 4 level-0 texels under the
// level-1 bilinear footprint hold both levels 0 and 1 of the tap, each
// with its trilinear weight; `g_dense` is level 2's weight.
// Per texel, two registers across the whole cluster loop (the unpacked
// tangent, coverage, weight and id took six): its packed tangent (`base`'s
// `.x`, unpacked where it is summed), and its trilinear weight times its
// coverage with the cluster id (< 64) in the six lowest bits of the
// float's mantissa (`with_id`), a relative change of the weight below
// 2^-17 = 7.6e-6 (the f16 statistics round by up to 4.9e-4).
var<private> g_pk: array<u32, 16>;
var<private> g_wc: array<f32, 16>;

// `w` (≥ 0) with `id` in its six lowest mantissa bits; 0 stays 0.
fn with_id(w: f32, id: u32) -> f32 {
    if (w <= 0.0) {
        return 0.0;
    }
    return bitcast<f32>((bitcast<u32>(w) & ~63u) | (id & 63u));
}

fn id_of(w: f32) -> u32 {
    return bitcast<u32>(w) & 63u;
}
var<private> g_dense: f32 = 0.0;
// The gathered 4 × 4 block's first level-0 texel, and the map's size less
// one (a mask), for `gathered`'s colour loads.
var<private> g_origin: vec2<i32> = vec2<i32>(0);
var<private> g_mask_xy: i32 = 0;
// The clusters with weight among the gathered texels: bit j of `.x` for
// j < 32, of `.y` for j ≥ 32 (K_MAX = 64).
var<private> g_mask: vec2<u32> = vec2<u32>(0u);

fn gathered_has(j: u32) -> bool {
    let word = select(g_mask.x, g_mask.y, j >= 32u);
    return ((word >> (j & 31u)) & 1u) != 0u;
}

fn compact_fine(f: Footprint) -> bool {
    return COMPACT != 0u && f.lod < f32(DENSE_FROM);
}

// The level-0 texels of footprint `f` (with `compact_fine(f)`).
fn gather(f: Footprint) {
    let size = map_size().x;
    let sz = f32(size);
    let level = floor(f.lod);
    let fr = f.lod - level;
    // The weights of level 0 and level 1 in the tap, and of level 2.
    let w0 = select(0.0, 1.0 - fr, level == 0.0);
    let w1 = select(1.0 - fr, fr, level == 0.0);
    g_dense = select(0.0, fr, level == 1.0);
    g_mask = vec2<u32>(0u);
    let p0 = f.uv * sz - 0.5;
    let x0 = floor(p0);
    let f0 = p0 - x0;
    let p1 = f.uv * (0.5 * sz) - 0.5;
    let x1 = floor(p1);
    let f1 = p1 - x1;
    let origin = vec2<i32>(2.0 * x1);
    let at0 = vec2<i32>(x0);
    let mask = i32(size) - 1;
    g_origin = origin;
    g_mask_xy = mask;
    for (var i = 0u; i < 16u; i++) {
        let a = vec2<i32>(i32(i & 3u), i32(i >> 2u));
        let texel = origin + a;
        // Level 0's bilinear weight of this texel, per axis.
        let d = texel - at0;
        let b0x = select(0.0, select(f0.x, 1.0 - f0.x, d.x == 0), d.x == 0 || d.x == 1);
        let b0y = select(0.0, select(f0.y, 1.0 - f0.y, d.y == 0), d.y == 0 || d.y == 1);
        // Level 1's, of its parent texel (a / 2), shared by its four texels.
        let b1x = select(f1.x, 1.0 - f1.x, a.x < 2);
        let b1y = select(f1.y, 1.0 - f1.y, a.y < 2);
        let c = vec2<u32>(texel & vec2<i32>(mask));
        let w = w0 * b0x * b0y + w1 * 0.25 * b1x * b1y;
        let packed = textureLoad(base, c, 0).xy;
        let id = packed.y >> 16u;
        g_pk[i] = packed.x;
        g_wc[i] = with_id(w * unpack2x16unorm(packed.y).x, id);
        if (g_wc[i] > 0.0) {
            let bit = 1u << (id & 31u);
            g_mask |= select(vec2<u32>(bit, 0u), vec2<u32>(0u, bit), id >= 32u);
        }
    }
    fetched += 16u;
}

// The gathered texels' (c t, c), (xx yy zz xy), (xz yz) and, with COLOUR,
// c·rgb in cluster `j`, or in every cluster (`j` = K_MAX).
struct Gathered {
    m: vec4<f32>,
    a: vec4<f32>,
    b: vec2<f32>,
    c: vec3<f32>,
};

fn no_gathered() -> Gathered {
    return Gathered(vec4<f32>(0.0), vec4<f32>(0.0), vec2<f32>(0.0), vec3<f32>(0.0));
}

fn gathered(j: u32) -> Gathered {
    var g = no_gathered();
    for (var i = 0u; i < 16u; i++) {
        let wc = g_wc[i];
        if (wc > 0.0 && (j == K_MAX || id_of(wc) == j)) {
            let t = unpack_base(vec2<u32>(g_pk[i], 0u)).xyz;
            g.m += vec4<f32>(t * wc, wc);
            g.a += wc * vec4<f32>(t.x * t.x, t.y * t.y, t.z * t.z, t.x * t.y);
            g.b += wc * vec2<f32>(t.x * t.z, t.y * t.z);
            if (COLOUR != 0u) {
                // The texel `gather` loaded (counted there), again for its
                // colour: two registers per texel were not kept for it.
                let a = vec2<i32>(i32(i & 3u), i32(i >> 2u));
                let c = vec2<u32>((g_origin + a) & vec2<i32>(g_mask_xy));
                g.c += wc * unpack_colour(textureLoad(base, c, 0).zw);
            }
        }
    }
    return g;
}

// The number of layers of `stats`, whose last 1 + K are the colour's.
fn stat_layers() -> u32 {
    return textureNumLayers(stats);
}

// A first moment (E[c t], E[c]) as the pixel's frames see it.
fn turned_mean(sp: FrameSpread, m: vec4<f32>) -> vec4<f32> {
    if (FRAME == 0u) {
        return m;
    }
    return spread_mean(sp, m);
}

// A second moment as the pixel's frames see it.
fn turned_m2(sp: FrameSpread, a: vec4<f32>, b: vec2<f32>) -> Sym3 {
    if (FRAME == 0u) {
        return Sym3(a, b);
    }
    return spread_m2(sp, Sym3(a, b));
}

// The bake (`GpuBake`, `fiberlod export`'s `fiberlod.ktx2`): every layer of
// every level it holds, sampled trilinearly with repeat addressing.
@group(0) @binding(1) var stats: texture_2d_array<f32>;
@group(0) @binding(2) var samp: sampler;
// The compact layout's level 0 (MATH.md §4.5): `(t, c, id)` packed
// (`gpu_layout::pack_base`; `unpack_base` reads it) in `.xy`, and with
// COLOUR the linear yarn colour in `.zw` (`gpu_layout::pack_colour`, an
// `rgba32uint` texture; `rg32uint` without). Not read in the full layout
// (COMPACT = 0), where any 1 × 1 `rg32uint` texture will do.
@group(0) @binding(3) var base: texture_2d<u32>;

// The map's level-0 size in texels: `stats` starts at level DENSE_FROM in
// the compact layout, where `base` is level 0.
fn map_size() -> vec2<u32> {
    if (COMPACT != 0u) {
        return textureDimensions(base);
    }
    return textureDimensions(stats);
}

// The world-to-local matrix of the frame (T, B, N): N and T
// re-orthonormalised, B keeping its side, as the matrix's rows.
fn local_frame(t_in: vec3<f32>, b_in: vec3<f32>, n_in: vec3<f32>) -> mat3x3<f32> {
    let n = normalize(n_in);
    let t = normalize(t_in - n * dot(t_in, n));
    let b = cross(n, t) * select(-1.0, 1.0, dot(cross(n, t), b_in) >= 0.0);
    return transpose(mat3x3<f32>(t, b, n));
}

// The frame's turn across the pixel (`fiberlod::frame`), from the screen
// derivatives of the rows of `to_local`: the rotation vectors per pixel
// along x and y, folded into the box's mean by the four-point rule. Takes
// derivatives: call it in uniform control flow.
fn frame_spread(to_local: mat3x3<f32>) -> FrameSpread {
    let f = transpose(to_local);
    let wx = frame_rotation(f[0], f[1], f[2], dpdxFine(f[0]), dpdxFine(f[1]), dpdxFine(f[2]));
    let wy = frame_rotation(f[0], f[1], f[2], dpdyFine(f[0]), dpdyFine(f[1]), dpdyFine(f[2]));
    return frame_spread_over_pixel(wx, wy);
}

// Where a fragment's lookups read: its UV, its UV derivatives, the
// isotropic LoD of those derivatives, and with anisotropy their axes in
// texels (`footprint_axes`), once for all the fragment's lookups.
struct Footprint {
    uv: vec2<f32>,
    dx: vec2<f32>,
    dy: vec2<f32>,
    lod: f32,
    axes: vec4<f32>,
};

// The footprint of a lookup at `uv` whose UV changes by `dx` and `dy` per
// pixel along the screen's x and y.
fn footprint_of(uv: vec2<f32>, dx: vec2<f32>, dy: vec2<f32>) -> Footprint {
    let size = map_size();
    let lod = lod_from_derivatives(dx * vec2<f32>(size), dy * vec2<f32>(size), size.x);
    var axes = vec4<f32>(0.0);
    if (ANISO > 1u) {
        let scale = f32(size.x);
        axes = footprint_axes(dx * scale, dy * scale);
    }
    return Footprint(uv, dx, dy, lod, axes);
}

// How many lookups the fragment's footprint takes: TAPS, or TAPS for each
// of as many pieces as its anisotropy asks for, up to ANISO.
fn tap_count(f: Footprint) -> u32 {
    if (ANISO > 1u) {
        return aniso_count(f.axes, ANISO) * TAPS;
    }
    return TAPS;
}

// The sub-boxes per side of each anisotropic piece.
fn piece_side() -> u32 {
    return select(1u, 2u, TAPS == 4u);
}

// Tap s of n (`tap_count`) over the fragment's footprint. Only uv and lod
// are read after this; the derivatives stay the pixel's.
fn tap(f: Footprint, s: u32, n: u32) -> Footprint {
    if (ANISO > 1u) {
        let m = piece_side();
        let t = aniso_lookup(f.uv, f.axes, map_size().x, s, n / (m * m), m);
        return Footprint(t.xy, f.dx, f.dy, t.z, f.axes);
    }
    let t = footprint_tap(f.uv, f.dx, f.dy, f.lod, s, n);
    return Footprint(t.xy, f.dx, f.dy, t.z, f.axes);
}

// The pixel's radiance over its footprint `fp`, the mean of `shade` over
// its taps (`tap_count`), and in `.w` the taps' mean LoD.
fn shade_pixel(fp: Footprint, sp: FrameSpread, params: BcsdfParams, node_floor: f32, wis: array<vec3<f32>, MAX_LIGHTS>, irr: array<vec3<f32>, MAX_LIGHTS>, n_lights: u32, wo: vec3<f32>) -> vec4<f32> {
    let n = tap_count(fp);
    var out = vec3<f32>(0.0);
    var lod = 0.0;
    for (var s = 0u; s < n; s++) {
        let t = tap(fp, s, n);
        lod += t.lod;
        out += shade(t, sp, params, node_floor, wis, irr, n_lights, wo);
    }
    return vec4<f32>(out / f32(n), lod / f32(n));
}

// The filter over one footprint (tap), its statistics turned by the
// pixel's frame spread `sp`, under lights `wis` (local, towards each light)
// with irradiance `irr`, the first `n_lights` of them.
fn shade(fp: Footprint, sp: FrameSpread, params: BcsdfParams, node_floor: f32, wis: array<vec3<f32>, MAX_LIGHTS>, irr: array<vec3<f32>, MAX_LIGHTS>, n_lights: u32, wo: vec3<f32>) -> vec3<f32> {
    var out = vec3<f32>(0.0);
    let fine = compact_fine(fp);
    var all = no_gathered();
    if (fine) {
        gather(fp);
        all = gathered(K_MAX);
    }
    // Level DENSE_FROM's share (`stat`) is read only where it has weight.
    let dense = !fine || g_dense > 0.0;
    if (METHOD <= METHOD_MOMENTS) {
        var raw_mean = all.m;
        if (dense) {
            raw_mean += stat(fp, LAYER_MEAN);
        }
        let mean = turned_mean(sp, raw_mean);
        // The footprint's mean colour, the baselines' tint.
        var tint = white();
        if (COLOUR != 0u) {
            var col = all.c;
            if (dense) {
                col += stat(fp, layer_colour_mean(stat_layers(), K)).rgb;
            }
            tint = vec4<f32>(col, 1.0);
        }
        // Only moments reads the second moments.
        var m2a = vec4<f32>(0.0);
        var m2b = vec2<f32>(0.0);
        if (METHOD == METHOD_MOMENTS) {
            var a = all.a;
            var b = all.b;
            if (dense) {
                a += stat(fp, LAYER_M2A);
                b += stat(fp, LAYER_M2B).xy;
            }
            let m2 = turned_m2(sp, a, b);
            m2a = m2.a;
            m2b = m2.b;
        }
        for (var i = 0u; i < n_lights; i++) {
            let wi = wis[i];
            var f = vec3<f32>(0.0);
            if (METHOD == METHOD_NAIVE) {
                f = naive_eval(params, mean, tint, wi, wo);
            } else if (METHOD == METHOD_TOKSVIG) {
                f = toksvig_eval(params, mean, tint, wi, wo);
            } else {
                f = moments_eval(params, mean, m2a, m2b, tint, wi, wo);
            }
            out += f * irr[i];
        }
    } else {
        // `separate`: the footprint's (mean c·rgb, mean c), once.
        let separate = COLOUR != 0u && SEPARATE != 0u && METHOD == METHOD_VMF;
        var flat = vec4<f32>(all.c, all.m.w);
        if (separate && dense) {
            flat += vec4<f32>(stat(fp, layer_colour_mean(stat_layers(), K)).rgb, stat(fp, LAYER_MEAN).w);
        }
        for (var j = 0u; j < K; j++) {
            var g = no_gathered();
            if (fine) {
                // Below level 1 a cluster no gathered texel holds has no weight.
                if (!dense && !gathered_has(j)) {
                    continue;
                }
                g = gathered(j);
            }
            var raw = g.m;
            if (dense) {
                raw += stat(fp, layer_cluster(K, j));
            }
            // A cluster absent from every tap contributes nothing (both
            // cluster functions return 0 for it): skip its reads too.
            if (raw.w <= 0.0) {
                continue;
            }
            clusters_read += 1u;
            let cl = turned_mean(sp, raw);
            var ca = vec4<f32>(0.0);
            var cb = vec2<f32>(0.0);
            // vmf-paper bakes carry no second moments.
            if (METHOD == METHOD_VMF) {
                var a = g.a;
                var b = g.b;
                if (dense) {
                    a += stat(fp, layer_cluster_m2a(K, j));
                    b += pair_half(stat(fp, layer_cluster_m2b(K, j)), j);
                }
                let m2 = turned_m2(sp, a, b);
                ca = m2.a;
                cb = m2.b;
            }
            // The cluster's tint: its mean c·rgb·1_j, or separate's.
            var tint = white();
            if (separate) {
                tint = separate_tint(flat.rgb, flat.w, raw.w);
            } else if (COLOUR != 0u) {
                var col = g.c;
                if (dense) {
                    col += stat(fp, layer_colour_cluster(stat_layers(), K, j)).rgb;
                }
                tint = vec4<f32>(col, 1.0);
            }
            // vmf's light-independent set-up, once for all lights (MATH.md §2.7).
            var prep: VmfPrep;
            if (METHOD == METHOD_VMF) {
                prep = vmf_cluster_prep(cl, ca, cb, node_floor);
            }
            for (var i = 0u; i < n_lights; i++) {
                var f = vec3<f32>(0.0);
                if (METHOD == METHOD_VMF_PAPER) {
                    f = vmf_paper_cluster(params, cl, tint, wis[i], wo);
                } else {
                    f = vmf_cluster_lit(params, prep, ca, cb, tint, wis[i], wo, node_floor, SWING);
                }
                out += f * irr[i];
            }
        }
    }
    return out;
}
