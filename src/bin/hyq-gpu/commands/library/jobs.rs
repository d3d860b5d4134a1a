//! `library slurm` and `library k8s`: the cluster's job files.

use std::path::Path;

use anyhow::{Context, Result};

use hyq_gpu::library::run::{Shard, plan_for};
use hyq_gpu::library::scripts;
use hyq_gpu::library::spec::LibrarySpec;

use super::super::classify_run_error;
use super::classify;
use crate::args::library::{LibraryK8sArgs, LibrarySlurmArgs};
use crate::bad_input;

fn absolute(p: &Path) -> String {
    std::path::absolute(p)
        .unwrap_or_else(|_| p.to_path_buf())
        .display()
        .to_string()
}

/// The spec planned for its shards (`--shards`, else its own `shards`, else 4; a count the spec
/// does not plan for is refused by `plan_for`), and its text. Every entry's task is built now: a
/// bad entry fails here, not on the cluster.
fn spec_and_shards(path: &Path, flag: Option<usize>) -> Result<(LibrarySpec, usize, String)> {
    let own = LibrarySpec::load(path).map_err(classify)?.shards;
    let count = flag.or(own).unwrap_or(4);
    let (plan, text) = plan_for(path, Some(Shard { index: 0, count })).map_err(classify)?;
    Ok((plan.spec, count, text))
}

pub fn slurm(args: LibrarySlurmArgs) -> Result<()> {
    let (spec, shards, _) = spec_and_shards(&args.spec, args.shards)?;
    let binary = std::env::current_exe().context("finding the hyq-gpu binary")?;
    let out = absolute(&args.out);
    let options = scripts::SlurmOptions {
        binary: binary.display().to_string(),
        spec: absolute(&args.spec),
        out: out.clone(),
        shards,
        cpus_per_task: args.cpus,
        time: args.time.clone(),
        partition: args.partition.clone(),
        gpu: args.gpu,
    };
    let script = scripts::slurm_script(&spec, &options);
    // Slurm does not make the folder of --output.
    let logs = args.out.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("making {}", logs.display()))?;
    let path = args
        .script
        .clone()
        .unwrap_or_else(|| args.out.join("library.sbatch"));
    hyq_gpu::run::write_atomic(&path, script.as_bytes()).map_err(classify_run_error)?;
    for f in scripts::named_files(&spec) {
        eprintln!("note: the spec names {f}; every node must see it at that path");
    }
    println!(
        "wrote {} ({} array tasks, one per shard); submit it with `sbatch {}`, then merge with \
         `hyq-gpu library merge {out}/merged {out}/shards/*`",
        path.display(),
        shards,
        path.display()
    );
    Ok(())
}

pub fn k8s(args: LibraryK8sArgs) -> Result<()> {
    let (spec, shards, text) = spec_and_shards(&args.spec, args.shards)?;
    let plain = args
        .out
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || "._-/".contains(c));
    if args.out.is_empty() || args.out.starts_with('/') || args.out.contains("..") || !plain {
        return Err(bad_input(anyhow::anyhow!(
            "--out '{}': give a folder relative to the volume's /data, of letters, digits and ._-/ (e.g. rear-library)",
            args.out
        )));
    }
    let manifest = scripts::k8s_manifest(
        &spec,
        &text,
        &scripts::K8sOptions {
            image: args.image.clone(),
            claim: args.claim.clone(),
            out: args.out.clone(),
            shards,
            cpus: args.cpus,
            gpu: args.gpu,
        },
    );
    for f in scripts::named_files(&spec) {
        eprintln!(
            "note: the spec names {f}; the image or the volume must hold it at that path in every pod"
        );
    }
    match &args.manifest {
        Some(path) => {
            hyq_gpu::run::write_atomic(path, manifest.as_bytes()).map_err(classify_run_error)?;
            println!(
                "wrote {}; apply it with `kubectl apply -f {}`",
                path.display(),
                path.display()
            );
        }
        None => print!("{manifest}"),
    }
    Ok(())
}
