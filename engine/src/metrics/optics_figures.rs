//! Mirrors and glass counted apart: the colour error of the pixels whose surface shows its
//! surroundings (kr or kt above 0), against the reference's exact rays, by kind; and how many
//! of them show the wrong object, by the GPU approximation's own lookup emulated in f64
//! ([`crate::reference::PixelOptics::seen`]).

use crate::colour::decode_srgb8;
use crate::metrics::image_error::{ErrorStats, Masks, stats};
use crate::reference::{OpticalKind, ReferenceImage};

/// One kind's figures: interior pixels of that kind only.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OpticsFigures {
    pub kind: OpticalKind,
    pub stats: ErrorStats,
    /// Of those pixels, the ones where the GPU's approximation (the planar reflection, the
    /// probe, or none) reads another object than the exact ray meets.
    pub wrong_object: usize,
}

/// The error of `test` on the reference's interior mirror pixels and glass pixels, for each
/// kind the picture shows; empty when the scene has neither.
pub fn optics_figures(test: &image::RgbaImage, reference: &ReferenceImage) -> Vec<OpticsFigures> {
    if reference.optics.is_empty() {
        return Vec::new();
    }
    let masks = Masks::from_reference(reference);
    let test = decode_srgb8(test);
    [OpticalKind::Mirror, OpticalKind::Glass]
        .into_iter()
        .filter_map(|kind| {
            let mask: Vec<bool> = (reference.optics.iter().zip(&masks.interior))
                .map(|(o, &interior)| interior && o.kind == kind)
                .collect();
            let stats = stats(&test, &reference.colour, &mask);
            let wrong_object = (reference.optics.iter().zip(&mask))
                .filter(|&(o, &m)| m && o.seen[0] != o.seen[1])
                .count();
            (stats.pixels > 0).then_some(OpticsFigures {
                kind,
                stats,
                wrong_object,
            })
        })
        .collect()
}

/// One line per kind, for `game render --compare`.
pub fn optics_report(test: &image::RgbaImage, reference: &ReferenceImage) -> Vec<String> {
    optics_figures(test, reference)
        .iter()
        .map(|f| {
            let s = &f.stats;
            format!(
                "{} pixels against the exact rays: {} interior px, mean {:.2} / p99 {:.1} / max {:.1} sRGB levels, {:.1}% over 2 levels; {} px ({:.1}%) show another object than the exact rays",
                match f.kind {
                    OpticalKind::Mirror => "mirror",
                    OpticalKind::Glass => "glass",
                    OpticalKind::Plain => "plain",
                },
                s.pixels,
                s.mean_srgb_levels,
                s.p99_srgb_levels,
                s.max_srgb_levels,
                s.fraction_over_2_levels * 100.0,
                f.wrong_object,
                100.0 * f.wrong_object as f64 / s.pixels.max(1) as f64
            )
        })
        .collect()
}
