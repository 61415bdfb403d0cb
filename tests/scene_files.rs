//! Scene files and glTF import: every shipped scene loads and renders; every kind of bad file
//! is a clear error naming the file and the place; arbitrary bytes never panic.

#[path = "support/scratch.rs"]
mod scratch;
mod support;

use std::path::{Path, PathBuf};

use engine::assets::{AssetError, gltf, scene_file};
use engine::scene::{Camera, DirectionalLight, PointLight, Projection, SpotLight};
use glam::UVec2;
use proptest::prelude::*;

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

/// `name` in the calling test's own folder (see tests/support/scratch.rs).
fn scratch(name: &str) -> PathBuf {
    scratch::test_dir().join(name)
}

fn max_level_difference(a: &image::RgbaImage, b: &image::RgbaImage) -> u8 {
    a.pixels()
        .zip(b.pixels())
        .map(|(p, q)| (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap())
        .max()
        .unwrap()
}

#[test]
fn every_shipped_scene_loads_and_renders_something() {
    let dir = repo("assets/scenes");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "ron") {
            let mut world = scene_file::load(&path).unwrap_or_else(|e| panic!("{e}"));
            let image = support::render(&mut world, 96, 64);
            let lit = image
                .pixels()
                .filter(|p| p[0] > 40 || p[1] > 40 || p[2] > 40)
                .count();
            assert!(
                lit > 200,
                "{}: almost nothing visible ({lit} px)",
                path.display()
            );
            count += 1;
        }
    }
    assert!(count >= 5, "only {count} scenes in assets/scenes");
}

#[test]
fn the_embedded_default_scene_is_the_file_in_assets() {
    let on_disk = std::fs::read_to_string(repo("assets/scenes/default.ron")).unwrap();
    assert_eq!(on_disk, engine::scenes::DEFAULT_SCENE_RON);
}

#[test]
fn a_gltf_model_and_the_same_scene_written_by_hand_give_the_same_image() {
    let size = (200, 150);
    let model = support::render(
        &mut scene_file::load(&repo("assets/scenes/hierarchy_model.ron")).unwrap(),
        size.0,
        size.1,
    );
    let by_hand = support::render(
        &mut scene_file::load(&repo("assets/scenes/hierarchy_by_hand.ron")).unwrap(),
        size.0,
        size.1,
    );
    let lit = model.pixels().filter(|p| p[0] > 60).count();
    assert!(lit > 1000, "the model is hardly visible");
    let worst = max_level_difference(&model, &by_hand);
    // f32 quaternions and matrices from the file against f64 Euler angles in the scene format
    // can differ in the last bit; nothing more.
    assert!(
        worst <= 1,
        "the model and its hand-written twin differ by {worst} levels"
    );
}

#[test]
fn the_spheres_scene_file_matches_the_benchmark_recipe() {
    let file = support::render(
        &mut scene_file::load(&repo("assets/scenes/spheres.ron")).unwrap(),
        160,
        90,
    );
    let code = support::render(&mut engine::scenes::spheres_scene(10, 8), 160, 90);
    assert!(max_level_difference(&file, &code) <= 1);
}

/// Loads `text` as `NAME.ron` in a scratch folder and returns the error message.
fn error_of(name: &str, text: &str) -> String {
    let path = scratch(&format!("{name}.ron"));
    std::fs::write(&path, text).unwrap();
    match scene_file::load(&path) {
        Ok(_) => panic!("{name}: loaded without error"),
        Err(e) => e.to_string(),
    }
}

/// Fails unless `message` names the file, the line, and says `what`.
fn assert_names(message: &str, name: &str, line: usize, what: &str) {
    let file_and_line = format!("{name}.ron:{line}:");
    assert!(
        message.contains(&file_and_line),
        "{message:?} does not point at {file_and_line}"
    );
    assert!(message.contains(what), "{message:?} does not say {what:?}");
}

const CAMERA: &str =
    r#"(name: "camera", camera: Some((projection: Perspective(fov_y_degrees: 50, near: 0.1))))"#;

