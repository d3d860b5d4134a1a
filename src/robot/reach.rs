//! What a robot can reach: its standing height, and how high its trunk can be with a foot on the
//! ground (tasks refuse goals above it).

use crate::model::Model;
use crate::sim::lowest_sphere_point;
use crate::spatial::Quat;

/// Height of the trunk's origin above flat ground when the robot stands level in its nominal
/// pose, its lowest sphere touching the ground (the scenario height `"stand"`), m.
pub fn standing_height(model: &Model<f64>) -> f64 {
    let low = lowest_sphere_point(model, &model.nominal_pose, Quat::identity());
    if low.is_finite() { -low } else { 0.0 }
}

/// The highest the trunk's origin can be while a foot touches the ground, m: for each foot, the
/// lengths along its chain from the trunk's origin (every joint offset, then the foot sphere's
/// centre and radius) add up to the farthest the foot's bottom can be from the origin in any
/// pose (the leg stretched straight down); the largest over the feet.
pub fn max_trunk_height(model: &Model<f64>) -> f64 {
    model
        .spheres
        .iter()
        .filter(|s| s.is_foot)
        .map(|s| {
            let mut length = s.center.norm() + s.radius;
            let mut body = s.body;
            while body != 0 {
                length += model.body_x_parent_from_joint[body].pos.norm();
                body = model.body_parent[body];
            }
            length
        })
        .fold(0.0, f64::max)
}
