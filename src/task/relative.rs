//! The relative quantities of a task's TOML (`{ stand = x }`, `{ weight = x }`, `{ robot = x }`:
//! `load`'s module documentation lists them) resolved into numbers for a robot.

use toml::Value;

/// What the relative quantities are relative to.
pub(super) struct RobotScales {
    pub stand: f64,
    pub weight: f64,
    pub kp: f64,
    pub kd: f64,
}

/// Whether a value holds a relative quantity anywhere (the `robot` table aside).
pub(super) fn has_relative(v: &Value, top: bool) -> bool {
    match v {
        Value::Table(t) => {
            (t.len() == 1
                && t.keys()
                    .any(|k| matches!(k.as_str(), "stand" | "weight" | "robot")))
                || t.iter()
                    .any(|(k, c)| !(top && k == "robot") && has_relative(c, false))
        }
        Value::Array(a) => a.iter().any(|c| has_relative(c, false)),
        _ => false,
    }
}

/// Replaces every relative quantity under `v` (at `path`, in field `key`) by its number.
pub(super) fn resolve(
    v: &mut Value,
    key: &str,
    path: &str,
    scales: &RobotScales,
) -> Result<(), String> {
    match v {
        Value::Table(t) => {
            if t.len() == 1
                && let Some((k, inner)) = t.iter().next()
                && matches!(k.as_str(), "stand" | "weight" | "robot")
            {
                let x = match inner {
                    Value::Float(x) => *x,
                    Value::Integer(i) => *i as f64,
                    _ => return Err(format!("{path}.{k} must be a number")),
                };
                if !(x.is_finite() && (x >= 0.0 || k == "stand")) {
                    return Err(format!("{path}.{k} must be a finite number >= 0, got {x}"));
                }
                // To 1/per of the unit: an integer over `per` is what the decimal parses to.
                let round = |value: f64, per: f64| (value * per).round() / per;
                *v = Value::Float(match (k.as_str(), key) {
                    ("stand", _) => round(x * scales.stand, 1e4),
                    ("weight", _) => round(x * scales.weight, 10.0),
                    ("robot", "kp") => x * scales.kp,
                    ("robot", "kd") => x * scales.kd,
                    ("robot", "joint_stop_stiffness") => significant(x * scales.kp, 4),
                    ("robot", "joint_stop_damping") => significant(x * scales.kd, 4),
                    _ => {
                        return Err(format!(
                            "{path} = {{ robot = {x} }}: a gain relative to the robot's goes in a \
                             kp, kd, joint_stop_stiffness or joint_stop_damping field only"
                        ));
                    }
                });
                return Ok(());
            }
            for (k, child) in t.iter_mut() {
                if path.is_empty() && k == "robot" {
                    continue;
                }
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                resolve(child, k, &p, scales)?;
            }
        }
        Value::Array(a) => {
            for (i, child) in a.iter_mut().enumerate() {
                resolve(child, key, &format!("{path}[{i}]"), scales)?;
            }
        }
        _ => {}
    }
    Ok(())
}

/// `value` to `digits` significant decimal digits (0 stays 0).
fn significant(value: f64, digits: i32) -> f64 {
    if value == 0.0 || !value.is_finite() {
        return value;
    }
    // Powers of ten below 1e22 are exact, so only one rounding happens either way.
    let exponent = digits - 1 - value.abs().log10().floor() as i32;
    if exponent >= 0 {
        let scale = 10f64.powi(exponent);
        (value * scale).round() / scale
    } else {
        let scale = 10f64.powi(-exponent);
        (value / scale).round() * scale
    }
}
