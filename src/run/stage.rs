//! One stage of a run's search (`[[search.stages]]`): its problem, CMA-ES settings, worlds and
//! the worlds it is judged in, and the move from one stage to the next.

use crate::backend::Backend;
use crate::cmaes::Cma;
use crate::task::problem::Problem;
use crate::task::robust::{Range, RobustSpec, ranges_of};
use crate::task::system::System;
use crate::task::{SearchSpec, Task};

use crate::run::worlds;
use crate::run::{Checkpoint, Chosen, GenerationRow, RunError, RunMeta};

/// What one stage searches: its task's problem, CMA-ES settings and worlds.
pub(super) struct Stage {
    pub problem: Problem,
    pub search: SearchSpec,
    pub robust: RobustSpec,
    /// Rollouts per candidate evaluation: one per world.
    pub k: usize,
    pub validation: Vec<System>,
    /// The worlds that confirm a validated candidate (`search.confirmation_worlds`; none in a
    /// nominal stage).
    pub confirmation: Vec<System>,
    /// Where CMA-ES starts and restarts: the run's warm start in the first stage, the previous
    /// stage's kept motion in the others; None: the parameters that hold the initial pose.
    pub start: Option<Vec<f64>>,
    /// Whether the stage is the run's first, searched from scratch (its first CMA-ES run may then
    /// search `search.start_map`).
    from_scratch: bool,
    /// The first stage of the run of stages that judge candidates as this one does: a kept
    /// candidate of an earlier stage is replaced by this stage's first, not compared with it.
    pub alike_from: usize,
    /// Whether the stage's goal hands over to the next stage instead of ending the run: a
    /// nominal stage's, or one that draws its worlds from narrower ranges than the task's
    /// (`range_scale`).
    pub hands_over: bool,
    /// The share of the validation worlds the stage's goal asks: `search.target_success`, or in
    /// a nominal stage with `handover_success`, that share of worlds drawn from the next stage's
    /// ranges (its validation worlds).
    pub goal_share: f64,
}

impl Stage {
    /// Stage `ck.stage` of `task`, as the checkpoint left it.
    fn new(
        task: &Task,
        meta: &RunMeta,
        ck: &Checkpoint,
        backend: &dyn Backend,
    ) -> Result<Self, RunError> {
        let stage_task = task.stage_task(ck.stage, ck.stage_rollouts_before);
        let problem = Problem::new(&stage_task)?;
        let robust = stage_task
            .robust
            .clone()
            .unwrap_or_else(RobustSpec::nominal);
        let k = RobustSpec::worlds_per_candidate(Some(&robust));
        let lanes = worlds::world_lanes(backend);
        let n = stage_task.search.validation_worlds;
        let handover = handover_ranges(task, ck.stage, &robust);
        let judging = |n, seed| worlds::judging_worlds(&problem, &robust, n, seed, lanes);
        let (validation, confirmation, goal_share) = match handover {
            // A nominal stage judged, before it hands over, in worlds of the next stage's ranges
            // (drawn apart from that stage's own validation worlds).
            Some((share, next)) => {
                let seed = worlds::handover_seed(meta.seed, ck.stage);
                let w = worlds::draw_worlds(&problem, &next, seed, n, lanes)?;
                (w, vec![], share)
            }
            None => (
                judging(n, worlds::validation_seed(meta.seed))?,
                judging(
                    stage_task.search.confirmation_worlds,
                    worlds::confirmation_seed(meta.seed),
                )?,
                stage_task.search.target_success,
            ),
        };
        let start = if ck.stage == 0 {
            meta.initial_params.clone()
        } else {
            ck.stage_start.clone()
        };
        let worlds = worlds_of(&stage_task);
        let alike_from = (0..ck.stage)
            .rev()
            .take_while(|&j| worlds_of(&task.stage_task(j, 0)) == worlds)
            .last()
            .unwrap_or(ck.stage);
        let narrowed = task
            .search
            .stages
            .get(ck.stage)
            .and_then(|s| s.range_scale)
            .is_some_and(|s| s < 1.0);
        Ok(Self {
            hands_over: narrowed || !robust.randomises(),
            goal_share,
            from_scratch: ck.stage == 0 && start.is_none(),
            alike_from,
            problem,
            search: stage_task.search,
            robust,
            k,
            validation,
            confirmation,
            start,
        })
    }

    /// The stage the checkpoint is in and its CMA-ES, as the checkpoint left them, with the
    /// stage's budget and target applied.
    pub(super) fn enter(
        task: &Task,
        meta: &RunMeta,
        ck: &Checkpoint,
        backend: &dyn Backend,
    ) -> Result<(Self, Cma), RunError> {
        let stage = Self::new(task, meta, ck, backend)?;
        let mut cma = Cma::from_state(&ck.cma, ck.population, meta.active_cma);
        stage.set_limits(&mut cma, ck);
        Ok((stage, cma))
    }

