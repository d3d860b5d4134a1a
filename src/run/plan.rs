//! What a run will cost before it starts: rollouts, physics steps (the worlds' phases included),
//! memory and an estimate of the time from this robot's step rate measured on this machine,
//! printed by `optimize`; a run whose largest generation would not fit in the machine's memory,
//! or would take more than a day on the CPU backend, is refused with the estimate.

use std::time::Instant;

use crate::backend::LaneWidth;
use crate::task::lanes::LaneJob;
use crate::task::problem::Problem;
use crate::task::robust::RobustSpec;
use crate::task::{Task, TaskError};

/// Physics steps a CPU thread takes per second without a measurement: a round figure below what
/// BENCHMARKS.md records for HyQ2Max on a 2-core Xeon in one lane (about 237k per thread).
pub const CPU_STEPS_PER_SECOND_PER_THREAD: f64 = 2.0e5;

/// Control steps of each rollout timed by [`CpuSpeed::measure`].
const MEASURED_STEPS: usize = 100;

/// How fast the CPU backend steps a run's robot: its threads, its lanes, and the physics steps
/// per second one thread takes in those lanes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CpuSpeed {
    pub threads: usize,
    pub lanes: LaneWidth,
    pub steps_per_second_per_thread: f64,
    /// Whether the rate was measured on this machine (else the round figure).
    pub measured: bool,
}

impl CpuSpeed {
    /// The round figure ([`CPU_STEPS_PER_SECOND_PER_THREAD`] times the lanes' round speedup).
    pub fn nominal(threads: usize, lanes: LaneWidth) -> Self {
        Self {
            threads: threads.max(1),
            lanes,
            steps_per_second_per_thread: CPU_STEPS_PER_SECOND_PER_THREAD * lanes.speedup(),
            measured: false,
        }
    }

    /// Measured on this machine: the quickest of three groups of `lanes` rollouts of the
    /// problem's first control steps from its start (a few milliseconds), so that the estimate
    /// counts this robot's spheres and bodies and this processor. The threads are assumed to
    /// scale.
    pub fn measure(problem: &Problem, threads: usize, lanes: LaneWidth) -> Self {
        let mut short = problem.clone();
        short.system.steps = short.system.steps.min(MEASURED_STEPS);
        let params = short.initial_params();
        let jobs: Vec<LaneJob> = (0..lanes.count())
            .map(|_| (&short.system, params.as_slice()))
            .collect();
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let t = Instant::now();
            std::hint::black_box(lanes.rollouts(&short, &jobs));
            best = best.min(t.elapsed().as_secs_f64());
        }
        let steps = (jobs.len() * short.system.steps * short.task.sim.substeps.max(1)) as f64;
        Self {
            threads: threads.max(1),
            lanes,
            steps_per_second_per_thread: steps / best.max(1e-9),
            measured: true,
        }
    }

    fn steps_per_second(&self) -> f64 {
        self.steps_per_second_per_thread * self.threads as f64
    }
}

/// The longest one generation may take on the CPU backend, s: a checkpoint is written after each
/// generation, so a kill loses at most one; past a day that is no longer an interruption.
pub const MAX_GENERATION_SECONDS: f64 = 86_400.0;

/// The share of the machine's available memory a run's largest generation may take.
pub const MEMORY_SHARE: f64 = 0.8;

/// The cost of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The budget, validation rollouts included, and the held-out evaluation at the end.
    pub rollouts: usize,
    pub holdout: usize,
    /// Rollouts in the largest generation (IPOP's largest population, in every world).
    pub largest_generation: usize,
    /// Physics steps of one rollout (the policy's control steps times the substeps).
    pub steps_per_rollout: u64,
    /// Worlds the run builds (each generation's, the validation and the held-out ones) and the
    /// physics steps of each one's phases before the policy.
    pub worlds_built: usize,
    pub phase_steps: u64,
    /// Physics steps of the balance hold after a rollout whose checks at T pass (0: the task has
    /// none), the share of rollouts that pass unknown beforehand.
    pub hold_steps: u64,
    /// Memory the largest generation takes, bytes (CMA-ES's samples and matrices, the rollouts'
    /// states and results).
    pub memory_bytes: u64,
}

