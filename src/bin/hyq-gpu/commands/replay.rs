//! `hyq-gpu replay`: a run's best motion simulated again, the balancing hold, the success report.

use anyhow::{Context, Result};

use hyq_gpu::run;
use hyq_gpu::task::problem::Problem;

use super::{classify_run_error, make_backend};
use crate::args::ReplayArgs;
use crate::bad_input;

pub fn run(args: ReplayArgs) -> Result<()> {
    let task = run::load_run_task(&args.dir).map_err(classify_run_error)?;
    let seconds = args.balance.or(task.success.balance_seconds).unwrap_or(2.0);
    let problem = Problem::new(&task).map_err(bad_input)?;
    let best = run::load_best_checked(&args.dir, &problem).map_err(classify_run_error)?;
    let mut backend = make_backend(args.backend, args.threads, &problem, 1)?;
    let replay = run::replay_params(backend.as_mut(), &problem, &best.params, seconds)?;
    let out = args.out.unwrap_or_else(|| args.dir.join("replay.csv"));
    replay
        .trajectory
        .write_csv(&out)
        .with_context(|| format!("writing {}", out.display()))?;
    let s = &replay.summary;
    println!(
        "task {} (cost {:.4}, kept at rollout {})",
        task.name, s.cost, best.rollouts
    );
    println!(
        "at T = {:.2} s: trunk ({:.3}, {:.3}, {:.3}) m, roll/pitch/yaw ({:.2}, {:.2}, {:.2}) deg, |v| {:.3} m/s, |omega| {:.3} rad/s, peak torque {:.0}% of the limit",
        problem.system.policy.horizon,
        s.final_position[0],
        s.final_position[1],
        s.final_position[2],
        s.final_rpy[0].to_degrees(),
        s.final_rpy[1].to_degrees(),
        s.final_rpy[2].to_degrees(),
        s.final_linear_velocity
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt(),
        s.final_angular_velocity
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt(),
        s.peak_torque_ratio * 100.0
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
