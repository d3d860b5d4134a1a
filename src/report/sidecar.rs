//! The robot a `simulate` CSV was made with, in files beside it: `NAME.robot.urdf` (a copy of the
//! URDF) and `NAME.robot.toml` (the robot description, naming that copy), so `view` draws the
//! robot that ran. A CSV without them is HyQ2Max's (the embedded default).

use std::path::{Path, PathBuf};

use crate::model::Model;
use crate::report::ReportError;
use crate::run::write_atomic;
use crate::task::RobotChoice;

/// `NAME.robot.urdf` and `NAME.robot.toml` beside `csv`.
fn paths(csv: &Path) -> (PathBuf, PathBuf) {
    let stem = csv
        .file_stem()
        .map_or("simulation".into(), |s| s.to_string_lossy().to_string());
    (
        csv.with_file_name(format!("{stem}.robot.urdf")),
        csv.with_file_name(format!("{stem}.robot.toml")),
    )
}

fn robot_error(csv: &Path, message: String) -> ReportError {
    ReportError::BadCsv {
        path: csv.to_path_buf(),
        message: format!("its robot: {message}"),
    }
}

/// Records the robot `choice` names beside `csv` (and removes an earlier record where the choice
/// is the embedded HyQ2Max).
pub fn write(csv: &Path, choice: &RobotChoice) -> Result<(), ReportError> {
    let (urdf_copy, description) = paths(csv);
    let (urdf, spec) = choice.resolve().map_err(|m| robot_error(csv, m))?;
    let urdf_text = match urdf.as_deref() {
        None | Some("hyq2max") => None,
        Some(path) => Some(
            std::fs::read_to_string(path)
                .map_err(|e| robot_error(csv, format!("cannot read its URDF {path}: {e}")))?,
        ),
    };
    match &urdf_text {
        Some(text) => write_atomic(&urdf_copy, text.as_bytes())?,
        None => {
            let _ = std::fs::remove_file(&urdf_copy);
        }
    }
    match spec {
        Some(mut spec) => {
            spec.urdf = Some(match urdf_text {
                Some(_) => urdf_copy
                    .file_name()
                    .expect("a file name")
                    .to_string_lossy()
                    .to_string(),
                None => "hyq2max".into(),
            });
            let text = toml::to_string(&spec).expect("a description serialises");
            write_atomic(&description, text.as_bytes())?;
        }
        None => {
            let _ = std::fs::remove_file(&description);
        }
    }
    Ok(())
}

/// The robot recorded beside `csv`: its description and URDF, or the URDF alone, or HyQ2Max where
/// nothing is recorded.
pub fn read(csv: &Path) -> Result<Model<f64>, ReportError> {
    let (urdf_copy, description) = paths(csv);
    let robot = if description.exists() {
        description
    } else if urdf_copy.exists() {
        urdf_copy
    } else {
        return Ok(Model::hyq2max());
    };
    RobotChoice {
        robot: Some(robot.display().to_string()),
        urdf: None,
    }
    .load_model()
    .map_err(|m| robot_error(csv, m))
}
