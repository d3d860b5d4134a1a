use hyq_gpu::dynamics::{Control, Data, SimConfig, step};
use hyq_gpu::sim::{Scenario, initial_state};
use hyq_gpu::Model;
fn env(k: &str, d: f64) -> f64 { std::env::var(k).ok().and_then(|v| v.parse().ok()).unwrap_or(d) }
fn main() {
    let model = Model::hyq2max();
    let mut cfg = SimConfig::<f64>::default();
    cfg.substeps = env("SUB", 1.0) as usize; cfg.dt = env("DT", 1e-3);
    cfg.contact.damping = env("CN", 1e3);
    cfg.contact.tangential_damping = env("CT", 1e3);
    cfg.contact.tangential_stiffness = env("KT", 1e5);
    let (mut state, pose) = initial_state(&model, &cfg, Scenario::Stand);
    let control = Control::pd(pose.clone(), env("KP", 600.0), env("KD", 10.0));
    let mut data = Data::new(&model, 1);
    let mut fmin: f64 = 1e9; let mut fmax: f64 = 0.0; let mut z0 = 0.0; let mut x0 = 0.0;
    let (mut zmin, mut zmax) = (1e9f64, -1e9f64);
    let n = (5.0 / cfg.dt).round() as usize; for k in 0..n {
        step(&model, &cfg, &mut state, &control, &mut data);
        if k == n * 4 / 5 - 1 { z0 = state.base_pos.z; x0 = state.base_pos.x; }
        if k >= n * 4 / 5 { fmin = fmin.min(data.total_normal_force); fmax = fmax.max(data.total_normal_force);
            zmin = zmin.min(state.base_pos.z); zmax = zmax.max(state.base_pos.z); }
    }
    let mg = model.total_mass() * 9.81;
    for &f in &model.foot_spheres() { let c = data.contact_force[f]; println!("foot {} f ({:.1},{:.1},{:.1}) anchor {:?}", model.spheres[f].link, c.x, c.y, c.z, state.anchors[f].point); }
    let s0 = initial_state(&model, &cfg, Scenario::Stand).0;
    let mut d0 = Data::new(&model, 1);
    hyq_gpu::dynamics::kinematics::fwd_position(&model, &s0, &mut d0);
    for &f in &model.foot_spheres() { let sp = &model.spheres[f]; let p = d0.x_world_from_body[sp.body].point(sp.center) - s0.base_pos; println!("nominal foot {} at ({:.4},{:.4},{:.4}) base z {:.4}", sp.link, p.x, p.y, p.z, s0.base_pos.z); }
    println!("last second: F {:.2}..{:.2} (mg {:.2}) z {:.5}..{:.5} (z0 {:.5}) drift x total {:.5} last-s {:.6}", fmin, fmax, mg, zmin, zmax, z0, state.base_pos.x, state.base_pos.x - x0);
}
#[allow(dead_code)]
fn unused() {}
