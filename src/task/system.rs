//! What a backend simulates for every candidate of a problem (brax's `System`): the model, the
//! simulation settings, the state where the policy starts, the policy's basis table and parameter
//! map, and what the running cost needs. Built once per problem, uploaded once by the GPU
//! backend, never changed by a rollout. What only scoring needs is in [`crate::task::problem`].

use crate::dynamics::kinematics::fwd_position;
use crate::dynamics::{Data, SimConfig, State};
use crate::model::Model;
use crate::policy::{KernelPolicy, ParamMap};

#[derive(Clone, Debug)]
pub struct System {
    pub model: Model<f32>,
    pub cfg: SimConfig<f32>,
    /// State at the start of the policy.
    pub start: State<f32>,
    /// Joint targets held before the policy (the last phase's): what a delayed PD still sees
    /// during the policy's first `delay_steps` steps.
    pub held: Vec<f32>,
    /// Control delay in control steps: the PD at step k tracks the policy's target of step k - d.
    pub delay_steps: usize,
    /// Scale of the torque limits in this world (already applied to `model`'s joints; the GPU
    /// applies it to the shared model's).
    pub effort_scale: f32,
    /// Scale of every PD gain in this world (already applied to `kp` and `kd`; the balancing
    /// controller applies it to its own).
    pub gain_scale: f32,
    pub policy: KernelPolicy,
    pub map: ParamMap,
    /// Normalised kernel basis at every control step of the policy, `[steps][M]`.
    pub basis: Vec<f32>,
    /// Control steps in the policy.
    pub steps: usize,
    /// PD gains that track the policy's targets, N m/rad and N m s/rad.
    pub kp: f32,
    pub kd: f32,
    /// Seconds at the end of the horizon over which the settle running cost accumulates.
    pub settle_window: f64,
    /// Indices of the trunk's (floating base's) spheres: the running cost counts their contact.
    pub trunk_spheres: Vec<usize>,
    /// Indices of the foot spheres (the running cost tracks their contact forces).
    pub feet: Vec<usize>,
    /// Indices of the feet that must stay on the ground during the policy (`success.support_feet`).
    pub support_feet: Vec<usize>,
    /// Contact force a foot may take, N (`success.max_foot_force`; infinite if none).
    pub foot_force_limit: f32,
    /// Control steps at the start of the policy whose joint-limit violations the success check
    /// forgives (`success.limit_grace`).
    pub limit_grace_steps: usize,
    /// Control steps at the end of the horizon over which the trunk's peak speeds are tracked
    /// (`success.still_window`; 0: none).
    pub still_steps: usize,
    /// Margin inside the joint limits from which the limit cost counts, rad (`cost.limit_margin`).
    pub limit_margin: f32,
    /// Friction coefficient a foot may use before the friction cost counts (`cost.friction_ratio`;
    /// 0: the cost is off).
    pub friction_ratio: f32,
    /// The pose error the stance cost accumulates (`cost.stance`).
    pub stance: Stance,
}

/// The trunk's pose error in the success check's tolerances, accumulated over the last `steps`
/// control steps (0: off): `tilt_scale |u - up|^2 + height_scale (z - height)^2 + below_scale
/// max(0, height_min - z)^2`, with `u` the world's vertical in the trunk's frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stance {
    pub steps: usize,
    /// The goal's vertical in the trunk's frame: (-sin pitch, cos pitch sin roll, cos pitch cos roll).
    pub up: [f32; 3],
    /// 1 / (2 sin(tolerance / 2))^2: a tilt of one tolerance counts 1.
    pub tilt_scale: f32,
    pub height: f32,
    /// 1 / tolerance^2.
    pub height_scale: f32,
    pub height_min: f32,
    /// 1 / (height - height_min)^2.
    pub below_scale: f32,
}

impl Stance {
    /// The stance of a task's cost and success checks, for a horizon of `steps` control steps of
    /// `dt` seconds (off where `cost.stance` is 0).
    pub fn of(task: &crate::task::Task, dt: f64, steps: usize) -> Stance {
        let (c, s, g) = (&task.cost, &task.success, &task.goal);
        if c.stance <= 0.0 {
            return Stance::default();
        }
        let (roll, pitch) = (g.roll_deg.to_radians(), g.pitch_deg.to_radians());
        // A tolerance of 0 gives the stance nothing to count in.
        let positive = |t: Option<f64>| t.filter(|&t| t > 0.0);
        let tilt = match (
            positive(s.roll_tolerance_deg),
            positive(s.pitch_tolerance_deg),
        ) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        let inverse_square = |x: f64| 1.0 / (x * x);
        Stance {
            steps: window_steps(c.stance_window, dt, steps),
            up: [
                -pitch.sin() as f32,
                (pitch.cos() * roll.sin()) as f32,
                (pitch.cos() * roll.cos()) as f32,
            ],
            tilt_scale: tilt.map_or(0.0, |t| {
                inverse_square(2.0 * (t.to_radians() / 2.0).sin()) as f32
            }),
            height: g.height as f32,
            height_scale: positive(s.height_tolerance).map_or(0.0, |t| inverse_square(t) as f32),
            height_min: s.height_min.unwrap_or(0.0) as f32,
            below_scale: s
                .height_min
                .filter(|&m| m < g.height)
                .map_or(0.0, |m| inverse_square(g.height - m) as f32),
        }
    }

    /// Whether any of its errors counts (a stance cost needs a tolerance to count in).
    pub fn counts(&self) -> bool {
        self.tilt_scale > 0.0 || self.height_scale > 0.0 || self.below_scale > 0.0
    }
}

/// Control steps of `dt` seconds in a window of `seconds` at the end of a `steps`-step horizon:
/// at least 1, at most the horizon.
fn window_steps(seconds: f64, dt: f64, steps: usize) -> usize {
    ((seconds / dt).round() as usize).clamp(1, steps.max(1))
}

impl System {
    /// Number of CMA-ES parameters.
    pub fn nparams(&self) -> usize {
        self.map.nparams()
    }

    /// Control steps at the end of the horizon over which the settle cost accumulates (at least 1).
    pub fn settle_steps(&self) -> usize {
        window_steps(self.settle_window, self.cfg.dt as f64, self.steps)
    }

    /// Height of each sphere's lowest point above the terrain under it (ground or box top).
    pub fn sphere_clearance(&self, state: &State<f32>, data: &mut Data<f32>) -> Vec<f32> {
        fwd_position(&self.model, state, data);
        self.model
            .spheres
            .iter()
            .map(|s| {
                let c = data.x_world_from_body[s.body].point(s.center);
                let mut d = c.z;
                for b in &self.cfg.terrain.boxes {
                    d = d.min(crate::dynamics::contact::box_hit(b, c).distance);
                }
                d - s.radius
            })
            .collect()
    }
}

/// Indices of the spheres on the floating base.
pub fn trunk_spheres(model: &Model<f32>) -> Vec<usize> {
    (0..model.spheres.len())
        .filter(|&s| model.spheres[s].body == 0)
        .collect()
}
