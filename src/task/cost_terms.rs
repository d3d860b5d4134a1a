//! The weighted terms of a rollout's cost, one field per `[cost]` weight, and their total.

use serde::{Deserialize, Serialize};

/// Each cost term's contribution (already weighted).
#[serde_with::serde_as]
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CostTerms {
    #[serde_as(as = "crate::lossless::Lossless")]
    pub effort: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub torque_excess: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub limit_violation: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub roll: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub pitch: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub yaw: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub height_below: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub height: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub linear_velocity: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub angular_velocity: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub feet_height: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub feet_off_ground: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub other_contacts: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub trunk_contact: f64,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub settle: f64,
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub foot_force: f64,
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub support_lift: f64,
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub support_flight: f64,
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub friction_excess: f64,
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub foot_force_peak: f64,
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub body_force_peak: f64,
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub still_peak: f64,
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub pose_excess: f64,
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub stance: f64,
    #[serde(default)]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub airborne: f64,
}

impl CostTerms {
    pub fn total(&self) -> f64 {
        self.effort
            + self.torque_excess
            + self.limit_violation
            + self.roll
            + self.pitch
            + self.yaw
            + self.height_below
            + self.height
            + self.linear_velocity
            + self.angular_velocity
            + self.feet_height
            + self.feet_off_ground
            + self.other_contacts
            + self.trunk_contact
            + self.settle
            + self.foot_force
            + self.support_lift
            + self.support_flight
            + self.friction_excess
            + self.foot_force_peak
            + self.body_force_peak
            + self.still_peak
            + self.pose_excess
            + self.stance
            + self.airborne
    }
}
