//! `hyq-gpu model`: a robot's bodies, masses, joints with limits and collision spheres.

use anyhow::Result;

use hyq_gpu::SimConfig;
use hyq_gpu::robot::reach::{max_trunk_height, standing_height};
use hyq_gpu::robot::stability::{Springs, stable_step};

use hyq_gpu::task::step_check::task_step_limit;
use hyq_gpu::task::{RobotChoice, Task};

use super::load_model;
use crate::args::ModelArgs;
use crate::bad_input;

fn fmt_limit(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.4}")
    } else {
        "-".to_string()
    }
}

pub fn run(args: ModelArgs) -> Result<()> {
    let m = load_model(&args.urdf, &args.robot)?;
    println!("robot '{}'", m.name);
    println!(
        "{} bodies, {} joints, {} collision spheres, total mass {:.3} kg",
        m.nbody(),
        m.nq(),
        m.spheres.len(),
        m.total_mass()
    );
    let nominal: Vec<String> = m
        .joints
        .iter()
        .zip(&m.nominal_pose)
        .map(|(j, q)| format!("{} {q:.3}", j.name))
        .collect();
    println!(
        "description '{}': standing height {:.4} m, trunk at most {:.4} m high with a foot down, \
         PD gains kp {} N m/rad, kd {} N m s/rad",
        if m.description.is_empty() {
            "derived"
        } else {
            &m.description
        },
        standing_height(&m),
        max_trunk_height(&m),
        m.gains.kp,
        m.gains.kd
    );
    println!("nominal pose (rad): {}", nominal.join(", "));
    let sim = SimConfig::<f64>::default();
    let limit = stable_step(
        &m,
        &Springs {
            contact: &sim.contact,
            joint_stop: &sim.joint_stop,
            gains: &[(m.gains.kp, m.gains.kd)],
        },
    );
    println!(
        "largest stable physics step at the default contact (stiffness {:e} N/m, damping {:e} N s/m) \
         and the description's gains: {:.3e} s, set by {} (a task's [sim] dt / substeps must not \
         exceed it; optimize checks it in the stiffest world of the task's [robust] ranges)",
        sim.contact.stiffness, sim.contact.damping, limit.step, limit.limited_by
    );
    let pairs: Vec<String> = m
        .mirror_pairs
        .iter()
        .map(|p| {
            format!(
                "{} = {}{}",
                m.joints[p.left].name,
                if p.sign < 0.0 { "-" } else { "" },
                m.joints[p.right].name
            )
        })
        .collect();
    println!(
        "mirror pairs: {}",
        if pairs.is_empty() {
            "none (only the independent map)".to_string()
        } else {
            pairs.join(", ")
        }
    );
    if let Some(name) = &args.task {
        let choice = RobotChoice {
            robot: args.robot.clone(),
            urdf: args.urdf.clone(),
        };
        let task = Task::load_on(name, &choice).map_err(bad_input)?;
        let limit = task_step_limit(&task, &m);
        let step = task.sim.physics_dt();
        println!(
            "task '{}': physics step {:.3e} s (sim.dt {} s / {} substeps); the largest stable one in \
             the stiffest world of its ranges is {:.3e} s, set by {}: {}",
            task.name,
            step,
            task.sim.dt,
            task.sim.substeps,
            limit.step,
            limit.limited_by,
            if step <= limit.step {
                "stable".to_string()
            } else {
                format!(
                    "too long, set substeps = {} or more in its [sim]",
                    (task.sim.dt / limit.step).ceil()
                )
            }
        );
    }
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
            "  {:>3} {:<24} {:<24} {:>8.4} {:>28}{}{}",
            k,
            s.link,
            m.body_name[s.body],
            s.radius,
            format!("({:.4}, {:.4}, {:.4})", s.center.x, s.center.y, s.center.z),
            if s.is_foot { "  foot" } else { "" },
            if s.from_mesh { "  (mesh)" } else { "" }
        );
    }
    Ok(())
}
