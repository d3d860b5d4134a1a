//! Reading a task: its TOML, the robot it runs on (`model` and `robot`, or `--robot` on the
//! command line), and the quantities it gives relative to that robot, resolved into numbers
//! before the task is deserialised:
//! - `{ stand = x }`: x times the robot's standing height (m, to 0.1 mm);
//! - `{ weight = x }`: x times the robot's weight m g (N, to 0.1 N);
//! - `{ robot = x }` in a `kp` or `kd` field: x times the robot description's gain; in
//!   `[sim] joint_stop_stiffness` or `joint_stop_damping`: x times its kp or kd (to 4
//!   significant digits), so that a joint stop is as stiff against the robot's actuators on
//!   every robot.
//!
//! So one task file serves every robot, and the task a run directory stores holds the numbers
//! its robot gave.

use std::path::{Path, PathBuf};

use toml::Value;

use crate::model::Model;
use crate::robot::RobotSpec;
use crate::robot::reach::standing_height;
use crate::task::relative::{RobotScales, has_relative, resolve};
use crate::task::{BUILTIN, MAX_SUBSTEPS, Task, TaskError, line_of};
use crate::urdf::load_from_file;

/// The robot a command line puts under a task (`--robot NAME|FILE`, `--urdf FILE`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RobotChoice {
    /// A built-in description's name, a description file (.toml) or a URDF file; None: the
    /// task's own robot (with `urdf`: that URDF under the task's description).
    pub robot: Option<String>,
    /// The URDF a built-in description without one describes.
    pub urdf: Option<PathBuf>,
}

const GRAVITY: f64 = 9.81;

/// Takes `sim.substeps = { at_least = n }` out of the table (leaving n), returning n.
fn take_at_least_substeps(v: &mut Value) -> Result<Option<usize>, String> {
    let Some(sim) = v.get_mut("sim").and_then(Value::as_table_mut) else {
        return Ok(None);
    };
    let Some(Value::Table(t)) = sim.get("substeps") else {
        return Ok(None);
    };
    let n = match (t.len(), t.get("at_least")) {
        (1, Some(Value::Integer(n))) if *n >= 1 => *n as usize,
        _ => {
            return Err(
                "sim.substeps must be a number of substeps or { at_least = N } (N >= 1: enough \
                 substeps for a stable step on the robot, and N at least)"
                    .into(),
            );
        }
    };
    sim.insert("substeps".into(), Value::Integer(n as i64));
    Ok(Some(n))
}

fn absolute(path: &Path) -> String {
    std::path::absolute(path)
        .unwrap_or_else(|_| path.to_path_buf())
        .display()
        .to_string()
}

impl RobotChoice {
    /// The URDF (`"hyq2max"` or an absolute path) and the description the choice names; None
    /// for the URDF where the choice gives none (the task's own), None for the description where
    /// it is a bare URDF (the derived one).
    pub fn resolve(&self) -> Result<(Option<String>, Option<RobotSpec>), String> {
        let urdf = self.urdf.as_deref().map(absolute);
        let Some(robot) = &self.robot else {
            return Ok((urdf, None));
        };
        if robot.ends_with(".urdf") || robot.ends_with(".xml") {
            if urdf.is_some() {
                return Err(format!(
                    "--robot {robot} is a URDF already; --urdf goes with a robot description"
                ));
            }
            return Ok((Some(absolute(Path::new(robot))), None));
        }
        let spec = RobotSpec::load(robot).map_err(|e| e.to_string())?;
        let model = match (urdf, &spec.urdf) {
            (Some(u), _) => u,
            (None, Some(u)) if u == "hyq2max" => u.clone(),
            (None, Some(u)) => absolute(Path::new(u)),
            (None, None) => {
                return Err(format!(
                    "robot '{}' describes a URDF that is not embedded ({}): give its path with \
                     --urdf PATH",
                    spec.name,
                    spec.description.split(';').next().unwrap_or_default()
                ));
            }
        };
        Ok((Some(model), Some(spec)))
    }

