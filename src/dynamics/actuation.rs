//! Stage 3: joint torques.

use crate::dynamics::config::SimConfig;
use crate::dynamics::state::{Control, Data, State};
use crate::model::Model;
use crate::spatial::Real;

/// Stage `fwd_actuation`:
/// `tau_j = clamp(Kp (q*_j - q_j) - Kd qd_j, -tau_max_j, tau_max_j) - b_j qd_j + tau_stop_j`,
/// with `b_j` the joint damping and `tau_stop_j` a one-sided spring-damper beyond the limits
/// (it pushes back, never pulls).
pub fn fwd_actuation<T: Real>(
    model: &Model<T>,
    cfg: &SimConfig<T>,
    state: &State<T>,
    control: &Control<T>,
    data: &mut Data<T>,
) {
    let ks = cfg.joint_stop.stiffness;
    let ds = cfg.joint_stop.damping;
    for (j, joint) in model.joints.iter().enumerate() {
        let q = state.q[j];
        let qd = state.qd[j];
        let demand = control.kp[j] * (control.q_target[j] - q) - control.kd[j] * qd;
        let effort = T::of(joint.effort);
        let actuator = demand.max(-effort).min(effort);
        let lower = T::of(joint.lower);
        let upper = T::of(joint.upper);
        let stop = if q > upper {
            (-ks * (q - upper) - ds * qd).min(T::zero())
        } else if q < lower {
            (ks * (lower - q) - ds * qd).max(T::zero())
        } else {
            T::zero()
        };
        data.tau_demand[j] = demand;
        data.tau_actuator[j] = actuator;
        data.tau[j] = actuator - T::of(joint.damping) * qd + stop;
    }
}
