//! Free floating, no gravity, no contact, no damping, zero torque: momentum is conserved and the
//! energy error shrinks with the step at the integrator's order (semi-implicit Euler: first).

use hyq_gpu::dynamics::energy::{kinetic_energy, momentum_world};
use hyq_gpu::dynamics::{Control, Data, SimConfig, Terrain, step};
use hyq_gpu::spatial::{Motion, Vec3};
use hyq_gpu::{Model, State};

/// HyQ2Max with no joint damping and no joint limits.
fn free_model() -> Model<f64> {
    let mut m = Model::hyq2max();
    for j in &mut m.joints {
        j.damping = 0.0;
        j.lower = f64::NEG_INFINITY;
        j.upper = f64::INFINITY;
    }
    m
}

fn initial(model: &Model<f64>) -> State<f64> {
    let mut s = State::new(model, 1);
    s.base_pos = Vec3::new(0.0, 0.0, 1.0);
    s.base_vel = Motion::new(Vec3::new(0.7, -0.4, 0.5), Vec3::new(0.3, 0.2, -0.1));
    for j in 0..model.nq() {
        s.q[j] = 0.3 * ((j as f64) * 1.7).sin();
        s.qd[j] = 2.0 * ((j as f64) * 0.9 + 0.3).cos();
    }
    s
}

struct Drift {
    energy: f64,
    linear: f64,
    angular: f64,
}

/// Runs 1 s at step `dt`; returns the largest relative drifts of energy and momentum.
fn run(dt: f64) -> Drift {
    let model = free_model();
    let cfg = SimConfig {
        dt,
        gravity: Vec3::zeros(),
        terrain: Terrain {
            ground: false,
            boxes: vec![],
        },
        ..SimConfig::default()
    };
    let mut state = initial(&model);
    let e0 = kinetic_energy(&model, &state);
    let h0 = momentum_world(&model, &state);
    let control = Control::passive(model.nq());
    let mut data = Data::new(&model, 1);
    let mut d = Drift {
        energy: 0.0,
        linear: 0.0,
        angular: 0.0,
    };
    let steps = (1.0 / dt).round() as usize;
    for _ in 0..steps {
        assert!(step(&model, &cfg, &mut state, &control, &mut data));
        let e = kinetic_energy(&model, &state);
        let h = momentum_world(&model, &state);
        d.energy = d.energy.max(((e - e0) / e0).abs());
        d.linear = d.linear.max((h.lin - h0.lin).norm() / h0.lin.norm());
        d.angular = d.angular.max((h.ang - h0.ang).norm() / h0.ang.norm());
    }
    d
}

#[test]
fn energy_error_is_first_order_in_the_step() {
    let steps = [1e-3, 5e-4, 2.5e-4];
    let drifts: Vec<Drift> = steps.iter().map(|&dt| run(dt)).collect();
    for (dt, d) in steps.iter().zip(&drifts) {
        eprintln!(
            "dt {dt:.1e}: energy {:.3e}, linear momentum {:.3e}, angular momentum {:.3e}",
            d.energy, d.linear, d.angular
        );
    }
    for w in drifts.windows(2) {
        let ratio = w[0].energy / w[1].energy;
        assert!(
            (1.7..2.4).contains(&ratio),
            "halving the step should halve the energy error (first order), ratio {ratio:.3}"
        );
    }
    assert!(
        drifts[2].energy < 1e-2,
        "energy error {:.3e}",
        drifts[2].energy
    );
}

#[test]
fn momentum_is_conserved_without_external_forces() {
    let coarse = run(1e-3);
    let fine = run(2.5e-4);
    // Semi-implicit Euler in body coordinates conserves momentum up to its truncation error:
    // small, and shrinking with the step.
    assert!(
        fine.linear < 1e-3,
        "linear momentum drift {:.3e}",
        fine.linear
    );
    assert!(
        fine.angular < 1e-3,
        "angular momentum drift {:.3e}",
        fine.angular
    );
    assert!(fine.linear < coarse.linear && fine.angular < coarse.angular);
}
