// The Phong illumination model on the GPU: mirrors lighting/mod.rs line for line, guards
// included (WGSL leaves pow(0, y) and normalize(0) undefined, so neither is ever called).
// HAS_SPOT and HAS_WARN are false in variants built for scenes without such lights.

struct Surface {
    position: vec3<f32>,
    normal: vec3<f32>,
    to_viewer: vec3<f32>,
    ka: vec3<f32>,
    kd: vec3<f32>,
    ks: vec3<f32>,
    shininess: f32,
    blinn: bool,
}

// Diffuse (with ambient, in illuminate) and specular parts: a texture multiplies the first.
struct LightTerms {
    diffuse: vec3<f32>,
    specular: vec3<f32>,
}

fn safe_normalize(v: vec3<f32>) -> vec3<f32> {
    let len2 = dot(v, v);
    if len2 > NORMALIZE_MIN_LENGTH_SQUARED {
        return v / sqrt(len2);
    }
    return vec3<f32>(0.0);
}

fn attenuation(coefficients: vec3<f32>, d: f32) -> f32 {
    let denominator = coefficients.x + coefficients.y * d + coefficients.z * d * d;
    return 1.0 / max(denominator, MIN_ATTENUATION_DENOMINATOR);
}

fn cone_factor(to_light: vec3<f32>, axis: vec3<f32>, cos_cutoff: f32, exponent: f32) -> f32 {
    let cos_angle = -dot(to_light, axis);
    if cos_angle >= cos_cutoff && cos_angle > 0.0 {
        return pow(min(cos_angle, 1.0), exponent);
    }
    return 0.0;
}

fn inside_flaps(light: Light, point: vec3<f32>) -> bool {
    let offset = point - light.position;
    let up = cross(light.right, light.direction);
    let local = vec3<f32>(dot(offset, light.right), dot(offset, up), dot(offset, light.direction));
    return all(local >= light.flaps_min) && all(local <= light.flaps_max);
}

fn light_terms(light: Light, surface: Surface) -> LightTerms {
    let none = LightTerms(vec3<f32>(0.0), vec3<f32>(0.0));
    let n = safe_normalize(surface.normal);
    var to_light: vec3<f32>;
    var f_att = 1.0;
    var f_dir = 1.0;
    if light.kind == LIGHT_KIND_DIRECTIONAL {
        to_light = safe_normalize(-light.direction);
    } else {
        let offset = light.position - surface.position;
        let d = length(offset);
        if d > light.range {
            return none;
        }
        to_light = safe_normalize(offset);
        if HAS_SPOT && light.kind == LIGHT_KIND_SPOT {
            f_dir = cone_factor(to_light, light.direction, light.cos_cutoff, light.exponent);
        } else if HAS_WARN && light.kind == LIGHT_KIND_WARN {
            if inside_flaps(light, surface.position) {
                f_dir = cone_factor(to_light, light.direction, light.cos_cutoff, light.exponent);
            } else {
                f_dir = 0.0;
            }
        }
        f_att = attenuation(light.attenuation, d);
    }
    let n_dot_l = dot(n, to_light);
    if n_dot_l <= 0.0 || f_dir <= 0.0 {
        return none;
    }
    var highlight: f32;
    if surface.blinn {
        highlight = dot(n, safe_normalize(to_light + surface.to_viewer));
    } else {
        highlight = dot(2.0 * n_dot_l * n - to_light, surface.to_viewer);
    }
    var specular = 0.0;
    if highlight > 0.0 {
        specular = pow(min(highlight, 1.0), surface.shininess);
    }
    let strength = light.intensity * (f_att * f_dir);
    return LightTerms(strength * surface.kd * n_dot_l, strength * surface.ks * specular);
}

fn light_contribution(light: Light, surface: Surface) -> vec3<f32> {
    let terms = light_terms(light, surface);
    return terms.diffuse + terms.specular;
}

// Whitted's two directions and their weights (lighting/mod.rs, `bounce`, line for line).
struct Bounce {
    reflected: vec3<f32>,
    refracted: vec3<f32>,
    reflect_weight: f32,
    refract_weight: f32,
    entering: bool,
}

// Schlick's Fresnel reflectance from index n1 into n2 at incoming cosine cos_i.
fn schlick(cos_i: f32, n1: f32, n2: f32) -> f32 {
    let r0 = ((n1 - n2) / (n1 + n2)) * ((n1 - n2) / (n1 + n2));
    var cos_used = cos_i;
    if n1 > n2 {
        let eta = n1 / n2;
        let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
        if k < 0.0 {
            return 1.0;
        }
        cos_used = sqrt(k);
    }
    let m = clamp(1.0 - cos_used, 0.0, 1.0);
    return r0 + (1.0 - r0) * m * m * m * m * m;
}

fn bounce(normal: vec3<f32>, to_viewer: vec3<f32>, kr: f32, kt: f32, ior: f32, fresnel: bool) -> Bounce {
    var n = safe_normalize(normal);
    var cos_i = dot(n, to_viewer);
    let entering = cos_i >= 0.0;
    var n1 = 1.0;
    var n2 = ior;
    if !entering {
        n1 = ior;
        n2 = 1.0;
        n = -n;
        cos_i = -cos_i;
    }
    cos_i = min(cos_i, 1.0);
    let reflected = 2.0 * cos_i * n - to_viewer;
    let eta = n1 / n2;
    let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
    if k < 0.0 {
        return Bounce(reflected, vec3<f32>(0.0), kr + kt, 0.0, entering);
    }
    // The incoming ray travels along -V.
    let refracted = safe_normalize(-eta * to_viewer + (eta * cos_i - sqrt(k)) * n);
    var f = 0.0;
    if fresnel {
        f = schlick(cos_i, n1, n2);
    }
    return Bounce(reflected, refracted, kr + kt * f, kt * (1.0 - f), entering);
}

