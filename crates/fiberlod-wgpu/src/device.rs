//! The headless GPU device.

use std::fmt;

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no GPU adapter found ({0}). fiberlod needs a Vulkan, Metal, DX12 or GL device; on Linux without a GPU, \
install the software Vulkan driver lavapipe: `apt-get install mesa-vulkan-drivers`"
    )]
    NoAdapter(String),
    #[error("cannot open the GPU device '{adapter}': {msg}")]
    Device { adapter: String, msg: String },
    #[error("shader '{name}': {msg}")]
    Shader { name: String, msg: String },
    #[error("GPU readback failed: {0}")]
    Readback(String),
    /// A frame the device cannot draw, e.g. too large.
    #[error("cannot draw this frame: {0}")]
    Frame(String),
}

/// A device and its queue, with what the adapter says about itself.
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
}

impl Gpu {
    /// The default adapter (high performance, any backend), or a clear
    /// error naming how to get a software one.
    pub fn new() -> Result<Gpu, GpuError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        }))
        .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("fiberlod"),
            required_features: adapter.features()
                & (wgpu::Features::FLOAT32_FILTERABLE | wgpu::Features::TIMESTAMP_QUERY),
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device { adapter: info.name.clone(), msg: e.to_string() })?;
        Ok(Gpu { device, queue, info })
    }

    /// A CPU implementation such as lavapipe / llvmpipe.
    pub fn is_software(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }
}

impl fmt::Display for Gpu {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} ({:?}, driver {} {}){}",
            self.info.name,
            self.info.backend,
            self.info.driver,
            self.info.driver_info,
            if self.is_software() { ", software device" } else { "" }
        )
    }
}
