//! Tasks as data: a TOML file names the model, the scenario (initial pose, phases before the
//! policy, terrain), the policy layout and map, the cost weights and goal, the success thresholds
//! and the search settings. Built-in tasks live in `src/task/builtin/*.toml`.
//!
//! A task compiles into a [`problem::Problem`]: the [`system::System`] every backend simulates,
//! plus what scoring needs; [`rollout`] simulates and scores one candidate on the CPU (its WGSL
//! twin is `rollout.wgsl` beside it), [`success`] judges a rollout against the thresholds.

mod cost_spec;
pub mod cost_terms;
pub mod lanes;
mod load;
mod phases;
pub mod problem;
mod relative;
pub mod robust;
pub mod rollout;
mod sampling;
pub mod stages;
pub mod step_check;
pub mod success;
mod summary;
pub mod system;
mod validate;

pub use cost_spec::CostSpec;
pub use load::RobotChoice;
pub use validate::{
    MAX_CONTROL_STEPS, MAX_EVALS, MAX_KERNELS, MAX_POPULATION, MAX_RESTART_POPULATION_FACTOR,
    MAX_SIGMA, line_of,
};

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::dynamics::{ContactParams, JointStopParams, SimConfig};
use crate::policy::MapKind;

/// Errors from reading a task.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    #[error(
        "unknown task '{0}'; `hyq-gpu tasks` lists the built-in tasks, or pass a task file's path"
    )]
    Unknown(String),
    #[error("cannot read task file {path}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("task file {path}: {message}")]
    Parse { path: String, message: String },
    #[error("task '{task}': {message}")]
    Invalid { task: String, message: String },
}

/// Base height at the start: `"stand"` puts the lowest collision sphere on the ground.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Height {
    Metres(f64),
    Keyword(String),
}

/// Initial joint angles: `"nominal"` or a table of joint name to angle (rad); joints left out of
/// the table take the nominal pose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Pose {
    Keyword(String),
    Joints(BTreeMap<String, f64>),
}

/// A static box in the terrain.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Centre in the world, m.
    pub center: [f64; 3],
    /// Full side lengths, m.
    pub size: [f64; 3],
}

/// What a phase's PD holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PhaseTarget {
    /// The scenario's initial pose.
    #[default]
    Pose,
    /// The joint angles measured when the phase begins.
    Current,
}

/// A phase before the policy: PD towards a fixed target. Simulated once per run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phase {
    pub name: String,
    /// s
    pub duration: f64,
    /// N m/rad
    pub kp: f64,
    /// N m s/rad
    pub kd: f64,
    #[serde(default)]
    pub target: PhaseTarget,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    pub pose: Pose,
    pub height: Height,
    /// Initial roll, pitch, yaw of the trunk in degrees.
    #[serde(default)]
    pub rpy_deg: [f64; 3],
    #[serde(default)]
    pub boxes: Vec<BoxSpec>,
    #[serde(default)]
    pub phases: Vec<Phase>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicySpec {
    pub kernels: usize,
    /// Kernel width, s.
    pub sigma: f64,
    /// Horizon T, s.
    pub horizon: f64,
    pub map: MapKind,
    pub kp: f64,
    pub kd: f64,
}

/// Desired final trunk state. Angles in degrees, height in m.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalSpec {
    #[serde(default)]
    pub roll_deg: f64,
    #[serde(default)]
    pub pitch_deg: f64,
    #[serde(default)]
    pub yaw_deg: f64,
    pub height: f64,
}

