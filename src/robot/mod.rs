//! Robot descriptions: what a URDF does not say about a quadruped and a task needs. The nominal
//! (standing) pose, which links are feet, which joints mirror which (with a sign), default PD
//! gains, an effort limit where the URDF's are placeholders, and contact spheres where its
//! collisions are meshes. Built-in descriptions live in `src/robot/builtin/*.toml`; a description
//! file has the same fields, and a task may hold one inline as `[robot]`.
//!
//! A description is applied to the model loaded from its URDF ([`RobotSpec::apply`]) and
//! validated there: every joint and link it names must exist (the error lists the valid names),
//! and a mirror table must pair every joint.

pub mod reach;
pub mod stability;

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::dynamics::kinematics::fwd_position;
use crate::dynamics::{Data, State};
use crate::model::{CollisionSphere, MirrorPair, Model, PdGains};
use crate::sim::sphere_bottoms;
use crate::spatial::{Quat, Vec3, Vec3Ext};

/// The built-in descriptions: (name, TOML text).
pub const BUILTIN: &[(&str, &str)] = &[
    ("hyq2max", include_str!("builtin/hyq2max.toml")),
    ("hyq", include_str!("builtin/hyq.toml")),
    ("anymal_c", include_str!("builtin/anymal_c.toml")),
    ("solo12", include_str!("builtin/solo12.toml")),
];

/// Errors in a robot description.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error(
        "unknown robot '{0}': give a built-in description ({list}), a description file (.toml) or a URDF file",
        list = builtin_names()
    )]
    Unknown(String),
    #[error("cannot read robot description {path}")]
    Read {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error("robot description {origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("robot description '{robot}': {message}")]
    Invalid { robot: String, message: String },
}

fn builtin_names() -> String {
    BUILTIN
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

/// A contact sphere the description adds to a link (where the URDF's collisions are meshes or
/// missing).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereSpec {
    pub link: String,
    /// Centre in the link's frame, m.
    pub center: [f64; 3],
    /// m
    pub radius: f64,
}

/// A robot description (a built-in, a file, or a task's `[robot]` table).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// The URDF it describes: `"hyq2max"` (embedded) or a path relative to the description file.
    /// Built-in descriptions of robots that are not embedded leave it out: the URDF is given
    /// with `--urdf` (or the task's `model`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub urdf: Option<String>,
    /// The foot links. A foot's contact is its lowest sphere in the nominal pose.
    pub feet: Vec<String>,
    /// Nominal (standing) joint angles, rad; every joint.
    pub pose: BTreeMap<String, f64>,
    /// Other named poses (joint angles, rad; every joint) that tasks start from by name
    /// (`scenario.pose = "crouch"`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub poses: BTreeMap<String, BTreeMap<String, f64>>,
    /// Left joint = right joint it mirrors (`"-NAME"`: with a sign flip, q_right = -q_left);
    /// every joint once, or empty (no mirrored map).
    #[serde(default)]
    pub mirror: BTreeMap<String, String>,
    /// Default PD gains; left out: 5 N m/rad per N m of the weakest joint's effort, kd = kp/60
    /// (HyQ2Max's 600 and 10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gains: Option<PdGains>,
    /// Every joint's effort limit, N m, in place of the URDF's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effort_limit: Option<f64>,
    /// Joint position limits `[lower, upper]`, rad, in place of the URDF's for the joints named
    /// (where its limits are placeholders: Solo12's say +-10 rad, a knee folding through itself).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub limits: BTreeMap<String, [f64; 2]>,
    /// Contact spheres added to the URDF's.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub spheres: Vec<SphereSpec>,
    /// Whether the URDF's collision meshes become contact spheres where their files are found
    /// (default); false: only its primitives and `spheres` touch (a description whose spheres
    /// stand in for the meshes, so that it works the same with the mesh files and without).
    #[serde(default = "yes", skip_serializing_if = "is_yes")]
    pub collision_meshes: bool,
}

fn yes() -> bool {
    true
}

fn is_yes(b: &bool) -> bool {
    *b
}

