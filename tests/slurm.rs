//! A library on a real Slurm cluster: `scripts/slurm-local.sh` makes a one-node cluster on this
//! machine (CI runs it and sets HYQ_GPU_REQUIRE_SLURM=1); `library slurm` writes the array
//! script, sbatch runs it, one shard is killed half-way and submitted again, and the merged shards
//! equal the library run on one machine. No mock of the scheduler.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use hyq_gpu::library::dir;
use hyq_gpu::library::plan::shard_of;

use crate::common::{hyq, stdout_of, tmpdir};
use crate::library::{assert_same_library, lean_spec, write_spec};

/// Whether a Slurm cluster answers here (a missing one fails where HYQ_GPU_REQUIRE_SLURM=1).
fn slurm_up() -> bool {
    let up = Command::new("sinfo")
        .args(["-h", "-o", "%T"])
        .output()
        .is_ok_and(|o| {
            o.status.success() && {
                let s = String::from_utf8_lossy(&o.stdout);
                s.contains("idle") || s.contains("mixed") || s.contains("alloc")
            }
        });
    if !up {
        if std::env::var("HYQ_GPU_REQUIRE_SLURM").is_ok_and(|v| v == "1") {
            panic!("no Slurm cluster answers: run scripts/slurm-local.sh (as root)");
        }
        eprintln!("note: no Slurm cluster here; the Slurm test is skipped");
    }
    up
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{cmd:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

fn wait_for(what: &str, limit: Duration, mut done: impl FnMut() -> bool) {
    let start = Instant::now();
    while !done() {
        assert!(start.elapsed() < limit, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(250));
    }
}

fn rows_of(run_dir: &Path) -> usize {
    hyq_gpu::run::load_checkpoint(run_dir).map_or(0, |c| c.rows.len())
}

#[test]
fn slurm_shards_merged_equal_the_library_on_one_machine_and_a_killed_shard_resumes() {
    if !slurm_up() {
        return;
    }
    let d = tmpdir("slurm");
    // The lean library, and one entry that cannot reach its goal (1.3 m up) and so runs its whole
    // budget: the one killed half-way.
    let slow = "[[entries]]\nname = \"slow\"\ntask = \"rear\"\nseed = 4\n\
                set = { success.height_min = 1.3, search.max_evals = 6000, policy.horizon = 1.0 }\n";
    let spec = write_spec(&d, &lean_spec(4, slow));
    let whole = d.join("whole");
    stdout_of(
        hyq()
            .args(["library", "run"])
            .arg(&spec)
            .arg("--out")
            .arg(&whole)
            .args(["--backend", "cpu", "--no-progress-bar"]),
    );
    let cluster = d.join("cluster");
    stdout_of(
        hyq()
            .args(["library", "slurm"])
            .arg(&spec)
            .arg("--out")
            .arg(&cluster)
            .args(["--cpus", "1"]),
    );
    let script = cluster.join("library.sbatch");
    let job = run(Command::new("sbatch").arg("--parsable").arg(&script));
    let job = job.split(';').next().unwrap().to_string();
    let slow_shard = shard_of("slow", 4);
    let slow_dir = cluster
        .join("shards")
        .join(slow_shard.to_string())
        .join("entries/slow");
    wait_for(
        "the slow entry's third generation",
        Duration::from_secs(300),
        || rows_of(&slow_dir) >= 3,
    );
    run(Command::new("scancel")
        .args(["--signal=KILL", "--full"])
        .arg(format!("{job}_{slow_shard}")));
    // Done: squeue lists none of its tasks (or no longer knows the job).
    let queue_empty = || {
        let out = Command::new("squeue")
            .args(["-h", "-j", &job])
            .output()
            .unwrap();
        !out.status.success() || String::from_utf8_lossy(&out.stdout).trim().is_empty()
    };
    wait_for(
        "the array's tasks to end",
        Duration::from_secs(600),
        queue_empty,
    );
    let killed = hyq_gpu::run::load_checkpoint(&slow_dir).unwrap();
    assert!(
        killed.stop_reason.is_none(),
        "the slow entry finished before it was killed ({} generations)",
        killed.rows.len()
    );
    // Submitted again, the killed shard resumes where it was.
    run(Command::new("sbatch")
        .args(["--wait", &format!("--array={slow_shard}")])
        .arg(&script));
    let merged = cluster.join("merged");
    let shards: Vec<_> = (0..4)
        .map(|i| cluster.join("shards").join(i.to_string()))
        .collect();
    let text = stdout_of(hyq().args(["library", "merge"]).arg(&merged).args(&shards));
    assert!(
        !text.contains("missing") && !text.contains("failed"),
        "{text}"
    );
    assert_same_library(&whole, &merged);
    let plan = dir::load_plan(&merged).unwrap();
    assert_eq!(plan.len(), 9);
    let log = std::fs::read_to_string(cluster.join(format!("logs/shard-{slow_shard}.log")))
        .unwrap_or_default();
    assert!(log.contains("slow: resumed"), "{log}");
}
