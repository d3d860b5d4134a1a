//! CMA-ES against the reference data: strategy parameters from Hansen's tutorial, and evaluations
//! to f < 1e-8 compared with pycma 4.6.0 (N. Hansen's reference implementation).

use hyq_gpu::cmaes::{Cma, CmaParams};

use crate::common::oracle;

#[test]
fn strategy_parameters_equal_the_tutorial_values() {
    let cases = oracle("cma-parameters.json");
    for c in cases["cases"].as_array().unwrap() {
        let n = c["n"].as_u64().unwrap() as usize;
        let lam = c["lam"].as_u64().unwrap() as usize;
        assert_eq!(CmaParams::default_lambda(n), lam);
        let p = CmaParams::new(n, lam, true);
        assert_eq!(p.mu, c["mu"].as_u64().unwrap() as usize);
        let check = |name: &str, got: f64| {
            let want = c[name].as_f64().unwrap();
            // The oracle is printed to 8 decimals.
            assert!(
                (got - want).abs() <= 5e-7 * want.abs() + 5e-9,
                "n = {n}: {name} = {got}, reference {want}"
            );
        };
        check("mueff", p.mueff);
        check("mueff_minus", p.mueff_minus);
        check("c_c", p.c_c);
        check("c_sigma", p.c_sigma);
        check("d_sigma", p.d_sigma);
        check("c1", p.c1);
        check("c_mu", p.c_mu);
        check("alpha_min", p.alpha_min);
        check("w1", p.weights[0]);
        check("w_mu", p.weights[p.mu - 1]);
        check("w_last", p.weights[lam - 1]);
        check("sum_w", p.sum_weights());
        check("chiN", p.chi_n);
    }
}

#[test]
fn passive_weights_are_zero_beyond_mu() {
    let p = CmaParams::new(10, 10, false);
    assert!(p.weights[5..].iter().all(|&w| w == 0.0));
    assert!((p.sum_weights() - 1.0).abs() < 1e-12);
}

fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

fn ellipsoid(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    x.iter()
        .enumerate()
        .map(|(i, v)| 1e6f64.powf(i as f64 / (n - 1.0)) * v * v)
        .sum()
}

/// Evaluations (whole generations) until the best of a generation is below 1e-8.
fn evals_to_target(f: fn(&[f64]) -> f64, n: usize, lambda: usize, seed: u64) -> usize {
    let mut cma = Cma::new(&vec![3.0; n], 2.0, lambda, true, seed);
    loop {
        let xs = cma.ask();
        let fs: Vec<f64> = xs.iter().map(|x| f(x)).collect();
        cma.tell(&xs, &fs);
        if fs.iter().cloned().fold(f64::INFINITY, f64::min) < 1e-8 {
            return cma.evaluations;
        }
        assert!(cma.evaluations < 2_000_000, "no convergence");
    }
}

#[test]
fn evaluations_to_1e_8_are_within_20_percent_of_pycma() {
    let reference = oracle("cma-reference.json");
    let mut report = vec![];
    for row in reference["table"].as_array().unwrap() {
        let name = row["function"].as_str().unwrap();
        let n = row["dim"].as_u64().unwrap() as usize;
        let lambda = row["lambda"].as_u64().unwrap() as usize;
        let want = row["median_evals_all"].as_f64().unwrap();
        let f = if name == "sphere" { sphere } else { ellipsoid };
        let mut runs: Vec<usize> = (1..=5)
            .map(|seed| evals_to_target(f, n, lambda, seed))
            .collect();
        runs.sort();
        let median = runs[2] as f64;
        let ratio = median / want;
        report.push(format!(
            "{name} n={n} lambda={lambda}: median {median} vs pycma {want} (ratio {ratio:.3})"
        ));
        assert!((0.8..=1.2).contains(&ratio), "{}", report.join("\n"));
    }
    eprintln!("{}", report.join("\n"));
}

#[test]
fn a_run_is_reproducible_from_its_seed_and_from_a_checkpoint() {
    let run = |stop_at: Option<usize>| {
        let mut cma = Cma::new(&[1.0; 12], 0.5, 10, true, 42);
        for g in 0..60 {
            if Some(g) == stop_at {
                let json = serde_json::to_string(&cma.state()).unwrap();
                let state = serde_json::from_str(&json).unwrap();
                cma = Cma::from_state(&state, 10, true);
            }
            let xs = cma.ask();
            let fs: Vec<f64> = xs.iter().map(|x| ellipsoid(x)).collect();
            cma.tell(&xs, &fs);
        }
        cma.state()
    };
    let straight = run(None);
    assert_eq!(straight, run(None));
    assert_eq!(straight, run(Some(23)));
}

#[test]
fn infinite_costs_rank_last_and_do_not_poison_the_search() {
    let mut cma = Cma::new(&[2.0; 5], 1.0, 8, true, 1);
    for _ in 0..200 {
        let xs = cma.ask();
        let fs: Vec<f64> = xs
            .iter()
            .enumerate()
            .map(|(k, x)| {
                if k % 3 == 0 {
                    f64::INFINITY
                } else if k % 5 == 0 {
                    f64::NAN
                } else {
                    sphere(x)
                }
            })
            .collect();
        cma.tell(&xs, &fs);
    }
    assert!(cma.best_cost < 1e-6, "best {}", cma.best_cost);
    assert!(cma.mean.iter().all(|v| v.is_finite()));
}
