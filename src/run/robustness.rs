//! The robustness report (`robustness.json`): a motion judged on held-out worlds, drawn with a
//! seed of their own from the task's ranges (or wider ones): its success rate, the failures of
//! each check, the worst world, and the success rate against each parameter in bins.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::backend::Backend;
use crate::run::files::{Checkpoint, RunMeta};
use crate::run::worlds::{build_worlds, judge_all, world_lanes};
use crate::run::{RunError, write_atomic};
use crate::task::Task;
use crate::task::problem::Problem;
use crate::task::robust::{RobustSpec, WorldParams, aggregate, ranges_of};
use crate::task::success::NOT_RUN;

/// Worlds per backend call (bounds memory for large held-out sets).
const WORLDS_PER_BATCH: usize = 64;

/// Bins per parameter in the report.
pub const BINS: usize = 5;

/// One world of the held-out set.
#[serde_with::serde_as]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldOutcome {
    pub index: usize,
    pub success: bool,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub cost: f64,
    /// The checks that failed (a check that did not run, the balancing hold after a motion that
    /// already failed at T, is not counted).
    pub failed: Vec<String>,
    pub params: WorldParams,
}

/// Success against one parameter: its range cut into equal bins.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParameterBins {
    pub parameter: String,
    /// Bin edges, `BINS + 1` of them.
    pub edges: Vec<f64>,
    /// Worlds in each bin.
    pub worlds: Vec<usize>,
    /// Success rate in each bin (NaN-free: 0 where a bin is empty, see `worlds`).
    pub success_rate: Vec<f64>,
}

/// `robustness.json`.
#[serde_with::serde_as]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobustnessReport {
    pub task: String,
    /// Seed of the held-out worlds.
    pub seed: u64,
    pub worlds: usize,
    pub successes: usize,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub success_rate: f64,
    /// How many worlds failed each check.
    pub failures_per_check: BTreeMap<String, usize>,
    /// The aggregate of the costs as the task ranks (mean, cvar, worst), and the median.
    #[serde_as(as = "crate::lossless::Lossless")]
    pub aggregate_cost: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub median_cost: f64,
    /// The world with the highest cost among the failures (or overall, if none failed).
    pub worst_world: Option<WorldOutcome>,
    pub bins: Vec<ParameterBins>,
    /// The ranges the worlds were drawn from.
    pub ranges: RobustSpec,
    /// The physics step the worlds were simulated at, s (`sim.dt / sim.substeps`, or
    /// `evaluate --substeps`'s; absent from reports written before it was recorded).
    #[serde(default)]
    pub physics_step: Option<f64>,
    /// Every world, in order.
    pub outcomes: Vec<WorldOutcome>,
}

impl std::fmt::Display for RobustnessReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "held-out worlds: {} of {} succeed ({:.1}%), seed {}{}",
            self.successes,
            self.worlds,
            self.success_rate * 100.0,
            self.seed,
            self.physics_step
                .map(|h| format!(", physics step {:.3} ms", h * 1e3))
                .unwrap_or_default()
        )?;
        for (check, n) in &self.failures_per_check {
            writeln!(f, "  {check:<28} failed in {n} worlds")?;
        }
        if let Some(w) = &self.worst_world
            && !w.success
        {
            write!(
                f,
                "  worst world #{}: cost {:.3}, friction {:.2}, stiffness {:.0}, damping {:.0}, trunk mass x{:.3}, effort x{:.3}, gains x{:.3}, delay {} steps",
                w.index,
                w.cost,
                w.params.friction,
                w.params.contact_stiffness,
                w.params.contact_damping,
                w.params.trunk_mass_scale,
                w.params.effort_scale,
                w.params.gain_scale,
                w.params.delay_steps
            )?;
        }
        Ok(())
    }
}

/// Judges `params` in `n` worlds drawn from `ranges` with `seed`.
pub fn evaluate_robustness(
    problem: &Problem,
    backend: &mut dyn Backend,
    params: &[f64],
    ranges: &RobustSpec,
    n: usize,
    seed: u64,
) -> Result<RobustnessReport, RunError> {
    let mut outcomes = Vec::with_capacity(n);
    let mut first = 0;
    while first < n {
        let count = WORLDS_PER_BATCH.min(n - first);
        // World `first + w` of the set, whatever the batching.
        let batch: Vec<WorldParams> = (first..first + count)
            .map(|w| problem.draw_world(ranges, seed, w))
            .collect();
        let worlds = build_worlds(problem, &batch, world_lanes(backend))?;
        let results = backend.evaluate_worlds(problem, &worlds, &[params.to_vec()])?;
        let jobs: Vec<_> = results
            .iter()
            .zip(&worlds)
            .map(|((summary, state), world)| (world, summary, state))
            .collect();
        let reports = judge_all(problem, &jobs, world_lanes(backend));
        for (w, ((report, (summary, _)), p)) in
            reports.into_iter().zip(&results).zip(batch).enumerate()
        {
            outcomes.push(WorldOutcome {
                index: first + w,
                success: report.success,
                cost: summary.cost,
                failed: report
                    .checks
                    .iter()
                    .filter(|c| !c.pass && c.value != NOT_RUN)
                    .map(|c| c.name.clone())
                    .collect(),
                params: p,
            });
        }
        first += count;
    }
    Ok(report_of(problem, ranges, seed, outcomes))
}

