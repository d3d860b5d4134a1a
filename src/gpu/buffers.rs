//! The population buffers of the GPU backend: their sizes, creation, upload, read-back and bind
//! groups. States are population-major and stay on the device between dispatches.

use bytemuck::Zeroable;

use crate::dynamics::State;
use crate::gpu::layout::{
    GpuAccum, GpuAnchor, GpuBaseState, GpuJob, GpuSimParams, GpuWorld, GpuWorldBody, ShaderSizes,
    world_buffers,
};
use crate::gpu::pack::{anchors, base_state, joint_state, pair_slot};
use crate::gpu::{GpuBackend, GpuError, Prepared};
use crate::task::system::System;

/// Bytes of each population buffer for `n` rollouts (the seventh: the read-back of the states and
/// running costs, and of a generation's timestamps; then the rollouts' jobs, and the step's
/// per-body scratch).
pub(super) fn population_buffer_sizes(s: &ShaderSizes, n: usize) -> [(&'static str, u64); 9] {
    let sizes = [
        ("weights", (n * s.nparam * 4) as u64),
        ("base state", (n * size_of::<GpuBaseState>()) as u64),
        ("joint state", (n * 2 * s.nq * 4) as u64),
        (
            "contact anchor",
            (n * s.npair() * size_of::<GpuAnchor>()) as u64,
        ),
        ("running cost", (n * size_of::<GpuAccum>()) as u64),
        // Force and depth of every pair (not read back).
        ("contact force", (n * s.npair() * 16) as u64),
    ];
    // And two timestamps, where the adapter writes them.
    let readback = sizes[1..5].iter().map(|(_, b)| b).sum::<u64>() + TIMESTAMP_BYTES;
    [
        sizes[0],
        sizes[1],
        sizes[2],
        sizes[3],
        sizes[4],
        sizes[5],
        ("read-back", readback),
        ("rollout job", (n * size_of::<GpuJob>()) as u64),
        (
            "body scratch",
            (n * s.nbody * SCRATCH_VEC4_PER_BODY * 16) as u64,
        ),
    ]
}

/// vec4s of the step's scratch per body and rollout (the loader passes it to the WGSL as
/// `SCRATCH_VEC4`; its fields: src/dynamics/state.wgsl): the bias acceleration, the bias force
/// (then U in its place), 1 / D and u, and the world pose.
pub(super) const SCRATCH_VEC4_PER_BODY: usize = 8;

/// The start state of candidate `r`: one for all, or one each.
pub(super) fn start_of(starts: &[State<f32>], r: usize) -> &State<f32> {
    &starts[if starts.len() == 1 { 0 } else { r }]
}

pub(super) struct PopulationBuffers {
    pub(super) capacity: usize,
    pub(super) params: wgpu::Buffer,
    pub(super) weights: wgpu::Buffer,
    pub(super) bases: wgpu::Buffer,
    pub(super) joints: wgpu::Buffer,
    pub(super) anchors: wgpu::Buffer,
    pub(super) contacts: wgpu::Buffer,
    pub(super) accums: wgpu::Buffer,
    /// Each rollout's candidate and world ([`GpuJob`]).
    pub(super) jobs: wgpu::Buffer,
    /// What the step's passes hand each other per body (not read back).
    pub(super) scratch: wgpu::Buffer,
    pub(super) readback: wgpu::Buffer,
    /// Worlds the world buffers hold.
    pub(super) world_capacity: usize,
    pub(super) worlds: wgpu::Buffer,
    pub(super) world_bodies: wgpu::Buffer,
    pub(super) world_held: wgpu::Buffer,
    pub(super) rollout_group: wgpu::BindGroup,
    /// A generation's two timestamps, where the adapter writes them.
    pub(super) timer: Option<Timer>,
}

impl GpuBackend {
    /// Makes sure the population buffers hold `n` rollouts and `k` worlds.
    pub(super) fn ensure_population(&mut self, n: usize, k: usize) -> Result<(), GpuError> {
        let p = self.prepared.as_ref().expect("prepared");
        if p.population
            .as_ref()
            .is_some_and(|b| b.capacity >= n && b.world_capacity >= k)
        {
            return Ok(());
        }
        self.check_dispatch(n)?;
        let n = n.max(1);
        let k = k.max(1);
        let sizes = population_buffer_sizes(&p.sizes, n);
        for (what, bytes) in sizes {
            self.ctx.check_size(n, what, bytes)?;
        }
        let readback_bytes = sizes[6].1;
        let storage = |label: &str, size: u64| {
            self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_DST
                    | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            })
        };
        let params = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("params"),
            size: size_of::<GpuSimParams>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let weights = storage("weights", sizes[0].1);
        let bases = storage("bases", sizes[1].1);
        let joints = storage("joint states", sizes[2].1);
        let anchor_buf = storage("anchors", sizes[3].1);
        let contacts = storage("contact forces", sizes[5].1);
        let accums = storage("accums", sizes[4].1);
        let jobs = storage("jobs", sizes[7].1);
        let scratch = storage("body scratch", sizes[8].1);
        let readback = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("read-back"),
            size: readback_bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let world_bytes = [
            ("world", (k * size_of::<GpuWorld>()) as u64),
            (
                "world inertia",
                (k * p.sizes.nbody * size_of::<GpuWorldBody>()) as u64,
            ),
            ("world held target", (k * p.sizes.nq * 4) as u64),
        ];
        for (what, bytes) in world_bytes {
            self.ctx.check_size(n, what, bytes)?;
        }
        let worlds = storage("worlds", world_bytes[0].1);
        let world_bodies = storage("world inertias", world_bytes[1].1);
        let world_held = storage("world held targets", world_bytes[2].1);
        // Bound at the trace binding when nothing is traced (the bind group keeps it alive).
        let trace_placeholder = storage("trace placeholder", 16);
        let rollout_group = self.bind_group(
            &p.rollout,
            &[
                (0, &params),
                (1, &p.model_buf),
                (2, &p.basis_buf),
                (3, &weights),
                (4, &bases),
                (5, &joints),
                (6, &anchor_buf),
                (7, &accums),
                (9, &trace_placeholder),
                (15, &contacts),
                (12, &worlds),
                (13, &world_bodies),
                (14, &world_held),
                (16, &jobs),
                (17, &scratch),
            ],
        );
        let timer = self
            .ctx
            .timestamp_period_ns
            .map(|_| Timer::new(&self.ctx.device));
        let p = self.prepared.as_mut().expect("prepared");
        p.population = Some(PopulationBuffers {
            capacity: n,
            params,
            weights,
            bases,
            joints,
            anchors: anchor_buf,
            contacts,
            accums,
            jobs,
            scratch,
            readback,
            world_capacity: k,
            worlds,
            world_bodies,
            world_held,
            rollout_group,
            timer,
        });
        Ok(())
    }

    /// The traced rollout pipeline's bind group of the population buffers with `trace` at the
    /// trace binding.
    pub(super) fn traced_rollout_group(
        &self,
        p: &Prepared,
        b: &PopulationBuffers,
        trace: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        self.bind_group(
            p.rollout_traced.as_ref().expect("traced pipeline"),
            &[
                (0, &b.params),
                (1, &p.model_buf),
                (2, &p.basis_buf),
                (3, &b.weights),
                (4, &b.bases),
                (5, &b.joints),
                (6, &b.anchors),
                (7, &b.accums),
                (9, trace),
                (15, &b.contacts),
                (12, &b.worlds),
                (13, &b.world_bodies),
                (14, &b.world_held),
                (16, &b.jobs),
                (17, &b.scratch),
            ],
        )
    }

    /// A bind group of whole buffers for `pipeline`'s (automatic) layout.
    pub(super) fn bind_group(
        &self,
        pipeline: &wgpu::ComputePipeline,
        entries: &[(u32, &wgpu::Buffer)],
    ) -> wgpu::BindGroup {
        self.ctx
            .device
            .create_bind_group(&wgpu::BindGroupDescriptor {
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

    /// Uploads the candidates' weights, the worlds, the rollouts' jobs (rollout `r` is candidate
    /// `jobs[r].candidate` in world `jobs[r].world`) and their start states (one state for all, or
    /// one per rollout).
    pub(super) fn upload(
        &self,
        starts: &[State<f32>],
        candidates: &[Vec<f64>],
        worlds: &[System],
        jobs: &[GpuJob],
    ) {
        let p = self.prepared.as_ref().expect("prepared");
        assert!(
            candidates.iter().all(|c| c.len() == p.sizes.nparam),
            "every candidate needs {} parameters",
            p.sizes.nparam
        );
        let b = p.population.as_ref().expect("population buffers");
        let n = jobs.len();
        assert!(
            jobs.iter()
                .all(|j| (j.candidate as usize) < candidates.len()
                    && (j.world as usize) < worlds.len()),
            "every job names a candidate and a world"
        );
        let start = |r: usize| start_of(starts, r);
        let (records, bodies, held) = world_buffers(worlds);
        self.ctx
            .queue
            .write_buffer(&b.worlds, 0, bytemuck::cast_slice(&records));
        self.ctx
            .queue
            .write_buffer(&b.world_bodies, 0, bytemuck::cast_slice(&bodies));
        if !held.is_empty() {
            self.ctx
                .queue
                .write_buffer(&b.world_held, 0, bytemuck::cast_slice(&held));
        }
        // Parameter-major, [NPARAM][candidates] (the shader's `weights`).
        let weights: Vec<f32> = (0..p.sizes.nparam)
            .flat_map(|i| candidates.iter().map(move |c| c[i] as f32))
            .collect();
        let bases: Vec<GpuBaseState> = (0..n).map(|r| base_state(start(r))).collect();
        let joints: Vec<f32> = (0..n).flat_map(|r| joint_state(start(r))).collect();
        // Pair-major, [NPAIR][rollouts] (the shader's `pair_slot`).
        let per_rollout: Vec<Vec<GpuAnchor>> = (0..n).map(|r| anchors(start(r))).collect();
        let mut anchor_data = vec![GpuAnchor::zeroed(); n * p.sizes.npair()];
        for (r, a) in per_rollout.iter().enumerate() {
            for (pair, &anchor) in a.iter().enumerate() {
                anchor_data[pair_slot(pair, n, r)] = anchor;
            }
        }
        let accums = vec![GpuAccum::default(); n];
        self.ctx
            .queue
            .write_buffer(&b.weights, 0, bytemuck::cast_slice(&weights));
        self.ctx
            .queue
            .write_buffer(&b.bases, 0, bytemuck::cast_slice(&bases));
        self.ctx
            .queue
            .write_buffer(&b.joints, 0, bytemuck::cast_slice(&joints));
        self.ctx
            .queue
            .write_buffer(&b.anchors, 0, bytemuck::cast_slice(&anchor_data));
        self.ctx
            .queue
            .write_buffer(&b.accums, 0, bytemuck::cast_slice(&accums));
        self.ctx
            .queue
            .write_buffer(&b.jobs, 0, bytemuck::cast_slice(jobs));
    }

    /// Appends to `encoder` the copies of `sources` (buffer, bytes) into the read-back buffer,
    /// submits it, maps the read-back buffer and returns the bytes of each source.
    pub(super) fn read_back(
        &self,
        mut encoder: wgpu::CommandEncoder,
        sources: &[(&wgpu::Buffer, u64)],
    ) -> Result<Vec<Vec<u8>>, GpuError> {
        let p = self.prepared.as_ref().expect("prepared");
        let b = p.population.as_ref().expect("population buffers");
        let mut offset = 0;
        for (src, bytes) in sources {
            encoder.copy_buffer_to_buffer(src, 0, &b.readback, offset, *bytes);
            offset += bytes;
        }
        self.ctx.queue.submit([encoder.finish()]);
        let bytes = self.ctx.map_read(&b.readback, offset)?;
        let mut out = vec![];
        let mut at = 0usize;
        for (_, n) in sources {
            out.push(bytes[at..at + *n as usize].to_vec());
            at += *n as usize;
        }
        Ok(out)
    }

    /// A fresh command encoder.
    pub(super) fn encoder(&self) -> wgpu::CommandEncoder {
        self.ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor::default())
    }

    /// Reads a whole storage buffer (with COPY_SRC) through a fresh staging buffer.
    pub(super) fn read_buffer(
        &self,
        buffer: &wgpu::Buffer,
        bytes: u64,
    ) -> Result<Vec<f32>, GpuError> {
        let staging = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("staging"),
            size: bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = self.encoder();
        encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, bytes);
        self.ctx.queue.submit([encoder.finish()]);
        Ok(bytemuck::pod_collect_to_vec(
            &self.ctx.map_read(&staging, bytes)?,
        ))
    }
}

/// Bytes of two resolved timestamps.
pub(super) const TIMESTAMP_BYTES: u64 = 16;

/// Two timestamps (a generation's first dispatch's start, its last one's end) and the buffer they
/// resolve into.
pub(super) struct Timer {
    pub(super) queries: wgpu::QuerySet,
    pub(super) resolved: wgpu::Buffer,
}

impl Timer {
    fn new(device: &wgpu::Device) -> Self {
        Self {
            queries: device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("generation timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: 2,
            }),
            resolved: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("resolved timestamps"),
                size: TIMESTAMP_BYTES,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            }),
        }
    }
}
