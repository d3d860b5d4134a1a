//! What a rollout reports: its cost, the cost's terms, the final state and what the success
//! checks read (peaks, seconds off the ground or beyond the limits), in f64.

use serde::{Deserialize, Serialize};

use crate::task::cost_terms::CostTerms;

/// What a rollout reports besides its cost.
#[serde_with::serde_as]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RolloutSummary {
    /// Total cost (infinite if the rollout went non-finite).
    #[serde_as(as = "crate::lossless::Lossless")]
    pub cost: f64,
    pub terms: CostTerms,
    /// Trunk position at T, m.
    #[serde_as(as = "[crate::lossless::Lossless; 3]")]
    pub final_position: [f64; 3],
    /// Trunk roll, pitch, yaw at T, rad.
    #[serde_as(as = "[crate::lossless::Lossless; 3]")]
    pub final_rpy: [f64; 3],
    /// Trunk linear and angular velocity at T, world frame.
    #[serde_as(as = "[crate::lossless::Lossless; 3]")]
    pub final_linear_velocity: [f64; 3],
    #[serde_as(as = "[crate::lossless::Lossless; 3]")]
    pub final_angular_velocity: [f64; 3],
    /// Largest |PD demand| / torque limit over the rollout (the torque delivered is clamped to
    /// the limit; the demand is what the policy asked for).
    #[serde_as(as = "crate::lossless::Lossless")]
    pub peak_torque_ratio: f64,
    /// Largest contact force on any foot during the policy, N.
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub peak_foot_force: f64,
    /// Largest contact force on the robot's other parts (every sphere not a foot's, summed)
    /// during the policy, N.
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub peak_body_force: f64,
    /// Seconds the support feet spent off the ground during the policy, summed over them.
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub support_flight_seconds: f64,
    /// Peak |v| and |omega| of the trunk over the last `success.still_window` seconds (0 without).
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub still_linear_velocity: f64,
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub still_angular_velocity: f64,
    /// Seconds during the policy with nothing of the robot touching anything: a flight.
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub airborne_seconds: f64,
    /// Seconds beyond a joint limit, summed over joints.
    #[serde_as(as = "crate::lossless::Lossless")]
    pub limit_violation_seconds: f64,
    /// Those after the success check's grace period (`success.limit_grace`).
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub late_limit_seconds: f64,
    /// Seconds with the trunk touching.
    #[serde_as(as = "crate::lossless::Lossless")]
    pub trunk_contact_seconds: f64,
    /// Whether each collision sphere touches at T.
    pub touching: Vec<bool>,
    /// Whether the rollout went non-finite.
    pub non_finite: bool,
}
