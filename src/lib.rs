//! hyq-gpu: dynamic-motion synthesis for legged robots.
//!
//! This crate holds the robot model ([`model`]), the floating-base dynamics with ground contact
//! ([`dynamics`]), the scenarios built on them ([`sim`]) and the spatial algebra underneath
//! ([`spatial`]). See the README for a tour of the API.

pub mod dynamics;
pub mod error;
pub mod model;
pub mod sim;
pub mod spatial;

pub use dynamics::{Control, Data, SimConfig, State, step, step_batch};
pub use error::{ModelError, SimError};
pub use model::Model;
