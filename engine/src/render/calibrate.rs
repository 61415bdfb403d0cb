//! Calibration of auto shading: what each shading path costs on this adapter, measured by
//! drawing small scenes. An explicit call ([`Renderer::calibrate_auto_shading`]) that the
//! CLI and the viewer make, logged and timed, before the first auto frame: a render call never
//! calibrates by itself.

use bevy_ecs::prelude::*;
use glam::{DVec3, UVec2};

use crate::error::EngineError;
use crate::lighting::ShadingMode;
use crate::render::{FrameContent, FrameEnd, FrameRequest, OutputFormat, Renderer};
use crate::scene::{
    Attenuation, Camera, Material, Mesh, MeshStore, PointLight, Projection, Shading, Transform,
    new_world,
};
use crate::systems::ShadingCosts;

impl Renderer {
    /// Measures what each shading path costs on this adapter (the first time only, logged with
    /// how long it took) and puts the costs into `world`, where auto shading reads them.
    pub fn calibrate_auto_shading(
        &mut self,
        world: &mut World,
    ) -> Result<ShadingCosts, EngineError> {
        let costs = match self.shading_costs {
            Some(costs) => costs,
            None => {
                let started = std::time::Instant::now();
                let costs = measure_costs(self)?;
                self.calibration_time = started.elapsed();
                tracing::info!(
                    ?costs,
                    seconds = self.calibration_time.as_secs_f64(),
                    "auto shading: measured the cost of each path on this adapter"
                );
                self.shading_costs = Some(costs);
                costs
            }
        };
        // Inserted only when new to this world: a changed resource rebuilds the draw list.
        if world.get_resource::<ShadingCosts>() != Some(&costs) {
            world.insert_resource(costs);
        }
        Ok(costs)
    }
}

/// [`measure_costs_at_one_sample`] with one sample a pixel, whatever MSAA is set: the
/// per-sample work is the same for every path (and the unlit floor takes it out), so the
/// costs are the paths' own, the same whatever the viewer or `--msaa` asked for. The
/// renderer's settings come back as they were, also on an error.
fn measure_costs(renderer: &mut Renderer) -> Result<ShadingCosts, EngineError> {
    let saved = renderer.settings;
    renderer.settings.msaa_override = Some(crate::scene::Msaa::OFF);
    let costs = measure_costs_at_one_sample(renderer);
    renderer.settings = saved;
    costs
}

fn measure_costs_at_one_sample(renderer: &mut Renderer) -> Result<ShadingCosts, EngineError> {
    const LIGHTS: usize = 4;
    const SECTORS: u32 = 128;
    let per_point = LIGHTS as f64 + 1.0;
    let mut fastest_ns = |world: &mut World, size: UVec2, mode: Option<ShadingMode>| {
        let content = match mode {
            Some(_) => FrameContent::Lit,
            None => FrameContent::Unlit,
        };
        for mut camera in world.query::<&mut Camera>().iter_mut(world) {
            camera.shading = Shading::Fixed(mode.unwrap_or(ShadingMode::Phong));
        }
        let mut times = Vec::new();
        for frame in 0..7 {
            let request = FrameRequest::new(size, OutputFormat::Srgb8, FrameEnd::Waited);
            let timing = renderer
                .render_request(world, &request.showing(content))?
                .timing;
            if frame >= 2 {
                times.push(timing.total - timing.systems);
            }
        }
        // The fastest frame: scheduling noise only ever adds time.
        let fastest = times.iter().min().expect("frames were measured");
        Ok::<f64, EngineError>(fastest.as_secs_f64() * 1e9)
    };
    let mut costs = ShadingCosts {
        vertex_ns: [0.0; 3],
        fragment_ns: [0.0; 3],
    };
    let sphere = Mesh::uv_sphere(0.05, SECTORS, SECTORS / 2);
    let flat_vertices = 3.0 * sphere.triangle_count() as f64;
    let (mut dense, vertices) = calibration_world(sphere, LIGHTS);
    let dense_size = UVec2::new(64, 64);
    let (mut quad, _) = calibration_world(Mesh::plane(4.0, 1), LIGHTS);
    let quad_size = UVec2::new(640, 640);
    let quad_pixels = (quad_size.x * quad_size.y) as f64;
    let dense_floor = fastest_ns(&mut dense, dense_size, None)?;
    let quad_floor = fastest_ns(&mut quad, quad_size, None)?;
    for mode in ShadingMode::ALL {
        let i = mode.index();
        // Vertices and fragments shaded, times the light evaluations where that stage lights.
        let (vertex_work, fragment_work) = match mode {
            ShadingMode::Phong => (vertices as f64, quad_pixels * per_point),
            ShadingMode::Gouraud => (vertices as f64 * per_point, quad_pixels),
            ShadingMode::Flat => (flat_vertices * per_point, quad_pixels),
        };
        // A small positive floor keeps a noisy measurement from making a path free.
        let dense_ns = (fastest_ns(&mut dense, dense_size, Some(mode))? - dense_floor).max(1.0);
        let quad_ns = (fastest_ns(&mut quad, quad_size, Some(mode))? - quad_floor).max(1.0);
        costs.vertex_ns[i] = dense_ns / vertex_work;
        costs.fragment_ns[i] = quad_ns / fragment_work;
    }
    Ok(costs)
}

/// A calibration scene: `mesh` facing an orthographic camera that the quad fills, under
/// `lights` point lights. Returns the world and the mesh's vertex count.
fn calibration_world(mesh: Mesh, lights: usize) -> (World, usize) {
    let mut world = new_world();
    let vertices = mesh.positions.len();
    let handle = world.resource_mut::<MeshStore>().add(mesh);
    world.spawn((
        handle,
        Material::glossy(glam::Vec3::new(0.6, 0.5, 0.4)),
        Transform::IDENTITY,
    ));
    for i in 0..lights {
        let x = i as f64 - (lights as f64 - 1.0) / 2.0;
        world.spawn((
            PointLight {
                intensity: 0.5,
                attenuation: Attenuation::NONE,
                ..Default::default()
            },
            Transform::from_xyz(x, 2.0, 0.5),
        ));
    }
    world.spawn((
        Camera {
            projection: Projection::Orthographic {
                height: 3.9,
                near: 0.1,
                far: 10.0,
            },
            ..Default::default()
        },
        Transform::from_xyz(0.0, 5.0, 0.0).looking_at(DVec3::ZERO, DVec3::NEG_Z),
    ));
    (world, vertices)
}