    /// The robot the choice names (default: the embedded HyQ2Max), its description applied.
    pub fn load_model(&self) -> Result<Model<f64>, String> {
        let (urdf, spec) = self.resolve()?;
        load_robot(urdf.as_deref().unwrap_or("hyq2max"), spec.as_ref(), None)
    }
}

/// Puts the chosen robot into the task's table: `model` (the URDF) and `robot` (the
/// description's table; removed for a bare URDF).
fn choose_robot(table: &mut toml::Table, choice: &RobotChoice) -> Result<(), String> {
    let (urdf, spec) = choice.resolve()?;
    if let Some(u) = urdf {
        table.insert("model".into(), Value::String(u));
    }
    match spec {
        Some(spec) => {
            table.insert(
                "robot".into(),
                Value::try_from(&spec).map_err(|e| e.to_string())?,
            );
        }
        None if choice.robot.is_some() => {
            table.remove("robot");
        }
        None => {}
    }
    Ok(())
}

/// A `robot = "NAME"` (a built-in, or a file relative to the task's folder) becomes the
/// description's table.
fn expand_robot_name(table: &mut toml::Table, base_dir: Option<&Path>) -> Result<(), String> {
    let Some(Value::String(name)) = table.get("robot") else {
        return Ok(());
    };
    let spec = match RobotSpec::builtin(name) {
        Some(spec) => spec,
        None => {
            let path = base_dir.map_or(PathBuf::from(name), |d| d.join(name));
            RobotSpec::load(&path.display().to_string()).map_err(|e| format!("robot: {e}"))?
        }
    };
    table.insert(
        "robot".into(),
        Value::try_from(&spec).map_err(|e| e.to_string())?,
    );
    Ok(())
}

/// The feet keywords of `feet_on_ground` and `support_feet`: the description's feet in its order
/// (front-left, front-right, hind-left, hind-right).
const FEET_KEYWORDS: &[&str] = &["all", "front", "hind"];

/// Whether a task names a robot's pose or feet by keyword (`scenario.pose = "crouch"`,
/// `feet_on_ground = ["hind"]`).
fn has_robot_keywords(v: &Value) -> bool {
    let pose_keyword = v
        .get("scenario")
        .and_then(|s| s.get("pose"))
        .and_then(Value::as_str)
        .is_some_and(|p| p != "nominal");
    let feet_keyword = ["feet_on_ground", "support_feet"].iter().any(|k| {
        v.get("success")
            .and_then(|s| s.get(k))
            .and_then(Value::as_array)
            .is_some_and(|a| {
                a.iter()
                    .any(|f| f.as_str().is_some_and(|f| FEET_KEYWORDS.contains(&f)))
            })
    });
    pose_keyword || feet_keyword
}

