//! Extraction: what the GPU needs this frame, read from the World after the schedule ran:
//! the draw list turned into GPU structs. The render side never owns scene state, and it
//! decides nothing about what is drawn: the draw-list stage did.

use bevy_ecs::prelude::*;
use glam::{DMat4, UVec2, Vec3};

use crate::error::EngineError;
use crate::limits::MAX_PROBES;
use crate::render::gpu_types::{
    LightRaw, MATERIAL_MIRROR, MATERIAL_NO_SHADOWS, MATERIAL_PROBE, MAX_SHADOW_VIEWS, NO_LIGHT,
    NO_SHADOW_LAYER, ObjectRaw, PROBE_INDEX_SHIFT, ProbeRaw, ShadowViewRaw, ViewRaw,
};
use crate::render::mirror::PlanarMirror;
use crate::render::shaders::LightKinds;
use crate::scene::{
    AmbientLight, AutoSummary, ClearColour, DrawItem, DrawList, EnvironmentProbes, GatheredLights,
    MeshHandle, OpticsSettings, RenderTargetSize, ShadowCaster, ShadowList, ShadowProjection,
};
use crate::systems::{RenderView, render_view};

/// Everything the passes read about the scene for one frame besides the [`DrawList`]'s
/// items themselves: the list turned into camera-relative GPU structs.
#[derive(Clone, Debug)]
pub struct FrameData {
    pub size: UVec2,
    pub camera: Entity,
    pub view: ViewRaw,
    pub lights: Vec<LightRaw>,
    /// The kinds of light present: selects the shader variant.
    pub kinds: LightKinds,
    /// Per-object data in draw order (the draw list's object numbers): the opaque objects
    /// first, so that draws sharing a state have consecutive objects.
    pub objects: Vec<ObjectRaw>,
    /// The ranges of `objects` that may differ from the objects of the frame extracted
    /// before with the same [`ObjectCache`] (`None`: any of them): the rest are that frame's,
    /// in the same place, and the GPU's copy of them stands.
    pub changed_objects: Option<Vec<std::ops::Range<u32>>>,
    /// Linear RGB.
    pub clear: Vec3,
    /// Entities the render camera's frustum culled.
    pub culled: usize,
    /// Lights evaluated, summed over the drawn objects.
    pub lights_evaluated: usize,
    /// What auto shading chose, when some object used it.
    pub auto: Option<AutoSummary>,
    /// The shadow maps of the frame, as the lookups read them (every view, drawn or not).
    pub shadow_views: Vec<ShadowViewRaw>,
    /// The views that draw something, each into its own atlas layer, in layer order.
    pub shadow_maps: Vec<ShadowMapDraw>,
    /// Every shadow map caster's world matrix relative to its view's origin, in the shadow
    /// list's order.
    pub casters: Vec<[[f32; 4]; 4]>,
    /// The atlas the maps are drawn into: the side of its layers (the largest map).
    pub atlas_size: u32,
    /// The camera the light clusters are cut from.
    pub cluster_view: crate::systems::clusters::ClusterView,
    /// The light clusters in their GPU form (empty: clusters off this frame).
    pub clusters: Vec<u32>,
    /// The planar mirror whose reflection the frame draws first, if it has one
    /// ([`crate::render::mirror`]).
    pub mirror: Option<PlanarMirror>,
    /// The environment probes the curved mirrors and glass read ([`crate::render::probes`]).
    pub probes: ProbeFrame,
}

/// The frame's environment probes.
#[derive(Clone, Debug, Default)]
pub struct ProbeFrame {
    /// Per probe, what the shading reads (empty: the frame has none).
    pub raws: Vec<ProbeRaw>,
    /// Each probe's object, in the same order.
    pub entities: Vec<Entity>,
    /// The side of each face in texels.
    pub size: u32,
    /// What to draw, when the cube maps must be drawn (again) this frame.
    pub redraw: Option<ProbeRedraw>,
}

/// What makes the probes' cube maps: when it equals the last one drawn, they are kept.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeKey {
    /// [`EnvironmentProbes::revision`]: changes with anything a probe shows.
    pub revision: u64,
    pub mesh_store: u64,
    pub size: u32,
    pub bounces: u32,
    /// The ambient light and the clear colour the faces are drawn with.
    pub ambient: [f32; 3],
    pub clear: [f32; 3],
    /// The sun's cascades the faces look their shadows up in (origin, matrix).
    pub cascades: Vec<(glam::DVec3, DMat4)>,
}

