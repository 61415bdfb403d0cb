//! Shadow figures: how far a shown visibility is from the reference's exact one, with the
//! distance from each mismatched pixel to the exact shadow edge (a distance transform).

use crate::metrics::image_error::Masks;
use crate::reference::ReferenceImage;

/// How far the shown visibility of one light is from the exact one, over the pixels where it matters.
///
/// A pixel is classified lit when its visibility is ≥ 0.5. `acne` and `leaks` split the
/// mismatched pixels by the exact classification, so they add up to `mismatched`: with both
/// values in [0, 1], a difference over 0.5 with the shown value below the exact one means
/// exact ≥ 0.5 and shown < 0.5, and the other way round for a leak.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShadowFigures {
    /// Pixels compared (interior pixels where the light's unshadowed term is not negligible).
    pub pixels: usize,
    /// Share of them (0..1) whose shown visibility differs from the exact one (|shown − exact| > 0.5).
    pub mismatched: f64,
    /// Share that is exactly lit (exact ≥ 0.5) but shown shadowed (shown < 0.5): acne.
    pub acne: f64,
    /// Share that is exactly shadowed but shown lit: leaks and peter-panning.
    pub leaks: f64,
    /// The largest distance, in pixels, from a mismatched pixel to the exact shadow edge (0 when none mismatch).
    ///
    /// When pixels mismatch but the exact image has no edge at all, the image diagonal
    /// √(width² + height²): farther than any pixel can be from an edge, so that such a frame
    /// never reads as "wrong only near the edge".
    pub max_edge_distance: f64,
}

impl std::fmt::Display for ShadowFigures {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "shadow: {} px, {:.2}% wrong (acne {:.2}%, leaks {:.2}%), worst {:.1} px from the edge",
            self.pixels,
            self.mismatched * 100.0,
            self.acne * 100.0,
            self.leaks * 100.0,
            self.max_edge_distance,
        )
    }
}

/// The one-line summary the CLI's `--compare` prints (the [`ShadowFigures`] `Display`).
pub fn format_shadow_figures(figures: &ShadowFigures) -> String {
    figures.to_string()
}

/// The shadow figures of each of the frame's first four shadow-casting lights: the GPU's
/// visibility (`Renderer::render_visibility`) against the reference's exact visibility, over
/// the interior pixels where the reference says the light's term is not negligible. One entry
/// per shadow-casting light, in the order of the gathered lights (at most four); empty when
/// no light casts shadows.
pub fn shadow_comparison(
    shown: &[glam::Vec4],
    reference: &ReferenceImage,
) -> Result<Vec<ShadowFigures>, ShadowFiguresError> {
    if reference.visibility.is_empty() {
        return Ok(Vec::new());
    }
    let masks = Masks::from_reference(reference);
    let lights = (0..4)
        .take_while(|&k| {
            reference
                .visibility_compared
                .iter()
                .any(|c| c & (1 << k) != 0)
        })
        .count();
    (0..lights)
        .map(|k| {
            let exact: Vec<f64> = reference.visibility.iter().map(|v| v[k]).collect();
            let compared: Vec<bool> = (0..exact.len())
                .map(|i| masks.interior[i] && reference.visibility_compared[i] & (1 << k) != 0)
                .collect();
            let shown: Vec<f32> = shown.iter().map(|v| v[k]).collect();
            shadow_figures(&shown, &exact, &compared, reference.width, reference.height)
        })
        .collect()
}

/// [`shadow_comparison`] as lines for a log: one per shadow-casting light.
pub fn shadow_report(shown: &[glam::Vec4], reference: &ReferenceImage) -> Vec<String> {
    match shadow_comparison(shown, reference) {
        Ok(figures) => figures
            .iter()
            .enumerate()
            .map(|(k, f)| format!("shadow-casting light {k}: {f}"))
            .collect(),
        Err(e) => vec![format!("shadow figures unavailable: {e}")],
    }
}

/// Why [`shadow_figures`] cannot compare: its inputs do not describe one light in one image.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ShadowFiguresError {
    /// A buffer's length is not width × height: pass the buffers of one frame at one size.
    #[error("{buffer} holds {len} values, but a {width}x{height} image has {pixels}")]
    WrongLength {
        buffer: &'static str,
        len: usize,
        width: u32,
        height: u32,
        pixels: u64,
    },
    /// A compared pixel's exact visibility is NaN: the reference went wrong there, or the
    /// pixel should not be compared.
    #[error("the exact visibility of compared pixel {index} is NaN")]
    NanExact { index: usize },
}

