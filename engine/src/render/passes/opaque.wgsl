// The three shading paths, for the opaque and the transparent pass alike. Positions are
// camera-relative: the camera sits at the origin. Every path splits the lit colour into
// (ambient + diffuse) and specular, so the material texture multiplies ka and kd only.

struct MeshVertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
}

struct FlatVertex {
    @location(0) position: vec3<f32>,
    @location(1) face_normal: vec3<f32>,
    @location(2) centroid: vec3<f32>,
    @location(3) uv: vec2<f32>,
}

fn to_viewer(world_position: vec3<f32>) -> vec3<f32> {
    return select(safe_normalize(view.eye.xyz - world_position), -view.forward, view.orthographic != 0u);
}

fn has_flag(flag: u32) -> bool {
    return (objects[object_index].flags.y & flag) != 0u;
}

fn surface_at(world_position: vec3<f32>, world_normal: vec3<f32>) -> Surface {
    return Surface(
        world_position,
        world_normal,
        to_viewer(world_position),
        objects[object_index].ka.xyz,
        objects[object_index].kd_opacity.xyz,
        objects[object_index].ks_shininess.xyz,
        objects[object_index].ks_shininess.w,
        has_flag(MATERIAL_BLINN),
    );
}

fn world_position_of(local: vec3<f32>) -> vec3<f32> {
    return (objects[object_index].world_from_local * vec4<f32>(local, 1.0)).xyz;
}

// Both sides' lighting at a vertex: the back side (normal flipped) only for two-sided
// materials; one-sided ones never show their back faces (they are culled).
struct SidedTerms {
    front: LightTerms,
    back: LightTerms,
}

fn light_both_sides(world_position: vec3<f32>, world_normal: vec3<f32>) -> SidedTerms {
    let front = illuminate_split(surface_at(world_position, world_normal));
    var back = front;
    if BACK_FACES && has_flag(MATERIAL_TWO_SIDED) {
        back = illuminate_split(surface_at(world_position, -world_normal));
    }
    return SidedTerms(front, back);
}

// Clip space of a camera-relative world position.
fn clip_of(world_position: vec3<f32>) -> vec4<f32> {
    return view.clip_from_camera_relative * vec4<f32>(world_position, 1.0);
}

// The direction from probe `probe`'s centre towards what the ray from `position` along
// `direction` meets: the direction itself (what a probe at infinity would show) or, with a
// room's box, the point where the ray leaves the box (parallax-corrected).
fn probe_direction(probe: Probe, position: vec3<f32>, direction: vec3<f32>) -> vec3<f32> {
    if probe.centre.w == 0.0 {
        return direction;
    }
    // Along each axis the wall ahead; a direction along a wall's plane never reaches it.
    let tiny = vec3<f32>(1e-12);
    let d = select(direction, tiny, abs(direction) < tiny);
    let ahead = max((probe.room_min.xyz - position) / d, (probe.room_max.xyz - position) / d);
    let t = min(min(ahead.x, ahead.y), ahead.z);
    if !(t > 0.0) {
        return direction;
    }
    return position + t * direction - probe.centre.xyz;
}

// What the probe's cube shows along `direction` (from its centre): the face of the major
// axis, read at (d·right, d·up) / (d·forward) over the face's half-width.
fn probe_sample(index: u32, direction: vec3<f32>) -> vec3<f32> {
    let a = abs(direction);
    var face = 0u;
    if a.y >= a.x && a.y >= a.z {
        face = 2u;
    } else if a.z >= a.x && a.z >= a.y {
        face = 4u;
    }
    let axis = direction[face / 2u];
    if axis < 0.0 {
        face += 1u;
    }
    let basis = PROBE_FACES[face];
    let half_width = probes.items[index].room_min.w;
    let along = max(dot(direction, basis[0]), 1e-20);
    let xy = vec2<f32>(dot(direction, basis[1]), dot(direction, basis[2])) / (along * half_width);
    let uv = vec2<f32>(0.5 + 0.5 * xy.x, 0.5 - 0.5 * xy.y);
    return textureSampleLevel(probe_faces, probe_sampler, uv, i32(index * 6u + face), 0.0).rgb;
}

