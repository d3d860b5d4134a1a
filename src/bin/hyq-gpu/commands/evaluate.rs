//! `hyq-gpu evaluate`: a run's kept motion judged on held-out worlds, the report written as JSON.

use std::path::{Path, PathBuf};

use anyhow::Result;

use hyq_gpu::run::{self, robustness};
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::robust::RobustSpec;

use super::{classify_run_error, make_backend};
use crate::args::EvaluateArgs;
use crate::bad_input;

/// A ranges file: a `[robust]` table, or its keys at the top level.
/// Values relative to the robot (`{ weight = x }`) are resolved for the run's robot, as in a task.
fn load_ranges(
    path: &Path,
    task: &hyq_gpu::task::Task,
    horizon_steps: usize,
) -> Result<RobustSpec> {
    // A built-in task's name: its ranges.
    if !path.exists()
        && let Some(name) = path.to_str()
        && hyq_gpu::task::BUILTIN.iter().any(|(n, _)| *n == name)
    {
        let task = hyq_gpu::task::Task::load(name).map_err(bad_input)?;
        return task.robust.ok_or_else(|| {
            bad_input(anyhow::anyhow!(
                "built-in task '{name}' has no [robust] ranges"
            ))
        });
    }
    let toml_error = |e: toml::de::Error| {
        bad_input(anyhow::anyhow!(
            "{}: {}",
            path.display(),
            e.to_string().trim_end()
        ))
    };
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad_input(anyhow::anyhow!("cannot read {}: {e}", path.display())))?;
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Wrapped {
        robust: RobustSpec,
    }
    let table: toml::Table = toml::from_str(&text).map_err(toml_error)?;
    let ranges = match table.get("robust") {
        Some(toml::Value::Table(t)) => t.clone(),
        _ => table.clone(),
    };
    let relative = ranges.values().any(|v| {
        v.as_array()
            .is_some_and(|a| a.iter().any(toml::Value::is_table))
    });
    let spec: RobustSpec = if relative {
        // The run's task with these ranges as its [robust]: the task loader resolves them.
        let mut whole: toml::Table = toml::from_str(&task.to_toml())?;
        whole.insert("robust".into(), toml::Value::Table(ranges));
        // Lines of the file itself, its keys found under [robust] as in a task.
        let (ranges_text, prefix_lines) = if table.contains_key("robust") {
            (text.clone(), 0)
        } else {
            (format!("[robust]\n{text}"), 1)
        };
        let text = toml::to_string(&whole)?;
        let origin = path.display().to_string();
        let choice = hyq_gpu::task::RobotChoice::default();
        hyq_gpu::task::Task::from_toml_in(&text, &origin, task.base_dir.as_deref(), &choice)
            .map_err(|e| match e {
                // The composite's line numbers are not the file's: name the file's line.
                hyq_gpu::task::TaskError::Parse { message, .. } => {
                    let message = match message.split_once(": ") {
                        Some((l, m)) if l.starts_with("line ") => m.to_string(),
                        _ => message,
                    };
                    // A check names its field first; serde quotes the key (`frction`).
                    let field = match message.split('`').nth(1) {
                        Some(key) if !message.starts_with("robust.") => format!("robust.{key}"),
                        _ => message.split_whitespace().next().unwrap_or("").to_string(),
                    };
                    let line = hyq_gpu::task::line_of(&ranges_text, &field)
                        .map(|l| format!("line {}: ", (l - prefix_lines).max(1)))
                        .unwrap_or_default();
                    bad_input(anyhow::anyhow!("{origin}: {line}{message}"))
                }
                other => bad_input(other),
            })?
            .robust
            .ok_or_else(|| bad_input(anyhow::anyhow!("{origin}: no ranges")))?
    } else if table.contains_key("robust") {
        toml::from_str::<Wrapped>(&text)
            .map(|w| w.robust)
            .map_err(toml_error)?
    } else {
        toml::from_str(&text).map_err(toml_error)?
    };
    spec.check(horizon_steps).map_err(|m| {
        let field = m.split_whitespace().next().unwrap_or("");
        let line = hyq_gpu::task::line_of(&format!("[robust]\n{text}"), field)
            .map(|l| format!("line {}: ", l.saturating_sub(1).max(1)))
            .unwrap_or_default();
        bad_input(anyhow::anyhow!("{}: {line}{m}", path.display()))
    })?;
    Ok(spec)
}

pub fn run(args: EvaluateArgs) -> Result<()> {
    let mut task = run::load_run_task(&args.dir).map_err(classify_run_error)?;
    if let Some(n) = args.substeps {
        task.sim.substeps = n;
    }
    let meta = run::load_meta(&args.dir).map_err(classify_run_error)?;
    let problem = Problem::new(&task).map_err(|e| match args.substeps {
        // A step past the stable one: the flag set it, not the run's task.
        Some(n) => bad_input(anyhow::Error::new(e).context(format!("--substeps {n}"))),
        None => bad_input(e),
    })?;
    let best = run::load_best_checked(&args.dir, &problem).map_err(classify_run_error)?;
    let ranges = match &args.ranges {
        Some(path) => load_ranges(path, &task, problem.system.steps)?,
        None => task.robust.clone().filter(|r| r.randomises()).ok_or_else(|| {
            bad_input(anyhow::anyhow!(
                "task '{}' has no [robust] ranges; pass --ranges FILE.toml to say what to randomise",
                task.name
            ))
        })?,
    };
    let seed = args.seed.unwrap_or(robustness::holdout_seed(meta.seed));
    let out: PathBuf = args.out.clone().unwrap_or_else(|| match &args.ranges {
        Some(path) => args.dir.join(format!(
            "robustness-{}.json",
            path.file_stem()
                .map_or("ranges".into(), |s| s.to_string_lossy())
        )),
        None => args.dir.join("robustness.json"),
    });
    let mut backend = make_backend(
        args.backend,
        args.cpu.threads,
        args.cpu.lanes,
        &problem,
        args.worlds,
    )?;
    eprintln!(
        "judging the kept motion of {} in {} worlds (seed {seed}) on {}",
        args.dir.display(),
        args.worlds,
        backend.name()
    );
    let report = robustness::evaluate_robustness(
        &problem,
        backend.as_mut(),
        &best.params,
        &ranges,
        args.worlds,
        seed,
    )
    .map_err(classify_run_error)?;
    robustness::write_report(&out, &report).map_err(classify_run_error)?;
    println!("{report}");
    println!("wrote {}", out.display());
    Ok(())
}
