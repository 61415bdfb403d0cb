//! An analytic reference: the exact surface shaded at each pixel's ray hit, with its exact
//! normal. It measures what tessellation costs each shading path, which the mesh reference
//! cannot (it shares the GPU's triangles).

use glam::{DMat4, DVec3, DVec4, UVec2};

use crate::error::EngineError;
use crate::reference::image::ReferenceImage;
use crate::reference::shading::ShadingContext;
use crate::scene::{ClearColour, Material, RenderTargetSize};
use crate::systems::run_pipeline;

/// A surface with a closed-form ray intersection.
#[derive(Clone, Copy, Debug)]
pub enum AnalyticShape {
    Sphere { center: DVec3, radius: f64 },
}

impl AnalyticShape {
    /// The nearest hit at t > 0 along `origin + t·direction`, with the unit normal there.
    fn intersect(&self, origin: DVec3, direction: DVec3) -> Option<(DVec3, DVec3)> {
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
                // The stable form of the smaller root.
                let t = if b > 0.0 { c / (-b - root) } else { -b - root };
                let t = if t > 0.0 { t } else { -b + root };
                (t > 0.0).then(|| {
                    let p = origin + d * t;
                    (p, (p - center) / radius)
                })
            }
        }
    }
}

/// Renders `shape` with `material` through the World's camera and lights, exactly.
pub fn render_analytic(
    world: &mut bevy_ecs::world::World,
    size: UVec2,
    shape: AnalyticShape,
    material: &Material,
) -> Result<ReferenceImage, EngineError> {
    world.insert_resource(RenderTargetSize(size));
    run_pipeline(world);
    let crate::systems::RenderView { camera, view, .. } = crate::systems::render_view(world)?;
    let context = ShadingContext::for_camera(world, &camera, &view);
    let clear = world.resource::<ClearColour>().0.as_dvec3();
    let world_from_clip: DMat4 = view.clip_from_world.inverse();
    let unproject = |x: f64, y: f64, depth: f64| {
        let p = world_from_clip * DVec4::new(x, y, depth, 1.0);
        p.truncate() / p.w
    };
    let mut image = ReferenceImage::blank(size, clear);
    for y in 0..size.y {
        for x in 0..size.x {
            let ndc_x = (x as f64 + 0.5) / size.x as f64 * 2.0 - 1.0;
            let ndc_y = 1.0 - (y as f64 + 0.5) / size.y as f64 * 2.0;
            let near = unproject(ndc_x, ndc_y, 1.0);
            let farther = unproject(ndc_x, ndc_y, 0.5);
            if let Some((p, normal)) = shape.intersect(near, farther - near) {
                let i = image.index(x, y);
                let lit = context.shade(p, normal, material);
                image.unclamped[i] = lit;
                image.colour[i] = lit.clamp(DVec3::ZERO, DVec3::ONE);
                image.object[i] = 0;
                let clip = view.clip_from_world * p.extend(1.0);
                image.depth[i] = clip.z / clip.w;
            }
        }
    }
    Ok(image)
}