/// Replaces the pose and feet keywords by the description's joint angles and foot links.
fn resolve_keywords(v: &mut Value, spec: &RobotSpec) -> Result<(), String> {
    if let Some(scenario) = v.get_mut("scenario").and_then(Value::as_table_mut)
        && let Some(Value::String(name)) = scenario.get("pose")
        && name != "nominal"
    {
        let pose = spec.poses.get(name).ok_or_else(|| {
            let names: Vec<&str> = spec.poses.keys().map(String::as_str).collect();
            format!(
                "scenario.pose = \"{name}\": robot '{}' has no such pose (its poses: nominal{}{})",
                spec.name,
                if names.is_empty() { "" } else { ", " },
                names.join(", ")
            )
        })?;
        let table: toml::Table = pose
            .iter()
            .map(|(j, q)| (j.clone(), Value::Float(*q)))
            .collect();
        scenario.insert("pose".into(), Value::Table(table));
    }
    if let Some(success) = v.get_mut("success").and_then(Value::as_table_mut) {
        for key in ["feet_on_ground", "support_feet"] {
            let Some(Value::Array(list)) = success.get(key) else {
                continue;
            };
            let mut feet: Vec<Value> = vec![];
            for f in list {
                let links: Vec<&String> = match f.as_str() {
                    Some("all") => spec.feet.iter().collect(),
                    Some(k) if spec.feet.is_empty() && FEET_KEYWORDS.contains(&k) => {
                        return Err(format!(
                            "success.{key}: robot '{}' has no feet (no contact sphere on a link \
                             named *foot*; its collision meshes may not have been found): give \
                             a robot description with feet and [[spheres]] (--robot NAME|FILE)",
                            spec.name
                        ));
                    }
                    Some(k @ ("front" | "hind")) => {
                        if spec.feet.len() != 4 {
                            return Err(format!(
                                "success.{key} = [\"{k}\"]: robot '{}' lists {} feet, and front \
                                 and hind need four (front-left, front-right, hind-left, \
                                 hind-right); name the foot links instead",
                                spec.name,
                                spec.feet.len()
                            ));
                        }
                        let half = if k == "front" { 0..2 } else { 2..4 };
                        spec.feet[half].iter().collect()
                    }
                    _ => {
                        feet.push(f.clone());
                        continue;
                    }
                };
                feet.extend(links.into_iter().map(|l| Value::String(l.clone())));
            }
            success.insert(key.into(), Value::Array(feet));
        }
    }
    Ok(())
}

impl Task {
    /// Parses a task from TOML; errors name the field and line.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, TaskError> {
        Self::from_toml_in(text, origin, None, &RobotChoice::default())
    }

    /// Parses a task from TOML read from `base_dir`, on the robot `choice` names (or the task's
    /// own), with its relative quantities resolved for that robot.
    pub fn from_toml_in(
        text: &str,
        origin: &str,
        base_dir: Option<&Path>,
        choice: &RobotChoice,
    ) -> Result<Self, TaskError> {
        let parse_error = |message: String| TaskError::Parse {
            path: origin.to_string(),
            message,
        };
        let mut value: Value = toml::from_str(text)
            .map_err(|e: toml::de::Error| parse_error(e.to_string().trim_end().to_string()))?;
        let at_least = take_at_least_substeps(&mut value).map_err(parse_error)?;
        let plain = at_least.is_none()
            && *choice == RobotChoice::default()
            && !has_relative(&value, true)
            && !has_robot_keywords(&value)
            && !matches!(value.get("robot"), Some(Value::String(_)));
        let mut task: Task = if plain {
            toml::from_str(text).map_err(|e| parse_error(e.to_string().trim_end().to_string()))?
        } else {
            let table = value
                .as_table_mut()
                .ok_or_else(|| parse_error("a task is a table".into()))?;
            choose_robot(table, choice).map_err(parse_error)?;
            expand_robot_name(table, base_dir).map_err(parse_error)?;
            if has_relative(&value, true) || has_robot_keywords(&value) {
                let (scales, spec) = scales_of(&value, base_dir, origin)?;
                resolve_keywords(&mut value, &spec).map_err(parse_error)?;
                resolve(&mut value, "", "", &scales).map_err(parse_error)?;
            }
            value.try_into().map_err(|e: toml::de::Error| {
                // The table has no lines: name the line of the first field the message quotes.
                let message = e.to_string().trim_end().to_string();
                let key = message.split('`').nth(1).unwrap_or("");
                let table = message
                    .rsplit_once("in `")
                    .and_then(|(_, t)| t.split('`').next())
                    .unwrap_or("");
                match line_of(text, &format!("{table}.{key}")) {
                    Some(line) => parse_error(format!("line {line}: {message}")),
                    None => parse_error(message),
                }
            })?
        };
        task.base_dir = base_dir.map(Path::to_path_buf);
        if let Some(n) = at_least {
            task.sim.substeps = n;
            let model = task.load_model()?;
            let limit = crate::task::step_check::task_step_limit(&task, &model);
            // Enough substeps for the largest stable step (`robot::stability`), n at least.
            let needed = (task.sim.dt / limit.step).ceil();
            if needed.is_finite() && needed <= MAX_SUBSTEPS as f64 {
                task.sim.substeps = n.max(needed as usize);
            }
        }
        task.validate().map_err(|e| match e {
            // Name the line of the field the message starts with.
            TaskError::Invalid { message, .. } => {
                let field = message.split_whitespace().next().unwrap_or("");
                match line_of(text, field) {
                    Some(line) => parse_error(format!("line {line}: {message}")),
                    None => parse_error(message),
                }
            }
            other => other,
        })?;
        Ok(task)
    }

    /// A built-in task by name, or a task file by path.
    pub fn load(name_or_path: &str) -> Result<Self, TaskError> {
        Self::load_on(name_or_path, &RobotChoice::default())
    }

    /// [`Task::load`] on the robot `choice` names.
    pub fn load_on(name_or_path: &str, choice: &RobotChoice) -> Result<Self, TaskError> {
        if let Some((_, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
            return Self::from_toml_in(
                text,
                &format!("built-in task '{name_or_path}'"),
                None,
                choice,
            );
        }
        let path = Path::new(name_or_path);
        if !path.exists() {
            return Err(TaskError::Unknown(name_or_path.to_string()));
        }
        let text = std::fs::read_to_string(path).map_err(|source| TaskError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_in(&text, &path.display().to_string(), path.parent(), choice)
    }

    /// The task's robot: the URDF at `model` (`"hyq2max"`: the embedded one; a path: relative
    /// to the task file's folder) under the task's robot description.
    pub fn load_model(&self) -> Result<Model<f64>, TaskError> {
        load_robot(&self.model, self.robot.as_ref(), self.base_dir.as_deref())
            .map_err(|e| self.invalid(e))
    }

    /// The task as TOML (what a run directory stores).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a task serialises")
    }

    pub(super) fn invalid(&self, message: impl Into<String>) -> TaskError {
        TaskError::Invalid {
            task: self.name.clone(),
            message: message.into(),
        }
    }
}

