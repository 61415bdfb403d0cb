// The Gouraud and flat paths for frames with shadows, and the visibility output. A lit colour
// interpolated across a triangle cannot carry a shadow edge that crosses it, so the object's
// first two shadow-casting lights (its shadow slots, ObjectRaw.flags.w) are lit per vertex
// apart from the rest, and their visibility is applied per fragment; further shadowed lights
// take their visibility at the vertex (docs/ACCURACY.md, "Shadows").

struct ShadowedVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) front_diffuse: vec3<f32>,
    @location(1) front_specular: vec3<f32>,
    @location(2) back_diffuse: vec3<f32>,
    @location(3) back_specular: vec3<f32>,
    @location(4) uv: vec2<f32>,
    @location(5) @interpolate(flat) object: u32,
    @location(6) world_position: vec3<f32>,
    @location(7) slot0_front_diffuse: vec3<f32>,
    @location(8) slot0_front_specular: vec3<f32>,
    @location(9) slot0_back_diffuse: vec3<f32>,
    @location(10) slot0_back_specular: vec3<f32>,
    @location(11) slot1_front_diffuse: vec3<f32>,
    @location(12) slot1_front_specular: vec3<f32>,
    @location(13) slot1_back_diffuse: vec3<f32>,
    @location(14) slot1_back_specular: vec3<f32>,
    // For probed objects (the PROBED variants read it).
    @location(15) world_normal: vec3<f32>,
}

// The flat path's copy: the lit terms constant over the face.
struct FlatShadowedVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) front_diffuse: vec3<f32>,
    @location(1) @interpolate(flat) front_specular: vec3<f32>,
    @location(2) @interpolate(flat) back_diffuse: vec3<f32>,
    @location(3) @interpolate(flat) back_specular: vec3<f32>,
    @location(4) uv: vec2<f32>,
    @location(5) @interpolate(flat) object: u32,
    @location(6) world_position: vec3<f32>,
    @location(7) @interpolate(flat) slot0_front_diffuse: vec3<f32>,
    @location(8) @interpolate(flat) slot0_front_specular: vec3<f32>,
    @location(9) @interpolate(flat) slot0_back_diffuse: vec3<f32>,
    @location(10) @interpolate(flat) slot0_back_specular: vec3<f32>,
    @location(11) @interpolate(flat) slot1_front_diffuse: vec3<f32>,
    @location(12) @interpolate(flat) slot1_front_specular: vec3<f32>,
    @location(13) @interpolate(flat) slot1_back_diffuse: vec3<f32>,
    @location(14) @interpolate(flat) slot1_back_specular: vec3<f32>,
    @location(15) @interpolate(flat) face_normal: vec3<f32>,
}

// Both sides' parts at a point: the back side only for two-sided materials.
struct SidedParts {
    front: LitParts,
    back: LitParts,
}

fn parts_both_sides(world_position: vec3<f32>, world_normal: vec3<f32>) -> SidedParts {
    let slots = objects[object_index].flags.w;
    let front = illuminate_parts(surface_at(world_position, world_normal), slots);
    var back = front;
    if BACK_FACES && has_flag(MATERIAL_TWO_SIDED) {
        back = illuminate_parts(surface_at(world_position, -world_normal), slots);
    }
    return SidedParts(front, back);
}

fn shadowed_varying(clip: vec4<f32>, world: vec3<f32>, normal: vec3<f32>, lit: SidedParts, uv: vec2<f32>, instance: u32) -> ShadowedVarying {
    return ShadowedVarying(
        clip,
        lit.front.base.diffuse, lit.front.base.specular,
        lit.back.base.diffuse, lit.back.base.specular,
        uv, instance, world,
        lit.front.slot0.diffuse, lit.front.slot0.specular,
        lit.back.slot0.diffuse, lit.back.slot0.specular,
        lit.front.slot1.diffuse, lit.front.slot1.specular,
        lit.back.slot1.diffuse, lit.back.slot1.specular,
        normal,
    );
}

@vertex
fn vs_gouraud_shadowed(vertex: MeshVertex, @builtin(instance_index) instance: u32) -> ShadowedVarying {
    object_index = instance;
    let world = world_position_of(vertex.position);
    let normal = objects[object_index].normal_from_local * vertex.normal;
    let lit = parts_both_sides(world, normal);
    let clip = clip_of(world);
    return shadowed_varying(clip, world, normal, lit, vertex.uv, instance);
}

@vertex
fn vs_flat_shadowed(vertex: FlatVertex, @builtin(instance_index) instance: u32) -> FlatShadowedVarying {
    object_index = instance;
    let world = world_position_of(vertex.position);
    let normal = objects[object_index].normal_from_local * vertex.face_normal;
    let lit = parts_both_sides(world_position_of(vertex.centroid), normal);
    let clip = clip_of(world);
    let v = shadowed_varying(clip, world, normal, lit, vertex.uv, instance);
    return FlatShadowedVarying(
        v.clip, v.front_diffuse, v.front_specular, v.back_diffuse, v.back_specular,
        v.uv, v.object, v.world_position,
        v.slot0_front_diffuse, v.slot0_front_specular, v.slot0_back_diffuse, v.slot0_back_specular,
        v.slot1_front_diffuse, v.slot1_front_specular, v.slot1_back_diffuse, v.slot1_back_specular,
        v.world_normal,
    );
}

