// The window's final pass: the frame (or two frames compared), then the overlay's box drawn
// again as a quad with the overlay over it. Pixels outside the box are the frame alone; pixels
// inside get exactly the colour a full-window overlay gave (the same mix, the same encode).

struct Present {
    // 0: the frame; 1: split, `a` left of `split_x`, `b` right; 2: heat map of |a − b|.
    mode: u32,
    split_x: u32,
    // 1 when the target is not sRGB: encode here.
    encode_srgb: u32,
    heat_gain: f32,
    // The overlay's box on the target, in pixels (min included, max excluded).
    overlay_min: vec2<u32>,
    overlay_max: vec2<u32>,
    target_size: vec2<u32>,
    _pad: vec2<u32>,
}

@group(0) @binding(0) var frame_a: texture_2d<f32>;
@group(0) @binding(1) var frame_b: texture_2d<f32>;
@group(0) @binding(2) var overlay: texture_2d<f32>;
@group(0) @binding(3) var<uniform> present: Present;

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    // 1 for the overlay's quad.
    @location(0) @interpolate(flat) with_overlay: u32,
}

// Instance 0: a triangle over the whole target (3 vertices). Instance 1: the overlay's box
// (6 vertices, two triangles).
@vertex
fn vs_present(@builtin(vertex_index) i: u32, @builtin(instance_index) instance: u32) -> VertexOut {
    var out: VertexOut;
    out.with_overlay = instance;
    if instance == 0u {
        let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
        out.position = vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
        return out;
    }
    // Corners 0 1 2, 2 1 3 of the box.
    var corners = array<vec2<u32>, 6>(
        vec2<u32>(0u, 0u), vec2<u32>(1u, 0u), vec2<u32>(0u, 1u),
        vec2<u32>(0u, 1u), vec2<u32>(1u, 0u), vec2<u32>(1u, 1u),
    );
    let corner = corners[i];
    let pixel = vec2<f32>(select(present.overlay_min, present.overlay_max, corner == vec2<u32>(1u)));
    let size = vec2<f32>(present.target_size);
    out.position = vec4<f32>(pixel.x / size.x * 2.0 - 1.0, 1.0 - pixel.y / size.y * 2.0, 0.0, 1.0);
    return out;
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
fn fs_present(in: VertexOut) -> @location(0) vec4<f32> {
    let p = vec2<i32>(in.position.xy);
    let a = textureLoad(frame_a, p, 0).rgb;
    var colour = a;
    if present.mode == COMPARE_SPLIT {
        let b = textureLoad(frame_b, p, 0).rgb;
        colour = select(b, a, u32(p.x) < present.split_x);
        if abs(i32(present.split_x) - p.x) < 1 {
            colour = vec3<f32>(1.0);
        }
    } else if present.mode == COMPARE_HEAT_MAP {
        let b = textureLoad(frame_b, p, 0).rgb;
        let d = abs(a - b);
        colour = heat(max(d.r, max(d.g, d.b)) * present.heat_gain);
    }
    if in.with_overlay == 1u {
        let o = textureLoad(overlay, p - vec2<i32>(present.overlay_min), 0);
        colour = mix(colour, o.rgb, o.a);
    }
    if present.encode_srgb != 0u {
        colour = encode(colour);
    }
    return vec4<f32>(colour, 1.0);
}

// The frame's bytes as they are, read and written through plain unorm views of the sRGB
// frame and window: no per-pixel decode and encode, which were most of the full-window pass
// on a CPU rasteriser (docs/PERFORMANCE.md, "The viewer against headless"). For the frame
// without comparison; the overlay's box is then drawn over it by fs_present.
@fragment
fn fs_copy(in: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(textureLoad(frame_a, vec2<i32>(in.position.xy), 0).rgb, 1.0);
}

// The overlay's box over a frame the renderer drew straight into the window's sRGB texture
// (Renderer::render_submit_into), blended by the fixed-function blend: this pass cannot read
// the texture it draws into. On an sRGB target the blend mixes in linear light, as fs_present's
// mix does, and the target encodes.
@fragment
fn fs_overlay(in: VertexOut) -> @location(0) vec4<f32> {
    return textureLoad(overlay, vec2<i32>(in.position.xy) - vec2<i32>(present.overlay_min), 0);
}
