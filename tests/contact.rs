//! Ground contact: standing, pushing, dropping, lying on the side, boxes in the ground.
//! Run in f32, the precision the CPU and GPU backends compute in.

use hyq_gpu::dynamics::contact::box_hit;
use hyq_gpu::dynamics::kinematics::fwd_position;
use hyq_gpu::dynamics::{Control, Data, Push, SimConfig, Terrain, TerrainBox, step};
use hyq_gpu::sim::{Scenario, initial_state, lowest_sphere_point};
use hyq_gpu::spatial::{Quat, Vec3};
use hyq_gpu::{Model, State};

fn model() -> Model<f32> {
    Model::hyq2max().cast()
}

fn weight(model: &Model<f32>) -> f64 {
    model.total_mass() as f64 * 9.81
}

/// Foot sphere centres in the world.
fn feet(model: &Model<f32>, state: &State<f32>) -> Vec<Vec3<f32>> {
    let mut data = Data::new(model, 1);
    fwd_position(model, state, &mut data);
    model
        .foot_spheres()
        .iter()
        .map(|&s| data.x_world_from_body[model.spheres[s].body].point(model.spheres[s].center))
        .collect()
}

#[test]
fn standing_under_pd_carries_the_weight_steadily_without_drift() {
    let m = model();
    let cfg = SimConfig::<f32>::default();
    let (mut state, pose) = initial_state(&m, &cfg, Scenario::Stand);
    let start = state.base_pos;
    let control = Control::pd(pose, 600.0, 10.0);
    let mut data = Data::new(&m, 1);
    let (mut zmin, mut zmax) = (f32::INFINITY, f32::NEG_INFINITY);
    let mut worst_force = 0.0f64;
    for k in 0..5000 {
        assert!(
            step(&m, &cfg, &mut state, &control, &mut data),
            "NaN at step {k}"
        );
        if k >= 4000 {
            zmin = zmin.min(state.base_pos.z);
            zmax = zmax.max(state.base_pos.z);
            let rel = (data.total_normal_force as f64 - weight(&m)).abs() / weight(&m);
            worst_force = worst_force.max(rel);
        }
    }
    assert!(
        worst_force < 0.01,
        "normal force off m g by {:.3}%",
        worst_force * 100.0
    );
    assert!(
        zmax - zmin < 1e-3,
        "trunk height moved {:.4} m in the last second",
        zmax - zmin
    );
    let drift =
        ((state.base_pos.x - start.x).powi(2) + (state.base_pos.y - start.y).powi(2)).sqrt();
    assert!(drift < 1e-3, "horizontal drift {drift:.5} m");
}

/// Settles 1 s, pushes the trunk horizontally for 1 s with a force whose line of action passes at
/// the feet's height (so it tests friction, not tipping), then returns how far the feet moved.
fn feet_displacement_under_push(fraction_of_friction_limit: f64) -> f64 {
    let m = model();
    let cfg = SimConfig::<f32>::default();
    let (mut state, pose) = initial_state(&m, &cfg, Scenario::Stand);
    let mut control = Control::pd(pose, 600.0, 10.0);
    let mut data = Data::new(&m, 1);
    for _ in 0..1000 {
        assert!(step(&m, &cfg, &mut state, &control, &mut data));
    }
    let before = feet(&m, &state);
    let force = (fraction_of_friction_limit * 0.9 * weight(&m)) as f32;
    for _ in 0..1000 {
        let com = state.base_pos;
        control.push = Some(Push {
            force: Vec3::new(force, 0.0, 0.0),
            point: Vec3::new(com.x, com.y, 0.02),
        });
        assert!(step(&m, &cfg, &mut state, &control, &mut data));
    }
    let after = feet(&m, &state);
    before
        .iter()
        .zip(&after)
        .map(|(a, b)| ((b.x - a.x).powi(2) + (b.y - a.y).powi(2)).sqrt() as f64)
        .fold(0.0, f64::max)
}

#[test]
fn a_push_below_the_friction_limit_does_not_slide_the_feet() {
    // The legs already press each foot sideways (about 0.3 of the cone when standing), so the
    // robot as a whole starts to slide at about 40% of mu m g; at 30% the feet only deflect their
    // stiction springs (about 0.7 mm).
    let d = feet_displacement_under_push(0.3);
    assert!(
        d < 1e-3,
        "feet moved {d:.4} m under 30% of the friction limit"
    );
}

#[test]
fn a_push_above_the_friction_limit_slides_the_feet() {
    let d = feet_displacement_under_push(1.3);
    assert!(
        d > 0.1,
        "feet moved only {d:.4} m under 130% of the friction limit"
    );
}

/// Simulates `seconds` under PD on the nominal pose; returns the final state, the deepest
/// penetration seen, the last step's data and the largest base speed in each second.
fn settle(
    m: &Model<f32>,
    cfg: &SimConfig<f32>,
    scenario: Scenario,
    seconds: f64,
) -> (State<f32>, f32, Data<f32>, Vec<f32>) {
    let (mut state, pose) = initial_state(m, cfg, scenario);
    let control = Control::pd(pose, 600.0, 10.0);
    let mut data = Data::new(m, cfg.terrain.ngeom());
    let mut deepest = 0.0f32;
    let mut speed = vec![0.0f32; seconds.ceil() as usize];
    for k in 0..(seconds * 1000.0) as usize {
        assert!(
            step(m, cfg, &mut state, &control, &mut data),
            "NaN at step {k}"
        );
        deepest = data.contact_depth.iter().fold(deepest, |a, &d| a.max(d));
        speed[k / 1000] = speed[k / 1000].max(state.base_vel.lin.norm());
    }
    (state, deepest, data, speed)
}

