//! One candidate's rollout: the kernel policy drives PD targets for the horizon, the running and
//! terminal costs are accumulated (f32, as the GPU computes them), and a summary comes back.

use crate::dynamics::contact::{box_hit, ground_hit};
use crate::dynamics::{Control, Data, State, World, advance};
use crate::sim::{Sample, Trajectory};
use crate::spatial::{Lane, Mat3, Mat3Ext, Vec3, Vec3Ext, norm, splat_vec};
pub use crate::task::cost_terms::CostTerms;
use crate::task::problem::Problem;
pub use crate::task::summary::RolloutSummary;
use crate::task::system::{Stance, System};

/// Wraps an angle difference into [-pi, pi].
fn wrap(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    a - two_pi * ((a + std::f64::consts::PI) / two_pi).floor()
}

/// The running cost of one rollout as it accumulates (f32, as the GPU computes it; the WGSL
/// `Accum` is its twin), or of one rollout per lane.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunningCost<L: Lane = f32> {
    /// Sum of |tau| over joints and steps.
    pub effort: L,
    /// Sum of max(|tau demand| / limit - 1, 0).
    pub excess: L,
    /// Joint-steps beyond a position limit.
    pub beyond: L,
    /// Those after the success check's grace period.
    pub beyond_late: L,
    /// Joint-steps beyond a limit less the cost's margin (what the limit cost counts).
    pub near_limit: L,
    /// Steps with a trunk sphere touching.
    pub trunk_steps: L,
    pub peak_ratio: L,
    /// Sum of |v|^2 + |omega|^2 of the trunk over the settle window.
    pub settle: L,
    /// Sum over steps and feet of max(|F_foot| / limit - 1, 0).
    pub foot_excess: L,
    /// Largest |F_foot| over steps and feet, N.
    pub peak_foot_force: L,
    /// Largest |sum of the contact forces on every sphere not a foot's| over steps, N.
    pub peak_body_force: L,
    /// Foot-steps a support foot spent off the ground.
    pub support_off: L,
    /// Sum over steps and support feet of their height above the terrain, m.
    pub support_lift: L,
    /// Peak |v| and |omega| of the trunk over the still window, m/s and rad/s.
    pub still_speed: L,
    pub still_angular_speed: L,
    /// Sum over steps and foot contacts of max(0, |F_t| - friction_ratio F_n), N.
    pub friction_excess: L,
    /// Steps with no sphere of the robot touching anything.
    pub airborne: L,
    /// Sum of the trunk's pose error in tolerances^2 over the stance window.
    pub stance: L,
    pub non_finite: bool,
}