/// What counts as success (all optional but `joint_limits`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SuccessSpec {
    pub roll_tolerance_deg: Option<f64>,
    pub pitch_tolerance_deg: Option<f64>,
    pub height_min: Option<f64>,
    pub height_tolerance: Option<f64>,
    pub max_linear_velocity: Option<f64>,
    pub max_angular_velocity: Option<f64>,
    /// Seconds at the end of the policy over which the velocity checks hold, not only at T (0: at
    /// T only): a motion that sweeps through the goal at T is not at rest.
    pub still_window: f64,
    /// Links whose foot spheres must touch at T.
    pub feet_on_ground: Vec<String>,
    /// Whether nothing but `feet_on_ground` may touch at T.
    pub only_feet_touch: bool,
    /// Whether the trunk must not touch during the policy.
    pub no_trunk_contact: bool,
    /// After T, seconds under the balancing controller, and the tilt it must stay within.
    pub balance_seconds: Option<f64>,
    pub balance_tilt_deg: Option<f64>,
    /// Whether every joint must stay within its position limits for the whole policy (the joint
    /// stops are a safety net, not a tool). Default true.
    pub joint_limits: bool,
    /// Seconds at the start of the policy during which `joint_limits` is not checked (a fallen
    /// robot may start resting on its joint stops; the policy gets this long to come off them).
    pub limit_grace: f64,
    /// The largest contact force any foot may take during the policy, N.
    pub max_foot_force: Option<f64>,
    /// The largest contact force the robot's other parts (trunk, hips, knees, shins: every
    /// sphere that is not a foot's), summed, may take during the policy, N.
    pub max_body_force: Option<f64>,
    /// Links whose foot spheres must stay on the ground during the whole policy.
    pub support_feet: Vec<String>,
    /// Seconds those feet may spend off the ground in total (summed over the feet).
    pub max_support_flight: f64,
    /// Seconds the whole robot may spend off the ground during the policy, in total (a flight
    /// the task never asked for: a recovery that hops through the air is not one).
    pub max_airborne: Option<f64>,
}

impl Default for SuccessSpec {
    fn default() -> Self {
        Self {
            roll_tolerance_deg: None,
            pitch_tolerance_deg: None,
            height_min: None,
            height_tolerance: None,
            max_linear_velocity: None,
            max_angular_velocity: None,
            still_window: 0.0,
            feet_on_ground: vec![],
            only_feet_touch: false,
            no_trunk_contact: false,
            balance_seconds: None,
            balance_tilt_deg: None,
            joint_limits: true,
            limit_grace: 0.0,
            max_foot_force: None,
            max_body_force: None,
            support_feet: vec![],
            max_support_flight: 0.0,
            max_airborne: None,
        }
    }
}

/// The balancing controller that takes over after the policy: PD holding the final measured
/// joint angles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BalanceSpec {
    pub kp: f64,
    pub kd: f64,
}

impl Default for BalanceSpec {
    fn default() -> Self {
        Self {
            kp: 600.0,
            kd: 20.0,
        }
    }
}

/// CMA-ES settings of the task (each overridable on the command line).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SearchSpec {
    pub sigma0: f64,
    pub population: usize,
    /// Budget in rollouts: a candidate judged in K worlds spends K.
    pub max_evals: usize,
    #[serde(default)]
    pub target_cost: Option<f64>,
    /// Restart CMA-ES with twice the population (IPOP) when it stalls, within the budget.
    #[serde(default = "default_true")]
    pub restarts: bool,
    /// A run stalls when its best cost improved by less than 1% over this many rollouts.
    #[serde(default = "default_stall")]
    pub stall_rollouts: usize,
    /// Each restart's population is the one before times this: 2 is IPOP; 1 restarts at the
    /// same population with new samples (another try at a search whose tries reach the goal or
    /// stall, as the rear's nominal stage).
    #[serde(default = "default_restart_population_factor")]
    pub restart_population_factor: usize,
    /// A smaller map for the first CMA-ES run: it searches the policies that map allows (for
    /// `mirror-left-right`, left and right legs moving alike), copied onto every joint of the task's
    /// map; IPOP restarts then search the task's map in full. None (the default): the full map
    /// from the start.
    #[serde(default)]
    pub start_map: Option<MapKind>,
    /// Restarts of the first stage search `start_map` again, a fresh try in the same smaller
    /// space, instead of the task's map in full (default false).
    #[serde(default)]
    pub restart_in_start_map: bool,
    /// The share of its worlds in which the kept candidate must succeed before the search stops
    /// (with stop-on-success). Default 1.0: all of them.
    #[serde(default = "default_target_success")]
    pub target_success: f64,
    /// Validation worlds (0: none): drawn once per run from `[robust]`'s ranges with a seed of
    /// their own. A generation's best candidate that passes at least half its K worlds, and as
    /// many as the kept one's validation rate, is judged in them too; the kept candidate is then
    /// the one with the highest validation rate, and `target_success` applies to that rate, not to
    /// a share of one generation's K worlds (which the search has fitted). Their rollouts count
    /// in the budget.
    #[serde(default)]
    pub validation_worlds: usize,
    /// Confirmation worlds (0: none; needs validation worlds): drawn once per run from the
    /// stage's ranges with a seed of their own, apart from the validation worlds. A candidate
    /// whose validation rate is at least the kept one's rate is judged in them too, and the kept
    /// candidate is the one with the highest rate in them: the validation rate of the best of
    /// many candidates judged in the same few worlds overstates its rate in fresh worlds (the
    /// rear's seeds 1 to 5 kept motions validated at 66 to 100% that held 51.5 to 92% out of
    /// sample). `target_success` then applies to both rates. Their rollouts count in the budget.
    #[serde(default)]
    pub confirmation_worlds: usize,
    /// The search in stages, each starting from the motion the one before kept
    /// ([`stages::StageSpec`]); empty: one stage, this table's.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stages: Vec<stages::StageSpec>,
}

