//! Forward dynamics against Pinocchio 4.1.0 (`pin.aba`) on the reference HyQ2Max URDF.

use hyq_gpu::dynamics::aba::aba;
use hyq_gpu::spatial::{Motion, Quat, QuatExt, Real, Vec3, Vec3Ext};
use hyq_gpu::urdf::load_from_file;
use hyq_gpu::{Model, State};

use crate::common::{oracle, reference_urdf, rel_err, vec3};

/// Runs every oracle case in scalar `T`; returns the worst relative error of the acceleration
/// vector `[base angular; base linear; qdd]`.
fn worst_case_error<T: Real>() -> f64 {
    let cases = oracle("hyq2max_aba_cases.json");
    let model: Model<T> = load_from_file(reference_urdf()).unwrap().cast();
    let g = Vec3::from_f64(vec3(&cases["gravity"]));
    let mut worst = 0.0f64;
    let list = cases["cases"].as_array().unwrap();
    assert_eq!(list.len(), 8);
    for case in list {
        let mut state = State::new(&model, 1);
        state.base_pos = Vec3::from_f64(vec3(&case["base_position"]));
        let qa = case["base_quaternion_xyzw"].as_array().unwrap();
        state.base_quat = Quat::from_xyzw_f64([
            qa[0].as_f64().unwrap(),
            qa[1].as_f64().unwrap(),
            qa[2].as_f64().unwrap(),
            qa[3].as_f64().unwrap(),
        ]);
        state.base_vel = Motion::new(
            Vec3::from_f64(vec3(&case["base_angular_velocity_local"])),
            Vec3::from_f64(vec3(&case["base_linear_velocity_local"])),
        );
        let mut tau = vec![T::zero(); model.nq()];
        for (j, joint) in model.joints.iter().enumerate() {
            state.q[j] = T::of(case["q"][&joint.name].as_f64().unwrap());
            state.qd[j] = T::of(case["qd"][&joint.name].as_f64().unwrap());
            tau[j] = T::of(case["tau"][&joint.name].as_f64().unwrap());
        }
        let (base_acc, qdd) = aba(&model, g, &state, &tau, None);
        let mut got: Vec<f64> = base_acc.ang.to_f64().to_vec();
        got.extend(base_acc.lin.to_f64());
        got.extend(qdd.iter().map(|v| v.as_f64()));
        let mut want: Vec<f64> = vec3(&case["base_angular_acceleration_local"]).to_vec();
        want.extend(vec3(&case["base_linear_acceleration_local"]));
        want.extend(
            model
                .joints
                .iter()
                .map(|j| case["qdd"][&j.name].as_f64().unwrap()),
        );
        worst = worst.max(rel_err(&got, &want));
    }
    worst
}

#[test]
fn aba_f64_matches_pinocchio_within_1e_9() {
    let e = worst_case_error::<f64>();
    eprintln!("f64: worst relative error {e:.2e}");
    assert!(e <= 1e-9, "worst relative error {e:e}");
}

#[test]
fn aba_f32_matches_pinocchio_within_1e_4() {
    let e = worst_case_error::<f32>();
    eprintln!("f32: worst relative error {e:.2e}");
    assert!(e <= 1e-4, "worst relative error {e:e}");
}

#[test]
fn reference_model_mass_matches_the_oracle() {
    let cases = oracle("hyq2max_aba_cases.json");
    let model = load_from_file(reference_urdf()).unwrap();
    let want = cases["total_mass"].as_f64().unwrap();
    assert!((model.total_mass() - want).abs() < 1e-9);
}