impl<L: Lane<Elem = f32>> RunningCost<L> {
    /// Stage `running_cost` (the WGSL's twin): adds control step `k` (its state and the data of
    /// its last substep). A count adds 1 where its condition holds and 0 elsewhere (the same
    /// numbers as adding only where it holds).
    #[inline(always)]
    pub fn accumulate(
        &mut self,
        system: &System,
        world: &World<L>,
        k: usize,
        state: &State<L>,
        data: &Data<L>,
    ) {
        let (zero, one) = (L::zero(), L::one());
        let count = |m: L::Mask| L::select(m, one, zero);
        let margin = L::splat(system.limit_margin);
        for (j, joint) in system.model.joints.iter().enumerate() {
            let (lower, upper, limit) = (
                L::splat(joint.lower as f32),
                L::splat(joint.upper as f32),
                world.effort[j],
            );
            self.effort += data.tau_actuator[j].vabs();
            let ratio = data.tau_demand[j].vabs() / limit;
            self.excess += (ratio - one).vmax(zero);
            self.peak_ratio = self.peak_ratio.vmax(ratio);
            let q = state.q[j];
            self.near_limit += count(q.vlt(lower + margin) | q.vgt(upper - margin));
            let beyond = q.vlt(lower) | q.vgt(upper);
            self.beyond += count(beyond);
            if k >= system.limit_grace_steps {
                self.beyond_late += count(beyond);
            }
        }
        // The trunk's twist in the world frame, once, where a window at the horizon's end needs it.
        let in_settle = k + system.settle_steps() >= system.steps;
        let in_still = k + system.still_steps >= system.steps;
        let in_stance = k + system.stance.steps >= system.steps;
        if in_settle || in_still || in_stance {
            let rot = state.base_rot();
            if in_stance {
                self.stance += stance_error(&system.stance, &rot, state.base_pos.z);
            }
            let v = rot.mul_vec(state.base_vel.lin);
            let w = rot.mul_vec(state.base_vel.ang);
            if in_settle {
                self.settle += v.dot(&v) + w.dot(&w);
            }
            if in_still {
                self.still_speed = self.still_speed.vmax(norm(&v));
                self.still_angular_speed = self.still_angular_speed.vmax(norm(&w));
            }
        }
        let ngeom = system.cfg.terrain.ngeom();
        let foot_limit = L::splat(system.foot_force_limit);
        for &s in &system.feet {
            let mut f = Vec3::<L>::zeros();
            for g in 0..ngeom {
                f += data.contact_force[s * ngeom + g];
            }
            let force = norm(&f);
            self.peak_foot_force = self.peak_foot_force.vmax(force);
            self.foot_excess += (force / foot_limit - one).vmax(zero);
        }
        if system.friction_ratio > 0.0 {
            let ratio = L::splat(system.friction_ratio);
            for &s in &system.feet {
                let sphere = &system.model.spheres[s];
                let centre = data.x_world_from_body[sphere.body].point(splat_vec(sphere.center));
                for g in 0..ngeom {
                    let slot = s * ngeom + g;
                    // The surface's normal there, as the contact stage found it.
                    let n = if g == 0 {
                        ground_hit(centre).normal
                    } else {
                        box_hit(&system.cfg.terrain.boxes[g - 1], centre).normal
                    };
                    let f = data.contact_force[slot];
                    let f_n = f.dot(&n);
                    let f_t = norm(&(f - n * f_n));
                    let excess = (f_t - ratio * f_n).vmax(zero);
                    let touching = data.contact_depth[slot].vgt(zero);
                    self.friction_excess += L::select(touching, excess, zero);
                }
            }
        }
        for &s in &system.support_feet {
            // Depth is the radius minus the distance: negative when apart.
            let mut depth = L::of(f64::NEG_INFINITY);
            for g in 0..ngeom {
                depth = depth.vmax(data.contact_depth[s * ngeom + g]);
            }
            let off = depth.vle(zero);
            self.support_off += count(off);
            self.support_lift -= L::select(off, depth, zero);
        }
        let mut trunk = L::mask(false);
        for &s in &system.trunk_spheres {
            for g in 0..ngeom {
                trunk = trunk | data.contact_depth[s * ngeom + g].vgt(zero);
            }
        }
        self.trunk_steps += count(trunk);
        // The whole robot's contacts in one pass: whether anything touches, and what the trunk,
        // hips, knees and shins take together (a knock the feet do not cushion).
        let mut touching = L::mask(false);
        let mut body = Vec3::<L>::zeros();
        for (s, sphere) in system.model.spheres.iter().enumerate() {
            for g in 0..ngeom {
                let slot = s * ngeom + g;
                touching = touching | data.contact_depth[slot].vgt(zero);
                if !sphere.is_foot {
                    body += data.contact_force[slot];
                }
            }
        }
        self.airborne += L::select(touching, zero, one);
        self.peak_body_force = self.peak_body_force.vmax(norm(&body));
    }

