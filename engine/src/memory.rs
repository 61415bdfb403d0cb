//! What the process and the GPU device hold, counted between frames: read only, for the soak
//! that shows them flat over hours (docs/RELIABILITY.md, "Hours without growth").
//!
//! The GPU figures are the device's own counts (wgpu's `counters` feature): every buffer and
//! texture alive on the device, the renderer's and a window's (its presenter, the lab panel)
//! alike, and the bytes allocated for them where the backend allocates them itself (Vulkan;
//! on GL the driver does, and the bytes read 0). Rejected: a count kept by the renderer beside
//! each of its caches, which would miss what it forgot to count, and what others on the same
//! device hold.

/// The figures at one moment.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct MemoryFigures {
    /// The process's resident set (`VmRSS`, Linux; None elsewhere).
    pub resident_bytes: Option<u64>,
    /// Buffers, textures and bind groups alive on the device, as its backend counts them.
    /// wgpu-hal 30's Vulkan backend counts a texture's release but, of creations, only those
    /// of textures made outside it (a window's), so there the textures figure reads 0 or
    /// below and only the texture bytes say anything; GL counts textures right and no bytes.
    pub gpu_buffers: i64,
    pub gpu_textures: i64,
    pub gpu_bind_groups: i64,
    /// Bytes allocated for buffers and textures (0 where the backend does not count them).
    pub gpu_buffer_bytes: i64,
    pub gpu_texture_bytes: i64,
    /// The device's allocator: bytes in live allocations and bytes of the memory blocks it
    /// holds (None where the backend has no such report: GL).
    pub allocator_allocated_bytes: Option<u64>,
    pub allocator_reserved_bytes: Option<u64>,
}

impl MemoryFigures {
    /// The figures of this process and of `device` once the device is idle: the work
    /// submitted finished and what it held released (wgpu frees a dropped buffer only when
    /// the GPU is done with it), so that two samples of the same state read the same. The
    /// caller waits for its frames in flight here.
    pub fn settled(device: &wgpu::Device) -> Self {
        let _ = device.poll(wgpu::PollType::wait_indefinitely());
        Self::now(device)
    }

    /// The figures of this process and of `device` now (what the GPU still uses included).
    pub fn now(device: &wgpu::Device) -> Self {
        let hal = device.get_internal_counters().hal;
        let count = |c: isize| c as i64;
        let report = device.generate_allocator_report();
        Self {
            allocator_allocated_bytes: report.as_ref().map(|r| r.total_allocated_bytes),
            allocator_reserved_bytes: report.as_ref().map(|r| r.total_reserved_bytes),
            resident_bytes: resident_bytes(),
            gpu_buffers: count(hal.buffers.read()),
            gpu_textures: count(hal.textures.read()),
            gpu_bind_groups: count(hal.bind_groups.read()),
            gpu_buffer_bytes: count(hal.buffer_memory.read()),
            gpu_texture_bytes: count(hal.texture_memory.read()),
        }
    }

    /// The GPU's bytes, buffers and textures together.
    pub fn gpu_bytes(&self) -> i64 {
        self.gpu_buffer_bytes + self.gpu_texture_bytes
    }
}

/// The resident set of this process in bytes, from `/proc/self/status` (None where there is
/// no such file).
pub fn resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_resident_set_grows_with_memory_touched() {
        let Some(before) = resident_bytes() else {
            return; // not Linux: nothing to read (the soak says so)
        };
        let block = vec![1u8; 64 << 20];
        let after = resident_bytes().unwrap();
        assert!(
            after >= before + (48 << 20),
            "{before} → {after} with 64 MiB touched"
        );
        drop(block);
    }
}
