// The hand resolve of the multisampled integer linear target: each pixel's samples hold the
// f32 bits of the colour the shader computed; they are read back as f32 and averaged in a
// fixed order (sample 0 first), the box filter a hardware resolve applies to float formats.

@group(0) @binding(0) var samples: texture_multisampled_2d<u32>;
// The targets' samples per pixel, set by the pipeline (GL's textureNumSamples gives 0).
override SAMPLES: u32 = 1u;

// One triangle covering the screen.
@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let corner = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(corner * 2.0 - 1.0, 0.0, 1.0);
}

@fragment
fn fs_resolve(@builtin(position) position: vec4<f32>) -> @location(0) vec4<u32> {
    let pixel = vec2<i32>(position.xy);
    let n = SAMPLES;
    var sum = vec4<f32>(0.0);
    for (var s = 0u; s < n; s++) {
        sum += bitcast<vec4<f32>>(textureLoad(samples, pixel, i32(s)));
    }
    return bitcast<vec4<u32>>(sum / f32(n));
}
