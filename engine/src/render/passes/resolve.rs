//! The hand resolve: under MSAA the integer linear target (`Rgba32Uint` holding f32 bits)
//! cannot be resolved by the hardware, which averages only float and normalised formats, so a
//! full-screen pass reads each pixel's samples as f32 and writes their mean. Rejected: an
//! `Rgba32Float` target resolved by the hardware — GL llvmpipe renders to it only with
//! adapter-specific format features and does not multisample it everywhere; the integer
//! target renders on every adapter here, and its mean is the exact f32 box filter.

use crate::error::EngineError;
use crate::render::formats::OutputFormat;
use crate::render::passes::FrameContext;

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