/// `shown`, `exact`: per-pixel visibility S in [0, 1] of one light, row-major width×height; `compared`: which pixels count.
///
/// Both visibilities are clamped to [0, 1] first. A NaN shown value counts as mismatched
/// (as acne where the exact pixel is lit, as a leak where it is shadowed). The exact shadow
/// edge is the set of compared pixels whose classification differs from that of a compared
/// 4-neighbour; distances to it come from an exact Euclidean distance transform, linear in
/// the pixel count, however many pixels are wrong.
pub fn shadow_figures(
    shown: &[f32],
    exact: &[f64],
    compared: &[bool],
    width: u32,
    height: u32,
) -> Result<ShadowFigures, ShadowFiguresError> {
    let pixels = u64::from(width) * u64::from(height);
    for (buffer, len) in [
        ("shown", shown.len()),
        ("exact", exact.len()),
        ("compared", compared.len()),
    ] {
        if len as u64 != pixels {
            return Err(ShadowFiguresError::WrongLength {
                buffer,
                len,
                width,
                height,
                pixels,
            });
        }
    }
    if let Some(index) = (0..exact.len()).find(|&i| compared[i] && exact[i].is_nan()) {
        return Err(ShadowFiguresError::NanExact { index });
    }
    let mut mismatched = Vec::new();
    let (mut counted, mut acne) = (0usize, 0usize);
    for i in (0..exact.len()).filter(|&i| compared[i]) {
        counted += 1;
        let exact = exact[i].clamp(0.0, 1.0);
        let difference = (f64::from(shown[i].clamp(0.0, 1.0)) - exact).abs();
        if difference.is_nan() || difference > 0.5 {
            mismatched.push(i);
            acne += usize::from(exact >= 0.5);
        }
    }
    if counted == 0 {
        return Ok(ShadowFigures::default());
    }
    let share = |n: usize| n as f64 / counted as f64;
    let max_edge_distance = if mismatched.is_empty() {
        0.0
    } else {
        let edge = exact_shadow_edge(exact, width as usize, height as usize);
        match squared_distance_transform(&edge, width as usize, height as usize) {
            Some(squared) => mismatched
                .iter()
                .map(|&i| squared[i])
                .fold(0.0, f64::max)
                .sqrt(),
            None => f64::from(width).hypot(f64::from(height)),
        }
    };
    Ok(ShadowFigures {
        pixels: counted,
        mismatched: share(mismatched.len()),
        acne: share(acne),
        leaks: share(mismatched.len() - acne),
        max_edge_distance,
    })
}

/// Compared pixels whose exact classification (≥ 0.5) differs from a compared 4-neighbour's.
/// Pixels on the exact shadow edge: those whose exact classification differs from a 4-neighbour's,
/// among every pixel with an exact value (NaN: none), compared or not: the edge of a shadow
/// can lie where its pixels are left out of the counts (a terminator band).
fn exact_shadow_edge(exact: &[f64], width: usize, height: usize) -> Vec<bool> {
    let lit = |i: usize| exact[i] >= 0.5;
    let defined = |i: usize| !exact[i].is_nan();
    let mut edge = vec![false; exact.len()];
    for y in 0..height {
        for x in 0..width {
            let i = y * width + x;
            if !defined(i) {
                continue;
            }
            // Each pair once: with the right and the lower neighbour.
            let right = (x + 1 < width).then_some(i + 1);
            let below = (y + 1 < height).then_some(i + width);
            for j in [right, below].into_iter().flatten() {
                if defined(j) && lit(i) != lit(j) {
                    edge[i] = true;
                    edge[j] = true;
                }
            }
        }
    }
    edge
}

