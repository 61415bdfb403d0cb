//! The lighting lab's edits and the scene writer: every shipped scene, and a scene that sets
//! every field of the format, loaded, edited through the functions the viewer's panel and
//! scripts call, saved and loaded again, reads as the same document (every schema field) and
//! is the edited World, every component and resource of it (floats bit for bit); and a value
//! the loader refuses is refused by the edit, which then changes nothing.

#[path = "support/scratch.rs"]
mod scratch;

use std::any::TypeId;
use std::path::{Path, PathBuf};

use bevy_ecs::entity_disabling::DefaultQueryFilters;
use bevy_ecs::prelude::*;
use bevy_ecs::resource::IsResource;
use engine::assets::scene_file::edit::{self, Edit, LightParam, MaterialParam, ObjectParam};
use engine::assets::scene_file::{self, LightKindDef, SceneFile};
use engine::lighting::ShadingMode;
use engine::scene::Name;
use engine::scene::*;

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

fn shipped_scenes() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo("assets/scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    assert!(files.len() >= 5, "{files:?}");
    files
}

/// Every component and resource a loaded World holds, as Debug text: one line per entity in
/// spawn order (resources are entities too, each with `IsResource`, and are listed apart,
/// sorted). Rust's float Debug is the shortest text that round-trips, so equal text is equal
/// bits. Generic over what the loader sets: every component type on every entity is shown,
/// and a type `shown` does not know fails the comparison, so no component or resource can be
/// left out of it unnoticed.
fn summary(world: &mut World) -> Vec<String> {
    let mut entities: Vec<Entity> = world.iter_entities().map(|e| e.id()).collect();
    entities.sort_by_key(|e| e.index());
    let mut lines = Vec::new();
    let mut resources = Vec::new();
    for e in entities {
        let infos: Vec<(TypeId, String)> = world
            .inspect_entity(e)
            .expect("listed")
            .map(|(_, info)| {
                (
                    info.type_id().expect("a Rust type"),
                    info.name().to_string(),
                )
            })
            .collect();
        let mut parts: Vec<String> = infos
            .iter()
            .map(|(id, name)| {
                shown(world, e, *id).unwrap_or_else(|| {
                    panic!(
                        "entity {e} holds a component the comparison does not show ({name}): \
                         add its type to `shown`"
                    )
                })
            })
            .collect();
        // Archetypes list components in their own order; the values are what counts.
        parts.sort();
        if infos
            .iter()
            .any(|(id, _)| *id == TypeId::of::<IsResource>())
        {
            resources.push(parts.join(" "));
        } else {
            lines.push(format!("{e}: {}", parts.join(" ")));
        }
    }
    resources.sort();
    lines.extend(resources);
    lines
}

/// A component's or resource's value as Debug text, for every type a World built by the
/// loader holds; None for a type it does not know.
fn shown(world: &World, entity: Entity, id: TypeId) -> Option<String> {
    let r = world.entity(entity);
    macro_rules! debug {
        ($($t:ty),* $(,)?) => {$(
            if id == TypeId::of::<$t>() {
                return Some(format!("{:?}", r.get::<$t>()?));
            }
        )*};
    }
    debug!(
        // What the scene file sets.
        Name,
        Transform,
        ChildOf,
        Children,
        MeshHandle,
        Material,
        ShadingOverride,
        NotShadowCaster,
        NotShadowReceiver,
        PointLight,
        DirectionalLight,
        SpotLight,
        WarnLight,
        LightDisabled,
        LightShadowQuality,
        Camera,
        AmbientLight,
        ClearColour,
        LightCulling,
        ShadowSettings,
        Msaa,
        OpticsSettings,
        // What every World has (bevy's own) and what the stages compute, as the loader
        // leaves it (their defaults).
        DefaultQueryFilters,
        GlobalTransform,
        WorldBounds,
        ViewVisibility,
        ObjectLights,
        LightListRegion,
        CameraView,
        VisibleEntities,
        RenderTargetSize,
        GatheredLights,
        FrameChanges,
        DrawList,
        ShadowList,
        engine::scene::EnvironmentProbes,
        // What a model with motion brings.
        engine::scene::AnimationClips,
        engine::scene::AnimationPlayer,
        engine::scene::Deform,
        engine::scene::MorphWeights,
    );
    // The stores by their contents: each also has an id unique to its World.
    if id == TypeId::of::<MeshStore>() {
        let store = r.get::<MeshStore>()?;
        let meshes: Vec<_> = (0..store.len() as u32)
            .map(|i| store.get(MeshHandle(i)))
            .collect();
        return Some(format!("MeshStore({meshes:?})"));
    }
    if id == TypeId::of::<TextureStore>() {
        let store = r.get::<TextureStore>()?;
        // A texture's name is the path it was read from (a glTF image's: "PATH image N"),
        // which a file saved elsewhere spells differently: compared as the file it names.
        let textures: Vec<String> = (0..store.len() as u32)
            .filter_map(|i| store.get(TextureHandle(i)))
            .map(|t| {
                let (path, image) = t.name.split_once(" image ").unwrap_or((&t.name, ""));
                let file = std::fs::canonicalize(path).unwrap_or_else(|_| path.into());
                let debug = format!("{t:?}").replace(&format!("{:?}", t.name), "");
                format!("{} {image} {debug}", file.display())
            })
            .collect();
        return Some(format!("TextureStore({textures:?})"));
    }
    if id == TypeId::of::<scene_file::FileEntities>() {
        let mut file: Vec<_> = r.get::<scene_file::FileEntities>()?.0.iter().collect();
        file.sort();
        return Some(format!("FileEntities({file:?})"));
    }
    // The marker of a resource entity: it holds the resource's own id in this World.
    if id == TypeId::of::<IsResource>() {
        return Some("IsResource".into());
    }
    None
}

