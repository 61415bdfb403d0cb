//! The buffers and bind groups a frame's draws read: the view and lights (group 0), every drawn
//! object's data in one storage buffer in draw order (group 1; an instanced draw reads a run of
//! it by instance index), the material texture (group 2). Only what changed is uploaded.

use std::collections::HashMap;
use std::mem::size_of;

use crate::limits::MAX_LIGHTS;
use crate::limits::MAX_PROBES;
use crate::render::extract::FrameData;
use crate::render::formats::OutputFormat;
use crate::render::gpu_types::{
    LightRaw, MAX_SHADOW_VIEWS, ObjectRaw, ProbeRaw, ShadowViewRaw, ViewRaw,
};
use crate::render::shadow_maps::ShadowMaps;
use crate::render::targets::Targets;
use crate::scene::{AddressMode, Texture, TextureHandle, TextureStore};

pub struct FrameBindings {
    pub view_layout: wgpu::BindGroupLayout,
    pub object_layout: wgpu::BindGroupLayout,
    pub texture_layout: wgpu::BindGroupLayout,
    view_buffer: wgpu::Buffer,
    light_buffer: wgpu::Buffer,
    shadow_view_buffer: wgpu::Buffer,
    pub view_bind_group: wgpu::BindGroup,
    /// The shadow atlas the view bind group holds ([`ShadowMaps::generation`]).
    bound_atlas: u64,
    uploaded_shadow_views: Vec<ShadowViewRaw>,
    object_buffer: wgpu::Buffer,
    pub object_bind_group: wgpu::BindGroup,
    object_capacity: usize,
    /// The light clusters (group 1, binding 1), in u32s.
    cluster_buffer: wgpu::Buffer,
    cluster_capacity: usize,
    uploaded_clusters: Vec<u32>,
    /// What the GPU buffers hold now: unchanged data is not uploaded again.
    uploaded_view: Option<ViewRaw>,
    uploaded_lights: Vec<LightRaw>,
    uploaded_objects: Vec<ObjectRaw>,
    /// Bytes written by the last [`FrameBindings::upload`] (view, lights and objects).
    pub uploaded_bytes: usize,
    /// Of those, the objects' data.
    pub uploaded_object_bytes: usize,
    textures: GpuTextures,
    /// A black texel: the reflection picture the view group binds where there is none.
    black: wgpu::TextureView,
    /// The planar reflection's targets and buffers, once a frame had a mirror.
    reflection: Option<ReflectionTargets>,
    /// Object buffers made so far (the reflection's object group holds the latest).
    object_buffers: u64,
    /// The reflection pass's groups 0 and 1, for the frame being drawn (None without a
    /// mirror).
    pub reflection_groups: Option<(wgpu::BindGroup, wgpu::BindGroup)>,
    /// What every view group binds of the environment probes: their faces (a black layer
    /// before any), the sampler and the probes' data.
    probe_black: wgpu::TextureView,
    probe_sampler: wgpu::Sampler,
    probe_buffer: wgpu::Buffer,
    uploaded_probes: Vec<ProbeRaw>,
    /// The probes' cube maps and what drawing them reads, once a frame had probes.
    pub probes: Option<ProbeTargets>,
    /// Cube-map textures made so far: the view groups bind the latest.
    probe_generation: u64,
    /// The probe pass's groups on a frame that draws the probes: group 0 per face reading
    /// the black layer, the first texture or the second for the probes, and group 1.
    pub probe_groups: Option<ProbeGroups>,
}

/// What the probe pass binds (see [`FrameBindings::probe_groups`]).
pub struct ProbeGroups {
    /// Group 0 per face, reading the probes from: nothing (black), texture 0, texture 1.
    pub faces: [Vec<wgpu::BindGroup>; 3],
    pub objects: wgpu::BindGroup,
}

/// The environment probes' cube maps ([`crate::render::probes`]): six layers of `size`²
/// 8-bit sRGB per probe, twice (where probes see one another they are drawn again, each
/// drawing reading the last; the frame reads the second texture), a depth target of
/// one face, each face's view, and the objects the faces draw with a light-cluster list that
/// sends every fragment to its object's lights.
pub struct ProbeTargets {
    pub size: u32,
    /// Probes the textures have room for.
    pub capacity: usize,
    /// The first drawing's faces and the last one's (what the frame reads).
    faces: [wgpu::TextureView; 2],
    /// Each texture's layers' views, to draw into.
    pub layer_views: [Vec<wgpu::TextureView>; 2],
    pub depth_view: wgpu::TextureView,
    face_buffers: Vec<wgpu::Buffer>,
    object_buffer: wgpu::Buffer,
    object_capacity: usize,
    no_clusters: wgpu::Buffer,
}

