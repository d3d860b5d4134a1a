//! Success metrics: the task's thresholds checked on a rollout's final state, and the balancing
//! controller that takes over after the policy.

use serde::{Deserialize, Serialize};

use crate::dynamics::{Control, Data, State, World, advance};
use crate::sim::{Sample, Trajectory};
use crate::spatial::Vec3Ext;
use crate::task::problem::Problem;
use crate::task::rollout::RolloutSummary;
use crate::task::system::System;

/// The value of a check that did not run (the balancing hold after a motion that failed at T).
pub const NOT_RUN: &str = "not run";

/// One success check.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Check {
    pub name: String,
    pub value: String,
    pub requirement: String,
    pub pass: bool,
}

/// All checks of a task on one rollout.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SuccessReport {
    pub checks: Vec<Check>,
    pub success: bool,
}

impl std::fmt::Display for SuccessReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for c in &self.checks {
            writeln!(
                f,
                "  [{}] {:<28} {:>18}   (required: {})",
                if c.pass { "ok" } else { "--" },
                c.name,
                c.value,
                c.requirement
            )?;
        }
        write!(
            f,
            "  => {}",
            if self.success {
                "SUCCESS"
            } else {
                "not reached"
            }
        )
    }
}

/// How the robot fared under the balancing controller after the policy.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BalanceOutcome {
    pub seconds: f64,
    /// Largest |roll| and |pitch| during the hold, degrees.
    pub max_roll_deg: f64,
    pub max_pitch_deg: f64,
    pub finite: bool,
}

impl BalanceOutcome {
    /// Keeps the largest |roll| and |pitch| the trunk has had, with `state`'s.
    pub fn record_tilt(&mut self, state: &State<f32>) {
        let rpy = state.base_rpy().to_f64();
        self.max_roll_deg = self.max_roll_deg.max(rpy[0].to_degrees().abs());
        self.max_pitch_deg = self.max_pitch_deg.max(rpy[1].to_degrees().abs());
    }
}

/// Holds the final measured joint angles under the task's balancing PD for `seconds`, in `world`
/// (the problem's system or one of its worlds: its model, contact, and gain scale).
pub fn balance(
    problem: &Problem,
    world: &System,
    from: &State<f32>,
    seconds: f64,
    mut record: Option<&mut Trajectory>,
) -> BalanceOutcome {
    let model = &world.model;
    let cfg = &world.cfg;
    let ngeom = cfg.terrain.ngeom();
    let b = &problem.task.balance;
    let gain = world.gain_scale;
    let control = Control::pd(from.q.clone(), b.kp as f32 * gain, b.kd as f32 * gain);
    let mut state = from.clone();
    let mut data = Data::new(model, ngeom);
    let feet = model.foot_spheres();
    let mut out = BalanceOutcome {
        seconds,
        finite: true,
        ..Default::default()
    };
    let steps = (seconds / cfg.dt as f64).round() as usize;
    let physics = World::of(model, cfg);
    for _ in 0..steps {
        advance(model, cfg, &physics, &mut state, &control, &mut data);
        if !state.is_finite() {
            out.finite = false;
            break;
        }
        out.record_tilt(&state);
        if let Some(t) = record.as_deref_mut() {
            t.samples.push(Sample::record_with(
                &state,
                &data,
                &control.q_target,
                &feet,
                ngeom,
            ));
        }
    }
    out
}

