//! `hyq-gpu model`: a robot's bodies, masses, joints with limits and collision spheres.

use anyhow::Result;

use super::load_model;
use crate::args::ModelArgs;

fn fmt_limit(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.4}")
    } else {
        "-".to_string()
    }
}

pub fn run(args: ModelArgs) -> Result<()> {
    let m = load_model(&args.urdf)?;
    println!("robot '{}'", m.name);
    println!(
        "{} bodies, {} joints, {} collision spheres, total mass {:.3} kg",
        m.nbody(),
        m.nq(),
        m.spheres.len(),
        m.total_mass()
    );
    println!("\nbodies (merged links included):");
    println!(
        "  {:>3} {:<28} {:<28} {:>9} {:>28}",
        "#", "body", "parent", "mass kg", "COM in body frame (m)"
    );
    for i in 0..m.nbody() {
        let b = &m.body_inertia[i];
        let parent = if i == 0 {
            "(floating base)".to_string()
        } else {
            m.body_name[m.body_parent[i]].clone()
        };
        println!(
            "  {:>3} {:<28} {:<28} {:>9.4} {:>28}",
            i,
            m.body_name[i],
            parent,
            b.mass,
            format!("({:.4}, {:.4}, {:.4})", b.com.x, b.com.y, b.com.z)
        );
    }
    println!("\njoints:");
    println!(
        "  {:>3} {:<24} {:<11} {:>9} {:>9} {:>9} {:>9} {:>8}",
        "#", "joint", "kind", "lower", "upper", "effort", "velocity", "damping"
    );
    for (j, jt) in m.joints.iter().enumerate() {
        println!(
            "  {:>3} {:<24} {:<11} {:>9} {:>9} {:>9} {:>9} {:>8.3}",
            j,
            jt.name,
            format!("{:?}", jt.kind).to_lowercase(),
            fmt_limit(jt.lower),
            fmt_limit(jt.upper),
            fmt_limit(jt.effort),
            fmt_limit(jt.velocity),
            jt.damping
        );
    }
    println!("\ncollision spheres:");
    println!(
        "  {:>3} {:<24} {:<24} {:>8} {:>28}",
        "#", "link", "body", "radius", "centre in body frame (m)"
    );
    for (k, s) in m.spheres.iter().enumerate() {
        println!(
            "  {:>3} {:<24} {:<24} {:>8.4} {:>28}{}",
            k,
            s.link,
            m.body_name[s.body],
            s.radius,
            format!("({:.4}, {:.4}, {:.4})", s.center.x, s.center.y, s.center.z),
            if s.is_foot { "  foot" } else { "" }
        );
    }
    Ok(())
}
