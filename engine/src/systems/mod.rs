//! The CPU stages of the pipeline as bevy_ecs systems, in one schedule of ordered sets.
//!
//! Each stage's output is a computed component or resource in `scene` (see
//! `scene::computed`); the last stage, the draw list, is what the renderer, the reference,
//! the inspector and the benchmark read.
//!
//! The order departs from a literal reading of the pipeline in one place: the camera matrices
//! (projection) are computed *before* frustum culling, because culling tests bounds against
//! the planes of those very matrices; computing them twice would be the alternative.

mod animate;
pub mod auto_shading;
mod bounds;
mod cull;
mod draw_list;
mod lights;
mod probes;
mod project;
mod propagate;
pub(crate) mod shadows;
mod view;

pub use animate::{animate_players, pose_meshes};
pub use auto_shading::ShadingCosts;
pub use bounds::bounds_compute_world;
pub use cull::{Frustum, cull_frustum};
pub use draw_list::{back_to_front, draw_list_build};
pub use lights::clusters;
pub use lights::{
    INFLUENCE_THRESHOLD, LightGrid, gather_lights, influence_radius, light_reaches,
    lights_assign_to_objects,
};
pub use probes::probes_build;
pub use project::project_cameras;
pub use propagate::propagate_transforms;
pub use shadows::{CUBE_FACES, MAX_CONE_MAP_HALF_ANGLE, shadow_views_build};
pub use view::{RenderView, render_camera, render_view, run_pipeline};

use bevy_ecs::batching::BatchingStrategy;
use bevy_ecs::prelude::*;
use bevy_ecs::query::{IterQueryData, QueryFilter};
use bevy_ecs::schedule::ScheduleLabel;
use bevy_tasks::{ComputeTaskPool, TaskPoolBuilder};

/// The stages, in the order they run each frame.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PipelineSet {
    /// Animation players' clips → the local transforms and morph weights they animate.
    Animate,
    /// Local transforms → world matrices, changed subtrees only; the world bounds of the
    /// drawables that moved with them.
    PropagateTransforms,
    /// Joints' world transforms and morph weights → each deformed mesh's posed vertices.
    Pose,
    /// Mesh bounds → world-space bounds, for drawables whose mesh changed.
    WorldBounds,
    /// Camera matrices: view, projection (reverse-Z), view-projection.
    Projection,
    /// Bounds against each camera's six frustum planes.
    FrustumCull,
    /// Light components → the frame's lights, and per visible object the lights that reach
    /// it.
    GatherLights,
    /// The render camera's sorted draw items: what every consumer of the frame reads.
    DrawList,
    /// The shadow maps of the lights that cast shadows, and what each one draws.
    ShadowViews,
    /// The curved mirrors' and glass objects' environment probes, and what they draw.
    Probes,
}

/// The label of the schedule that [`pipeline_schedule`] builds.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct PipelineSchedule;

/// The thread pool the stages' parallel loops run on, started on first use: one thread per
/// core (the thread that waits on a loop runs tasks too), or `ENGINE_THREADS` of them (1 runs
/// every stage on the calling thread, as for measuring what the threads bring).
pub(crate) fn compute_pool() -> &'static ComputeTaskPool {
    ComputeTaskPool::get_or_init(|| {
        let threads = std::env::var("ENGINE_THREADS")
            .ok()
            .and_then(|n| n.parse().ok())
            .filter(|&n: &usize| n > 0)
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        TaskPoolBuilder::new()
            .num_threads(threads)
            .thread_name("engine compute".into())
            .build()
    })
}

/// Loops over fewer items than this run on the calling thread: below it, handing batches to
/// the pool costs more than it saves.
pub(crate) const PARALLEL_MIN_ITEMS: usize = 4096;

/// How the stages' parallel queries split their work: a few batches per thread, so that a
/// thread slowed by something else does not hold up the rest, and never tiny ones.
fn batching() -> BatchingStrategy {
    BatchingStrategy::new()
        .batches_per_thread(4)
        .min_batch_size(PARALLEL_MIN_ITEMS / 4)
}

