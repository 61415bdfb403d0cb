// The window's final pass: the frame (or two frames compared) and the overlay on top.

struct Present {
    // 0: the frame; 1: split, `a` left of `split_x`, `b` right; 2: heat map of |a − b|.
    mode: u32,
    split_x: u32,
    // 1 when the surface is not sRGB: encode here.
    encode_srgb: u32,
    heat_gain: f32,
}

@group(0) @binding(0) var frame_a: texture_2d<f32>;
@group(0) @binding(1) var frame_b: texture_2d<f32>;
@group(0) @binding(2) var overlay: texture_2d<f32>;
@group(0) @binding(3) var<uniform> present: Present;

@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

fn heat(v: f32) -> vec3<f32> {
    // black → red → yellow → white
    let t = clamp(v, 0.0, 1.0) * 3.0;
    return clamp(vec3<f32>(t, t - 1.0, t - 2.0), vec3<f32>(0.0), vec3<f32>(1.0));
}

fn encode(c: vec3<f32>) -> vec3<f32> {
    let low = c * 12.92;
    let high = 1.055 * pow(max(c, vec3<f32>(1e-7)), vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(high, low, c <= vec3<f32>(0.0031308));
}

@fragment
fn fs_present(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<i32>(position.xy);
    let a = textureLoad(frame_a, p, 0).rgb;
    var colour = a;
    if present.mode == 1u {
        let b = textureLoad(frame_b, p, 0).rgb;
        colour = select(b, a, u32(p.x) < present.split_x);
        if abs(i32(present.split_x) - p.x) < 1 {
            colour = vec3<f32>(1.0);
        }
    } else if present.mode == 2u {
        let b = textureLoad(frame_b, p, 0).rgb;
        let d = abs(a - b);
        colour = heat(max(d.r, max(d.g, d.b)) * present.heat_gain);
    }
    let o = textureLoad(overlay, p, 0);
    colour = mix(colour, o.rgb, o.a);
    if present.encode_srgb != 0u {
        colour = encode(colour);
    }
    return vec4<f32>(colour, 1.0);
}
