// The Phong illumination model on the GPU: mirrors lighting/mod.rs line for line, guards
// included (WGSL leaves pow(0, y) and normalize(0) undefined, so neither is ever called).

struct Surface {
    position: vec3<f32>,
    normal: vec3<f32>,
    to_viewer: vec3<f32>,
    ka: vec3<f32>,
    kd: vec3<f32>,
    ks: vec3<f32>,
    shininess: f32,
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

fn spot_factor(to_light: vec3<f32>, axis: vec3<f32>, cos_cutoff: f32, exponent: f32) -> f32 {
    let cos_angle = -dot(to_light, axis);
    if cos_angle >= cos_cutoff && cos_angle > 0.0 {
        return pow(min(cos_angle, 1.0), exponent);
    }
    return 0.0;
}

fn light_contribution(light: Light, surface: Surface) -> vec3<f32> {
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
            return vec3<f32>(0.0);
        }
        to_light = safe_normalize(offset);
        if light.kind == LIGHT_KIND_SPOT {
            f_dir = spot_factor(to_light, light.direction, light.cos_cutoff, light.exponent);
        }
        f_att = attenuation(light.attenuation, d);
    }
    let n_dot_l = dot(n, to_light);
    if n_dot_l <= 0.0 || f_dir <= 0.0 {
        return vec3<f32>(0.0);
    }
    let reflected = 2.0 * n_dot_l * n - to_light;
    let r_dot_v = dot(reflected, surface.to_viewer);
    var specular = 0.0;
    if r_dot_v > 0.0 {
        specular = pow(min(r_dot_v, 1.0), surface.shininess);
    }
    return light.intensity * (f_att * f_dir) * (surface.kd * n_dot_l + surface.ks * specular);
}

// The whole model over this frame's lights. Not clamped: the output stage clamps.
fn illuminate(surface: Surface) -> vec3<f32> {
    var colour = view.ambient.xyz * surface.ka;
    for (var i = 0u; i < min(view.light_count, MAX_LIGHTS); i += 1u) {
        colour += light_contribution(lights.items[i], surface);
    }
    return colour;
}
