//! The task's physics step against the largest stable one for its robot (`robot::stability`), in
//! the stiffest world its `[robust]` ranges reach: a step past it blows up, so a task with one is
//! refused before it runs, naming what to set.

use crate::dynamics::{ContactParams, JointStopParams};
use crate::model::Model;
use crate::robot::stability::{Springs, StepLimit, stable_step};
use crate::task::Task;

/// The largest stable physics step for the task's robot, with the stiffest contact and the
/// highest gains of its worlds, and the lightest masses (scaled by the smallest mass scale).
pub fn task_step_limit(task: &Task, model: &Model<f64>) -> StepLimit {
    let sim = task.sim.config();
    let robust = task.robust.as_ref();
    let top = |range: Option<[f64; 2]>, nominal: f64| range.map_or(nominal, |r| r[1].max(nominal));
    let contact = ContactParams {
        stiffness: top(
            robust.and_then(|r| r.contact_stiffness),
            sim.contact.stiffness,
        ),
        damping: top(robust.and_then(|r| r.contact_damping), sim.contact.damping),
        ..sim.contact
    };
    let joint_stop: JointStopParams<f64> = sim.joint_stop;
    let gain = top(robust.and_then(|r| r.gain_scale), 1.0);
    let mut gains: Vec<(f64, f64)> = task
        .scenario
        .phases
        .iter()
        .map(|p| (p.kp, p.kd))
        .chain([
            (task.policy.kp, task.policy.kd),
            (task.balance.kp, task.balance.kd),
        ])
        .map(|(kp, kd)| (kp * gain, kd * gain))
        .collect();
    gains.dedup();
    // A lighter world's springs see less mass: scale every inertia by the smallest mass scale.
    let lightest = robust
        .map(|r| {
            [r.trunk_mass_scale, r.link_mass_scale]
                .iter()
                .flatten()
                .map(|range| range[0])
                .fold(1.0f64, f64::min)
        })
        .unwrap_or(1.0);
    let mut m = model.clone();
    if lightest < 1.0 {
        for b in &mut m.body_inertia {
            b.mass *= lightest;
            b.inertia_com *= lightest;
        }
        for (i, b) in m.body_inertia.iter().enumerate() {
            m.body_inertia_origin[i] = b.inertia_origin();
        }
    }
    stable_step(
        &m,
        &Springs {
            contact: &contact,
            joint_stop: &joint_stop,
            gains: &gains,
        },
    )
}

/// The refusal when the task's physics step exceeds the limit, naming what to set.
pub fn check_step(task: &Task, model: &Model<f64>) -> Result<(), String> {
    let limit = task_step_limit(task, model);
    let step = task.sim.physics_dt();
    if step <= limit.step {
        return Ok(());
    }
    if limit.step.is_nan() || limit.step <= 0.0 {
        return Err(format!(
            "the robot has no stable physics step: {} (check its inertias with `hyq-gpu model`)",
            limit.limited_by
        ));
    }
    let substeps = (task.sim.dt / limit.step).ceil() as usize;
    Err(format!(
        "sim.dt = {} s with sim.substeps = {} makes a physics step of {:.3e} s, past the largest \
         stable one for this robot, {:.3e} s (set by {}, in the stiffest world of the task's \
         ranges): set substeps = {substeps} or more in the task's [sim] table (or lower dt), or a \
         softer contact_stiffness / contact_damping there and in [robust]",
        task.sim.dt, task.sim.substeps, step, limit.step, limit.limited_by
    ))
}
