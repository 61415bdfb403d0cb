//! An analytic reference: the exact surface shaded at each pixel's ray hit, with its exact
//! normal. It measures what tessellation costs each shading path, which the mesh reference
//! cannot (it shares the GPU's triangles).

use glam::{DMat4, DVec3, DVec4, UVec2};

use crate::error::EngineError;
use crate::reference::image::ReferenceImage;
use crate::reference::shading::ShadingContext;
use crate::reference::trace::{SceneRays, SurfacePoint};
use crate::scene::{ClearColour, Material, RenderTargetSize, TextureStore};
use crate::systems::run_pipeline;

pub use crate::reference::shape::AnalyticShape;

/// Renders `shape` with `material` through the World's camera and lights, exactly. Where the
/// material shows its surroundings (kr, kt), its rays meet the World's drawable meshes and
/// the shape itself (a ray inside a glass sphere leaves through its far side): leave a mesh
/// of the shape out of the World, or the rays meet that too.
pub fn render_analytic(
    world: &mut bevy_ecs::world::World,
    size: UVec2,
    shape: AnalyticShape,
    material: &Material,
) -> Result<ReferenceImage, EngineError> {
    world.insert_resource(RenderTargetSize(size));
    run_pipeline(world);
    let crate::systems::RenderView { camera, view, .. } = crate::systems::render_view(world)?;
    let mut context = ShadingContext::for_camera(world, &camera, &view);
    let clear = world.resource::<ClearColour>().0.as_dvec3();
    if material.shows_surroundings() {
        let mut rays = SceneRays::build(world);
        rays.add_shape(shape, *material);
        context.surroundings = Some(rays);
    }
    context.shadows = crate::reference::shadow::ShadowRays::of(world);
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
            if let Some((_, p, normal)) = shape.hit(near, farther - near) {
                let i = image.index(x, y);
                let mut lit = context.shade(p, normal, material);
                if let Some(rays) = &context.surroundings {
                    let to_viewer = context.to_viewer(p);
                    let textures = world.resource::<TextureStore>();
                    let point = SurfacePoint {
                        position: p,
                        normal,
                        geometric: normal,
                        surface: rays.last_shape(),
                    };
                    let lighting = context.lighting();
                    let [r, t] =
                        rays.surroundings(&lighting, textures, &point, to_viewer, material);
                    lit += r + t;
                }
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