fn assert_same_world(a: &mut World, b: &mut World, what: &str) {
    let (a, b) = (summary(a), summary(b));
    assert_eq!(a.len(), b.len(), "{what}: entity counts differ");
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x, y, "{what}");
    }
}

/// Edits that touch every kind of value the panel edits, for whatever the scene has.
fn edits_for(scene: &SceneFile) -> Vec<Edit> {
    let mut edits = vec![Edit::Ambient([0.07, 0.1 / 3.0, 0.3])];
    for (key, _) in scene.materials.iter().take(2) {
        let name = key.clone();
        edits.extend([
            Edit::Material {
                name: name.clone(),
                param: MaterialParam::Kd([0.9, 0.123456789, 1.0 / 7.0]),
            },
            Edit::Material {
                name: name.clone(),
                param: MaterialParam::Shininess(200.0),
            },
            Edit::Material {
                name: name.clone(),
                param: MaterialParam::TwoSided(true),
            },
        ]);
        if scene.settings.specular.is_none() {
            edits.push(Edit::Material {
                name,
                param: MaterialParam::Specular(SpecularModel::BlinnPhong),
            });
        }
    }
    for def in &scene.entities {
        let name = def.name.clone();
        if def.mesh.is_some() {
            edits.extend([
                Edit::Object {
                    name: name.clone(),
                    param: ObjectParam::Translation([0.1, 0.2, -0.3]),
                },
                Edit::Object {
                    name: name.clone(),
                    param: ObjectParam::RotationDegrees([10.0, 20.5, 1.0 / 3.0]),
                },
                Edit::Object {
                    name: name.clone(),
                    param: ObjectParam::Shading(Some(ShadingMode::Gouraud)),
                },
            ]);
        }
        if def.model.as_ref().is_some_and(|m| m.animation.is_some()) {
            use engine::assets::scene_file::edit::AnimationParam;
            let animation = |p| Edit::Object {
                name: name.clone(),
                param: ObjectParam::Animation(p),
            };
            edits.extend([
                animation(AnimationParam::Clip("Wave".into())),
                animation(AnimationParam::Time(0.75)),
                animation(AnimationParam::Speed(0.5)),
                animation(AnimationParam::Playing(true)),
            ]);
        }
        let light = |param| Edit::Light {
            name: name.clone(),
            param,
        };
        match def.light.as_ref().map(|l| &l.kind) {
            Some(LightKindDef::Directional) => {
                edits.extend([
                    light(LightParam::Colour([1.0, 0.9, 0.8])),
                    light(LightParam::Shadows(true)),
                ]);
            }
            Some(LightKindDef::Point { .. }) => {
                edits.extend([
                    light(LightParam::Intensity(2.5)),
                    light(LightParam::Attenuation(2, 0.01)),
                    light(LightParam::Range(Some(30.0))),
                    light(LightParam::Enabled(false)),
                ]);
            }
            Some(LightKindDef::Spot { .. }) => {
                edits.extend([
                    light(LightParam::ConeDegrees(Some(25.0))),
                    light(LightParam::Exponent(8.0)),
                    light(LightParam::Attenuation(1, 0.3)),
                ]);
            }
            Some(LightKindDef::Warn { .. }) => {
                edits.extend([
                    light(LightParam::Concentration(12.0)),
                    light(LightParam::ConeDegrees(Some(60.0))),
                    light(LightParam::Flap {
                        axis: 0,
                        max: true,
                        value: Some(3.0),
                    }),
                ]);
            }
            None => {}
        }
    }
    edits
}

