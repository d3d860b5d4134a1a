//! Rollouts on the GPU: the horizon in chunks of control steps per dispatch, the running costs and
//! final states read back once, and the step-by-step trace of one candidate.

use wgpu::util::DeviceExt;

use crate::dynamics::State;
use crate::gpu::buffers::{TIMESTAMP_BYTES, start_of};
use crate::gpu::layout::{
    GpuAccum, GpuAnchor, GpuBaseState, GpuJob, GpuSimParams, ShaderSizes, sim_params,
};
use crate::gpu::pack::{pair_slot, unpack_state};
use crate::gpu::{GpuBackend, GpuError, shaders};
use crate::sim::{Sample, body_force, sphere_force};
use crate::spatial::{Mat3Ext, Quat, QuatExt, Vec3Ext};
use crate::task::rollout::RunningCost;
use crate::task::system::System;

/// Rollout-steps per dispatch (rollouts x physics steps): at the 100M steps/s a large GPU should
/// reach, about 40 ms (an estimate: no hardware GPU was measured), well under the 2 s a desktop
/// driver allows a dispatch.
const STEPS_PER_DISPATCH_BUDGET: usize = 1 << 22;

/// The loop iterations one invocation may run per dispatch on lavapipe: llvmpipe ends every loop
/// of a shader invocation once the loops together have iterated 65535 times
/// (`LP_MAX_TGSI_LOOP_ITERATIONS`, one counter shared by every loop), without an error: the
/// rollout just stops. `run` checks every rollout finished.
pub const SOFTWARE_LOOP_ITERATIONS: usize = 65535;

/// Loop iterations of one control step of `rollout` (src/task/rollout.wgsl, the traced pipeline),
/// as llvmpipe counts them: a loop of k iterations costs k + 1 (the pass that leaves it counts
/// too), every loop as if the compiler unrolled none, both the policy's and the held targets'
/// loops (lanes of a group may take either). An upper bound: HyQ2Max's rear, 951 by this count,
/// stopped after 200 control steps in one dispatch (about 330 each).
pub fn loop_iterations_per_step(s: &ShaderSizes, substeps: usize) -> usize {
    let pass = |k: usize| k + 1;
    let (nq, nbody, nsphere, ngeom) = (s.nq, s.nbody, s.nsphere, s.ngeom);
    let npair = nsphere * ngeom;
    // eval_policy (the joints, each its kernels), the held targets
    let targets = pass(nq) + nq * pass(s.nkernel) + pass(nq);
    // fwd_actuation; fwd_tree's bodies, each body's spheres, each sphere's geometries;
    // fwd_acceleration's two passes; integrate's two loops
    let substep = pass(nq)
        + pass(nbody - 1)
        + (nsphere + nbody)
        + nsphere * pass(ngeom)
        + 2 * pass(nbody - 1)
        + 2 * pass(nq);
    // running_cost: the joints, then three loops over the spheres, each with the geometries of
    // some (the foot loop twice)
    let cost = pass(nq) + 3 * pass(nsphere) + 4 * nsphere * pass(ngeom);
    // write_trace
    let trace = pass(3) + pass(4) + pass(nq) + pass(npair) + npair * pass(4);
    // the chunk loop's iteration, the substeps, the finiteness check
    1 + targets + pass(substeps) + substeps * substep + pass(nq) + cost + trace
}

/// Loop iterations of a dispatch besides its control steps: loading and storing the state, and
/// the chunk loop's last pass.
fn loop_iterations_per_dispatch(s: &ShaderSizes) -> usize {
    2 * (s.nq + 1) + 1
}

/// Whether one control step fits a software adapter's loop limit in one dispatch.
pub fn fits_software_dispatch(sizes: &ShaderSizes, substeps: usize) -> bool {
    loop_iterations_per_dispatch(sizes) + loop_iterations_per_step(sizes, substeps.max(1))
        <= SOFTWARE_LOOP_ITERATIONS
}

