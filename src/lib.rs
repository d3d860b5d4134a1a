#![doc = include_str!("../README.md")]
// Tree passes are index loops over `body_parent`, as they will be in the WGSL.
#![allow(clippy::needless_range_loop)]

pub mod backend;
pub mod cmaes;
pub mod durable;
pub mod dynamics;
pub mod error;
pub mod gpu;
pub mod library;
pub mod lossless;
pub mod model;
pub mod policy;
pub mod report;
pub mod robot;
pub mod run;
pub mod sim;
pub mod spatial;
pub mod task;
pub mod urdf;

pub use dynamics::{Control, Data, SimConfig, State, step, step_batch};
pub use error::{ModelError, SimError};
pub use model::Model;