/// Runs `f` on every item of `query`: in parallel on [`compute_pool`] when there are enough
/// items to pay for handing out batches, on the calling thread otherwise. `init` makes the
/// scratch state of each batch.
pub(crate) fn for_each_item<'s, D: IterQueryData, F: QueryFilter, T>(
    query: &mut Query<'_, 's, D, F>,
    init: impl Fn() -> T + Send + Sync + Clone,
    f: impl for<'a> Fn(&mut T, D::Item<'a, 's>) + Send + Sync + Clone,
) {
    // An upper bound: the rows of the matched tables.
    let items = query.iter().size_hint().1.unwrap_or(usize::MAX);
    if items < PARALLEL_MIN_ITEMS || compute_pool().thread_num() < 2 {
        let mut state = init();
        // `for_each`, not a `for` loop: bevy runs it table by table, `next` item by item.
        query.iter_mut().for_each(|item| f(&mut state, item));
    } else {
        query
            .par_iter_mut()
            .batching_strategy(batching())
            .for_each_init(init, f);
    }
}

/// Whether any entity matches `query`: for change filters, the scan of an unchanged frame.
/// By `for_each`, which bevy runs table by table over the change ticks; `is_empty` goes item
/// by item (`next`), several times slower when nothing matches, the usual case.
pub(crate) fn any_match<F: QueryFilter>(query: &Query<'_, '_, (), F>) -> bool {
    let mut any = false;
    query.iter().for_each(|()| any = true);
    any
}

/// The schedule that prepares a World for rendering; run it once per frame.
///
/// The stages run one after another (each needs the previous one's output) on the calling
/// thread; within a stage, the loops over entities run in parallel on `compute_pool`.
pub fn pipeline_schedule() -> Schedule {
    let mut schedule = Schedule::new(PipelineSchedule);
    schedule.set_executor(bevy_ecs::schedule::SingleThreadedExecutor::new());
    schedule.configure_sets(
        (
            PipelineSet::Animate,
            PipelineSet::PropagateTransforms,
            PipelineSet::Pose,
            PipelineSet::WorldBounds,
            PipelineSet::Projection,
            PipelineSet::FrustumCull,
            PipelineSet::GatherLights,
            PipelineSet::DrawList,
            PipelineSet::ShadowViews,
            PipelineSet::Probes,
        )
            .chain(),
    );
    schedule.add_systems((
        animate_players.in_set(PipelineSet::Animate),
        propagate_transforms.in_set(PipelineSet::PropagateTransforms),
        pose_meshes.in_set(PipelineSet::Pose),
        bounds_compute_world.in_set(PipelineSet::WorldBounds),
        project_cameras.in_set(PipelineSet::Projection),
        cull_frustum.in_set(PipelineSet::FrustumCull),
        (gather_lights, lights_assign_to_objects)
            .chain()
            .in_set(PipelineSet::GatherLights),
        draw_list_build.in_set(PipelineSet::DrawList),
        shadow_views_build.in_set(PipelineSet::ShadowViews),
        probes_build.in_set(PipelineSet::Probes),
    ));
    schedule
}

#[cfg(test)]
mod tests {
    use bevy_ecs::prelude::*;

    use crate::scene::{Camera, MeshHandle, Transform};
    use crate::scene::{ObjectLights, VisibleEntities};
    use crate::systems::run_pipeline;

    #[test]
    fn an_unchanged_frame_recomputes_no_visibility_and_no_light_lists() {
        let mut world = crate::scenes::default_scene();
        run_pipeline(&mut world);
        world.clear_trackers();
        run_pipeline(&mut world);
        let mut cameras = world.query_filtered::<Ref<VisibleEntities>, With<Camera>>();
        assert!(
            cameras.iter(&world).all(|v| !v.is_changed()),
            "culling ran on an unchanged frame"
        );
        let mut lists = world.query::<Ref<ObjectLights>>();
        assert!(
            lists.iter(&world).all(|l| !l.is_changed()),
            "light lists were reassigned on an unchanged frame"
        );

        // Moving an object far away is noticed the next frame: it leaves the visible set.
        let mut objects = world.query_filtered::<Entity, With<MeshHandle>>();
        let object = objects.iter(&world).next().unwrap();
        world.get_mut::<Transform>(object).unwrap().translation.x = 1e4;
        world.clear_trackers();
        run_pipeline(&mut world);
        let visible = world
            .query_filtered::<&VisibleEntities, With<Camera>>()
            .single(&world)
            .unwrap()
            .0
            .clone();
        assert!(
            !visible.contains(&object),
            "the moved object is still listed as visible"
        );
    }

