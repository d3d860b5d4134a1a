//! The joint-space mass matrix by the composite-rigid-body algorithm (an independent check of ABA).

use crate::dynamics::kinematics::fwd_position;
use crate::dynamics::state::{Data, State};
use crate::dynamics::world::body_spatial_inertia;
use crate::model::Model;
use crate::spatial::Real;

/// Mass matrix `H(q)` of size `6 + nq`, coordinates `[base omega; base v; q]` (base twist in the
/// base frame), row-major.
pub fn crba<T: Real>(model: &Model<T>, state: &State<T>) -> Vec<Vec<T>> {
    let nb = model.nbody();
    let n = 6 + model.nq();
    let mut data = Data::new(model, 1);
    fwd_position(model, state, &mut data);
    let mut ic: Vec<_> = (0..nb).map(|i| body_spatial_inertia(model, i)).collect();
    for i in (1..nb).rev() {
        let up = ic[i].to_parent(&data.x_parent_from_body[i]);
        ic[model.body_parent[i]].add_assign(&up);
    }
    let mut h = vec![vec![T::zero(); n]; n];
    let base = ic[0].to_dense();
    for r in 0..6 {
        h[r][..6].copy_from_slice(&base[r]);
    }
    for i in 1..nb {
        let di = 5 + i;
        let mut f = ic[i].mul_angular(model.body_axis[i]);
        h[di][di] = model.body_axis[i].dot(&f.ang);
        let mut j = i;
        loop {
            f = data.x_parent_from_body[j].force_to_parent(f);
            j = model.body_parent[j];
            if j == 0 {
                let col = [f.ang.x, f.ang.y, f.ang.z, f.lin.x, f.lin.y, f.lin.z];
                for (r, v) in col.iter().enumerate() {
                    h[r][di] = *v;
                    h[di][r] = *v;
                }
                break;
            }
            let dj = 5 + j;
            let v = model.body_axis[j].dot(&f.ang);
            h[dj][di] = v;
            h[di][dj] = v;
        }
    }
    h
}
