//! One module per command, each with a `run` and its own helpers; what several share is here.

pub mod evaluate;
pub mod export;
pub mod info;
pub mod library;
pub mod model;
pub mod optimize;
pub mod plot;
pub mod progress;
pub mod replay;
pub mod simulate;
pub mod tasks;
pub mod together;
pub mod view;

use anyhow::{Context, Result};

use hyq_gpu::Model;
use hyq_gpu::backend::{Backend, CpuBackend, LaneWidth};
use hyq_gpu::gpu::{AdapterChoice, GpuBackend};
use hyq_gpu::report::ReportError;
use hyq_gpu::run::RunError;
use hyq_gpu::task::RobotChoice;
use hyq_gpu::task::problem::Problem;
use hyq_gpu::urdf::load_from_file;

use crate::args::BackendArg;
use crate::bad_input;

/// The URDF at `urdf` (or the embedded HyQ2Max) under the robot description `robot` (or the
/// derived one); prints the loader's warnings.
pub fn load_model(urdf: &Option<std::path::PathBuf>, robot: &Option<String>) -> Result<Model<f64>> {
    let model = match (urdf, robot) {
        (Some(path), None) => load_from_file(path)
            .map_err(bad_input)
            .with_context(|| format!("loading {}", path.display()))?,
        (None, None) => Model::hyq2max(),
        _ => {
            let choice = RobotChoice {
                robot: robot.clone(),
                urdf: urdf.clone(),
            };
            choice
                .load_model()
                .map_err(|e| bad_input(anyhow::anyhow!(e)))?
        }
    };
    for w in &model.warnings {
        eprintln!("warning: {w}");
    }
    Ok(model)
}

/// Task and run-directory errors caused by the user's input get exit code 2.
pub fn classify_run_error(e: RunError) -> anyhow::Error {
    match e {
        RunError::Exists(_)
        | RunError::NotARun { .. }
        | RunError::NotOnlyARun { .. }
        | RunError::Corrupt { .. }
        | RunError::Finished(..)
        | RunError::Locked { .. }
        | RunError::Task(_) => bad_input(e),
        other => other.into(),
    }
}

/// Report errors: a failure to write (a full or read-only disk) exits 1, like every other
/// command's; the rest (a missing or corrupt run, a bad CSV) is the user's input, exit 2.
pub fn classify_report_error(e: ReportError) -> anyhow::Error {
    match e {
        ReportError::Draw { .. } => anyhow::Error::new(e),
        ReportError::Run(r) => classify_run_error(r),
        other => bad_input(other),
    }
}

/// The backend for `arg`. Auto takes a hardware GPU when there is one and the population fits
/// it, else the CPU backend, and says which; an explicit `gpu` that cannot run is bad input.
/// The GPU backend under the time-out of `crate::watchdog`.
fn watched(gpu: Box<dyn Backend>) -> Box<dyn Backend> {
    Box::new(crate::watchdog::Watched {
        inner: gpu,
        seconds: crate::watchdog::timeout_seconds(),
    })
}

pub fn make_backend(
    arg: BackendArg,
    threads: usize,
    lanes: LaneWidth,
    problem: &Problem,
    population: usize,
) -> Result<Box<dyn Backend>> {
    let cpu =
        || -> Result<Box<dyn Backend>> { Ok(Box::new(CpuBackend::with_lanes(threads, lanes)?)) };
    match arg {
        BackendArg::Cpu => cpu(),
        BackendArg::Gpu => {
            let gpu = GpuBackend::for_system(AdapterChoice::Any, &problem.system, population)
                .map_err(|e| bad_input(anyhow::Error::new(e).context("--backend gpu")))?;
            if gpu.is_software() {
                eprintln!(
                    "backend: gpu on a software adapter ({}); expect CPU-like speed",
                    gpu.device_description()
                );
            }
            Ok(watched(Box::new(gpu)))
        }
        BackendArg::Auto => {
            match GpuBackend::for_system(AdapterChoice::Hardware, &problem.system, population) {
                Ok(gpu) => {
                    eprintln!("backend: auto -> {}", gpu.name());
                    Ok(watched(Box::new(gpu)))
                }
                Err(e) => {
                    let be = cpu()?;
                    eprintln!("backend: auto -> {} ({e})", be.name());
                    Ok(be)
                }
            }
        }
    }
}