    /// The draw list stands on an unchanged frame, and follows a changed material, an
    /// override that comes or goes, and a camera's shading.
    #[test]
    fn the_draw_list_is_rebuilt_only_when_something_it_reads_changed() {
        use crate::lighting::ShadingMode;
        use crate::scene::{DrawList, Material, Shading, ShadingOverride};
        let mut world = crate::scenes::default_scene();
        run_pipeline(&mut world);
        let rebuilt = |world: &mut World, change: &dyn Fn(&mut World)| {
            world.clear_trackers();
            change(world);
            run_pipeline(world);
            world.is_resource_changed::<DrawList>()
        };
        assert!(
            !rebuilt(&mut world, &|_| {}),
            "rebuilt on an unchanged frame"
        );
        let object = world
            .query_filtered::<Entity, With<MeshHandle>>()
            .iter(&world)
            .next()
            .unwrap();
        let set_kd = |world: &mut World| {
            world.get_mut::<Material>(object).unwrap().kd = glam::Vec3::new(0.1, 0.2, 0.3);
        };
        assert!(rebuilt(&mut world, &set_kd), "a material change was missed");
        let item = world.resource::<DrawList>().item(object).unwrap().clone();
        assert_eq!(item.material.kd, glam::Vec3::new(0.1, 0.2, 0.3));
        let add_override = |world: &mut World| {
            world
                .entity_mut(object)
                .insert(ShadingOverride(ShadingMode::Flat));
        };
        assert!(rebuilt(&mut world, &add_override));
        assert_eq!(
            world.resource::<DrawList>().item(object).unwrap().mode,
            ShadingMode::Flat
        );
        let remove_override = |world: &mut World| {
            world.entity_mut(object).remove::<ShadingOverride>();
        };
        assert!(
            rebuilt(&mut world, &remove_override),
            "a removed override was missed"
        );
        assert_eq!(
            world.resource::<DrawList>().item(object).unwrap().mode,
            ShadingMode::Phong
        );
        let gouraud = |world: &mut World| {
            for mut camera in world.query::<&mut Camera>().iter_mut(world) {
                camera.shading = Shading::Fixed(ShadingMode::Gouraud);
            }
        };
        assert!(rebuilt(&mut world, &gouraud));
        assert!(
            world
                .resource::<DrawList>()
                .items
                .iter()
                .all(|i| i.mode == ShadingMode::Gouraud)
        );
        assert!(
            !rebuilt(&mut world, &|_| {}),
            "rebuilt on an unchanged frame"
        );
    }

