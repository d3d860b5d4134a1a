//! One control step: the stage chain, repeated for each physics substep. Each stage runs over the
//! whole tree in turn; the WGSL twin (step.wgsl) runs the same arithmetic body by body, in one
//! sweep from the base and the ABA's passes up and down (docs/gpu-kernel.md, design B).

use rayon::prelude::*;

use crate::dynamics::aba::fwd_acceleration;
use crate::dynamics::actuation::fwd_actuation;
use crate::dynamics::config::SimConfig;
use crate::dynamics::contact::fwd_contact;
use crate::dynamics::integrate::integrate;
use crate::dynamics::kinematics::{fwd_position, fwd_velocity};
use crate::dynamics::state::{Control, Data, State};
use crate::dynamics::world::World;
use crate::model::Model;
use crate::spatial::{Force, Lane, Mat3Ext, Real};

/// Advances `state` by one control step `cfg.dt` (`cfg.substeps` physics steps), holding the
/// control's targets, in the world `model` and `cfg` describe. `data` is scratch space (its
/// contents afterwards describe the last substep). Returns false if the step produced a
/// non-finite state. A loop of steps builds the [`World`] once and calls [`advance`].
pub fn step<T: Real>(
    model: &Model<T>,
    cfg: &SimConfig<T>,
    state: &mut State<T>,
    control: &Control<T>,
    data: &mut Data<T>,
) -> bool {
    advance(model, cfg, &World::of(model, cfg), state, control, data);
    state.is_finite()
}

/// [`step`] for one value of lanes (one rollout per lane, each in its lane of `world`), without
/// the finiteness check: the stage chain itself, the same for one number and for a vector of
/// lanes.
#[inline(always)]
pub fn advance<L: Lane>(
    model: &Model<L::Elem>,
    cfg: &SimConfig<L::Elem>,
    world: &World<L>,
    state: &mut State<L>,
    control: &Control<L>,
    data: &mut Data<L>,
) {
    let h = cfg.physics_dt();
    for _ in 0..cfg.substeps.max(1) {
        fwd_position(model, state, data);
        fwd_velocity(model, state, data);
        fwd_actuation(model, cfg, world, state, control, data);
        fwd_contact(model, cfg, world, state, data);
        if let Some(push) = &control.push {
            let x = data.x_world_from_body[0];
            let f = x.rot.tr_mul_vec(push.force);
            let p = x.rot.tr_mul_vec(push.point - x.pos);
            data.body_ext_force[0] += Force::at_point(f, p);
        }
        fwd_acceleration(model, cfg, world, state, data);
        integrate(state, data, h);
    }
}

/// Steps a batch of rollouts, each with its own control, on every core. Each rollout is independent,
/// so results do not depend on the number of threads. Returns, per rollout, whether it stayed finite.
pub fn step_batch<T: Real>(
    model: &Model<T>,
    cfg: &SimConfig<T>,
    states: &mut [State<T>],
    controls: &[Control<T>],
) -> Vec<bool> {
    let ngeom = cfg.terrain.ngeom();
    let world = World::of(model, cfg);
    states
        .par_iter_mut()
        .zip(controls.par_iter())
        .map_init(
            || Data::new(model, ngeom),
            |data, (state, control)| {
                advance(model, cfg, &world, state, control, data);
                state.is_finite()
            },
        )
        .collect()
}
