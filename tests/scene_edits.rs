//! The lighting lab's edits and the scene writer: every shipped scene, loaded, edited through
//! the functions the viewer's panel and scripts call, saved and loaded again, is the edited
//! World component by component (floats bit for bit); and a value the loader refuses is
//! refused by the edit, which then changes nothing.

#[path = "support/scratch.rs"]
mod scratch;

use std::path::{Path, PathBuf};

use bevy_ecs::prelude::*;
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

/// Every component and resource a scene file sets, per entity in spawn order, as Debug text
/// (Rust's float Debug is the shortest text that round-trips, so equal text is equal bits).
fn summary(world: &mut World) -> Vec<String> {
    let mut lines = vec![
        format!("{:?}", world.resource::<AmbientLight>()),
        format!("{:?}", world.resource::<ClearColour>()),
        format!("{:?}", world.resource::<LightCulling>()),
        format!("{:?}", world.resource::<ShadowSettings>()),
        format!("meshes {}", world.resource::<MeshStore>().len()),
        format!("textures {}", world.resource::<TextureStore>().len()),
        format!("{:?}", {
            let mut file: Vec<_> = world
                .resource::<scene_file::FileEntities>()
                .0
                .iter()
                .map(|(n, e)| (n.clone(), *e))
                .collect();
            file.sort();
            file
        }),
    ];
    let mut entities: Vec<Entity> = world.iter_entities().map(|e| e.id()).collect();
    entities.sort_by_key(|e| e.index());
    for e in entities {
        let r = world.entity(e);
        let mut line = format!("{e}:");
        macro_rules! part {
            ($($t:ty),*) => {$(
                if let Some(c) = r.get::<$t>() {
                    line += &format!(" {c:?}");
                }
            )*};
        }
        part!(
            Name,
            Transform,
            ChildOf,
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
            Camera
        );
        lines.push(line);
    }
    lines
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

#[test]
fn every_shipped_scene_saved_unedited_loads_as_the_same_world() {
    for path in shipped_scenes() {
        let (mut world, scene) = scene_file::load_document(&path).unwrap();
        // Saved beside the original so that relative paths (textures, glTF) still resolve.
        let text = scene_file::scene_to_ron(&scene).unwrap();
        let (mut again, _) = scene_file::load_document_str(&text, &path).unwrap_or_else(|e| {
            panic!(
                "{}: the saved text does not load: {e}\n{text}",
                path.display()
            )
        });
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
        let (mut again, _) = scene_file::load_document(&saved).unwrap_or_else(|e| {
            panic!("{}: saved file does not load: {e}\n{text}", saved.display())
        });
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
