//! The shadow atlas: every shadow map of the frame in one depth texture array, a layer per map
//! that draws something, and a cache of what each layer holds. A layer is drawn again only when
//! its map's key (the light's view in world space, the map's size and bias, the casters and
//! where they stand) differs from the one drawn into it last: an unchanged frame draws no
//! shadow pass at all, and a camera that moves redraws only the cascades that followed it.

use std::collections::HashMap;
use std::mem::size_of;

use crate::error::EngineError;
use crate::render::extract::{FrameData, ShadowMapKey};
use crate::render::gpu_types::MeshVertex;

/// The shadow maps' depth format (reverse-Z, like the scene's depth).
pub const SHADOW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Light gathering keeps the frame within it; checked again here, before allocating.
pub use crate::limits::MAX_SHADOW_ATLAS_BYTES;

/// Each view's slot in the pass-view buffer: the smallest uniform offset alignment allowed.
const VIEW_SLOT: u64 = 256;

pub struct ShadowMaps {
    atlas: wgpu::Texture,
    /// The whole atlas as the lookups sample it.
    pub atlas_view: wgpu::TextureView,
    /// One view per layer, to draw into.
    layer_views: Vec<wgpu::TextureView>,
    size: u32,
    /// What each layer holds now.
    drawn: Vec<Option<ShadowMapKey>>,
    /// Indices into the frame's `shadow_maps` to draw this frame.
    pub pending: Vec<usize>,
    /// Changes whenever the atlas is made anew: bind groups that hold it must follow.
    pub generation: u64,
    pub sampler: wgpu::Sampler,
    pass_view_layout: wgpu::BindGroupLayout,
    pass_view_buffer: wgpu::Buffer,
    pub pass_view_group: wgpu::BindGroup,
    caster_layout: wgpu::BindGroupLayout,
    caster_buffer: wgpu::Buffer,
    pub caster_group: wgpu::BindGroup,
    caster_capacity: usize,
    module: Option<wgpu::ShaderModule>,
    pipelines: HashMap<(i32, u32), wgpu::RenderPipeline>,
}

/// The layer count of a texture array for `maps` layers in use (the shadow atlas, the probes'
/// faces). wgpu's GL backend must fix a texture's kind when it creates it, and guesses it
/// from the layers: one layer is a plain 2D texture, a multiple of six (square) a cube
/// (array). The shaders sample 2D arrays, so such a texture never has one layer nor a
/// multiple of six (a spare layer is cheaper than a second code path).
pub(crate) fn atlas_layers(maps: usize) -> u32 {
    let layers = maps.max(2) as u32;
    if layers.is_multiple_of(6) {
        layers + 1
    } else {
        layers
    }
}

fn atlas(device: &wgpu::Device, size: u32, layers: u32) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some("shadow atlas"),
        size: wgpu::Extent3d {
            width: size,
            height: size,
            depth_or_array_layers: layers,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: SHADOW_FORMAT,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    })
}

fn caster_storage(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    capacity: usize,
) -> (wgpu::Buffer, wgpu::BindGroup) {
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("shadow casters"),
        size: (capacity * size_of::<[[f32; 4]; 4]>()) as u64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("shadow casters"),
        layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: buffer.as_entire_binding(),
        }],
    });
    (buffer, group)
}