impl RobotSpec {
    /// Parses a description; errors name the field.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, RobotError> {
        toml::from_str(text).map_err(|e| RobotError::Parse {
            origin: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
        })
    }

    /// A built-in description by name.
    pub fn builtin(name: &str) -> Option<Self> {
        BUILTIN.iter().find(|(n, _)| *n == name).map(|(n, text)| {
            Self::from_toml(text, &format!("built-in robot '{n}'"))
                .expect("built-in descriptions parse")
        })
    }

    /// A built-in description by name, or a description file by path (its `urdf` made relative
    /// to where the file is no longer: resolved against the file's folder).
    pub fn load(name_or_path: &str) -> Result<Self, RobotError> {
        if let Some(spec) = Self::builtin(name_or_path) {
            return Ok(spec);
        }
        let path = Path::new(name_or_path);
        if !path.is_file() {
            return Err(RobotError::Unknown(name_or_path.to_string()));
        }
        let text = std::fs::read_to_string(path).map_err(|source| RobotError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let mut spec = Self::from_toml(&text, &path.display().to_string())?;
        if let Some(urdf) = &spec.urdf
            && urdf != "hyq2max"
        {
            let dir = path.parent().unwrap_or(Path::new(""));
            spec.urdf = Some(dir.join(urdf).display().to_string());
        }
        Ok(spec)
    }

    /// The description a URDF without one gets: feet are the links named `*foot*` that have
    /// contact spheres, the pose is HyQ's naming convention's (`lf_/rf_/lh_/rh_` +
    /// `haa/hfe/kfe`, HyQ2Max's angles) or 0 clamped into the limits, and the mirror table pairs
    /// `l*`/`r*` leg prefixes (sign +1) where it pairs every joint.
    pub fn derived(model: &Model<f64>) -> Self {
        let mut feet: Vec<String> = vec![];
        for s in &model.spheres {
            if s.link.to_lowercase().contains("foot") && !feet.contains(&s.link) {
                feet.push(s.link.clone());
            }
        }
        // Front-left, front-right, hind-left, hind-right, as tasks' "front" and "hind" read them:
        // by where each foot's frame is at q = 0 (x forward, y left).
        let mut data = Data::new(model, 1);
        fwd_position(model, &State::new(model, 1), &mut data);
        let at = |link: &String| {
            let f = model.frame(link).expect("a sphere's link is a frame");
            data.x_world_from_body[f.body].point(f.x_body_from_frame.pos)
        };
        if feet.len() == 4 {
            let mid_x = feet.iter().map(|f| at(f).x).sum::<f64>() / 4.0;
            feet.sort_by_key(|f| {
                let p = at(f);
                (p.x < mid_x, p.y < 0.0)
            });
        }
        let pose = model
            .joints
            .iter()
            .map(|j| {
                (
                    j.name.clone(),
                    hyq_convention_angle(&j.name).clamp(j.lower, j.upper),
                )
            })
            .collect();
        let mut mirror = BTreeMap::new();
        let mut paired = vec![false; model.nq()];
        for (j, joint) in model.joints.iter().enumerate() {
            let n = joint.name.to_lowercase();
            if paired[j] || !n.starts_with('l') {
                continue;
            }
            let Some(partner) = mirror_name(&n) else {
                continue;
            };
            if let Some(k) = model
                .joints
                .iter()
                .position(|o| o.name.to_lowercase() == partner)
                && !paired[k]
            {
                paired[j] = true;
                paired[k] = true;
                mirror.insert(joint.name.clone(), model.joints[k].name.clone());
            }
        }
        if paired.iter().any(|p| !p) {
            mirror.clear();
        }
        Self {
            name: model.name.clone(),
            description: String::new(),
            urdf: None,
            feet,
            pose,
            poses: BTreeMap::new(),
            mirror,
            gains: None,
            effort_limit: None,
            limits: BTreeMap::new(),
            spheres: vec![],
            collision_meshes: true,
        }
    }

    fn invalid(&self, message: impl Into<String>) -> RobotError {
        RobotError::Invalid {
            robot: self.name.clone(),
            message: message.into(),
        }
    }

    fn joint(&self, model: &Model<f64>, field: &str, name: &str) -> Result<usize, RobotError> {
        model.joint_index(name).ok_or_else(|| {
            let names: Vec<&str> = model.joints.iter().map(|j| j.name.as_str()).collect();
            self.invalid(format!(
                "{field} names joint '{name}', which the URDF does not have{}; its joints: {}",
                case_note(name, &names),
                names.join(", ")
            ))
        })
    }

    fn link(&self, model: &Model<f64>, field: &str, name: &str) -> Result<usize, RobotError> {
        model
            .frames
            .iter()
            .position(|f| f.name == name)
            .ok_or_else(|| {
                let names: Vec<&str> = model.frames.iter().map(|f| f.name.as_str()).collect();
                self.invalid(format!(
                    "{field} names link '{name}', which the URDF does not have{}; its links: {}",
                    case_note(name, &names),
                    names.join(", ")
                ))
            })
    }

    /// A pose's angles in joint order: every joint, within its limits.
    fn angles(
        &self,
        model: &Model<f64>,
        field: &str,
        angles: &BTreeMap<String, f64>,
    ) -> Result<Vec<f64>, RobotError> {
        let mut pose = vec![f64::NAN; model.nq()];
        for (name, &angle) in angles {
            let j = self.joint(model, field, name)?;
            let joint = &model.joints[j];
            if !(angle.is_finite() && angle >= joint.lower && angle <= joint.upper) {
                return Err(self.invalid(format!(
                    "{field}.{name} = {angle} rad is outside the joint's limits [{}, {}]",
                    joint.lower, joint.upper
                )));
            }
            pose[j] = angle;
        }
        if let Some(j) = pose.iter().position(|p| p.is_nan()) {
            return Err(self.invalid(format!(
                "{field} has no angle for joint '{}': give every joint's angle",
                model.joints[j].name
            )));
        }
        Ok(pose)
    }

    /// Applies the description to the model loaded from its URDF: effort and position limits,
    /// added spheres, nominal pose, foot contacts, mirror pairs and gains.
    pub fn apply(&self, model: &mut Model<f64>) -> Result<(), RobotError> {
        if let Some(effort) = self.effort_limit {
            if !(effort.is_finite() && effort > 0.0 && effort <= 1e6) {
                return Err(self.invalid(format!(
                    "effort_limit must be in (0, 1e6] N m, got {effort}"
                )));
            }
            for j in &mut model.joints {
                j.effort = effort;
            }
        }
        for (name, &[lower, upper]) in &self.limits {
            let j = self.joint(model, "limits", name)?;
            if !(lower.is_finite()
                && upper.is_finite()
                && lower < upper
                && lower.abs().max(upper.abs()) <= 100.0)
            {
                return Err(self.invalid(format!(
                    "limits.{name} = [{lower}, {upper}]: give [lower, upper] in rad with lower < upper, within +-100"
                )));
            }
            let joint = &mut model.joints[j];
            joint.lower = lower;
            joint.upper = upper;
            joint.kind = crate::model::JointKind::Revolute;
        }
        if !self.collision_meshes {
            model.spheres.retain(|s| !s.from_mesh);
            model
                .warnings
                .retain(|w| !w.contains(crate::model::shapes::MESH_SKIPPED));
        }
        for (i, s) in self.spheres.iter().enumerate() {
            let field = format!("spheres[{i}].link");
            let frame = &model.frames[self.link(model, &field, &s.link)?];
            if !(s.radius.is_finite() && s.radius > 0.0 && s.radius <= 10.0)
                || s.center.iter().any(|c| !c.is_finite() || c.abs() > 1e3)
            {
                return Err(self.invalid(format!(
                    "spheres[{i}] needs a radius in (0, 10] m and a finite centre within 1 km"
                )));
            }
            let sphere = CollisionSphere {
                body: frame.body,
                center: frame.x_body_from_frame.point(Vec3::from_f64(s.center)),
                radius: s.radius,
                link: s.link.clone(),
                is_foot: false,
                from_mesh: false,
            };
            model.spheres.push(sphere);
        }
        model.nominal_pose = self.angles(model, "pose", &self.pose)?;
        for (name, pose) in &self.poses {
            self.angles(model, &format!("poses.{name}"), pose)?;
        }
        // The feet: each link's lowest sphere in the nominal pose is its contact.
        for s in &mut model.spheres {
            s.is_foot = false;
        }
        let heights = sphere_bottoms(model, &model.nominal_pose, Quat::identity());
        for (i, foot) in self.feet.iter().enumerate() {
            self.link(model, &format!("feet[{i}]"), foot)?;
            let lowest = (0..model.spheres.len())
                .filter(|&s| &model.spheres[s].link == foot)
                .min_by(|&a, &b| heights[a].total_cmp(&heights[b]))
                .ok_or_else(|| {
                    self.invalid(format!(
                        "feet[{i}]: link '{foot}' has no contact sphere (its collisions may be \
                         meshes whose files were not found): add one in the description's [[spheres]]"
                    ))
                })?;
            model.spheres[lowest].is_foot = true;
        }
        // The mirror pairs: every joint once.
        let mut pairs = vec![];
        let mut seen = vec![false; model.nq()];
        for (left, right) in &self.mirror {
            let (sign, right_name) = match right.strip_prefix('-') {
                Some(r) => (-1.0, r),
                None => (1.0, right.as_str()),
            };
            let l = self.joint(model, "mirror", left)?;
            let r = self.joint(model, &format!("mirror.{left}"), right_name)?;
            for j in [l, r] {
                if seen[j] || l == r {
                    return Err(self.invalid(format!(
                        "mirror names joint '{}' twice: pair every joint with one partner",
                        model.joints[j].name
                    )));
                }
                seen[j] = true;
            }
            pairs.push(MirrorPair {
                left: l,
                right: r,
                sign,
            });
        }
        if !pairs.is_empty()
            && let Some(j) = seen.iter().position(|s| !s)
        {
            return Err(self.invalid(format!(
                "mirror has no partner for joint '{}': pair every joint (a joint on the body's \
                 midline is its own partner only in an independent map), or leave mirror out",
                model.joints[j].name
            )));
        }
        model.mirror_pairs = pairs;
        model.gains = match self.gains {
            Some(g) => {
                if !(g.kp.is_finite() && g.kp > 0.0 && g.kd.is_finite() && g.kd >= 0.0) {
                    return Err(self.invalid("gains need kp > 0 and kd >= 0"));
                }
                g
            }
            None => PdGains::from_effort(model),
        };
        model.description = self.name.clone();
        model.refresh_contact_warnings();
        Ok(())
    }
}