impl ProbeTargets {
    fn new(device: &wgpu::Device, queue: &wgpu::Queue, size: u32, capacity: usize) -> Self {
        let layers = 6 * capacity as u32;
        let texture = || {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some("probe faces"),
                size: wgpu::Extent3d {
                    width: size,
                    height: size,
                    // Not six a probe: GL would make it a cube (see `atlas_layers`).
                    depth_or_array_layers: crate::render::shadow_maps::atlas_layers(
                        layers as usize,
                    ),
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: OutputFormat::Srgb8.texture_format(),
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            })
        };
        let textures = [texture(), texture()];
        let layer_views = textures.each_ref().map(|texture| {
            (0..layers)
                .map(|layer| {
                    texture.create_view(&wgpu::TextureViewDescriptor {
                        label: Some("probe face"),
                        dimension: Some(wgpu::TextureViewDimension::D2),
                        base_array_layer: layer,
                        array_layer_count: Some(1),
                        ..Default::default()
                    })
                })
                .collect()
        });
        let faces = textures.each_ref().map(|texture| {
            texture.create_view(&wgpu::TextureViewDescriptor {
                label: Some("probe faces"),
                dimension: Some(wgpu::TextureViewDimension::D2Array),
                ..Default::default()
            })
        });
        let depth = Targets::new(
            device,
            glam::UVec2::splat(size),
            OutputFormat::Srgb8,
            1,
            false,
        );
        let face_buffers = (0..layers)
            .map(|_| uniform_buffer(device, "probe face view", size_of::<ViewRaw>() as u64))
            .collect();
        let object_capacity = 64;
        Self {
            size,
            capacity,
            faces,
            layer_views,
            depth_view: depth.depth_view,
            face_buffers,
            object_buffer: object_buffer(device, object_capacity),
            object_capacity,
            no_clusters: no_cluster_list(device, queue),
        }
    }
}

/// What the planar reflection pass draws into and reads: its picture (what the mirror
/// samples) and depth at the frame's size, its view, and a light-cluster list that sends
/// every fragment to its object's own lights (the frame's clusters are cut from the camera,
/// not from the reflected one).
pub struct ReflectionTargets {
    size: glam::UVec2,
    /// Single-sampled 8-bit sRGB colour and depth: the frame's own kind of targets.
    pub targets: Targets,
    view_buffer: wgpu::Buffer,
    no_clusters: wgpu::Buffer,
    /// What `view_buffer` holds.
    uploaded_view: Option<ViewRaw>,
    /// The atlas generation, object buffer and size the reflection's bind groups were made
    /// for.
    groups_made_from: Option<(u64, u64, glam::UVec2, u64)>,
}

impl ReflectionTargets {
    fn new(device: &wgpu::Device, queue: &wgpu::Queue, size: glam::UVec2) -> Self {
        let targets = Targets::new(
            device,
            size.max(glam::UVec2::ONE),
            OutputFormat::Srgb8,
            1,
            false,
        );
        Self {
            size,
            targets,
            view_buffer: uniform_buffer(device, "reflection view", size_of::<ViewRaw>() as u64),
            no_clusters: no_cluster_list(device, queue),
            uploaded_view: None,
            groups_made_from: None,
        }
    }
}

/// A light-cluster list of one cluster that starts at 0 and holds "more lights than any
/// object lists": a fragment then takes its object's list (lighting.wgsl,
/// illuminate_clustered). The entries past it are zeros, as many as any list, since the
/// shader reads them (and discards what it read) before it chooses. For views the frame's
/// clusters were not cut from.
fn no_cluster_list(device: &wgpu::Device, queue: &wgpu::Queue) -> wgpu::Buffer {
    let mut list = vec![0u32; 2 + MAX_LIGHTS];
    list[1] = u32::MAX;
    let no_clusters = cluster_storage(device, list.len());
    queue.write_buffer(&no_clusters, 0, bytemuck::cast_slice(&list));
    no_clusters
}

fn uniform_entry(binding: u32, size: usize) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(size as u64),
        },
        count: None,
    }
}