#[test]
fn a_drop_from_30_cm_lands_and_settles() {
    let m = model();
    let cfg = SimConfig::<f32>::default();
    let (standing, _, _, _) = settle(&m, &cfg, Scenario::Stand, 3.0);
    let (state, deepest, data, speed) = settle(&m, &cfg, Scenario::Drop { height: 0.3 }, 5.0);
    // The landing excites a 1.5 Hz fore-aft sway on the PD legs (Kd 10 damps it with a ratio of
    // about 0.08): it must die out.
    assert!(
        speed[4] < 0.01,
        "still moving at {:.4} m/s in the fifth second",
        speed[4]
    );
    assert!(speed[4] < 0.5 * speed[2], "sway not decaying: {speed:?}");
    assert!(
        (state.base_pos.z - standing.base_pos.z).abs() < 5e-3,
        "settled at {:.4} m, standing height {:.4} m",
        state.base_pos.z,
        standing.base_pos.z
    );
    assert!(deepest < 0.02, "penetration {deepest:.4} m on landing");
    let rel = (data.total_normal_force as f64 - weight(&m)).abs() / weight(&m);
    assert!(rel < 0.01);
}

#[test]
fn dropped_on_its_side_it_rests_on_trunk_and_legs() {
    let m = model();
    let cfg = SimConfig::<f32>::default();
    let (state, deepest, data, _) = settle(&m, &cfg, Scenario::Side, 4.0);
    assert!(
        state.base_vel.lin.norm() < 1e-2 && state.base_vel.ang.norm() < 5e-2,
        "still moving"
    );
    assert!(deepest < 0.02, "penetration {deepest:.4} m");
    let touching = |pred: &dyn Fn(&str) -> bool| {
        m.spheres
            .iter()
            .enumerate()
            .any(|(s, sp)| pred(&sp.link) && data.contact_force[s].z > 1.0)
    };
    assert!(
        touching(&|l| l == "trunk"),
        "the trunk does not touch the ground"
    );
    assert!(touching(&|l| l != "trunk"), "no leg touches the ground");
    // Lying down: the trunk is low, not standing.
    assert!(state.base_pos.z < 0.3, "trunk at {:.3} m", state.base_pos.z);
}

#[test]
fn standing_on_a_box_step_rests_on_its_top() {
    let m = model();
    let top = 0.155f32;
    let cfg = SimConfig::<f32> {
        terrain: Terrain {
            ground: true,
            boxes: vec![TerrainBox {
                center: Vec3::new(0.0, 0.0, top - 0.5),
                half_extents: Vec3::new(1.5, 1.5, 0.5),
            }],
        },
        ..SimConfig::default()
    };
    let (mut state, pose) = initial_state(&m, &cfg, Scenario::Stand);
    let low = lowest_sphere_point(&m, &pose, Quat::identity());
    state.base_pos.z = top - low + 0.01;
    let control = Control::pd(pose, 600.0, 10.0);
    let mut data = Data::new(&m, cfg.terrain.ngeom());
    for _ in 0..3000 {
        assert!(step(&m, &cfg, &mut state, &control, &mut data));
    }
    let feet_z: Vec<f32> = feet(&m, &state).iter().map(|p| p.z).collect();
    for z in feet_z {
        assert!(
            (z - (top + 0.02175)).abs() < 5e-3,
            "foot centre at {z:.4}, box top {top}"
        );
    }
    let rel = (data.total_normal_force as f64 - weight(&m)).abs() / weight(&m);
    assert!(rel < 0.01);
}

#[test]
fn box_query_finds_the_nearest_face_inside_and_the_closest_point_outside() {
    let b = TerrainBox {
        center: Vec3::new(0.0f64, 0.0, 0.0),
        half_extents: Vec3::new(1.0, 2.0, 0.5),
    };
    let above = box_hit::<f64>(&b, Vec3::new(0.2, 0.3, 0.8));
    assert!((above.distance - 0.3).abs() < 1e-12 && (above.normal.z - 1.0).abs() < 1e-12);
    let corner = box_hit::<f64>(&b, Vec3::new(2.0, 3.0, 0.5));
    assert!((corner.distance - 2f64.sqrt()).abs() < 1e-12);
    let inside = box_hit::<f64>(&b, Vec3::new(0.9, 0.0, 0.0));
    assert!((inside.distance + 0.1).abs() < 1e-12 && (inside.normal.x - 1.0).abs() < 1e-12);
}

#[test]
fn other_quadrupeds_stand_with_four_substeps() {
    // Lighter legs than HyQ2Max's need a shorter physics step at the default contact damping:
    // 1 ms control steps with 4 substeps (0.25 ms) are stable for all of them.
    for path in crate::common::example_robots() {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if name.contains("kinova") {
            continue; // an arm on the back: not a standing quadruped test
        }
        let m: Model<f32> = hyq_gpu::urdf::load_from_file(&path).unwrap().cast();
        if m.spheres.is_empty() {
            eprintln!("{name}: no collision spheres (mesh-only collision), skipped");
            continue;
        }
        let cfg = SimConfig::<f32> {
            substeps: 4,
            ..SimConfig::default()
        };
        let (mut state, pose) = initial_state(&m, &cfg, Scenario::Stand);
        let control = Control::pd(pose, 600.0, 10.0);
        let mut data = Data::new(&m, 1);
        for k in 0..3000 {
            assert!(
                step(&m, &cfg, &mut state, &control, &mut data),
                "{name}: NaN at step {k}"
            );
        }
        let rel = (data.total_normal_force as f64 - weight(&m)).abs() / weight(&m);
        assert!(
            rel < 0.01,
            "{name}: normal force off m g by {:.2}%",
            rel * 100.0
        );
        assert!(
            state.base_pos.z > 0.2,
            "{name}: trunk at {:.3} m",
            state.base_pos.z
        );
    }
}
