//! [`GpuContext`]: the device and queue every GPU pass of gabornorm records on, either the
//! caller's ([`GpuContext::from_device`], [`GpuContext::from_adapter`]) or one gabornorm
//! opens headless ([`GpuContext::new`]), with the capabilities the passes depend on.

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

/// What the noise passes need from a device beyond the WebGPU baseline: the bind groups,
/// storage buffers per stage and compute workgroup size they use.
struct Requirement {
    name: &'static str,
    ok: fn(&wgpu::Limits) -> bool,
}

const REQUIREMENTS: &[Requirement] = &[
    Requirement {
        name: "3 bind groups",
        ok: |l| l.max_bind_groups >= 3,
    },
    Requirement {
        name: "6 storage buffers per stage",
        ok: |l| l.max_storage_buffers_per_shader_stage >= 6,
    },
    Requirement {
        name: "64 KiB storage bindings",
        ok: |l| l.max_storage_buffer_binding_size >= 65536,
    },
    Requirement {
        name: "64-thread workgroups",
        ok: |l| {
            l.max_compute_invocations_per_workgroup >= 64 && l.max_compute_workgroup_size_x >= 64
        },
    },
];

/// The missing requirements of a device with `limits` (and, where known, `downlevel`).
fn missing_requirements(
    limits: &wgpu::Limits,
    downlevel: Option<&wgpu::DownlevelCapabilities>,
) -> Vec<&'static str> {
    let mut missing: Vec<&str> = REQUIREMENTS
        .iter()
        .filter(|r| !(r.ok)(limits))
        .map(|r| r.name)
        .collect();
    if downlevel.is_some_and(|d| !d.flags.contains(wgpu::DownlevelFlags::COMPUTE_SHADERS)) {
        missing.insert(0, "compute shaders");
    }
    missing
}

/// What the render and contrast passes may use on a device. Exact when the adapter is known
/// ([`GpuContext::new`], [`GpuContext::from_adapter`]); from the device alone
/// ([`GpuContext::from_device`]) the WebGPU guarantees are assumed, except on GL backends,
/// where vertex-stage storage buffers and per-sample shading are taken as absent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GpuCapabilities {
    /// Storage buffers readable in vertex shaders (the vertex-stage contrast estimate).
    pub vertex_storage: bool,
    /// 4x MSAA for `Rgba8UnormSrgb` colour and `Depth32Float` depth.
    pub msaa4: bool,
    /// `@interpolate(perspective, sample)`: every MSAA sample shaded.
    pub sample_shading: bool,
    /// `Rg32Float` as a render target (the unit-field renders).
    pub rg32float_target: bool,
    /// Largest 2D texture side.
    pub max_texture_side: u32,
}

impl GpuCapabilities {
    fn of_adapter(adapter: &wgpu::Adapter, device: &wgpu::Device) -> GpuCapabilities {
        let features = |f| adapter.get_texture_format_features(f);
        let downlevel = adapter.get_downlevel_capabilities().flags;
        let limits = device.limits();
        GpuCapabilities {
            vertex_storage: downlevel.contains(wgpu::DownlevelFlags::VERTEX_STORAGE)
                && limits.max_storage_buffers_per_shader_stage > 0,
            msaa4: features(wgpu::TextureFormat::Rgba8UnormSrgb)
                .flags
                .sample_count_supported(4)
                && features(wgpu::TextureFormat::Depth32Float)
                    .flags
                    .sample_count_supported(4),
            sample_shading: downlevel.contains(wgpu::DownlevelFlags::MULTISAMPLED_SHADING),
            rg32float_target: features(wgpu::TextureFormat::Rg32Float)
                .allowed_usages
                .contains(wgpu::TextureUsages::RENDER_ATTACHMENT),
            max_texture_side: limits.max_texture_dimension_2d,
        }
    }

    fn of_device(device: &wgpu::Device) -> GpuCapabilities {
        let limits = device.limits();
        let full = device.adapter_info().backend != wgpu::Backend::Gl;
        GpuCapabilities {
            vertex_storage: full && limits.max_storage_buffers_per_shader_stage > 0,
            msaa4: true,
            sample_shading: full,
            rg32float_target: true,
            max_texture_side: limits.max_texture_dimension_2d,
        }
    }
}

/// The device and queue every GPU pass of gabornorm records on (cheap to clone: wgpu's
/// handles are reference-counted).
#[derive(Clone)]
pub struct GpuContext {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    capabilities: GpuCapabilities,
}

