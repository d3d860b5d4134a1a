use hyq_gpu::dynamics::{Control, Data, SimConfig, step};
use hyq_gpu::sim::{Scenario, initial_state};
use hyq_gpu::spatial::Scalar;
use hyq_gpu::Model;
fn run<T: Scalar>() {
    let m: Model<T> = Model::hyq2max().cast();
    let cfg = SimConfig::<T>::default();
    let (mut state, pose) = initial_state(&m, &cfg, Scenario::Drop { height: 0.3 });
    let control = Control::pd(pose, T::of(600.0), T::of(10.0));
    let mut data = Data::new(&m, 1);
    let fs = m.foot_spheres();
    for k in 0..6000 { step(&m, &cfg, &mut state, &control, &mut data);
        if k >= 3000 && k % 50 == 0 { print!("t {:.2} v ({:+.4},{:+.4},{:+.4}) w {:+.4} x {:.5} |", state.time, state.base_vel.lin.x.as_f64(), state.base_vel.lin.y.as_f64(), state.base_vel.lin.z.as_f64(), state.base_vel.ang.norm().as_f64(), state.base_pos.x.as_f64());
          for &f in &fs { let c = data.contact_force[f]; print!(" {:.2}", ((c.x*c.x+c.y*c.y).sqrt()/c.z).as_f64()); } println!(); } }
}
fn main() { run::<f64>(); }
