//! The shading pipelines, built when first needed: one per shading mode, output format,
//! light-kind variant, face culling and blending. A scene compiles only the variants it uses.

use std::collections::HashMap;
use std::mem::size_of;

use crate::lighting::ShadingMode;
use crate::render::bindings::FrameBindings;
use crate::render::formats::{DEPTH_FORMAT, OutputFormat};
use crate::render::gpu_types::{FlatVertex, MeshVertex};
use crate::render::request::FrameContent;
use crate::render::shaders::{self, LightKinds, MaterialVariant};
use crate::scene::Cull;

/// Everything that selects a pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PipelineKey {
    pub mode: ShadingMode,
    pub output: OutputFormat,
    pub kinds: LightKinds,
    pub cull: Cull,
    /// For alpha-tested (MASK) materials: the shader may discard (or, under MSAA, turn alpha
    /// into coverage). Without it the fragment stage never discards, so the depth test can
    /// run before it and a hidden fragment is never shaded (docs/PERFORMANCE.md, "Overdraw").
    pub cutout: bool,
    /// The material has a texture to sample.
    pub textured: bool,
    /// Back faces are drawn (a two-sided material, or a transparent object's back-face pass).
    pub back_faces: bool,
    /// The frame's planar mirror is among the draw's objects
    /// ([`MaterialVariant::planar_mirror`]).
    pub planar_mirror: bool,
    /// An object with an environment probe is among them ([`MaterialVariant::probed`]).
    pub probed: bool,
    /// Alpha-blended, depth-tested without depth writes.
    pub transparent: bool,
    /// What the frame shows; for all but the lit picture `mode` is ignored (and for the
    /// visibility and debug outputs `kinds.shadows` must be set).
    pub content: FrameContent,
    /// MSAA samples per pixel of the targets (1: none).
    pub samples: u32,
}

impl PipelineKey {
    /// Under MSAA, opaque shading pipelines into the sRGB target turn alpha-tested (MASK)
    /// materials' alpha into coverage instead of discarding at the pixel centre: the cut-out's
    /// edge is anti-aliased like a triangle's. The integer target has no alpha to cover with
    /// (it tests at the centre); the blended pass keeps alpha for blending.
    /// The material variant of this pipeline's shaders.
    pub fn material_variant(&self) -> MaterialVariant {
        MaterialVariant {
            cutout: self.cutout,
            alpha_to_coverage: self.alpha_to_coverage(),
            textured: self.textured,
            back_faces: self.back_faces,
            planar_mirror: self.planar_mirror,
            probed: self.probed,
        }
    }

    pub fn alpha_to_coverage(&self) -> bool {
        self.cutout
            && self.samples > 1
            && self.output == OutputFormat::Srgb8
            && !self.transparent
            && self.content.is_lit()
    }
}

#[derive(Default)]
pub struct ShadingPipelines {
    modules: HashMap<(OutputFormat, LightKinds, MaterialVariant), wgpu::ShaderModule>,
    pipelines: HashMap<PipelineKey, wgpu::RenderPipeline>,
    hand_resolve: Option<HandResolve>,
}

impl ShadingPipelines {
    /// The hand resolve of the multisampled integer target.
    pub fn hand_resolve(&mut self, device: &wgpu::Device, samples: u32) -> &HandResolve {
        if self
            .hand_resolve
            .as_ref()
            .is_none_or(|r| r.samples != samples)
        {
            self.hand_resolve = Some(HandResolve::new(device, samples));
        }
        self.hand_resolve.as_ref().expect("built above")
    }

    /// How many pipelines have been compiled so far (the variants a scene needed).
    pub fn compiled(&self) -> usize {
        self.pipelines.len()
    }

    pub fn get(
        &mut self,
        device: &wgpu::Device,
        bindings: &FrameBindings,
        key: PipelineKey,
    ) -> &wgpu::RenderPipeline {
        if !self.pipelines.contains_key(&key) {
            let variant = key.material_variant();
            let module = self
                .modules
                .entry((key.output, key.kinds, variant))
                .or_insert_with(|| {
                    device.create_shader_module(wgpu::ShaderModuleDescriptor {
                        label: Some("opaque.wgsl"),
                        source: wgpu::ShaderSource::Wgsl(
                            shaders::opaque_source(key.output, key.kinds, variant).into(),
                        ),
                    })
                });
            let pipeline = build(device, bindings, module, key);
            self.pipelines.insert(key, pipeline);
        }
        &self.pipelines[&key]
    }
}