#[test]
fn bad_values_are_errors_at_their_line_and_column() {
    let cases = [
        (
            "unknown_field",
            "(\n  entities: [],\n  ambeint: (0.1, 0.1, 0.1),\n)",
            3,
            "did you mean `ambient`",
        ),
        (
            "type_error",
            "(\n  entities: [\n    (name: 5),\n  ],\n)",
            3,
            "Expected",
        ),
        (
            "nan",
            "(\n  ambient: (0.1, NaN, 0.1),\n  entities: [],\n)",
            2,
            "NaN must be a finite number",
        ),
        (
            "negative_shininess",
            "(\n  materials: { \"m\": Phong(ka: (0,0,0), kd: (0,0,0), ks: (0,0,0),\n    shininess: -2) },\n  entities: [],\n)",
            3,
            "must be a finite number ≥ 0",
        ),
        (
            "opacity",
            "(\n  materials: { \"m\": Transparent(colour: (1, 1, 1), opacity: 1.5) },\n  entities: [],\n)",
            2,
            "must be a number in [0, 1]",
        ),
        (
            "zero_attenuation",
            "(\n  entities: [\n    (name: \"l\", light: Some(Point(attenuation: (0, 0, 0)))),\n  ],\n)",
            3,
            "a0 = a1 = a2 = 0",
        ),
        (
            "cone",
            "(\n  entities: [\n    (name: \"s\", light: Some(Spot(cone_degrees: 120))),\n  ],\n)",
            3,
            "not a cone half-angle",
        ),
        (
            "auto_budget",
            "(\n  settings: (\n    auto_shading: Some(2.5)),\n  entities: [],\n)",
            3,
            "must be a number in [0, 1]",
        ),
        (
            "unknown_variant",
            "(\n  meshes: { \"m\": Sphear(radius: 1, sectors: 8, stacks: 4) },\n  entities: [],\n)",
            2,
            "did you mean `Sphere`",
        ),
        (
            "shadow_map_size",
            "(\n  settings: (\n    shadows: (map_size: 1000)),\n  entities: [],\n)",
            3,
            "must be a power of two",
        ),
        (
            "shadow_map_zero",
            "(\n  settings: (\n    shadows: (map_size: 0)),\n  entities: [],\n)",
            3,
            "shadow map size 0",
        ),
        (
            "shadow_cascades",
            "(\n  settings: (shadows: (cascades: 0)),\n  entities: [],\n)",
            2,
            "cascades 0 must be from 1 to 4",
        ),
        (
            "shadow_bias",
            "(\n  entities: [\n    (name: \"sun\", light: Some(Directional(shadows: true,\n      shadow: Some((normal_bias: -1)))))],\n)",
            3,
            "normal bias -1 must be in [0, 10000]",
        ),
        (
            "shadow_unknown_field",
            "(\n  settings: (\n    shadows: (map_sise: 1024)),\n  entities: [],\n)",
            3,
            "did you mean `map_size`",
        ),
    ];
    for (name, text, line, what) in cases {
        assert_names(&error_of(name, text), name, line, what);
    }
}

