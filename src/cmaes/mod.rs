//! CMA-ES (N. Hansen, "The CMA Evolution Strategy: A Tutorial", arXiv:1604.00772) in f64, with an
//! ask/tell interface over a whole population so a backend can evaluate a generation at once.
//!
//! Constants ([`params::CmaParams`]) are kept apart from the evolving state ([`strategy::Cma`]),
//! as in pycma's `purecma.py`.

pub mod params;
pub mod strategy;

pub use params::CmaParams;
pub use strategy::{Cma, CmaState, MAX_STATE_VALUE, OutOfBounds, StopReason};