/// The largest population a run of `task` can reach: IPOP multiplies it at each restart
/// (`search.restart_population_factor`) while the budget allows one generation of it in every
/// world.
fn largest_population(task: &Task) -> usize {
    let s = &task.search;
    let k = RobustSpec::worlds_per_candidate(task.robust.as_ref());
    let factor = s.restart_population_factor;
    let mut p = s.population;
    while s.restarts && factor > 1 && p.saturating_mul(factor).saturating_mul(k) <= s.max_evals {
        p *= factor;
    }
    p
}

/// The most rollouts one generation of `task` can simulate: its largest population in each of
/// its worlds, in the stage where that is most.
pub fn largest_batch(task: &Task) -> usize {
    (0..task.stage_count())
        .map(|i| {
            let t = task.stage_task(i, 0);
            largest_population(&t)
                .saturating_mul(RobustSpec::worlds_per_candidate(t.robust.as_ref()))
        })
        .max()
        .unwrap_or(0)
}

/// Bytes per rollout in flight: its state, scratch, summary and final state, as the backends
/// hold them (about 2 KiB for a 12-joint robot; more joints, more bytes).
fn bytes_per_rollout(problem: &Problem) -> u64 {
    let nq = problem.system.model.nq() as u64;
    512 + 128 * nq
}

impl Plan {
    pub fn new(problem: &Problem, holdout: usize) -> Self {
        let task = &problem.task;
        let largest = largest_batch(task);
        let n = problem.nparams() as u64;
        let population = (0..task.stage_count())
            .map(|i| largest_population(&task.stage_task(i, 0)))
            .max()
            .unwrap_or(0) as u64;
        // CMA-ES: each candidate's sample, step and point (f64), and C, B and two copies of them.
        let cma = population.saturating_mul(n).saturating_mul(24) + n * n * 8 * 4;
        let rollouts = (largest as u64).saturating_mul(bytes_per_rollout(problem));
        let substeps = task.sim.substeps.max(1) as u64;
        let dt = problem.system.cfg.dt as f64;
        let phase_steps: u64 = task
            .scenario
            .phases
            .iter()
            .map(|p| (p.duration / dt).round() as u64 * substeps)
            .sum();
        // A randomised run builds K worlds a generation, its validation and confirmation worlds
        // once, and its held-out worlds at the end; a nominal one only the task's own world.
        let robust = task.robust.as_ref().filter(|r| r.randomises());
        let worlds_built = robust.map_or(0, |r| {
            let k = r.scenarios.max(1);
            let generations = task
                .search
                .max_evals
                .div_ceil(task.search.population.max(1) * k);
            generations * k
                + task.search.validation_worlds
                + task.search.confirmation_worlds
                + holdout
        });
        Self {
            rollouts: task.search.max_evals,
            holdout,
            largest_generation: largest,
            steps_per_rollout: problem.system.steps as u64 * substeps,
            worlds_built,
            phase_steps,
            hold_steps: task
                .success
                .balance_seconds
                .map_or(0, |s| (s / dt).round() as u64 * substeps),
            memory_bytes: cma.saturating_add(rollouts),
        }
    }

    /// The plan of `runs` such runs evaluated together (`optimize --seeds`): every figure times
    /// `runs`, their generations side by side in the backend.
    pub fn times(&self, runs: usize) -> Self {
        let runs = runs.max(1);
        Self {
            rollouts: self.rollouts.saturating_mul(runs),
            holdout: self.holdout.saturating_mul(runs),
            largest_generation: self.largest_generation.saturating_mul(runs),
            steps_per_rollout: self.steps_per_rollout,
            worlds_built: self.worlds_built.saturating_mul(runs),
            phase_steps: self.phase_steps,
            hold_steps: self.hold_steps,
            memory_bytes: self.memory_bytes.saturating_mul(runs as u64),
        }
    }

    /// Physics steps of the whole run: the rollouts, the held-out ones and the phases of the
    /// worlds it builds.
    pub fn physics_steps(&self) -> f64 {
        (self.rollouts + self.holdout) as f64 * self.steps_per_rollout as f64
            + self.worlds_built as f64 * self.phase_steps as f64
    }

