//! The one draw list: the GPU and the f64 reference draw the same items in the same order
//! (what each recorded it drew, compared with each other and with the list), for every
//! built-in scene, every demo at three moments and a scene that mixes every kind of item;
//! and the list's own order is the documented one.

mod support;

use std::path::{Path, PathBuf};

use bevy_ecs::world::World;
use engine::assets::timeline;
use engine::lighting::ShadingMode;
use engine::scene::{
    Cull, DrawList, DrawRecord, Material, Mesh, MeshStore, Pass, ShadingOverride, Transform,
};
use engine::systems::back_to_front;
use glam::{DVec3, UVec2, Vec3};

const SIZE: UVec2 = UVec2::new(64, 36);

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

/// Renders `world` on the GPU and with the reference; both drew the draw list, item for item.
fn assert_same_draws(label: &str, world: &mut World) -> usize {
    let mut renderer = support::renderer();
    renderer.render(world, SIZE).expect("renders");
    let gpu = renderer.drawn.clone();
    drop(renderer);
    let reference = engine::reference::render_reference(world, SIZE).expect("reference");
    let list = world.resource::<DrawList>();
    let listed: Vec<DrawRecord> = list.items.iter().map(DrawRecord::from).collect();
    assert_eq!(gpu, listed, "{label}: the GPU did not draw the draw list");
    assert_eq!(
        reference.drawn, listed,
        "{label}: the reference did not draw the draw list"
    );
    assert_list_order(label, list);
    listed.len()
}

/// Opaque items in runs of one state, front to back; transparent ones back to front; object numbers in
/// draw order, shared only by a two-sided transparent object's two items.
fn assert_list_order(label: &str, list: &DrawList) {
    let (opaque, transparent) = (list.opaque(), list.transparent());
    assert!(opaque.iter().all(|i| i.pass == Pass::Opaque), "{label}");
    assert!(
        transparent.iter().all(|i| i.pass == Pass::Transparent),
        "{label}"
    );
    // Each state one run, front to back within it (then by entity), the runs nearest first.
    let mut runs: Vec<(f64, _)> = Vec::new();
    for (k, item) in opaque.iter().enumerate() {
        if k > 0 && opaque[k - 1].state() == item.state() {
            let before = &opaque[k - 1];
            assert!(
                (before.view_depth, before.entity) < (item.view_depth, item.entity),
                "{label}: opaque items out of order within a run"
            );
        } else {
            assert!(
                runs.iter().all(|(_, state)| *state != item.state()),
                "{label}: a state drawn in two runs"
            );
            runs.push((item.view_depth, item.state()));
        }
    }
    assert!(
        runs.windows(2).all(|pair| pair[0].0 <= pair[1].0),
        "{label}: opaque runs not nearest first"
    );
    for pair in transparent.windows(2) {
        assert!(
            back_to_front(&pair[0], &pair[1]).is_lt(),
            "{label}: transparent items out of order"
        );
    }
    let mut next = 0;
    for (k, item) in list.items.iter().enumerate() {
        let shares =
            k > 0 && item.pass == Pass::Transparent && list.items[k - 1].entity == item.entity;
        if !shares {
            assert_eq!(
                item.object, next,
                "{label}: object numbers not in draw order"
            );
            next += 1;
        } else {
            assert_eq!(item.object, list.items[k - 1].object, "{label}");
        }
    }
    assert_eq!(list.objects as u32, next, "{label}");
}

#[test]
fn the_gpu_and_the_reference_draw_the_same_items_in_every_built_in_scene() {
    for (name, _) in engine::scenes::all_built_in() {
        let mut world = engine::scenes::build(name).expect("a built-in scene");
        let items = assert_same_draws(name, &mut world);
        assert!(items > 0, "{name}: nothing drawn");
    }
}

#[test]
fn the_gpu_and_the_reference_draw_the_same_items_in_every_demo_frame() {
    let mut demos = 0;
    for entry in std::fs::read_dir(repo("assets/demos")).expect("the demos folder") {
        let path = entry.expect("a folder entry").path();
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or_default();
        if !name.ends_with(".ron") || name.ends_with(".scene.ron") {
            continue;
        }
        let (mut world, timeline) = timeline::load(&path).unwrap_or_else(|e| panic!("{e}"));
        for fraction in [0.1, 0.5, 0.9] {
            timeline.apply(&mut world, timeline.duration * fraction);
            assert_same_draws(&format!("{name} at {fraction}"), &mut world);
        }
        demos += 1;
    }
    assert!(demos >= 8, "only {demos} demos found");
}

/// Every kind of item at once: the three paths by override, one- and two-sided, opaque and
/// transparent (a two-sided transparent object is two items, back faces first), at equal and
/// different depths.
#[test]
fn a_scene_mixing_every_kind_of_item_is_drawn_alike() {
    let mut world = engine::scenes::build("default").expect("the default scene");
    let cube = world.resource_mut::<MeshStore>().add(Mesh::cube(0.4));
    let modes = [ShadingMode::Phong, ShadingMode::Gouraud, ShadingMode::Flat];
    for k in 0..12 {
        let mut material = match k % 3 {
            0 => Material::glossy(Vec3::new(0.8, 0.3, 0.2)),
            1 => Material::transparent(Vec3::new(0.2, 0.5, 0.9), 0.5),
            _ => Material::matte(Vec3::splat(0.6)),
        };
        material.two_sided = k % 2 == 0;
        let x = (k % 4) as f64 - 1.5;
        world.spawn((
            cube,
            material,
            ShadingOverride(modes[k % 3]),
            Transform::from_translation(DVec3::new(x, 0.5, (k / 4) as f64 - 1.0)),
        ));
    }
    assert_same_draws("mixed", &mut world);
    let list = world.resource::<DrawList>();
    let fronts = list
        .transparent()
        .iter()
        .filter(|i| i.cull == Cull::Front)
        .count();
    assert!(fronts > 0, "no two-sided transparent object");
    for mode in modes {
        assert!(list.items.iter().any(|i| i.mode == mode), "no {mode} item");
    }
}
