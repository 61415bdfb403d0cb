//! The GPU: choosing an adapter and opening a device.
//!
//! A hardware adapter is preferred; without one, Mesa's software rasterisers serve (llvmpipe
//! through GL/EGL, lavapipe through Vulkan). `WGPU_BACKEND=vulkan|gl` restricts the choice.

use crate::error::EngineError;

/// Hardware first, then software; among equals, the order wgpu found them in.
fn sort_hardware_first(adapters: &mut [wgpu::Adapter]) {
    adapters.sort_by_key(|a| match a.get_info().device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu | wgpu::DeviceType::Other => 2,
        wgpu::DeviceType::Cpu => 3,
    });
}

/// An open device and what it runs on.
pub struct GpuContext {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
}

impl GpuContext {
    /// Opens the best adapter for rendering without a window, and logs which one it is.
    pub fn new_headless() -> Result<Self, EngineError> {
        let descriptor = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        let backends = descriptor.backends;
        let instance = wgpu::Instance::new(descriptor);
        let mut adapters = pollster::block_on(instance.enumerate_adapters(backends));
        sort_hardware_first(&mut adapters);
        let adapter = adapters
            .into_iter()
            .next()
            .ok_or_else(|| EngineError::NoAdapter {
                backends: format!("{backends:?}"),
            })?;
        Self::from_adapter(instance, adapter)
    }

    /// Opens the best adapter that can present to `surface` (a window's), and logs it.
    pub fn for_surface(
        instance: wgpu::Instance,
        surface: &wgpu::Surface<'_>,
    ) -> Result<Self, EngineError> {
        let backends = wgpu::Backends::from_env().unwrap_or_default();
        let mut adapters = pollster::block_on(instance.enumerate_adapters(backends));
        adapters.retain(|a| a.is_surface_supported(surface));
        sort_hardware_first(&mut adapters);
        let adapter = adapters
            .into_iter()
            .next()
            .ok_or_else(|| EngineError::NoAdapter {
                backends: format!("{backends:?} (able to present to the window)"),
            })?;
        Self::from_adapter(instance, adapter)
    }

    /// Opens a device on `adapter` with the adapter's own limits.
    pub fn from_adapter(
        instance: wgpu::Instance,
        adapter: wgpu::Adapter,
    ) -> Result<Self, EngineError> {
        let info = adapter.get_info();
        tracing::info!(
            adapter = %info.name,
            backend = ?info.backend,
            driver = %info.driver,
            driver_info = %info.driver_info,
            "using GPU adapter"
        );
        // Adapter-specific format features lift WebGPU's downlevel limits where the driver can
        // do more (GL llvmpipe renders to Rgba32Float only with it); timestamp queries time
        // the passes on the GPU, where the adapter has them.
        let required_features = adapter.features()
            & (wgpu::Features::TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES
                | wgpu::Features::TIMESTAMP_QUERY);
        let descriptor = wgpu::DeviceDescriptor {
            label: Some("engine device"),
            required_features,
            required_limits: adapter.limits(),
            ..Default::default()
        };
        let (device, queue) =
            pollster::block_on(adapter.request_device(&descriptor)).map_err(|e| {
                EngineError::Device {
                    adapter: info.name.clone(),
                    reason: e.to_string(),
                }
            })?;
        // Frame errors are caught by error scopes and returned; anything else is logged
        // rather than aborting the program.
        device.on_uncaptured_error(std::sync::Arc::new(|error| {
            tracing::error!("uncaptured GPU error: {error}");
        }));
        Ok(Self {
            instance,
            adapter,
            device,
            queue,
            info,
        })
    }

    /// Whether the device can render into `format`.
    pub fn can_render_to(&self, format: wgpu::TextureFormat) -> bool {
        self.adapter
            .get_texture_format_features(format)
            .allowed_usages
            .contains(wgpu::TextureUsages::RENDER_ATTACHMENT)
    }

    /// The MSAA sample counts (of [`crate::scene::MSAA_COUNTS`], 1 always) at which the device
    /// can render into `format` beside the depth target, and resolve it where the format is
    /// not an integer one (integer targets are resolved by hand, see `passes::resolve`; not on
    /// wgpu's GL backend, which cannot render into a texture a shader may read multisampled).
    pub fn msaa_counts(&self, format: wgpu::TextureFormat) -> Vec<u32> {
        // wgpu's GL backend cannot render into a multisampled texture that a shader may read
        // (gfx-rs/wgpu#6084), which the integer target's hand resolve needs.
        let hand_resolved = matches!(
            format.sample_type(None, None),
            Some(wgpu::TextureSampleType::Uint | wgpu::TextureSampleType::Sint)
        );
        if hand_resolved && self.info.backend == wgpu::Backend::Gl {
            return vec![1];
        }
        let colour = self.adapter.get_texture_format_features(format).flags;
        let depth = self
            .adapter
            .get_texture_format_features(crate::render::formats::DEPTH_FORMAT)
            .flags;
        let resolves =
            colour.contains(wgpu::TextureFormatFeatureFlags::MULTISAMPLE_RESOLVE) || hand_resolved;
        crate::scene::MSAA_COUNTS
            .into_iter()
            .filter(|&n| {
                n == 1
                    || (resolves
                        && colour.sample_count_supported(n)
                        && depth.sample_count_supported(n))
            })
            .collect()
    }

    /// One line naming the adapter, backend and driver, for logs and reports.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {} {})",
            self.info.name, self.info.backend, self.info.driver, self.info.driver_info
        )
    }
}
