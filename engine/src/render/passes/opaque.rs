//! The depth + opaque pass: clears the targets and draws every visible object with its
//! shading path (Phong, Gouraud or flat), reverse-Z depth-tested.

use std::mem::size_of;

use crate::EngineError;
use crate::lighting::ShadingMode;
use crate::render::frame::FrameContext;
use crate::render::gpu_types::{FlatVertex, LightRaw, MeshVertex, ObjectRaw, ViewRaw};
use crate::render::graph::{RenderNode, Slot};
use crate::render::shaders;
use crate::render::targets::{DEPTH_FORMAT, OutputFormat};
use crate::systems::MAX_LIGHTS;

pub struct OpaquePass {
    output: OutputFormat,
    phong: wgpu::RenderPipeline,
    gouraud: wgpu::RenderPipeline,
    flat: wgpu::RenderPipeline,
    view_buffer: wgpu::Buffer,
    light_buffer: wgpu::Buffer,
    view_bind_group: wgpu::BindGroup,
    object_layout: wgpu::BindGroupLayout,
    /// Per-draw object data at `object_stride` apart, bound with a dynamic offset.
    object_buffer: wgpu::Buffer,
    object_bind_group: wgpu::BindGroup,
    object_capacity: usize,
    object_stride: u64,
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

impl OpaquePass {
    pub fn new(device: &wgpu::Device, output: OutputFormat) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("opaque.wgsl"),
            source: wgpu::ShaderSource::Wgsl(shaders::opaque_source(output).into()),
        });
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
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("opaque layout"),
            bind_group_layouts: &[Some(&view_layout), Some(&object_layout)],
            immediate_size: 0,
        });
        let mesh_attributes =
            wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2];
        let flat_attributes =
            wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3];
        let mesh_layout = wgpu::VertexBufferLayout {
            array_stride: size_of::<MeshVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &mesh_attributes,
        };
        let flat_layout = wgpu::VertexBufferLayout {
            array_stride: size_of::<FlatVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &flat_attributes,
        };
        let pipeline = |label, vs, fs, buffers: &[Option<wgpu::VertexBufferLayout>]| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: output.texture_format(),
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    front_face: wgpu::FrontFace::Ccw,
                    // Both sides drawn: one-sided culling arrives with two-sided lighting.
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Greater),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                multiview_mask: None,
                cache: None,
            })
        };
        let phong = pipeline(
            "phong",
            "vs_phong",
            "fs_phong",
            &[Some(mesh_layout.clone())],
        );
        let gouraud = pipeline(
            "gouraud",
            "vs_gouraud",
            "fs_gouraud",
            &[Some(mesh_layout.clone())],
        );
        let flat = pipeline("flat", "vs_flat", "fs_flat", &[Some(flat_layout.clone())]);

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
        let (object_buffer, object_bind_group) =
            Self::object_storage(device, &object_layout, object_stride, 64);
        Self {
            output,
            phong,
            gouraud,
            flat,
            view_buffer,
            light_buffer,
            view_bind_group,
            object_layout,
            object_buffer,
            object_bind_group,
            object_capacity: 64,
            object_stride,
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

    /// Writes this frame's view, lights and per-object data into the uniform buffers.
    fn upload(&mut self, frame: &FrameContext) {
        let data = frame.frame;
        frame
            .queue
            .write_buffer(&self.view_buffer, 0, bytemuck::bytes_of(&data.view));
        if !data.lights.is_empty() {
            frame
                .queue
                .write_buffer(&self.light_buffer, 0, bytemuck::cast_slice(&data.lights));
        }
        if data.draws.len() > self.object_capacity {
            let capacity = data.draws.len().next_power_of_two();
            (self.object_buffer, self.object_bind_group) = Self::object_storage(
                frame.device,
                &self.object_layout,
                self.object_stride,
                capacity,
            );
            self.object_capacity = capacity;
        }
        let mut bytes = vec![0u8; self.object_stride as usize * data.draws.len()];
        for (i, draw) in data.draws.iter().enumerate() {
            let at = i * self.object_stride as usize;
            bytes[at..at + size_of::<ObjectRaw>()]
                .copy_from_slice(bytemuck::bytes_of(&draw.object));
        }
        if !bytes.is_empty() {
            frame.queue.write_buffer(&self.object_buffer, 0, &bytes);
        }
    }
}

impl RenderNode for OpaquePass {
    fn name(&self) -> &'static str {
        "opaque"
    }

    fn reads(&self) -> &'static [Slot] {
        &[]
    }

    fn writes(&self) -> &'static [Slot] {
        &[Slot::Color, Slot::Depth]
    }

    fn run(&mut self, frame: &mut FrameContext) -> Result<(), EngineError> {
        self.upload(frame);
        let clear = frame.frame.clear.extend(1.0);
        let clear = match self.output {
            OutputFormat::Srgb8 => clear.as_dvec4(),
            // An integer target clears to the integers given: the clear colour's f32 bits.
            OutputFormat::Linear32 => clear.to_array().map(|c| c.to_bits() as f64).into(),
        };
        let mut pass = frame
            .encoder
            .begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("opaque"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &frame.targets.color_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: clear.x,
                            g: clear.y,
                            b: clear.z,
                            a: clear.w,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &frame.targets.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(0.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
        pass.set_bind_group(0, &self.view_bind_group, &[]);
        let mut current = None;
        for (i, draw) in frame.frame.draws.iter().enumerate() {
            let Some(mesh) = frame.meshes.get(draw.mesh) else {
                continue;
            };
            if current != Some(draw.mode) {
                pass.set_pipeline(match draw.mode {
                    ShadingMode::Phong => &self.phong,
                    ShadingMode::Gouraud => &self.gouraud,
                    ShadingMode::Flat => &self.flat,
                });
                current = Some(draw.mode);
            }
            pass.set_bind_group(
                1,
                &self.object_bind_group,
                &[(i as u64 * self.object_stride) as u32],
            );
            match draw.mode {
                ShadingMode::Flat => {
                    if mesh.flat_vertex_count == 0 {
                        continue;
                    }
                    pass.set_vertex_buffer(0, mesh.flat_vertices.slice(..));
                    pass.draw(0..mesh.flat_vertex_count, 0..1);
                }
                ShadingMode::Phong | ShadingMode::Gouraud => {
                    if mesh.index_count == 0 {
                        continue;
                    }
                    pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                    pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..mesh.index_count, 0, 0..1);
                }
            }
        }
        Ok(())
    }
}