/// The probes' cube maps to draw this frame.
#[derive(Clone, Debug)]
pub struct ProbeRedraw {
    pub key: ProbeKey,
    /// Each probe's object, left out of its own cube.
    pub entities: Vec<Entity>,
    /// The surroundings' objects ([`EnvironmentProbes::surroundings`]), camera-relative.
    pub objects: Vec<ObjectRaw>,
    /// Six face views per probe, in layer order.
    pub faces: Vec<ViewRaw>,
    /// How many times the cube maps are drawn, each drawing reading the last: the scene's
    /// `probe_bounces` where probes see one another (at 2, a mirror or glass seen in a probe
    /// shows what its own probe's first drawing holds), else once (what a probed object
    /// seen in a probe's first drawing shows is black).
    pub passes: usize,
}

/// What makes a shadow map's content: when it equals the last one drawn into its layer, the
/// layer is kept. The map is drawn relative to its own origin (the casters' matrices and the
/// view's, in f64 and then f32), so everything it holds follows from this key alone: a
/// moving camera changes nothing here, and a kept map is the one a new renderer would draw.
#[derive(Clone, Debug, PartialEq)]
pub struct ShadowMapKey {
    /// The mesh store the casters' handles point into: a reloaded scene reuses handles.
    pub mesh_store: u64,
    pub origin: glam::DVec3,
    pub clip_from_origin: DMat4,
    pub map_size: u32,
    pub depth_bias: f32,
    pub slope_bias: f32,
    pub casters: Vec<ShadowCaster>,
}

/// One shadow map to draw (or keep).
#[derive(Clone, Debug)]
pub struct ShadowMapDraw {
    pub layer: u32,
    pub key: ShadowMapKey,
    /// Clip space of the light's view from positions relative to the map's origin: what the
    /// shadow pass draws the casters with.
    pub clip_from_map: [[f32; 4]; 4],
    /// Runs of casters sharing a mesh: instance ranges into [`FrameData::casters`].
    pub batches: Vec<(MeshHandle, std::ops::Range<u32>)>,
}

/// What a frame's objects were made from (see [`ObjectCache`]): the list's revision, the
/// camera position, the light count, whether any light cast shadows, the planar mirror and
/// the probes' objects.
type MadeFrom = (
    u64,
    glam::DVec3,
    usize,
    bool,
    Option<Entity>,
    [Option<Entity>; MAX_PROBES],
);

/// The objects' GPU data of the last frame extracted, kept so that the next frame makes anew
/// only the objects of the items that changed ([`DrawList::changed_items`]): with the camera
/// still, a frame's CPU cost and its upload follow what moved, not the scene.
#[derive(Default)]
pub struct ObjectCache {
    /// What `objects` were made from: the list's revision, the camera position they are
    /// relative to, the frame's light count and whether any light cast shadows.
    made_from: Option<MadeFrom>,
    /// The planar mirror's place in the list ([`crate::render::mirror::find`]) and what it
    /// was found in: the list's revision, the mesh store, and the found mirror's mesh
    /// revision (a mesh edited in place can stop being flat). The walk over the list is made
    /// again only when one of them changed.
    mirror: Option<((u64, u64, u64), Option<usize>)>,
    /// Handed to the frame ([`FrameData::objects`]) and back (see [`ObjectCache::keep`]).
    objects: Vec<ObjectRaw>,
    /// What the probes' cube maps on the GPU were drawn from.
    pub probes_drawn: Option<ProbeKey>,
}

impl ObjectCache {
    /// Takes the frame's objects back once the frame is drawn (a cache not given them back
    /// makes every object anew next time).
    pub fn keep(&mut self, frame: &mut FrameData) {
        self.objects = std::mem::take(&mut frame.objects);
    }
}

/// Reads the frame from the World after the pipeline schedule ran: the render camera and its
/// draw list, made camera-relative (positions have the camera's position subtracted in f64
/// before they become f32). An error when the frame asks for auto shading uncalibrated.
pub fn extract_frame(world: &mut World) -> Result<FrameData, EngineError> {
    extract_frame_with(world, &mut ObjectCache::default())
}