#[test]
fn broken_references_are_errors_where_the_name_is_written() {
    let missing_parent = format!(
        "(\n  entities: [\n    {CAMERA},\n    (name: \"child\", parent: Some(\"nobody\")),\n  ],\n)"
    );
    assert_names(
        &error_of("missing_parent", &missing_parent),
        "missing_parent",
        4,
        "no entity named \"nobody\"",
    );
    let cycle = "(\n  entities: [\n    (name: \"a\", parent: Some(\"b\")),\n    (name: \"b\", parent: Some(\"a\")),\n  ],\n)";
    assert_names(&error_of("cycle", cycle), "cycle", 4, "a → b → a");
    let typo = format!(
        "(\n  materials: {{ \"gloss\": Glossy((1, 0, 0)) }},\n  meshes: {{ \"c\": Cube(size: 1) }},\n  entities: [\n    (name: \"box\", mesh: Some(\"c\"), material: Some(\"glos\")),\n    {CAMERA},\n  ],\n)"
    );
    assert_names(
        &error_of("material_typo", &typo),
        "material_typo",
        5,
        "did you mean \"gloss\"",
    );
    let missing_gltf =
        "(\n  entities: [\n    (name: \"m\", model: Some((path: \"no/such/model.glb\"))),\n  ],\n)";
    assert_names(
        &error_of("missing_gltf", missing_gltf),
        "missing_gltf",
        3,
        "does not exist",
    );
    let missing_texture =
        "(\n  textures: {\n    \"t\": (path: \"no_such.png\"),\n  },\n  entities: [],\n)";
    assert_names(
        &error_of("missing_texture", missing_texture),
        "missing_texture",
        3,
        "does not exist",
    );
}

fn gltf_json(path: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(repo(path)).unwrap()).unwrap()
}

/// Writes a modified copy of a shipped glTF (and the files it refers to) and imports it.
fn import_modified(
    name: &str,
    modify: impl FnOnce(&mut serde_json::Value),
) -> Result<gltf::ImportReport, AssetError> {
    let mut json = gltf_json("assets/models/textured_box.gltf");
    modify(&mut json);
    let path = scratch(&format!("{name}.gltf"));
    for file in ["textured_box.bin", "checker.png"] {
        std::fs::copy(repo(&format!("assets/models/{file}")), scratch(file)).unwrap();
    }
    std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
    let mut world = engine::scene::new_world();
    gltf::import_into(&mut world, &path, None, None)
}

#[test]
fn broken_gltf_files_are_clear_errors() {
    let expect = |name: &str, result: Result<gltf::ImportReport, AssetError>, what: &str| {
        let message = result.expect_err(name).to_string();
        assert!(
            message.contains(&format!("{name}.gltf")) && message.contains(what),
            "{name}: {message}"
        );
    };
    // Indices out of range: point the index accessor at the position data (floats as u16).
    expect(
        "indices_out_of_range",
        import_modified("indices_out_of_range", |j| {
            j["accessors"][3]["bufferView"] = 0.into()
        }),
        "out of range",
    );
    // A wrong accessor type: positions declared as VEC2.
    expect(
        "wrong_accessor_type",
        import_modified("wrong_accessor_type", |j| {
            j["accessors"][0]["type"] = "VEC2".into()
        }),
        "expected Vec3",
    );
    // A missing buffer file.
    expect(
        "missing_buffer",
        import_modified("missing_buffer", |j| {
            j["buffers"][0]["uri"] = "gone.bin".into()
        }),
        "gone.bin",
    );
    // A huge declared buffer: refused before anything of that size is allocated.
    expect(
        "huge_buffer",
        import_modified("huge_buffer", |j| {
            j["buffers"][0]["byteLength"] = 1_000_000_000_000u64.into()
        }),
        "declares 1000000000000 bytes",
    );
    // An accessor that runs past its view.
    expect(
        "overrun",
        import_modified("overrun", |j| j["accessors"][0]["count"] = 10_000.into()),
        "overrun",
    );
}

#[test]
fn a_missing_texture_is_a_visible_placeholder_with_a_warning() {
    let report = import_modified("missing_texture", |j| {
        j["images"][0]["uri"] = "no_such.png".into()
    })
    .expect("still imports");
    assert!(
        report
            .warnings
            .iter()
            .any(|w| w.contains("magenta checker")),
        "{:?}",
        report.warnings
    );
}

#[test]
fn a_truncated_glb_is_an_error_not_a_panic() {
    let bytes = std::fs::read(repo("assets/models/hierarchy.glb")).unwrap();
    for cut in [0, 11, 20, 100, bytes.len() / 2, bytes.len() - 1] {
        let result = gltf::check_bytes(&bytes[..cut], Path::new("hierarchy.glb"));
        assert!(result.is_err(), "a glb cut at {cut} bytes was accepted");
    }
    gltf::check_bytes(&bytes, Path::new("hierarchy.glb")).expect("the whole file is fine");
}

