//! A search in stages (`[[search.stages]]`): each stage is a CMA-ES search of its own, with its
//! worlds, step size, population and share of the budget, that starts from the motion the stage
//! before it kept. The robust rear: the task's nominal world alone until the goal is reached,
//! then the randomised worlds at decreasing step sizes (README, "Robustness").
//!
//! A task without stages is one stage: `[search]` itself.

use serde::{Deserialize, Serialize};

use crate::task::robust::{MAX_SCENARIOS, RobustSpec};
use crate::task::validate::restart_population_factor_error;
use crate::task::{CostSpec, MAX_EVALS, MAX_POPULATION, MAX_SIGMA, SuccessSpec, Task, TaskError};

/// One stage of the search; what it leaves out it takes from `[search]` and `[robust]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    /// Worlds per candidate: 1 is the task's nominal world alone (the task without `[robust]`);
    /// default `robust.scenarios`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub worlds: Option<usize>,
    /// Initial step size, rad (default `search.sigma0`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma0: Option<f64>,
    /// CMA-ES population (default `search.population`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub population: Option<usize>,
    /// Each restart's population is the one before times this (default
    /// `search.restart_population_factor`; 1: tries again at the same population).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restart_population_factor: Option<usize>,
    /// This stage's rollouts; default (and at most) what is left of `search.max_evals`, the
    /// whole run's budget.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_evals: Option<usize>,
    /// Cost weights of this stage that differ from `[cost]` (the same names), say a nominal
    /// stage without a term that only pays once worlds vary.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cost: Option<toml::Table>,
    /// The `[robust]` ranges shrunk about the nominal world by this factor (0 to 1; default 1,
    /// the ranges as they are): a stage of narrower worlds before the full ones.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range_scale: Option<f64>,
    /// The stages after this one need its goal: when its budget ends without it, so does the
    /// run (a robust search from a motion that never reached the goal finds nothing).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub require_goal: bool,
    /// The success checks' tolerances at the goal (roll, pitch, height, |v|, |omega|, the
    /// balancing tilt) times this factor in this stage (0 to 1; default 1): a nominal stage whose
    /// goal is a pass with a margin, not at the edge of the checks that the next stages' worlds
    /// then push it over.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub success_scale: Option<f64>,
    /// A nominal stage's goal also asks this share (above 0, at most 1) of
    /// `search.validation_worlds` worlds drawn from the next stage's ranges: it hands over a
    /// motion that some perturbed worlds pass, not one at the edge of its checks that every world
    /// pushes over. A pass that misses the share starts the stage's CMA-ES again (a restart, as
    /// after a stall: searching on from it kept the same motion); at its budget's end the stage
    /// hands over the pass that the most of the worlds passed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub handover_success: Option<f64>,
    /// The stage runs only where the stage before it ended without its goal (at its budget's
    /// end): a stage that mends a miss. Where the stage before reached its goal, its motion goes
    /// on to the stage after this one, or the run ends at that goal where none follows. (The
    /// rear's second nominal stage: from a motion that already passed, it handed over a nearby
    /// pass that the robust stages did worse from.)
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub only_after_miss: bool,
}

impl StageSpec {
    /// Whether the stage judges its candidates in the nominal world alone.
    pub fn nominal(&self) -> bool {
        self.worlds == Some(1)
    }

    /// `base` with this stage's weights in place (None: the stage changes none); an error names
    /// a weight that `[cost]` does not have or a value of the wrong type.
    fn cost_spec(&self, base: &CostSpec) -> Option<Result<CostSpec, String>> {
        let overrides = self.cost.as_ref()?;
        let mut table = match toml::Table::try_from(base) {
            Ok(t) => t,
            Err(e) => return Some(Err(e.to_string())),
        };
        for (name, value) in overrides {
            table.insert(name.clone(), value.clone());
        }
        Some(
            toml::Value::Table(table)
                .try_into::<CostSpec>()
                .map_err(|e| e.to_string()),
        )
    }
}

impl Task {
    /// How many stages a run of this task goes through (at least one).
    pub fn stage_count(&self) -> usize {
        self.search.stages.len().max(1)
    }

    /// Whether stage `i` is followed by another one.
    pub fn stage_has_next(&self, i: usize) -> bool {
        i + 1 < self.stage_count()
    }

