//! Floating-base rigid-body dynamics with ground contact, on the CPU.
//!
//! One physics step is a chain of named stages (the same names appear in the WGSL backend):
//!
//! 1. [`kinematics::fwd_position`]: joint transforms and body poses in the world;
//! 2. [`kinematics::fwd_velocity`]: body velocities and velocity-product accelerations;
//! 3. [`actuation::fwd_actuation`]: PD torques clamped to the effort limits, joint damping and
//!    joint-limit stops;
//! 4. [`contact::fwd_contact`]: sphere-terrain penalty contact with Coulomb friction;
//! 5. [`aba::fwd_acceleration`]: the articulated-body algorithm (base and joint accelerations);
//! 6. [`integrate::integrate`]: semi-implicit Euler.
//!
//! [`step::step`] runs them for one control step (with physics substeps). What a randomised world
//! changes (inertias, torque limits, contact) the stages read from a [`world::World`], one per
//! lane.

pub mod aba;
pub mod actuation;
pub mod config;
pub mod contact;
pub mod crba;
pub mod energy;
pub mod integrate;
pub mod kinematics;
pub mod rnea;
pub mod state;
pub mod step;
pub mod world;

pub use config::{ContactParams, JointStopParams, SimConfig, Terrain, TerrainBox};
pub use state::{Anchor, Control, Data, Push, State};
pub use step::{advance, step, step_batch};
pub use world::{World, WorldBody};
