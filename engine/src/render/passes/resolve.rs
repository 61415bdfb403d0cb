//! The hand resolve: under MSAA the integer linear target (`Rgba32Uint` holding f32 bits)
//! cannot be resolved by the hardware, which averages only float and normalised formats, so a
//! full-screen pass reads each pixel's samples as f32 and writes their mean. Rejected: an
//! `Rgba32Float` target resolved by the hardware — GL llvmpipe renders to it only with
//! adapter-specific format features and does not multisample it everywhere; the integer
//! target renders on every adapter here, and its mean is the exact f32 box filter.

use crate::error::EngineError;
use crate::render::frame::FrameContext;
use crate::render::targets::OutputFormat;

pub const SOURCE: &str = include_str!("resolve.wgsl");

/// The resolve pipeline and its layout, built when first needed.
pub struct HandResolve {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::RenderPipeline,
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
            source: wgpu::ShaderSource::Wgsl(SOURCE.into()),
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

/// Averages the multisampled integer target into the picture; nothing for other targets or
/// without MSAA (the last scene pass resolved it).
pub fn resolve_by_hand(frame: &mut FrameContext) -> Result<(), EngineError> {
    let targets = frame.targets;
    let Some(samples) = &targets.multisampled_view else {
        return Ok(());
    };
    if targets.format != OutputFormat::Linear32 {
        return Ok(());
    }
    let resolve = frame.pipelines.hand_resolve(frame.device, targets.samples);
    let bind_group = frame.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("hand resolve"),
        layout: &resolve.layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: wgpu::BindingResource::TextureView(samples),
        }],
    });
    let mut pass = frame
        .encoder
        .begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("hand resolve"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &targets.colour_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
    pass.set_pipeline(&resolve.pipeline);
    pass.set_bind_group(0, &bind_group, &[]);
    pass.draw(0..3, 0..1);
    Ok(())
}
