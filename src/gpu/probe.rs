//! The probes, for the parity tests: every stage but `integrate` run once on given states, and
//! every function of `src/spatial.wgsl` on random inputs, their outputs read back.

use crate::dynamics::{Anchor, State};
use crate::gpu::layout::{GpuAnchor, GpuJob, sim_params};
use crate::gpu::pack::pair_slot;
use crate::gpu::shaders::{self, SPATIAL_IN_FLOATS, SPATIAL_OUT_FLOATS};
use crate::gpu::{GpuBackend, GpuError};
use crate::spatial::{Mat3, Motion, Transform, Vec3};
use crate::task::system::System;
use wgpu::util::DeviceExt;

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

impl GpuBackend {
    /// Runs every stage but `integrate` once on each state, with candidate `r`'s policy at control
    /// step `step_index` as the PD targets (for the parity tests).
    pub fn probe_stages(
        &mut self,
        system: &System,
        states: &[State<f32>],
        candidates: &[Vec<f64>],
        step_index: usize,
    ) -> Result<Vec<StageProbe>, GpuError> {
        let n = candidates.len();
        assert_eq!(states.len(), n);
        self.prepare(system)?;
        self.ensure_population(n, 1)?;
        let jobs: Vec<GpuJob> = GpuJob::candidate_major(n, 1, 0, 0).collect();
        self.upload(states, candidates, std::slice::from_ref(system), &jobs);
        let p = self.prepared.as_ref().expect("prepared");
        let b = p.population.as_ref().expect("population buffers");
        let s = p.sizes;
        let probe_bytes = (n * s.probe_floats() * 4) as u64;
        self.ctx.check_size(n, "stage probe", probe_bytes)?;
        let probe = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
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
                (15, &b.contacts),
                (8, &probe),
                (12, &b.worlds),
                (13, &b.world_bodies),
                (16, &b.jobs),
                (17, &b.scratch),
            ],
        );
        let mut params = sim_params(system, n, step_index, 1);
        params.candidates = n as u32;
        self.ctx
            .queue
            .write_buffer(&b.params, 0, bytemuck::bytes_of(&params));
        self.dispatch(&p.probe, &group, n);
        let anchor_bytes = (n * s.npair() * size_of::<GpuAnchor>()) as u64;
        let anchor_out = self.read_back(self.encoder(), &[(&b.anchors, anchor_bytes)])?;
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
                            Mat3::new(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]),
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
                let anchors = (0..s.npair())
                    .map(|pair| anchor_data[pair_slot(pair, n, r)].to_anchor())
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

    /// Runs every function of `src/spatial.wgsl` on each case of `inputs`
    /// (`[cases][SPATIAL_IN_FLOATS]`, laid out as `src/gpu/probe.wgsl` says) and returns their
    /// outputs, `[cases][SPATIAL_OUT_FLOATS]`. The system only sizes the assembled module.
    pub fn probe_spatial(&mut self, system: &System, inputs: &[f32]) -> Result<Vec<f32>, GpuError> {
        assert!(
            !inputs.is_empty() && inputs.len().is_multiple_of(SPATIAL_IN_FLOATS),
            "whole cases of {SPATIAL_IN_FLOATS} floats"
        );
        let n = inputs.len() / SPATIAL_IN_FLOATS;
        self.prepare(system)?;
        let out_bytes = (n * SPATIAL_OUT_FLOATS * 4) as u64;
        self.ctx.check_size(n, "spatial probe", out_bytes)?;
        let input = self
            .ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("spatial probe input"),
                contents: bytemuck::cast_slice(inputs),
                usage: wgpu::BufferUsages::STORAGE,
            });
        let output = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("spatial probe output"),
            size: out_bytes,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let p = self.prepared.as_ref().expect("prepared");
        // Made here, not in `prepare`: a test entry point never holds up a real run.
        let pipeline = self
            .ctx
            .compute_pipeline(&p.module, shaders::SPATIAL_PROBE_ENTRY, &[]);
        let group = self.bind_group(&pipeline, &[(10, &input), (11, &output)]);
        self.dispatch(&pipeline, &group, n);
        self.read_buffer(&output, out_bytes)
    }
}
