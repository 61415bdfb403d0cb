//! GPU timestamps around the scene passes, where the adapter has them.

use crate::error::EngineError;
use crate::render::context::GpuContext;

/// The scene passes a frame can time: each writes two timestamps.
pub const MAX_TIMED_PASSES: u32 = 2;

/// Timestamp queries for the scene passes (two per pass) and the buffers that read them back.
pub struct Timestamps {
    pub set: wgpu::QuerySet,
    pub resolved: wgpu::Buffer,
    pub readback: wgpu::Buffer,
    /// Nanoseconds per timestamp tick.
    period: f64,
}

impl Timestamps {
    const COUNT: u32 = 2 * MAX_TIMED_PASSES;

    pub fn new(gpu: &GpuContext) -> Option<Self> {
        if !gpu
            .device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY)
        {
            return None;
        }
        let size = Self::COUNT as u64 * 8;
        let buffer = |label, usage| {
            gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        Some(Self {
            set: gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("pass timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: Self::COUNT,
            }),
            resolved: buffer(
                "resolved timestamps",
                wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            ),
            readback: buffer(
                "timestamp readback",
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
            period: gpu.queue.get_timestamp_period() as f64,
        })
    }

    /// The summed duration of the first `passes` passes, once the GPU has finished them.
    pub fn read(
        &self,
        device: &wgpu::Device,
        passes: u32,
    ) -> Result<std::time::Duration, EngineError> {
        let slice = self.readback.slice(..);
        slice.map_async(wgpu::MapMode::Read, |_| {});
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| EngineError::Gpu(format!("reading timestamps: {e}")))?;
        let ticks: Vec<u64> = {
            let data = slice
                .get_mapped_range()
                .map_err(|e| EngineError::Gpu(format!("reading timestamps: {e}")))?;
            bytemuck::cast_slice(&data).to_vec()
        };
        self.readback.unmap();
        let total: u64 = ticks
            .chunks_exact(2)
            .take(passes as usize)
            .map(|pair| pair[1].saturating_sub(pair[0]))
            .sum();
        Ok(std::time::Duration::from_nanos(
            (total as f64 * self.period) as u64,
        ))
    }
}
