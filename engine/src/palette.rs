//! Colour harmony: palettes from a base hue after the classical schemes of the colour wheel,
//! for colouring materials. Hues are in degrees; colours come out in linear RGB, ready for
//! ka and kd (they are designed in sRGB, where the eye judges them, then decoded).

use glam::Vec3;

/// A harmony scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
pub enum Scheme {
    /// Neighbours on the wheel: base, ±30°.
    Analogous,
    /// One hue in several lightnesses.
    Monochromatic,
    /// Three hues 120° apart.
    Triadic,
    /// Four hues 90° apart (a square on the wheel).
    Tetradic,
    /// A calm analogous set and its complementary accent (base + 180°).
    Accent,
}

/// HSV (hue in degrees, saturation and value in [0, 1]) to sRGB-encoded RGB.
pub fn hsv_to_srgb(hue: f32, saturation: f32, value: f32) -> Vec3 {
    let h = hue.rem_euclid(360.0) / 60.0;
    let c = value * saturation;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    Vec3::new(r, g, b) + Vec3::splat(value - c)
}

fn srgb_to_linear(c: Vec3) -> Vec3 {
    let f = |v: f32| crate::colour::srgb_to_linear(v as f64) as f32;
    Vec3::new(f(c.x), f(c.y), f(c.z))
}

/// The hues (degrees) and (saturation, value) of each colour of a scheme.
pub fn scheme_hsv(base_hue: f32, scheme: Scheme) -> Vec<(f32, f32, f32)> {
    let h = base_hue;
    match scheme {
        Scheme::Analogous => vec![(h - 30.0, 0.7, 0.85), (h, 0.75, 0.9), (h + 30.0, 0.7, 0.85)],
        Scheme::Monochromatic => vec![
            (h, 0.8, 0.35),
            (h, 0.7, 0.6),
            (h, 0.55, 0.8),
            (h, 0.35, 0.95),
        ],
        Scheme::Triadic => vec![
            (h, 0.75, 0.9),
            (h + 120.0, 0.75, 0.9),
            (h + 240.0, 0.75, 0.9),
        ],
        Scheme::Tetradic => vec![
            (h, 0.7, 0.9),
            (h + 90.0, 0.7, 0.9),
            (h + 180.0, 0.7, 0.9),
            (h + 270.0, 0.7, 0.9),
        ],
        Scheme::Accent => vec![
            (h - 20.0, 0.35, 0.7),
            (h, 0.4, 0.75),
            (h + 20.0, 0.35, 0.7),
            (h + 180.0, 0.9, 0.95),
        ],
    }
    .into_iter()
    .map(|(hue, s, v)| (hue.rem_euclid(360.0), s, v))
    .collect()
}

/// The palette of `scheme` around `base_hue`, in linear RGB.
pub fn palette(base_hue: f32, scheme: Scheme) -> Vec<Vec3> {
    scheme_hsv(base_hue, scheme)
        .into_iter()
        .map(|(h, s, v)| srgb_to_linear(hsv_to_srgb(h, s, v)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hue_gap(a: f32, b: f32) -> f32 {
        let d = (a - b).rem_euclid(360.0);
        d.min(360.0 - d)
    }

    #[test]
    fn hsv_primaries_land_where_they_should() {
        assert_eq!(hsv_to_srgb(0.0, 1.0, 1.0), Vec3::new(1.0, 0.0, 0.0));
        assert_eq!(hsv_to_srgb(120.0, 1.0, 1.0), Vec3::new(0.0, 1.0, 0.0));
        assert_eq!(hsv_to_srgb(240.0, 1.0, 1.0), Vec3::new(0.0, 0.0, 1.0));
        assert_eq!(hsv_to_srgb(-120.0, 1.0, 1.0), Vec3::new(0.0, 0.0, 1.0));
        assert_eq!(hsv_to_srgb(77.0, 0.0, 0.5), Vec3::splat(0.5));
    }

    #[test]
    fn schemes_keep_their_geometry_on_the_wheel() {
        let hues = |s| scheme_hsv(350.0, s).iter().map(|c| c.0).collect::<Vec<_>>();
        let t = hues(Scheme::Triadic);
        assert!(
            hue_gap(t[0], t[1]) == 120.0
                && hue_gap(t[1], t[2]) == 120.0
                && hue_gap(t[2], t[0]) == 120.0
        );
        let q = hues(Scheme::Tetradic);
        assert!((0..4).all(|i| hue_gap(q[i], q[(i + 1) % 4]) == 90.0));
        let a = hues(Scheme::Analogous);
        assert!(hue_gap(a[0], a[1]) == 30.0 && hue_gap(a[1], a[2]) == 30.0);
        let m = scheme_hsv(200.0, Scheme::Monochromatic);
        assert!(m.iter().all(|c| c.0 == 200.0) && m.windows(2).all(|w| w[0].2 < w[1].2));
        let accent = hues(Scheme::Accent);
        assert_eq!(hue_gap(accent[1], accent[3]), 180.0);
        // Linear colours are valid material coefficients.
        for s in [
            Scheme::Analogous,
            Scheme::Monochromatic,
            Scheme::Triadic,
            Scheme::Tetradic,
            Scheme::Accent,
        ] {
            assert!(
                palette(123.0, s)
                    .iter()
                    .all(|c| c.min_element() >= 0.0 && c.max_element() <= 1.0)
            );
        }
    }
}