    /// Lane `i`'s running cost.
    pub fn lane(&self, i: usize) -> RunningCost {
        RunningCost {
            effort: self.effort.lane(i),
            excess: self.excess.lane(i),
            beyond: self.beyond.lane(i),
            beyond_late: self.beyond_late.lane(i),
            near_limit: self.near_limit.lane(i),
            trunk_steps: self.trunk_steps.lane(i),
            peak_ratio: self.peak_ratio.lane(i),
            settle: self.settle.lane(i),
            foot_excess: self.foot_excess.lane(i),
            peak_foot_force: self.peak_foot_force.lane(i),
            peak_body_force: self.peak_body_force.lane(i),
            support_off: self.support_off.lane(i),
            support_lift: self.support_lift.lane(i),
            still_speed: self.still_speed.lane(i),
            still_angular_speed: self.still_angular_speed.lane(i),
            friction_excess: self.friction_excess.lane(i),
            airborne: self.airborne.lane(i),
            stance: self.stance.lane(i),
            non_finite: self.non_finite,
        }
    }
}

/// Each joint's kernel weights in f32 (what the policy computes with), `[nq][M]`.
pub fn joint_weights_f32(system: &System, params: &[f64]) -> Vec<f32> {
    system
        .map
        .joint_weights(params)
        .into_iter()
        .flat_map(|w| w.into_iter().map(|v| v as f32))
        .collect()
}

/// Stage `eval_policy` (the WGSL's twin): `f_j(t_k) = sum_i w_ij basis_i(t_k)`, the normalised
/// kernel average, for every joint at control step `k`.
pub fn eval_policy(system: &System, weights: &[f32], k: usize, q_target: &mut [f32]) {
    let m = system.policy.kernels;
    let b = &system.basis[k * m..(k + 1) * m];
    for (j, target) in q_target.iter_mut().enumerate() {
        let w = &weights[j * m..(j + 1) * m];
        *target = w.iter().zip(b).map(|(w, b)| w * b).sum();
    }
}

/// Simulates candidate `params` from the problem's start state. With `record`, every control step
/// is appended to it (targets and foot forces included); the final state is returned too.
pub fn rollout(
    problem: &Problem,
    params: &[f64],
    record: Option<&mut Trajectory>,
) -> (RolloutSummary, State<f32>) {
    rollout_in(problem, &problem.system, params, record)
}

/// [`rollout`] in one world of the problem (`problem.world(..)`, or the problem's own system).
pub fn rollout_in(
    problem: &Problem,
    world: &System,
    params: &[f64],
    record: Option<&mut Trajectory>,
) -> (RolloutSummary, State<f32>) {
    let (running, state) = rollout_steps(world, params, world.steps, record);
    (summarize(problem, &running, &state), state)
}

/// The first `steps` control steps of a rollout (all of them if `steps >= problem.steps`): the
/// running cost so far and the state reached.
pub fn rollout_steps(
    system: &System,
    params: &[f64],
    steps: usize,
    mut record: Option<&mut Trajectory>,
) -> (RunningCost, State<f32>) {
    let model = &system.model;
    let cfg = &system.cfg;
    let nq = model.nq();
    let ngeom = cfg.terrain.ngeom();
    let weights = joint_weights_f32(system, params);
    let world = World::of(model, cfg);
    let mut state = system.start.clone();
    let mut data = Data::new(model, ngeom);
    let mut control = Control::pd(vec![0.0f32; nq], system.kp, system.kd);
    let feet = model.foot_spheres();
    let mut running = RunningCost::default();
    for k in 0..steps.min(system.steps) {
        // A delayed PD tracks the target of `delay_steps` ago (before the policy: the held one).
        match k.checked_sub(system.delay_steps) {
            Some(kd) => eval_policy(system, &weights, kd, &mut control.q_target),
            None => control.q_target.copy_from_slice(&system.held),
        }
        advance(model, cfg, &world, &mut state, &control, &mut data);
        if !state.is_finite() {
            running.non_finite = true;
            break;
        }
        running.accumulate(system, &world, k, &state, &data);
        if let Some(traj) = record.as_deref_mut() {
            traj.samples.push(Sample::record_with(
                &state,
                &data,
                &control.q_target,
                &feet,
                ngeom,
            ));
        }
    }
    (running, state)
}

