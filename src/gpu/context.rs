//! A headless wgpu context: adapter selection, capability checks, device and queue.

use std::sync::Arc;

use crate::error::{Error, Result};

/// How to pick the adapter.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct GpuOptions {
    /// Reject software adapters (device type `Cpu`: llvmpipe/lavapipe, WARP, SwiftShader).
    /// When false they are accepted, but a hardware adapter is still preferred.
    pub require_hardware: bool,
    /// Only adapters whose name contains this (case-insensitive). `None` reads the
    /// `WGPU_ADAPTER_NAME` environment variable (unset: no constraint).
    pub adapter_name: Option<String>,
}

/// What the noise passes need from an adapter beyond the WebGPU baseline.
struct Requirement {
    name: &'static str,
    ok: fn(&wgpu::Limits, &wgpu::DownlevelCapabilities) -> bool,
}

const REQUIREMENTS: &[Requirement] = &[
    Requirement {
        name: "compute shaders",
        ok: |_, d| d.flags.contains(wgpu::DownlevelFlags::COMPUTE_SHADERS),
    },
    Requirement {
        name: "2 bind groups",
        ok: |l, _| l.max_bind_groups >= 2,
    },
    Requirement {
        name: "4 storage buffers per stage",
        ok: |l, _| l.max_storage_buffers_per_shader_stage >= 4,
    },
    Requirement {
        name: "64 KiB storage bindings",
        ok: |l, _| l.max_storage_buffer_binding_size >= 65536,
    },
    Requirement {
        name: "64-thread workgroups",
        ok: |l, _| {
            l.max_compute_invocations_per_workgroup >= 64 && l.max_compute_workgroup_size_x >= 64
        },
    },
];

/// The device and queue every GPU pass of gabornorm runs on.
pub struct GpuContext {
    adapter: wgpu::Adapter,
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
}

impl std::fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuContext")
            .field("adapter", &self.describe())
            .finish()
    }
}

/// Preference order of device types (lower is better).
fn type_rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// Preference order of backends (native APIs before GL).
fn backend_rank(b: wgpu::Backend) -> u8 {
    match b {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        wgpu::Backend::Gl => 1,
        _ => 2,
    }
}

fn describe_info(info: &wgpu::AdapterInfo) -> String {
    let mut s = format!("{} ({:?}, {:?}", info.name, info.backend, info.device_type);
    if !info.driver.is_empty() {
        s.push_str(", ");
        s.push_str(&info.driver);
        if !info.driver_info.is_empty() {
            s.push(' ');
            s.push_str(&info.driver_info);
        }
    }
    s.push(')');
    s
}

impl GpuContext {
    /// Picks an adapter and opens a device: backends from `WGPU_BACKEND` (default: all), the
    /// name filter of `options` or `WGPU_ADAPTER_NAME`, software adapters only if allowed,
    /// and the capabilities the noise passes need. Among the candidates, discrete before
    /// integrated before software, native APIs before GL. Never panics: no usable adapter is
    /// an [`Error::Gpu`] naming what was found and why it was rejected.
    pub fn new(options: GpuOptions) -> Result<GpuContext> {
        pollster::block_on(Self::new_async(options))
    }