/// A scene that sets every field of the format to something other than its default (the
/// writer rightly leaves a default out), so that a writer dropping any one field writes a file
/// that reads differently.
const EVERY_FIELD: &str = r#"(
    settings: (shading: Gouraud, specular: Some(BlinnPhong), clear_colour: (0.1, 0.2, 0.3),
        light_culling: false, auto_shading: Some(0.01), gltf_light_shadows: true, msaa: 4,
        shadows: (map_size: 512, cascades: 2, cascade_split: 0.7, filter: Pcf5, depth_bias: 1,
            slope_bias: 3, normal_bias: 0.5),
        optics: (depth: 7, probe_size: 64, probe_bounces: 3, room: Some(((-4, 0, -4), (4, 3, 4))))),
    ambient: (0.2, 0.1, 0.05),
    textures: { "checker": (path: "../models/checker.png", address: Clamp) },
    materials: {
        "matte": Matte((0.5, 0.4, 0.3)),
        "glossy": Glossy((0.2, 0.3, 0.4)),
        "mirror": MirrorLike((0.9, 0.9, 0.8)),
        "glass": Transparent(colour: (0.7, 0.8, 0.9), opacity: 0.4),
        "paint": Phong(ka: (0.1, 0.2, 0.3), kd: (0.4, 0.5, 0.6), ks: (0.7, 0.8, 0.9), shininess: 40,
            opacity: 0.8, specular: BlinnPhong, two_sided: true, texture: Some("checker")),
        "chrome": Phong(ka: (0, 0, 0), kd: (0.05, 0.05, 0.05), ks: (0.2, 0.2, 0.2), shininess: 300,
            kr: 0.6, kt: 0.1, ior: 1.33, fresnel: true),
    },
    meshes: {
        "floor": Plane(size: 12, subdivisions: 4),
        "box": Cube(size: 1),
        "ball": Sphere(radius: 0.5, sectors: 16, stacks: 8),
        "duck": Gltf(path: "../models/hierarchy.glb", mesh: Some("big")),
    },
    entities: [
        (name: "floor", mesh: Some("floor"), material: Some("matte"), shading: Some(Flat),
            casts_shadows: false, receives_shadows: false),
        (name: "ball", parent: Some("floor"), mesh: Some("ball"), material: Some("paint"),
            transform: (translation: (1, 2, 3), rotation: (10, 20, 30), scale: (2, 1, 0.5))),
        (name: "glass", mesh: Some("box"), material: Some("glass")),
        (name: "mirror", mesh: Some("box"), material: Some("mirror")),
        (name: "duck", mesh: Some("duck"), material: Some("glossy")),
        (name: "lamp", light: Some(Point(colour: (1, 0.9, 0.8), intensity: 2,
            attenuation: (1, 0.1, 0.01), range: Some(20), shadows: true, enabled: false,
            shadow: Some((map_size: 256)))), transform: (translation: (0, 4, 0))),
        (name: "sun", light: Some(Directional(colour: (0.9, 0.9, 1), intensity: 0.5,
            shadows: true, shadow: Some((cascades: 3, filter: Pcf3)))),
            transform: (look_at: Some((0, -1, -0.5)))),
        (name: "spot", light: Some(Spot(colour: (1, 0.5, 0.2), intensity: 3,
            attenuation: (1, 0, 0.1), range: Some(15), cone_degrees: 30, exponent: Some(4),
            shadows: true)), transform: (translation: (0, 5, 0), look_at: Some((0, 0, 1)))),
        (name: "warn", light: Some(Warn(intensity: 4, attenuation: (1, 0.2, 0), range: Some(12),
            concentration: 8, flaps: (x: (Some(-1), Some(1)), y: (Some(-2), None), z: (None, Some(5))),
            cone_degrees: Some(40))), transform: (translation: (2, 3, 0), look_at: Some((0, 0, 1)))),
        (name: "camera", camera: Some((projection: Perspective(fov_y_degrees: 50, near: 0.1,
            far: Some(100)), shading: Some(Phong))),
            transform: (translation: (0, 3, 8), look_at: Some((0, 0, 0)))),
        (name: "top", camera: Some((projection: Orthographic(height: 10, near: 0.1, far: 50),
            active: false)), transform: (translation: (0, 20, 20), look_at: Some((0, 0, 0)))),
        (name: "model", model: Some((path: "../models/lights_camera.gltf", material: Some("matte"))),
            receives_shadows: false),
        (name: "arm", model: Some((path: "../models/animated_arm.gltf", animation: Some((
            clip: "Wave", speed: Some(0.5), mode: Some(Once), start: Some(0.25), playing: Some(false),
            blend: Some((clip: "Bend", weight: 0.5, start: Some(1), fade: Some(2)))))))),
    ],
)"#;