/// The trunk's pose error in tolerances^2 (`Stance`'s formula), from its rotation and height.
#[inline(always)]
fn stance_error<L: Lane<Elem = f32>>(stance: &Stance, rot: &Mat3<L>, z: L) -> L {
    let zero = L::zero();
    // The world's vertical in the trunk's frame: the rotation's third row.
    let tilt = Vec3::new(
        rot[(2, 0)] - L::splat(stance.up[0]),
        rot[(2, 1)] - L::splat(stance.up[1]),
        rot[(2, 2)] - L::splat(stance.up[2]),
    );
    let dz = z - L::splat(stance.height);
    let below = (L::splat(stance.height_min) - z).vmax(zero);
    L::splat(stance.tilt_scale) * tilt.dot(&tilt)
        + L::splat(stance.height_scale) * dz * dz
        + L::splat(stance.below_scale) * below * below
}

/// max(0, value / limit - from): how far `value` is beyond `from` times `limit`, in limits (0
/// without a limit).
fn excess(value: f64, limit: Option<f64>, from: f64) -> f64 {
    limit.map_or(0.0, |l| (value / l - from).max(0.0))
}

/// The rollout's summary and total cost (running plus terminal, in f64) from its running cost and
/// final state. Both backends score with this function.
pub fn summarize(problem: &Problem, running: &RunningCost, state: &State<f32>) -> RolloutSummary {
    let model = &problem.system.model;
    let cfg = &problem.system.cfg;
    let ngeom = cfg.terrain.ngeom();
    let t = &problem.task;
    let dt = cfg.dt as f64;
    let steps = problem.system.steps.max(1) as f64;
    let rpy = state.base_rpy().to_f64();
    let pos = state.base_pos.to_f64();
    let v = state.base_linear_velocity_world().to_f64();
    let w = state.base_angular_velocity_world().to_f64();
    // A pair touches exactly when its stiction anchor is active after the last contact stage.
    let touching: Vec<bool> = (0..model.spheres.len())
        .map(|s| (0..ngeom).any(|g| state.anchors[s * ngeom + g].active))
        .collect();
    let c = &t.cost;
    let g = &t.goal;
    let sq = |a: [f64; 3]| a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
    // A force peak's cost: per limit over, counted from `force_margin` of the limit below it.
    let force_peak = |weight: f64, peak: f32, limit: Option<f64>| {
        if weight > 0.0 {
            weight * excess(peak as f64, limit, 1.0 - c.force_margin)
        } else {
            0.0
        }
    };
    let mut terms = CostTerms {
        effort: c.effort * running.effort as f64 / steps,
        torque_excess: c.torque_excess * running.excess as f64 / steps,
        limit_violation: c.limit_violation * running.near_limit as f64 * dt,
        roll: c.roll * wrap(rpy[0] - g.roll_deg.to_radians()).powi(2),
        pitch: c.pitch * wrap(rpy[1] - g.pitch_deg.to_radians()).powi(2),
        yaw: c.yaw * wrap(rpy[2] - g.yaw_deg.to_radians()).powi(2),
        height_below: c.height_below * (g.height - pos[2]).max(0.0).powi(2),
        height: c.height * (pos[2] - g.height).powi(2),
        linear_velocity: c.linear_velocity * sq(v),
        angular_velocity: c.angular_velocity * sq(w),
        feet_height: 0.0,
        feet_off_ground: 0.0,
        other_contacts: 0.0,
        trunk_contact: c.trunk_contact * running.trunk_steps as f64 * dt,
        settle: c.settle * running.settle as f64 / problem.system.settle_steps() as f64,
        foot_force: c.foot_force * running.foot_excess as f64 * dt,
        support_lift: c.support_lift * running.support_lift as f64 * dt,
        support_flight: c.support_flight * running.support_off as f64 * dt,
        airborne: c.airborne * running.airborne as f64 * dt,
        friction_excess: c.friction_excess * running.friction_excess as f64 * dt
            / (model.total_mass() as f64 * 9.81),
        foot_force_peak: force_peak(
            c.foot_force_peak,
            running.peak_foot_force,
            Some(problem.system.foot_force_limit as f64),
        ),
        body_force_peak: force_peak(
            c.body_force_peak,
            running.peak_body_force,
            t.success.max_body_force,
        ),
        still_peak: 0.0,
        pose_excess: 0.0,
        // Nothing accumulates with the cost off (its window is then 0 steps).
        stance: c.stance * running.stance as f64 / problem.system.stance.steps.max(1) as f64,
    };
    if c.still_peak > 0.0 {
        // The peaks as `success` reads them: over the still window (T included), else at T.
        let still = t.success.still_window > 0.0;
        let peak = |at_t: [f64; 3], window: f32| {
            let at_t = sq(at_t).sqrt();
            if still { at_t.max(window as f64) } else { at_t }
        };
        // Per limit over, counted from `still_margin` of the limit below it.
        let from = 1.0 - c.still_margin;
        let beyond = |speed: f64, max: Option<f64>| excess(speed, max, from);
        terms.still_peak = c.still_peak
            * (beyond(peak(v, running.still_speed), t.success.max_linear_velocity)
                + beyond(
                    peak(w, running.still_angular_speed),
                    t.success.max_angular_velocity,
                ));
    }
    if c.pose_excess > 0.0 {
        // The errors as `success` reads them: roll and pitch in degrees from the goal's, the
        // height in metres.
        // Per tolerance over, counted from `pose_margin` of the tolerance inside it.
        let beyond = |e: f64, tol: Option<f64>| excess(e.abs(), tol, 1.0 - c.pose_margin);
        let s = &t.success;
        terms.pose_excess = c.pose_excess
            * (beyond(rpy[0].to_degrees() - g.roll_deg, s.roll_tolerance_deg)
                + beyond(rpy[1].to_degrees() - g.pitch_deg, s.pitch_tolerance_deg)
                + beyond(pos[2] - g.height, s.height_tolerance));
    }
    if c.feet_height > 0.0 {
        let mut data = Data::new(model, ngeom);
        let clearance = problem.system.sphere_clearance(state, &mut data);
        terms.feet_height = c.feet_height
            * problem
                .goal_feet
                .iter()
                .map(|&s| (clearance[s].max(0.0) as f64).powi(2))
                .sum::<f64>();
    }
    let off = problem.goal_feet.iter().filter(|&&s| !touching[s]).count();
    terms.feet_off_ground = c.feet_off_ground * off as f64;
    let others = (0..touching.len())
        .filter(|s| touching[*s] && !problem.goal_feet.contains(s))
        .count();
    terms.other_contacts = c.other_contacts * others as f64;
    let cost = if running.non_finite {
        f64::INFINITY
    } else {
        terms.total()
    };
    RolloutSummary {
        cost,
        terms,
        final_position: pos,
        final_rpy: rpy,
        final_linear_velocity: v,
        final_angular_velocity: w,
        peak_torque_ratio: running.peak_ratio as f64,
        limit_violation_seconds: running.beyond as f64 * dt,
        late_limit_seconds: running.beyond_late as f64 * dt,
        trunk_contact_seconds: running.trunk_steps as f64 * dt,
        peak_foot_force: running.peak_foot_force as f64,
        peak_body_force: running.peak_body_force as f64,
        support_flight_seconds: running.support_off as f64 * dt,
        airborne_seconds: running.airborne as f64 * dt,
        still_linear_velocity: running.still_speed as f64,
        still_angular_velocity: running.still_angular_speed as f64,
        touching,
        non_finite: running.non_finite,
    }
}
