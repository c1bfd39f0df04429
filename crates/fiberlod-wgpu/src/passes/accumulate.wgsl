// #import uniforms

// The supersampled reference's running statistics, on the GPU: after each
// pass, every pixel's sample joins its running mean and sum of squared
// deviations by Welford's update, which stays accurate in f32 where
// Σx² − n·mean² would cancel.

@group(0) @binding(0) var<uniform> acc: AccUniforms;
@group(0) @binding(1) var sample: texture_2d<f32>;
@group(0) @binding(2) var<storage, read_write> mean: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> m2: array<vec4<f32>>;

@compute @workgroup_size(8, 8)
fn accumulate(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= acc.width || id.y >= acc.height) {
        return;
    }
    let i = id.y * acc.width + id.x;
    let x = textureLoad(sample, vec2<i32>(id.xy), 0);
    let d = x - mean[i];
    let m = mean[i] + d / acc.n;
    mean[i] = m;
    m2[i] = m2[i] + d * (x - m);
}