    /// Physics steps of the balance holds if every rollout passed at T (none passes at first,
    /// most do once a search is near its goal).
    pub fn hold_steps_at_most(&self) -> f64 {
        (self.rollouts + self.holdout) as f64 * self.hold_steps as f64
    }

    /// Estimated seconds of the largest generation and of the run at `cpu`'s speed (the balance
    /// holds not counted).
    pub fn cpu_seconds(&self, cpu: &CpuSpeed) -> (f64, f64) {
        let rate = cpu.steps_per_second();
        (
            self.largest_generation as f64 * self.steps_per_rollout as f64 / rate,
            self.physics_steps() / rate,
        )
    }

    /// One line for the user: what the run costs, and how long it may take at `cpu`'s speed
    /// (None: a GPU backend, whose speed is not estimated).
    pub fn describe(&self, cpu: Option<&CpuSpeed>) -> String {
        let time = match cpu {
            Some(c) => {
                let run = self.cpu_seconds(c).1;
                format!(
                    ", about {}{} on {} CPU thread{} ({} lane{}, {:.2e} steps/s a thread{})",
                    duration(run),
                    if self.hold_steps > 0 {
                        format!(
                            ", up to {} with a balance hold of {} steps after each rollout that passes at T,",
                            duration(run + self.hold_steps_at_most() / c.steps_per_second()),
                            self.hold_steps
                        )
                    } else {
                        String::new()
                    },
                    c.threads,
                    if c.threads == 1 { "" } else { "s" },
                    c.lanes,
                    if c.lanes == LaneWidth::One { "" } else { "s" },
                    c.steps_per_second_per_thread,
                    if c.measured { " measured" } else { "" }
                )
            }
            None => String::new(),
        };
        format!(
            "plan: {} rollouts (+{} held out) of {} physics steps = {:.2e} steps{time}; largest generation {} rollouts, about {}",
            self.rollouts,
            self.holdout,
            self.steps_per_rollout,
            self.physics_steps(),
            self.largest_generation,
            bytes(self.memory_bytes),
        )
    }

    /// Refuses a run whose largest generation would not fit in `available` bytes of memory, or
    /// would take more than [`MAX_GENERATION_SECONDS`] at `cpu`'s speed.
    pub fn check(
        &self,
        task: &Task,
        cpu: Option<&CpuSpeed>,
        available: Option<u64>,
    ) -> Result<(), TaskError> {
        let invalid = |message: String| TaskError::Invalid {
            task: task.name.clone(),
            message,
        };
        if let Some(avail) = available {
            let limit = (avail as f64 * MEMORY_SHARE) as u64;
            if self.memory_bytes > limit {
                return Err(invalid(format!(
                    "its largest generation ({} rollouts, search.population {} doubled by IPOP \
                     restarts within search.max_evals) needs about {} of memory, more than {:.0}% \
                     of the {} available (the limit: {}); lower search.population or search.max_evals",
                    self.largest_generation,
                    task.search.population,
                    bytes(self.memory_bytes),
                    MEMORY_SHARE * 100.0,
                    bytes(avail),
                    bytes(limit)
                )));
            }
        }
        if let Some(c) = cpu {
            let (generation, _) = self.cpu_seconds(c);
            if generation > MAX_GENERATION_SECONDS {
                return Err(invalid(format!(
                    "one generation ({} rollouts of {} physics steps) would take about {} on {} \
                     CPU threads, more than the limit of {} (a checkpoint is written after each \
                     generation); lower search.population, the worlds or policy.horizon",
                    self.largest_generation,
                    self.steps_per_rollout,
                    duration(generation),
                    c.threads,
                    duration(MAX_GENERATION_SECONDS)
                )));
            }
        }
        Ok(())
    }
}

/// The memory this machine has available now (Linux: MemAvailable in /proc/meminfo).
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

fn bytes(b: u64) -> String {
    let b = b as f64;
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.0} kB", (b / 1e3).max(1.0))
    }
}

fn duration(s: f64) -> String {
    if s >= 86_400.0 {
        format!("{:.1} days", s / 86_400.0)
    } else if s >= 3600.0 {
        format!("{:.1} h", s / 3600.0)
    } else if s >= 60.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{:.0} s", s.max(1.0))
    }
}
