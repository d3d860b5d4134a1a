//! The URDF loader's checks on what it reads: finite numbers of sane magnitude, physically valid
//! inertias, names an HTML page and a CSV can carry. Each error names the element and field.

use crate::error::ModelError;
use crate::model::Model;

/// The largest magnitude a URDF number may have, by field, in SI units: past these no quadruped
/// is described, the f32 physics loses all precision (or overflows), and the cause is a unit or a
/// typo (MuJoCo's compiler makes similar checks).
fn max_magnitude(field: &str) -> f64 {
    match field {
        // m (and rad for an origin's rpy; a mesh's scale)
        "origin" | "geometry" => 1e3,
        // kg
        "mass" => 1e5,
        // kg m^2
        "inertia" => 1e5,
        // N m s/rad, N m
        "dynamics" => 1e6,
        // rad: far beyond any joint, but some URDFs write "no limit" as 1e16
        "limit" => 1e30,
        _ => 1e6,
    }
}

pub(super) fn check_finite(element: &str, field: &str, values: &[f64]) -> Result<(), ModelError> {
    if !values.iter().all(|v| v.is_finite()) {
        return Err(ModelError::NonFinite {
            element: element.to_string(),
            field: field.to_string(),
        });
    }
    let max = max_magnitude(field);
    match values.iter().find(|v| v.abs() > max) {
        Some(&value) => Err(ModelError::Implausible {
            element: element.to_string(),
            field: field.to_string(),
            value,
            max,
        }),
        None => Ok(()),
    }
}

pub(super) fn pose_values(p: &urdf_rs::Pose) -> Vec<f64> {
    p.xyz.0.iter().chain(p.rpy.0.iter()).cloned().collect()
}

/// Checks a link's inertial: finite, non-negative mass, physically valid inertia.
/// Checks a link's inertial; returns a warning when its principal moments break the triangle
/// inequality (I1 + I2 >= I3). No rigid body has such an inertia and MuJoCo's compiler refuses
/// it, but shipped URDFs carry them (ANYmal C's front depth camera by 6.9e-4 kg m^2, ANYmal B's
/// base placeholder by 3e-6): refusing would turn those robots away, so the loader says which link
/// and by how much, and keeps it.
pub(super) fn check_inertial(link: &urdf_rs::Link) -> Result<Option<String>, ModelError> {
    let el = format!("link '{}' <inertial>", link.name);
    let i = &link.inertial;
    check_finite(&el, "origin", &pose_values(&i.origin))?;
    check_finite(&el, "mass", &[i.mass.value])?;
    let t = &i.inertia;
    check_finite(&el, "inertia", &[t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz])?;
    if i.mass.value < 0.0 {
        return Err(ModelError::NegativeMass {
            link: link.name.clone(),
            mass: i.mass.value,
        });
    }
    let m = nalgebra::Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let eig = m.symmetric_eigen().eigenvalues;
    let mut e = [eig[0], eig[1], eig[2]];
    e.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    // Rotational inertia must be positive semi-definite; whether a body needs a positive-definite
    // one depends on what it carries, which the joint-space check after building decides.
    let tol = 1e-9 * e[2].abs() + 1e-12;
    if e[0] < -tol {
        return Err(ModelError::InertiaNotPositiveDefinite {
            link: link.name.clone(),
            moments: e,
        });
    }
    // A rigid body's principal moments obey the triangle inequality (I1 + I2 >= I3): MuJoCo's
    // compiler refuses inertias that do not, and no mass distribution has them.
    let violation = e[2] - (e[0] + e[1]);
    if violation > tol {
        return Ok(Some(format!(
            "link '{}' has principal moments of inertia {e:?} that break the triangle inequality by {violation:.1e} kg m^2 (no rigid body has them; MuJoCo's compiler refuses them): check its ixx, iyy, izz",
            link.name
        )));
    }
    Ok(None)
}

/// A name must be printable: not empty, no control characters (newlines, tabs, escapes). Anything
/// else is accepted and written safely wherever names go (CSV quoting, HTML as text).
pub(super) fn check_name(element: &str, name: &str) -> Result<(), ModelError> {
    if name.is_empty() {
        return Err(ModelError::BadName {
            element: element.to_string(),
            name: name.to_string(),
            why: "it is empty",
        });
    }
    if name.chars().any(char::is_control) {
        return Err(ModelError::BadName {
            element: element.to_string(),
            name: name.escape_debug().to_string(),
            why: "it has a control character (a newline, tab or escape)",
        });
    }
    Ok(())
}

/// Every joint must move something with inertia about its axis, and the floating base with
/// everything attached must have mass: otherwise the articulated-body algorithm divides by zero.
pub(super) fn check_dynamically_valid(model: &Model<f64>) -> Result<(), ModelError> {
    let base = &model.body_inertia[0];
    if model.total_mass() <= 0.0 {
        return Err(ModelError::MasslessRobot(model.body_name[0].clone()));
    }
    let d = crate::dynamics::aba::joint_space_inertias(model);
    for (j, &dj) in d.iter().enumerate() {
        let scale = model.total_mass() * 1e-12;
        if dj.is_nan() || dj <= scale {
            let body = j + 1;
            return Err(ModelError::MasslessSubtree {
                joint: model.joints[j].name.clone(),
                link: model.body_name[body].clone(),
            });
        }
    }
    // The base's articulated inertia must be invertible.
    if !crate::dynamics::aba::base_articulated_inertia_is_invertible(model) {
        return Err(ModelError::MasslessRobot(format!(
            "{} (its own mass is {} kg)",
            model.body_name[0], base.mass
        )));
    }
    Ok(())
}