#[test]
fn lights_and_cameras_come_in_from_khr_lights_punctual() {
    let mut world = gltf::load_world(&repo("assets/models/lights_camera.gltf")).unwrap();
    let points: Vec<PointLight> = world.query::<&PointLight>().iter(&world).copied().collect();
    let spots: Vec<SpotLight> = world.query::<&SpotLight>().iter(&world).copied().collect();
    let suns = world.query::<&DirectionalLight>().iter(&world).count();
    assert_eq!((points.len(), spots.len(), suns), (1, 1, 1));
    // Candela with glTF's inverse-square fall-off; the outer cone angle; an exponent fitted.
    assert_eq!(points[0].intensity, 6.0);
    assert_eq!(
        (points[0].attenuation.a0, points[0].attenuation.a2),
        (0.0, 1.0)
    );
    assert!((spots[0].cone_half_angle - 0.5).abs() < 1e-6 && spots[0].exponent > 1.0);
    assert_eq!(spots[0].range, Some(20.0));
    let cameras: Vec<Camera> = world.query::<&Camera>().iter(&world).copied().collect();
    assert_eq!(cameras.len(), 1, "the file's camera, and none added");
    assert!(matches!(
        cameras[0].projection,
        Projection::Perspective { far: None, .. }
    ));
    let image = support::renderer()
        .render(&mut world, UVec2::new(64, 48))
        .unwrap();
    assert!(
        image.pixels().any(|p| p[0] > 100),
        "the imported scene is dark"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic_the_scene_parser(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = scene_file::parse(&text, Path::new("fuzz.ron"));
    }

    #[test]
    fn arbitrary_bytes_never_panic_the_gltf_importer(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let _ = gltf::check_bytes(&bytes, Path::new("fuzz.glb"));
    }

    #[test]
    fn corrupted_glb_files_never_panic_the_importer(flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8)) {
        let mut bytes = std::fs::read(repo("assets/models/hierarchy.glb")).unwrap();
        for (index, value) in flips {
            let i = index.index(bytes.len());
            bytes[i] = value;
        }
        let _ = gltf::check_bytes(&bytes, Path::new("corrupt.glb"));
    }

    #[test]
    fn corrupted_scene_files_never_panic_the_loader(cut in 0usize..2000, junk in "[ -~]{0,8}") {
        let text = engine::scenes::DEFAULT_SCENE_RON;
        let cut = cut.min(text.len());
        let cut = (0..=cut).rev().find(|&c| text.is_char_boundary(c)).unwrap_or(0);
        let broken = format!("{}{junk}{}", &text[..cut], &text[cut..]);
        let _ = scene_file::load_str(&broken, Path::new("broken.ron"));
    }
}

/// Shadow switches and settings come through to the components and resources.
#[test]
fn shadow_fields_reach_the_world() {
    use engine::scene::{
        LightShadowQuality, NotShadowCaster, NotShadowReceiver, ShadowFilter, ShadowSettings,
    };
    let text = r#"(
        settings: (shadows: (map_size: 512, cascades: 2, filter: Hardware)),
        meshes: { "ball": Sphere(radius: 1, sectors: 8, stacks: 4) },
        entities: [
            (name: "ball", mesh: Some("ball"), casts_shadows: false, receives_shadows: false),
            (name: "plain", mesh: Some("ball")),
            (name: "sun", light: Some(Directional(shadows: true, shadow: Some((map_size: 4096))))),
            (name: "lamp", light: Some(Point())),
        ],
    )"#;
    let mut world = scene_file::load_str(text, Path::new("shadows.ron")).expect("loads");
    let settings = *world.resource::<ShadowSettings>();
    assert_eq!(settings.quality.map_size, 512);
    assert_eq!(settings.quality.filter, ShadowFilter::Hardware);
    let sun = world
        .query::<(&DirectionalLight, &LightShadowQuality)>()
        .single(&world)
        .unwrap();
    assert!(sun.0.shadows);
    // The light's own quality: its field, the scene's others.
    assert_eq!((sun.1.0.map_size, sun.1.0.cascades), (4096, 2));
    assert!(!world.query::<&PointLight>().single(&world).unwrap().shadows);
    let opted_out = world
        .query_filtered::<(), (
            bevy_ecs::query::With<NotShadowCaster>,
            bevy_ecs::query::With<NotShadowReceiver>,
        )>()
        .iter(&world)
        .count();
    assert_eq!(opted_out, 1);
}