// kr·I_r + kt·I_t from the object's probe, at a surface point with the normal of the side
// seen: Whitted's bounce at the point, each ray read from the probe (the refracted one where
// it leaves the object, for a sphere).
fn probed_terms(position: vec3<f32>, normal: vec3<f32>) -> vec3<f32> {
    let index = min((objects[object_index].flags.y >> PROBE_INDEX_SHIFT) & 0xfu, MAX_PROBES - 1u);
    let probe = probes.items[index];
    let b = bounce(normal, to_viewer(position), probe.optics.x, probe.optics.y, probe.optics.z, probe.optics.w > 0.5);
    var colour = vec3<f32>(0.0);
    if b.reflect_weight > 0.0 {
        colour += b.reflect_weight * probe_sample(index, probe_direction(probe, position, b.reflected));
    }
    if b.refract_weight > 0.0 {
        var origin = position;
        var direction = b.refracted;
        var weight = b.refract_weight;
        if probe.room_max.w > 0.0 && b.entering {
            // Through a glass sphere: out at the far side (t = −2 (p − c)·T from a point on
            // it), bent again from the glass into the air and weighed as the material's
            // bounce there weighs it (what reflects back inside is not followed).
            let t = -2.0 * dot(position - probe.centre.xyz, direction);
            if t > 0.0 {
                origin = position + t * direction;
                let out = bounce(origin - probe.centre.xyz, -direction, probe.optics.x, probe.optics.y, probe.optics.z, probe.optics.w > 0.5);
                direction = out.refracted;
                weight *= out.refract_weight;
            }
        }
        if weight > 0.0 {
            colour += weight * probe_sample(index, probe_direction(probe, origin, direction));
        }
    }
    return colour;
}

// FragmentOutput and encode_output come from the output variant (see render/shaders.rs).
// `position` and `normal` (the side seen) are read for probed objects only.
fn output(terms: LightTerms, uv: vec2<f32>, pixel: vec2<f32>, position: vec3<f32>, normal: vec3<f32>) -> FragmentOutput {
    // Untextured materials' pipelines leave it out (their bound texture is white).
    var texel = vec4<f32>(1.0);
    if TEXTURED {
        texel = textureSample(material_texture, material_sampler, uv);
    }
    var colour = terms.diffuse * texel.rgb + terms.specular;
    if PLANAR_MIRROR && has_flag(MATERIAL_MIRROR) {
        // kr·I_r from the reflection pass, drawn mirrored left to right (so that its winding
        // and culling are the scene's own): this pixel's image lies at x' = width − 1 − x.
        let size = vec2<i32>(textureDimensions(reflection_picture));
        let at = vec2<i32>(pixel);
        let mirrored = clamp(vec2<i32>(size.x - 1 - at.x, at.y), vec2<i32>(0), size - vec2<i32>(1));
        colour += objects[object_index].ka.w * textureLoad(reflection_picture, mirrored, 0).rgb;
    }
    if PROBED && has_flag(MATERIAL_PROBE) {
        colour += probed_terms(position, normal);
    }
    var alpha = objects[object_index].kd_opacity.w * texel.a;
    if !ALPHA_CUTOUT {
        // A pipeline for materials without an alpha test: it never discards, so the depth
        // test may run before the fragment stage.
        return encode_output(vec4<f32>(clamp(colour, vec3<f32>(0.0), vec3<f32>(1.0)), alpha));
    }
    // How fast alpha changes across the pixel, taken in uniform control flow.
    let alpha_step = fwidth(alpha);
    let cutoff = bitcast<f32>(objects[object_index].flags.z);
    if ALPHA_TO_COVERAGE {
        // Under MSAA the output alpha is the share of the samples covered: all for an
        // opaque surface; for a cut-out, the share of the pixel above the cutoff, alpha's
        // distance past it over its step across the pixel (a sharpened alpha test).
        if has_flag(MATERIAL_ALPHA_MASK) {
            // The step is at most 1, so that a fully opaque or clear texel covers all or
            // nothing whatever its neighbours (a quad straddling a triangle's edge can see
            // a step of up to 2 on llvmpipe, and speckled the slats' inside).
            alpha = clamp((alpha - cutoff) / clamp(alpha_step, 1e-4, 1.0) + 0.5, 0.0, 1.0);
        } else {
            alpha = 1.0;
        }
    } else if has_flag(MATERIAL_ALPHA_MASK) && alpha < cutoff {
        discard;
    }
    return encode_output(vec4<f32>(clamp(colour, vec3<f32>(0.0), vec3<f32>(1.0)), alpha));
}

// Phong: interpolate position and normal, light every fragment.

struct PhongVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) world_position: vec3<f32>,
    @location(1) world_normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(5) @interpolate(flat) object: u32,
}

@vertex
fn vs_phong(vertex: MeshVertex, @builtin(instance_index) instance: u32) -> PhongVarying {
    object_index = instance;
    let world = world_position_of(vertex.position);
    var out: PhongVarying;
    out.object = instance;
    out.clip = clip_of(world);
    out.world_position = world;
    out.world_normal = objects[object_index].normal_from_local * vertex.normal;
    out.uv = vertex.uv;
    return out;
}

