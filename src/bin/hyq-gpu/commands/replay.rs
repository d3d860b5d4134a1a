//! `hyq-gpu replay`: a run's best motion simulated again (in the nominal world or one chosen
//! world), the balancing hold, the success report.

use anyhow::{Context, Result};

use hyq_gpu::run::{self, robustness};
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::robust::WorldParams;

use super::{classify_run_error, make_backend};
use crate::args::{ReplayArgs, WorldArgs};
use crate::bad_input;

/// The world the options name: a held-out world of the run, or the nominal one with the options'
/// values on top.
fn chosen_world(args: &WorldArgs, dir: &std::path::Path, problem: &Problem) -> Result<WorldParams> {
    let mut w = match args.holdout_world {
        Some(n) => {
            let path = dir.join("robustness.json");
            let report = robustness::load_report(&path).map_err(bad_input)?;
            report
                .outcomes
                .get(n)
                .map(|o| o.params.clone())
                .ok_or_else(|| {
                    bad_input(anyhow::anyhow!(
                        "--holdout-world {n}: {} holds {} worlds (0 to {})",
                        path.display(),
                        report.outcomes.len(),
                        report.outcomes.len().saturating_sub(1)
                    ))
                })?
        }
        None => problem.nominal_world(),
    };
    if let Some(v) = args.friction {
        w.friction = v;
    }
    if let Some(v) = args.stiffness {
        w.contact_stiffness = v;
    }
    if let Some(v) = args.damping {
        w.contact_damping = v;
    }
    if let Some(v) = args.trunk_mass_scale {
        w.trunk_mass_scale = v;
    }
    if let Some(v) = args.delay_steps {
        if v >= problem.system.steps {
            return Err(bad_input(anyhow::anyhow!(
                "--delay-steps {v} is as long as the policy's horizon ({} steps)",
                problem.system.steps
            )));
        }
        w.delay_steps = v;
    }
    if let Some(v) = args.effort_scale {
        w.effort_scale = v;
    }
    Ok(w)
}

pub fn run(args: ReplayArgs) -> Result<()> {
    let task = run::load_run_task(&args.dir).map_err(classify_run_error)?;
    let seconds = args.balance.or(task.success.balance_seconds).unwrap_or(2.0);
    let problem = Problem::new(&task).map_err(bad_input)?;
    let best = run::load_best_checked(&args.dir, &problem).map_err(classify_run_error)?;
    let mut backend = make_backend(args.backend, args.cpu.threads, args.cpu.lanes, &problem, 1)?;
    let replay = if args.world.any() {
        let world = chosen_world(&args.world, &args.dir, &problem)?;
        println!(
            "world: friction {}, stiffness {} N/m, damping {} N s/m, trunk mass x{}, effort x{}, gains x{}, delay {} steps",
            world.friction,
            world.contact_stiffness,
            world.contact_damping,
            world.trunk_mass_scale,
            world.effort_scale,
            world.gain_scale,
            world.delay_steps
        );
        run::replay_in_world(backend.as_mut(), &problem, &world, &best.params, seconds)
            .map_err(classify_run_error)?
    } else {
        run::replay_params(backend.as_mut(), &problem, &best.params, seconds)?
    };
    let out = args.out.unwrap_or_else(|| args.dir.join("replay.csv"));
    replay
        .trajectory
        .write_csv(&out)
        .with_context(|| format!("cannot write {}", out.display()))?;
    let s = &replay.summary;
    println!(
        "task {} (cost {:.4}, kept at rollout {})",
        task.name, s.cost, best.rollouts
    );
    let norm = |v: &[f64; 3]| v.iter().map(|v| v * v).sum::<f64>().sqrt();
    println!(
        "at T = {:.2} s: trunk ({:.3}, {:.3}, {:.3}) m, roll/pitch/yaw ({:.2}, {:.2}, {:.2}) deg, |v| {:.3} m/s, |omega| {:.3} rad/s",
        problem.system.policy.horizon,
        s.final_position[0],
        s.final_position[1],
        s.final_position[2],
        s.final_rpy[0].to_degrees(),
        s.final_rpy[1].to_degrees(),
        s.final_rpy[2].to_degrees(),
        norm(&s.final_linear_velocity),
        norm(&s.final_angular_velocity),
    );
    println!(
        "during the policy: peak PD demand {:.0}% of the torque limit (the torque delivered is clamped to it), {:.3} s beyond joint limits, peak foot force {:.0} N, peak force on the rest of the robot {:.0} N, support feet off the ground {:.3} s, the whole robot off the ground {:.3} s",
        s.peak_torque_ratio * 100.0,
        s.limit_violation_seconds,
        s.peak_foot_force,
        s.peak_body_force,
        s.support_flight_seconds,
        s.airborne_seconds
    );
    if let Some(b) = &replay.balance {
        println!(
            "balancing controller for {:.1} s: max |roll| {:.2} deg, max |pitch| {:.2} deg",
            b.seconds, b.max_roll_deg, b.max_pitch_deg
        );
    }
    println!("{}", replay.report);
    println!("wrote {}", out.display());
    Ok(())
}