    async fn new_async(options: GpuOptions) -> Result<GpuContext> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all());
        let adapters = instance.enumerate_adapters(backends).await;
        let wanted_name = options
            .adapter_name
            .clone()
            .or_else(|| std::env::var("WGPU_ADAPTER_NAME").ok())
            .map(|n| n.trim().to_lowercase())
            .filter(|n| !n.is_empty());

        let mut rejected = Vec::new();
        let mut candidates = Vec::new();
        for adapter in adapters {
            let info = adapter.get_info();
            let reason = if wanted_name
                .as_ref()
                .is_some_and(|n| !info.name.to_lowercase().contains(n.as_str()))
            {
                Some("name does not match".to_string())
            } else if options.require_hardware && info.device_type == wgpu::DeviceType::Cpu {
                Some("software adapter".to_string())
            } else {
                let limits = adapter.limits();
                let downlevel = adapter.get_downlevel_capabilities();
                let missing: Vec<&str> = REQUIREMENTS
                    .iter()
                    .filter(|r| !(r.ok)(&limits, &downlevel))
                    .map(|r| r.name)
                    .collect();
                (!missing.is_empty()).then(|| format!("lacks {}", missing.join(", ")))
            };
            match reason {
                Some(reason) => {
                    log::debug!("GPU adapter rejected: {}: {reason}", describe_info(&info));
                    rejected.push(format!("{}: {reason}", describe_info(&info)));
                }
                None => candidates.push((adapter, info)),
            }
        }
        candidates
            .sort_by_key(|(_, info)| (type_rank(info.device_type), backend_rank(info.backend)));
        let Some((adapter, info)) = candidates.into_iter().next() else {
            let mut message = String::from("no usable GPU adapter");
            if let Some(n) = &wanted_name {
                message.push_str(&format!(" named '{n}'"));
            }
            if options.require_hardware {
                message.push_str(" (hardware required)");
            }
            if rejected.is_empty() {
                message.push_str(&format!(
                    "; no adapter found on backends {backends:?} (set WGPU_BACKEND, or install a \
                     Vulkan driver such as Mesa's lavapipe)"
                ));
            } else {
                message.push_str("; rejected: ");
                message.push_str(&rejected.join("; "));
            }
            return Err(Error::Gpu(message));
        };

        // The adapter's own limits: the best the hardware allows (larger batches).
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("gabornorm"),
                required_features: wgpu::Features::empty(),
                required_limits: adapter.limits(),
                ..Default::default()
            })
            .await
            .map_err(|e| {
                Error::Gpu(format!(
                    "cannot open a device on {}: {e}",
                    describe_info(&info)
                ))
            })?;
        // Errors outside an error scope are logged rather than panicking; every pass of
        // gabornorm runs inside scopes and reports its own errors as `Error::Gpu`.
        device.on_uncaptured_error(Arc::new(|e: wgpu::Error| {
            log::error!("uncaptured GPU error: {e}");
        }));
        device.set_device_lost_callback(|reason, message| {
            log::error!("GPU device lost ({reason:?}): {message}");
        });
        let context = GpuContext {
            adapter,
            device,
            queue,
            info,
        };
        log::info!("GPU adapter: {}", context.describe());
        Ok(context)
    }

    /// The chosen adapter's information (name, backend, device type, driver).
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// One line for logs: `name (backend, device type, driver info)`.
    pub fn describe(&self) -> String {
        describe_info(&self.info)
    }

    /// Whether the adapter renders in software (device type `Cpu`, e.g. llvmpipe).
    pub fn is_software(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// Whether vertex shaders may read storage buffers (the real-time contrast path does;
    /// some GL adapters cannot).
    pub fn supports_vertex_storage(&self) -> bool {
        self.adapter
            .get_downlevel_capabilities()
            .flags
            .contains(wgpu::DownlevelFlags::VERTEX_STORAGE)
            && self.device.limits().max_storage_buffers_per_shader_stage > 0
    }

    pub fn adapter(&self) -> &wgpu::Adapter {
        &self.adapter
    }

    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// The device's limits (the adapter's, as requested).
    pub fn limits(&self) -> wgpu::Limits {
        self.device.limits()
    }

    /// Runs `f` inside validation and out-of-memory error scopes; an error in either becomes
    /// an [`Error::Gpu`] prefixed with `what`.
    pub fn scoped<T>(&self, what: &str, f: impl FnOnce() -> T) -> Result<T> {
        ErrorScopes::new(&self.device).run(what, f)
    }
}

/// Runs closures inside the error scopes of one device, turning wgpu's validation and
/// out-of-memory errors into [`Error::Gpu`] instead of the default panic.
pub(crate) struct ErrorScopes {
    device: wgpu::Device,
}

impl ErrorScopes {
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        ErrorScopes {
            device: device.clone(),
        }
    }

    pub(crate) fn run<T>(&self, what: &str, f: impl FnOnce() -> T) -> Result<T> {
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let value = f();
        let validation = pollster::block_on(validation.pop());
        let oom = pollster::block_on(oom.pop());
        match validation.or(oom) {
            Some(e) => Err(Error::Gpu(format!("{what}: {}", one_line(&e.to_string())))),
            None => Ok(value),
        }
    }
}

/// Collapses a multi-line wgpu error into one line.
fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}