// The lit terms with up to two shadow-casting lights (the object's shadow slots) kept apart,
// for the Gouraud and flat paths to apply their visibility per fragment; every other light's
// visibility (HAS_SHADOWS) is applied here, at the point lit.
struct LitParts {
    base: LightTerms,
    slot0: LightTerms,
    slot1: LightTerms,
}

fn receives_shadows() -> bool {
    return (objects[object_index].flags.y & MATERIAL_NO_SHADOWS) == 0u;
}

fn add_light(parts: ptr<function, LitParts>, index: u32, surface: Surface, slots: u32) {
    var t = light_terms(lights.items[min(index, MAX_LIGHTS - 1u)], surface);
    if HAS_SHADOWS && receives_shadows() {
        if index == (slots & 0xffffu) {
            (*parts).slot0 = t;
            return;
        }
        if index == (slots >> 16u) {
            (*parts).slot1 = t;
            return;
        }
        if lights.items[min(index, MAX_LIGHTS - 1u)].shadow_count > 0u && any(t.diffuse + t.specular > vec3<f32>(0.0)) {
            let s = shadow_visibility(index, surface.position, surface.normal);
            t.diffuse *= s;
            t.specular *= s;
        }
    }
    (*parts).base.diffuse += t.diffuse;
    (*parts).base.specular += t.specular;
}

// How many lights the object's list holds (the frame's count with the ALL_LIGHTS bit).
fn object_light_count() -> u32 {
    let count = objects[object_index].flags.x;
    return select(min(count, MAX_LIGHTS_PER_OBJECT), min(count & ~ALL_LIGHTS, MAX_LIGHTS), (count & ALL_LIGHTS) != 0u);
}

// The whole model over the object's lights (or every light of the frame), the lights in
// `slots` apart. Not clamped.
fn illuminate_parts(surface: Surface, slots: u32) -> LitParts {
    let none = LightTerms(vec3<f32>(0.0), vec3<f32>(0.0));
    var parts = LitParts(LightTerms(view.ambient.xyz * surface.ka, vec3<f32>(0.0)), none, none);
    add_object_lights(&parts, surface, slots);
    return parts;
}

fn add_object_lights(parts: ptr<function, LitParts>, surface: Surface, slots: u32) {
    let count = objects[object_index].flags.x;
    // Every light: the count comes from the storage buffer, never from a uniform (lavapipe
    // recompiles a shader whose loop a uniform bounds at every bind; see ALL_LIGHTS).
    if (count & ALL_LIGHTS) != 0u {
        for (var i = 0u; i < min(count & ~ALL_LIGHTS, MAX_LIGHTS); i += 1u) {
            add_light(parts, i, surface, slots);
        }
    } else {
        for (var k = 0u; k < min(count, MAX_LIGHTS_PER_OBJECT); k += 1u) {
            add_light(parts, objects[object_index].lights[k], surface, slots);
        }
    }
}

// The light cluster of a fragment at pixel centre `pixel` and camera-relative `position`
// (render/clusters.rs, ClusterGrid::cluster_of, mirrors it).
fn cluster_of(pixel: vec2<f32>, position: vec3<f32>) -> u32 {
    let dims = view.cluster_dims;
    let tile = min(vec2<u32>(pixel / f32(dims.w)), dims.xy - vec2<u32>(1u));
    let depth = dot(position, view.forward);
    var slice = 0u;
    if depth >= view.cluster_depth.x {
        slice = 1u + u32(max(log(depth / view.cluster_depth.x) * view.cluster_depth.y, 0.0));
    }
    slice = min(slice, dims.z - 1u);
    return (slice * dims.y + tile.y) * dims.x + tile.x;
}

fn object_has_light(light: u32) -> bool {
    let word = objects[object_index].light_mask[light / 32u];
    return ((word >> (light % 32u)) & 1u) != 0u;
}

// illuminate_split for a fragment of `cluster`: its cluster's lights that are on its
// object's list, or the object's list where that is no longer; either way the lights with a
// non-zero term, in ascending order, so the sum is the unclustered one to the bit. One loop
// over whichever list is shorter, the index picked by select: llvmpipe runs both sides of a
// branch that differs between pixels, so two loops (one per list) cost both.
fn illuminate_clustered(surface: Surface, cluster: u32) -> LightTerms {
    let none = LightTerms(vec3<f32>(0.0), vec3<f32>(0.0));
    var parts = LitParts(LightTerms(view.ambient.xyz * surface.ka, vec3<f32>(0.0)), none, none);
    let first = clusters[2u * cluster];
    let in_cluster = clusters[2u * cluster + 1u];
    let every_light = (objects[object_index].flags.x & ALL_LIGHTS) != 0u;
    let listed = object_light_count();
    let by_cluster = in_cluster < listed;
    let n = select(listed, in_cluster, by_cluster);
    for (var k = 0u; k < n; k += 1u) {
        let j = min(k, MAX_LIGHTS_PER_OBJECT - 1u);
        let from_list = select(objects[object_index].lights[j], k, every_light);
        let light = select(from_list, clusters[first + k], by_cluster);
        if !by_cluster || object_has_light(light) {
            add_light(&parts, light, surface, NO_SHADOW_SLOTS);
        }
    }
    return parts.base;
}

// The whole model, every light's visibility applied at the point. Not clamped.
fn illuminate_split(surface: Surface) -> LightTerms {
    return illuminate_parts(surface, NO_SHADOW_SLOTS).base;
}