/// A filterable 2D colour texture read by fragments: a material's, the reflection's picture.
fn colour_texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    colour_texture_entry_of(binding, wgpu::TextureViewDimension::D2)
}

/// [`colour_texture_entry`] of another view dimension (the probes' faces: an array).
fn colour_texture_entry_of(
    binding: u32,
    view_dimension: wgpu::TextureViewDimension,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension,
            multisampled: false,
        },
        count: None,
    }
}

fn uniform_buffer(device: &wgpu::Device, label: &str, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// What a view group binds of the environment probes: their faces, sampler and data.
#[derive(Clone, Copy)]
struct ProbeBinding<'a> {
    faces: &'a wgpu::TextureView,
    sampler: &'a wgpu::Sampler,
    data: &'a wgpu::Buffer,
}

/// Group 0: the view, the lights, the shadow views, the shadow atlas and its sampler, the
/// planar reflection's picture and the environment probes.
fn view_bind_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    buffers: [&wgpu::Buffer; 3],
    shadows: &ShadowMaps,
    reflection: &wgpu::TextureView,
    probes: ProbeBinding<'_>,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("view bind group"),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: buffers[0].as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: buffers[1].as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: buffers[2].as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: wgpu::BindingResource::TextureView(&shadows.atlas_view),
            },
            wgpu::BindGroupEntry {
                binding: 4,
                resource: wgpu::BindingResource::Sampler(&shadows.sampler),
            },
            wgpu::BindGroupEntry {
                binding: 5,
                resource: wgpu::BindingResource::TextureView(reflection),
            },
            wgpu::BindGroupEntry {
                binding: 6,
                resource: wgpu::BindingResource::TextureView(probes.faces),
            },
            wgpu::BindGroupEntry {
                binding: 7,
                resource: wgpu::BindingResource::Sampler(probes.sampler),
            },
            wgpu::BindGroupEntry {
                binding: 8,
                resource: probes.data.as_entire_binding(),
            },
        ],
    })
}

