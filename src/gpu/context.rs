//! The device side of the GPU backend: the instance, adapter ranking, device and queue, limits,
//! the device-lost flag, waiting, map-reads and buffer-size checks. The other GPU modules borrow
//! its `device` and `queue`.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::gpu::GpuError;

/// Which adapters a backend may take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdapterChoice {
    /// A hardware GPU only (what `--backend auto` wants).
    Hardware,
    /// A hardware GPU if there is one, else a software one such as lavapipe (`--backend gpu`).
    Any,
}

/// What `hyq-gpu info` prints of an adapter.
#[derive(Clone, Debug, serde::Serialize)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    pub max_storage_buffer_binding_size: u64,
    pub max_buffer_size: u64,
    pub max_storage_buffers_per_shader_stage: u32,
    pub max_compute_invocations_per_workgroup: u32,
    pub max_compute_workgroups_per_dimension: u32,
}

/// The instance: backends from `WGPU_BACKEND` if set (`vulkan` makes a missing driver an error).
fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
}

fn is_software(info: &wgpu::AdapterInfo) -> bool {
    info.device_type == wgpu::DeviceType::Cpu
}

/// Every adapter wgpu can see.
pub fn list_adapters() -> Vec<AdapterSummary> {
    let adapters = pollster::block_on(instance().enumerate_adapters(wgpu::Backends::all()));
    adapters
        .iter()
        .map(|a| {
            let info = a.get_info();
            let l = a.limits();
            AdapterSummary {
                name: info.name.clone(),
                backend: format!("{:?}", info.backend),
                device_type: format!("{:?}", info.device_type),
                driver: format!("{} {}", info.driver, info.driver_info)
                    .trim()
                    .to_string(),
                max_storage_buffer_binding_size: l.max_storage_buffer_binding_size,
                max_buffer_size: l.max_buffer_size,
                max_storage_buffers_per_shader_stage: l.max_storage_buffers_per_shader_stage,
                max_compute_invocations_per_workgroup: l.max_compute_invocations_per_workgroup,
                max_compute_workgroups_per_dimension: l.max_compute_workgroups_per_dimension,
            }
        })
        .collect()
}

/// An opened adapter: device, queue and what is known about them.
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    lost: Arc<AtomicBool>,
    /// Nanoseconds per tick of the device's timestamps, where the adapter writes them
    /// (`wgpu::Features::TIMESTAMP_QUERY`); None where it does not.
    pub timestamp_period_ns: Option<f64>,
}

impl GpuContext {
    /// Opens the first suitable adapter (high-performance preferred).
    pub fn new(choice: AdapterChoice) -> Result<Self, GpuError> {
        let instance = instance();
        let mut adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        if adapters.is_empty() {
            return Err(GpuError::NoAdapter);
        }
        // Hardware first (discrete, then integrated), then Vulkan before GL.
        let rank = |a: &wgpu::Adapter| {
            let i = a.get_info();
            let kind = match i.device_type {
                wgpu::DeviceType::DiscreteGpu => 0,
                wgpu::DeviceType::IntegratedGpu => 1,
                wgpu::DeviceType::VirtualGpu | wgpu::DeviceType::Other => 2,
                wgpu::DeviceType::Cpu => 3,
            };
            let backend = if i.backend == wgpu::Backend::Gl { 1 } else { 0 };
            (kind, backend)
        };
        adapters.sort_by_key(rank);
        let adapter = adapters.remove(0);
        let info = adapter.get_info();
        if choice == AdapterChoice::Hardware && is_software(&info) {
            return Err(GpuError::SoftwareOnly { name: info.name });
        }
        let limits = adapter.limits();
        // Timestamps where the adapter has them: `bench` reports the device's own time.
        let features = adapter.features() & wgpu::Features::TIMESTAMP_QUERY;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("hyq-gpu"),
            required_limits: limits.clone(),
            required_features: features,
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device {
            adapter: info.name.clone(),
            message: e.to_string(),
        })?;
        let lost = Arc::new(AtomicBool::new(false));
        let flag = lost.clone();
        device.set_device_lost_callback(move |_, _| flag.store(true, Ordering::SeqCst));
        let timestamp_period_ns = features
            .contains(wgpu::Features::TIMESTAMP_QUERY)
            .then(|| queue.get_timestamp_period() as f64);
        Ok(Self {
            device,
            queue,
            info,
            limits,
            lost,
            timestamp_period_ns,
        })
    }

    /// The adapter's name, backend and type, e.g. "llvmpipe (LLVM 15.0.6, 256 bits), Vulkan, Cpu".
    pub fn device_description(&self) -> String {
        format!(
            "{}, {:?}, {:?}",
            self.info.name, self.info.backend, self.info.device_type
        )
    }

    /// Whether the adapter is a software rasteriser (lavapipe, llvmpipe).
    pub fn is_software(&self) -> bool {
        is_software(&self.info)
    }

    /// A device failure on this adapter.
    pub fn lost_error(&self, message: String) -> GpuError {
        GpuError::Lost {
            adapter: self.info.name.clone(),
            message,
        }
    }

    /// Fails with [`GpuError::TooBig`] when a buffer of `bytes` does not fit the device.
    pub fn check_size(
        &self,
        population: usize,
        what: &'static str,
        bytes: u64,
    ) -> Result<(), GpuError> {
        let limit = self
            .limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size);
        if bytes > limit {
            return Err(GpuError::TooBig {
                adapter: self.info.name.clone(),
                population,
                what,
                bytes,
                limit,
            });
        }
        Ok(())
    }

    /// Waits for the queue; a lost device is an error.
    pub fn wait(&self) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| self.lost_error(e.to_string()))?;
        if self.lost.load(Ordering::SeqCst) {
            return Err(self.lost_error("device lost".into()));
        }
        Ok(())
    }

    /// Waits for the queue, maps the first `bytes` of a MAP_READ buffer and returns a copy.
    pub fn map_read(&self, buffer: &wgpu::Buffer, bytes: u64) -> Result<Vec<u8>, GpuError> {
        let slice = buffer.slice(0..bytes);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.wait()?;
        rx.recv()
            .map_err(|e| self.lost_error(e.to_string()))?
            .map_err(|e| self.lost_error(e.to_string()))?;
        let out = slice
            .get_mapped_range()
            .map_err(|e| self.lost_error(e.to_string()))?
            .to_vec();
        buffer.unmap();
        Ok(out)
    }

    /// The compute pipeline of `entry` in `module` with its pipeline-overridable `constants`, its
    /// bind-group layout derived from the shader.
    pub fn compute_pipeline(
        &self,
        module: &wgpu::ShaderModule,
        entry: &str,
        constants: &[(&str, f64)],
    ) -> wgpu::ComputePipeline {
        self.device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: None,
                module,
                entry_point: Some(entry),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants,
                    ..Default::default()
                },
                cache: None,
            })
    }
}
