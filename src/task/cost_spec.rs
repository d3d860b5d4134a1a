//! The `[cost]` table: the weight of every term of a rollout's cost (paper eq. 3 and our shaping
//! terms), each defaulting to 0. [`crate::task::rollout::summarize`] computes the terms.

use serde::{Deserialize, Serialize};

/// Cost weights (paper eq. 3 and our shaping terms); every term defaults to 0.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CostSpec {
    /// x mean over the policy of sum_j |tau_j| (N m).
    pub effort: f64,
    /// x mean over the policy of sum_j max(0, |demanded tau_j| / limit_j - 1).
    pub torque_excess: f64,
    /// x seconds spent beyond a joint limit (less `limit_margin`), summed over joints.
    pub limit_violation: f64,
    /// Margin inside every joint limit from which `limit_violation` counts, rad (0: the limit
    /// itself): a motion that keeps clear of its stops still clears them in a world that pushes it
    /// a little further. The success check and the reports use the limits themselves.
    pub limit_margin: f64,
    /// x (roll_T - roll*)^2 (rad^2).
    pub roll: f64,
    /// x (pitch_T - pitch*)^2.
    pub pitch: f64,
    /// x (yaw_T - yaw*)^2.
    pub yaw: f64,
    /// x max(0, z* - z_T)^2 (m^2).
    pub height_below: f64,
    /// x (z_T - z*)^2.
    pub height: f64,
    /// x |v_T|^2 (trunk linear velocity, m^2/s^2).
    pub linear_velocity: f64,
    /// x |omega_T|^2 (trunk angular velocity).
    pub angular_velocity: f64,
    /// x sum over feet of (foot height above the terrain at T)^2.
    pub feet_height: f64,
    /// x number of the success spec's `feet_on_ground` that do not touch at T.
    pub feet_off_ground: f64,
    /// x number of other collision spheres touching at T (a knee, a shin, the trunk).
    pub other_contacts: f64,
    /// x seconds with a trunk sphere touching during the policy.
    pub trunk_contact: f64,
    /// x mean of |v|^2 + |omega|^2 of the trunk over the last `settle_window` seconds (rewards
    /// arriving at rest, not passing through the goal).
    pub settle: f64,
    /// Length of that window, s (0: the last step only).
    pub settle_window: f64,
    /// x integral over the policy of sum over feet of max(0, |F_foot| / max_foot_force - 1) (s).
    pub foot_force: f64,
    /// x max(0, peak |F_foot| over the policy / max_foot_force - 1): what the success check
    /// looks at (a 1 ms landing spike costs `foot_force` next to nothing).
    pub foot_force_peak: f64,
    /// x max(0, peak contact force on the robot's parts other than its feet over the policy /
    /// `success.max_body_force` - 1): a knock on the trunk or a knee, what the check looks at.
    #[serde(default)]
    pub body_force_peak: f64,
    /// Share of the force limits below them from which `foot_force_peak` and `body_force_peak`
    /// count (0: the limits themselves; 0.2: from 80% of them, per limit over): a motion that
    /// takes just under the limit in the nominal world takes more on a stiffer, more damped
    /// ground. The success checks use the limits themselves.
    #[serde(default)]
    pub force_margin: f64,
    /// x the trunk's peak speeds where the success check reads them (over
    /// `success.still_window`, else at T) beyond its limits, the sum of
    /// max(0, |v| / max_linear_velocity - 1) and max(0, |omega| / max_angular_velocity - 1).
    /// The settle cost is a mean square: a stance still moving at 0.5 m/s in the window cost it
    /// next to nothing against a 0.1 m/s check.
    #[serde(default)]
    pub still_peak: f64,
    /// Share of the still checks' limits below them from which `still_peak` counts (0: the
    /// limits themselves; 0.5: from half of them, per limit over): a stance that is just still
    /// enough in the nominal world is not in worlds a little softer or later. The success check
    /// uses the limits themselves.
    #[serde(default)]
    pub still_margin: f64,
    /// x the final pose's errors beyond the success tolerances, in tolerances: the sum of
    /// max(0, |e| / tolerance - 1) over roll, pitch and height where `success` sets their
    /// tolerances. The roll and pitch costs are squares of radians: a stance pitched 7.7 deg
    /// against a 3 deg tolerance cost 18 where one within it costs 2.7.
    #[serde(default)]
    pub pose_excess: f64,
    /// Share of the pose tolerances inside them from which `pose_excess` counts (0: the
    /// tolerances themselves; 0.5: from half of them, per tolerance over): a rear pitched 2.9 deg
    /// off a 3 deg tolerance in one world is 3.5 deg off in a world a little heavier. The success
    /// check uses the tolerances themselves.
    #[serde(default)]
    pub pose_margin: f64,
    /// x the mean over the last `stance_window` seconds of the trunk's pose error in the success
    /// check's tolerances: (tilt from the goal's up direction / the smaller of the roll and pitch
    /// tolerances)^2 + (height error / `height_tolerance`)^2 + (shortfall below `height_min` /
    /// (goal height - `height_min`))^2, each where `success` sets it. A motion that reaches its
    /// pose in the last instant is still on its way there in a world a little slower.
    #[serde(default)]
    pub stance: f64,
    /// Length of that window, s.
    #[serde(default)]
    pub stance_window: f64,
    /// x integral over the policy of the height of the success spec's `support_feet` above the
    /// terrain, summed over those feet (m s): a foot lifted 1 cm for 1 s adds 0.01.
    pub support_lift: f64,
    /// x seconds during the policy that a `support_feet` foot is off the ground, summed over those
    /// feet: what `success.max_support_flight` counts, however low the foot (a foot skimming the
    /// ground at 0.1 mm costs `support_lift` next to nothing).
    pub support_flight: f64,
    /// x seconds during the policy with nothing of the robot touching anything (a flight): what
    /// `success.max_airborne` counts.
    pub airborne: f64,
    /// x integral over the policy of sum over foot contacts of max(0, |F_t| - friction_ratio F_n)
    /// / the robot's weight (s): friction the motion demands beyond `friction_ratio`. A foot
    /// that needs the whole friction cone slides as soon as the ground is a little slicker.
    pub friction_excess: f64,
    /// The friction coefficient the motion may use, |F_t| / F_n (below the lowest friction a
    /// real ground may have: `[robust]`'s, say); 0 with `friction_excess` 0.
    pub friction_ratio: f64,
}