/// [`extract_frame`], making only the objects that changed since the frame `cache` was
/// given back from.
pub fn extract_frame_with(
    world: &mut World,
    cache: &mut ObjectCache,
) -> Result<FrameData, EngineError> {
    let RenderView {
        entity: camera_entity,
        camera,
        view,
        ..
    } = render_view(world)?;
    let list = world.resource::<DrawList>();
    list.check_drawable()?;
    let size = world.resource::<RenderTargetSize>().0;
    let ambient = world.resource::<AmbientLight>().0;
    let clear = world.resource::<ClearColour>().0;
    let gathered = world.resource::<GatheredLights>();
    let shadow_list = world.resource::<ShadowList>();
    let mut lights: Vec<LightRaw> = gathered
        .lights
        .iter()
        .map(|l| LightRaw::from_light(l, view.origin))
        .collect();
    let mesh_store = world.resource::<crate::scene::MeshStore>().id();
    let shadows = extract_shadows(shadow_list, view.origin, mesh_store, &mut lights)?;
    let shadow_lights = list
        .shadow_lights
        .map(|light| light.map_or(NO_LIGHT, u32::from));

    let cluster_view = crate::systems::clusters::ClusterView::of(&view, size);
    let clip_from_relative = cluster_view.clip_from_relative;
    let forward = view.forward();
    let view_raw = ViewRaw {
        clip_from_camera_relative: clip_from_relative.as_mat4().to_cols_array_2d(),
        ambient: ambient.extend(0.0).to_array(),
        forward: forward.as_vec3().to_array(),
        orthographic: camera.projection.is_orthographic() as u32,
        light_count: lights.len() as u32,
        shadow_atlas_size: shadows.atlas_size as f32,
        _pad: [0; 2],
        shadow_lights,
        cluster_dims: [0; 4],
        cluster_depth: [0.0; 4],
        eye: [0.0; 4],
    };
    let store = world.resource::<crate::scene::MeshStore>();
    let mesh_revision =
        |found: Option<usize>| found.map_or(0, |i| store.revision(list.items[i].mesh));
    let found = match cache.mirror {
        Some(((revision, store_id, mesh), found))
            if (revision, store_id) == (list.revision, store.id())
                && mesh == mesh_revision(found) =>
        {
            found
        }
        _ => crate::render::mirror::find(list, store),
    };
    cache.mirror = Some(((list.revision, store.id(), mesh_revision(found)), found));
    let mirror = found
        .and_then(|i| crate::render::mirror::plane_of(&list.items[i], store, view.origin))
        .and_then(|(entity, kr, plane)| {
            let view = crate::render::mirror::reflected_view(
                &view_raw,
                clip_from_relative,
                forward,
                plane,
            )?;
            Some(PlanarMirror { entity, kr, view })
        });
    let mirror_entity = mirror.map(|m| m.entity);

    let any_shadows = shadow_lights[0] != NO_LIGHT;
    let raw_of = |list: &DrawList, item: &DrawItem| {
        let mut object = ObjectRaw::new(
            DMat4::from(item.world_from_local),
            item.normal_matrix(),
            view.origin,
            &item.material,
            list.lights_of(item),
            lights.len(),
        );
        if any_shadows {
            if item.receives_shadows {
                object.flags[3] = shadow_slots(item);
            } else {
                object.flags[1] |= MATERIAL_NO_SHADOWS;
            }
        }
        object
    };
    let environment = world.resource::<EnvironmentProbes>();
    let probed: [Option<Entity>; MAX_PROBES] =
        std::array::from_fn(|k| environment.probes.get(k).map(|p| p.entity));
    let probe_flags = |object: &mut ObjectRaw, entity: Entity| {
        if let Some(k) = probed.iter().position(|&e| e == Some(entity)) {
            object.flags[1] |= MATERIAL_PROBE | ((k as u32) << PROBE_INDEX_SHIFT);
        }
    };
    let object_of = |item: &DrawItem| {
        let mut object = raw_of(list, item);
        if Some(item.entity) == mirror_entity {
            object.flags[1] |= MATERIAL_MIRROR;
            object.ka[3] = item.material.kr;
        } else {
            probe_flags(&mut object, item.entity);
        }
        object
    };
    // Clamped to their limits: a World built in code is not validated as a file is.
    let optics = world
        .get_resource::<OpticsSettings>()
        .copied()
        .unwrap_or_default();
    let probe_size = optics.probe_size.clamp(8, crate::limits::MAX_PROBE_SIZE);
    let bounces = (optics.probe_bounces).clamp(1, crate::limits::MAX_PROBE_BOUNCES);
    let mut probes = ProbeFrame {
        size: probe_size,
        ..ProbeFrame::default()
    };
    for probe in &environment.probes {
        let raw = crate::render::probes::probe_raw(
            probe,
            view.origin,
            optics.room,
            &probe.material,
            probe_size,
        );
        probes.raws.push(raw);
        probes.entities.push(probe.entity);
    }
    // Where the sun casts shadows, its cascades follow the camera: a probe drawn with them
    // is drawn again when they move (what it shows of the shadows is the camera's cascades').
    let cascades = shadow_list
        .views
        .iter()
        .filter(|v| v.projection == ShadowProjection::Cascade)
        .map(|v| (v.origin, v.clip_from_origin))
        .collect();
    let key = ProbeKey {
        revision: environment.revision,
        mesh_store: store.id(),
        size: probe_size,
        bounces,
        ambient: ambient.to_array(),
        clear: clear.to_array(),
        cascades,
    };
    if !probes.raws.is_empty() && cache.probes_drawn.as_ref() != Some(&key) {
        let surroundings = &environment.surroundings;
        let mut objects = Vec::with_capacity(surroundings.objects);
        for item in &surroundings.items {
            if item.object as usize == objects.len() {
                let mut object = raw_of(surroundings, item);
                probe_flags(&mut object, item.entity);
                objects.push(object);
            }
        }
        let faces = (environment.probes.iter())
            .flat_map(|p| {
                crate::render::probes::face_views(
                    &view_raw,
                    p.centre - view.origin,
                    p.near,
                    probe_size,
                )
            })
            .collect();
        probes.redraw = Some(ProbeRedraw {
            entities: environment.probes.iter().map(|p| p.entity).collect(),
            objects,
            faces,
            // Probes that see others (opaque ones: the probes draw opaque objects only):
            // drawn again, each time reading the last drawing.
            passes: if environment.probes.len() > 1 && environment.probes.iter().any(|p| p.opaque) {
                bounces as usize
            } else {
                1
            },
            key: key.clone(),
        });
        cache.probes_drawn = Some(key);
    }
    // The objects of the cache stand where they were made from the list's revision before
    // (or this one), relative to the same camera position, with the same lights.
    let made_from = (
        list.revision,
        view.origin,
        lights.len(),
        any_shadows,
        mirror_entity,
        probed,
    );
    let mut objects = std::mem::take(&mut cache.objects);
    let standing = cache
        .made_from
        .filter(|m| {
            (m.1, m.2, m.3, m.4, m.5)
                == (
                    made_from.1,
                    made_from.2,
                    made_from.3,
                    made_from.4,
                    made_from.5,
                )
        })
        .filter(|_| objects.len() == list.objects)
        .map(|m| m.0);
    let changed_items = match (standing, &list.changed_items) {
        (Some(revision), _) if revision == list.revision => Some(&[][..]),
        (Some(revision), Some((from, ranges))) if revision == *from => Some(&ranges[..]),
        _ => None,
    };
    cache.made_from = Some(made_from);
    let changed_objects = match changed_items {
        Some(ranges) => {
            let mut changed = Vec::with_capacity(ranges.len());
            for range in ranges {
                let items = &list.items[range.start as usize..range.end as usize];
                let (Some(first), Some(last)) = (items.first(), items.last()) else {
                    continue;
                };
                for item in items {
                    objects[item.object as usize] = object_of(item);
                }
                changed.push(first.object..last.object + 1);
            }
            Some(changed)
        }
        None => {
            objects.clear();
            objects.reserve(list.objects);
            for item in &list.items {
                if item.object as usize == objects.len() {
                    objects.push(object_of(item));
                }
            }
            None
        }
    };
    Ok(FrameData {
        size,
        camera: camera_entity,
        view: view_raw,
        kinds: LightKinds::of(&gathered.lights, any_shadows),
        lights,
        objects,
        changed_objects,
        clear,
        culled: list.culled,
        lights_evaluated: list.lights_evaluated,
        auto: list.auto,
        shadow_views: shadows.views,
        shadow_maps: shadows.maps,
        casters: shadows.casters,
        atlas_size: shadows.atlas_size,
        cluster_view,
        clusters: Vec::new(),
        mirror,
        probes,
    })
}

