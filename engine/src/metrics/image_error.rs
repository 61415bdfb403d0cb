//! Colour error against the reference over the interior and edge masks (see the module
//! above), and FLIP.

use glam::DVec3;

use crate::colour::{decode_srgb8, encode_srgb8, linear_to_srgb, luminance};
use crate::reference::{NO_OBJECT, ReferenceImage};

/// Which pixels count as interior, which as silhouette edge.
#[derive(Clone, Debug)]
pub struct Masks {
    pub interior: Vec<bool>,
    pub edge: Vec<bool>,
}

impl Masks {
    /// Interior: covered, and the 3×3 neighbourhood (inside the image) shows the same object.
    /// Edge: any other pixel whose neighbourhood holds more than one object (or none and one).
    pub fn from_reference(reference: &ReferenceImage) -> Self {
        let (w, h) = (reference.width as i64, reference.height as i64);
        let n = (w * h) as usize;
        let mut interior = vec![false; n];
        let mut edge = vec![false; n];
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                let me = reference.object[i];
                let mut uniform = true;
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let (nx, ny) = (x + dx, y + dy);
                        if nx >= 0
                            && ny >= 0
                            && nx < w
                            && ny < h
                            && reference.object[(ny * w + nx) as usize] != me
                        {
                            uniform = false;
                        }
                    }
                }
                interior[i] = uniform && me != NO_OBJECT;
                edge[i] = !uniform;
            }
        }
        Self { interior, edge }
    }

    /// Pixels interior in both: for comparing against a reference of other coverage.
    pub fn intersect(&self, other: &Masks) -> Masks {
        let and = |a: &[bool], b: &[bool]| a.iter().zip(b).map(|(x, y)| *x && *y).collect();
        let or = |a: &[bool], b: &[bool]| a.iter().zip(b).map(|(x, y)| *x || *y).collect();
        Masks {
            interior: and(&self.interior, &other.interior),
            edge: or(&self.edge, &other.edge),
        }
    }
}

/// Error figures over one set of pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorStats {
    pub pixels: usize,
    /// Root mean square error in linear RGB, over all channels.
    pub rmse_linear: f64,
    /// Largest absolute channel error in linear RGB.
    pub max_linear: f64,
    /// Peak signal-to-noise ratio in dB, linear RGB with peak 1 (infinite when equal).
    pub psnr: f64,
    /// Mean absolute channel error in 8-bit sRGB levels, against the unrounded reference.
    pub mean_srgb_levels: f64,
    /// Largest absolute channel error in 8-bit sRGB levels, against the unrounded reference.
    pub max_srgb_levels: f64,
    /// 99th percentile of each pixel's largest channel error, in sRGB levels.
    pub p99_srgb_levels: f64,
    /// Share of pixels whose largest channel error exceeds 2 sRGB levels.
    pub fraction_over_2_levels: f64,
    /// Index (y · width + x) of the pixel with the largest sRGB error, to look at.
    pub worst_index: usize,
}

/// A test image against the reference.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Comparison {
    pub interior: ErrorStats,
    pub edge: ErrorStats,
    /// Brightest interior pixel of the test against the brightest of the reference (luminance);
    /// well under 1 when a highlight is lost.
    pub peak_ratio: f64,
    /// Mean FLIP error over the interior, in [0, 1].
    pub flip_interior: f64,
    /// Mean FLIP error over the edge pixels, in [0, 1].
    pub flip_edge: f64,
}

