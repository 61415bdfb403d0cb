//! The f64 reference beside the GPU, and the error between them: the built-in default
//! scene rendered both ways to `gpu.png` and `reference.png`, and the error figures over the
//! interior (pixels whose neighbourhood shows one object) and the silhouette edges.
//!
//!     cargo run -p engine --example reference
//!
//! The reference is the oracle: the same draw list shaded in f64 on the CPU with exact
//! shadow rays (docs/ACCURACY.md says how far each shading path is from it).

use engine::metrics::Comparison;
use engine::render::Renderer;

/// Renders the default scene at `size` on the GPU and with the reference; returns both and
/// the comparison.
pub fn run(
    renderer: &mut Renderer,
    size: glam::UVec2,
) -> Result<(image::RgbaImage, image::RgbaImage, Comparison), engine::EngineError> {
    let mut world = engine::scenes::default_scene();
    let gpu = renderer.render(&mut world, size)?;
    let reference = engine::reference::render_reference(&mut world, size)?;
    let comparison = engine::metrics::compare(&gpu, &reference);
    Ok((gpu, reference.to_srgb8(), comparison))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut renderer = Renderer::new_headless()?;
    let (gpu, reference, comparison) = run(&mut renderer, glam::UVec2::new(320, 180))?;
    gpu.save("gpu.png")?;
    reference.save("reference.png")?;
    println!("GPU against the f64 reference: {comparison}");
    Ok(())
}
