//! The WGSL backend: every candidate of a population stepped at once in compute shaders (wgpu),
//! one invocation per candidate, the kernel policy evaluated on the GPU.
//!
//! The model and the policy's basis table go into read-only buffers once per system; the states
//! are population-major buffers that stay on the device for the whole horizon, advanced a chunk of
//! control steps per dispatch (short enough for a desktop driver's watchdog). A generation reads
//! back only the final states and the running-cost accumulators; the terminal cost is then scored
//! by [`crate::task::rollout::summarize`], the same code as the CPU backend's.

pub mod buffers;
pub mod context;
pub mod error;
pub mod layout;
pub mod pack;
pub mod probe;
pub mod rollout;
pub mod shaders;

use wgpu::util::DeviceExt;

use crate::gpu::buffers::{PopulationBuffers, population_buffer_sizes};
use crate::gpu::layout::{ShaderSizes, model_buffer};
use crate::task::system::System;

pub use context::{AdapterChoice, AdapterSummary, GpuContext, list_adapters};
pub use error::GpuError;
pub use probe::StageProbe;
pub use rollout::GpuRollout;

/// What the shaders cannot run: a model without collision spheres, or one whose tree is not the
/// trunk with chains hanging from it (the step's sweep takes a body's parent to be the trunk or the
/// body before it).
fn check_model(system: &System) -> Result<(), GpuError> {
    let parents = &system.model.body_parent;
    if let Some(i) = (1..parents.len()).find(|&i| parents[i] != 0 && parents[i] != i - 1) {
        return Err(GpuError::Unsupported(format!(
            "body '{}' hangs from '{}', which is neither the trunk nor the body before it: the \
             GPU backend takes robots whose limbs are chains from the trunk (use --backend cpu)",
            system.model.body_name[i], system.model.body_name[parents[i]]
        )));
    }
    if system.model.spheres.is_empty() {
        return Err(GpuError::Unsupported(
            "the model has no collision spheres (the GPU backend needs at least one)".into(),
        ));
    }
    Ok(())
}

/// The compiled pipelines and uploaded model of one system, and its population buffers.
pub(crate) struct Prepared {
    sizes: ShaderSizes,
    model_bytes: Vec<u8>,
    basis: Vec<f32>,
    /// `rollout` without the trace code (every generation), and with it (one candidate's trace,
    /// compiled on its first use).
    rollout: wgpu::ComputePipeline,
    rollout_traced: Option<wgpu::ComputePipeline>,
    probe: wgpu::ComputePipeline,
    /// The module, for pipelines made on demand (`probe_spatial`, a test entry point).
    module: wgpu::ShaderModule,
    model_buf: wgpu::Buffer,
    basis_buf: wgpu::Buffer,
    population: Option<PopulationBuffers>,
}

/// The WGSL backend on one adapter: the context, and the pipelines and buffers of the last system.
pub struct GpuBackend {
    ctx: GpuContext,
    prepared: Option<Prepared>,
    /// The device's own time for the last generation's dispatches, seconds (its timestamps;
    /// None where the adapter has none).
    last_device_seconds: Option<f64>,
}

impl GpuBackend {
    /// Opens the first suitable adapter (high-performance preferred).
    pub fn new(choice: AdapterChoice) -> Result<Self, GpuError> {
        Ok(Self {
            ctx: GpuContext::new(choice)?,
            prepared: None,
            last_device_seconds: None,
        })
    }

    /// The adapter's name, backend and type, e.g. "llvmpipe (LLVM 15.0.6, 256 bits), Vulkan, Cpu".
    pub fn device_description(&self) -> String {
        self.ctx.device_description()
    }

    /// Whether the adapter is a software rasteriser (lavapipe, llvmpipe).
    pub fn is_software(&self) -> bool {
        self.ctx.is_software()
    }

    /// The device's own time from the first dispatch's start to the last one's end in the last
    /// generation (or `run`), seconds, from its timestamps; None where the adapter has none.
    pub fn last_device_seconds(&self) -> Option<f64> {
        self.last_device_seconds
    }

    /// Opens an adapter (see [`GpuBackend::new`]) and checks that `population` candidates of
    /// `system` fit it.
    pub fn for_system(
        choice: AdapterChoice,
        system: &System,
        population: usize,
    ) -> Result<Self, GpuError> {
        let gpu = Self::new(choice)?;
        gpu.check_population(system, population)?;
        Ok(gpu)
    }