impl FrameBindings {
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, shadows: &ShadowMaps) -> Self {
        let lights_size = MAX_LIGHTS * size_of::<LightRaw>();
        let shadow_views_size = MAX_SHADOW_VIEWS * size_of::<ShadowViewRaw>();
        let view_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("view layout"),
            entries: &[
                uniform_entry(0, size_of::<ViewRaw>()),
                uniform_entry(1, lights_size),
                uniform_entry(2, shadow_views_size),
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2Array,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 4,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                    count: None,
                },
                colour_texture_entry(5),
                colour_texture_entry_of(6, wgpu::TextureViewDimension::D2Array),
                wgpu::BindGroupLayoutEntry {
                    binding: 7,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
                uniform_entry(8, MAX_PROBES * size_of::<ProbeRaw>()),
            ],
        });
        let storage_entry = |binding: u32, min_size: usize| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: true },
                has_dynamic_offset: false,
                min_binding_size: wgpu::BufferSize::new(min_size as u64),
            },
            count: None,
        };
        let object_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("object layout"),
            entries: &[
                storage_entry(0, size_of::<ObjectRaw>()),
                storage_entry(1, size_of::<u32>()),
            ],
        });
        let texture_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("texture layout"),
            entries: &[
                colour_texture_entry(0),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let view_buffer = uniform_buffer(device, "view", size_of::<ViewRaw>() as u64);
        let light_buffer = uniform_buffer(device, "lights", lights_size as u64);
        let shadow_view_buffer = uniform_buffer(device, "shadow views", shadow_views_size as u64);
        let black = black_texel(device, queue);
        let probe_black = black_layer(device, queue);
        let probe_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("probe sampler"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let probe_buffer = uniform_buffer(
            device,
            "probes",
            (MAX_PROBES * size_of::<ProbeRaw>()) as u64,
        );
        let view_bind_group = view_bind_group(
            device,
            &view_layout,
            [&view_buffer, &light_buffer, &shadow_view_buffer],
            shadows,
            &black,
            ProbeBinding {
                faces: &probe_black,
                sampler: &probe_sampler,
                data: &probe_buffer,
            },
        );
        let capacity = 64;
        let cluster_capacity = 1024;
        let cluster_buffer = cluster_storage(device, cluster_capacity);
        let (object_buffer, object_bind_group) =
            object_storage(device, &object_layout, capacity, &cluster_buffer);
        let textures = GpuTextures::new(device, queue, &texture_layout);
        Self {
            view_layout,
            object_layout,
            texture_layout,
            view_buffer,
            light_buffer,
            shadow_view_buffer,
            view_bind_group,
            bound_atlas: shadows.generation,
            uploaded_shadow_views: Vec::new(),
            object_buffer,
            object_bind_group,
            object_capacity: capacity,
            cluster_buffer,
            cluster_capacity,
            uploaded_clusters: Vec::new(),
            uploaded_view: None,
            uploaded_lights: Vec::new(),
            uploaded_objects: Vec::new(),
            uploaded_bytes: 0,
            uploaded_object_bytes: 0,
            textures,
            black,
            reflection: None,
            object_buffers: 0,
            reflection_groups: None,
            probe_black,
            probe_sampler,
            probe_buffer,
            uploaded_probes: Vec::new(),
            probes: None,
            probe_generation: 0,
            probe_groups: None,
        }
    }

    /// What the frame's view groups bind of the probes: their cube maps, when made.
    fn probe_binding(&self) -> ProbeBinding<'_> {
        ProbeBinding {
            faces: self
                .probes
                .as_ref()
                .map_or(&self.probe_black, |p| &p.faces[1]),
            sampler: &self.probe_sampler,
            data: &self.probe_buffer,
        }
    }

    /// The probes' data and, on a frame that draws them, their face views, their objects
    /// and the probe pass's groups (with the black layer for probes: a face must not read
    /// what it draws). Returns whether the cube-map texture was made anew.
    fn upload_probes(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &FrameData,
        shadows: &ShadowMaps,
    ) -> bool {
        self.probe_groups = None;
        let probes = &frame.probes;
        let count = probes.raws.len();
        let remade = count > 0
            && self
                .probes
                .as_ref()
                .is_none_or(|p| p.size != probes.size || p.capacity < count);
        if remade {
            self.probes = Some(ProbeTargets::new(device, queue, probes.size, count));
            self.probe_generation += 1;
        }
        if self.uploaded_probes != probes.raws {
            if count > 0 {
                let bytes = bytemuck::cast_slice(&probes.raws);
                queue.write_buffer(&self.probe_buffer, 0, bytes);
                self.uploaded_bytes += bytes.len();
            }
            self.uploaded_probes.clone_from(&probes.raws);
        }
        let (Some(redraw), Some(targets)) = (&probes.redraw, self.probes.as_mut()) else {
            return remade;
        };
        for (buffer, face) in targets.face_buffers.iter().zip(&redraw.faces) {
            queue.write_buffer(buffer, 0, bytemuck::bytes_of(face));
            self.uploaded_bytes += size_of::<ViewRaw>();
        }
        if redraw.objects.len() > targets.object_capacity {
            targets.object_capacity = redraw.objects.len().next_power_of_two();
            targets.object_buffer = object_buffer(device, targets.object_capacity);
        }
        if !redraw.objects.is_empty() {
            let bytes = bytemuck::cast_slice(&redraw.objects);
            queue.write_buffer(&targets.object_buffer, 0, bytes);
            self.uploaded_bytes += bytes.len();
        }
        let targets = &*targets;
        let read = [&self.probe_black, &targets.faces[0], &targets.faces[1]];
        let faces = read.map(|probes| {
            (targets.face_buffers.iter().take(redraw.faces.len()))
                .map(|buffer| {
                    view_bind_group(
                        device,
                        &self.view_layout,
                        [buffer, &self.light_buffer, &self.shadow_view_buffer],
                        shadows,
                        &self.black,
                        ProbeBinding {
                            faces: probes,
                            sampler: &self.probe_sampler,
                            data: &self.probe_buffer,
                        },
                    )
                })
                .collect()
        });
        let objects = object_group(
            device,
            &self.object_layout,
            &targets.object_buffer,
            &targets.no_clusters,
        );
        self.probe_groups = Some(ProbeGroups { faces, objects });
        remade
    }

    /// The planar reflection's targets, when the frame has a mirror.
    pub fn reflection(&self) -> Option<&ReflectionTargets> {
        self.reflection_groups
            .as_ref()
            .and(self.reflection.as_ref())
    }

    /// Writes this frame's view, lights and objects where they differ from what the GPU holds,
    /// and uploads textures not yet on the GPU.
    pub fn upload(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &FrameData,
        store: &TextureStore,
        shadows: &ShadowMaps,
    ) {
        self.uploaded_bytes = 0;
        // The reflection's picture at the frame's size, made when a mirror first needs it.
        let resized = frame.mirror.is_some()
            && self
                .reflection
                .as_ref()
                .is_none_or(|r| r.size != frame.size);
        if resized {
            self.reflection = Some(ReflectionTargets::new(device, queue, frame.size));
        }
        let probes_remade = self.upload_probes(device, queue, frame, shadows);
        if self.bound_atlas != shadows.generation || resized || probes_remade {
            let picture = self
                .reflection
                .as_ref()
                .map_or(&self.black, |r| &r.targets.colour_view);
            self.view_bind_group = view_bind_group(
                device,
                &self.view_layout,
                [
                    &self.view_buffer,
                    &self.light_buffer,
                    &self.shadow_view_buffer,
                ],
                shadows,
                picture,
                self.probe_binding(),
            );
            self.bound_atlas = shadows.generation;
        }
        if self.uploaded_shadow_views != frame.shadow_views {
            if !frame.shadow_views.is_empty() {
                let bytes = bytemuck::cast_slice(&frame.shadow_views);
                queue.write_buffer(&self.shadow_view_buffer, 0, bytes);
                self.uploaded_bytes += bytes.len();
            }
            self.uploaded_shadow_views.clone_from(&frame.shadow_views);
        }
        if self.uploaded_view != Some(frame.view) {
            queue.write_buffer(&self.view_buffer, 0, bytemuck::bytes_of(&frame.view));
            self.uploaded_view = Some(frame.view);
            self.uploaded_bytes += size_of::<ViewRaw>();
        }
        if self.uploaded_lights != frame.lights {
            if !frame.lights.is_empty() {
                queue.write_buffer(&self.light_buffer, 0, bytemuck::cast_slice(&frame.lights));
                self.uploaded_bytes += size_of_val(frame.lights.as_slice());
            }
            self.uploaded_lights.clone_from(&frame.lights);
        }
        let clusters_grow = frame.clusters.len() > self.cluster_capacity;
        if clusters_grow {
            self.cluster_capacity = frame.clusters.len().next_power_of_two();
            self.cluster_buffer = cluster_storage(device, self.cluster_capacity);
            self.uploaded_clusters.clear();
        }
        if frame.objects.len() > self.object_capacity || clusters_grow {
            let capacity = frame
                .objects
                .len()
                .next_power_of_two()
                .max(self.object_capacity);
            (self.object_buffer, self.object_bind_group) =
                object_storage(device, &self.object_layout, capacity, &self.cluster_buffer);
            self.object_capacity = capacity;
            self.object_buffers += 1;
            self.uploaded_objects.clear();
        }
        if self.uploaded_clusters != frame.clusters {
            if !frame.clusters.is_empty() {
                let bytes = bytemuck::cast_slice(&frame.clusters);
                queue.write_buffer(&self.cluster_buffer, 0, bytes);
                self.uploaded_bytes += bytes.len();
            }
            self.uploaded_clusters.clone_from(&frame.clusters);
        }
        // Where extraction says which objects may have changed, only those are compared (and
        // copied): the rest are the GPU's already. Otherwise every one is.
        self.uploaded_object_bytes = 0;
        let mut write = |objects: &[ObjectRaw], first: usize| {
            let offset = (first * size_of::<ObjectRaw>()) as u64;
            let bytes = bytemuck::cast_slice(objects);
            queue.write_buffer(&self.object_buffer, offset, bytes);
            self.uploaded_object_bytes += bytes.len();
        };
        match &frame.changed_objects {
            Some(ranges) if self.uploaded_objects.len() == frame.objects.len() => {
                for range in ranges {
                    let range = range.start as usize..range.end as usize;
                    let (old, new) = (
                        &mut self.uploaded_objects[range.clone()],
                        &frame.objects[range.clone()],
                    );
                    for run in changed_runs(old, new) {
                        write(&new[run.clone()], range.start + run.start);
                    }
                    old.copy_from_slice(new);
                }
            }
            _ => {
                for run in changed_runs(&self.uploaded_objects, &frame.objects) {
                    write(&frame.objects[run.clone()], run.start);
                }
                self.uploaded_objects.clone_from(&frame.objects);
            }
        }
        self.uploaded_bytes += self.uploaded_object_bytes;
        self.textures
            .sync(device, queue, &self.texture_layout, store);
        // The reflection pass's groups: the same lights, shadows and objects, its own view,
        // no clusters, and the black texel for a picture (it must not read what it draws).
        let Some((mirror, targets)) = frame.mirror.as_ref().zip(self.reflection.as_mut()) else {
            self.reflection_groups = None;
            return;
        };
        if targets.uploaded_view != Some(mirror.view) {
            queue.write_buffer(&targets.view_buffer, 0, bytemuck::bytes_of(&mirror.view));
            targets.uploaded_view = Some(mirror.view);
            self.uploaded_bytes += size_of::<ViewRaw>();
        }
        // Made again only when what they hold was: the atlas, the object buffer, the targets.
        let made_from = (
            shadows.generation,
            self.object_buffers,
            targets.size,
            self.probe_generation,
        );
        if self.reflection_groups.is_some() && targets.groups_made_from == Some(made_from) {
            return;
        }
        targets.groups_made_from = Some(made_from);
        let targets = &*targets;
        // The probes are drawn before the reflection: a curved mirror seen in the planar one
        // shows its surroundings too.
        let view = view_bind_group(
            device,
            &self.view_layout,
            [
                &targets.view_buffer,
                &self.light_buffer,
                &self.shadow_view_buffer,
            ],
            shadows,
            &self.black,
            ProbeBinding {
                faces: self
                    .probes
                    .as_ref()
                    .map_or(&self.probe_black, |p| &p.faces[1]),
                sampler: &self.probe_sampler,
                data: &self.probe_buffer,
            },
        );
        let objects = object_group(
            device,
            &self.object_layout,
            &self.object_buffer,
            &targets.no_clusters,
        );
        self.reflection_groups = Some((view, objects));
    }

    /// The bind group of a material's texture (white when it has none, or it is missing).
    pub fn texture(&self, handle: Option<TextureHandle>) -> &wgpu::BindGroup {
        handle
            .and_then(|h| self.textures.bind_groups.get(&h))
            .unwrap_or(&self.textures.white)
    }
}