/// An object's shadow slots (see [`DrawItem::shadow_slots`]) as the GPU reads them
/// (`ObjectRaw::flags.w`): one light index in each 16-bit half, [`NO_LIGHT`] for none.
fn shadow_slots(item: &DrawItem) -> u32 {
    let [low, high] = item
        .shadow_slots
        .map(|light| light.map_or(NO_LIGHT, u32::from) & 0xffff);
    low | (high << 16)
}

struct ExtractedShadows {
    views: Vec<ShadowViewRaw>,
    maps: Vec<ShadowMapDraw>,
    casters: Vec<[[f32; 4]; 4]>,
    atlas_size: u32,
}

/// The shadow list made ready for the GPU: every view for the lookups, camera-relative (each
/// light's `shadow_first`/`shadow_count` set), and a layer for each view that draws
/// something, relative to its own origin.
fn extract_shadows(
    list: &ShadowList,
    origin: glam::DVec3,
    mesh_store: u64,
    lights: &mut [LightRaw],
) -> Result<ExtractedShadows, EngineError> {
    if list.views.len() > MAX_SHADOW_VIEWS {
        return Err(EngineError::InvalidScene(format!(
            "{} shadow maps in one frame, past the most the renderer holds ({MAX_SHADOW_VIEWS}): \
             fewer lights with shadows, or fewer cascades",
            list.views.len()
        )));
    }
    let atlas_size = list
        .views
        .iter()
        .filter(|v| !v.casters.is_empty())
        .map(|v| v.map_size)
        .max()
        .unwrap_or(1);
    let mut out = ExtractedShadows {
        views: Vec::with_capacity(list.views.len()),
        maps: Vec::new(),
        casters: vec![[[0.0; 4]; 4]; list.casters.len()],
        atlas_size,
    };
    for view in &list.views {
        let range = view.casters.start as usize..view.casters.end as usize;
        for (out, caster) in out.casters[range.clone()]
            .iter_mut()
            .zip(&list.casters[range])
        {
            let mut relative = caster.world_from_local;
            relative.translation -= view.origin;
            *out = DMat4::from(relative).as_mat4().to_cols_array_2d();
        }
    }
    for (light, range) in list.light_views.iter().enumerate() {
        if let Some(raw) = lights.get_mut(light) {
            raw.shadow_first = range.start;
            raw.shadow_count = range.end - range.start;
        }
    }
    for view in &list.views {
        // The lookups' matrix: from camera-relative positions, through the map's origin.
        let clip = (view.clip_from_origin * DMat4::from_translation(origin - view.origin))
            .as_mat4()
            .to_cols_array_2d();
        let layer = if view.casters.is_empty() {
            NO_SHADOW_LAYER
        } else {
            let layer = out.maps.len() as u32;
            let mut batches: Vec<(MeshHandle, std::ops::Range<u32>)> = Vec::new();
            for (i, caster) in list.casters_of(view).iter().enumerate() {
                let index = view.casters.start + i as u32;
                match batches.last_mut() {
                    Some((mesh, run)) if *mesh == caster.mesh && run.end == index => run.end += 1,
                    _ => batches.push((caster.mesh, index..index + 1)),
                }
            }
            out.maps.push(ShadowMapDraw {
                layer,
                key: ShadowMapKey {
                    mesh_store,
                    origin: view.origin,
                    clip_from_origin: view.clip_from_origin,
                    map_size: view.map_size,
                    depth_bias: view.depth_bias,
                    slope_bias: view.slope_bias,
                    casters: list.casters_of(view).to_vec(),
                },
                clip_from_map: view.clip_from_origin.as_mat4().to_cols_array_2d(),
                batches,
            });
            layer
        };
        out.views.push(ShadowViewRaw {
            clip_from_camera_relative: clip,
            params: [
                view.split_far.min(f32::MAX as f64) as f32,
                view.texel_size as f32,
                view.normal_bias,
                view.map_size as f32 / atlas_size as f32,
            ],
            info: [
                layer,
                view.filter.code(),
                (view.projection == ShadowProjection::Cascade) as u32,
                view.map_size,
            ],
        });
    }
    Ok(out)
}