fn default_target_success() -> f64 {
    1.0
}

fn default_true() -> bool {
    true
}

fn default_stall() -> usize {
    2000
}

fn default_restart_population_factor() -> usize {
    2
}

/// Simulation settings of a task (`[sim]`): what optimize, replay, export and the success checks
/// simulate with. Every field left out takes the engine's default (`SimConfig::default`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimSpec {
    /// Control step, s (the policy and PD targets change once per step).
    pub dt: f64,
    /// Physics substeps per control step.
    pub substeps: usize,
    /// Contact normal stiffness, N/m.
    pub contact_stiffness: f64,
    /// Contact normal damping, N s/m.
    pub contact_damping: f64,
    /// Stiction spring stiffness, N/m.
    pub tangential_stiffness: f64,
    /// Stiction spring damping, N s/m.
    pub tangential_damping: f64,
    /// Coulomb friction coefficient.
    pub friction: f64,
    /// Joint-limit stop stiffness, N m/rad.
    pub joint_stop_stiffness: f64,
    /// Joint-limit stop damping, N m s/rad.
    pub joint_stop_damping: f64,
}

impl Default for SimSpec {
    fn default() -> Self {
        let d = SimConfig::<f64>::default();
        Self {
            dt: d.dt,
            substeps: d.substeps,
            contact_stiffness: d.contact.stiffness,
            contact_damping: d.contact.damping,
            tangential_stiffness: d.contact.tangential_stiffness,
            tangential_damping: d.contact.tangential_damping,
            friction: d.contact.friction,
            joint_stop_stiffness: d.joint_stop.stiffness,
            joint_stop_damping: d.joint_stop.damping,
        }
    }
}

/// The most physics substeps a control step may take (more is a typo, not a setting).
pub const MAX_SUBSTEPS: usize = 1000;

impl SimSpec {
    /// Physics time step, s: `dt / substeps` (as `SimConfig::physics_dt`).
    pub fn physics_dt(&self) -> f64 {
        self.dt / self.substeps.max(1) as f64
    }

    /// The settings on flat ground (the task adds its boxes).
    pub fn config(&self) -> SimConfig<f64> {
        SimConfig {
            dt: self.dt,
            substeps: self.substeps,
            contact: ContactParams {
                stiffness: self.contact_stiffness,
                damping: self.contact_damping,
                friction: self.friction,
                tangential_stiffness: self.tangential_stiffness,
                tangential_damping: self.tangential_damping,
            },
            joint_stop: JointStopParams {
                stiffness: self.joint_stop_stiffness,
                damping: self.joint_stop_damping,
            },
            ..SimConfig::default()
        }
    }
}

/// A task file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Task {
    pub name: String,
    pub description: String,
    /// `"hyq2max"` (embedded) or a URDF path (relative to the task file).
    pub model: String,
    /// Simulation settings (`[sim]`; defaults where left out).
    #[serde(default)]
    pub sim: SimSpec,
    pub scenario: ScenarioSpec,
    pub policy: PolicySpec,
    pub goal: GoalSpec,
    pub cost: CostSpec,
    #[serde(default)]
    pub success: SuccessSpec,
    #[serde(default)]
    pub balance: BalanceSpec,
    pub search: SearchSpec,
    /// The robot description (`[robot]`, or a built-in's or a file's name, which loading replaces
    /// by its table); None: HyQ2Max's for `model = "hyq2max"`, else one derived from the URDF.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<crate::robot::RobotSpec>,
    /// Randomised worlds (`[robust]`): None judges every candidate in the nominal world only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust: Option<robust::RobustSpec>,
    /// Directory the task file was read from (for relative model paths).
    #[serde(skip)]
    pub base_dir: Option<PathBuf>,
}

/// The built-in tasks: (name, TOML text).
pub const BUILTIN: &[(&str, &str)] = &[
    ("rear", include_str!("builtin/rear.toml")),
    ("recover", include_str!("builtin/recover.toml")),
    ("recover-side", include_str!("builtin/recover-side.toml")),
];