fn report_of(
    problem: &Problem,
    ranges: &RobustSpec,
    seed: u64,
    outcomes: Vec<WorldOutcome>,
) -> RobustnessReport {
    let n = outcomes.len();
    let successes = outcomes.iter().filter(|o| o.success).count();
    let mut failures_per_check = BTreeMap::new();
    for o in &outcomes {
        for c in &o.failed {
            *failures_per_check.entry(c.clone()).or_insert(0) += 1;
        }
    }
    let costs: Vec<f64> = outcomes.iter().map(|o| o.cost).collect();
    let mut sorted = costs.clone();
    sorted.sort_by(|a, b| a.total_cmp(b));
    let median_cost = sorted.get(n / 2).copied().unwrap_or(f64::NAN);
    let worst_world = outcomes
        .iter()
        .filter(|o| !o.success)
        .max_by(|a, b| a.cost.total_cmp(&b.cost))
        .or_else(|| outcomes.iter().max_by(|a, b| a.cost.total_cmp(&b.cost)))
        .cloned();
    let mut bins = vec![];
    for (name, range) in ranges_of(ranges) {
        let Some([lo, hi]) = range else { continue };
        let value = |o: &WorldOutcome| {
            o.params
                .scalars()
                .into_iter()
                .find(|(n, _)| *n == name)
                .map_or(0.0, |(_, v)| v)
        };
        // Per-axis and per-joint draws are reported by their size (norm, RMS, largest).
        let (lo, hi) = match name {
            "trunk_com_offset" => (0.0, 3f64.sqrt() * lo.abs().max(hi.abs())),
            "joint_noise" => (0.0, lo.abs().max(hi.abs())),
            "roll_pitch_noise_deg" => (0.0, lo.abs().max(hi.abs())),
            "delay_steps" => (lo, hi + 1.0),
            _ => (lo, hi),
        };
        let width = (hi - lo) / BINS as f64;
        let mut count = vec![0usize; BINS];
        let mut good = vec![0usize; BINS];
        for o in &outcomes {
            let b = if width > 0.0 {
                (((value(o) - lo) / width).floor().max(0.0) as usize).min(BINS - 1)
            } else {
                0
            };
            count[b] += 1;
            good[b] += o.success as usize;
        }
        bins.push(ParameterBins {
            parameter: name.to_string(),
            edges: (0..=BINS).map(|i| lo + width * i as f64).collect(),
            worlds: count.clone(),
            success_rate: count
                .iter()
                .zip(&good)
                .map(|(&c, &g)| if c == 0 { 0.0 } else { g as f64 / c as f64 })
                .collect(),
        });
    }
    let robust = problem
        .task
        .robust
        .clone()
        .unwrap_or_else(RobustSpec::nominal);
    RobustnessReport {
        task: problem.task.name.clone(),
        seed,
        worlds: n,
        successes,
        success_rate: if n == 0 {
            0.0
        } else {
            successes as f64 / n as f64
        },
        failures_per_check,
        aggregate_cost: aggregate(&costs, robust.aggregate, robust.alpha),
        median_cost,
        worst_world,
        bins,
        ranges: ranges.clone(),
        physics_step: Some(problem.task.sim.physics_dt()),
        outcomes,
    }
}

/// The seed of a run's held-out worlds: apart from every generation's.
pub fn holdout_seed(run_seed: u64) -> u64 {
    crate::task::robust::mix(run_seed ^ 0x0401_D0D7, u64::MAX)
}

/// Writes a report as JSON, atomically.
pub fn write_report(path: &Path, report: &RobustnessReport) -> Result<(), RunError> {
    write_atomic(
        path,
        serde_json::to_string_pretty(report).unwrap().as_bytes(),
    )
}

/// Reads a robustness report.
pub fn load_report(path: &Path) -> Result<RobustnessReport, RunError> {
    let text = std::fs::read_to_string(path).map_err(|e| RunError::Corrupt {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    serde_json::from_str(&text).map_err(|e| RunError::Corrupt {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// The ranges a finished run's held-out worlds are drawn from: the task's, when it randomises
/// and the run asked for held-out worlds.
pub(crate) fn holdout_ranges(task: &Task, meta: &RunMeta) -> Option<RobustSpec> {
    task.robust
        .clone()
        .filter(|r| r.randomises() && meta.holdout > 0)
}

/// Judges the kept motion on the run's held-out worlds and writes `robustness.json`.
pub(crate) fn write_holdout(
    dir: &Path,
    problem: &Problem,
    meta: &RunMeta,
    ck: &Checkpoint,
    backend: &mut dyn Backend,
) -> Result<Option<RobustnessReport>, RunError> {
    let (Some(ranges), Some(chosen)) = (holdout_ranges(&problem.task, meta), &ck.chosen) else {
        return Ok(None);
    };
    let report = evaluate_robustness(
        problem,
        backend,
        &chosen.params,
        &ranges,
        meta.holdout,
        holdout_seed(meta.seed),
    )?;
    write_report(&dir.join("robustness.json"), &report)?;
    Ok(Some(report))
}
