//! Surfaces with a closed-form ray intersection: what the analytic reference renders and what
//! the mirror and glass rays meet besides triangles.

use glam::DVec3;

/// A surface with a closed-form ray intersection.
#[derive(Clone, Copy, Debug)]
pub enum AnalyticShape {
    Sphere { center: DVec3, radius: f64 },
}

impl AnalyticShape {
    /// The nearest hit at t > 0 along `origin + t·direction` (t in units of the unit
    /// direction), with the point and the unit outward normal there.
    pub fn hit(&self, origin: DVec3, direction: DVec3) -> Option<(f64, DVec3, DVec3)> {
        self.hit_after(origin, direction, 0.0)
    }

    /// [`AnalyticShape::hit`] at t > `t_min`: a ray leaving the surface skips its own root
    /// at the origin.
    pub fn hit_after(
        &self,
        origin: DVec3,
        direction: DVec3,
        t_min: f64,
    ) -> Option<(f64, DVec3, DVec3)> {
        match *self {
            AnalyticShape::Sphere { center, radius } => {
                let d = direction.normalize();
                let oc = origin - center;
                let b = oc.dot(d);
                let c = oc.dot(oc) - radius * radius;
                let discriminant = b * b - c;
                if discriminant < 0.0 {
                    return None;
                }
                let root = discriminant.sqrt();
                // The roots, nearer first: moving away from the centre (b > 0) the far root in
                // the form without cancellation, c / (−b − root); the near one as the
                // renderer always took it (its rounding, ε·|b|, is far below a ray's start).
                let (near, far) = if b > 0.0 {
                    (-b - root, c / (-b - root))
                } else {
                    (-b - root, -b + root)
                };
                let t = if near > t_min { near } else { far };
                (t > t_min).then(|| {
                    let p = origin + d * t;
                    (t, p, (p - center) / radius)
                })
            }
        }
    }
}
