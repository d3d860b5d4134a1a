// Stage fwd_actuation (src/dynamics/actuation.rs).

// The torque the actuator of joint j delivers for a PD demand: the demand within +-effort.
fn actuator_torque(j: u32, demand: f32) -> f32 {
    let effort = model.joints[j].effort * world.effort_scale;
    return min(max(demand, -effort), effort);
}

// Stage fwd_actuation: tau = clamp(Kp (q* - q) - Kd qd, +-effort) - b qd + one-sided joint stop.
fn fwd_actuation() {
    let ks = params.stop_stiffness;
    let ds = params.stop_damping;
    for (var j = 0u; j < NQ; j++) {
        let joint = model.joints[j];
        let qj = q[j];
        let qdj = qd[j];
        let demand = world.kp * (q_target[j] - qj) - world.kd * qdj;
        let actuator = actuator_torque(j, demand);
        // Beyond the upper limit the stop only pushes down, beyond the lower one only up.
        let above = min(-ks * (qj - joint.upper) - ds * qdj, 0.0);
        let below = max(ks * (joint.lower - qj) - ds * qdj, 0.0);
        let stop = select(select(0.0, below, qj < joint.lower), above, qj > joint.upper);
        tau_demand[j] = demand;
        tau[j] = actuator - joint.damping * qdj + stop;
    }
}