/// The writer writes every field: the saved text reads back as the same document (every field
/// of the schema compared) and loads as the same World (every component and resource).
/// Dropping any field from the writer (`#[serde(skip)]` on `Settings::msaa`, say) fails it.
#[test]
fn a_scene_with_every_field_set_saves_and_loads_as_itself() {
    let path = repo("assets/scenes/every_field.ron");
    let (mut world, scene) = scene_file::load_document_str(EVERY_FIELD, &path).unwrap();
    let text = scene_file::scene_to_ron(&scene).unwrap();
    let (mut again, reread) = scene_file::load_document_str(&text, &path)
        .unwrap_or_else(|e| panic!("the saved text does not load: {e}\n{text}"));
    assert_eq!(reread, scene, "the saved text reads differently:\n{text}");
    assert_same_world(&mut world, &mut again, "every field");
    assert!(world.contains_resource::<Msaa>(), "the fixture sets msaa");
    assert_eq!(
        world.resource::<OpticsSettings>().depth,
        7,
        "the fixture sets optics"
    );
    let optics = *world.resource::<OpticsSettings>();
    assert_eq!(optics.probe_size, 64, "the fixture sets the probe size");
    assert_eq!(
        optics.probe_bounces, 3,
        "the fixture sets the probe bounces"
    );
    assert_eq!(
        optics.room.map(|r| (r.min.to_array(), r.max.to_array())),
        Some(([-4.0, 0.0, -4.0], [4.0, 3.0, 4.0])),
        "the fixture sets the room"
    );
    assert!(
        text.contains("kr: 0.6") && text.contains("ior: 1.33") && text.contains("fresnel: true")
    );
}

#[test]
fn every_shipped_scene_saved_unedited_loads_as_the_same_world() {
    for path in shipped_scenes() {
        let (mut world, scene) = scene_file::load_document(&path).unwrap();
        // Saved beside the original so that relative paths (textures, glTF) still resolve.
        let text = scene_file::scene_to_ron(&scene).unwrap();
        let (mut again, reread) = scene_file::load_document_str(&text, &path).unwrap_or_else(|e| {
            panic!(
                "{}: the saved text does not load: {e}\n{text}",
                path.display()
            )
        });
        assert_eq!(reread, scene, "{}: reads differently", path.display());
        assert_same_world(&mut world, &mut again, &path.display().to_string());
    }
}

#[test]
fn every_shipped_scene_edited_saved_and_loaded_is_the_edited_world() {
    let dir = scratch::test_dir();
    for path in shipped_scenes() {
        let (mut world, mut scene) = scene_file::load_document(&path).unwrap();
        let before = summary(&mut world);
        let edits = edits_for(&scene);
        assert!(edits.len() > 3, "{}: too few edits", path.display());
        for edit in &edits {
            edit::apply(&mut world, &mut scene, edit)
                .unwrap_or_else(|e| panic!("{}: {edit:?}: {e}", path.display()));
        }
        assert_ne!(
            before,
            summary(&mut world),
            "{}: the edits changed nothing",
            path.display()
        );
        // Written to another folder: its relative paths (textures, glTF) rewritten from there.
        let saved = dir.join(path.file_name().unwrap());
        scene_file::save_as(&scene, &path, &saved).unwrap();
        let text = std::fs::read_to_string(&saved).unwrap();
        let (mut again, reread) = scene_file::load_document(&saved).unwrap_or_else(|e| {
            panic!("{}: saved file does not load: {e}\n{text}", saved.display())
        });
        assert_eq!(
            reread,
            scene_file::rebased(&scene, &path, &saved),
            "{}: reads differently",
            saved.display()
        );
        assert_same_world(&mut world, &mut again, &saved.display().to_string());
    }
}

