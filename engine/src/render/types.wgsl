// Structs and bindings shared by every shading path. Mirrors render/gpu_types.rs; a test
// compares the layouts. Constants (MAX_LIGHTS, LIGHT_KIND_*, HAS_*, ...) are injected by Rust.

struct View {
    clip_from_camera_relative: mat4x4<f32>,
    ambient: vec4<f32>,
    forward: vec3<f32>,
    orthographic: u32,
    light_count: u32,
    // The shadow atlas's side in texels (a uniform is cheaper here than textureDimensions).
    shadow_atlas_size: f32,
    // The first four shadow-casting lights (NO_LIGHT past the last): the visibility output.
    shadow_lights: vec4<u32>,
    // The light clusters (render/clusters.rs): tiles across, down, depth slices, tile pixels;
    // the first slice's end and 1 / ln(slice ratio).
    cluster_dims: vec4<u32>,
    cluster_depth: vec4<f32>,
    // The viewer, camera-relative: the origin, or the camera reflected in a mirror's plane.
    eye: vec4<f32>,
}

// One environment probe (see render/gpu_types.rs, ProbeRaw).
struct Probe {
    centre: vec4<f32>,
    room_min: vec4<f32>,
    room_max: vec4<f32>,
    optics: vec4<f32>,
}

struct Probes {
    items: array<Probe, MAX_PROBES>,
}

struct Light {
    position: vec3<f32>,
    kind: u32,
    direction: vec3<f32>,
    range: f32,
    intensity: vec3<f32>,
    cos_cutoff: f32,
    attenuation: vec3<f32>,
    exponent: f32,
    right: vec3<f32>,
    // Its shadow views: shadow_views.items[shadow_first ..][.. shadow_count] (0: no shadows).
    shadow_first: u32,
    flaps_min: vec3<f32>,
    shadow_count: u32,
    flaps_max: vec3<f32>,
}

struct Lights {
    items: array<Light, MAX_LIGHTS>,
}

// One shadow map (see render/gpu_types.rs, ShadowViewRaw).
struct ShadowView {
    clip_from_camera_relative: mat4x4<f32>,
    // x: cascades: the view depth where this one ends; y: a texel's world size (perspective:
    // at unit distance); z: the normal offset in texels; w: the share of the layer it uses.
    params: vec4<f32>,
    // x: atlas layer (NO_SHADOW_LAYER: lit); y: SHADOW_FILTER_*; z: 1 if orthographic; w: size.
    info: vec4<u32>,
}

struct ShadowViews {
    items: array<ShadowView, MAX_SHADOW_VIEWS>,
}

struct Object {
    world_from_local: mat4x4<f32>,
    normal_from_local: mat3x3<f32>,
    ka: vec4<f32>,
    kd_opacity: vec4<f32>,
    ks_shininess: vec4<f32>,
    // x: how many of `lights` to evaluate (with the ALL_LIGHTS bit: the frame's light count);
    // y: MATERIAL_* flag bits; z: the alpha cutoff's f32 bits (MATERIAL_ALPHA_MASK);
    // w: the shadow slots, two light indices in 16 bits each (NO_LIGHT: none).
    flags: vec4<u32>,
    // As single words (the same bytes as Rust's [[u32; 4]; N]): one read per index, where a
    // vec4 picked at a per-pixel index and then its component cost more on llvmpipe.
    lights: array<u32, LIGHT_INDEX_WORDS>,
    // The same lights as bits: light i is bit i % 32 of word i / 32.
    light_mask: array<u32, LIGHT_MASK_WORDS>,
}

@group(0) @binding(0) var<uniform> view: View;
@group(0) @binding(1) var<uniform> lights: Lights;
@group(0) @binding(2) var<uniform> shadow_views: ShadowViews;
// Every shadow map of the frame, one per layer, reverse-Z (1 nearest the light).
@group(0) @binding(3) var shadow_atlas: texture_depth_2d_array;
@group(0) @binding(4) var shadow_sampler: sampler_comparison;
// The planar reflection pass's picture (a black texel where the frame has none).
@group(0) @binding(5) var reflection_picture: texture_2d<f32>;
// The environment probes' cube faces, six layers a probe (PROBE_FACES order), and what the
// probed objects read of them (black layers and zeros where the frame has none).
@group(0) @binding(6) var probe_faces: texture_2d_array<f32>;
@group(0) @binding(7) var probe_sampler: sampler;
@group(0) @binding(8) var<uniform> probes: Probes;
// Every drawn object of the frame, in draw order: an instanced draw covers a run of them.
@group(1) @binding(0) var<storage, read> objects: array<Object>;
// The light clusters: per cluster (first, count) into this same array, then the light
// indices (render/clusters.rs, ClusterLists::to_gpu). Read only by HAS_CLUSTERS variants.
@group(1) @binding(1) var<storage, read> clusters: array<u32>;
// Which of `objects` is being shaded. Every entry point sets it first: the vertex stage from
// its instance index, the fragment stage from the flat varying the vertex stage passed on.
var<private> object_index: u32;
@group(2) @binding(0) var material_texture: texture_2d<f32>;
@group(2) @binding(1) var material_sampler: sampler;
