//! Joint position and torque references of a run's best motion, for a robot's controller.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::run::files::csv_bytes;
use crate::run::{RunError, load_run_task, replay_params, write_atomic};
use crate::task::problem::Problem;

/// Output format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Csv,
    Json,
}

#[derive(Serialize)]
struct JsonExport<'a> {
    task: &'a str,
    rate_hz: f64,
    horizon_s: f64,
    joints: &'a [String],
    kp: f64,
    kd: f64,
    time: Vec<f64>,
    /// `[sample][joint]`, rad
    position: Vec<Vec<f64>>,
    /// `[sample][joint]`, N m
    torque: Vec<Vec<f64>>,
}

/// The references: times, positions `f_j(t)` from the kernel policy, and the torques the
/// simulated actuators delivered (linearly interpolated between control steps).
pub struct References {
    pub time: Vec<f64>,
    pub position: Vec<Vec<f64>>,
    pub torque: Vec<Vec<f64>>,
}

/// Samples the best policy of `dir` at `rate` Hz over its horizon.
pub fn references(dir: &Path, rate: f64) -> Result<(References, crate::run::BestFile), RunError> {
    let task = load_run_task(dir)?;
    let problem = Problem::new(&task)?;
    let best = crate::run::load_best_checked(dir, &problem)?;
    // The references are the policy itself, sampled from a CPU re-simulation.
    let mut cpu = crate::backend::CpuBackend::new(1)?;
    let replay = replay_params(&mut cpu, &problem, &best.params, 0.0)?;
    // Policy samples: the prelude's samples come first in the trajectory.
    let offset = problem.prelude.samples.len();
    let policy_samples = &replay.trajectory.samples[offset..];
    let dt = problem.system.cfg.dt as f64;
    let horizon = problem.system.policy.horizon;
    let n = (horizon * rate).floor() as usize + 1;
    let mut out = References {
        time: Vec::with_capacity(n),
        position: Vec::with_capacity(n),
        torque: Vec::with_capacity(n),
    };
    let nq = best.joint_names.len();
    for k in 0..n {
        let t = k as f64 / rate;
        out.time.push(t);
        out.position.push(
            best.joint_weights
                .iter()
                .map(|w| problem.system.policy.eval(w, t))
                .collect(),
        );
        // Sample i of the policy holds the torque applied during step i (time i dt .. (i+1) dt).
        let x = (t / dt).min((policy_samples.len() - 1) as f64);
        let i = x.floor() as usize;
        let f = x - i as f64;
        let j = (i + 1).min(policy_samples.len() - 1);
        out.torque.push(
            (0..nq)
                .map(|q| policy_samples[i].tau[q] * (1.0 - f) + policy_samples[j].tau[q] * f)
                .collect(),
        );
    }
    Ok((out, best))
}

/// Writes the references to `out` (default `DIR/references.csv` or `.json`); returns the path.
pub fn export(
    dir: &Path,
    rate: f64,
    format: Format,
    out: Option<PathBuf>,
) -> Result<PathBuf, RunError> {
    let (r, best) = references(dir, rate)?;
    let path = out.unwrap_or_else(|| {
        dir.join(match format {
            Format::Csv => "references.csv",
            Format::Json => "references.json",
        })
    });
    let text = match format {
        Format::Csv => {
            // RFC 4180 quoting: joint names may hold commas, quotes or spaces.
            let mut header = vec!["time".to_string()];
            header.extend(best.joint_names.iter().map(|n| format!("q_ref_{n}")));
            header.extend(best.joint_names.iter().map(|n| format!("tau_ref_{n}")));
            let rows = (0..r.time.len()).map(|k| {
                let mut row = vec![format!("{:.6}", r.time[k])];
                row.extend(r.position[k].iter().map(|v| format!("{v:.6}")));
                row.extend(r.torque[k].iter().map(|v| format!("{v:.4}")));
                row
            });
            csv_bytes(std::iter::once(header).chain(rows))
        }
        Format::Json => serde_json::to_string_pretty(&JsonExport {
            task: &best.task,
            rate_hz: rate,
            horizon_s: best.policy.horizon,
            joints: &best.joint_names,
            kp: best.kp,
            kd: best.kd,
            time: r.time,
            position: r.position,
            torque: r.torque,
        })
        .unwrap()
        .into_bytes(),
    };
    write_atomic(&path, &text)?;
    Ok(path)
}