#[test]
fn f32_values_are_written_in_few_digits_and_read_back_exactly() {
    use engine::assets::scene_file::ExactF64;
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    for _ in 0..100_000 {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        let v = f32::from_bits((rng >> 32) as u32 & 0x7f7f_ffff);
        if !v.is_finite() {
            continue;
        }
        let text = format!("{:?}", v.exact_f64());
        let back = text.parse::<f64>().unwrap() as f32;
        assert_eq!(back.to_bits(), v.to_bits(), "{v:?} written as {text}");
    }
    assert_eq!(format!("{:?}", 0.1f32.exact_f64()), "0.1");
}

fn spot_scene() -> (World, SceneFile) {
    let text = r#"(
        materials: { "ball": Glossy((0.7, 0.3, 0.2)) },
        meshes: { "ball": Sphere(radius: 1, sectors: 16, stacks: 8) },
        entities: [
            (name: "ball", mesh: Some("ball"), material: Some("ball")),
            (name: "lamp", light: Some(Point(attenuation: (1, 0, 0))), transform: (translation: (0, 3, 0))),
            (name: "spot", light: Some(Spot(cone_degrees: 30)), transform: (translation: (0, 4, 0), look_at: Some((0, 0, 0)))),
            (name: "sun", light: Some(Directional())),
        ],
    )"#;
    scene_file::load_document_str(text, Path::new("lab.ron")).unwrap()
}

/// Applies `edit`, which must fail with a message containing `expected`, and checks that
/// neither the World nor the file changed.
fn refused(edit: Edit, expected: &str) {
    let (mut world, mut scene) = spot_scene();
    let before = summary(&mut world);
    let text = scene_file::scene_to_ron(&scene).unwrap();
    let e = edit::apply(&mut world, &mut scene, &edit)
        .unwrap_err()
        .to_string();
    assert!(e.contains(expected), "{edit:?}: {e}");
    assert_eq!(before, summary(&mut world), "{edit:?} changed the World");
    assert_eq!(
        text,
        scene_file::scene_to_ron(&scene).unwrap(),
        "{edit:?} changed the file"
    );
}

#[test]
fn values_the_file_would_refuse_are_refused_and_change_nothing() {
    let light = |name: &str, param| Edit::Light {
        name: name.into(),
        param,
    };
    refused(
        light("lamp", LightParam::Attenuation(0, 0.0)),
        "a0 = a1 = a2 = 0",
    );
    refused(
        light("spot", LightParam::ConeDegrees(Some(91.0))),
        "not a cone half-angle in (0°, 90°]",
    );
    refused(
        light("spot", LightParam::ConeDegrees(Some(0.0))),
        "cone half-angle",
    );
    refused(
        light("spot", LightParam::Intensity(f64::NAN)),
        "intensity: NaN",
    );
    refused(
        light("spot", LightParam::Colour([1.0, f64::INFINITY, 1.0])),
        "inf",
    );
    refused(light("lamp", LightParam::Range(Some(-1.0))), "range");
    refused(
        light("sun", LightParam::Range(Some(5.0))),
        "this is a directional light",
    );
    refused(
        light("lamp", LightParam::ConeDegrees(Some(20.0))),
        "spot and Warn",
    );
    refused(light("lamp", LightParam::Intensity(1e39)), "too large");
    refused(light("ball", LightParam::Intensity(2.0)), "has no light");
    refused(
        light("lmap", LightParam::Intensity(2.0)),
        "did you mean \"lamp\"",
    );
    let material = |param| Edit::Material {
        name: "ball".into(),
        param,
    };
    refused(
        material(MaterialParam::Kd([0.5, 1.5, 0.5])),
        "kd: 1.5 must be a number in [0, 1]",
    );
    refused(material(MaterialParam::Shininess(-1.0)), "shininess");
    refused(material(MaterialParam::Opacity(f64::NAN)), "opacity");
    refused(
        Edit::Material {
            name: "lamp".into(),
            param: MaterialParam::Shininess(10.0),
        },
        "has no material",
    );
    let object = |param| Edit::Object {
        name: "ball".into(),
        param,
    };
    refused(object(ObjectParam::Scale([1.0, 0.0, 1.0])), "scale");
    refused(
        object(ObjectParam::Translation([f64::NAN, 0.0, 0.0])),
        "not a finite number",
    );
    refused(Edit::Ambient([-0.1, 0.0, 0.0]), "ambient");
}