/// The index ranges where `new` differs from `old` (everything past `old`'s end counts as
/// changed), merged across gaps of a few unchanged objects: fewer, larger writes.
fn changed_runs<T: PartialEq>(old: &[T], new: &[T]) -> Vec<std::ops::Range<usize>> {
    const MERGE_GAP: usize = 4;
    let mut runs: Vec<std::ops::Range<usize>> = Vec::new();
    for (i, item) in new.iter().enumerate() {
        if old.get(i) == Some(item) {
            continue;
        }
        match runs.last_mut() {
            Some(last) if i - last.end <= MERGE_GAP => last.end = i + 1,
            _ => runs.push(i..i + 1),
        }
    }
    runs
}

/// A 1×1 black texture's view.
fn black_texel(device: &wgpu::Device, queue: &wgpu::Queue) -> wgpu::TextureView {
    let black = Texture::from_rgba8("black", 1, 1, vec![[0, 0, 0, 255]], AddressMode::Clamp)
        .expect("1×1 is valid");
    upload_texture_view(device, queue, &black)
}

/// A black 1×1 texture array (of two layers: GL would make one layer a plain 2D texture,
/// see `atlas_layers`): the probes' faces the view groups bind where the frame has none.
fn black_layer(device: &wgpu::Device, queue: &wgpu::Queue) -> wgpu::TextureView {
    let layers = crate::render::shadow_maps::atlas_layers(0);
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("no probe faces"),
        size: wgpu::Extent3d {
            width: 1,
            height: 1,
            depth_or_array_layers: layers,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8UnormSrgb,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture: &texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        &[0, 0, 0, 255].repeat(layers as usize),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(4),
            rows_per_image: Some(1),
        },
        wgpu::Extent3d {
            width: 1,
            height: 1,
            depth_or_array_layers: layers,
        },
    );
    texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some("no probe faces"),
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    })
}