/// glTF lights have no shadow switch: the scene's `gltf_light_shadows` gives them one, and a
/// model's entity passes its casts/receives switches to the model's objects.
#[test]
fn a_models_lights_and_objects_take_the_scenes_shadow_switches() {
    use engine::scene::{LightSource, MeshHandle, NotShadowCaster, NotShadowReceiver};
    let load = |switch: bool| {
        let text = format!(
            r#"(
                settings: (gltf_light_shadows: {switch}),
                entities: [(name: "model", model: Some((path: "lights_camera.gltf")),
                    casts_shadows: false, receives_shadows: false)],
            )"#
        );
        let path = repo("assets/models/shadow_switch.ron");
        scene_file::load_str(&text, &path).expect("loads")
    };
    for switch in [false, true] {
        let mut world = load(switch);
        let mut lights: Vec<bool> = Vec::new();
        lights.extend(
            world
                .query::<&PointLight>()
                .iter(&world)
                .map(|l| l.shadows()),
        );
        lights.extend(
            world
                .query::<&SpotLight>()
                .iter(&world)
                .map(|l| l.shadows()),
        );
        lights.extend(
            world
                .query::<&DirectionalLight>()
                .iter(&world)
                .map(|l| l.shadows()),
        );
        assert_eq!(lights, vec![switch; 3], "gltf_light_shadows: {switch}");
        let objects = world.query::<&MeshHandle>().iter(&world).count();
        let opted_out = world
            .query_filtered::<(), (
                bevy_ecs::query::With<NotShadowCaster>,
                bevy_ecs::query::With<NotShadowReceiver>,
            )>()
            .iter(&world)
            .count();
        assert!(
            objects > 0 && opted_out == objects,
            "{opted_out} of {objects}"
        );
    }
}

#[test]
fn the_auto_shading_setting_turns_the_auto_mode_on() {
    let shading = |settings: &str| {
        let text = format!(
            "(\n  settings: ({settings}),\n  entities: [(name: \"camera\", camera: \
             Some((projection: Perspective(fov_y_degrees: 50, near: 0.1))))],\n)"
        );
        let mut world = scene_file::load_str(&text, Path::new("auto.ron")).expect("loads");
        let mut cameras = world.query::<&Camera>();
        cameras.single(&world).expect("one camera").shading
    };
    match shading("auto_shading: Some(0.01)") {
        engine::scene::Shading::Auto { budget } => assert_eq!((budget * 1e6).round(), 1e4),
        other => panic!("the setting did not reach the camera: {other:?}"),
    }
    assert_eq!(
        shading("shading: Gouraud"),
        engine::scene::Shading::Fixed(engine::lighting::ShadingMode::Gouraud)
    );
}

/// `n` entities named e0…, each `parent_of(i)`'s child where that is `Some`.
fn hierarchy(n: usize, parent_of: impl Fn(usize) -> Option<usize>) -> String {
    let mut text = String::with_capacity(n * 40);
    text += "(entities: [\n";
    for i in 0..n {
        match parent_of(i) {
            Some(p) => text += &format!("(name: \"e{i}\", parent: Some(\"e{p}\")),\n"),
            None => text += &format!("(name: \"e{i}\"),\n"),
        }
    }
    text + "])"
}

