fn main() {
    let m = hyq_gpu::Model::hyq2max();
    println!("{} bodies {} mass", m.nbody(), m.total_mass());
}
