//! The headless GPU device.

use std::fmt;

/// What fiberlod needs of a device, and how to get a software one, for the
/// errors that say none was found.
const NEEDS: &str = "fiberlod needs a Vulkan, Metal or DX12 device (or a GL device that meets WebGPU's limits); on \
Linux without a GPU, install the software Vulkan driver lavapipe: `apt-get install -y mesa-vulkan-drivers`";

/// Why the GPU half cannot run.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter, or none that can run fiberlod's passes.
    #[error("no usable GPU adapter ({0}). {NEEDS}")]
    NoAdapter(String),
    /// The adapter would not give a device.
    #[error("cannot open the GPU device '{adapter}': {msg}")]
    Device {
        /// The adapter's name.
        adapter: String,
        /// Why.
        msg: String,
    },
    /// A shader failed to compose or validate.
    #[error("shader '{name}': {msg}")]
    Shader {
        /// The shader module.
        name: String,
        /// What is wrong.
        msg: String,
    },
    /// Reading results back from the device failed.
    #[error("GPU readback failed: {0}")]
    Readback(String),
    /// A frame the device cannot draw, e.g. too large.
    #[error("cannot draw this frame: {0}")]
    Frame(String),
}

/// Silences the Vulkan loader stack's `error: XDG_RUNTIME_DIR is invalid or
/// not set` on a run that works: when the variable is unset or not a
/// folder, it is pointed at a private folder (`$TMPDIR/fiberlod-runtime-<uid>`,
/// mode 0700) before the first adapter is requested.
fn quiet_runtime_dir() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let ok = std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir());
        if ok {
            return;
        }
        #[cfg(unix)]
        let uid = {
            use std::os::unix::fs::MetadataExt;
            std::fs::metadata("/proc/self").map(|m| m.uid()).unwrap_or(0)
        };
        #[cfg(not(unix))]
        let uid = 0;
        let dir = std::env::temp_dir().join(format!("fiberlod-runtime-{uid}"));
        if std::fs::create_dir_all(&dir).is_ok() {
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
            }
            // Before any thread of ours reads the environment: the adapter's
            // threads start after this.
            std::env::set_var("XDG_RUNTIME_DIR", &dir);
        }
    });
}

/// The device the GPU tests run on, or a panic that says what they need and
/// how to install it (CI installs lavapipe).
#[cfg(test)]
pub(crate) fn test_gpu() -> Gpu {
    Gpu::new().unwrap_or_else(|e| panic!("the GPU tests need a device: {e}"))
}

/// A device and its queue, with what the adapter says about itself.
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// The adapter, for what a window's surface supports on it.
    pub adapter: wgpu::Adapter,
}

impl Gpu {
    /// The default adapter (high performance, any backend, or the ones
    /// `WGPU_BACKEND` names), or a clear error naming how to get a software
    /// one.
    pub fn new() -> Result<Gpu, GpuError> {
        Gpu::with_backends(None)
    }

    /// [`Gpu::new`] on the given backends only (`None`: wgpu's default,
    /// from the environment).
    pub fn with_backends(backends: Option<wgpu::Backends>) -> Result<Gpu, GpuError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        if let Some(b) = backends {
            desc.backends = b;
        }
        Gpu::open(&Gpu::instance(desc), None)
    }

    /// An instance made from `desc` (a window's one carries its display
    /// handle), with the loader's runtime folder made quiet first.
    pub fn instance(desc: wgpu::InstanceDescriptor) -> wgpu::Instance {
        quiet_runtime_dir();
        wgpu::Instance::new(desc)
    }

    /// The default adapter of `instance` that can present to `surface` (a
    /// window's), or to none, opened with the features and limits every
    /// pass needs.
    pub fn open(instance: &wgpu::Instance, surface: Option<&wgpu::Surface<'_>>) -> Result<Gpu, GpuError> {
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            compatible_surface: surface,
            ..Default::default()
        }))
        .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        // RADV's null device (RADV_FORCE_FAMILY set, `fiberlod bench --isa`'s
        // compiler) compiles but cannot render.
        if info.name.starts_with("Null hardware") {
            return Err(GpuError::NoAdapter(format!(
                "the adapter is {}, RADV's null device, which compiles shaders but cannot render: unset \
RADV_FORCE_FAMILY",
                info.name
            )));
        }
        // A GL adapter below WebGPU's downlevel limits cannot render to the
        // float targets the passes use; say so instead of failing on the first pass.
        let down = adapter.get_downlevel_capabilities();
        if !down.is_webgpu_compliant() {
            return Err(GpuError::NoAdapter(format!(
                "the only adapter, {} ({:?}), lacks WebGPU features: {:?}",
                info.name, info.backend, down.flags
            )));
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("fiberlod"),
            required_features: adapter.features()
                & (wgpu::Features::FLOAT32_FILTERABLE | wgpu::Features::TIMESTAMP_QUERY),
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device { adapter: info.name.clone(), msg: e.to_string() })?;
        Ok(Gpu { device, queue, info, adapter })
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Without any backend there is no adapter, and the error says what
    /// fiberlod needs and how to install a software device.
    #[test]
    fn no_adapter_says_what_to_install() {
        let e = Gpu::with_backends(Some(wgpu::Backends::empty())).err().expect("no backend, no adapter").to_string();
        assert!(e.contains("Vulkan") && e.contains("apt-get install -y mesa-vulkan-drivers"), "{e}");
    }
}