#[test]
fn the_hierarchy_check_is_linear_on_100_000_entities() {
    let path = scratch("chain.ron");
    // One chain written child first: the walk from e0 climbs all 100 000 levels at once, and
    // every later entity's depth is already known.
    let n = 100_000;
    let text = hierarchy(n, |i| (i + 1 < n).then_some(i + 1));
    let started = std::time::Instant::now();
    let error = scene_file::load_str(&text, &path).expect_err("too deep");
    println!(
        "one chain of {n} (child first): checked in {:.3} s, parsing included",
        started.elapsed().as_secs_f64()
    );
    let message = error.to_string();
    assert!(
        message.contains("entity \"e0\" is 100000 levels deep in the hierarchy; the limit is 1000"),
        "{message}"
    );
    // The same chain closed into a cycle.
    let text = hierarchy(n, |i| Some((i + 1) % n));
    let started = std::time::Instant::now();
    let message = scene_file::load_str(&text, &path)
        .expect_err("a cycle")
        .to_string();
    println!(
        "one cycle of {n}: checked in {:.3} s, parsing included",
        started.elapsed().as_secs_f64()
    );
    assert!(
        message.contains("the hierarchy has a cycle: e0 → e1 → e2 → e3 → e4 → … →"),
        "{message}"
    );
    // 100 000 entities in chains of 1000 levels: accepted, every entity spawned and parented.
    let text = hierarchy(n, |i| (i % 1000 != 0).then(|| i - 1));
    let started = std::time::Instant::now();
    let mut world = scene_file::load_str(&text, &path).expect("within the limits");
    println!(
        "100 chains of 1000: loaded in {:.3} s, parsing and spawning included",
        started.elapsed().as_secs_f64()
    );
    let children = world
        .query::<&bevy_ecs::hierarchy::ChildOf>()
        .iter(&world)
        .count();
    assert_eq!(children, n - 100);
}

#[test]
fn values_past_f32_and_past_the_limits_are_errors_at_their_place() {
    for (name, text, line, what) in [
        (
            "cube_1e39",
            "(\n  meshes: { \"c\": Cube(size: 1e39) },\n  entities: [],\n)",
            2,
            "1e39 is too large: it is used as a 32-bit float",
        ),
        (
            "radius_tiny",
            "(\n  meshes: { \"s\": Sphere(radius: 1e-50, sectors: 8, stacks: 4) },\n  entities: [],\n)",
            2,
            "1e-50 is too small",
        ),
        (
            "sectors_clamped_before",
            "(\n  meshes: { \"s\": Sphere(radius: 1, sectors: 100000, stacks: 4) },\n  entities: [],\n)",
            2,
            "100000 segments: must be 3 to 4096",
        ),
        (
            "sphere_too_big",
            "(\n  meshes: {\n    \"s\": Sphere(radius: 1, sectors: 4096, stacks: 2000) },\n  entities: [],\n)",
            3,
            "the mesh has 8198097 vertices; the limit per mesh is 2097152",
        ),
        (
            "intensity_1e39",
            "(\n  entities: [\n    (name: \"l\", light: Some(Point(intensity: 1e39))),\n  ],\n)",
            3,
            "1e39 is too large",
        ),
        (
            "power_overflow",
            "(\n  entities: [\n    (name: \"l\", light: Some(Point(colour: (3e38, 1, 1), intensity: 10))),\n  ],\n)",
            3,
            "colour (3e38, 1, 1) × intensity 10 overflows a 32-bit float",
        ),
        (
            "near_1e-300",
            "(\n  entities: [\n    (name: \"c\", camera: Some((projection: Perspective(fov_y_degrees: 50, near: 1e-300)))),\n  ],\n)",
            3,
            "near = 1e-300",
        ),
        (
            "zero_scale",
            "(\n  entities: [\n    (name: \"c\", transform: (scale: (0, 1, 1))),\n  ],\n)",
            3,
            "0 is not a scale factor",
        ),
    ] {
        assert_names(&error_of(name, text), name, line, what);
    }
}

