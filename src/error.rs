//! Typed errors of the library. Each message says what is wrong and, where it can, how to fix it.

use std::path::PathBuf;

/// Errors from loading or validating a robot description.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("cannot read URDF file {path}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("the URDF is not valid XML or does not follow the URDF schema: {0}")]
    Xml(String),
    #[error("the URDF has no links; a robot needs at least one <link>")]
    NoLinks,
    #[error(
        "the robot's collision shapes make {count} contact spheres, at most {max} (each is checked against the ground at every physics step): use fewer or simpler <collision> shapes"
    )]
    TooManySpheres { count: usize, max: usize },
    #[error(
        "{element} has the name \"{name}\", which is not allowed: {why}; give it a printable name"
    )]
    BadName {
        element: String,
        name: String,
        why: &'static str,
    },
    #[error("link name '{0}' is used by more than one <link>; link names must be unique")]
    DuplicateLink(String),
    #[error("joint name '{0}' is used by more than one <joint>; joint names must be unique")]
    DuplicateJoint(String),
    #[error("joint '{joint}' names {role} link '{link}', which no <link> defines")]
    UnknownLink {
        joint: String,
        role: &'static str,
        link: String,
    },
    #[error(
        "link '{link}' is the child of both joint '{first}' and joint '{second}'; a URDF must be a tree"
    )]
    TwoParents {
        link: String,
        first: String,
        second: String,
    },
    #[error(
        "the URDF has several root links ({0}); exactly one link may have no parent joint (the floating base)"
    )]
    SeveralRoots(String),
    #[error("the joints form a cycle through link '{0}'; a URDF must be a tree")]
    Cycle(String),
    #[error(
        "joint '{joint}' has type '{kind}', which is not supported inside the tree: use revolute, continuous or fixed joints (the root is the floating base)"
    )]
    UnsupportedJoint { joint: String, kind: String },
    #[error("{element} has a non-finite number in {field}: every number must be finite")]
    NonFinite { element: String, field: String },
    #[error(
        "{element}: {field} holds {value:e}, beyond {max:e} in size, which no quadruped has; check the units (SI: m, kg, kg m^2, N m) or a typo"
    )]
    Implausible {
        element: String,
        field: String,
        value: f64,
        max: f64,
    },
    #[error("link '{link}' has a negative mass ({mass} kg); masses must be zero or positive")]
    NegativeMass { link: String, mass: f64 },
    #[error(
        "link '{link}' has an inertia that is not positive definite: its principal moments are {moments:?} kg m^2 and none may be negative; check the signs of ixx, iyy, izz and the products of inertia"
    )]
    InertiaNotPositiveDefinite { link: String, moments: [f64; 3] },
    #[error(
        "joint '{joint}' has {what} limit {value}: a revolute joint needs a positive <limit {what}=\"...\"> (a missing or zero limit would let its actuator do anything), no limit is negative, and past 1e6 N m (effort) or 1e4 rad/s (velocity) a limit is a unit error"
    )]
    BadLimit {
        joint: String,
        what: &'static str,
        value: f64,
    },
    #[error(
        "joint '{joint}' moves link '{link}' and its descendants, which have no mass or inertia about the joint axis; give the link an <inertial> or make the joint fixed"
    )]
    MasslessSubtree { joint: String, link: String },
    #[error(
        "the floating base '{0}' with everything attached to it has no mass; give the links <inertial> elements"
    )]
    MasslessRobot(String),
    #[error("joint '{joint}' has a zero axis; give <axis xyz=\"...\"/> a non-zero direction")]
    ZeroAxis { joint: String },
    #[error("joint '{joint}' has lower limit {lower} above upper limit {upper}")]
    InvertedLimits {
        joint: String,
        lower: f64,
        upper: f64,
    },
    #[error("{element}: {message}")]
    BadGeometry { element: String, message: String },
    #[error("{element}: cannot read collision mesh {path}: {message}")]
    BadMesh {
        element: String,
        path: std::path::PathBuf,
        message: String,
    },
}

/// Errors from setting up or running a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("state has {got} joint values but the model has {expected} joints")]
    WrongJointCount { expected: usize, got: usize },
    #[error("unknown joint '{0}'; `hyq-gpu model` lists the model's joints")]
    UnknownJoint(String),
    #[error("{what} must be {requirement}, got {value}")]
    BadParameter {
        what: &'static str,
        requirement: &'static str,
        value: f64,
    },
    #[error(
        "the simulation became non-finite at t = {time:.4} s (step {step}); try a smaller time step or more substeps"
    )]
    NonFinite { time: f64, step: usize },
}