/// Squared Euclidean distance from every pixel centre to the nearest `sites` pixel, exact
/// (Felzenszwalb & Huttenlocher 2012: the 1D transform down each column, then along each
/// row); None when there is no site.
fn squared_distance_transform(sites: &[bool], width: usize, height: usize) -> Option<Vec<f64>> {
    if !sites.contains(&true) {
        return None;
    }
    let mut grid: Vec<f64> = sites
        .iter()
        .map(|&s| if s { 0.0 } else { f64::INFINITY })
        .collect();
    let mut envelope = LowerEnvelope::default();
    let mut column = vec![0.0; height];
    let mut transformed = vec![0.0; height.max(width)];
    for x in 0..width {
        for (y, c) in column.iter_mut().enumerate() {
            *c = grid[y * width + x];
        }
        envelope.transform(&column, &mut transformed[..height]);
        for (y, t) in transformed[..height].iter().enumerate() {
            grid[y * width + x] = *t;
        }
    }
    for row in grid.chunks_exact_mut(width) {
        envelope.transform(row, &mut transformed[..width]);
        row.copy_from_slice(&transformed[..width]);
    }
    Some(grid)
}

/// The 1D squared-distance transform's work space, kept across rows and columns.
#[derive(Default)]
struct LowerEnvelope {
    /// Where each parabola of the envelope has its vertex.
    roots: Vec<usize>,
    /// Where each parabola starts to be the lowest.
    starts: Vec<f64>,
}

impl LowerEnvelope {
    /// out[q] = min over p of (q − p)² + f[p], in linear time: the lower envelope of the
    /// parabolas rooted at every finite f[p] (infinite ones are no parabola at all).
    fn transform(&mut self, f: &[f64], out: &mut [f64]) {
        self.roots.clear();
        self.starts.clear();
        for (q, &fq) in f.iter().enumerate().filter(|(_, v)| v.is_finite()) {
            let qf = q as f64;
            // Drop the parabolas the new one hides from where they started being lowest.
            while let (Some(&p), Some(&start)) = (self.roots.last(), self.starts.last()) {
                let pf = p as f64;
                let crossing = ((fq + qf * qf) - (f[p] + pf * pf)) / (2.0 * (qf - pf));
                if crossing > start {
                    self.roots.push(q);
                    self.starts.push(crossing);
                    break;
                }
                self.roots.pop();
                self.starts.pop();
            }
            if self.roots.is_empty() {
                self.roots.push(q);
                self.starts.push(f64::NEG_INFINITY);
            }
        }
        if self.roots.is_empty() {
            out.fill(f64::INFINITY);
            return;
        }
        let mut k = 0;
        for (q, o) in out.iter_mut().enumerate() {
            while k + 1 < self.roots.len() && self.starts[k + 1] < q as f64 {
                k += 1;
            }
            let d = q as f64 - self.roots[k] as f64;
            *o = d * d + f[self.roots[k]];
        }
    }
}

#[cfg(test)]
mod shadow_tests {
    use super::*;
    use crate::random::SplitMix64;

    /// Exact: lit left of column `edge`; shown: lit left of `shown_edge`. Hard shadows (0 or 1).
    fn half_planes(width: u32, height: u32, edge: u32, shown_edge: u32) -> (Vec<f32>, Vec<f64>) {
        let (mut shown, mut exact) = (Vec::new(), Vec::new());
        for _ in 0..height {
            for x in 0..width {
                exact.push(if x < edge { 1.0 } else { 0.0 });
                shown.push(if x < shown_edge { 1.0 } else { 0.0 });
            }
        }
        (shown, exact)
    }

    #[test]
    fn shifted_half_plane_edge_gives_the_expected_shares_and_distance() {
        let (w, h) = (100, 40);
        let all = vec![true; (w * h) as usize];
        // The exact edge pixels are columns 49 and 50; shown lit up to column 52 leaks
        // columns 50, 51, 52, the farthest 2 px from the edge.
        let (shown, exact) = half_planes(w, h, 50, 53);
        let f = shadow_figures(&shown, &exact, &all, w, h).unwrap();
        assert_eq!(f.pixels, 4_000);
        assert!((f.mismatched - 0.03).abs() < 1e-12, "{f:?}");
        assert!((f.leaks - 0.03).abs() < 1e-12, "{f:?}");
        assert_eq!(f.acne, 0.0);
        assert_eq!(f.max_edge_distance, 2.0);
        // Shown lit only left of column 46: columns 46..=49 are acne, column 46 3 px away.
        let (shown, exact) = half_planes(w, h, 50, 46);
        let f = shadow_figures(&shown, &exact, &all, w, h).unwrap();
        assert!((f.acne - 0.04).abs() < 1e-12, "{f:?}");
        assert_eq!((f.leaks, f.max_edge_distance), (0.0, 3.0));
        assert_eq!(
            format_shadow_figures(&f),
            "shadow: 4000 px, 4.00% wrong (acne 4.00%, leaks 0.00%), worst 3.0 px from the edge"
        );
    }

