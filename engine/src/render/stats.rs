//! What a frame reports: its counts ([`FrameStats`]), where its time went ([`FrameTiming`]),
//! and what it gives back ([`FrameResult`]).

use crate::render::extract::FrameData;
use crate::render::shaders::LightKinds;
use crate::scene::{AutoSummary, DrawList, MeshStore};

/// Counts of the last frame, for logs, the viewer's overlay and the benchmark.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameStats {
    /// Draw calls: one per instanced batch (one per object with instancing off; a two-sided
    /// transparent object takes two).
    pub draws: usize,
    /// Objects drawn.
    pub objects: usize,
    /// Bytes of view, light and object data uploaded (unchanged data is not).
    pub uploaded_bytes: usize,
    /// Of those, the objects' data: what grows with the objects that moved or changed.
    pub uploaded_object_bytes: usize,
    /// Drawable entities the frustum culled.
    pub culled: usize,
    /// Lights in the frame.
    pub lights: usize,
    /// Lights evaluated, summed over the objects drawn (what light culling saves).
    pub lights_evaluated: usize,
    pub triangles: usize,
    /// The light kinds the shader variant was built for (spot and Warn code only if present).
    pub light_kinds: LightKinds,
    /// What the auto mode chose, when it was on.
    pub auto: Option<AutoSummary>,
    /// Shadow maps the frame's lookups read (those that draw something).
    pub shadow_maps: usize,
    /// Of those, the ones drawn this frame (the rest were kept from earlier frames).
    pub shadow_maps_drawn: usize,
    /// Environment probes the frame's curved mirrors and glass read.
    pub probes: usize,
    /// Probe cube faces drawn this frame (0 when the probes were kept from earlier frames).
    pub probe_faces_drawn: usize,
    /// MSAA samples per pixel the frame was drawn with (1: none).
    pub samples: u32,
    /// Light clusters, when the frame used them: how many lights a cluster lists, mean and
    /// largest over the clusters (an upper bound on what a Phong fragment evaluates: it keeps
    /// only those also on its object's list); zero otherwise.
    pub cluster_lights_mean: f64,
    pub cluster_lights_max: u32,
    /// Whether this frame built its clusters (the camera, the size or a light changed).
    pub clusters_rebuilt: bool,
    /// Whether the frame's Phong fragments read the light clusters
    /// ([`Renderer::cluster_lists`] holds them).
    ///
    /// [`Renderer::cluster_lists`]: crate::render::Renderer::cluster_lists
    pub clustered: bool,
}

/// Where a frame's time went (wall clock, and GPU time where the adapter has timestamps).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameTiming {
    /// The scene passes on the GPU, from timestamp queries (None where the adapter has none,
    /// and for frames read back to the CPU).
    pub gpu: Option<std::time::Duration>,
    /// The ECS systems of the pipeline schedule.
    pub systems: std::time::Duration,
    /// Systems, extraction, uploads and command recording: everything before the submit.
    pub cpu: std::time::Duration,
    /// The whole frame, from the schedule to the GPU going idle; for a frame left in flight
    /// ([`Renderer::render_submit`]), to the submit (including the wait for the frame before
    /// the last).
    ///
    /// [`Renderer::render_submit`]: crate::render::Renderer::render_submit
    pub total: std::time::Duration,
}

impl FrameStats {
    /// The counts `frame` and `list` give before the frame is recorded (what recording and
    /// the light clusters add is filled in after).
    pub fn of(frame: &FrameData, list: &DrawList, store: &MeshStore, samples: u32) -> Self {
        let triangles = (list.items.iter())
            .filter_map(|item| store.get(item.mesh))
            .map(|m| m.triangle_count())
            .sum();
        Self {
            draws: 0,
            objects: frame.objects.len(),
            uploaded_bytes: 0,
            uploaded_object_bytes: 0,
            culled: frame.culled,
            lights: frame.lights.len(),
            lights_evaluated: frame.lights_evaluated,
            triangles,
            light_kinds: frame.kinds,
            auto: frame.auto,
            shadow_maps: frame.shadow_maps.len(),
            shadow_maps_drawn: 0,
            probes: frame.probes.raws.len(),
            probe_faces_drawn: 0,
            samples,
            cluster_lights_mean: 0.0,
            cluster_lights_max: 0,
            clusters_rebuilt: false,
            clustered: false,
        }
    }
}

/// What a frame gives back.
pub struct FrameResult {
    /// With [`FrameEnd::ReadBack`]: tightly packed rows in the request's format.
    ///
    /// [`FrameEnd::ReadBack`]: crate::render::FrameEnd::ReadBack
    pub pixels: Option<Vec<u8>>,
    pub timing: FrameTiming,
}