/// The control steps per dispatch for `n` rollouts of `substeps` physics steps each: the hardware
/// budget above, and on a software adapter no more than its loop limit lets one invocation run
/// (at least one: [`fits_software_dispatch`] says whether one fits).
pub fn chunk_steps(n: usize, sizes: &ShaderSizes, substeps: usize, software: bool) -> usize {
    let substeps = substeps.max(1);
    let budget = (STEPS_PER_DISPATCH_BUDGET / (n.max(1) * substeps)).max(1);
    if software {
        let free = SOFTWARE_LOOP_ITERATIONS.saturating_sub(loop_iterations_per_dispatch(sizes));
        budget.min((free / loop_iterations_per_step(sizes, substeps)).max(1))
    } else {
        budget
    }
}

/// One rollout's state on the device after some control steps, with its running cost.
#[derive(Clone, Debug)]
pub struct GpuRollout {
    pub state: State<f32>,
    pub running: RunningCost,
    /// Control steps completed (fewer than asked if it went non-finite).
    pub steps_done: usize,
}

impl GpuBackend {
    /// Simulates `steps` control steps of each candidate's policy from `starts` (one state for all,
    /// or one per candidate) and returns the states and running costs.
    pub fn run(
        &mut self,
        system: &System,
        starts: &[State<f32>],
        candidates: &[Vec<f64>],
        steps: usize,
    ) -> Result<Vec<GpuRollout>, GpuError> {
        let jobs: Vec<GpuJob> = GpuJob::candidate_major(candidates.len(), 1, 0, 0).collect();
        Ok(self
            .run_traced(
                system,
                std::slice::from_ref(system),
                Some(starts),
                candidates,
                &jobs,
                steps,
                None,
            )?
            .0)
    }

    /// Simulates every candidate in every world (systems that differ from `system` only in what
    /// a world changes: see `Problem::world`), each from its world's start: `candidates.len() x
    /// worlds.len()` rollouts, candidate-major (rollout `c K + w` is candidate `c` in world `w`).
    pub fn run_worlds(
        &mut self,
        system: &System,
        worlds: &[System],
        candidates: &[Vec<f64>],
        steps: usize,
    ) -> Result<Vec<GpuRollout>, GpuError> {
        let jobs: Vec<GpuJob> =
            GpuJob::candidate_major(candidates.len(), worlds.len(), 0, 0).collect();
        self.run_jobs(system, worlds, candidates, &jobs, steps)
    }

    /// Simulates rollout `r` as candidate `jobs[r].candidate` in world `jobs[r].world`, each from
    /// its world's start: several runs' generations (each its candidates in its own worlds) in
    /// one dispatch, one result per job in order.
    pub fn run_jobs(
        &mut self,
        system: &System,
        worlds: &[System],
        candidates: &[Vec<f64>],
        jobs: &[GpuJob],
        steps: usize,
    ) -> Result<Vec<GpuRollout>, GpuError> {
        Ok(self
            .run_traced(system, worlds, None, candidates, jobs, steps, None)?
            .0)
    }

    /// One candidate's whole rollout with every control step recorded on the device (what
    /// `replay` and `best_trajectory.csv` show).
    pub fn trajectory(
        &mut self,
        system: &System,
        params: &[f64],
    ) -> Result<(GpuRollout, Vec<Sample>), GpuError> {
        self.trajectory_in(system, system, params)
    }

    /// [`GpuBackend::trajectory`] in one world of the system.
    pub fn trajectory_in(
        &mut self,
        system: &System,
        world: &System,
        params: &[f64],
    ) -> Result<(GpuRollout, Vec<Sample>), GpuError> {
        let (mut rollouts, trace) = self.run_traced(
            system,
            std::slice::from_ref(world),
            None,
            &[params.to_vec()],
            &[GpuJob::default()],
            system.steps,
            Some(0),
        )?;
        let rollout = rollouts.remove(0);
        let sizes = ShaderSizes::of(system);
        let (nq, npair, ngeom) = (sizes.nq, sizes.npair(), sizes.ngeom);
        let feet = system.model.foot_spheres();
        let dt = system.cfg.dt as f64;
        let samples = trace
            .unwrap_or_default()
            .chunks_exact(sizes.trace_floats())
            .take(rollout.steps_done)
            .enumerate()
            .map(|(k, t)| {
                let f = |v: &[f32]| v.iter().map(|&x| x as f64).collect::<Vec<f64>>();
                let quat = Quat::from_xyzw(t[3], t[4], t[5], t[6]);
                let j = &t[7..7 + 4 * nq];
                let pairs = &t[7 + 4 * nq..7 + 4 * nq + 4 * npair];
                let slot_force = |i: usize| {
                    pairs
                        .get(4 * i..4 * i + 3)
                        .map(|p| [p[0] as f64, p[1] as f64, p[2] as f64])
                };
                Sample {
                    time: system.start.time + (k + 1) as f64 * dt,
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
                    body_force: body_force(npair / ngeom.max(1), &feet, ngeom, slot_force),
                }
            })
            .collect();
        Ok((rollout, samples))
    }