fn build(
    device: &wgpu::Device,
    bindings: &FrameBindings,
    module: &wgpu::ShaderModule,
    key: PipelineKey,
) -> wgpu::RenderPipeline {
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("shading layout"),
        bind_group_layouts: &[
            Some(&bindings.view_layout),
            Some(&bindings.object_layout),
            Some(&bindings.texture_layout),
        ],
        immediate_size: 0,
    });
    let mesh_attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2];
    let flat_attributes =
        wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3, 3 => Float32x2];
    let shadowed = key.kinds.shadows;
    let (vs, fs, buffer) = match key.mode {
        _ if key.content == FrameContent::Unlit => (
            "vs_unlit",
            "fs_unlit",
            (size_of::<MeshVertex>(), &mesh_attributes[..]),
        ),
        _ if key.content == FrameContent::Visibility => (
            "vs_phong",
            "fs_visibility",
            (size_of::<MeshVertex>(), &mesh_attributes[..]),
        ),
        _ if key.content == FrameContent::ShadowDebug => (
            "vs_phong",
            "fs_shadow_debug",
            (size_of::<MeshVertex>(), &mesh_attributes[..]),
        ),
        ShadingMode::Gouraud if shadowed => (
            "vs_gouraud_shadowed",
            "fs_gouraud_shadowed",
            (size_of::<MeshVertex>(), &mesh_attributes[..]),
        ),
        ShadingMode::Flat if shadowed => (
            "vs_flat_shadowed",
            "fs_flat_shadowed",
            (size_of::<FlatVertex>(), &flat_attributes[..]),
        ),
        ShadingMode::Phong => (
            "vs_phong",
            "fs_phong",
            (size_of::<MeshVertex>(), &mesh_attributes[..]),
        ),
        ShadingMode::Gouraud => (
            "vs_gouraud",
            "fs_gouraud",
            (size_of::<MeshVertex>(), &mesh_attributes[..]),
        ),
        ShadingMode::Flat => (
            "vs_flat",
            "fs_flat",
            (size_of::<FlatVertex>(), &flat_attributes[..]),
        ),
    };
    let blend = key.transparent.then_some(wgpu::BlendState::ALPHA_BLENDING);
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(vs),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(vs),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: buffer.0 as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: buffer.1,
            })],
        },
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(fs),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: key.output.texture_format(),
                blend,
                // Alpha-to-coverage's alpha is coverage, not opacity: the stored alpha stays
                // the clear's 1, as at one sample.
                write_mask: if key.alpha_to_coverage() {
                    wgpu::ColorWrites::COLOR
                } else {
                    wgpu::ColorWrites::ALL
                },
            })],
        }),
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            front_face: wgpu::FrontFace::Ccw,
            cull_mode: match key.cull {
                Cull::None => None,
                Cull::Back => Some(wgpu::Face::Back),
                Cull::Front => Some(wgpu::Face::Front),
            },
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(!key.transparent),
            depth_compare: Some(wgpu::CompareFunction::Greater),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: wgpu::MultisampleState {
            count: key.samples,
            mask: !0,
            alpha_to_coverage_enabled: key.alpha_to_coverage(),
        },
        multiview_mask: None,
        cache: None,
    })
}

/// The hand resolve's pipeline and layout (see `passes::resolve` for why it exists), built
/// when first needed.
pub struct HandResolve {
    pub layout: wgpu::BindGroupLayout,
    pub pipeline: wgpu::RenderPipeline,
    /// The sample count it averages.
    pub samples: u32,
}

impl HandResolve {
    pub fn new(device: &wgpu::Device, samples: u32) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("hand resolve"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Uint,
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: true,
                },
                count: None,
            }],
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("resolve.wgsl"),
            source: wgpu::ShaderSource::Wgsl(shaders::RESOLVE.into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("hand resolve"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("hand resolve"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_fullscreen"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_resolve"),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &[("SAMPLES", samples as f64)],
                    ..Default::default()
                },
                targets: &[Some(wgpu::ColorTargetState {
                    format: OutputFormat::Linear32.texture_format(),
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            multiview_mask: None,
            cache: None,
        });
        Self {
            layout,
            pipeline,
            samples,
        }
    }
}