/// " (names are case-sensitive: 'Lf_Haa' is there)" when a name differs only in case.
fn case_note(name: &str, names: &[&str]) -> String {
    match names
        .iter()
        .find(|n| n.to_lowercase() == name.to_lowercase())
    {
        Some(n) => format!(" (names are case-sensitive: '{n}' is there)"),
        None => String::new(),
    }
}

/// HyQ2Max's standing angle for a joint named by HyQ's convention, 0 otherwise.
fn hyq_convention_angle(name: &str) -> f64 {
    let n = name.to_lowercase();
    let front = n.starts_with("lf") || n.starts_with("rf");
    let hind = n.starts_with("lh") || n.starts_with("rh");
    let s = if front {
        1.0
    } else if hind {
        -1.0
    } else {
        return 0.0;
    };
    if n.contains("haa") {
        -0.075
    } else if n.contains("hfe") {
        0.63 * s
    } else if n.contains("kfe") {
        -1.32 * s
    } else {
        0.0
    }
}

/// `lf_x` -> `rf_x`, `lh_x` -> `rh_x` (lower case); `None` for names without a leg prefix.
fn mirror_name(n: &str) -> Option<String> {
    let rest = n.strip_prefix('l')?;
    (n.starts_with("lf") || n.starts_with("lh")).then(|| format!("r{rest}"))
}