/// The URDF `model` (relative to `base_dir`) under the description `robot`.
fn load_robot(
    model: &str,
    robot: Option<&RobotSpec>,
    base_dir: Option<&Path>,
) -> Result<Model<f64>, String> {
    let mut m = if model == "hyq2max" {
        Model::hyq2max()
    } else {
        let path = base_dir.map_or(PathBuf::from(model), |d| d.join(model));
        load_from_file(&path).map_err(|e| format!("model: {e}"))?
    };
    if let Some(spec) = robot {
        spec.apply(&mut m).map_err(|e| e.to_string())?;
    }
    Ok(m)
}

/// The robot's scales and description, from the task table's `model` and `robot`.
fn scales_of(
    value: &Value,
    base_dir: Option<&Path>,
    origin: &str,
) -> Result<(RobotScales, RobotSpec), TaskError> {
    let parse_error = |message: String| TaskError::Parse {
        path: origin.to_string(),
        message,
    };
    let model = value
        .get("model")
        .and_then(Value::as_str)
        .ok_or_else(|| parse_error("model must name the robot's URDF (or \"hyq2max\")".into()))?;
    let robot: Option<RobotSpec> = match value.get("robot") {
        Some(v) => Some(
            v.clone()
                .try_into()
                .map_err(|e: toml::de::Error| parse_error(format!("robot: {e}")))?,
        ),
        None => None,
    };
    let m = load_robot(model, robot.as_ref(), base_dir).map_err(parse_error)?;
    let spec = match robot {
        Some(spec) => spec,
        None if model == "hyq2max" => RobotSpec::builtin("hyq2max").expect("built in"),
        None => RobotSpec::derived(&m),
    };
    let scales = RobotScales {
        stand: standing_height(&m),
        weight: m.total_mass() * GRAVITY,
        kp: m.gains.kp,
        kd: m.gains.kd,
    };
    Ok((scales, spec))
}