impl std::fmt::Display for Comparison {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let i = &self.interior;
        write!(
            f,
            "interior {} px: rmse {:.2e} linear, max {:.2e} linear, mean {:.3} / max {:.2} / p99 {:.2} sRGB levels, \
             {:.3}% over 2 levels (worst at pixel {}), PSNR {:.1} dB; peak ratio {:.4}; FLIP {:.4}; \
             edge {} px: mean {:.2} / p99 {:.1} / max {:.1} sRGB levels, FLIP {:.4}",
            i.pixels,
            i.rmse_linear,
            i.max_linear,
            i.mean_srgb_levels,
            i.max_srgb_levels,
            i.p99_srgb_levels,
            i.fraction_over_2_levels * 100.0,
            i.worst_index,
            i.psnr,
            self.peak_ratio,
            self.flip_interior,
            self.edge.pixels,
            self.edge.mean_srgb_levels,
            self.edge.p99_srgb_levels,
            self.edge.max_srgb_levels,
            self.flip_edge,
        )
    }
}

pub(crate) fn stats(test: &[DVec3], reference: &[DVec3], mask: &[bool]) -> ErrorStats {
    let mut s = ErrorStats::default();
    let mut squared = 0.0;
    let mut sum_levels = 0.0;
    let mut worst_per_pixel = Vec::new();
    let mut worst_seen = -1.0;
    for (i, ((t, r), _)) in test
        .iter()
        .zip(reference)
        .zip(mask)
        .enumerate()
        .filter(|(_, (_, m))| **m)
    {
        s.pixels += 1;
        let mut worst = 0.0f64;
        for c in 0..3 {
            let d = (t[c] - r[c]).abs();
            squared += d * d;
            s.max_linear = s.max_linear.max(d);
            let levels = (linear_to_srgb(t[c]) - linear_to_srgb(r[c])).abs() * 255.0;
            sum_levels += levels;
            worst = worst.max(levels);
        }
        if worst > worst_seen {
            worst_seen = worst;
            s.worst_index = i;
        }
        worst_per_pixel.push(worst);
    }
    if s.pixels == 0 {
        return s;
    }
    let channels = 3.0 * s.pixels as f64;
    let mse = squared / channels;
    s.rmse_linear = mse.sqrt();
    s.psnr = if mse > 0.0 {
        -10.0 * mse.log10()
    } else {
        f64::INFINITY
    };
    s.mean_srgb_levels = sum_levels / channels;
    worst_per_pixel.sort_by(f64::total_cmp);
    s.max_srgb_levels = *worst_per_pixel.last().expect("not empty");
    s.p99_srgb_levels =
        worst_per_pixel[((worst_per_pixel.len() - 1) as f64 * 0.99).round() as usize];
    s.fraction_over_2_levels =
        worst_per_pixel.iter().filter(|w| **w > 2.0).count() as f64 / s.pixels as f64;
    s
}

/// Compares an 8-bit sRGB test image (what the GPU wrote) with the reference, over the
/// reference's own interior.
pub fn compare(test: &image::RgbaImage, reference: &ReferenceImage) -> Comparison {
    compare_masked(test, reference, &Masks::from_reference(reference))
}

/// Compares over the given masks (for example the interior that two references share).
pub fn compare_masked(
    test_srgb8: &image::RgbaImage,
    reference: &ReferenceImage,
    masks: &Masks,
) -> Comparison {
    compare_colours(&decode_srgb8(test_srgb8), test_srgb8, reference, masks)
}

/// Compares an 8-bit sRGB test image with the references: the interior against `reference`
/// (one sample per pixel, the interior's truth), the edge pixels against `supersampled` (the
/// same scene from [`crate::reference::render_reference_supersampled`], the edge's truth: a
/// pixel a silhouette crosses is the mean of what its area shows). Both masks are the
/// one-sample reference's.
pub fn compare_antialiased(
    test: &image::RgbaImage,
    reference: &ReferenceImage,
    supersampled: &ReferenceImage,
) -> Comparison {
    let masks = Masks::from_reference(reference);
    let mut comparison = compare_masked(test, reference, &masks);
    comparison.edge = stats(&decode_srgb8(test), &supersampled.colour, &masks.edge);
    comparison.flip_edge = masked_mean(&flip_map(test, &supersampled.to_srgb8()), &masks.edge);
    comparison
}