    #[test]
    fn equal_visibilities_give_zeros() {
        let (w, h) = (31, 17);
        let (shown, exact) = half_planes(w, h, 12, 12);
        let f = shadow_figures(&shown, &exact, &vec![true; (w * h) as usize], w, h).unwrap();
        let expected = ShadowFigures {
            pixels: (w * h) as usize,
            ..Default::default()
        };
        assert_eq!(f, expected);
        let none = shadow_figures(&shown, &exact, &vec![false; (w * h) as usize], w, h).unwrap();
        assert_eq!(none, ShadowFigures::default());
    }

    #[test]
    fn acne_and_leaks_are_told_apart() {
        // Four pixels: lit shown dark (acne), dark shown lit (leak), and two soft differences
        // of at most 0.5 that are not mismatches.
        let exact = [1.0, 0.0, 0.6, 0.25];
        let shown = [0.2, 0.9, 0.3, 0.75];
        let f = shadow_figures(&shown, &exact, &[true; 4], 2, 2).unwrap();
        assert_eq!((f.mismatched, f.acne, f.leaks), (0.5, 0.25, 0.25));
        // Exact pixels 0 and 2 are lit, 1 and 3 not; every pixel is on the edge.
        assert_eq!(f.max_edge_distance, 0.0);
        // A NaN shown value is wrong whatever the exact one.
        let f = shadow_figures(&[f32::NAN, f32::NAN, 0.6, 0.25], &exact, &[true; 4], 2, 2).unwrap();
        assert_eq!((f.acne, f.leaks), (0.25, 0.25));
    }

    #[test]
    fn pixels_not_compared_are_ignored() {
        let (w, h) = (60, 10);
        // Exact lit left of column 30, shown lit everywhere: columns 30.. leak, but only
        // columns up to 39 are compared.
        let (shown, exact) = half_planes(w, h, 30, 60);
        let compared: Vec<bool> = (0..w * h).map(|i| i % w < 40).collect();
        let f = shadow_figures(&shown, &exact, &compared, w, h).unwrap();
        assert_eq!(f.pixels, 400);
        assert!((f.leaks - 0.25).abs() < 1e-12, "{f:?}");
        assert_eq!(f.max_edge_distance, 9.0);
        // Compared only right of the exact edge: the edge still counts where it is (among
        // the pixels with an exact value, compared or not), and a NaN exact value outside
        // the comparison is no error.
        let mut exact = exact;
        exact[0] = f64::NAN;
        let compared: Vec<bool> = (0..w * h).map(|i| i % w >= 30).collect();
        let f = shadow_figures(&shown, &exact, &compared, w, h).unwrap();
        assert_eq!((f.pixels, f.leaks), (300, 1.0));
        assert_eq!(f.max_edge_distance, 29.0);
        // No exact value left of it: no edge anywhere, so the distance is the diagonal.
        for (i, e) in exact.iter_mut().enumerate() {
            if i % (w as usize) < 30 {
                *e = f64::NAN;
            }
        }
        let f = shadow_figures(&shown, &exact, &compared, w, h).unwrap();
        assert_eq!(f.max_edge_distance, 3700f64.sqrt());
    }

    #[test]
    fn wrong_lengths_and_nan_exact_values_are_errors() {
        let (shown, exact) = half_planes(4, 3, 2, 2);
        let all = vec![true; 12];
        assert_eq!(
            shadow_figures(&shown[..11], &exact, &all, 4, 3),
            Err(ShadowFiguresError::WrongLength {
                buffer: "shown",
                len: 11,
                width: 4,
                height: 3,
                pixels: 12
            })
        );
        assert!(shadow_figures(&shown, &exact, &all[..3], 4, 3).is_err());
        assert!(shadow_figures(&shown, &exact, &all, 3, 4).is_ok());
        assert!(shadow_figures(&shown, &exact, &all, 5, 3).is_err());
        let mut nan = exact.clone();
        nan[7] = f64::NAN;
        assert_eq!(
            shadow_figures(&shown, &nan, &all, 4, 3),
            Err(ShadowFiguresError::NanExact { index: 7 })
        );
    }