    /// The kept candidate where it was judged as this stage judges (else the stage's first
    /// candidate replaces it).
    pub(super) fn kept<'a>(&self, ck: &'a Checkpoint) -> Option<&'a Chosen> {
        ck.chosen
            .as_ref()
            .filter(|c| ck.rows[c.generation - 1].stage >= self.alike_from)
    }

    /// Whether this stage's CMA-ES run after `restarts` restarts searches the start map.
    pub(super) fn uses_start_map(&self, restarts: usize) -> bool {
        self.problem
            .searched_start_map(&self.search, self.from_scratch, restarts)
            .is_some()
    }

    /// Rollouts spent in the run so far.
    pub(super) fn spent(&self, ck: &Checkpoint, cma: &Cma) -> usize {
        ck.stage_rollouts_before + (ck.evals_before + cma.evaluations) * self.k + ck.extra_rollouts
    }

    /// The budget left to this CMA-ES run, in candidates, and the target cost.
    pub(super) fn set_limits(&self, cma: &mut Cma, ck: &Checkpoint) {
        cma.stop_criteria.max_evals = self
            .search
            .max_evals
            .saturating_sub(ck.evals_before * self.k + ck.extra_rollouts)
            / self.k;
        if let Some(t) = self.search.target_cost {
            cma.stop_criteria.target_cost = t;
        }
    }

    /// Counts `n` rollouts beside CMA-ES's samples (the mean's, the validation worlds') in the
    /// stage's budget, and shrinks what is left to CMA-ES accordingly.
    pub(super) fn spend_extra(&self, n: usize, cma: &mut Cma, ck: &mut Checkpoint) {
        ck.extra_rollouts += n;
        self.set_limits(cma, ck);
    }

    /// Whether the stage's CMA-ES run has just found a nominal pass that misses the share of the
    /// next stage's worlds: converged on a motion at the edge of its checks, the run starts again
    /// (searching on from it kept the same pass for 290 generations: recover, seed 4).
    pub(super) fn missed_handover(&self, ck: &Checkpoint) -> bool {
        self.judged_for_handover()
            && ck.rows.last().is_some_and(|r| {
                r.stage == ck.stage
                    && r.restart == ck.restarts
                    && r.validation_rate.is_some_and(|v| v < self.goal_share)
            })
    }

    /// Whether `row`'s generation gave the stages after this one what they need
    /// (`require_goal`): the goal, or in a nominal stage judged in the next stage's worlds
    /// before it hands over, a nominal pass (its pick was judged there only then).
    pub(super) fn gave_next(&self, row: &GenerationRow) -> bool {
        row.success || (self.judged_for_handover() && row.validation_rate.is_some())
    }

    /// Whether the stage is nominal and judged, before it hands over, in worlds of the next
    /// stage's ranges (`handover_success`): the only nominal stage with validation worlds.
    fn judged_for_handover(&self) -> bool {
        self.k == 1 && !self.validation.is_empty()
    }
}

/// `handover_success` of nominal stage `i` and the next stage's ranges, where it has both.
fn handover_ranges(task: &Task, i: usize, robust: &RobustSpec) -> Option<(f64, RobustSpec)> {
    let share = task.search.stages.get(i)?.handover_success?;
    if robust.randomises() {
        return None;
    }
    Some((share, task.next_stage_ranges(i)?))
}

/// Moves the checkpoint on to stage `to` (the next, or past the ones that only mend a miss),
/// started from the kept motion (the lowest cost if none succeeded). The kept candidate stays
/// until the new stage has one to replace it with.
pub(super) fn advance(
    task: &Task,
    meta: &RunMeta,
    ck: &mut Checkpoint,
    to: usize,
    spent: usize,
    fallback: &[f64],
) {
    let start = ck
        .chosen
        .as_ref()
        .map(|c| c.params.clone())
        .or_else(|| ck.stage_start.clone())
        .unwrap_or_else(|| fallback.to_vec());
    let from = ck.stage;
    ck.stage = to;
    ck.stage_rollouts_before = spent;
    let next = task.stage_task(ck.stage, spent);
    if worlds_of(&task.stage_task(from, 0)) != worlds_of(&next) {
        // The goal first reached counts in the stages that judge as the last ones do.
        ck.first_success_rollouts = None;
        ck.first_success_seconds = None;
    }
    ck.population = next.search.population;
    ck.restarts = 0;
    ck.evals_before = 0;
    ck.extra_rollouts = 0;
    let seed = meta.seed.wrapping_add(7_000_003 * ck.stage as u64);
    ck.cma = Cma::new(
        &start,
        next.search.sigma0,
        ck.population,
        meta.active_cma,
        seed,
    )
    .state();
    ck.stage_start = Some(start);
}

/// How a stage's task judges a candidate: its worlds per candidate, validation worlds and the
/// ranges they are drawn from (None: the nominal world alone). Kept candidates of stages that
/// judge alike compare.
type Judged = (usize, usize, Vec<(&'static str, Option<Range>)>);
pub(super) fn worlds_of(t: &Task) -> Option<Judged> {
    t.robust
        .as_ref()
        .filter(|r| r.randomises())
        .map(|r| (r.scenarios, t.search.validation_worlds, ranges_of(r)))
}