/// Compares linear colours (a float render target's, see
/// [`crate::render::Renderer::render_linear`]) with the reference, free of 8-bit rounding.
pub fn compare_linear(
    test: &[glam::Vec4],
    reference: &ReferenceImage,
    masks: &Masks,
) -> Comparison {
    let linear: Vec<DVec3> = test.iter().map(|c| c.truncate().as_dvec3()).collect();
    let srgb8 = encode_srgb8(&linear, reference.width, reference.height);
    compare_colours(&linear, &srgb8, reference, masks)
}

fn compare_colours(
    test: &[DVec3],
    test_srgb8: &image::RgbaImage,
    reference: &ReferenceImage,
    masks: &Masks,
) -> Comparison {
    assert_eq!(
        (test_srgb8.width(), test_srgb8.height()),
        (reference.width, reference.height),
        "test and reference differ in size"
    );
    let peak = |colours: &[DVec3]| {
        colours
            .iter()
            .zip(&masks.interior)
            .filter(|(_, m)| **m)
            .map(|(c, _)| luminance(*c))
            .fold(0.0f64, f64::max)
    };
    let reference_peak = peak(&reference.colour);
    let flip = flip_map(test_srgb8, &reference.to_srgb8());
    Comparison {
        interior: stats(test, &reference.colour, &masks.interior),
        edge: stats(test, &reference.colour, &masks.edge),
        peak_ratio: if reference_peak > 0.0 {
            peak(test) / reference_peak
        } else {
            1.0
        },
        flip_interior: masked_mean(&flip, &masks.interior),
        flip_edge: masked_mean(&flip, &masks.edge),
    }
}

/// Mean FLIP error over the masked pixels.
pub fn flip_mean(test: &image::RgbaImage, reference: &image::RgbaImage, mask: &[bool]) -> f64 {
    masked_mean(&flip_map(test, reference), mask)
}

/// FLIP's per-pixel error map of `test` against `reference`.
fn flip_map(test: &image::RgbaImage, reference: &image::RgbaImage) -> Vec<f32> {
    let rgb = |img: &image::RgbaImage| -> Vec<u8> {
        img.pixels().flat_map(|p| [p[0], p[1], p[2]]).collect()
    };
    let (w, h) = test.dimensions();
    nv_flip::flip(
        nv_flip::FlipImageRgb8::with_data(w, h, &rgb(reference)),
        nv_flip::FlipImageRgb8::with_data(w, h, &rgb(test)),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    )
    .to_vec()
}

/// The mean of `values` over the masked pixels (0 when none is).
fn masked_mean(values: &[f32], mask: &[bool]) -> f64 {
    let (sum, count) = values
        .iter()
        .zip(mask)
        .filter(|(_, m)| **m)
        .fold((0.0, 0usize), |(s, n), (e, _)| (s + *e as f64, n + 1));
    if count == 0 { 0.0 } else { sum / count as f64 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::srgb_to_linear;

    #[test]
    fn srgb_round_trips_and_matches_known_values() {
        assert!((linear_to_srgb(0.5) - 0.735_356_983).abs() < 1e-8);
        for i in 0..=255 {
            let c = i as f64 / 255.0;
            assert!((linear_to_srgb(srgb_to_linear(c)) - c).abs() < 1e-12);
        }
    }

    #[test]
    fn stats_measure_a_known_error() {
        let reference = vec![DVec3::splat(0.5); 4];
        let mut test = reference.clone();
        test[0].x += 0.1;
        let s = stats(&test, &reference, &[true; 4]);
        assert_eq!(s.pixels, 4);
        assert!((s.max_linear - 0.1).abs() < 1e-12);
        assert!((s.rmse_linear - (0.01f64 / 12.0).sqrt()).abs() < 1e-12);
        assert!((s.fraction_over_2_levels - 0.25).abs() < 1e-12);
        let masked = stats(&test, &reference, &[false, true, true, true]);
        assert_eq!(masked.max_linear, 0.0);
        assert_eq!(masked.psnr, f64::INFINITY);
    }
}
