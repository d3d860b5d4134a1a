//! Stage 6: semi-implicit (symplectic) Euler integration.

use crate::dynamics::state::{Data, State};
use crate::spatial::{Lane, Mat3Ext, QuatExt, Real};

/// Stage `integrate`: velocities first, then positions with the new velocities:
/// `v += h a`, `p += h R v`, `quat = quat exp(h omega / 2)`, `qd += h qdd`, `q += h qd`.
#[inline(always)]
pub fn integrate<L: Lane>(state: &mut State<L>, data: &Data<L>, h: L::Elem) {
    let hl = L::splat(h);
    state.base_vel = state.base_vel + data.base_acc.scale(hl);
    for (qd, qdd) in state.qd.iter_mut().zip(&data.qdd) {
        *qd += *qdd * hl;
    }
    let rot = state.base_rot();
    state.base_pos += rot.mul_vec(state.base_vel.lin) * hl;
    state.base_quat = state.base_quat.integrate_local(state.base_vel.ang, hl);
    for (q, qd) in state.q.iter_mut().zip(&state.qd) {
        *q += *qd * hl;
    }
    state.time += h.as_f64();
}
