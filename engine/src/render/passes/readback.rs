//! Readback, the headless end of the frame: copies the colour target to the CPU, rows
//! unpadded.

use crate::error::EngineError;
use crate::render::passes::FrameContext;

/// Bytes per row of a texture-to-buffer copy of `width` pixels: wgpu pads rows to 256 bytes.
fn padded_bytes_per_row(width: u32, bytes_per_pixel: u32) -> u32 {
    (width * bytes_per_pixel).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
        * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
}

/// Copies `texture` (one mip, `bytes_per_pixel` per texel) to the CPU after the commands in
/// `encoder`, submitting them and waiting for the GPU: tightly packed rows. Every copy to the
/// CPU goes through here (the frame's readback, the viewer's screenshot).
pub fn read_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    mut encoder: wgpu::CommandEncoder,
    texture: &wgpu::Texture,
    bytes_per_pixel: u32,
) -> Result<Vec<u8>, EngineError> {
    let size = texture.size();
    let unpadded = size.width * bytes_per_pixel;
    let padded = padded_bytes_per_row(size.width, bytes_per_pixel);
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: padded as u64 * size.height as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(size.height),
            },
        },
        wgpu::Extent3d {
            depth_or_array_layers: 1,
            ..size
        },
    );
    queue.submit([encoder.finish()]);

    let (sender, receiver) = std::sync::mpsc::channel();
    buffer
        .slice(..)
        .map_async(wgpu::MapMode::Read, move |result| {
            let _ = sender.send(result);
        });
    device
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
    let mut pixels = Vec::with_capacity((unpadded * size.height) as usize);
    for row in data.chunks_exact(padded as usize) {
        pixels.extend_from_slice(&row[..unpadded as usize]);
    }
    drop(data);
    buffer.unmap();
    Ok(pixels)
}

/// Copies the colour target to `frame.pixels`, waiting for the GPU.
pub fn read(frame: &mut FrameContext) -> Result<(), EngineError> {
    let encoder = std::mem::replace(
        &mut frame.encoder,
        frame.device.create_command_encoder(&Default::default()),
    );
    let pixels = read_texture(
        frame.device,
        frame.queue,
        encoder,
        &frame.targets.colour,
        frame.targets.format.bytes_per_pixel(),
    )?;
    frame.pixels = Some(pixels);
    Ok(())
}
