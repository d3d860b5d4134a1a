//! Scratch: run CMA-ES on a task and print progress. `cargo run --release --example try_task -- rear 1 15000`
use hyq_gpu::backend::{Backend, CpuBackend};
use hyq_gpu::cmaes::Cma;
use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::rollout::rollout;
use hyq_gpu::task::success::judge_with_balance;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let task = Task::load(&a[1]).unwrap();
    let seed: u64 = a[2].parse().unwrap();
    let max: usize = a[3].parse().unwrap();
    let pop: usize = a
        .get(4)
        .map(|v| v.parse().unwrap())
        .unwrap_or(task.search.population);
    let sigma0: f64 = a
        .get(5)
        .map(|v| v.parse().unwrap())
        .unwrap_or(task.search.sigma0);
    let problem = Problem::new(&task).unwrap();
    let s = &problem.start;
    println!(
        "start: z {:.3} rpy {:?}",
        s.base_pos.z,
        s.base_rpy().to_f64().map(|v| v.to_degrees())
    );
    let mut be = CpuBackend::new(0).unwrap();
    let mut cma = Cma::new(&problem.initial_params(), sigma0, pop, true, seed);
    let t0 = std::time::Instant::now();
    while cma.evaluations < max {
        let xs = cma.ask();
        let res = be.evaluate(&problem, &xs).unwrap();
        let costs: Vec<f64> = res.iter().map(|r| r.cost).collect();
        cma.tell(&xs, &costs);
        let bi = (0..costs.len())
            .min_by(|&i, &j| costs[i].total_cmp(&costs[j]))
            .unwrap();
        if cma.generation % 20 == 0 || cma.evaluations >= max {
            let r = &res[bi];
            println!(
                "gen {} evals {} best {:.2} sigma {:.4} t {:.1}s | z {:.3} pitch {:.1} v {:.2} w {:.2} touch {:?} terms {:?}",
                cma.generation,
                cma.evaluations,
                costs[bi],
                cma.sigma,
                t0.elapsed().as_secs_f64(),
                r.final_position[2],
                r.final_rpy[1].to_degrees(),
                r.final_linear_velocity
                    .iter()
                    .map(|v| v * v)
                    .sum::<f64>()
                    .sqrt(),
                r.final_angular_velocity
                    .iter()
                    .map(|v| v * v)
                    .sum::<f64>()
                    .sqrt(),
                r.touching
                    .iter()
                    .enumerate()
                    .filter(|(_, t)| **t)
                    .map(|(i, _)| i)
                    .collect::<Vec<_>>(),
                r.terms
            );
        }
        let (sum, st) = rollout(&problem, &xs[bi], None);
        let rep = judge_with_balance(&problem, &sum, &st);
        if rep.success {
            println!(
                "SUCCESS at evals {} gen {} t {:.1}s\n{}",
                cma.evaluations,
                cma.generation,
                t0.elapsed().as_secs_f64(),
                rep
            );
            return;
        }
    }
    let (sum, st) = rollout(
        &problem,
        &cma.best_x.iter().cloned().collect::<Vec<_>>(),
        None,
    );
    println!("final best:\n{}", judge_with_balance(&problem, &sum, &st));
}