    /// The stage that stage `i` hands over to at its goal: the next one that does not run only
    /// after a miss (`only_after_miss`); None: the run ends at that goal.
    pub fn stage_after_goal(&self, i: usize) -> Option<usize> {
        (i + 1..self.search.stages.len()).find(|&j| !self.search.stages[j].only_after_miss)
    }

    /// The ranges of the stage that stage `i` hands over to at its goal, where one follows and
    /// randomises (what a nominal stage's `handover_success` judges it in).
    pub fn next_stage_ranges(&self, i: usize) -> Option<RobustSpec> {
        let next = self.stage_after_goal(i)?;
        self.stage_task(next, 0).robust.filter(|r| r.randomises())
    }

    /// The task that stage `i` searches, `spent` rollouts into the run: `[search]` with the
    /// stage's values, its budget (what is left of the run's, at most the stage's own), no
    /// stages, and no `[robust]` in a nominal stage.
    pub fn stage_task(&self, i: usize, spent: usize) -> Task {
        let mut t = self.clone();
        t.search.stages.clear();
        let left = self.search.max_evals.saturating_sub(spent);
        let Some(stage) = self.search.stages.get(i) else {
            t.search.max_evals = left;
            return t;
        };
        if let Some(s) = stage.sigma0 {
            t.search.sigma0 = s;
        }
        if let Some(p) = stage.population {
            t.search.population = p;
        }
        if let Some(f) = stage.restart_population_factor {
            t.search.restart_population_factor = f;
        }
        if let Some(cost) = stage.cost_spec(&self.cost) {
            // Checked by `validate`; a table that does not fit leaves `[cost]` as it is.
            t.cost = cost.unwrap_or_else(|_| self.cost.clone());
        }
        let last = !self.stage_has_next(i);
        t.search.max_evals = match stage.max_evals {
            Some(m) if !last => m.min(left),
            _ => left,
        };
        match stage.worlds {
            Some(1) => t.robust = None,
            Some(k) => {
                if let Some(r) = &mut t.robust {
                    r.scenarios = k;
                }
            }
            None => {}
        }
        if let (Some(scale), Some(r)) = (stage.range_scale, &mut t.robust) {
            *r = r.shrunk(scale, &t.sim);
        }
        if let Some(f) = stage.success_scale {
            scale_tolerances(&mut t.success, f);
        }
        t
    }

    /// The nominal task (`optimize --worlds 1`): no `[robust]`, and of the stages only the
    /// nominal ones (their budgets the run's, unless `max_evals` is set after this).
    pub fn nominal_only(&mut self) {
        self.robust = None;
        let stages: Vec<StageSpec> = self
            .search
            .stages
            .drain(..)
            .filter(StageSpec::nominal)
            .collect();
        if !stages.is_empty() && stages.iter().all(|s| s.max_evals.is_some()) {
            self.search.max_evals = stages.iter().filter_map(|s| s.max_evals).sum();
        }
        let one = stages.len() == 1;
        self.search.stages = stages;
        self.first_stage_runs_always();
        for s in &mut self.search.stages {
            // No worlds follow to hand over to.
            s.handover_success = None;
        }
        if one {
            // One nominal stage: it becomes `[search]` and `[cost]` themselves.
            let t = self.stage_task(0, 0);
            self.search = t.search;
            self.cost = t.cost;
            self.success = t.success;
        }
    }

    /// A warm start (`optimize --init-from`) stands for the leading nominal stages: they are
    /// dropped, and their budgets with them, but for a stage that runs only after a miss (a warm
    /// start stands for a goal, past which it would not run); the run's budget is then at most
    /// what the stages left can spend. The last stage stays, nominal or not: a task whose stages
    /// are all nominal (`--worlds 1` of a task with several) keeps its last one to search.
    pub fn skip_nominal_stages(&mut self) {
        while self.search.stages.len() > 1 && self.search.stages[0].nominal() {
            let s = self.search.stages.remove(0);
            if !s.only_after_miss {
                self.search.max_evals = self
                    .search
                    .max_evals
                    .saturating_sub(s.max_evals.unwrap_or(0));
            }
        }
        // Where each stage left has a budget of its own.
        let left: Option<usize> = self.search.stages.iter().map(|s| s.max_evals).sum();
        if let Some(left) = left.filter(|_| !self.search.stages.is_empty()) {
            self.search.max_evals = self.search.max_evals.min(left);
        }
        self.first_stage_runs_always();
    }

    /// The stage left first by dropping stages runs: none comes before it to miss its goal.
    fn first_stage_runs_always(&mut self) {
        if let Some(first) = self.search.stages.first_mut() {
            first.only_after_miss = false;
        }
    }

