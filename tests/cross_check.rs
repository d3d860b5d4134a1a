//! ABA, RNEA and CRBA agree with each other on random states of every model that loads (f64).

use hyq_gpu::Model;
use hyq_gpu::State;
use hyq_gpu::dynamics::aba::aba;
use hyq_gpu::dynamics::crba::crba;
use hyq_gpu::dynamics::rnea::rnea;
use hyq_gpu::spatial::{
    Force, Mat3, Mat3Ext, Motion, Quat, QuatExt, RigidInertia, Transform, Vec3, Vec3Ext,
};
use hyq_gpu::urdf::load_from_file;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use crate::common::{example_robots, reference_urdf};

fn rv(rng: &mut StdRng, s: f64) -> Vec3<f64> {
    Vec3::new(
        rng.random_range(-s..s),
        rng.random_range(-s..s),
        rng.random_range(-s..s),
    )
}

fn random_state(model: &Model<f64>, rng: &mut StdRng) -> State<f64> {
    let mut s = State::new(model, 1);
    s.base_pos = rv(rng, 1.0);
    s.base_quat = Quat::from_xyzw_f64([
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    ])
    .renormalized();
    s.base_vel = Motion::new(rv(rng, 2.0), rv(rng, 2.0));
    for j in 0..model.nq() {
        s.q[j] = rng.random_range(-3.0..3.0);
        s.qd[j] = rng.random_range(-5.0..5.0);
    }
    s
}

fn models() -> Vec<(String, Model<f64>)> {
    let mut v = vec![
        ("models/hyq2max.urdf".to_string(), Model::hyq2max()),
        (
            "reference hyq2max".to_string(),
            load_from_file(reference_urdf()).unwrap(),
        ),
    ];
    for path in example_robots() {
        v.push((
            path.display().to_string(),
            load_from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
        ));
    }
    v
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn max_abs(a: &[f64]) -> f64 {
    a.iter().map(|x| x.abs()).fold(1.0, f64::max)
}

#[test]
fn rnea_inverts_aba_on_every_model() {
    let g = Vec3::new(0.0, 0.0, -9.81);
    for (name, model) in models() {
        let mut rng = StdRng::seed_from_u64(7);
        for _ in 0..20 {
            let state = random_state(&model, &mut rng);
            let tau: Vec<f64> = (0..model.nq())
                .map(|_| rng.random_range(-50.0..50.0))
                .collect();
            let ext: Vec<Force<f64>> = (0..model.nbody())
                .map(|_| Force {
                    ang: rv(&mut rng, 5.0),
                    lin: rv(&mut rng, 50.0),
                })
                .collect();
            let (base_acc, qdd) = aba(&model, g, &state, &tau, Some(&ext));
            let (base_wrench, tau_back) = rnea(&model, g, &state, base_acc, &qdd, Some(&ext));
            let e = max_abs_diff(&tau_back, &tau) / max_abs(&tau);
            assert!(
                e < 1e-10,
                "{name}: RNEA(ABA(tau)) differs from tau by {e:e}"
            );
            let w = base_wrench.ang.max_abs().max(base_wrench.lin.max_abs());
            assert!(
                w < 1e-9,
                "{name}: free-floating base wrench {w:e} is not zero"
            );
        }
    }
}

#[test]
fn mass_matrix_route_agrees_with_aba_on_every_model() {
    let g = Vec3::new(0.0, 0.0, -9.81);
    for (name, model) in models() {
        let mut rng = StdRng::seed_from_u64(11);
        let n = 6 + model.nq();
        for _ in 0..20 {
            let state = random_state(&model, &mut rng);
            let tau: Vec<f64> = (0..model.nq())
                .map(|_| rng.random_range(-50.0..50.0))
                .collect();
            // H a = [0; tau] - C(q, v),  C = RNEA(q, v, a = 0).
            let h = crba(&model, &state);
            let (c_base, c_joint) = rnea(
                &model,
                g,
                &state,
                Motion::zero(),
                &vec![0.0; model.nq()],
                None,
            );
            let hm = nalgebra::DMatrix::from_fn(n, n, |r, c| h[r][c]);
            assert!(
                (&hm - hm.transpose()).abs().max() < 1e-12 * hm.abs().max(),
                "{name}: mass matrix is not symmetric"
            );
            let mut rhs = nalgebra::DVector::zeros(n);
            let cb = [
                c_base.ang.x,
                c_base.ang.y,
                c_base.ang.z,
                c_base.lin.x,
                c_base.lin.y,
                c_base.lin.z,
            ];
            for r in 0..6 {
                rhs[r] = -cb[r];
            }
            for j in 0..model.nq() {
                rhs[6 + j] = tau[j] - c_joint[j];
            }
            let chol = hm
                .clone()
                .cholesky()
                .unwrap_or_else(|| panic!("{name}: H is not positive definite"));
            let a = chol.solve(&rhs);
            let (base_acc, qdd) = aba(&model, g, &state, &tau, None);
            let mut want = vec![
                base_acc.ang.x,
                base_acc.ang.y,
                base_acc.ang.z,
                base_acc.lin.x,
                base_acc.lin.y,
                base_acc.lin.z,
            ];
            want.extend(&qdd);
            let got: Vec<f64> = a.iter().cloned().collect();
            let e = max_abs_diff(&got, &want) / max_abs(&want);
            assert!(e < 1e-10, "{name}: CRBA route differs from ABA by {e:e}");
        }
    }
}

#[test]
fn articulated_inertia_transform_equals_moving_the_rigid_body() {
    let mut rng = StdRng::seed_from_u64(3);
    for _ in 0..50 {
        let body = RigidInertia {
            mass: rng.random_range(0.1..10.0),
            com: rv(&mut rng, 0.5),
            inertia_com: Mat3::from_diagonal(&Vec3::new(0.3, 0.2, 0.25)),
        };
        let rpy = rv(&mut rng, 3.0);
        let x = Transform::new(Mat3::from_rpy(rpy.x, rpy.y, rpy.z), rv(&mut rng, 1.0));
        let a = body.to_spatial().to_parent(&x).to_dense();
        let b = body.transformed(&x).to_spatial().to_dense();
        for r in 0..6 {
            for c in 0..6 {
                assert!(
                    (a[r][c] - b[r][c]).abs() < 1e-12,
                    "entry ({r},{c}): {} vs {}",
                    a[r][c],
                    b[r][c]
                );
            }
        }
    }
}
