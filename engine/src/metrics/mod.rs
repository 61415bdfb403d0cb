//! Error metrics: how far a rendered image is from the reference.
//!
//! Every figure is computed over the **interior**: pixels the reference covers whose 3×3
//! neighbourhood shows the same object. Pixels on a silhouette (where coverage depends on
//! sub-pixel snapping, which the GPU does and the reference does not) are counted apart as
//! **edge** pixels. A whole-image mean would hide a lost highlight behind the polygonal
//! silhouette's noise; the interior figures decide.
//!
//! The perceptual metric is FLIP (NVIDIA's, through the `nv-flip` crate), pooled as the mean
//! over the interior; it weighs differences the way a viewer at 67 pixels per degree sees them.

//!
//! Shadows have their own figures ([`shadow_figures`]): the visibility against the exact one;
//! mirrors and glass theirs ([`optics_figures`]): their pixels apart, against the exact rays.

mod image_error;
mod optics_figures;
mod shadow_figures;

pub use image_error::*;
pub use optics_figures::*;
pub use shadow_figures::*;
