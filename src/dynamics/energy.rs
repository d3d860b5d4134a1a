//! Energy and momentum of the whole robot (for conservation checks and diagnostics).

use crate::dynamics::kinematics::{fwd_position, fwd_velocity};
use crate::dynamics::state::{Data, State};
use crate::dynamics::world::body_spatial_inertia;
use crate::model::Model;
use crate::spatial::{Force, Real, Vec3};

/// Kinetic energy `sum 1/2 v_i . I_i v_i`.
pub fn kinetic_energy<T: Real>(model: &Model<T>, state: &State<T>) -> T {
    let mut data = Data::new(model, 1);
    fwd_position(model, state, &mut data);
    fwd_velocity(model, state, &mut data);
    (0..model.nbody()).fold(T::zero(), |acc, i| {
        let v = data.body_vel[i];
        acc + T::of(0.5) * v.dot(body_spatial_inertia(model, i).mul_motion(v))
    })
}

/// Potential energy `-sum m_i g . c_i` (zero at the world origin).
pub fn potential_energy<T: Real>(model: &Model<T>, state: &State<T>, gravity: Vec3<T>) -> T {
    let mut data = Data::new(model, 1);
    fwd_position(model, state, &mut data);
    (0..model.nbody()).fold(T::zero(), |acc, i| {
        let b = &model.body_inertia[i];
        let c = data.x_world_from_body[i].point(b.com);
        acc - b.mass * gravity.dot(&c)
    })
}

/// Spatial momentum in the world frame, about the world origin: `[angular; linear]`.
pub fn momentum_world<T: Real>(model: &Model<T>, state: &State<T>) -> Force<T> {
    let mut data = Data::new(model, 1);
    fwd_position(model, state, &mut data);
    fwd_velocity(model, state, &mut data);
    (0..model.nbody()).fold(Force::zero(), |acc, i| {
        let h = body_spatial_inertia(model, i).mul_motion(data.body_vel[i]);
        acc + data.x_world_from_body[i].force_to_parent(h)
    })
}

/// Centre of mass of the whole robot in the world.
pub fn center_of_mass<T: Real>(model: &Model<T>, state: &State<T>) -> Vec3<T> {
    let mut data = Data::new(model, 1);
    fwd_position(model, state, &mut data);
    let mut c = Vec3::zeros();
    for i in 0..model.nbody() {
        let b = &model.body_inertia[i];
        c += data.x_world_from_body[i].point(b.com).scale(b.mass);
    }
    c.scale(T::one() / model.total_mass())
}