impl ShadowMaps {
    pub fn new(device: &wgpu::Device) -> Self {
        let atlas_texture = atlas(device, 1, atlas_layers(0));
        let pass_view_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadow pass view layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: true,
                    min_binding_size: wgpu::BufferSize::new(64),
                },
                count: None,
            }],
        });
        let pass_view_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("shadow pass views"),
            size: VIEW_SLOT * crate::render::gpu_types::MAX_SHADOW_VIEWS as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let pass_view_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow pass view"),
            layout: &pass_view_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &pass_view_buffer,
                    offset: 0,
                    size: wgpu::BufferSize::new(64),
                }),
            }],
        });
        let caster_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadow caster layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only: true },
                    has_dynamic_offset: false,
                    min_binding_size: wgpu::BufferSize::new(64),
                },
                count: None,
            }],
        });
        let capacity = 64;
        let (caster_buffer, caster_group) = caster_storage(device, &caster_layout, capacity);
        Self {
            atlas_view: atlas_texture.create_view(&wgpu::TextureViewDescriptor {
                dimension: Some(wgpu::TextureViewDimension::D2Array),
                ..Default::default()
            }),
            layer_views: Vec::new(),
            atlas: atlas_texture,
            size: 1,
            drawn: vec![None; atlas_layers(0) as usize],
            pending: Vec::new(),
            generation: 0,
            sampler: device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("shadow comparison sampler"),
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                // Lit where the point is at least as near the light as what the map holds.
                compare: Some(wgpu::CompareFunction::GreaterEqual),
                ..Default::default()
            }),
            pass_view_layout,
            pass_view_buffer,
            pass_view_group,
            caster_layout,
            caster_buffer,
            caster_group,
            caster_capacity: capacity,
            module: None,
            pipelines: HashMap::new(),
        }
    }

    /// Makes the atlas fit the frame's maps, decides which layers to draw ([`Self::pending`])
    /// and uploads what drawing them reads. An error when a map is larger than the adapter
    /// allows.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &FrameData,
    ) -> Result<(), EngineError> {
        let limit = device.limits().max_texture_dimension_2d;
        if frame.atlas_size > limit {
            return Err(EngineError::InvalidScene(format!(
                "shadow map size {} is past this adapter's largest texture ({limit})",
                frame.atlas_size
            )));
        }
        let layers = atlas_layers(frame.shadow_maps.len());
        let bytes = layers as u64 * frame.atlas_size as u64 * frame.atlas_size as u64 * 4;
        if bytes > MAX_SHADOW_ATLAS_BYTES {
            return Err(EngineError::InvalidScene(format!(
                "the frame's {} shadow maps of {}² texels need {} MiB, past the {} MiB the shadow \
                 atlas may take: fewer lights with shadows, fewer cascades or smaller maps",
                frame.shadow_maps.len(),
                frame.atlas_size,
                bytes >> 20,
                MAX_SHADOW_ATLAS_BYTES >> 20
            )));
        }
        if self.size != frame.atlas_size || self.drawn.len() != layers as usize {
            self.atlas = atlas(device, frame.atlas_size, layers);
            self.atlas_view = self.atlas.create_view(&wgpu::TextureViewDescriptor {
                dimension: Some(wgpu::TextureViewDimension::D2Array),
                ..Default::default()
            });
            self.layer_views = (0..layers)
                .map(|layer| {
                    self.atlas.create_view(&wgpu::TextureViewDescriptor {
                        dimension: Some(wgpu::TextureViewDimension::D2),
                        base_array_layer: layer,
                        array_layer_count: Some(1),
                        ..Default::default()
                    })
                })
                .collect();
            self.size = frame.atlas_size;
            self.drawn = vec![None; layers as usize];
            self.generation += 1;
        }
        self.pending.clear();
        for (i, map) in frame.shadow_maps.iter().enumerate() {
            let layer = map.layer as usize;
            if self.drawn[layer].as_ref() != Some(&map.key) {
                self.pending.push(i);
                self.drawn[layer] = Some(map.key.clone());
            }
        }
        if self.pending.is_empty() {
            return Ok(());
        }
        for i in 0..self.pending.len() {
            let key = &frame.shadow_maps[self.pending[i]].key;
            self.ensure_pipeline(device, key.depth_bias, key.slope_bias);
        }
        if frame.casters.len() > self.caster_capacity {
            self.caster_capacity = frame.casters.len().next_power_of_two();
            (self.caster_buffer, self.caster_group) =
                caster_storage(device, &self.caster_layout, self.caster_capacity);
        }
        queue.write_buffer(&self.caster_buffer, 0, bytemuck::cast_slice(&frame.casters));
        for &i in &self.pending {
            let map = &frame.shadow_maps[i];
            queue.write_buffer(
                &self.pass_view_buffer,
                map.layer as u64 * VIEW_SLOT,
                bytemuck::cast_slice(&map.clip_from_map),
            );
        }
        Ok(())
    }

    /// Forgets what the layers hold (after a frame that failed): the next frame draws them all.
    pub fn invalidate(&mut self) {
        self.drawn.iter_mut().for_each(|d| *d = None);
    }

    pub fn layer_view(&self, layer: u32) -> &wgpu::TextureView {
        &self.layer_views[layer as usize]
    }

    /// The offset of a layer's view in the pass-view buffer.
    pub fn view_offset(layer: u32) -> u32 {
        (layer as u64 * VIEW_SLOT) as u32
    }

    /// The pipeline key of a map's bias. Reverse-Z: pushing a caster away from the light
    /// lowers its depth, so both biases go in negative.
    fn bias_key(depth_bias: f32, slope_bias: f32) -> (i32, u32) {
        (-(depth_bias.round() as i32), (-slope_bias).to_bits())
    }

    /// The depth-only pipeline for a map's bias, built by [`Self::prepare`].
    pub fn pipeline(&self, depth_bias: f32, slope_bias: f32) -> Option<&wgpu::RenderPipeline> {
        self.pipelines.get(&Self::bias_key(depth_bias, slope_bias))
    }

    fn ensure_pipeline(&mut self, device: &wgpu::Device, depth_bias: f32, slope_bias: f32) {
        let key = Self::bias_key(depth_bias, slope_bias);
        let module = self.module.get_or_insert_with(|| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("shadow.wgsl"),
                source: wgpu::ShaderSource::Wgsl(crate::render::shaders::SHADOW_PASS.into()),
            })
        });
        let (pass_view_layout, caster_layout) = (&self.pass_view_layout, &self.caster_layout);
        self.pipelines.entry(key).or_insert_with(|| {
            let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("shadow pass layout"),
                bind_group_layouts: &[Some(pass_view_layout), Some(caster_layout)],
                immediate_size: 0,
            });
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("shadow pass"),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some("vs_shadow"),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: size_of::<MeshVertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &wgpu::vertex_attr_array![0 => Float32x3],
                    })],
                },
                fragment: None,
                // Both faces: thin and open casters shadow from either side.
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: SHADOW_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Greater),
                    stencil: Default::default(),
                    bias: wgpu::DepthBiasState {
                        constant: key.0,
                        slope_scale: f32::from_bits(key.1),
                        clamp: 0.0,
                    },
                }),
                multisample: Default::default(),
                multiview_mask: None,
                cache: None,
            })
        });
    }
}