/// The light clusters' storage, `capacity` u32s.
fn cluster_storage(device: &wgpu::Device, capacity: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("light clusters"),
        size: (size_of::<u32>() * capacity) as u64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// Room for `capacity` objects' data.
fn object_buffer(device: &wgpu::Device, capacity: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("objects"),
        size: (size_of::<ObjectRaw>() * capacity) as u64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// Group 1: the objects' data and the light clusters.
fn object_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    objects: &wgpu::Buffer,
    clusters: &wgpu::Buffer,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("object bind group"),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: objects.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: clusters.as_entire_binding(),
            },
        ],
    })
}

fn object_storage(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    capacity: usize,
    clusters: &wgpu::Buffer,
) -> (wgpu::Buffer, wgpu::BindGroup) {
    let buffer = object_buffer(device, capacity);
    let bind_group = object_group(device, layout, &buffer, clusters);
    (buffer, bind_group)
}

/// Textures on the GPU, uploaded once each, with their mip chains.
struct GpuTextures {
    store: Option<u64>,
    bind_groups: HashMap<TextureHandle, wgpu::BindGroup>,
    white: wgpu::BindGroup,
    repeat: wgpu::Sampler,
    clamp: wgpu::Sampler,
}

impl GpuTextures {
    fn new(device: &wgpu::Device, queue: &wgpu::Queue, layout: &wgpu::BindGroupLayout) -> Self {
        let sampler = |mode| {
            device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("material sampler"),
                address_mode_u: mode,
                address_mode_v: mode,
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                mipmap_filter: wgpu::MipmapFilterMode::Linear,
                ..Default::default()
            })
        };
        let repeat = sampler(wgpu::AddressMode::Repeat);
        let clamp = sampler(wgpu::AddressMode::ClampToEdge);
        let white_texture = Texture::from_rgba8("white", 1, 1, vec![[255; 4]], AddressMode::Repeat)
            .expect("1×1 is valid");
        let white = upload_texture(device, queue, layout, &white_texture, &repeat);
        Self {
            store: None,
            bind_groups: HashMap::new(),
            white,
            repeat,
            clamp,
        }
    }

    fn sync(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        layout: &wgpu::BindGroupLayout,
        store: &TextureStore,
    ) {
        if self.store != Some(store.id()) {
            self.bind_groups.clear();
            self.store = Some(store.id());
        }
        for index in 0..store.len() as u32 {
            let handle = TextureHandle(index);
            if !self.bind_groups.contains_key(&handle) {
                let texture = store.get(handle).expect("index within the store");
                let sampler = match texture.address {
                    AddressMode::Repeat => &self.repeat,
                    AddressMode::Clamp => &self.clamp,
                };
                let group = upload_texture(device, queue, layout, texture, sampler);
                self.bind_groups.insert(handle, group);
            }
        }
    }
}