/// Checks the task's thresholds at T (and after the balance hold, when given).
pub fn judge(
    problem: &Problem,
    s: &RolloutSummary,
    balance: Option<&BalanceOutcome>,
) -> SuccessReport {
    let spec = &problem.task.success;
    let goal = &problem.task.goal;
    let mut checks = vec![];
    let mut add = |name: &str, value: String, requirement: String, pass: bool| {
        checks.push(Check {
            name: name.to_string(),
            value,
            requirement,
            pass,
        })
    };
    add(
        "finite",
        (!s.non_finite).to_string(),
        "true".into(),
        !s.non_finite,
    );
    let deg = |r: f64| r.to_degrees();
    if let Some(tol) = spec.roll_tolerance_deg {
        let e = deg(s.final_rpy[0]) - goal.roll_deg;
        add(
            "roll at T",
            format!("{:.2} deg", deg(s.final_rpy[0])),
            format!("{} +- {} deg", goal.roll_deg, shown(tol)),
            e.abs() <= tol,
        );
    }
    if let Some(tol) = spec.pitch_tolerance_deg {
        let e = deg(s.final_rpy[1]) - goal.pitch_deg;
        add(
            "pitch at T",
            format!("{:.2} deg", deg(s.final_rpy[1])),
            format!("{} +- {} deg", goal.pitch_deg, shown(tol)),
            e.abs() <= tol,
        );
    }
    let z = s.final_position[2];
    if let Some(min) = spec.height_min {
        add(
            "trunk height at T",
            format!("{z:.3} m"),
            format!(">= {min} m"),
            z >= min,
        );
    }
    if let Some(tol) = spec.height_tolerance {
        add(
            "trunk height at T",
            format!("{z:.3} m"),
            format!("{} +- {} m", goal.height, shown(tol)),
            (z - goal.height).abs() <= tol,
        );
    }
    let norm = |a: [f64; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    // With a still window the velocities are their peaks over it (T included), not only at T.
    let still = spec.still_window > 0.0;
    let when = if still {
        format!("over the last {} s", spec.still_window)
    } else {
        "at T".to_string()
    };
    if let Some(max) = spec.max_linear_velocity {
        let mut v = norm(s.final_linear_velocity);
        if still {
            v = v.max(s.still_linear_velocity);
        }
        add(
            &format!("|v| {when}"),
            format!("{v:.3} m/s"),
            format!("< {} m/s", shown(max)),
            v < max,
        );
    }
    if let Some(max) = spec.max_angular_velocity {
        let mut w = norm(s.final_angular_velocity);
        if still {
            w = w.max(s.still_angular_velocity);
        }
        add(
            &format!("|omega| {when}"),
            format!("{w:.3} rad/s"),
            format!("< {} rad/s", shown(max)),
            w < max,
        );
    }
    if !problem.goal_feet.is_empty() {
        let down = problem
            .goal_feet
            .iter()
            .filter(|&&f| s.touching.get(f).copied().unwrap_or(false))
            .count();
        add(
            "feet on the ground at T",
            format!("{down} of {}", problem.goal_feet.len()),
            spec.feet_on_ground.join(", "),
            down == problem.goal_feet.len(),
        );
    }
    if spec.only_feet_touch {
        let others: Vec<String> = s
            .touching
            .iter()
            .enumerate()
            .filter(|(i, t)| **t && !problem.goal_feet.contains(i))
            .map(|(i, _)| problem.system.model.spheres[i].link.clone())
            .collect();
        add(
            "nothing else touches at T",
            if others.is_empty() {
                "none".into()
            } else {
                others.join(", ")
            },
            "none".into(),
            others.is_empty(),
        );
    }
    if spec.no_trunk_contact {
        add(
            "trunk contact in the policy",
            format!("{:.3} s", s.trunk_contact_seconds),
            "0 s".into(),
            s.trunk_contact_seconds == 0.0,
        );
    }
    if spec.joint_limits {
        add(
            "within joint limits",
            format!("{:.3} s beyond", s.late_limit_seconds),
            if spec.limit_grace > 0.0 {
                format!("0 s beyond after the first {} s", spec.limit_grace)
            } else {
                "0 s beyond".into()
            },
            s.late_limit_seconds == 0.0,
        );
    }
    for (what, limit, peak) in [
        ("peak foot force", spec.max_foot_force, s.peak_foot_force),
        ("peak body force", spec.max_body_force, s.peak_body_force),
    ] {
        if let Some(max) = limit {
            add(
                what,
                format!("{peak:.0} N"),
                format!("<= {max} N"),
                peak <= max,
            );
        }
    }
    if !spec.support_feet.is_empty() {
        add(
            "support feet down",
            format!("{:.3} s off", s.support_flight_seconds),
            format!(
                "{} off for <= {} s",
                spec.support_feet.join(", "),
                spec.max_support_flight
            ),
            s.support_flight_seconds <= spec.max_support_flight,
        );
    }
    if let Some(max) = spec.max_airborne {
        add(
            "off the ground in the policy",
            format!("{:.3} s", s.airborne_seconds),
            format!("<= {max} s"),
            s.airborne_seconds <= max,
        );
    }
    if let (Some(secs), Some(tilt)) = (spec.balance_seconds, spec.balance_tilt_deg) {
        match balance {
            Some(b) => {
                let worst = b.max_roll_deg.max(b.max_pitch_deg);
                add(
                    &format!("upright for {secs} s after T"),
                    format!("max tilt {worst:.2} deg"),
                    format!("|roll|, |pitch| < {} deg", shown(tilt)),
                    b.finite && worst < tilt,
                );
            }
            None => add(
                &format!("upright for {secs} s after T"),
                NOT_RUN.into(),
                format!("|roll|, |pitch| < {} deg", shown(tilt)),
                false,
            ),
        }
    }
    // A rollout that blew up has no meaningful final state: every check fails and shows it as
    // non-finite, never as a number.
    if s.non_finite {
        for c in checks.iter_mut().filter(|c| c.name != "finite") {
            c.value = "non-finite".into();
            c.pass = false;
        }
    }
    let success = checks.iter().all(|c| c.pass);
    SuccessReport { checks, success }
}

/// Judges a candidate completely: the checks at T and, if they pass and the task asks for it,
/// the balance hold in `world` (where the rollout ran).
pub fn judge_with_balance(
    problem: &Problem,
    world: &System,
    summary: &RolloutSummary,
    final_state: &State<f32>,
) -> SuccessReport {
    let first = judge(problem, summary, None);
    let Some(secs) = problem.task.success.balance_seconds else {
        return first;
    };
    if !passes_before_balance(&first) {
        return first;
    }
    let b = balance(problem, world, final_state, secs, None);
    judge(problem, summary, Some(&b))
}

/// Whether every check of `report` but the balance hold passes: the rollouts whose hold is
/// simulated.
pub fn passes_before_balance(report: &SuccessReport) -> bool {
    report
        .checks
        .iter()
        .filter(|c| !c.name.starts_with("upright"))
        .all(|c| c.pass)
}

/// A requirement's number as written, not as f64 arithmetic left it (a stage's
/// `success_scale` makes 0.1 x 0.8 0.08000000000000002).
fn shown(x: f64) -> f64 {
    (x * 1e9).round() / 1e9
}
