//! Finds the largest stable physics step for the default contact and PD settings.
//!
//! For each step size it runs the three scenarios (stand, drop from 0.3 m, lie on the side) for
//! 6 s with one substep and calls the step stable if the state stays finite, no sphere penetrates
//! more than 2 cm, and over the last second the robot is at rest (total normal force within 1% of
//! m g at every step, base speed under 1 cm/s).
//!
//! Run: `cargo run --release --example stable_step`

use hyq_gpu::Model;
use hyq_gpu::dynamics::{Control, Data, SimConfig, step};
use hyq_gpu::sim::{Scenario, initial_state};

fn stable(model: &Model<f32>, dt: f64, scenario: Scenario) -> Result<(), String> {
    let cfg = SimConfig::<f32> {
        dt: dt as f32,
        ..SimConfig::default()
    };
    let (mut state, pose) = initial_state(model, &cfg, scenario);
    let control = Control::pd(pose, 600.0, 10.0);
    let mut data = Data::new(model, 1);
    let steps = (6.0 / dt).round() as usize;
    let weight = model.total_mass() as f64 * 9.81;
    let (mut worst_force, mut worst_speed, mut deepest) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..steps {
        if !step(model, &cfg, &mut state, &control, &mut data) {
            return Err(format!("non-finite at t = {:.3} s", state.time));
        }
        deepest = data
            .contact_depth
            .iter()
            .fold(deepest, |a, &d| a.max(d as f64));
        if k * 6 >= steps * 5 {
            worst_force = worst_force.max((data.total_normal_force as f64 - weight).abs() / weight);
            worst_speed = worst_speed.max(state.base_vel.lin.norm() as f64);
        }
    }
    if deepest > 0.02 {
        return Err(format!("penetration {deepest:.3} m"));
    }
    if worst_force > 0.01 || worst_speed > 0.01 {
        return Err(format!(
            "not at rest: normal force off by {:.1}%, speed {:.3} m/s",
            worst_force * 100.0,
            worst_speed
        ));
    }
    Ok(())
}

fn main() {
    let model: Model<f32> = Model::hyq2max().cast();
    println!(
        "{:>8}  {:<40} {:<40} {:<40}",
        "dt (ms)", "stand", "drop 0.3 m", "side"
    );
    for dt_ms in [0.5, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 2.0] {
        let dt = dt_ms * 1e-3;
        let r: Vec<String> = [
            Scenario::Stand,
            Scenario::Drop { height: 0.3 },
            Scenario::Side,
        ]
        .iter()
        .map(|&s| match stable(&model, dt, s) {
            Ok(()) => "stable".to_string(),
            Err(e) => e,
        })
        .collect();
        println!("{dt_ms:>8.2}  {:<40} {:<40} {:<40}", r[0], r[1], r[2]);
    }
}
