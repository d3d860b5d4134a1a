//! The immutable robot model: loaded once (by [`crate::urdf`]), shared by every rollout, packed
//! once for the GPU (`gpu::layout::model_buffer`).
//!
//! Bodies are stored parent-before-child (`body_parent[i] < i`); body 0 is the floating base.
//! Every other body hangs on exactly one revolute (or continuous) joint, so joint `j` moves body
//! `j + 1` and `nq == nbody - 1`. Fixed joints are merged into their parent when the model is built.

pub mod shapes;

use crate::spatial::{Mat3, Mat3Ext, Real, RigidInertia, Transform, Vec3, Vec3Ext};

pub use shapes::{CollisionSphere, Shape, VisualShape};

/// The kind of a movable joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Continuous,
}

/// One actuated degree of freedom.
#[derive(Clone, Debug, PartialEq)]
pub struct JointInfo {
    pub name: String,
    pub kind: JointKind,
    /// Position limits in rad (`-inf`/`+inf` for continuous joints).
    pub lower: f64,
    pub upper: f64,
    /// Torque limit in N m (`+inf` where the URDF gives none).
    pub effort: f64,
    /// Velocity limit in rad/s (`+inf` where the URDF gives none).
    pub velocity: f64,
    /// Viscous damping in N m s/rad.
    pub damping: f64,
}

/// Two joints whose policies mirror each other: `q_right = sign * q_left`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MirrorPair {
    pub left: usize,
    pub right: usize,
    /// +1 or -1.
    pub sign: f64,
}

/// PD gains shared by every joint.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdGains {
    /// N m/rad
    pub kp: f64,
    /// N m s/rad
    pub kd: f64,
}

impl PdGains {
    /// 5 N m/rad per N m of the weakest joint's effort limit and kd = kp/60 (HyQ2Max's 600 and
    /// 10 on its 120 N m HAA); 600 and 10 where no joint has a finite limit.
    pub fn from_effort<T: Real>(model: &Model<T>) -> Self {
        let weakest = model
            .joints
            .iter()
            .map(|j| j.effort)
            .filter(|e| e.is_finite())
            .fold(f64::INFINITY, f64::min);
        let kp = if weakest.is_finite() {
            5.0 * weakest
        } else {
            600.0
        };
        Self { kp, kd: kp / 60.0 }
    }
}

/// A named frame rigidly attached to a body (every URDF link, merged ones included).
#[derive(Clone, Debug, PartialEq)]
pub struct Frame<T: Real> {
    pub name: String,
    pub body: usize,
    pub x_body_from_frame: Transform<T>,
}

/// The robot: kinematic tree, inertias, joint data and shapes.
#[derive(Clone, Debug)]
pub struct Model<T: Real> {
    pub name: String,
    /// Name of the URDF link each body was built from. `[nbody]`
    pub body_name: Vec<String>,
    /// Parent body; `body_parent[0] == 0` for the floating base. `[nbody]`
    pub body_parent: Vec<usize>,
    /// Transform from the parent body's frame to this body's joint frame at q = 0. `[nbody]`
    pub body_x_parent_from_joint: Vec<Transform<T>>,
    /// Unit joint axis in the body frame (unused for the base). `[nbody]`
    pub body_axis: Vec<Vec3<T>>,
    /// Mass, COM and inertia in the body frame, merged links included. `[nbody]`
    pub body_inertia: Vec<RigidInertia<T>>,
    /// Rotational inertia about the body-frame origin (cached from `body_inertia`). `[nbody]`
    pub body_inertia_origin: Vec<Mat3<T>>,
    /// Actuated joints; joint `j` moves body `j + 1`. `[nq]`
    pub joints: Vec<JointInfo>,
    /// Every URDF link as a frame on its body.
    pub frames: Vec<Frame<T>>,
    /// Collision spheres.
    pub spheres: Vec<CollisionSphere<T>>,
    /// Visual primitives (for replay).
    pub visuals: Vec<VisualShape>,
    /// What was skipped or approximated while loading (mesh collision shapes, for instance).
    pub warnings: Vec<String>,
    /// The robot description applied (`crate::robot`): its name.
    pub description: String,
    /// Nominal (standing) joint angles, rad. `[nq]`
    pub nominal_pose: Vec<f64>,
    /// Left/right joint pairs of the mirrored policy map (empty: the robot has none).
    pub mirror_pairs: Vec<MirrorPair>,
    /// Default PD gains.
    pub gains: PdGains,
}

