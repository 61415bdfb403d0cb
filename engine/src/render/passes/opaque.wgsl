// The three shading paths. Positions are camera-relative: the camera sits at the origin.

struct MeshVertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
}

struct FlatVertex {
    @location(0) position: vec3<f32>,
    @location(1) face_normal: vec3<f32>,
    @location(2) centroid: vec3<f32>,
}

fn to_viewer(world_position: vec3<f32>) -> vec3<f32> {
    if view.orthographic != 0u {
        return -view.forward;
    }
    return safe_normalize(-world_position);
}

fn surface_at(world_position: vec3<f32>, world_normal: vec3<f32>) -> Surface {
    return Surface(
        world_position,
        world_normal,
        to_viewer(world_position),
        object.ka.xyz,
        object.kd_opacity.xyz,
        object.ks_shininess.xyz,
        object.ks_shininess.w,
    );
}

fn world_position_of(local: vec3<f32>) -> vec3<f32> {
    return (object.world_from_local * vec4<f32>(local, 1.0)).xyz;
}

// FragmentOutput and encode_output come from the output variant (see render/shaders.rs).
fn output(colour: vec3<f32>) -> FragmentOutput {
    return encode_output(vec4<f32>(clamp(colour, vec3<f32>(0.0), vec3<f32>(1.0)), object.kd_opacity.w));
}

// Phong: interpolate position and normal, light every fragment.

struct PhongVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) world_position: vec3<f32>,
    @location(1) world_normal: vec3<f32>,
}

@vertex
fn vs_phong(vertex: MeshVertex) -> PhongVarying {
    let world = world_position_of(vertex.position);
    var out: PhongVarying;
    out.clip = view.clip_from_world * vec4<f32>(world, 1.0);
    out.world_position = world;
    out.world_normal = object.normal_from_local * vertex.normal;
    return out;
}

@fragment
fn fs_phong(in: PhongVarying) -> @location(0) FragmentOutput {
    // illuminate() re-normalises the interpolated normal.
    return output(illuminate(surface_at(in.world_position, in.world_normal)));
}

// Gouraud: light every vertex, interpolate the colours.

struct GouraudVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec3<f32>,
}

@vertex
fn vs_gouraud(vertex: MeshVertex) -> GouraudVarying {
    let world = world_position_of(vertex.position);
    var out: GouraudVarying;
    out.clip = view.clip_from_world * vec4<f32>(world, 1.0);
    out.colour = illuminate(surface_at(world, object.normal_from_local * vertex.normal));
    return out;
}

@fragment
fn fs_gouraud(in: GouraudVarying) -> @location(0) FragmentOutput {
    return output(in.colour);
}

// Flat: one colour per face, lit at its centroid with its geometric normal.

struct FlatVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) colour: vec3<f32>,
}

@vertex
fn vs_flat(vertex: FlatVertex) -> FlatVarying {
    let world = world_position_of(vertex.position);
    let centroid = world_position_of(vertex.centroid);
    var out: FlatVarying;
    out.clip = view.clip_from_world * vec4<f32>(world, 1.0);
    out.colour = illuminate(surface_at(centroid, object.normal_from_local * vertex.face_normal));
    return out;
}

@fragment
fn fs_flat(in: FlatVarying) -> @location(0) FragmentOutput {
    return output(in.colour);
}
