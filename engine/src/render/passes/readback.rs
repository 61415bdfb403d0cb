//! Readback, the headless end of the frame: copies the colour target to the CPU, rows
//! unpadded.

use crate::EngineError;
use crate::render::frame::FrameContext;

/// Copies the colour target to `frame.pixels`, waiting for the GPU.
pub fn read(frame: &mut FrameContext) -> Result<(), EngineError> {
    let size = frame.targets.size;
    let unpadded = size.x * frame.targets.format.bytes_per_pixel();
    // Rows of a texture-to-buffer copy are padded to 256 bytes.
    let padded =
        unpadded.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = frame.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: padded as u64 * size.y as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    frame.encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture: &frame.targets.color,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(size.y),
            },
        },
        wgpu::Extent3d {
            width: size.x,
            height: size.y,
            depth_or_array_layers: 1,
        },
    );
    let encoder = std::mem::replace(
        &mut frame.encoder,
        frame.device.create_command_encoder(&Default::default()),
    );
    frame.queue.submit([encoder.finish()]);

    let (sender, receiver) = std::sync::mpsc::channel();
    buffer
        .slice(..)
        .map_async(wgpu::MapMode::Read, move |result| {
            let _ = sender.send(result);
        });
    frame
        .device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| EngineError::Gpu(format!("waiting for readback: {e}")))?;
    receiver
        .recv()
        .map_err(|_| EngineError::Gpu("readback callback never ran".into()))?
        .map_err(|e| EngineError::Gpu(format!("mapping readback buffer: {e}")))?;
    let data = buffer
        .slice(..)
        .get_mapped_range()
        .map_err(|e| EngineError::Gpu(format!("reading readback buffer: {e}")))?;
    let mut pixels = Vec::with_capacity((unpadded * size.y) as usize);
    for row in data.chunks_exact(padded as usize) {
        pixels.extend_from_slice(&row[..unpadded as usize]);
    }
    drop(data);
    buffer.unmap();
    frame.pixels = Some(pixels);
    Ok(())
}