#[test]
fn special_files_and_encodings_are_named_for_what_they_are() {
    // A directory as a scene, and as a texture.
    let dir = scratch("a_folder.ron");
    std::fs::create_dir_all(&dir).unwrap();
    let message = scene_file::load(&dir).expect_err("a directory").to_string();
    assert!(
        message.contains("is a directory, not a regular file"),
        "{message}"
    );
    let message = error_of(
        "texture_dir",
        "(\n  textures: { \"t\": (path: \"a_folder.ron\") },\n  entities: [],\n)",
    );
    assert!(message.contains("texture_dir.ron:2:"), "{message}");
    assert!(message.contains("a_folder.ron is a directory"), "{message}");
    // /dev/zero as a model.
    let message = error_of(
        "zero_model",
        "(\n  entities: [(name: \"m\", model: Some((path: \"/dev/zero\")))],\n)",
    );
    assert!(
        message.contains("/dev/zero is a character device"),
        "{message}"
    );
    // A byte-order mark is fine; a byte that is not UTF-8 is placed.
    let path = scratch("bom.ron");
    std::fs::write(&path, b"\xEF\xBB\xBF(entities: [])").unwrap();
    scene_file::load(&path).expect("a BOM is allowed");
    let path = scratch("latin1.ron");
    std::fs::write(&path, b"(\n  entities: [(name: \"caf\xe9\")],\n)").unwrap();
    let message = scene_file::load(&path).expect_err("not UTF-8").to_string();
    assert!(
        message.contains("latin1.ron:2:25: the file is not UTF-8"),
        "{message}"
    );
}

#[test]
fn whole_scene_problems_are_placed_at_the_entity() {
    let message = error_of(
        "flaps",
        "(\n  entities: [\n    (name: \"w\", light: Some(Warn(concentration: 1, flaps: (x: (Some(2), Some(1)))))),\n  ],\n)",
    );
    assert!(message.contains("flaps.ron:3:"), "{message}");
    assert!(message.contains("entity \"w\""), "{message}");
}

/// `settings.msaa` sets the scene's samples per pixel; a count MSAA does not have is an error
/// at its line.
#[test]
fn the_scenes_msaa_setting_is_read_and_checked() {
    let path = repo("assets/scenes/msaa_setting.ron");
    let world = scene_file::load_str("(settings: (msaa: 4), entities: [])", &path).expect("loads");
    assert_eq!(
        world
            .get_resource::<engine::scene::Msaa>()
            .map(|m| m.samples()),
        Some(4)
    );
    // Saved, it reads back the same: written as every optional value is, `Some(4)`.
    let document = scene_file::parse("(settings: (msaa: 4), entities: [])", &path).unwrap();
    let written = scene_file::scene_to_ron(&document).expect("writes");
    assert!(written.contains("msaa: Some(4)"), "{written}");
    let world = scene_file::load_str(&written, &path).expect("loads what it wrote");
    assert_eq!(
        world
            .get_resource::<engine::scene::Msaa>()
            .map(|m| m.samples()),
        Some(4)
    );
    let world = scene_file::load_str("(settings: (), entities: [])", &path).expect("loads");
    assert!(world.get_resource::<engine::scene::Msaa>().is_none());
    let error = scene_file::load_str("(\n  settings: (msaa: 3),\n  entities: [],\n)", &path)
        .expect_err("3 samples")
        .to_string();
    assert!(error.contains("2:14") && error.contains("not 3"), "{error}");
}

