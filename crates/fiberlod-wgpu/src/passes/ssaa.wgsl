// #import uniforms

// Supersampling's resolve (`render.ssaa`): each pixel of the frame is the
// mean of the factor × factor block of the finer frame it covers. The sum
// runs in the order of `Image::downsample`, its CPU twin.

@group(0) @binding(0) var<uniform> ssaa: SsaaUniforms;
@group(0) @binding(1) var fine: texture_2d<f32>;
@group(0) @binding(2) var frame: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn resolve(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= ssaa.width || id.y >= ssaa.height) {
        return;
    }
    var sum = vec3<f32>(0.0);
    for (var j = 0u; j < ssaa.factor; j++) {
        for (var i = 0u; i < ssaa.factor; i++) {
            sum += textureLoad(fine, vec2<i32>(id.xy * ssaa.factor + vec2<u32>(i, j)), 0).rgb;
        }
    }
    let n = f32(ssaa.factor * ssaa.factor);
    textureStore(frame, vec2<i32>(id.xy), vec4<f32>(sum / n, 1.0));
}
