use hyq_gpu::dynamics::kinematics::fwd_position;
use hyq_gpu::dynamics::{Control, Data, Push, SimConfig, step};
use hyq_gpu::sim::{Scenario, initial_state};
use hyq_gpu::Model;
fn main() {
    let m: Model<f32> = Model::hyq2max().cast();
    let cfg = SimConfig::<f32>::default();
    let w = m.total_mass() * 9.81;
    for frac in [0.2f32, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2] {
        let (mut state, pose) = initial_state(&m, &cfg, Scenario::Stand);
        let mut control = Control::pd(pose, 600.0, 10.0);
        let mut data = Data::new(&m, 1);
        for _ in 0..1000 { step(&m, &cfg, &mut state, &control, &mut data); }
        let fs = m.foot_spheres();
        let pos = |data: &mut Data<f32>, state: &hyq_gpu::State<f32>| { fwd_position(&m, state, data); fs.iter().map(|&s| data.x_world_from_body[m.spheres[s].body].point(m.spheres[s].center)).collect::<Vec<_>>() };
        let before = pos(&mut data, &state);
        let mut maxratio = vec![0.0f32; 4];
        for _ in 0..1000 {
            control.push = Some(Push { force: hyq_gpu::spatial::Vec3::new(frac * 0.9 * w, 0.0, 0.0), point: hyq_gpu::spatial::Vec3::new(state.base_pos.x, state.base_pos.y, 0.02) });
            step(&m, &cfg, &mut state, &control, &mut data);
            for (k, &s) in fs.iter().enumerate() { let c = data.contact_force[s]; maxratio[k] = maxratio[k].max((c.x*c.x+c.y*c.y).sqrt()/c.z.max(1e-6)); }
        }
        let after = pos(&mut data, &state);
        let d: Vec<f32> = before.iter().zip(&after).map(|(a, b)| (b.x - a.x)).collect();
        println!("frac {frac}: feet dx {:?} max ft/fn {:?} base dx {:.4} pitch {:.3}", d, maxratio, state.base_pos.x, state.base_rpy().y);
    }
    // drop
    let (mut state, pose) = initial_state(&m, &cfg, Scenario::Drop { height: 0.3 });
    let control = Control::pd(pose, 600.0, 10.0);
    let mut data = Data::new(&m, 1);
    for k in 0..5000 { step(&m, &cfg, &mut state, &control, &mut data); if k % 500 == 0 { println!("drop t {:.2} z {:.4} v {:.4} w {:.4} x {:.4} F {:.1}", state.time, state.base_pos.z, state.base_vel.lin.norm(), state.base_vel.ang.norm(), state.base_pos.x, data.total_normal_force); } }
}
