//! The checks of loaded run files against the run's task and model: a checkpoint's dimensions,
//! population and step size, best.json's parameter count and joint names. A mismatch names the
//! file and the field.

use std::path::Path;

use crate::cmaes::{MAX_STATE_VALUE, OutOfBounds};
use crate::run::files::{BestFile, Checkpoint, RunError};
use crate::task::problem::Problem;

/// A field of a loaded file that does not fit the run's task: which file, which field, why.
pub(super) fn mismatch(dir: &Path, file: &str, message: String) -> RunError {
    RunError::Corrupt {
        path: dir.join(file),
        message,
    }
}

/// Checks a checkpoint against the task it continues: the CMA-ES state's dimensions (`dims`
/// parameters), the population IPOP gives after its restarts (`initial` times `factor` each
/// time), a finite positive step size.
pub fn check_checkpoint(
    dir: &Path,
    ck: &Checkpoint,
    dims: usize,
    initial: usize,
    factor: usize,
) -> Result<(), RunError> {
    let bad = |m: String| Err(mismatch(dir, "checkpoint.json", m));
    let c = &ck.cma;
    for (field, len, want) in [
        ("cma.mean", c.mean.len(), dims),
        ("cma.cov", c.cov.len(), dims * dims),
        ("cma.eig_vectors", c.eig_vectors.len(), dims * dims),
        ("cma.eig_sqrt", c.eig_sqrt.len(), dims),
        ("cma.path_c", c.path_c.len(), dims),
        ("cma.path_sigma", c.path_sigma.len(), dims),
    ] {
        if len != want {
            return bad(format!(
                "{field} has {len} values, the task's search needs {want}"
            ));
        }
    }
    // Finite and far from overflow (the covariance update multiplies entries of these, and an
    // eigendecomposition of a non-finite matrix never ends), positive variances and step size:
    // CMA-ES's own bound, so every checkpoint a run writes passes.
    match c.out_of_bounds() {
        Some(OutOfBounds::Value {
            field,
            index,
            value,
        }) => {
            return bad(format!(
                "{field}[{index}] is {value:e}; every value must be finite and at most {MAX_STATE_VALUE:e} in size"
            ));
        }
        Some(OutOfBounds::Variance { index, value }) => {
            return bad(format!(
                "cma.cov's diagonal entry {index} is {value:e}, a variance must be positive"
            ));
        }
        Some(OutOfBounds::Sigma(sigma)) => {
            return bad(format!(
                "cma.sigma is {sigma:e}, it must be a positive number of at most {MAX_STATE_VALUE:e} (rad)"
            ));
        }
        None => {}
    }
    if let Some((i, v)) = c
        .best_x
        .iter()
        .enumerate()
        .find(|(_, v)| !v.is_finite() || v.abs() > MAX_STATE_VALUE)
    {
        return bad(format!(
            "cma.best_x[{i}] is {v:e}; every value must be finite and at most {MAX_STATE_VALUE:e} in size"
        ));
    }
    if !c.best_x.is_empty() && c.best_x.len() != dims {
        return bad(format!(
            "cma.best_x has {} values, the task's search needs {dims}",
            c.best_x.len()
        ));
    }
    // Counts: within the largest budget, and the last decomposition not after the evaluations
    // (the run's arithmetic on them must not overflow).
    // (A generation may overshoot the budget by its population.)
    let max = crate::task::MAX_EVALS + crate::task::MAX_POPULATION;
    for (field, v) in [
        ("max_evals", ck.max_evals),
        ("cma.evaluations", c.evaluations),
        ("cma.generation", c.generation),
        ("evals_before", ck.evals_before),
        ("extra_rollouts", ck.extra_rollouts),
    ] {
        if v > max {
            return bad(format!("{field} is {v}, at most {max}"));
        }
    }
    if c.eig_evaluations > c.evaluations {
        return bad(format!(
            "cma.eig_evaluations ({}) is past cma.evaluations ({})",
            c.eig_evaluations, c.evaluations
        ));
    }
    let expected = u32::try_from(ck.restarts)
        .ok()
        .and_then(|r| factor.checked_pow(r))
        .and_then(|f| initial.checked_mul(f));
    if expected != Some(ck.population) {
        return bad(format!(
            "population is {}, but the task's {initial} after {} IPOP restarts (x{factor} each) gives {}",
            ck.population,
            ck.restarts,
            expected.map_or("more than fits".to_string(), |p| p.to_string())
        ));
    }
    Ok(())
}

/// Checks best.json against the run's task and model: its parameter count, joint names, policy,
/// map, gains and control step (replay and export use the task's; a best.json that disagrees
/// belongs to another task).
pub fn check_best(dir: &Path, best: &BestFile, problem: &Problem) -> Result<(), RunError> {
    let nparams = problem.nparams();
    let joints = &problem.prelude.joint_names[..];
    let sys = &problem.system;
    let task = &problem.task.policy;
    let mut differs = vec![];
    if best.policy != sys.policy {
        differs.push(format!(
            "policy {:?} (the task's {:?})",
            best.policy, sys.policy
        ));
    }
    if best.map != sys.map {
        differs.push("map (not the task's)".to_string());
    }
    if best.kp.to_bits() != task.kp.to_bits() || best.kd.to_bits() != task.kd.to_bits() {
        differs.push(format!(
            "kp, kd {}, {} (the task's {}, {})",
            best.kp, best.kd, task.kp, task.kd
        ));
    }
    if best.dt.to_bits() != (sys.cfg.dt as f64).to_bits() {
        differs.push(format!("dt {} (the task's {})", best.dt, sys.cfg.dt));
    }
    if !differs.is_empty() {
        return Err(mismatch(
            dir,
            "best.json",
            format!("{} differ from task.toml's", differs.join(", ")),
        ));
    }
    if best.params.len() != nparams {
        return Err(mismatch(
            dir,
            "best.json",
            format!(
                "params has {} values, the task needs {nparams}",
                best.params.len()
            ),
        ));
    }
    if best.joint_names != joints {
        return Err(mismatch(
            dir,
            "best.json",
            format!(
                "joint_names {:?} are not the model's joints {joints:?}",
                best.joint_names
            ),
        ));
    }
    if best.joint_weights.len() != joints.len()
        || best
            .joint_weights
            .iter()
            .any(|w| w.len() != best.policy.kernels)
    {
        return Err(mismatch(
            dir,
            "best.json",
            format!(
                "joint_weights must be {} joints x {} kernels",
                joints.len(),
                best.policy.kernels
            ),
        ));
    }
    Ok(())
}
