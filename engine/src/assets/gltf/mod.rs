//! glTF 2.0 import (`.gltf` with external or embedded buffers, and `.glb`) into the World.
//!
//! Buffers and images are loaded here rather than by the gltf crate's importer, so that every
//! declared size is checked against the bytes really there before anything is allocated or
//! read, and every accessor is checked against its buffer view. What the crate would panic on
//! is checked on the JSON first (`checks.rs`); files are read only when they are regular files,
//! and at most what their kind may hold ([`crate::limits`]). Vertex data that is not finite
//! (a NaN texture coordinate drew a black, transparent triangle on the GPU) is an error naming
//! the accessor and the vertex.
//!
//! Mapping rules (lossy ones are logged per import):
//! - **materials** (metallic-roughness PBR → Phong): kd = baseColor·(1 − metallic),
//!   ks = mix(0.04, baseColor, metallic) (the Fresnel F0 mix), ka = baseColor (ambient stands
//!   for light from everywhere, which a metal reflects in its own colour), and the shininess of
//!   the Blinn–Phong lobe closest to GGX of roughness r: n = 2/α² − 2 with α = r², clamped to
//!   [1, 10⁴]; the material uses Blinn–Phong. The baseColor texture modulates kd and ka.
//!   alphaMode BLEND: opacity = baseColor alpha (times the texture's); MASK: fragments under
//!   alphaCutoff are discarded; doubleSided → two-sided lighting, else back-face culling.
//! - **KHR_lights_punctual**: colour is linear; point and spot intensity (candela) is the
//!   engine intensity with inverse-square attenuation (a0 = a1 = 0, a2 = 1), which is glTF's
//!   own fall-off; directional intensity (lux) is the engine intensity. An absent range is
//!   infinite (the influence radius then culls). A spot's outer cone angle is θc, and αc is
//!   fitted so that cos^αc matches glTF's smooth inner-to-outer fall-off best in the largest
//!   error (logged).
//! - **cameras**: perspective yfov/znear/zfar (absent zfar: infinite reverse-Z);
//!   orthographic height = 2·ymag.
//!
//! The files: `checks` (what the gltf crate would panic on, checked on the JSON), `source`
//! (the file opened, its buffers and URIs), `meshes` (accessors into engine meshes), `import`
//! (nodes, materials, textures, lights and cameras into the World); this file holds the
//! public entry points.

use std::collections::HashMap;
use std::path::Path;

use bevy_ecs::prelude::*;
use glam::DVec3;

mod checks;
mod import;
mod meshes;
mod motion;
mod source;

pub use import::{ImportReport, fit_spot_exponent};

use crate::assets::AssetError;
use crate::limits::Budget;
use crate::scene::{
    Camera, DirectionalLight, Material, Mesh, PointLight, Projection, SpotLight, Transform,
};
use import::Importer;
use source::{Source, invalid};

/// The glTF mesh called `name` (or the first) from `file`, its primitives merged.
pub fn load_mesh(file: &Path, name: Option<&str>) -> Result<Mesh, AssetError> {
    load_mesh_limited(file, name, &mut Budget::default())
}

/// [`load_mesh`], spending from a scene's `budget`.
pub fn load_mesh_limited(
    file: &Path,
    name: Option<&str>,
    budget: &mut Budget,
) -> Result<Mesh, AssetError> {
    let source = Source::open(file)?;
    let mesh = match name {
        Some(name) => source
            .document
            .meshes()
            .find(|m| m.name() == Some(name))
            .ok_or_else(|| {
                let names: Vec<_> = source
                    .document
                    .meshes()
                    .filter_map(|m| m.name().map(str::to_string))
                    .collect();
                invalid(
                    file,
                    "meshes",
                    format!("no mesh named \"{name}\" (the file has {names:?})"),
                )
            })?,
        None => source
            .document
            .meshes()
            .next()
            .ok_or_else(|| invalid(file, "meshes", "the file has no mesh"))?,
    };
    source.merged_mesh(&mesh, budget)
}

/// Checks and parses `bytes` as a glTF or GLB file named `file`, without spawning anything:
/// every mesh primitive is read. For fuzzing and validation.
pub fn check_bytes(bytes: &[u8], file: &Path) -> Result<(), AssetError> {
    let source = Source::from_bytes(bytes, file)?;
    let mut budget = Budget::default();
    for mesh in source.document.meshes() {
        source.merged_mesh(&mesh, &mut budget)?;
    }
    Ok(())
}

/// Spawns the default scene of `file` into `world`, under `parent` when given. With
/// `material_override`, every primitive gets that material instead of its own.
pub fn import_into(
    world: &mut World,
    file: &Path,
    parent: Option<Entity>,
    material_override: Option<Material>,
) -> Result<ImportReport, AssetError> {
    import_limited(
        world,
        file,
        parent,
        material_override,
        &mut Budget::default(),
    )
}

/// [`import_into`], spending from a scene's `budget` (entities, vertices, textures).
pub fn import_limited(
    world: &mut World,
    file: &Path,
    parent: Option<Entity>,
    material_override: Option<Material>,
    budget: &mut Budget,
) -> Result<ImportReport, AssetError> {
    let source = Source::open(file)?;
    let mut importer = Importer {
        source: &source,
        report: ImportReport::default(),
        materials: Vec::new(),
        meshes: HashMap::new(),
        opaque_copies: HashMap::new(),
        budget,
        motion: Default::default(),
    };
    importer.import(world, parent, material_override)?;
    for warning in &importer.report.warnings {
        tracing::warn!(file = %file.display(), "glTF import: {warning}");
    }
    Ok(importer.report)
}

/// A World holding just the model in `file`; a camera framing it and a light are added when
/// the file has none, so that `game render model.glb` shows something.
pub fn load_world(file: &Path) -> Result<World, AssetError> {
    let mut world = crate::scene::new_world();
    import_into(&mut world, file, None, None)?;
    if world.query::<&Camera>().iter(&world).next().is_none() {
        crate::systems::run_pipeline(&mut world);
        let mut bounds = world.query::<&crate::scene::WorldBounds>();
        let (min, max) = bounds
            .iter(&world)
            .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), b| {
                (lo.min(b.aabb().min), hi.max(b.aabb().max))
            });
        let (center, radius) = if min.is_finite() {
            ((min + max) / 2.0, ((max - min).length() / 2.0).max(1e-3))
        } else {
            (DVec3::ZERO, 1.0)
        };
        let eye = center + DVec3::new(0.6, 0.5, 1.0).normalize() * radius * 2.8;
        world.spawn((
            Camera {
                projection: Projection::Perspective {
                    fov_y: 45f64.to_radians(),
                    near: radius * 0.01,
                    far: None,
                },
                ..Default::default()
            },
            Transform::from_translation(eye).looking_at(center, DVec3::Y),
        ));
        tracing::info!(file = %file.display(), "the model has no camera: added one framing it");
    }
    let has_light = world.query::<&PointLight>().iter(&world).next().is_some()
        || world.query::<&SpotLight>().iter(&world).next().is_some()
        || world
            .query::<&DirectionalLight>()
            .iter(&world)
            .next()
            .is_some();
    if !has_light {
        world.spawn((
            DirectionalLight::default(),
            Transform::IDENTITY.looking_at(DVec3::new(-0.5, -1.0, -0.7), DVec3::Y),
        ));
        tracing::info!(file = %file.display(), "the model has no light: added a directional light");
    }
    Ok(world)
}
