// Runs the engine's lighting function over a buffer of inputs (appended to the engine's
// lighting library by tests/lighting_gpu.rs).

struct ProbeSurface {
    position: vec3<f32>,
    shininess: f32,
    normal: vec3<f32>,
    blinn: u32,
    to_viewer: vec4<f32>,
    ka: vec4<f32>,
    kd: vec4<f32>,
    ks: vec4<f32>,
}

struct ProbeCase {
    light: Light,
    surface: ProbeSurface,
}

@group(0) @binding(8) var<storage, read> cases: array<ProbeCase>;
@group(0) @binding(9) var<storage, read_write> results: array<vec4<f32>>;

@compute @workgroup_size(64)
fn probe(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&cases) {
        return;
    }
    let c = cases[i];
    let surface = Surface(
        c.surface.position,
        c.surface.normal,
        c.surface.to_viewer.xyz,
        c.surface.ka.xyz,
        c.surface.kd.xyz,
        c.surface.ks.xyz,
        c.surface.shininess,
        c.surface.blinn != 0u,
    );
    results[i] = vec4<f32>(light_contribution(c.light, surface), 0.0);
}