    #[test]
    fn edge_distance_equals_brute_force_on_random_masks() {
        let mut random = SplitMix64(99);
        for case in 0..20 {
            let (w, h) = (1 + random.next_u64() % 40, 1 + random.next_u64() % 30);
            let n = (w * h) as usize;
            // Blobs of lit pixels, so that the edge is neither everywhere nor nowhere.
            let centres: Vec<(f64, f64, f64)> = (0..3)
                .map(|_| {
                    (
                        random.range(0.0, w as f64),
                        random.range(0.0, h as f64),
                        random.range(1.0, 12.0),
                    )
                })
                .collect();
            let exact: Vec<f64> = (0..n)
                .map(|i| {
                    let (x, y) = ((i as u64 % w) as f64, (i as u64 / w) as f64);
                    let inside = centres
                        .iter()
                        .any(|&(cx, cy, r)| (x - cx).hypot(y - cy) < r);
                    if inside { 1.0 } else { 0.0 }
                })
                .collect();
            let shown: Vec<f32> = exact
                .iter()
                .map(|&e| {
                    if random.next_f64() < 0.2 {
                        1.0 - e as f32
                    } else {
                        e as f32
                    }
                })
                .collect();
            let compared: Vec<bool> = (0..n).map(|_| random.next_f64() < 0.9).collect();
            let f = shadow_figures(&shown, &exact, &compared, w as u32, h as u32).unwrap();

            let edge = exact_shadow_edge(&exact, w as usize, h as usize);
            let position = |i: usize| ((i as u64 % w) as f64, (i as u64 / w) as f64);
            let wrong =
                (0..n).filter(|&i| compared[i] && (f64::from(shown[i]) - exact[i]).abs() > 0.5);
            let edges: Vec<usize> = (0..n).filter(|&i| edge[i]).collect();
            let expected = wrong
                .map(|i| {
                    let (x, y) = position(i);
                    edges
                        .iter()
                        .map(|&e| {
                            let (ex, ey) = position(e);
                            (x - ex).hypot(y - ey)
                        })
                        .fold(f64::INFINITY, f64::min)
                })
                .fold(0.0, f64::max);
            let expected = if expected.is_infinite() {
                (w as f64).hypot(h as f64)
            } else {
                expected
            };
            assert!(
                (f.max_edge_distance - expected).abs() < 1e-9,
                "case {case}: {f:?}, expected {expected}"
            );
        }
    }

    #[test]
    fn a_720p_frame_with_many_wrong_pixels_is_quick() {
        let (w, h) = (1280u32, 720u32);
        let n = (w * h) as usize;
        // One small lit disc, the rest shadowed and every other shadowed pixel shown lit.
        let exact: Vec<f64> = (0..n)
            .map(|i| {
                let (x, y) = ((i % 1280) as f64, (i / 1280) as f64);
                if (x - 100.0).hypot(y - 100.0) < 20.0 {
                    1.0
                } else {
                    0.0
                }
            })
            .collect();
        let shown: Vec<f32> = (0..n)
            .map(|i| if i % 2 == 0 { 1.0 } else { exact[i] as f32 })
            .collect();
        let start = std::time::Instant::now();
        let f = shadow_figures(&shown, &exact, &vec![true; n], w, h).unwrap();
        let elapsed = start.elapsed();
        assert!(f.leaks > 0.45, "{f:?}");
        // The farthest wrong pixel is by the corner opposite the disc: √(1179² + 619²) = 1331.6
        // from its centre, about 21 less from the pixels just outside its rim.
        assert!(
            f.max_edge_distance > 1305.0 && f.max_edge_distance < 1315.0,
            "{f:?}"
        );
        // Brute force would take minutes; linear time takes milliseconds even unoptimised.
        assert!(elapsed.as_secs_f64() < 2.0, "{elapsed:?}");
    }
}