    /// Every visible object's list equals a brute-force test of every light against its
    /// bounds, frame after frame, while objects drift (within and across the light grid's
    /// cells, where their list regions let assignment skip them) or jump, lights move, change
    /// range, come and go, and objects leave the view and come back.
    #[test]
    fn light_lists_match_a_brute_force_assignment_through_moves_and_light_changes() {
        use crate::scene::GatheredLights;
        use crate::scene::{
            Attenuation, DirectionalLight, Material, Mesh, MeshStore, PointLight, SpotLight,
            WorldBounds,
        };
        use crate::systems::light_reaches;
        use glam::DVec3;

        let mut random = crate::random::SplitMix64(21);
        let mut world = crate::scene::new_world();
        let cube = world.resource_mut::<MeshStore>().add(Mesh::cube(0.5));
        let objects: Vec<Entity> = (0..600)
            .map(|_| {
                let (x, z) = (random.range(-40.0, 40.0), random.range(-40.0, 40.0));
                world
                    .spawn((cube, Material::default(), Transform::from_xyz(x, 0.0, z)))
                    .id()
            })
            .collect();
        let mut lights: Vec<Entity> = (0..12)
            .map(|_| {
                let (x, z) = (random.range(-40.0, 40.0), random.range(-40.0, 40.0));
                let light = PointLight {
                    range: Some(random.range(2.0, 9.0) as f32),
                    ..Default::default()
                };
                world.spawn((light, Transform::from_xyz(x, 1.0, z))).id()
            })
            .collect();
        world.spawn((DirectionalLight::default(), Transform::IDENTITY));
        let spot = SpotLight {
            range: Some(15.0),
            ..Default::default()
        };
        let spot = world
            .spawn((
                spot,
                Transform::from_xyz(10.0, 5.0, 0.0).looking_at(DVec3::ZERO, DVec3::Y),
            ))
            .id();
        let camera = world
            .spawn((
                Camera::default(),
                Transform::from_xyz(0.0, 90.0, 1.0).looking_at(DVec3::ZERO, DVec3::Y),
            ))
            .id();
        let mut skipped_checks = 0;
        for frame in 0..60 {
            for &object in &objects {
                let mut t = world.get_mut::<Transform>(object).unwrap();
                if random.next_f64() < 0.03 {
                    t.translation.x = random.range(-40.0, 40.0); // a jump
                } else {
                    t.translation.x += random.range(-0.4, 0.4);
                    t.translation.z += random.range(-0.4, 0.4);
                }
            }
            match frame % 10 {
                3 => {
                    let light = lights[frame % lights.len()];
                    world.get_mut::<Transform>(light).unwrap().translation.x += 3.0;
                }
                5 => {
                    let light = lights[(frame + 1) % lights.len()];
                    world.get_mut::<PointLight>(light).unwrap().range = Some(12.0);
                }
                7 if frame < 40 => {
                    let light = lights.remove(0);
                    world.despawn(light);
                    let light = PointLight {
                        range: Some(6.0),
                        ..Default::default()
                    };
                    let at = Transform::from_xyz(random.range(-30.0, 30.0), 1.0, 0.0);
                    lights.push(world.spawn((light, at)).id());
                }
                _ => {}
            }
            // For a few frames the camera looks away: objects leave the view, and come back
            // after the lights changed (one replaced, so their indices moved).
            let look = if (25..29).contains(&frame) { 1e4 } else { 0.0 };
            *world.get_mut::<Transform>(camera).unwrap() = Transform::from_xyz(look, 90.0, 1.0)
                .looking_at(DVec3::new(look, 0.0, 0.0), DVec3::Y);
            if frame == 45 {
                // A spot reaching everywhere (no range, no falloff): whether it lights an
                // object depends on where the object is, in every cell.
                let mut spot = world.get_mut::<SpotLight>(spot).unwrap();
                spot.range = None;
                spot.attenuation = Attenuation {
                    a0: 1.0,
                    a1: 0.0,
                    a2: 0.0,
                };
            }
            run_pipeline(&mut world);

            let gathered = world.resource::<GatheredLights>().clone();
            let mut query =
                world.query::<(&WorldBounds, &crate::scene::ViewVisibility, &ObjectLights)>();
            for (bounds, visible, list) in query.iter(&world) {
                if !visible.0 {
                    skipped_checks += 1;
                    continue; // keeps a stale list until seen again
                }
                let expected: Vec<u16> = (0..gathered.lights.len())
                    .filter(|&i| {
                        light_reaches(&gathered.lights[i], gathered.reach[i], &bounds.aabb())
                    })
                    .map(|i| i as u16)
                    .collect();
                assert_eq!(
                    list.0.as_ref(),
                    Some(&expected),
                    "frame {frame}: {bounds:?}"
                );
            }
        }
        assert!(skipped_checks > 1000, "the camera never looked away");
    }

    #[test]
    fn moving_one_object_rebuilds_its_light_list_only_and_moving_the_camera_none() {
        let mut world = crate::scenes::spheres_scene(20, 8);
        run_pipeline(&mut world);
        let mut spheres = world.query_filtered::<(Entity, &Transform), With<MeshHandle>>();
        // The corner sphere at (−9.5, 0, −9.5), out of reach of the light at (7.07, 2, 7.07)
        // (range 10), moves next to that light.
        let moved = spheres
            .iter(&world)
            .find(|(_, t)| t.translation == glam::DVec3::new(-9.5, 0.0, -9.5))
            .map(|(e, _)| e)
            .expect("the corner sphere");
        world.get_mut::<Transform>(moved).unwrap().translation = glam::DVec3::new(7.0, 1.0, 7.0);
        world.clear_trackers();
        run_pipeline(&mut world);
        let changed: Vec<Entity> = world
            .query::<(Entity, Ref<ObjectLights>)>()
            .iter(&world)
            .filter(|(_, l)| l.is_changed())
            .map(|(e, _)| e)
            .collect();
        assert_eq!(
            changed,
            vec![moved],
            "only the moved sphere's lights differ"
        );
        // The camera moving a little changes no object's lights (they are world-space).
        let mut cameras = world.query_filtered::<&mut Transform, With<Camera>>();
        cameras.single_mut(&mut world).unwrap().translation.x += 0.5;
        world.clear_trackers();
        run_pipeline(&mut world);
        let mut lists = world.query::<Ref<ObjectLights>>();
        assert!(lists.iter(&world).all(|l| !l.is_changed()));
    }
}