impl std::fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuContext")
            .field("adapter", &self.describe())
            .field("capabilities", &self.capabilities)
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

    /// The adapter [`GpuContext::new`] would open, without opening a device: to decide
    /// whether a run will use the GPU at all (a device costs threads and memory, even in
    /// software).
    pub fn best_adapter(options: &GpuOptions) -> Result<wgpu::AdapterInfo> {
        pollster::block_on(choose_adapter(options)).map(|(_, info)| info)
    }

    async fn new_async(options: GpuOptions) -> Result<GpuContext> {
        let (adapter, info) = choose_adapter(&options).await?;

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
        // This device is gabornorm's own: errors outside an error scope are logged rather
        // than panicking (every pass runs inside scopes and reports its own errors as
        // `Error::Gpu`). A caller's device keeps the handlers its owner installed.
        device.on_uncaptured_error(Arc::new(|e: wgpu::Error| {
            log::error!("uncaptured GPU error: {e}");
        }));
        device.set_device_lost_callback(|reason, message| {
            log::error!("GPU device lost ({reason:?}): {message}");
        });
        let context = GpuContext {
            capabilities: GpuCapabilities::of_adapter(&adapter, &device),
            device,
            queue,
            info,
        };
        log::info!("GPU adapter: {}", context.describe());
        Ok(context)
    }

    /// Records on the caller's `device` and `queue` (clones of the handles; nothing is
    /// installed on the device). Capabilities are inferred from the device (see
    /// [`GpuCapabilities`]); [`GpuContext::from_adapter`] knows them exactly. Fails when the
    /// device's limits are below what the passes need.
    pub fn from_device(device: &wgpu::Device, queue: &wgpu::Queue) -> Result<GpuContext> {
        Self::checked(device, queue, GpuCapabilities::of_device(device), None)
    }

    /// [`GpuContext::from_device`] with the `adapter` the device was requested from, for
    /// exact capabilities (vertex-stage storage, MSAA, render formats).
    pub fn from_adapter(
        adapter: &wgpu::Adapter,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<GpuContext> {
        let downlevel = adapter.get_downlevel_capabilities();
        let capabilities = GpuCapabilities::of_adapter(adapter, device);
        Self::checked(device, queue, capabilities, Some(&downlevel))
    }

    fn checked(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        capabilities: GpuCapabilities,
        downlevel: Option<&wgpu::DownlevelCapabilities>,
    ) -> Result<GpuContext> {
        let info = device.adapter_info();
        let missing = missing_requirements(&device.limits(), downlevel);
        if !missing.is_empty() {
            return Err(Error::Gpu(format!(
                "the device on {} lacks {} (request the adapter's limits, `adapter.limits()`, \
                 when creating it)",
                describe_info(&info),
                missing.join(", ")
            )));
        }
        Ok(GpuContext {
            device: device.clone(),
            queue: queue.clone(),
            info,
            capabilities,
        })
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

    /// What the passes may use on this device.
    pub fn capabilities(&self) -> GpuCapabilities {
        self.capabilities
    }

    /// The device the passes are recorded for.
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The queue uploads and readbacks go through.
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// The device's limits (the adapter's, as requested).
    pub fn limits(&self) -> wgpu::Limits {
        self.device.limits()
    }

    /// The largest storage binding (and buffer) the device allows, bytes.
    pub fn max_storage_binding(&self) -> u64 {
        let limits = self.device.limits();
        limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size)
    }

    /// Waits until the device has finished all submitted work.
    pub(crate) fn wait(&self, what: &str) -> Result<()> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| Error::Gpu(format!("{what}: {e}")))
    }

    /// Copies `buffer` (usage `COPY_SRC`) into a staging buffer, waits for the device and
    /// returns its bytes: the one blocking readback of gabornorm, used where a caller asks
    /// for the data on the CPU.
    pub fn read_buffer(&self, buffer: &wgpu::Buffer, what: &str) -> Result<Vec<u8>> {
        let size = buffer.size();
        let staging = self.scoped(what, || {
            let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("gabornorm readback"),
                size,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let mut encoder = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("gabornorm readback"),
                });
            encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, size);
            self.queue.submit([encoder.finish()]);
            staging
        })?;
        self.map_staging(&staging, what)
    }

    /// Maps `staging` (after the submitted copy into it), waits, and returns its bytes.
    pub(crate) fn map_staging(&self, staging: &wgpu::Buffer, what: &str) -> Result<Vec<u8>> {
        self.map_all(&[staging], what)?;
        let bytes = staging
            .get_mapped_range(..)
            .map_err(|e| Error::Gpu(format!("{what}: reading the results: {e}")))?
            .to_vec();
        staging.unmap();
        Ok(bytes)
    }

    /// Maps every buffer of `staging` for reading (after the submitted copies into them) and
    /// waits once for the device: the one place readbacks block. The caller reads the mapped
    /// ranges and unmaps them.
    pub(crate) fn map_all(&self, staging: &[&wgpu::Buffer], what: &str) -> Result<()> {
        let (tx, rx) = std::sync::mpsc::channel();
        for (i, buffer) in staging.iter().enumerate() {
            let tx = tx.clone();
            buffer.map_async(wgpu::MapMode::Read, .., move |r| {
                let _ = tx.send((i, r));
            });
        }
        drop(tx);
        self.wait(what)?;
        let mut mapped = 0;
        for (i, r) in rx.iter() {
            r.map_err(|e| Error::Gpu(format!("{what}: mapping buffer {i}: {e}")))?;
            mapped += 1;
        }
        if mapped < staging.len() {
            return Err(Error::Gpu(format!("{what}: the readback was dropped")));
        }
        Ok(())
    }

    /// Runs `f` inside validation and out-of-memory error scopes; an error in either becomes
    /// an [`Error::Gpu`] prefixed with `what`.
    pub fn scoped<T>(&self, what: &str, f: impl FnOnce() -> T) -> Result<T> {
        ErrorScopes::new(&self.device).run(what, f)
    }
}

/// Enumerates the adapters on the backends of `WGPU_BACKEND` (default: all) and picks the
/// best usable one for `options` (see [`GpuContext::new`]).
async fn choose_adapter(options: &GpuOptions) -> Result<(wgpu::Adapter, wgpu::AdapterInfo)> {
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
            let downlevel = adapter.get_downlevel_capabilities();
            let missing = missing_requirements(&adapter.limits(), Some(&downlevel));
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
    candidates.sort_by_key(|(_, info)| (type_rank(info.device_type), backend_rank(info.backend)));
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
    Ok((adapter, info))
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
