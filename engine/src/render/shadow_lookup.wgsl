// Shadow lookups: S_j, the share of light j that reaches a point, read from its shadow maps.
// The reference traces the exact answer (reference/shadow.rs); docs/ACCURACY.md measures
// the two against each other. HAS_SHADOWS is false in variants for frames without shadows.

// Percentage-closer filtering: comparisons at `uv` and around it, one texel apart, each one a
// bilinear 2×2 hardware comparison; kept inside the map (`extent`: its size and the atlas's,
// in texels) so a tap at its edge does not read the next map's texels.
fn shadow_filtered(layer: u32, uv: vec2<f32>, depth: f32, kind: u32, extent: vec2<f32>) -> f32 {
    let texel = 1.0 / extent.y;
    let lo = vec2<f32>(0.5 * texel);
    let hi = vec2<f32>((extent.x - 0.5) * texel);
    if kind == SHADOW_FILTER_HARDWARE {
        return textureSampleCompareLevel(shadow_atlas, shadow_sampler, clamp(uv, lo, hi), layer, depth);
    }
    var radius = SHADOW_PCF3_RADIUS;
    if kind == SHADOW_FILTER_PCF5 {
        radius = SHADOW_PCF5_RADIUS;
    }
    var sum = 0.0;
    for (var dy = -radius; dy <= radius; dy += 1) {
        for (var dx = -radius; dx <= radius; dx += 1) {
            let at = clamp(uv + vec2<f32>(f32(dx), f32(dy)) * texel, lo, hi);
            sum += textureSampleCompareLevel(shadow_atlas, shadow_sampler, at, layer, depth);
        }
    }
    let side = f32(2 * radius + 1);
    return sum / (side * side);
}

// S at `position` (camera-relative) in one shadow view, the lookup moved off the surface
// along `normal` by the view's normal offset (in texels of the map there).
fn shadow_in_view(index: u32, position: vec3<f32>, normal: vec3<f32>, light_position: vec3<f32>) -> f32 {
    // Through a pointer: only the fields used are read (each a gather per fragment).
    let v = &shadow_views.items[min(index, MAX_SHADOW_VIEWS - 1u)];
    let info = (*v).info;
    if info.x == NO_SHADOW_LAYER {
        return 1.0;
    }
    let params = (*v).params;
    var texel = params.y;
    if info.z == 0u {
        texel *= length(position - light_position);
    }
    let p = position + safe_normalize(normal) * (params.z * texel);
    let clip = (*v).clip_from_camera_relative * vec4<f32>(p, 1.0);
    if clip.w <= 0.0 {
        return 1.0;
    }
    let ndc = clip.xyz / clip.w;
    let uv = vec2<f32>(ndc.x, -ndc.y) * 0.5 + 0.5;
    if any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0)) {
        return 1.0;
    }
    // Depth clamped: nearer the light than every caster is lit, beyond every caster compares
    // against the caster the texel holds.
    return shadow_filtered(info.x, uv * params.w, clamp(ndc.z, 0.0, 1.0), info.y, vec2<f32>(f32(info.w), view.shadow_atlas_size));
}

// S of light `light_index` at `position` with surface normal `normal` (camera-relative).
fn shadow_visibility(light_index: u32, position: vec3<f32>, normal: vec3<f32>) -> f32 {
    let light = &lights.items[min(light_index, MAX_LIGHTS - 1u)];
    let shadow_count = (*light).shadow_count;
    if shadow_count == 0u {
        return 1.0;
    }
    let shadow_first = (*light).shadow_first;
    let light_position = (*light).position;
    if (*light).kind == LIGHT_KIND_DIRECTIONAL {
        // The cascade the view depth falls in; over the last tenth of one, blended into the
        // next so that the change of texel size leaves no seam.
        let depth = dot(position, view.forward);
        var near = 0.0;
        for (var c = 0u; c < shadow_count; c += 1u) {
            let index = shadow_first + c;
            let far = shadow_views.items[min(index, MAX_SHADOW_VIEWS - 1u)].params.x;
            if depth <= far {
                let s = shadow_in_view(index, position, normal, light_position);
                let blend_start = far - CASCADE_BLEND * (far - near);
                if c + 1u < shadow_count && depth > blend_start {
                    let next = shadow_in_view(index + 1u, position, normal, light_position);
                    return mix(s, next, (depth - blend_start) / (far - blend_start));
                }
                return s;
            }
            near = far;
        }
        return 1.0;
    }
    var face = 0u;
    if shadow_count == 6u {
        // The cube face the point lies in: +X, −X, +Y, −Y, +Z, −Z (systems/shadows.rs).
        let d = position - light_position;
        let a = abs(d);
        if a.x >= a.y && a.x >= a.z {
            face = select(1u, 0u, d.x > 0.0);
        } else if a.y >= a.z {
            face = select(3u, 2u, d.y > 0.0);
        } else {
            face = select(5u, 4u, d.z > 0.0);
        }
    }
    return shadow_in_view(shadow_first + face, position, normal, light_position);
}

// Which cascade of directional light `light_index` a point reads (its shadow_count when it
// lies beyond the last): for the shadow debug view.
fn shadow_cascade(light_index: u32, position: vec3<f32>) -> u32 {
    let light = &lights.items[min(light_index, MAX_LIGHTS - 1u)];
    let depth = dot(position, view.forward);
    for (var c = 0u; c < (*light).shadow_count; c += 1u) {
        if depth <= shadow_views.items[min((*light).shadow_first + c, MAX_SHADOW_VIEWS - 1u)].params.x {
            return c;
        }
    }
    return (*light).shadow_count;
}
