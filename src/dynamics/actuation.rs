//! Stage 3: joint torques.

use crate::dynamics::config::SimConfig;
use crate::dynamics::state::{Control, Data, State};
use crate::dynamics::world::World;
use crate::model::Model;
use crate::spatial::Lane;

/// Stage `fwd_actuation`:
/// `tau_j = clamp(Kp (q*_j - q_j) - Kd qd_j, -tau_max_j, tau_max_j) - b_j qd_j + tau_stop_j`,
/// with `tau_max_j` the world's torque limit, `b_j` the joint damping and `tau_stop_j` a one-sided spring-damper beyond the limits
/// (it pushes back, never pulls).
#[inline(always)]
pub fn fwd_actuation<L: Lane>(
    model: &Model<L::Elem>,
    cfg: &SimConfig<L::Elem>,
    world: &World<L>,
    state: &State<L>,
    control: &Control<L>,
    data: &mut Data<L>,
) {
    let ks = L::splat(cfg.joint_stop.stiffness);
    let ds = L::splat(cfg.joint_stop.damping);
    let zero = L::zero();
    for (j, joint) in model.joints.iter().enumerate() {
        let q = state.q[j];
        let qd = state.qd[j];
        let demand = control.kp[j] * (control.q_target[j] - q) - control.kd[j] * qd;
        let effort = world.effort[j];
        let actuator = demand.vmax(-effort).vmin(effort);
        let lower = L::of(joint.lower);
        let upper = L::of(joint.upper);
        // Beyond the upper limit the stop only pushes down, beyond the lower one only up.
        let above = (-ks * (q - upper) - ds * qd).vmin(zero);
        let below = (ks * (lower - q) - ds * qd).vmax(zero);
        let stop = L::select(q.vgt(upper), above, L::select(q.vlt(lower), below, zero));
        data.tau_demand[j] = demand;
        data.tau_actuator[j] = actuator;
        data.tau[j] = actuator - L::of(joint.damping) * qd + stop;
    }
}