@fragment
fn fs_phong(in: PhongVarying, @builtin(front_facing) front: bool) -> @location(0) FragmentOutput {
    object_index = in.object;
    // illuminate_split() re-normalises the interpolated normal.
    let normal = select(-in.world_normal, in.world_normal, front);
    let surface = surface_at(in.world_position, normal);
    if HAS_CLUSTERS {
        let cluster = cluster_of(in.clip.xy, in.world_position);
        return output(illuminate_clustered(surface, cluster), in.uv, in.clip.xy, in.world_position, normal);
    }
    return output(illuminate_split(surface), in.uv, in.clip.xy, in.world_position, normal);
}

// The terms for the side seen: pipelines that draw no back faces never read the back's, so
// the compiler drops them from the varyings.
fn front_or_back(front: bool, front_diffuse: vec3<f32>, front_specular: vec3<f32>, back_diffuse: vec3<f32>, back_specular: vec3<f32>) -> LightTerms {
    if BACK_FACES && !front {
        return LightTerms(back_diffuse, back_specular);
    }
    return LightTerms(front_diffuse, front_specular);
}

// Gouraud: light every vertex (both sides when two-sided), interpolate the colours.

struct GouraudVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) front_diffuse: vec3<f32>,
    @location(1) front_specular: vec3<f32>,
    @location(2) back_diffuse: vec3<f32>,
    @location(3) back_specular: vec3<f32>,
    @location(4) uv: vec2<f32>,
    @location(5) @interpolate(flat) object: u32,
    // For probed objects (the PROBED variants read them).
    @location(6) world_position: vec3<f32>,
    @location(7) world_normal: vec3<f32>,
}

@vertex
fn vs_gouraud(vertex: MeshVertex, @builtin(instance_index) instance: u32) -> GouraudVarying {
    object_index = instance;
    let world = world_position_of(vertex.position);
    let clip = clip_of(world);
    let normal = objects[object_index].normal_from_local * vertex.normal;
    let lit = light_both_sides(world, normal);
    var out: GouraudVarying;
    out.object = instance;
    out.clip = clip;
    out.front_diffuse = lit.front.diffuse;
    out.front_specular = lit.front.specular;
    out.back_diffuse = lit.back.diffuse;
    out.back_specular = lit.back.specular;
    out.uv = vertex.uv;
    out.world_position = world;
    out.world_normal = normal;
    return out;
}

@fragment
fn fs_gouraud(in: GouraudVarying, @builtin(front_facing) front: bool) -> @location(0) FragmentOutput {
    object_index = in.object;
    let normal = select(-in.world_normal, in.world_normal, front);
    return output(front_or_back(front, in.front_diffuse, in.front_specular, in.back_diffuse, in.back_specular), in.uv, in.clip.xy, in.world_position, normal);
}

// Flat: one colour per face, lit at its centroid with its geometric normal.

struct FlatVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) front_diffuse: vec3<f32>,
    @location(1) @interpolate(flat) front_specular: vec3<f32>,
    @location(2) @interpolate(flat) back_diffuse: vec3<f32>,
    @location(3) @interpolate(flat) back_specular: vec3<f32>,
    @location(4) uv: vec2<f32>,
    @location(5) @interpolate(flat) object: u32,
    // For probed objects (the PROBED variants read them): the face's normal, constant.
    @location(6) world_position: vec3<f32>,
    @location(7) @interpolate(flat) face_normal: vec3<f32>,
}

@vertex
fn vs_flat(vertex: FlatVertex, @builtin(instance_index) instance: u32) -> FlatVarying {
    object_index = instance;
    let world = world_position_of(vertex.position);
    let centroid = world_position_of(vertex.centroid);
    let normal = objects[object_index].normal_from_local * vertex.face_normal;
    let lit = light_both_sides(centroid, normal);
    var out: FlatVarying;
    out.object = instance;
    out.clip = clip_of(world);
    out.front_diffuse = lit.front.diffuse;
    out.front_specular = lit.front.specular;
    out.back_diffuse = lit.back.diffuse;
    out.back_specular = lit.back.specular;
    out.uv = vertex.uv;
    out.world_position = world;
    out.face_normal = normal;
    return out;
}

@fragment
fn fs_flat(in: FlatVarying, @builtin(front_facing) front: bool) -> @location(0) FragmentOutput {
    object_index = in.object;
    let normal = select(-in.face_normal, in.face_normal, front);
    return output(front_or_back(front, in.front_diffuse, in.front_specular, in.back_diffuse, in.back_specular), in.uv, in.clip.xy, in.world_position, normal);
}

// Unlit: the same geometry with a constant colour and no lighting, so that the benchmark can
// tell the cost of lighting from the cost of transforming and rasterising.

@vertex
fn vs_unlit(vertex: MeshVertex, @builtin(instance_index) instance: u32) -> @builtin(position) vec4<f32> {
    object_index = instance;
    return clip_of(world_position_of(vertex.position));
}

@fragment
fn fs_unlit() -> @location(0) FragmentOutput {
    return encode_output(vec4<f32>(0.5, 0.5, 0.5, 1.0));
}
