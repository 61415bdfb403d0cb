//! Multisample anti-aliasing: how many samples per pixel a scene's pictures take.
//!
//! Under MSAA the rasteriser tests coverage and depth at several sample positions per pixel
//! but runs the fragment shader once per pixel and triangle (at the pixel centre); the samples
//! are averaged (resolved) in linear colour. Edges get up to `samples + 1` levels of coverage
//! instead of two; interiors are shaded exactly as without it.

use bevy_ecs::prelude::*;

/// The sample counts the engine knows: 1 (off), 2, 4, 8. Which of them an adapter has is
/// asked of it ([`crate::render::GpuContext::msaa_counts`]).
pub const MSAA_COUNTS: [u32; 4] = [1, 2, 4, 8];

/// The scene's sample count per pixel. Absent, the renderer's default for its adapter
/// applies ([`crate::render::RenderSettings::default_msaa`]).
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct Msaa(u32);

impl Msaa {
    /// Off: one sample per pixel.
    pub const OFF: Msaa = Msaa(1);

    /// `samples` per pixel: one of [`MSAA_COUNTS`].
    pub fn new(samples: u32) -> Result<Self, String> {
        if MSAA_COUNTS.contains(&samples) {
            Ok(Self(samples))
        } else {
            Err(format!(
                "MSAA takes 1, 2, 4 or 8 samples per pixel, not {samples}"
            ))
        }
    }

    pub fn samples(self) -> u32 {
        self.0
    }

    /// The next count of `counts` after this one, wrapping (the viewer's key).
    pub fn next_of(self, counts: &[u32]) -> Msaa {
        let next = counts
            .iter()
            .copied()
            .find(|&c| c > self.0)
            .or_else(|| counts.first().copied())
            .unwrap_or(1);
        Msaa(next)
    }
}

impl std::str::FromStr for Msaa {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let samples = s
            .parse::<u32>()
            .map_err(|_| format!("MSAA takes 1, 2, 4 or 8 samples per pixel, not {s:?}"))?;
        Msaa::new(samples)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_known_counts_are_accepted() {
        for n in MSAA_COUNTS {
            assert_eq!(Msaa::new(n).unwrap().samples(), n);
        }
        for n in [0, 3, 5, 16] {
            assert!(Msaa::new(n).is_err(), "{n}");
        }
        assert!("x".parse::<Msaa>().is_err());
        assert_eq!("4".parse::<Msaa>(), Ok(Msaa(4)));
    }

    #[test]
    fn the_key_cycles_through_the_adapters_counts() {
        let counts = [1, 4];
        assert_eq!(Msaa::OFF.next_of(&counts), Msaa(4));
        assert_eq!(Msaa(4).next_of(&counts), Msaa(1));
        assert_eq!(Msaa(2).next_of(&counts), Msaa(4));
    }
}
