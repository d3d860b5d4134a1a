//! The checkpoint reader on any text: a checkpoint or a typed error. One that fits the task
//! (the checks of `--resume`) continues: CMA-ES asks finite candidates and takes their costs.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

use hyq_gpu::cmaes::Cma;
use hyq_gpu::run;

/// The corpus's checkpoints are of rear with one kernel per policy (6 parameters), population 4.
const DIMS: usize = 6;
const POPULATION: usize = 4;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz/checkpoint.json");
    let Ok(ck) = run::parse_checkpoint(text, path) else {
        return;
    };
    let written = serde_json::to_string(&ck).expect("a checkpoint serialises");
    let back = run::parse_checkpoint(&written, path).expect("a checkpoint's own JSON reads back");
    assert_eq!(serde_json::to_string(&back).unwrap(), written);
    if run::check_checkpoint(Path::new("fuzz"), &ck, DIMS, POPULATION, 2).is_err() {
        return;
    }
    let mut cma = Cma::from_state(&ck.cma, ck.population, false);
    for g in 0..2 {
        let xs = cma.ask();
        assert!(
            xs.iter().flatten().all(|v| v.is_finite()),
            "a non-finite candidate"
        );
        let costs: Vec<f64> = (0..xs.len()).map(|i| ((i * 7 + g) % 5) as f64).collect();
        cma.tell(&xs, &costs);
    }
});