    /// Compiles the shaders for the system's sizes and uploads its model and basis (once).
    fn prepare(&mut self, system: &System) -> Result<(), GpuError> {
        check_model(system)?;
        let sizes = ShaderSizes::of(system);
        let substeps = system.cfg.substeps.max(1);
        if self.ctx.is_software() && !rollout::fits_software_dispatch(&sizes, substeps) {
            return Err(GpuError::Unsupported(format!(
                "one control step of this robot ({} spheres, {substeps} substeps) runs {} loop \
                 iterations, more than the software adapter's {} per dispatch: use \
                 --backend cpu, or fewer collision spheres",
                sizes.nsphere,
                rollout::loop_iterations_per_step(&sizes, substeps),
                rollout::SOFTWARE_LOOP_ITERATIONS
            )));
        }
        let model_bytes = model_buffer(system);
        self.check_model_uniform(system, model_bytes.len())?;
        if let Some(p) = &self.prepared
            && p.sizes == sizes
            && p.model_bytes == model_bytes
            && p.basis == system.basis
        {
            return Ok(());
        }
        let source = shaders::assemble(&sizes);
        let scope = self
            .ctx
            .device
            .push_error_scope(wgpu::ErrorFilter::Validation);
        let module = self
            .ctx
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("hyq-gpu rollout"),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        let rollout = self
            .ctx
            .compute_pipeline(&module, shaders::ROLLOUT_ENTRY, &[]);
        let probe = self
            .ctx
            .compute_pipeline(&module, shaders::PROBE_ENTRY, &[]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Shader {
                adapter: self.ctx.info.name.clone(),
                message: e.to_string(),
            });
        }
        let model_buf = self
            .ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("model"),
                contents: &model_bytes,
                usage: wgpu::BufferUsages::UNIFORM,
            });
        // A one-step placeholder keeps the binding non-empty for a zero-step horizon.
        let basis_data: Vec<f32> = if system.basis.is_empty() {
            vec![0.0; sizes.nkernel.max(1)]
        } else {
            system.basis.clone()
        };
        let basis_buf = self
            .ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("basis"),
                contents: bytemuck::cast_slice(&basis_data),
                usage: wgpu::BufferUsages::STORAGE,
            });
        self.prepared = Some(Prepared {
            sizes,
            model_bytes,
            basis: system.basis.clone(),
            rollout,
            rollout_traced: None,
            probe,
            module,
            model_buf,
            basis_buf,
            population: None,
        });
        Ok(())
    }

    /// Whether a population of `n` candidates of this system fits the device's buffers (and the
    /// model has something to collide with).
    pub fn check_population(&self, system: &System, n: usize) -> Result<(), GpuError> {
        check_model(system)?;
        self.check_model_uniform(system, model_buffer(system).len())?;
        self.check_dispatch(n)?;
        for (what, bytes) in population_buffer_sizes(&ShaderSizes::of(system), n.max(1)) {
            self.ctx.check_size(n, what, bytes)?;
        }
        Ok(())
    }

    /// Whether the model's `bytes` fit the adapter's uniform buffers (the shaders read it from
    /// one).
    fn check_model_uniform(&self, system: &System, bytes: usize) -> Result<(), GpuError> {
        let bytes = bytes as u64;
        let limit = self.ctx.limits.max_uniform_buffer_binding_size;
        if bytes > limit {
            return Err(GpuError::Unsupported(format!(
                "the model's {} bodies and {} collision spheres make a {bytes}-byte model buffer, \
                 more than '{}' binds as a uniform ({limit} bytes): use --backend cpu, or fewer \
                 collision spheres",
                system.model.nbody(),
                system.model.spheres.len(),
                self.ctx.info.name
            )));
        }
        Ok(())
    }

    /// The most rollouts one dispatch reaches (one invocation each).
    pub fn max_rollouts_per_dispatch(&self) -> usize {
        self.ctx.limits.max_compute_workgroups_per_dimension as usize
            * shaders::WORKGROUP_SIZE as usize
    }

    /// Whether one dispatch reaches `n` rollouts (one invocation each, in workgroups of
    /// [`shaders::WORKGROUP_SIZE`] along one dimension).
    pub(crate) fn check_dispatch(&self, n: usize) -> Result<(), GpuError> {
        let workgroups = n.div_ceil(shaders::WORKGROUP_SIZE as usize);
        let max = self.ctx.limits.max_compute_workgroups_per_dimension as usize;
        if workgroups > max {
            return Err(GpuError::Unsupported(format!(
                "{n} rollouts at once (the population times its worlds per candidate) need \
                 {workgroups} workgroups of {}, more than '{}' dispatches at once ({max}): use a \
                 smaller --pop or --worlds",
                shaders::WORKGROUP_SIZE,
                self.ctx.info.name
            )));
        }
        Ok(())
    }
}
