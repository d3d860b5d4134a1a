//! The WGSL backend: every candidate of a population stepped at once in compute shaders (wgpu),
//! one invocation per candidate, the kernel policy evaluated on the GPU.
//!
//! The model and the policy's basis table go into read-only buffers once per problem; the states
//! are population-major buffers that stay on the device for the whole horizon, advanced a chunk of
//! control steps per dispatch (short enough for a desktop driver's watchdog). A generation reads
//! back only the final states and the running-cost accumulators; the terminal cost is then scored
//! by [`crate::task::rollout::summarize`], the same code as the CPU backend's.

pub mod layout;
pub mod shaders;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use wgpu::util::DeviceExt;

use crate::backend::{Backend, BackendError, TracedRollout};
use crate::dynamics::{Anchor, State};
use crate::gpu::layout::{
    GpuAccum, GpuAnchor, GpuBaseState, GpuSimParams, ShaderSizes, anchors, base_state, joint_state,
    model_buffer, sim_params, unpack_state,
};
use crate::sim::{Sample, sphere_force};
use crate::spatial::{Mat3, Motion, Quat, Transform, Vec3};
use crate::task::problem::Problem;
use crate::task::rollout::{RolloutSummary, RunningCost, summarize};

/// Rollout-steps per dispatch (candidates x control steps): at the 100M steps/s a large GPU should
/// reach, about 40 ms (an estimate: no hardware GPU was measured), well under the 2 s a desktop
/// driver allows a dispatch.
const STEPS_PER_DISPATCH_BUDGET: usize = 1 << 22;
/// The most control steps one invocation runs per dispatch. lavapipe silently stops (or corrupts)
/// an invocation after about 200 steps of this shader in one dispatch; 100 is safe there, and the
/// extra dispatches cost microseconds on a real GPU. `run` checks every rollout finished.
const MAX_STEPS_PER_DISPATCH: usize = 100;

/// Errors of the GPU backend.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no GPU adapter found: install a Vulkan driver (on Debian: mesa-vulkan-drivers for the \
         software one) or use --backend cpu"
    )]
    NoAdapter,
    #[error("no hardware GPU found, only the software adapter '{name}'")]
    SoftwareOnly { name: String },
    #[error("cannot open the device '{adapter}': {message}")]
    Device { adapter: String, message: String },
    #[error("the shaders do not compile on '{adapter}': {message}")]
    Shader { adapter: String, message: String },
    #[error(
        "a population of {population} needs a {what} buffer of {bytes} bytes, more than '{adapter}' \
         allows ({limit} bytes): use a smaller --pop or --backend cpu"
    )]
    TooBig {
        adapter: String,
        population: usize,
        what: &'static str,
        bytes: u64,
        limit: u64,
    },
    #[error("the GPU backend cannot run this: {0}")]
    Unsupported(String),
    #[error("the GPU device '{adapter}' failed: {message}")]
    Lost { adapter: String, message: String },
}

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

/// What `probe_stages` computes for one state: the outputs of every stage but `integrate`.
#[derive(Clone, Debug)]
pub struct StageProbe {
    pub x_world_from_body: Vec<Transform<f32>>,
    pub contact_force: Vec<Vec3<f32>>,
    pub contact_depth: Vec<f32>,
    pub base_acc: Motion<f32>,
    pub qdd: Vec<f32>,
    pub tau: Vec<f32>,
    /// The stiction anchors after `fwd_contact`.
    pub anchors: Vec<Anchor<f32>>,
}

/// One rollout's state on the device after some control steps, with its running cost.
#[derive(Clone, Debug)]
pub struct GpuRollout {
    pub state: State<f32>,
    pub running: RunningCost,
    /// Control steps completed (fewer than asked if it went non-finite).
    pub steps_done: usize,
}

