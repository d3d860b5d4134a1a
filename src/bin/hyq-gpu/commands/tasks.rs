//! `hyq-gpu tasks`: the built-in tasks with their search settings.

use anyhow::Result;

use hyq_gpu::policy::ParamMap;
use hyq_gpu::task::{BUILTIN, Task};

use crate::bad_input;

pub fn run() -> Result<()> {
    for (name, text) in BUILTIN {
        let t = Task::from_toml(text, name).map_err(bad_input)?;
        let model = t.load_model().map_err(bad_input)?;
        let map = ParamMap::new(
            t.policy.map,
            &model.mirror_pairs,
            model.nq(),
            t.policy.kernels,
        )
        .map_err(bad_input)?;
        println!("{name:<14} {}", t.description);
        println!(
            "{:<14} population {}, sigma0 {}, budget {} rollouts, {} parameters ({:?} map)",
            "",
            t.search.population,
            t.search.sigma0,
            t.search.max_evals,
            map.nparams(),
            t.policy.map
        );
    }
    println!(
        "\nA task file (TOML) with the same fields can be passed to --task; `hyq-gpu optimize` stores the resolved task in its run directory as task.toml."
    );
    Ok(())
}
