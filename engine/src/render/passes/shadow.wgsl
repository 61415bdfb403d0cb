// The shadow pass: depth only, each caster drawn from a light's view into one layer of the
// shadow atlas. Positions are relative to the map's own origin (a point that moves with the
// scene, not with the camera: systems/shadows.rs), so a map kept while the camera moves is the
// map drawn anew.

struct ShadowPassView {
    clip_from_map: mat4x4<f32>,
}

// The view being drawn: one 256-byte slot per view, picked by a dynamic offset.
@group(0) @binding(0) var<uniform> pass_view: ShadowPassView;
// Every caster of the frame's views, world (relative to its view's origin) from local, in the
// shadow list's order: an instanced draw covers a run of them.
@group(1) @binding(0) var<storage, read> casters: array<mat4x4<f32>>;

@vertex
fn vs_shadow(@location(0) position: vec3<f32>, @builtin(instance_index) instance: u32) -> @builtin(position) vec4<f32> {
    return pass_view.clip_from_map * (casters[instance] * vec4<f32>(position, 1.0));
}