#[test]
fn an_accepted_edit_reaches_the_world_and_the_file() {
    let (mut world, mut scene) = spot_scene();
    let spot = edit::entity_named(&mut world, "spot").unwrap();
    let set = Edit::parse(&["light", "spot", "cone_degrees", "25"].map(String::from)).unwrap();
    edit::apply(&mut world, &mut scene, &set).unwrap();
    let angle = world.get::<SpotLight>(spot).unwrap().cone_half_angle;
    assert_eq!(angle, 25f32.to_radians());
    assert!(
        scene_file::scene_to_ron(&scene)
            .unwrap()
            .contains("cone_degrees: 25.0")
    );
    // A material shared by objects: every user changes.
    let set = Edit::parse(&["material", "ball", "shininess", "200"].map(String::from)).unwrap();
    edit::apply(&mut world, &mut scene, &set).unwrap();
    let ball = edit::entity_named(&mut world, "ball").unwrap();
    assert_eq!(world.get::<Material>(ball).unwrap().shininess, 200.0);
    let off = Edit::parse(&["light", "lamp", "enabled", "off"].map(String::from)).unwrap();
    edit::apply(&mut world, &mut scene, &off).unwrap();
    let lamp = edit::entity_named(&mut world, "lamp").unwrap();
    assert!(world.get::<LightDisabled>(lamp).is_some());
}

#[test]
fn an_edit_reaches_the_files_entity_when_a_model_repeats_its_name() {
    // hierarchy.glb has a node "big primitive 0" with a mesh; the file's cube after the model
    // takes the same name. The edit must move the cube (mesh handle 0: the file's meshes are
    // stored before the model's), not the model's node (which, imported first, may have the
    // lower entity index).
    let model = repo("assets/models/hierarchy.glb");
    let text = format!(
        "(materials: {{ \"m\": Matte((0.5, 0.5, 0.5)) }}, meshes: {{ \"c\": Cube(size: 1) }}, entities: [
            (name: \"model\", model: Some((path: {:?}))),
            (name: \"big primitive 0\", mesh: Some(\"c\"), material: Some(\"m\")),
        ])",
        model.display().to_string()
    );
    let (mut world, mut scene) = scene_file::load_document_str(&text, Path::new("t.ron")).unwrap();
    let mut named = world.query::<(&Name, Option<&MeshHandle>)>();
    let twins: Vec<_> = named
        .iter(&world)
        .filter(|(n, _)| n.0 == "big primitive 0")
        .map(|(_, m)| m.copied())
        .collect();
    assert_eq!(
        twins.len(),
        2,
        "the model no longer has that node: {twins:?}"
    );
    let set = Edit::Object {
        name: "big primitive 0".into(),
        param: ObjectParam::Translation([7.0, 0.0, 0.0]),
    };
    edit::apply(&mut world, &mut scene, &set).unwrap();
    let mut moved = world.query::<(&Name, &Transform, Option<&MeshHandle>)>();
    let moved: Vec<_> = moved
        .iter(&world)
        .filter(|(_, t, _)| t.translation.x == 7.0)
        .map(|(n, _, m)| (n.0.clone(), m.copied()))
        .collect();
    assert_eq!(
        moved,
        [("big primitive 0".to_string(), Some(MeshHandle(0)))],
        "not (only) the file's cube moved"
    );
}

#[test]
fn script_words_that_are_not_an_edit_say_why() {
    let parse = |line: &str| {
        let words: Vec<String> = line.split(' ').map(String::from).collect();
        Edit::parse(&words).unwrap_err()
    };
    assert!(parse("light spot cone 25").contains("unknown light parameter \"cone\""));
    assert!(parse("light spot cone_degrees x").contains("\"x\" is not a number"));
    assert!(parse("light spot colour 1 1").contains("missing a number"));
    assert!(parse("light spot intensity 1 2").contains("takes 1 value, not 2"));
    assert!(parse("material ball shine 3").contains("unknown material parameter"));
    assert!(parse("object ball shading toon").contains("not phong, gouraud, flat or auto"));
    assert!(parse("camera x fov 3").contains("cannot set \"camera\""));
    assert!(parse("ambient 0.1 0.1").contains("ambient takes 3 values, not 2"));
}
