//! models/hyq2max.urdf (written from the published figures) against IIT's reference URDF.

use hyq_gpu::Model;
use hyq_gpu::dynamics::kinematics::fwd_position;
use hyq_gpu::sim::nominal_pose;
use hyq_gpu::spatial::{Mat3Ext, Vec3Ext};
use hyq_gpu::urdf::load_from_file;
use hyq_gpu::{Data, State};

use crate::common::reference_urdf;

fn ours_and_reference() -> (Model<f64>, Model<f64>) {
    (Model::hyq2max(), load_from_file(reference_urdf()).unwrap())
}

#[test]
fn total_mass_agrees_within_0_1_percent() {
    let (ours, reference) = ours_and_reference();
    let rel = (ours.total_mass() - reference.total_mass()).abs() / reference.total_mass();
    assert!(
        rel < 1e-3,
        "total mass {} vs {}",
        ours.total_mass(),
        reference.total_mass()
    );
    assert!((ours.total_mass() - 80.51).abs() < 1e-9);
}

/// World position of every joint (and the feet) for the joint angles `q`, base at the origin.
fn joint_positions(model: &Model<f64>, q: &[f64]) -> Vec<(String, [f64; 3])> {
    let mut state = State::new(model, 1);
    state.q.copy_from_slice(q);
    let mut data = Data::new(model, 1);
    fwd_position(model, &state, &mut data);
    let mut v: Vec<(String, [f64; 3])> = (1..model.nbody())
        .map(|i| {
            (
                model.joints[i - 1].name.clone(),
                data.x_world_from_body[i].pos.to_f64(),
            )
        })
        .collect();
    for f in &model.frames {
        if f.name.contains("foot") {
            let p = data.x_world_from_body[f.body]
                .compose(&f.x_body_from_frame)
                .pos;
            v.push((f.name.clone(), p.to_f64()));
        }
    }
    v
}

#[test]
fn every_joint_origin_agrees_within_1_mm_at_zero_and_in_the_nominal_pose() {
    let (ours, reference) = ours_and_reference();
    assert_eq!(ours.nq(), reference.nq());
    for q in [vec![0.0; 12], nominal_pose(&ours)] {
        let a = joint_positions(&ours, &q);
        let b = joint_positions(&reference, &q);
        assert_eq!(a.len(), b.len());
        for ((na, pa), (nb, pb)) in a.iter().zip(&b) {
            assert_eq!(na, nb);
            let d = ((pa[0] - pb[0]).powi(2) + (pa[1] - pb[1]).powi(2) + (pa[2] - pb[2]).powi(2))
                .sqrt();
            assert!(d < 1e-3, "{na}: {pa:?} vs {pb:?} ({d:.5} m)");
        }
    }
}

#[test]
fn link_inertias_axes_and_limits_agree() {
    let (ours, reference) = ours_and_reference();
    for i in 0..ours.nbody() {
        let (a, b) = (&ours.body_inertia[i], &reference.body_inertia[i]);
        assert!((a.mass - b.mass).abs() < 1e-9, "{}", ours.body_name[i]);
        assert!((a.com - b.com).norm() < 1e-6, "{} COM", ours.body_name[i]);
        let (ia, ib) = (a.inertia_com.to_f64(), b.inertia_com.to_f64());
        for r in 0..3 {
            for c in 0..3 {
                assert!(
                    (ia[r][c] - ib[r][c]).abs() < 1e-7,
                    "{} inertia",
                    ours.body_name[i]
                );
            }
        }
        assert!((ours.body_axis[i] - reference.body_axis[i]).norm() < 1e-9);
    }
    for (a, b) in ours.joints.iter().zip(&reference.joints) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.effort, b.effort);
        assert_eq!(a.damping, b.damping);
        // The reference carries the KFE-limit bug (hyq2max.md); HAA and HFE limits agree.
        if !a.name.contains("kfe") {
            assert!((a.lower - b.lower).abs() < 1e-3 && (a.upper - b.upper).abs() < 1e-3);
        }
    }
}

#[test]
fn knee_limits_are_the_corrected_published_range() {
    let m = Model::hyq2max();
    for j in m.joints.iter().filter(|j| j.name.contains("kfe")) {
        let (lo, hi) = if j.name.starts_with("lf") || j.name.starts_with("rf") {
            (-2.9147, -0.0349)
        } else {
            (0.0349, 2.9147)
        };
        assert_eq!((j.lower, j.upper), (lo, hi), "{}", j.name);
    }
}

#[test]
fn nominal_pose_puts_the_feet_where_the_figures_say() {
    // hyq2max.md: feet at (+-0.473, +-0.257, -0.574) m from the trunk origin.
    let m = Model::hyq2max();
    let feet: Vec<_> = joint_positions(&m, &nominal_pose(&m))
        .into_iter()
        .filter(|(n, _)| n.contains("foot"))
        .collect();
    assert_eq!(feet.len(), 4);
    for (name, p) in feet {
        assert!((p[0].abs() - 0.473).abs() < 1e-3, "{name} {p:?}");
        assert!((p[1].abs() - 0.257).abs() < 1e-3, "{name} {p:?}");
        assert!((p[2] + 0.574).abs() < 1e-3, "{name} {p:?}");
    }
}

#[test]
fn collision_spheres_cover_feet_knees_thighs_shins_and_trunk() {
    let m = Model::hyq2max();
    let count = |pred: &dyn Fn(&hyq_gpu::model::CollisionSphere<f64>) -> bool| {
        m.spheres.iter().filter(|s| pred(s)).count()
    };
    assert_eq!(
        count(&|s| s.is_foot && (s.radius - 0.02175).abs() < 1e-9),
        4
    );
    assert_eq!(count(&|s| (s.radius - 0.0286).abs() < 1e-9), 4, "knees");
    assert_eq!(
        count(&|s| (s.radius - 0.0364).abs() < 1e-9),
        8,
        "mid-thigh and mid-shin"
    );
    assert_eq!(
        count(&|s| s.link == "trunk" && (s.radius - 0.1).abs() < 1e-9),
        5,
        "trunk"
    );
    assert!(!m.visuals.is_empty());
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
}