// The triangle's own normal, toward the viewer: where the lookup steps off the surface.
fn geometric_normal(world_position: vec3<f32>) -> vec3<f32> {
    let n = cross(dpdx(world_position), dpdy(world_position));
    return select(-n, n, dot(n, to_viewer(world_position)) >= 0.0);
}

// The base terms plus each filled shadow slot's terms times its visibility here.
fn shade_slots(v: ShadowedVarying, front: bool) -> FragmentOutput {
    let n = geometric_normal(v.world_position);
    var diffuse = select(v.back_diffuse, v.front_diffuse, front);
    var specular = select(v.back_specular, v.front_specular, front);
    let slots = objects[object_index].flags.w;
    if (slots & 0xffffu) != NO_LIGHT {
        let s = shadow_visibility(slots & 0xffffu, v.world_position, n);
        diffuse += s * select(v.slot0_back_diffuse, v.slot0_front_diffuse, front);
        specular += s * select(v.slot0_back_specular, v.slot0_front_specular, front);
    }
    if (slots >> 16u) != NO_LIGHT {
        let s = shadow_visibility(slots >> 16u, v.world_position, n);
        diffuse += s * select(v.slot1_back_diffuse, v.slot1_front_diffuse, front);
        specular += s * select(v.slot1_back_specular, v.slot1_front_specular, front);
    }
    let seen = select(-v.world_normal, v.world_normal, front);
    return output(LightTerms(diffuse, specular), v.uv, v.clip.xy, v.world_position, seen);
}

@fragment
fn fs_gouraud_shadowed(in: ShadowedVarying, @builtin(front_facing) front: bool) -> @location(0) FragmentOutput {
    object_index = in.object;
    return shade_slots(in, front || !BACK_FACES);
}

@fragment
fn fs_flat_shadowed(in: FlatShadowedVarying, @builtin(front_facing) front: bool) -> @location(0) FragmentOutput {
    object_index = in.object;
    let v = ShadowedVarying(
        in.clip, in.front_diffuse, in.front_specular, in.back_diffuse, in.back_specular,
        in.uv, in.object, in.world_position,
        in.slot0_front_diffuse, in.slot0_front_specular, in.slot0_back_diffuse, in.slot0_back_specular,
        in.slot1_front_diffuse, in.slot1_front_specular, in.slot1_back_diffuse, in.slot1_back_specular,
        in.face_normal,
    );
    return shade_slots(v, front || !BACK_FACES);
}

// An alpha-tested (MASK) fragment below its cutoff is not drawn, as output() decides: the
// visibility output and the debug view show the surfaces the picture shows.
fn discard_if_cut_out(uv: vec2<f32>) {
    let texel = textureSample(material_texture, material_sampler, uv);
    let alpha = objects[object_index].kd_opacity.w * texel.a;
    if has_flag(MATERIAL_ALPHA_MASK) && alpha < bitcast<f32>(objects[object_index].flags.z) {
        discard;
    }
}

// The visibility output: S of the frame's first four shadow-casting lights (view.shadow_lights)
// at each pixel, one per channel, as the Phong path computes it: what the shadow figures of
// engine::metrics compare with the exact visibility the reference traces.
@fragment
fn fs_visibility(in: PhongVarying, @builtin(front_facing) front: bool) -> @location(0) FragmentOutput {
    object_index = in.object;
    discard_if_cut_out(in.uv);
    let normal = select(-in.world_normal, in.world_normal, front);
    var s = vec4<f32>(1.0);
    for (var k = 0u; k < VISIBILITY_LIGHTS; k += 1u) {
        let light = view.shadow_lights[k];
        if light != NO_LIGHT && receives_shadows() {
            s[k] = shadow_visibility(light, in.world_position, normal);
        }
    }
    return encode_output(s);
}

// The shadow debug view: the first shadow-casting light's S as grey, and for a directional
// light the cascade each pixel reads tinted (red, green, blue, yellow from the nearest):
// where the cascades reach and where one gives way to the next.
@fragment
fn fs_shadow_debug(in: PhongVarying, @builtin(front_facing) front: bool) -> @location(0) FragmentOutput {
    object_index = in.object;
    discard_if_cut_out(in.uv);
    let normal = select(-in.world_normal, in.world_normal, front);
    let light = view.shadow_lights[0];
    if light == NO_LIGHT {
        return encode_output(vec4<f32>(0.5, 0.5, 0.5, 1.0));
    }
    let s = shadow_visibility(light, in.world_position, normal);
    var tint = vec3<f32>(1.0);
    if lights.items[min(light, MAX_LIGHTS - 1u)].kind == LIGHT_KIND_DIRECTIONAL {
        let tints = array<vec3<f32>, 4>(
            vec3<f32>(1.0, 0.55, 0.55),
            vec3<f32>(0.55, 1.0, 0.55),
            vec3<f32>(0.55, 0.55, 1.0),
            vec3<f32>(1.0, 1.0, 0.5),
        );
        let c = shadow_cascade(light, in.world_position);
        if c < 4u {
            tint = tints[c];
        } else {
            tint = vec3<f32>(0.3);
        }
    }
    return encode_output(vec4<f32>(tint * (0.25 + 0.75 * s), 1.0));
}
