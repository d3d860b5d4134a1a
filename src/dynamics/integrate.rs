//! Stage 6: semi-implicit (symplectic) Euler integration.

use crate::dynamics::state::{Data, State};
use crate::spatial::Real;
use crate::spatial::{Mat3Ext, QuatExt};

/// Stage `integrate`: velocities first, then positions with the new velocities:
/// `v += h a`, `p += h R v`, `quat = quat exp(h omega / 2)`, `qd += h qdd`, `q += h qd`.
pub fn integrate<T: Real>(state: &mut State<T>, data: &Data<T>, h: T) {
    state.base_vel = state.base_vel + data.base_acc.scale(h);
    for (qd, qdd) in state.qd.iter_mut().zip(&data.qdd) {
        *qd += *qdd * h;
    }
    let rot = state.base_rot();
    state.base_pos += rot.mul_vec(state.base_vel.lin).scale(h);
    state.base_quat = state.base_quat.integrate_local(state.base_vel.ang, h);
    for (q, qd) in state.q.iter_mut().zip(&state.qd) {
        *q += *qd * h;
    }
    state.time += h.as_f64();
}
