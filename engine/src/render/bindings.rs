//! The buffers and bind groups a frame's draws read: the view and lights (group 0), per-object
//! data at dynamic offsets (group 1), the material texture (group 2). Written once per frame,
//! read by every shading pass.

use std::collections::HashMap;
use std::mem::size_of;

use crate::render::frame::FrameData;
use crate::render::gpu_types::{LightRaw, ObjectRaw, ViewRaw};
use crate::scene::{AddressMode, Texture, TextureHandle, TextureStore};
use crate::systems::MAX_LIGHTS;

pub struct FrameBindings {
    pub view_layout: wgpu::BindGroupLayout,
    pub object_layout: wgpu::BindGroupLayout,
    pub texture_layout: wgpu::BindGroupLayout,
    view_buffer: wgpu::Buffer,
    light_buffer: wgpu::Buffer,
    pub view_bind_group: wgpu::BindGroup,
    object_buffer: wgpu::Buffer,
    pub object_bind_group: wgpu::BindGroup,
    object_capacity: usize,
    pub object_stride: u64,
    /// Bytes of object data last uploaded: unchanged objects are not uploaded again.
    uploaded_objects: Vec<u8>,
    textures: GpuTextures,
}

fn uniform_entry(binding: u32, dynamic: bool, size: usize) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: dynamic,
            min_binding_size: wgpu::BufferSize::new(size as u64),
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

impl FrameBindings {
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
        let lights_size = MAX_LIGHTS * size_of::<LightRaw>();
        let view_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("view layout"),
            entries: &[
                uniform_entry(0, false, size_of::<ViewRaw>()),
                uniform_entry(1, false, lights_size),
            ],
        });
        let object_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("object layout"),
            entries: &[uniform_entry(0, true, size_of::<ObjectRaw>())],
        });
        let texture_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("texture layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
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
        let view_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("view bind group"),
            layout: &view_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: view_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: light_buffer.as_entire_binding(),
                },
            ],
        });
        let alignment = device.limits().min_uniform_buffer_offset_alignment as u64;
        let object_stride = (size_of::<ObjectRaw>() as u64).div_ceil(alignment) * alignment;
        let capacity = 64;
        let (object_buffer, object_bind_group) =
            object_storage(device, &object_layout, object_stride, capacity);
        let textures = GpuTextures::new(device, queue, &texture_layout);
        Self {
            view_layout,
            object_layout,
            texture_layout,
            view_buffer,
            light_buffer,
            view_bind_group,
            object_buffer,
            object_bind_group,
            object_capacity: capacity,
            object_stride,
            uploaded_objects: Vec::new(),
            textures,
        }
    }

    /// Writes this frame's view, lights and objects, and uploads textures not yet on the GPU.
    pub fn upload(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &FrameData,
        store: &TextureStore,
    ) {
        queue.write_buffer(&self.view_buffer, 0, bytemuck::bytes_of(&frame.view));
        if !frame.lights.is_empty() {
            queue.write_buffer(&self.light_buffer, 0, bytemuck::cast_slice(&frame.lights));
        }
        if frame.objects.len() > self.object_capacity {
            let capacity = frame.objects.len().next_power_of_two();
            (self.object_buffer, self.object_bind_group) =
                object_storage(device, &self.object_layout, self.object_stride, capacity);
            self.object_capacity = capacity;
            self.uploaded_objects.clear();
        }
        let stride = self.object_stride as usize;
        let mut bytes = vec![0u8; stride * frame.objects.len()];
        for (i, object) in frame.objects.iter().enumerate() {
            bytes[i * stride..i * stride + size_of::<ObjectRaw>()]
                .copy_from_slice(bytemuck::bytes_of(object));
        }
        if bytes != self.uploaded_objects && !bytes.is_empty() {
            queue.write_buffer(&self.object_buffer, 0, &bytes);
            self.uploaded_objects = bytes;
        }
        self.textures
            .sync(device, queue, &self.texture_layout, store);
    }

    /// The bind group of a material's texture (white when it has none, or it is missing).
    pub fn texture(&self, handle: Option<TextureHandle>) -> &wgpu::BindGroup {
        handle
            .and_then(|h| self.textures.bind_groups.get(&h))
            .unwrap_or(&self.textures.white)
    }
}

fn object_storage(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    stride: u64,
    capacity: usize,
) -> (wgpu::Buffer, wgpu::BindGroup) {
    let buffer = uniform_buffer(device, "objects", stride * capacity as u64);
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("object bind group"),
        layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &buffer,
                offset: 0,
                size: wgpu::BufferSize::new(size_of::<ObjectRaw>() as u64),
            }),
        }],
    });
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
    let view = gpu.create_view(&Default::default());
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