/// One convention for optional values: each may be written `Some(v)` or as the plain `v`, and
/// both read as the same file (the shipped scenes write `range: Some(10)` and `msaa: 4`).
#[test]
fn an_optional_value_reads_the_same_plain_or_in_some() {
    let path = repo("assets/scenes/optional.ron");
    let scene = |range: &str, map_size: &str, msaa: &str, mesh: &str| {
        format!(
            "(settings: (msaa: {msaa}, shadows: (map_size: {map_size})),
              meshes: {{ \"m\": Cube(size: 1) }},
              entities: [
                (name: \"box\", mesh: {mesh}),
                (name: \"lamp\", light: Some(Point(range: {range}, shadows: true,
                    shadow: Some((filter: Some(Pcf5)))))),
              ])"
        )
    };
    let plain = scene("10", "1024", "4", "\"m\"");
    let wrapped = scene("Some(10)", "Some(1024)", "Some(4)", "Some(\"m\")");
    let plain = scene_file::parse(&plain, &path).expect("plain values read");
    let wrapped = scene_file::parse(&wrapped, &path).expect("values in Some read");
    assert_eq!(plain, wrapped);
    assert_eq!(plain.settings.msaa, Some(4));
    // Leaving one out is `None`, and `None` may be written.
    let none = scene_file::parse("(settings: (msaa: None), entities: [])", &path).unwrap();
    assert_eq!(none.settings.msaa, None);
    // A wrong value inside `Some` is still an error at its place.
    let error = scene_file::parse("(settings: (msaa: Some(\"4\")), entities: [])", &path)
        .expect_err("a string")
        .to_string();
    assert!(error.contains("optional.ron:1:"), "{error}");
}

/// KHR_materials_transmission and KHR_materials_ior become kt, the index and Fresnel; a
/// smooth metal becomes a mirror; each approximation is logged, and an index past the range
/// glTF allows falls back to 1.5 with a warning.
#[test]
fn gltf_transmission_index_and_smooth_metal_map_to_the_mirror_and_glass_terms() {
    let import = |name: &str, material: serde_json::Value| {
        let mut json = gltf_json("assets/models/textured_box.gltf");
        json["materials"][0] = material;
        json["extensionsUsed"] =
            serde_json::json!(["KHR_materials_transmission", "KHR_materials_ior"]);
        let path = scratch(&format!("{name}.gltf"));
        for file in ["textured_box.bin", "checker.png"] {
            std::fs::copy(repo(&format!("assets/models/{file}")), scratch(file)).unwrap();
        }
        std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
        let mut world = engine::scene::new_world();
        let report = gltf::import_into(&mut world, &path, None, None).expect("imports");
        let mut materials = world.query::<&engine::scene::Material>();
        let material = *materials.iter(&world).next().expect("a material");
        (material, report.warnings)
    };
    let (glass, warnings) = import(
        "glass",
        serde_json::json!({
            "pbrMetallicRoughness": { "baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0, "roughnessFactor": 0 },
            "extensions": {
                "KHR_materials_transmission": { "transmissionFactor": 0.8 },
                "KHR_materials_ior": { "ior": 1.33 }
            }
        }),
    );
    assert_eq!(
        (glass.kt, glass.ior, glass.fresnel, glass.kr),
        (0.8, 1.33, true, 0.0)
    );
    assert!((glass.kd.x - 0.2).abs() < 1e-6, "{:?}", glass.kd);
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("transmission 0.8 approximated by kt = 0.8")),
        "{warnings:?}"
    );
    let (metal, warnings) = import(
        "metal",
        serde_json::json!({
            "pbrMetallicRoughness": { "baseColorFactor": [0.9, 0.9, 0.9, 1], "metallicFactor": 1, "roughnessFactor": 0.05 }
        }),
    );
    assert!(
        (metal.kr - 0.75).abs() < 1e-6 && metal.kt == 0.0,
        "{metal:?}"
    );
    assert!(
        warnings.iter().any(|w| w.contains("smooth metal")),
        "{warnings:?}"
    );
    let (odd, warnings) = import(
        "odd_ior",
        serde_json::json!({
            "pbrMetallicRoughness": { "metallicFactor": 0 },
            "extensions": {
                "KHR_materials_transmission": { "transmissionFactor": 1 },
                "KHR_materials_ior": { "ior": 0.2 }
            }
        }),
    );
    assert_eq!((odd.kt, odd.ior), (1.0, 1.5));
    assert!(
        warnings.iter().any(|w| w.contains("outside [1, 10]")),
        "{warnings:?}"
    );
}