/// Uploads a texture with its whole mip chain and binds it with `sampler`.
fn upload_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    layout: &wgpu::BindGroupLayout,
    texture: &Texture,
    sampler: &wgpu::Sampler,
) -> wgpu::BindGroup {
    let view = upload_texture_view(device, queue, texture);
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("texture bind group"),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(sampler),
            },
        ],
    })
}

/// Uploads a texture with its whole mip chain; its view.
fn upload_texture_view(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &Texture,
) -> wgpu::TextureView {
    let levels = texture.mip_levels();
    let gpu = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(&texture.name),
        size: wgpu::Extent3d {
            width: texture.width(),
            height: texture.height(),
            depth_or_array_layers: 1,
        },
        mip_level_count: levels.len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8UnormSrgb,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (mip, level) in levels.iter().enumerate() {
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &gpu,
                mip_level: mip as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            bytemuck::cast_slice(&level.texels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * level.width),
                rows_per_image: Some(level.height),
            },
            wgpu::Extent3d {
                width: level.width,
                height: level.height,
                depth_or_array_layers: 1,
            },
        );
    }
    gpu.create_view(&Default::default())
}

#[cfg(test)]
mod tests {
    use super::changed_runs;

    #[test]
    fn only_changed_objects_are_uploaded() {
        let none: Vec<std::ops::Range<usize>> = Vec::new();
        assert_eq!(changed_runs(&[1, 2, 3], &[1, 2, 3]), none);
        assert_eq!(changed_runs::<u8>(&[], &[1, 2]), vec![0..2]);
        assert_eq!(changed_runs(&[1, 2], &[1, 2, 3]), vec![2..3]);
        // Close changes merge; far ones stay apart.
        let old: Vec<u32> = (0..20).collect();
        let mut new = old.clone();
        new[1] = 99;
        new[3] = 99;
        new[18] = 99;
        assert_eq!(changed_runs(&old, &new), vec![1..4, 18..19]);
        // A shorter frame uploads nothing for the objects it dropped.
        assert_eq!(changed_runs(&[1, 2, 3], &[1]), none);
    }
}