impl<T: Real> Model<T> {
    /// Number of bodies, the floating base included.
    pub fn nbody(&self) -> usize {
        self.body_parent.len()
    }
    /// Number of actuated joints.
    pub fn nq(&self) -> usize {
        self.joints.len()
    }
    /// Total mass in kg.
    pub fn total_mass(&self) -> T {
        self.body_inertia
            .iter()
            .fold(T::zero(), |acc, b| acc + b.mass)
    }
    /// Index of the joint with this URDF name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }
    /// The frame with this URDF link name.
    pub fn frame(&self, name: &str) -> Option<&Frame<T>> {
        self.frames.iter().find(|f| f.name == name)
    }
    /// The same model in another scalar type.
    pub fn cast<U: Real>(&self) -> Model<U> {
        Model {
            name: self.name.clone(),
            body_name: self.body_name.clone(),
            body_parent: self.body_parent.clone(),
            body_x_parent_from_joint: self
                .body_x_parent_from_joint
                .iter()
                .map(|x| x.cast())
                .collect(),
            body_axis: self.body_axis.iter().map(|a| a.cast_to()).collect(),
            body_inertia: self.body_inertia.iter().map(|i| i.cast()).collect(),
            body_inertia_origin: self
                .body_inertia_origin
                .iter()
                .map(|i| i.cast_to())
                .collect(),
            joints: self.joints.clone(),
            frames: self
                .frames
                .iter()
                .map(|f| Frame {
                    name: f.name.clone(),
                    body: f.body,
                    x_body_from_frame: f.x_body_from_frame.cast(),
                })
                .collect(),
            spheres: self.spheres.iter().map(|s| s.cast()).collect(),
            visuals: self.visuals.clone(),
            warnings: self.warnings.clone(),
            description: self.description.clone(),
            nominal_pose: self.nominal_pose.clone(),
            mirror_pairs: self.mirror_pairs.clone(),
            gains: self.gains,
        }
    }
    /// Indices of the foot contact spheres: one per foot link of the robot description (its
    /// lowest sphere in the nominal pose), in the order of the spheres.
    pub fn foot_spheres(&self) -> Vec<usize> {
        self.spheres
            .iter()
            .enumerate()
            .filter(|(_, s)| s.is_foot)
            .map(|(i, _)| i)
            .collect()
    }
}

const CONTACT_ADVICE: &str = "give it sphere, box or cylinder <collision> shapes, collision meshes whose files are found (--package-path), or spheres in a robot description";

impl<T: Real> Model<T> {
    /// Warns when nothing of the robot, none of its feet or not its trunk can touch the ground
    /// (replacing the warnings of an earlier call: a description may add spheres and feet).
    pub fn refresh_contact_warnings(&mut self) {
        let model = self;
        model.warnings.retain(|w| !w.ends_with(CONTACT_ADVICE));
        let advice = CONTACT_ADVICE;
        if model.spheres.is_empty() {
            model.warnings.push(format!(
                "the robot has no contact spheres: nothing of it touches the ground, it falls through; {advice}"
            ));
            return;
        }
        if model.foot_spheres().is_empty() {
            model.warnings.push(format!(
                "no contact sphere is a foot (none on a link named *foot*, and no robot description names the feet): tasks need feet on the ground; {advice}"
            ));
        }
        if !model.spheres.iter().any(|s| s.body == 0) {
            model.warnings.push(format!(
                "the trunk (the root link) has no contact sphere: a fall onto it goes through the ground; {advice}"
            ));
        }
    }
}
