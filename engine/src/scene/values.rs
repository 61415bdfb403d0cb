//! Numbers in messages, as they were most likely written.

/// A number as it was most likely written: `1e39` rather than forty digits, `1e-300` rather
/// than three hundred zeros (for messages about values past f32's range).
pub fn written(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e16).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// [`written`] for an f32, in f32's own shortest digits (`3e38`, not `3.0000000054977558e38`).
pub fn written32(v: f32) -> String {
    let a = v.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e16).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}
