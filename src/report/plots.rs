//! `hyq-gpu plot`: PNG and SVG figures of a run or a simulation (plotters).
//!
//! - `trunk`: trunk position and roll/pitch/yaw over time, the goal marked;
//! - `policy`: each joint's policy f_j(t) with its kernel weights at the kernel centres;
//! - `torques`: joint torques against their limits;
//! - `contacts`: normal contact force per foot;
//! - `convergence`: CMA-ES best and median cost, sigma and axis ratio against rollouts;
//! - `robustness`: success on held-out worlds against each randomised parameter (a run with a
//!   `robustness.json`).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

mod figures;
mod robustness;

use figures::{Contacts, Convergence, Grid, GridKind, Trunk};

use crate::model::Model;
use crate::report::{ReportError, Table};
use crate::run::{BestFile, load_run_task};
use crate::task::GoalSpec;

/// What the figures are drawn from.
pub struct PlotData {
    pub title: String,
    pub trajectory: Table,
    pub joint_names: Vec<String>,
    /// Torque limit of each joint, N m.
    pub effort: Vec<f64>,
    pub goal: Option<GoalSpec>,
    /// When the policy starts in the trajectory's time, s.
    pub policy_start: f64,
    pub best: Option<BestFile>,
    pub generations: Option<Table>,
    pub robustness: Option<crate::run::RobustnessReport>,
}

impl PlotData {
    /// Reads a run directory, or a trajectory CSV written by `simulate` (or `replay`).
    pub fn load(path: &Path) -> Result<Self, ReportError> {
        if !path.exists() {
            return Err(ReportError::Missing(path.to_path_buf()));
        }
        if path.is_dir() {
            let task = load_run_task(path)?;
            let problem = crate::task::problem::Problem::new(&task)?;
            let best = crate::run::load_best_checked(path, &problem)?;
            let trajectory = Table::read(&path.join("best_trajectory.csv"))?;
            let generations = Table::read(&path.join("generations.csv")).ok();
            let report = path.join("robustness.json");
            let robustness = if report.is_file() {
                Some(crate::run::robustness::load_report(&report)?)
            } else {
                None
            };
            let model = problem.system.model;
            let policy_start = task.scenario.phases.iter().map(|p| p.duration).sum();
            Ok(Self {
                title: format!("{} (cost {:.3})", task.name, best.cost),
                trajectory,
                joint_names: best.joint_names.clone(),
                effort: model.joints.iter().map(|j| j.effort).collect(),
                goal: Some(task.goal.clone()),
                policy_start,
                best: Some(best),
                generations,
                robustness,
            })
        } else {
            let trajectory = Table::read(path)?;
            let joint_names: Vec<String> = trajectory
                .names
                .iter()
                .filter_map(|n| n.strip_prefix("q_").map(|s| s.to_string()))
                .collect();
            if joint_names.is_empty() || !trajectory.has("base_z") {
                return Err(ReportError::BadCsv {
                    path: path.to_path_buf(),
                    message: "it has no base_z or q_<joint> columns".into(),
                });
            }
            let model = Model::hyq2max();
            let effort = joint_names
                .iter()
                .map(|n| {
                    model
                        .joint_index(n)
                        .map_or(f64::INFINITY, |j| model.joints[j].effort)
                })
                .collect();
            Ok(Self {
                title: path
                    .file_name()
                    .map_or("simulation".into(), |f| f.to_string_lossy().to_string()),
                trajectory,
                joint_names,
                effort,
                goal: None,
                policy_start: 0.0,
                best: None,
                generations: None,
                robustness: None,
            })
        }
    }
}

/// A figure drawable on any plotters backend.
pub(crate) trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

fn render(fig: &impl Figure, stem: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let err = |path: &Path, e: std::io::Error| ReportError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let drawn = |r: Result<(), String>| r.map_err(std::io::Error::other);
    // Each figure is drawn into a temporary file and renamed: a half-drawn one never stands.
    let png = stem.with_extension("png");
    crate::durable::write_with(&png, |tmp, _| {
        let root = BitMapBackend::new(tmp, fig.size()).into_drawing_area();
        drawn(fig.draw(&root))?;
        drawn(root.present().map_err(|e| e.to_string()))
    })
    .map_err(|e| err(&png, e))?;
    let svg = stem.with_extension("svg");
    crate::durable::write_with(&svg, |tmp, _| {
        let root = SVGBackend::new(tmp, fig.size()).into_drawing_area();
        drawn(fig.draw(&root))?;
        drawn(root.present().map_err(|e| e.to_string()))
    })
    .map_err(|e| err(&svg, e))?;
    Ok(vec![png, svg])
}

/// Registers the embedded DejaVu Sans as plotters' "sans-serif" (no system fonts needed).
fn fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Writes every figure that the data allows into `out`; returns the files written.
pub fn plot(data: &PlotData, out: &Path) -> Result<Vec<PathBuf>, ReportError> {
    fonts();
    std::fs::create_dir_all(out).map_err(|e| ReportError::Draw {
        path: out.to_path_buf(),
        message: e.to_string(),
    })?;
    let mut files = vec![];
    files.extend(render(&Trunk(data), &out.join("trunk"))?);
    files.extend(render(
        &Grid {
            d: data,
            what: GridKind::Policy,
        },
        &out.join("policy"),
    )?);
    files.extend(render(
        &Grid {
            d: data,
            what: GridKind::Torques,
        },
        &out.join("torques"),
    )?);
    files.extend(render(&Contacts(data), &out.join("contacts"))?);
    if let Some(r) = &data.robustness {
        files.extend(render(&robustness::Robustness(r), &out.join("robustness"))?);
    }
    if let Some(g) = &data.generations {
        files.extend(render(
            &Convergence(g, &data.title),
            &out.join("convergence"),
        )?);
    }
    Ok(files)
}