    /// A library entry's warm start from a neighbour's motion ("its mean and a smaller
    /// sigma"): the nominal stages are dropped with their budgets (as `--init-from`) and no stage
    /// left starts wider than `sigma0`. (A robust rear's worlds pass in a narrow neighbourhood:
    /// at the built-in's 0.03 the best of a generation's samples passed 2 of 8 worlds where the
    /// motion they came from passed most, and the search took 25000 to 99000 rollouts to climb
    /// back; at 0.01, 2256 and 4824: BENCHMARKS.md.)
    pub fn warm_start(&mut self, sigma0: f64) {
        self.skip_nominal_stages();
        self.search.sigma0 = self.search.sigma0.min(sigma0);
        let base = self.search.sigma0;
        for s in &mut self.search.stages {
            s.sigma0 = Some(s.sigma0.unwrap_or(base).min(sigma0));
        }
    }

    /// `--worlds K` (K > 1): every stage that is not nominal meets K worlds.
    pub fn set_worlds(&mut self, k: usize) {
        if let Some(r) = &mut self.robust {
            r.scenarios = k;
        }
        for s in &mut self.search.stages {
            if !s.nominal() {
                s.worlds = Some(k);
            }
        }
    }

    /// `--sigma0`: the first stage's step size (with no stages, `[search]`'s); the later stages
    /// keep their own, which continue from the motion the first kept.
    pub fn set_first_sigma0(&mut self, sigma0: f64) {
        match self.search.stages.first_mut() {
            Some(s) => s.sigma0 = Some(sigma0),
            None => self.search.sigma0 = sigma0,
        }
    }

    /// `--pop`: the population of every stage.
    pub fn set_population(&mut self, population: usize) {
        self.search.population = population;
        for s in &mut self.search.stages {
            s.population = None;
        }
    }

    /// One line per stage for the user (none for a task without stages): its worlds, step size,
    /// population and budget, the budgets as a run starting now would give them.
    pub fn stage_lines(&self) -> Vec<String> {
        let mut spent = 0;
        (0..self.search.stages.len())
            .map(|i| {
                let t = self.stage_task(i, spent);
                spent += t.search.max_evals;
                let worlds = match &t.robust {
                    Some(r) if r.randomises() => match self.search.stages[i].range_scale {
                        Some(s) if s != 1.0 => format!("{} worlds (ranges x{s})", r.scenarios),
                        _ => format!("{} worlds", r.scenarios),
                    },
                    _ => "the nominal world".to_string(),
                };
                let checks = match self.search.stages[i].success_scale {
                    Some(f) if f != 1.0 => format!(", checks at x{f} of their tolerances"),
                    _ => String::new(),
                };
                let handover = match self.search.stages[i].handover_success {
                    Some(f) => format!(
                        ", hands over at {:.0}% of {} worlds of the next stage's ranges",
                        f * 100.0,
                        self.search.validation_worlds
                    ),
                    None => String::new(),
                };
                let only = if self.search.stages[i].only_after_miss {
                    ", only where the stage before missed its goal"
                } else {
                    ""
                };
                let ends = match (self.stage_has_next(i), t.robust.is_none()) {
                    (true, true) if self.search.stages[i].require_goal => {
                        ", until the goal, which the next stages need"
                    }
                    (true, true) => ", until the goal",
                    _ => "",
                };
                // The last stage takes what the others leave: at least this, more where they
                // end early.
                let budget = if self.stage_has_next(i) {
                    format!("up to {} rollouts", t.search.max_evals)
                } else {
                    format!(
                        "the rest of the run's {} rollouts (at least {})",
                        self.search.max_evals, t.search.max_evals
                    )
                };
                format!(
                    "stage {} of {}: {worlds}, sigma0 {}, population {}, {budget}{checks}{ends}{handover}{only}",
                    i + 1,
                    self.search.stages.len(),
                    t.search.sigma0,
                    t.search.population,
                )
            })
            .collect()
    }