/// Bytes of each population buffer for `n` rollouts (the last: the read-back of all but weights).
fn population_buffer_sizes(s: &ShaderSizes, n: usize) -> [(&'static str, u64); 6] {
    let sizes = [
        ("weights", (n * s.nparam * 4) as u64),
        ("base state", (n * size_of::<GpuBaseState>()) as u64),
        ("joint state", (n * 2 * s.nq * 4) as u64),
        (
            "contact anchor",
            (n * s.npair() * size_of::<GpuAnchor>()) as u64,
        ),
        ("running cost", (n * size_of::<GpuAccum>()) as u64),
    ];
    let readback = sizes[1..].iter().map(|(_, b)| b).sum();
    [
        sizes[0],
        sizes[1],
        sizes[2],
        sizes[3],
        sizes[4],
        ("read-back", readback),
    ]
}

/// What the shaders cannot size: a model without collision spheres.
fn check_model(problem: &Problem) -> Result<(), GpuError> {
    if problem.model.spheres.is_empty() {
        return Err(GpuError::Unsupported(
            "the model has no collision spheres (the GPU backend needs at least one)".into(),
        ));
    }
    Ok(())
}

/// The start state of candidate `r`: one for all, or one each.
fn start_of(starts: &[State<f32>], r: usize) -> &State<f32> {
    &starts[if starts.len() == 1 { 0 } else { r }]
}

struct Prepared {
    sizes: ShaderSizes,
    model_bytes: Vec<u8>,
    basis: Vec<f32>,
    rollout: wgpu::ComputePipeline,
    probe: wgpu::ComputePipeline,
    model_buf: wgpu::Buffer,
    basis_buf: wgpu::Buffer,
    population: Option<PopulationBuffers>,
}

struct PopulationBuffers {
    capacity: usize,
    params: wgpu::Buffer,
    weights: wgpu::Buffer,
    bases: wgpu::Buffer,
    joints: wgpu::Buffer,
    anchors: wgpu::Buffer,
    accums: wgpu::Buffer,
    readback: wgpu::Buffer,
    rollout_group: wgpu::BindGroup,
}

/// The WGSL backend on one adapter.
pub struct GpuBackend {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    limits: wgpu::Limits,
    lost: Arc<AtomicBool>,
    prepared: Option<Prepared>,
}

impl GpuBackend {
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
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("hyq-gpu"),
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device {
            adapter: info.name.clone(),
            message: e.to_string(),
        })?;
        let lost = Arc::new(AtomicBool::new(false));
        let flag = lost.clone();
        device.set_device_lost_callback(move |_, _| flag.store(true, Ordering::SeqCst));
        Ok(Self {
            device,
            queue,
            info,
            limits,
            lost,
            prepared: None,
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

    fn lost_error(&self, message: String) -> GpuError {
        GpuError::Lost {
            adapter: self.info.name.clone(),
            message,
        }
    }

    /// Opens an adapter (see [`GpuBackend::new`]) and checks that `population` candidates of
    /// `problem` fit it.
    pub fn for_problem(
        choice: AdapterChoice,
        problem: &Problem,
        population: usize,
    ) -> Result<Self, GpuError> {
        let gpu = Self::new(choice)?;
        gpu.check_population(problem, population)?;
        Ok(gpu)
    }

    /// Compiles the shaders for the problem's sizes and uploads its model and basis (once).
    fn prepare(&mut self, problem: &Problem) -> Result<(), GpuError> {
        check_model(problem)?;
        let sizes = ShaderSizes::of(problem);
        let model_bytes = model_buffer(problem);
        if let Some(p) = &self.prepared
            && p.sizes == sizes
            && p.model_bytes == model_bytes
            && p.basis == problem.basis
        {
            return Ok(());
        }
        let source = shaders::assemble(&sizes);
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("hyq-gpu rollout"),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        let pipeline = |entry: &str| {
            self.device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: None,
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    cache: None,
                })
        };
        let rollout = pipeline(shaders::ROLLOUT_ENTRY);
        let probe = pipeline(shaders::PROBE_ENTRY);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Shader {
                adapter: self.info.name.clone(),
                message: e.to_string(),
            });
        }
        let model_buf = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("model"),
                contents: &model_bytes,
                usage: wgpu::BufferUsages::STORAGE,
            });
        // A one-step placeholder keeps the binding non-empty for a zero-step horizon.
        let basis_data: Vec<f32> = if problem.basis.is_empty() {
            vec![0.0; sizes.nkernel.max(1)]
        } else {
            problem.basis.clone()
        };
        let basis_buf = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("basis"),
                contents: bytemuck::cast_slice(&basis_data),
                usage: wgpu::BufferUsages::STORAGE,
            });
        self.prepared = Some(Prepared {
            sizes,
            model_bytes,
            basis: problem.basis.clone(),
            rollout,
            probe,
            model_buf,
            basis_buf,
            population: None,
        });
        Ok(())
    }

    fn check_size(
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

    /// Whether a population of `n` candidates of this problem fits the device's buffers (and the
    /// model has something to collide with).
    pub fn check_population(&self, problem: &Problem, n: usize) -> Result<(), GpuError> {
        check_model(problem)?;
        for (what, bytes) in population_buffer_sizes(&ShaderSizes::of(problem), n.max(1)) {
            self.check_size(n, what, bytes)?;
        }
        Ok(())
    }

    /// Makes sure the population buffers hold `n` rollouts.
    fn ensure_population(&mut self, n: usize) -> Result<(), GpuError> {
        let p = self.prepared.as_ref().expect("prepared");
        if p.population.as_ref().is_some_and(|b| b.capacity >= n) {
            return Ok(());
        }
        let n = n.max(1);
        let sizes = population_buffer_sizes(&p.sizes, n);
        for (what, bytes) in sizes {
            self.check_size(n, what, bytes)?;
        }
        let readback_bytes = sizes[5].1;
        let storage = |label: &str, size: u64| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_DST
                    | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            })
        };
        let params = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("params"),
            size: size_of::<GpuSimParams>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let weights = storage("weights", sizes[0].1);
        let bases = storage("bases", sizes[1].1);
        let joints = storage("joint states", sizes[2].1);
        let anchor_buf = storage("anchors", sizes[3].1);
        let accums = storage("accums", sizes[4].1);
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("read-back"),
            size: readback_bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        // Bound at the trace binding when nothing is traced (the bind group keeps it alive).
        let trace_placeholder = storage("trace placeholder", 16);
        let rollout_group = self.rollout_group(
            p,
            &params,
            &weights,
            &bases,
            &joints,
            &anchor_buf,
            &accums,
            &trace_placeholder,
        );
        let p = self.prepared.as_mut().expect("prepared");
        p.population = Some(PopulationBuffers {
            capacity: n,
            params,
            weights,
            bases,
            joints,
            anchors: anchor_buf,
            accums,
            readback,
            rollout_group,
        });
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn rollout_group(
        &self,
        p: &Prepared,
        params: &wgpu::Buffer,
        weights: &wgpu::Buffer,
        bases: &wgpu::Buffer,
        joints: &wgpu::Buffer,
        anchors: &wgpu::Buffer,
        accums: &wgpu::Buffer,
        trace: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        self.bind_group(
            &p.rollout,
            &[
                (0, params),
                (1, &p.model_buf),
                (2, &p.basis_buf),
                (3, weights),
                (4, bases),
                (5, joints),
                (6, anchors),
                (7, accums),
                (9, trace),
            ],
        )
    }

    /// A bind group of whole buffers for `pipeline`'s (automatic) layout.
    fn bind_group(
        &self,
        pipeline: &wgpu::ComputePipeline,
        entries: &[(u32, &wgpu::Buffer)],
    ) -> wgpu::BindGroup {
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &pipeline.get_bind_group_layout(0),
            entries: &entries
                .iter()
                .map(|(binding, buffer)| wgpu::BindGroupEntry {
                    binding: *binding,
                    resource: buffer.as_entire_binding(),
                })
                .collect::<Vec<_>>(),
        })
    }

    /// Submits one dispatch of `pipeline` with one invocation per candidate.
    fn dispatch(&self, pipeline: &wgpu::ComputePipeline, group: &wgpu::BindGroup, n: usize) {
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, group, &[]);
            pass.dispatch_workgroups((n as u32).div_ceil(shaders::WORKGROUP_SIZE), 1, 1);
        }
        self.queue.submit([encoder.finish()]);
    }

    /// Uploads the candidates' weights and start states (one state for all, or one each).
    fn upload(&self, starts: &[State<f32>], candidates: &[Vec<f64>]) {
        let p = self.prepared.as_ref().expect("prepared");
        assert!(
            candidates.iter().all(|c| c.len() == p.sizes.nparam),
            "every candidate needs {} parameters",
            p.sizes.nparam
        );
        let b = p.population.as_ref().expect("population buffers");
        let n = candidates.len();
        let start = |r: usize| start_of(starts, r);
        let weights: Vec<f32> = candidates
            .iter()
            .flat_map(|c| c.iter().map(|&v| v as f32))
            .collect();
        let bases: Vec<GpuBaseState> = (0..n).map(|r| base_state(start(r))).collect();
        let joints: Vec<f32> = (0..n).flat_map(|r| joint_state(start(r))).collect();
        let anchor_data: Vec<GpuAnchor> = (0..n).flat_map(|r| anchors(start(r))).collect();
        let accums = vec![GpuAccum::default(); n];
        self.queue
            .write_buffer(&b.weights, 0, bytemuck::cast_slice(&weights));
        self.queue
            .write_buffer(&b.bases, 0, bytemuck::cast_slice(&bases));
        self.queue
            .write_buffer(&b.joints, 0, bytemuck::cast_slice(&joints));
        self.queue
            .write_buffer(&b.anchors, 0, bytemuck::cast_slice(&anchor_data));
        self.queue
            .write_buffer(&b.accums, 0, bytemuck::cast_slice(&accums));
    }

    fn wait(&self) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| self.lost_error(e.to_string()))?;
        if self.lost.load(Ordering::SeqCst) {
            return Err(self.lost_error("device lost".into()));
        }
        Ok(())
    }

    /// Copies `sources` (buffer, bytes) into the read-back buffer, maps it and returns the bytes.
    fn read_back(&self, sources: &[(&wgpu::Buffer, u64)]) -> Result<Vec<Vec<u8>>, GpuError> {
        let p = self.prepared.as_ref().expect("prepared");
        let b = p.population.as_ref().expect("population buffers");
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
        let mut offset = 0;
        for (src, bytes) in sources {
            encoder.copy_buffer_to_buffer(src, 0, &b.readback, offset, *bytes);
            offset += bytes;
        }
        self.queue.submit([encoder.finish()]);
        let bytes = self.map_read(&b.readback, offset)?;
        let mut out = vec![];
        let mut at = 0usize;
        for (_, n) in sources {
            out.push(bytes[at..at + *n as usize].to_vec());
            at += *n as usize;
        }
        Ok(out)
    }

    /// Waits for the queue, maps the first `bytes` of a MAP_READ buffer and returns a copy.
    fn map_read(&self, buffer: &wgpu::Buffer, bytes: u64) -> Result<Vec<u8>, GpuError> {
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

    /// Simulates `steps` control steps of each candidate's policy from `starts` (one state for all,
    /// or one per candidate) and returns the states and running costs.
    pub fn run(
        &mut self,
        problem: &Problem,
        starts: &[State<f32>],
        candidates: &[Vec<f64>],
        steps: usize,
    ) -> Result<Vec<GpuRollout>, GpuError> {
        Ok(self.run_traced(problem, starts, candidates, steps, None)?.0)
    }

    /// One candidate's whole rollout with every control step recorded on the device (what
    /// `replay` and `best_trajectory.csv` show).
    pub fn trajectory(
        &mut self,
        problem: &Problem,
        params: &[f64],
    ) -> Result<(GpuRollout, Vec<Sample>), GpuError> {
        let (mut rollouts, trace) = self.run_traced(
            problem,
            std::slice::from_ref(&problem.start),
            &[params.to_vec()],
            problem.steps,
            Some(0),
        )?;
        let rollout = rollouts.remove(0);
        let sizes = ShaderSizes::of(problem);
        let (nq, npair, ngeom) = (sizes.nq, sizes.npair(), sizes.ngeom);
        let feet = problem.model.foot_spheres();
        let dt = problem.cfg.dt as f64;
        let samples = trace
            .unwrap_or_default()
            .chunks_exact(sizes.trace_floats())
            .take(rollout.steps_done)
            .enumerate()
            .map(|(k, t)| {
                let f = |v: &[f32]| v.iter().map(|&x| x as f64).collect::<Vec<f64>>();
                let quat = Quat {
                    x: t[3],
                    y: t[4],
                    z: t[5],
                    w: t[6],
                };
                let j = &t[7..7 + 4 * nq];
                let pairs = &t[7 + 4 * nq..7 + 4 * nq + 4 * npair];
                let slot_force = |i: usize| {
                    pairs
                        .get(4 * i..4 * i + 3)
                        .map(|p| [p[0] as f64, p[1] as f64, p[2] as f64])
                };
                Sample {
                    time: problem.start.time + (k + 1) as f64 * dt,
                    base_pos: [t[0] as f64, t[1] as f64, t[2] as f64],
                    base_rpy: quat.to_mat3().to_rpy().to_f64(),
                    q: f(&j[..nq]),
                    qd: f(&j[nq..2 * nq]),
                    tau: f(&j[2 * nq..3 * nq]),
                    normal_force: t[7 + 4 * nq + 4 * npair] as f64,
                    max_penetration: pairs
                        .chunks_exact(4)
                        .fold(0.0f64, |a, p| a.max(p[3] as f64)),
                    q_target: f(&j[3 * nq..4 * nq]),
                    foot_forces: feet
                        .iter()
                        .map(|&s| sphere_force(s, ngeom, slot_force))
                        .collect(),
                }
            })
            .collect();
        Ok((rollout, samples))
    }

    /// `run`, and with `trace = Some(r)` every control step of candidate `r` read back too.
    fn run_traced(
        &mut self,
        problem: &Problem,
        starts: &[State<f32>],
        candidates: &[Vec<f64>],
        steps: usize,
        trace: Option<usize>,
    ) -> Result<(Vec<GpuRollout>, Option<Vec<f32>>), GpuError> {
        let n = candidates.len();
        if n == 0 {
            return Ok((vec![], None));
        }
        assert!(
            starts.len() == 1 || starts.len() == n,
            "one start or one per candidate"
        );
        self.prepare(problem)?;
        self.ensure_population(n)?;
        self.upload(starts, candidates);
        let steps = steps.min(problem.steps);
        let chunk = (STEPS_PER_DISPATCH_BUDGET / n).clamp(1, MAX_STEPS_PER_DISPATCH);
        let p = self.prepared.as_ref().expect("prepared");
        let b = p.population.as_ref().expect("population buffers");
        let trace_bytes = (steps.max(1) * p.sizes.trace_floats() * 4) as u64;
        let trace_buffers = match trace {
            None => None,
            Some(_) => {
                self.check_size(n, "trace", trace_bytes)?;
                let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("trace"),
                    size: trace_bytes,
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                });
                let group = self.rollout_group(
                    p, &b.params, &b.weights, &b.bases, &b.joints, &b.anchors, &b.accums, &buffer,
                );
                Some((buffer, group))
            }
        };
        let group = trace_buffers.as_ref().map_or(&b.rollout_group, |(_, g)| g);
        let mut first = 0;
        while first < steps {
            let count = chunk.min(steps - first);
            let mut params = sim_params(problem, n, first, count);
            if let Some(r) = trace {
                params.trace_candidate = r as u32;
            }
            self.queue
                .write_buffer(&b.params, 0, bytemuck::bytes_of(&params));
            self.dispatch(&p.rollout, group, n);
            first += count;
        }
        let s = p.sizes;
        let bytes = |per: usize| (n * per) as u64;
        let out = self.read_back(&[
            (&b.bases, bytes(size_of::<GpuBaseState>())),
            (&b.joints, bytes(2 * s.nq * 4)),
            (&b.anchors, bytes(s.npair() * size_of::<GpuAnchor>())),
            (&b.accums, bytes(size_of::<GpuAccum>())),
        ])?;
        let traced = match &trace_buffers {
            Some((buffer, _)) => Some(self.read_buffer(buffer, trace_bytes)?),
            None => None,
        };
        // Copied into typed vectors: a Vec<u8> need not be aligned for them.
        let bases: Vec<GpuBaseState> = bytemuck::pod_collect_to_vec(&out[0]);
        let joints: Vec<f32> = bytemuck::pod_collect_to_vec(&out[1]);
        let anchor_data: Vec<GpuAnchor> = bytemuck::pod_collect_to_vec(&out[2]);
        let accums: Vec<GpuAccum> = bytemuck::pod_collect_to_vec(&out[3]);
        if let Some(r) =
            (0..n).find(|&r| accums[r].non_finite == 0 && accums[r].steps_done as usize != steps)
        {
            return Err(self.lost_error(format!(
                "rollout {r} stopped after {} of {steps} steps without an error (a driver limit?)",
                accums[r].steps_done
            )));
        }
        let dt = problem.cfg.dt as f64;
        let rollouts = (0..n)
            .map(|r| {
                let a = accums[r];
                GpuRollout {
                    state: unpack_state(
                        start_of(starts, r),
                        &bases[r],
                        &joints[r * 2 * s.nq..(r + 1) * 2 * s.nq],
                        &anchor_data[r * s.npair()..(r + 1) * s.npair()],
                        a.steps_done as f64 * dt,
                    ),
                    running: a.to_running_cost(),
                    steps_done: a.steps_done as usize,
                }
            })
            .collect();
        Ok((rollouts, traced))
    }

    /// Reads a whole storage buffer (with COPY_SRC) through a fresh staging buffer.
    fn read_buffer(&self, buffer: &wgpu::Buffer, bytes: u64) -> Result<Vec<f32>, GpuError> {
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("staging"),
            size: bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
        encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, bytes);
        self.queue.submit([encoder.finish()]);
        Ok(bytemuck::pod_collect_to_vec(
            &self.map_read(&staging, bytes)?,
        ))
    }

    /// Runs every stage but `integrate` once on each state, with candidate `r`'s policy at control
    /// step `step_index` as the PD targets (for the parity tests).
    pub fn probe_stages(
        &mut self,
        problem: &Problem,
        states: &[State<f32>],
        candidates: &[Vec<f64>],
        step_index: usize,
    ) -> Result<Vec<StageProbe>, GpuError> {
        let n = candidates.len();
        assert_eq!(states.len(), n);
        self.prepare(problem)?;
        self.ensure_population(n)?;
        self.upload(states, candidates);
        let p = self.prepared.as_ref().expect("prepared");
        let b = p.population.as_ref().expect("population buffers");
        let s = p.sizes;
        let probe_bytes = (n * s.probe_floats() * 4) as u64;
        self.check_size(n, "stage probe", probe_bytes)?;
        let probe = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("probe"),
            size: probe_bytes,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let group = self.bind_group(
            &p.probe,
            &[
                (0, &b.params),
                (1, &p.model_buf),
                (2, &p.basis_buf),
                (3, &b.weights),
                (4, &b.bases),
                (5, &b.joints),
                (6, &b.anchors),
                (8, &probe),
            ],
        );
        let params = sim_params(problem, n, step_index, 1);
        self.queue
            .write_buffer(&b.params, 0, bytemuck::bytes_of(&params));
        self.dispatch(&p.probe, &group, n);
        let anchor_bytes = (n * s.npair() * size_of::<GpuAnchor>()) as u64;
        let anchor_out = self.read_back(&[(&b.anchors, anchor_bytes)])?;
        let floats = self.read_buffer(&probe, probe_bytes)?;
        let anchor_data: Vec<GpuAnchor> = bytemuck::pod_collect_to_vec(&anchor_out[0]);
        Ok((0..n)
            .map(|r| {
                let mut at = r * s.probe_floats();
                let mut take = |k: usize| {
                    let v = floats[at..at + k].to_vec();
                    at += k;
                    v
                };
                let x_world_from_body = (0..s.nbody)
                    .map(|_| {
                        let v = take(12);
                        Transform::new(
                            Mat3 {
                                m: [[v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]],
                            },
                            Vec3::new(v[9], v[10], v[11]),
                        )
                    })
                    .collect();
                let mut contact_force = vec![];
                let mut contact_depth = vec![];
                for _ in 0..s.npair() {
                    let v = take(4);
                    contact_force.push(Vec3::new(v[0], v[1], v[2]));
                    contact_depth.push(v[3]);
                }
                let a = take(6);
                let base_acc =
                    Motion::new(Vec3::new(a[0], a[1], a[2]), Vec3::new(a[3], a[4], a[5]));
                let qdd = take(s.nq);
                let tau = take(s.nq);
                let anchors = anchor_data[r * s.npair()..(r + 1) * s.npair()]
                    .iter()
                    .map(GpuAnchor::to_anchor)
                    .collect();
                StageProbe {
                    x_world_from_body,
                    contact_force,
                    contact_depth,
                    base_acc,
                    qdd,
                    tau,
                    anchors,
                }
            })
            .collect())
    }
}

impl Backend for GpuBackend {
    fn name(&self) -> String {
        format!("gpu ({})", self.device_description())
    }

    fn trajectory(
        &mut self,
        problem: &Problem,
        params: &[f64],
    ) -> Result<TracedRollout, BackendError> {
        let (r, samples) = GpuBackend::trajectory(self, problem, params)?;
        Ok(TracedRollout {
            summary: summarize(problem, &r.running, &r.state),
            final_state: r.state,
            samples,
        })
    }

    fn evaluate_with_states(
        &mut self,
        problem: &Problem,
        candidates: &[Vec<f64>],
    ) -> Result<Vec<(RolloutSummary, State<f32>)>, BackendError> {
        let rollouts = self.run(
            problem,
            std::slice::from_ref(&problem.start),
            candidates,
            problem.steps,
        )?;
        Ok(rollouts
            .into_iter()
            .map(|r| (summarize(problem, &r.running, &r.state), r.state))
            .collect())
    }
}
