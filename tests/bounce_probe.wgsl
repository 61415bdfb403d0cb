// Runs the engine's Whitted bounce over a buffer of inputs (appended to the engine's lighting
// library by tests/lighting_gpu.rs): per case, (reflected, w_r) and (refracted, w_t).

struct BounceCase {
    normal: vec3<f32>,
    kr: f32,
    to_viewer: vec3<f32>,
    kt: f32,
    ior: f32,
    fresnel: u32,
    pad: vec2<f32>,
}

@group(0) @binding(8) var<storage, read> bounce_cases: array<BounceCase>;
@group(0) @binding(9) var<storage, read_write> bounce_results: array<vec4<f32>>;

@compute @workgroup_size(64)
fn bounce_probe(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&bounce_cases) {
        return;
    }
    let c = bounce_cases[i];
    let b = bounce(c.normal, c.to_viewer, c.kr, c.kt, c.ior, c.fresnel != 0u);
    bounce_results[2u * i] = vec4<f32>(b.reflected, b.reflect_weight);
    bounce_results[2u * i + 1u] = vec4<f32>(b.refracted, b.refract_weight);
}