    /// The stages' own bounds: what `validate` checks of `[[search.stages]]`.
    pub(super) fn validate_stages(&self) -> Result<(), TaskError> {
        for (i, s) in self.search.stages.iter().enumerate() {
            let field = |f: &str| format!("search.stages[{i}].{f}");
            if let Some(k) = s.worlds {
                if k == 0 || k > MAX_SCENARIOS {
                    return Err(self.invalid(format!(
                        "{} is {k}, it must be 1 (the nominal world) to {MAX_SCENARIOS}",
                        field("worlds")
                    )));
                }
                if k > 1 && self.robust.as_ref().is_none_or(|r| !r.randomises()) {
                    return Err(self.invalid(format!(
                        "{} is {k}, but the task has no [robust] ranges to draw worlds from",
                        field("worlds")
                    )));
                }
            }
            if let Some(sigma) = s.sigma0
                && !(sigma.is_finite() && sigma > 0.0 && sigma <= MAX_SIGMA)
            {
                return Err(self.invalid(format!(
                    "{} is {sigma}, it must be positive and at most {MAX_SIGMA} (rad)",
                    field("sigma0")
                )));
            }
            if let Some(p) = s.population
                && !(2..=MAX_POPULATION).contains(&p)
            {
                return Err(self.invalid(format!(
                    "{} is {p}, it must be 2 to {MAX_POPULATION}",
                    field("population")
                )));
            }
            if let Some(m) = s.restart_population_factor.and_then(|f| {
                restart_population_factor_error(&field("restart_population_factor"), f)
            }) {
                return Err(self.invalid(m));
            }
            match s.cost_spec(&self.cost) {
                Some(Err(e)) => return Err(self.invalid(format!("{}: {e}", field("cost")))),
                // The stage's weights pass what `[cost]`'s must.
                Some(Ok(_)) => {
                    if let Err(TaskError::Invalid { message, .. }) =
                        self.stage_task(i, 0).validate()
                    {
                        return Err(self.invalid(format!("{}: {message}", field("cost"))));
                    }
                }
                None => {}
            }
            if let Some(scale) = s.range_scale
                && !(scale.is_finite() && (0.0..=1.0).contains(&scale))
            {
                return Err(self.invalid(format!(
                    "{} is {scale}, it must be 0 (the nominal world) to 1 (the [robust] ranges)",
                    field("range_scale")
                )));
            }
            if let Some(f) = s.success_scale
                && !(f.is_finite() && f > 0.0 && f <= 1.0)
            {
                return Err(self.invalid(format!(
                    "{} is {f}, it must be above 0 and at most 1 (the checks' own tolerances)",
                    field("success_scale")
                )));
            }
            if let Some(f) = s.handover_success {
                let why = if !(f.is_finite() && f > 0.0 && f <= 1.0) {
                    Some(format!(
                        "is {f}, it must be above 0 and at most 1 (a share of worlds)"
                    ))
                } else if !s.nominal() {
                    Some("is set, but only a nominal stage (worlds = 1) hands over on it".into())
                } else if self.next_stage_ranges(i).is_none() {
                    Some("is set, but no stage of randomised worlds follows this one".into())
                } else if self.search.validation_worlds == 0 {
                    Some(
                        "is set, but search.validation_worlds is 0: no worlds to judge it in"
                            .into(),
                    )
                } else {
                    None
                };
                if let Some(why) = why {
                    return Err(self.invalid(format!("{} {why}", field("handover_success"))));
                }
            }
            if s.only_after_miss && i == 0 {
                return Err(self.invalid(format!(
                    "{} is set on the first stage, which no stage comes before to miss its goal",
                    field("only_after_miss")
                )));
            }
            if s.only_after_miss && self.search.stages[i - 1].require_goal {
                return Err(self.invalid(format!(
                    "{} is set, but search.stages[{}].require_goal ends the run where that stage \
                     misses its goal: this stage would never run",
                    field("only_after_miss"),
                    i - 1
                )));
            }
            if let Some(m) = s.max_evals
                && !(1..=MAX_EVALS).contains(&m)
            {
                return Err(self.invalid(format!(
                    "{} is {m}, it must be 1 to {MAX_EVALS}",
                    field("max_evals")
                )));
            }
        }
        Ok(())
    }
}

/// The goal's tolerances of `success` times `f` (`success_scale`): the final pose's, the trunk's
/// speeds' and the balancing tilt's.
fn scale_tolerances(success: &mut SuccessSpec, f: f64) {
    for tolerance in [
        &mut success.roll_tolerance_deg,
        &mut success.pitch_tolerance_deg,
        &mut success.height_tolerance,
        &mut success.max_linear_velocity,
        &mut success.max_angular_velocity,
        &mut success.balance_tilt_deg,
    ]
    .into_iter()
    .flatten()
    {
        *tolerance *= f;
    }
}
