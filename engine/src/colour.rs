//! Colour encodings every stage shares: the sRGB transfer function (the output target and
//! colour textures are sRGB-encoded; lighting is linear) and relative luminance.

use glam::DVec3;

/// sRGB transfer function, encode: linear [0, 1] → encoded [0, 1].
pub fn linear_to_srgb(c: f64) -> f64 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.0031308 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// sRGB transfer function, decode: encoded [0, 1] → linear [0, 1].
pub fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Relative luminance of a linear RGB colour (Rec. 709 weights).
pub fn luminance(c: DVec3) -> f64 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Linear colours as an 8-bit sRGB image, rounded to nearest as the GPU's sRGB target does.
pub fn encode_srgb8(colours: &[DVec3], width: u32, height: u32) -> image::RgbaImage {
    let mut out = image::RgbaImage::new(width, height);
    for (p, c) in out.pixels_mut().zip(colours) {
        let e = |v: f64| (linear_to_srgb(v) * 255.0).round() as u8;
        *p = image::Rgba([e(c.x), e(c.y), e(c.z), 255]);
    }
    out
}

/// The linear colours of an 8-bit sRGB image.
pub fn decode_srgb8(image: &image::RgbaImage) -> Vec<DVec3> {
    image
        .pixels()
        .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) / 255.0)
        .map(|c| {
            DVec3::new(
                srgb_to_linear(c.x),
                srgb_to_linear(c.y),
                srgb_to_linear(c.z),
            )
        })
        .collect()
}