    /// `run_jobs` from `starts` (one for all or one per rollout; None: each job's world's own),
    /// and with `trace = Some(r)` every control step of rollout `r` read back too.
    #[allow(clippy::too_many_arguments)]
    fn run_traced(
        &mut self,
        system: &System,
        worlds: &[System],
        starts: Option<&[State<f32>]>,
        candidates: &[Vec<f64>],
        jobs: &[GpuJob],
        steps: usize,
        trace: Option<usize>,
    ) -> Result<(Vec<GpuRollout>, Option<Vec<f32>>), GpuError> {
        let k = worlds.len();
        let n = jobs.len();
        self.last_device_seconds = None;
        if n == 0 {
            return Ok((vec![], None));
        }
        let world_starts: Vec<State<f32>>;
        let starts = match starts {
            Some(s) => s,
            None if k == 1 => std::slice::from_ref(&worlds[0].start),
            None => {
                world_starts = jobs
                    .iter()
                    .map(|j| worlds[j.world as usize].start.clone())
                    .collect();
                &world_starts
            }
        };
        assert!(
            starts.len() == 1 || starts.len() == n,
            "one start or one per rollout"
        );
        self.prepare(system)?;
        if trace.is_some() {
            self.prepare_traced();
        }
        self.ensure_population(n, k)?;
        self.upload(starts, candidates, worlds, jobs);
        let steps = steps.min(system.steps);
        let substeps = system.cfg.substeps.max(1);
        let p = self.prepared.as_ref().expect("prepared");
        let chunk = chunk_steps(n, &p.sizes, substeps, self.ctx.is_software());
        let b = p.population.as_ref().expect("population buffers");
        let trace_bytes = (steps.max(1) * p.sizes.trace_floats() * 4) as u64;
        let trace_buffers = match trace {
            None => None,
            Some(_) => {
                self.ctx.check_size(n, "trace", trace_bytes)?;
                let buffer = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("trace"),
                    size: trace_bytes,
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                });
                let group = self.traced_rollout_group(p, b, &buffer);
                Some((buffer, group))
            }
        };
        let (pipeline, group) = match &trace_buffers {
            Some((_, g)) => (p.rollout_traced.as_ref().expect("traced pipeline"), g),
            None => (&p.rollout, &b.rollout_group),
        };
        // Every chunk's parameters, copied into the uniform before its dispatch: the whole
        // horizon and the read-back in one encoder and one submit.
        let chunks: Vec<_> = (0..steps.div_ceil(chunk).max(1))
            .map(|i| {
                let first = i * chunk;
                let mut params = sim_params(system, n, first, chunk.min(steps - first));
                params.candidates = candidates.len() as u32;
                if let Some(r) = trace {
                    params.trace_candidate = r as u32;
                }
                params
            })
            .collect();
        let chunk_params = self
            .ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("chunk params"),
                contents: bytemuck::cast_slice(&chunks),
                usage: wgpu::BufferUsages::COPY_SRC,
            });
        let params_bytes = size_of::<GpuSimParams>() as u64;
        let mut encoder = self.encoder();
        // The first pass's start and the last one's end, where the adapter writes timestamps.
        let timer = b.timer.as_ref();
        let last = chunks.len() as u64 - 1;
        for i in 0..=last {
            encoder.copy_buffer_to_buffer(
                &chunk_params,
                i * params_bytes,
                &b.params,
                0,
                params_bytes,
            );
            // Only the first and last passes write (a pass asking for no index is invalid).
            let stamps =
                timer
                    .filter(|_| i == 0 || i == last)
                    .map(|t| wgpu::ComputePassTimestampWrites {
                        query_set: &t.queries,
                        beginning_of_pass_write_index: (i == 0).then_some(0),
                        end_of_pass_write_index: (i == last).then_some(1),
                    });
            record_dispatch(&mut encoder, pipeline, group, n, stamps);
        }
        if let Some(t) = timer {
            encoder.resolve_query_set(&t.queries, 0..2, &t.resolved, 0);
        }
        let s = p.sizes;
        let bytes = |per: usize| (n * per) as u64;
        let mut sources = vec![
            (&b.bases, bytes(size_of::<GpuBaseState>())),
            (&b.joints, bytes(2 * s.nq * 4)),
            (&b.anchors, bytes(s.npair() * size_of::<GpuAnchor>())),
            (&b.accums, bytes(size_of::<GpuAccum>())),
        ];
        // The timestamps come back after the states.
        let stamps_at = sources.len();
        if let Some(t) = timer {
            sources.push((&t.resolved, TIMESTAMP_BYTES));
        }
        let out = self.read_back(encoder, &sources)?;
        self.last_device_seconds =
            self.ctx
                .timestamp_period_ns
                .zip(out.get(stamps_at))
                .map(|(ns, raw)| {
                    let ticks: Vec<u64> = bytemuck::pod_collect_to_vec(raw);
                    ticks[1].saturating_sub(ticks[0]) as f64 * ns * 1e-9
                });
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
            return Err(self.ctx.lost_error(format!(
                "rollout {r} stopped after {} of {steps} steps without an error (a driver limit?)",
                accums[r].steps_done
            )));
        }
        let dt = system.cfg.dt as f64;
        let rollouts = (0..n)
            .map(|r| {
                let a = accums[r];
                GpuRollout {
                    state: unpack_state(
                        start_of(starts, r),
                        &bases[r],
                        &joints[r * 2 * s.nq..(r + 1) * 2 * s.nq],
                        (0..s.npair()).map(|pair| &anchor_data[pair_slot(pair, n, r)]),
                        a.steps_done as f64 * dt,
                    ),
                    running: a.to_running_cost(),
                    steps_done: a.steps_done as usize,
                }
            })
            .collect();
        Ok((rollouts, traced))
    }

    /// Compiles the traced rollout pipeline of the prepared system, once.
    fn prepare_traced(&mut self) {
        let p = self.prepared.as_ref().expect("prepared");
        if p.rollout_traced.is_none() {
            let pipeline = self.ctx.compute_pipeline(
                &p.module,
                shaders::ROLLOUT_ENTRY,
                &[(shaders::TRACE_CONSTANT, 1.0)],
            );
            self.prepared.as_mut().expect("prepared").rollout_traced = Some(pipeline);
        }
    }

    /// Submits one dispatch of `pipeline` with one invocation per candidate.
    pub(super) fn dispatch(
        &self,
        pipeline: &wgpu::ComputePipeline,
        group: &wgpu::BindGroup,
        n: usize,
    ) {
        let mut encoder = self.encoder();
        record_dispatch(&mut encoder, pipeline, group, n, None);
        self.ctx.queue.submit([encoder.finish()]);
    }
}

/// Records one compute pass of `pipeline` with one invocation per candidate (and its
/// timestamps, if any).
fn record_dispatch(
    encoder: &mut wgpu::CommandEncoder,
    pipeline: &wgpu::ComputePipeline,
    group: &wgpu::BindGroup,
    n: usize,
    timestamp_writes: Option<wgpu::ComputePassTimestampWrites>,
) {
    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: None,
        timestamp_writes,
    });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, group, &[]);
    pass.dispatch_workgroups((n as u32).div_ceil(shaders::WORKGROUP_SIZE), 1, 1);
}
