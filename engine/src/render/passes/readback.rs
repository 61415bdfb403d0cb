//! Readback, the headless end of the frame: copies the colour target to the CPU, rows
//! unpadded.

use crate::EngineError;
use crate::render::frame::FrameContext;

/// Bytes per row of a texture-to-buffer copy of `width` pixels: wgpu pads rows to 256 bytes.
/// Public so that every copy to the CPU (the viewer's screenshot too) pads the same way.
pub fn padded_bytes_per_row(width: u32, bytes_per_pixel: u32) -> u32 {
    (width * bytes_per_pixel).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
        * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
}

/// The pixels of a padded copy with the padding dropped: rows of `unpadded` bytes, packed.
pub fn unpad_rows(data: &[u8], padded: u32, unpadded: u32) -> Vec<u8> {
    let mut pixels = Vec::with_capacity(data.len() / padded as usize * unpadded as usize);
    for row in data.chunks_exact(padded as usize) {
        pixels.extend_from_slice(&row[..unpadded as usize]);
    }
    pixels
}

/// Copies the colour target to `frame.pixels`, waiting for the GPU.
pub fn read(frame: &mut FrameContext) -> Result<(), EngineError> {
    let size = frame.targets.size;
    let bytes_per_pixel = frame.targets.format.bytes_per_pixel();
    let unpadded = size.x * bytes_per_pixel;
    let padded = padded_bytes_per_row(size.x, bytes_per_pixel);
    let buffer = frame.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: padded as u64 * size.y as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    frame.encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture: &frame.targets.colour,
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
    let pixels = unpad_rows(&data, padded, unpadded);
    drop(data);
    buffer.unmap();
    frame.pixels = Some(pixels);
    Ok(())
}
