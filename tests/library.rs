//! Motion libraries (`hyq-gpu library`): specs and their grids, planned warm starts, runs that
//! resume, shards that merge into the one-machine library, picks, the gallery and the job files.

use std::path::{Path, PathBuf};

use hyq_gpu::backend::CpuBackend;
use hyq_gpu::library::dir::{self, EntryState};
use hyq_gpu::library::plan::{Plan, shard_of};
use hyq_gpu::library::run::{LibraryOptions, Shard, run_library};
use hyq_gpu::library::spec::LibrarySpec;
use hyq_gpu::library::{LibraryError, merge, pick};

use crate::common::{assert_same_checkpoint, hyq, stdout_of, tmpdir};

/// A library of short rears that lean a little (the standing pose passes every pitch within 3
/// deg): entries reach their goals in a generation or a few, so warm starts happen.
pub fn lean_spec(shards: usize, extra: &str) -> String {
    format!(
        r#"
name = "lean"
holdout = 0
worlds = 1
shards = {shards}

[defaults]
scenario.phases.0.duration = 0.2
policy.horizon = 0.3
search.population = 4
search.max_evals = 24
search.stages = []
success = {{ only_feet_touch = false, feet_on_ground = [], support_feet = [], height_min = 0.5 }}

[[grids]]
name = "lean"
task = "rear"
[grids.axes]
goal.pitch_deg = [0.0, -1.0, -2.0, -3.5]
goal.height = [0.55, 0.6]
{extra}
"#
    )
}

pub fn write_spec(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("spec.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn run_all(spec: &Path, out: &Path, shard: Option<Shard>) -> Vec<(String, EntryState)> {
    run_warm_from(spec, out, shard, vec![])
}

fn run_warm_from(
    spec: &Path,
    out: &Path,
    shard: Option<Shard>,
    warm_from: Vec<PathBuf>,
) -> Vec<(String, EntryState)> {
    let mut be = CpuBackend::new(2).unwrap();
    run_library(
        &LibraryOptions {
            spec: spec.to_path_buf(),
            out: out.to_path_buf(),
            shard,
            parallel: 4,
            warm_from,
        },
        &mut be,
        &|_| {},
        &|| false,
    )
    .unwrap()
}

/// Every entry of library `a` is the same run as in `b`: checkpoint (less wall times), kept
/// motion, trajectory and the motion it started from.
pub fn assert_same_library(a: &Path, b: &Path) {
    let plan = dir::load_plan(a).unwrap();
    assert_eq!(
        plan.iter().map(|e| &e.id).collect::<Vec<_>>(),
        dir::load_plan(b)
            .unwrap()
            .iter()
            .map(|e| &e.id)
            .collect::<Vec<_>>()
    );
    for e in &plan {
        let (x, y) = (dir::entry_dir(a, &e.id), dir::entry_dir(b, &e.id));
        assert_same_checkpoint(
            &hyq_gpu::run::load_checkpoint(&x).unwrap(),
            &hyq_gpu::run::load_checkpoint(&y).unwrap(),
        );
        for f in ["best.json", "best_trajectory.csv", "task.toml"] {
            assert_eq!(
                std::fs::read(x.join(f)).unwrap(),
                std::fs::read(y.join(f)).unwrap(),
                "{} of {}",
                f,
                e.id
            );
        }
        let (ra, rb) = (
            dir::load_record(a, &e.id).unwrap().unwrap(),
            dir::load_record(b, &e.id).unwrap().unwrap(),
        );
        assert_eq!(ra, rb, "{}", e.id);
    }
}

#[test]
fn a_grid_is_the_product_of_its_axes_with_every_override_applied() {
    let text = r#"
name = "g"
[defaults]
search.max_evals = 500
[[grids]]
name = "rear"
task = "rear"
seeds = [1, 2]
[grids.axes]
"goal.pitch_deg" = [-40.0, -70.0]
height = [
  { name = "low", goal = { height = 0.8 }, success.height_min = 0.75 },
  { goal.height = { stand = 1.5118 } },
]
[[entries]]
name = "one"
task = "recover"
seed = 9
set = { "search.max_evals" = 1000, scenario.rpy_deg = [0.0, 0.0, 10.0] }
"#;
    let spec = LibrarySpec::parse(text, "test", Path::new(".")).unwrap();
    let ids: Vec<&str> = spec.entries.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "one",
            "rear-pitch_deg=-40-height=low-seed=1",
            "rear-pitch_deg=-40-height=2-seed=1",
            "rear-pitch_deg=-70-height=low-seed=1",
            "rear-pitch_deg=-70-height=2-seed=1",
            "rear-pitch_deg=-40-height=low-seed=2",
            "rear-pitch_deg=-40-height=2-seed=2",
            "rear-pitch_deg=-70-height=low-seed=2",
            "rear-pitch_deg=-70-height=2-seed=2",
        ]
    );
    let low = spec.entries[3].task().unwrap();
    assert_eq!(spec.entries[3].seed, 1);
    assert_eq!(low.goal.pitch_deg, -70.0);
    assert_eq!(low.goal.height, 0.8);
    assert_eq!(low.success.height_min, Some(0.75));
    // Untouched fields keep the template's; the defaults apply to every entry.
    assert_eq!(low.success.pitch_tolerance_deg, Some(3.0));
    assert_eq!(low.search.max_evals, 500);
    // A quantity resolves on the robot as in a task file: 1.5118 standing heights, 0.9 m.
    let high = spec.entries[4].task().unwrap();
    assert!(
        (high.goal.height - 0.9).abs() < 1e-3,
        "{}",
        high.goal.height
    );
    assert_eq!(
        high.success.height_min,
        hyq_gpu::task::Task::load("rear")
            .unwrap()
            .success
            .height_min
    );
    let one = spec.entries[0].task().unwrap();
    assert_eq!(one.search.max_evals, 1000);
    assert_eq!(one.scenario.rpy_deg, [0.0, 0.0, 10.0]);
    assert_eq!(spec.entries[0].seed, 9);
}

fn spec_error(text: &str) -> String {
    let spec = match LibrarySpec::parse(text, "test.toml", Path::new(".")) {
        Err(e) => return e.to_string(),
        Ok(s) => s,
    };
    for e in &spec.entries {
        if let Err(err) = e.task() {
            return err.to_string();
        }
    }
    panic!("the spec was accepted")
}

#[test]
fn bad_specs_are_refused_with_what_is_wrong() {
    let grid = |axes: &str| {
        format!("name = \"x\"\n[[grids]]\nname = \"g\"\ntask = \"rear\"\n[grids.axes]\n{axes}\n")
    };
    let e = spec_error(&grid("goal.pitch_deg = []"));
    assert!(e.contains("axis 'goal.pitch_deg' is empty"), "{e}");
    let e = spec_error("name = \"x\"\n");
    assert!(e.contains("no entries"), "{e}");
    let e = spec_error(&grid("goal.pich_deg = [1.0]"));
    assert!(
        e.contains("library entry 'g-pich_deg=1'") && e.contains("pich_deg"),
        "{e}"
    );
    let e = spec_error(&grid("gaol.pitch_deg = [1.0]"));
    assert!(e.contains("gaol"), "{e}");
    let e = spec_error(&grid("goal.height.x = [1.0]"));
    assert!(e.contains("goal.height"), "{e}");
    let e = spec_error(
        "name = \"x\"\n[[entries]]\nname = \"a\"\ntask = \"rear\"\n[[entries]]\nname = \"a\"\ntask = \"rear\"\n",
    );
    assert!(e.contains("two entries are named 'a'"), "{e}");
    let e = spec_error("name = \"x\"\n[[entries]]\nname = \"a/b\"\ntask = \"rear\"\n");
    assert!(e.contains("not a file name"), "{e}");
    let e = spec_error("name = \"x\"\nshardz = 2\n[[entries]]\nname = \"a\"\ntask = \"rear\"\n");
    assert!(e.contains("shardz"), "{e}");
    let e = spec_error("name = \"x\"\n[[entries]]\nname = \"a\"\ntask = \"nope\"\n");
    assert!(e.contains("library entry 'a'") && e.contains("nope"), "{e}");
    let e = spec_error(
        "name = \"x\"\n[[entries]]\nname = \"a\"\ntask = \"rear\"\nset = { search.stages.9.sigma0 = 1.0 }\n",
    );
    assert!(e.contains("no item 9"), "{e}");
}

#[test]
fn an_entry_stays_in_its_shard_whatever_the_rest_of_the_spec() {
    let spec = LibrarySpec::parse(&lean_spec(3, ""), "lean", Path::new(".")).unwrap();
    let plan = Plan::new(spec, 3).unwrap();
    for e in &plan.entries {
        assert_eq!(e.shard, shard_of(&e.id, 3));
    }
    let counts: Vec<usize> = (0..3)
        .map(|s| plan.entries.iter().filter(|e| e.shard == s).count())
        .collect();
    assert_eq!(counts.iter().sum::<usize>(), 8);
    // Another grid beside it moves none of them.
    let more = lean_spec(
        3,
        "[[grids]]\nname = \"more\"\ntask = \"rear\"\n[grids.axes]\ngoal.pitch_deg = [1.0, 2.0]\n",
    );
    let bigger = Plan::new(
        LibrarySpec::parse(&more, "lean", Path::new(".")).unwrap(),
        3,
    )
    .unwrap();
    for e in &plan.entries {
        let same = bigger.entries.iter().find(|b| b.id == e.id).unwrap();
        assert_eq!(same.shard, e.shard);
    }
    // A source is the nearest earlier entry of the same group and shard.
    for (i, e) in plan.entries.iter().enumerate() {
        if let Some(s) = &e.source {
            let j = plan.index(s).unwrap();
            assert!(j < i);
            assert_eq!(plan.entries[j].shard, e.shard);
            let d = plan.entries[j].goal.distance(&e.goal);
            for k in plan.entries[..i].iter().filter(|k| k.shard == e.shard) {
                assert!(k.goal.distance(&e.goal) >= d);
            }
        }
    }
}

#[test]
fn entries_start_from_their_planned_source_motion_with_the_warm_step_size() {
    let d = tmpdir("library-warm");
    let spec = write_spec(&d, &lean_spec(1, ""));
    let out = d.join("lib");
    let states = run_all(&spec, &out, None);
    assert_eq!(states.len(), 8);
    let plan = dir::load_plan(&out).unwrap();
    let mut warm = 0;
    for e in &plan {
        let record = dir::load_record(&out, &e.id).unwrap().unwrap();
        let meta = hyq_gpu::run::load_meta(&dir::entry_dir(&out, &e.id)).unwrap();
        match &record.warm_from {
            Some(src) => {
                warm += 1;
                // The first solved entry up its planned chain of sources.
                let mut at = e.source.clone();
                while let Some(s) = &at {
                    let p = plan.iter().find(|p| &p.id == s).unwrap();
                    if dir::entry_state(&out, p).unwrap().reached_goal() {
                        break;
                    }
                    at = p.source.clone();
                }
                assert_eq!(at.as_ref(), Some(src), "{}", e.id);
                let best = hyq_gpu::run::load_best(&dir::entry_dir(&out, src)).unwrap();
                assert_eq!(meta.initial_params.as_ref(), Some(&best.params));
                let task = hyq_gpu::run::load_run_task(&dir::entry_dir(&out, &e.id)).unwrap();
                assert_eq!(task.search.sigma0, 0.01);
            }
            None => assert_eq!(meta.initial_params, None),
        }
    }
    assert!(warm >= 5, "only {warm} warm starts");
    // Run again: nothing to do, the same library.
    let again = run_all(&spec, &out, None);
    assert_eq!(again, states);
}

#[test]
fn a_library_interrupted_part_way_resumes_to_the_library_run_straight() {
    let d = tmpdir("library-resume");
    // Longer runs: each entry takes several generations.
    let text = lean_spec(1, "")
        .replace("search.max_evals = 24", "search.max_evals = 48")
        .replace("[0.0, -1.0, -2.0, -3.5]", "[-3.5, -4.5]");
    let spec = write_spec(&d, &text);
    let straight = d.join("straight");
    run_all(&spec, &straight, None);
    let resumed = d.join("resumed");
    let generations = std::sync::atomic::AtomicUsize::new(0);
    let mut be = CpuBackend::new(2).unwrap();
    let opts = LibraryOptions {
        spec: spec.clone(),
        out: resumed.clone(),
        shard: None,
        parallel: 4,
        warm_from: vec![],
    };
    let counted = |event: hyq_gpu::library::run::LibraryEvent| {
        if let hyq_gpu::library::run::LibraryEvent::Generation { .. } = event {
            generations.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        }
    };
    let first = run_library(&opts, &mut be, &counted, &|| {
        generations.load(std::sync::atomic::Ordering::SeqCst) >= 3
    })
    .unwrap();
    assert!(
        first
            .iter()
            .any(|(_, s)| matches!(s, EntryState::Going { .. })),
        "{first:?}"
    );
    run_all(&spec, &resumed, None);
    assert_same_library(&straight, &resumed);
}

#[test]
fn shards_merged_equal_the_library_run_on_one_machine() {
    let d = tmpdir("library-shards");
    let spec = write_spec(&d, &lean_spec(3, ""));
    let whole = d.join("whole");
    run_all(&spec, &whole, None);
    let shard_dirs: Vec<PathBuf> = (0..3).map(|i| d.join(format!("shard{i}"))).collect();
    for (i, s) in shard_dirs.iter().enumerate() {
        let states = run_all(&spec, s, Some(Shard { index: i, count: 3 }));
        let meta = dir::load_meta(s).unwrap();
        assert_eq!(meta.shard, Some(i));
        assert!(states.len() < 8);
    }
    let merged = d.join("merged");
    // Two shards first: the third's entries are missing.
    let partial = merge::merge(&merged, &shard_dirs[..2]).unwrap();
    assert!(!partial.missing.is_empty());
    let report = merge::merge(&merged, &shard_dirs).unwrap();
    assert_eq!(report.missing, Vec::<String>::new());
    assert_eq!(report.kept.len() + report.copied.len(), 8);
    assert_same_library(&whole, &merged);
    // Merging again changes nothing.
    let again = merge::merge(&merged, &shard_dirs).unwrap();
    assert_eq!(again.kept.len(), 8);
    assert!(again.copied.is_empty());
    // A shard of one spec beside another's is refused, and so is a shard count the spec does not
    // plan for.
    let other_dir = d.join("other");
    std::fs::create_dir_all(&other_dir).unwrap();
    let other = write_spec(
        &other_dir,
        &lean_spec(3, "").replace("name = \"lean\"", "name = \"other\""),
    );
    run_all(
        &other,
        &other_dir.join("s0"),
        Some(Shard { index: 0, count: 3 }),
    );
    let err = merge::merge(
        &d.join("m2"),
        &[shard_dirs[0].clone(), other_dir.join("s0")],
    )
    .unwrap_err();
    assert!(matches!(err, LibraryError::Merge(_)), "{err}");
    let mut be = CpuBackend::new(1).unwrap();
    let err = run_library(
        &LibraryOptions {
            spec: spec.clone(),
            out: d.join("bad"),
            shard: Some(Shard { index: 0, count: 2 }),
            parallel: 1,
            warm_from: vec![],
        },
        &mut be,
        &|_| {},
        &|| false,
    )
    .unwrap_err();
    assert!(err.to_string().contains("planned for 3 shards"), "{err}");
    // A shard's directory is not another shard's.
    let err = run_library(
        &LibraryOptions {
            spec,
            out: shard_dirs[0].clone(),
            shard: Some(Shard { index: 1, count: 3 }),
            parallel: 1,
            warm_from: vec![],
        },
        &mut be,
        &|_| {},
        &|| false,
    )
    .unwrap_err();
    assert!(matches!(err, LibraryError::OtherShard { .. }), "{err}");
}

#[test]
fn a_shard_warm_starts_from_what_the_other_shards_solved_when_asked() {
    let d = tmpdir("library-across");
    let spec = write_spec(&d, &lean_spec(2, ""));
    let shards = d.join("shards");
    let (first, second) = (shards.join("0"), shards.join("1"));
    run_all(&spec, &first, Some(Shard { index: 0, count: 2 }));
    // Shard 0 has finished: what shard 1 finds there does not depend on timing.
    run_warm_from(
        &spec,
        &second,
        Some(Shard { index: 1, count: 2 }),
        vec![shards.clone()],
    );
    let plan = dir::load_plan(&second).unwrap();
    // The plan starts each chain of shard 1 from scratch; each such entry now starts from the
    // nearest entry (the first of equals) that reached its goal in shard 0.
    let solved: Vec<&hyq_gpu::library::plan::PlannedEntry> = plan
        .iter()
        .filter(|p| p.shard == 0 && dir::entry_state(&first, p).unwrap().reached_goal())
        .collect();
    assert!(!solved.is_empty());
    let mut across = 0;
    for e in plan.iter().filter(|e| e.shard == 1 && e.source.is_none()) {
        // `min_by` keeps the first of equals.
        let nearest = solved.iter().min_by(|a, b| {
            a.goal
                .distance(&e.goal)
                .total_cmp(&b.goal.distance(&e.goal))
        });
        let src = dir::entry_dir(&first, &nearest.unwrap().id);
        let record = dir::load_record(&second, &e.id).unwrap().unwrap();
        assert_eq!(
            record.warm_from,
            Some(src.display().to_string()),
            "{}",
            e.id
        );
        let meta = hyq_gpu::run::load_meta(&dir::entry_dir(&second, &e.id)).unwrap();
        let best = hyq_gpu::run::load_best(&src).unwrap();
        assert_eq!(meta.initial_params.as_ref(), Some(&best.params));
        across += 1;
    }
    assert!(across >= 1);
    // Without `--warm-from` the same shard starts them from scratch, as planned.
    let alone = d.join("alone");
    run_all(&spec, &alone, Some(Shard { index: 1, count: 2 }));
    for e in plan.iter().filter(|e| e.shard == 1 && e.source.is_none()) {
        let record = dir::load_record(&alone, &e.id).unwrap().unwrap();
        assert_eq!(record.warm_from, None);
    }
}

/// The bug: a resumed library's progress counted only the entries this run ended ("1/8 entries
/// ended" with eight finished).
#[test]
fn a_resumed_library_counts_the_entries_it_finished_before() {
    let d = tmpdir("library-count");
    let spec = write_spec(&d, &lean_spec(1, ""));
    let out = d.join("lib");
    run_all(&spec, &out, None);
    // The last entry (no entry starts from it) made again.
    let last = dir::load_plan(&out).unwrap().last().unwrap().id.clone();
    std::fs::remove_dir_all(dir::entry_dir(&out, &last)).unwrap();
    std::fs::remove_file(dir::record_path(&out, &last)).unwrap();
    let run = hyq()
        .args(["library", "run"])
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--no-progress-bar", "--threads", "2"])
        .output()
        .unwrap();
    assert!(run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    let line = stderr
        .lines()
        .rfind(|l| l.contains("entries ended"))
        .unwrap_or_else(|| panic!("no progress line in\n{stderr}"));
    // Not robust (worlds = 1): solved is the goal reached.
    let reached = dir::load_plan(&out)
        .unwrap()
        .iter()
        .filter(|e| dir::entry_state(&out, e).unwrap().reached_goal())
        .count();
    let want = format!("8/8 entries ended ({reached} reached the goal, {reached} solved)");
    assert!(line.starts_with(&want), "{line}");
}

#[test]
fn pick_finds_the_nearest_solved_entry() {
    let d = tmpdir("library-pick");
    let spec = write_spec(&d, &lean_spec(1, ""));
    let out = d.join("lib");
    run_all(&spec, &out, None);
    let plan = dir::load_plan(&out).unwrap();
    let q: pick::GoalQuery = "pitch=-1.2,height=0.59".parse().unwrap();
    let picked = pick::pick(&out, &q, None, None).unwrap();
    // The nearest of the solved entries, by brute force.
    let best = plan
        .iter()
        .filter(|e| dir::entry_state(&out, e).unwrap().solved(e, 0.9))
        .min_by(|a, b| q.distance(a).total_cmp(&q.distance(b)))
        .unwrap();
    assert_eq!(picked.entry.id, best.id);
    assert_eq!(picked.entry.id, "lean-height=0.6-pitch_deg=-1");
    let err = pick::pick(&out, &q, Some("solo12"), None).unwrap_err();
    assert!(
        err.to_string()
            .contains("no solved entry of robot 'solo12'"),
        "{err}"
    );
    assert!("pitch=x".parse::<pick::GoalQuery>().is_err());
    assert!("speed=1".parse::<pick::GoalQuery>().is_err());
    // The command line exports it.
    let text = stdout_of(
        hyq()
            .args(["library", "pick"])
            .arg(&out)
            .args(["--goal", "pitch=-1.2,height=0.59", "--out"])
            .arg(d.join("picked.csv")),
    );
    assert!(
        text.contains("picked lean-height=0.6-pitch_deg=-1"),
        "{text}"
    );
    let csv = std::fs::read_to_string(d.join("picked.csv")).unwrap();
    assert!(csv.starts_with("time"), "{}", &csv[..csv.len().min(80)]);
}

#[test]
fn the_command_line_refuses_bad_library_input_with_exit_code_2() {
    let d = tmpdir("library-cli");
    let spec = write_spec(&d, &lean_spec(2, ""));
    for (args, says) in [
        (vec!["--shard", "2/2"], "does not exist"),
        (vec!["--shard", "0/0"], "at least one shard"),
        (vec!["--shard", "1"], "not I/N"),
        (vec!["--shard", "0/3"], "planned for 2 shards"),
    ] {
        let out = hyq()
            .args(["library", "run"])
            .arg(&spec)
            .arg("--out")
            .arg(d.join("never"))
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!d.join("never").exists(), "{args:?} wrote something");
    }
    let bad = write_spec(
        &tmpdir("library-cli-bad"),
        &lean_spec(2, "").replace("goal.height", "goal.heigth"),
    );
    let out = hyq().args(["library", "run"]).arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("heigth"));
    let out = hyq().args(["library", "status"]).arg(&d).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a library directory"));
    let out = hyq()
        .args(["library", "merge"])
        .arg(d.join("m"))
        .arg(&d)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn the_job_files_run_one_shard_per_array_task_or_completion_index() {
    let d = tmpdir("library-jobs");
    let spec = write_spec(&d, &lean_spec(3, ""));
    let out = d.join("cluster");
    let text = stdout_of(
        hyq()
            .args(["library", "slurm"])
            .arg(&spec)
            .arg("--out")
            .arg(&out)
            .args(["--time", "1:00:00"]),
    );
    assert!(text.contains("sbatch"), "{text}");
    let script = std::fs::read_to_string(out.join("library.sbatch")).unwrap();
    assert!(script.starts_with("#!/bin/bash\n"));
    for want in [
        "#SBATCH --array=0-2\n",
        "#SBATCH --time=1:00:00\n",
        "--shard \"$SLURM_ARRAY_TASK_ID/3\"",
        "library run",
    ] {
        assert!(script.contains(want), "{want} not in\n{script}");
    }
    assert!(out.join("logs").is_dir());
    // A shard count that the spec does not plan for is refused.
    let bad = hyq()
        .args(["library", "slurm"])
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--shards", "4"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let manifest = stdout_of(hyq().args(["library", "k8s"]).arg(&spec).args([
        "--out",
        "lean",
        "--image",
        "registry.example/hyq-gpu:0.1",
    ]));
    for want in [
        "kind: Job",
        "completionMode: Indexed",
        "completions: 3",
        "--shard $JOB_COMPLETION_INDEX/3",
        "claimName: \"hyq-gpu-library\"",
        "kind: ConfigMap",
        "image: \"registry.example/hyq-gpu:0.1\"",
    ] {
        assert!(manifest.contains(want), "{want} not in\n{manifest}");
    }
    // The ConfigMap holds the spec byte for byte (so every pod plans the same library).
    let spec_text = std::fs::read_to_string(&spec).unwrap();
    let line = manifest
        .lines()
        .find_map(|l| l.strip_prefix("  spec.toml: "))
        .unwrap();
    let embedded: String = serde_json::from_str(line).unwrap();
    assert_eq!(embedded, spec_text);
    assert!(!script.contains("--warm-from") && !manifest.contains("--warm-from"));
    // `warm_across_shards`: each shard also starts from what the others have solved.
    let across = write_spec(
        &d,
        &lean_spec(3, "").replace("shards = 3", "shards = 3\nwarm_across_shards = true"),
    );
    let out = d.join("across");
    stdout_of(
        hyq()
            .args(["library", "slurm"])
            .arg(&across)
            .arg("--out")
            .arg(&out),
    );
    let script = std::fs::read_to_string(out.join("library.sbatch")).unwrap();
    let want = format!("--warm-from '{}'/shards", out.display());
    assert!(script.contains(&want), "{want} not in\n{script}");
    let manifest = stdout_of(
        hyq()
            .args(["library", "k8s"])
            .arg(&across)
            .args(["--out", "lean", "--image", "x"]),
    );
    assert!(
        manifest.contains("--warm-from /data/lean/shards"),
        "{manifest}"
    );
}

#[test]
fn the_gallery_shows_every_entry_in_a_real_browser_without_console_errors() {
    let Some(browser) = crate::cli::chromium() else {
        return;
    };
    let d = tmpdir("library-gallery");
    let spec = write_spec(
        &d,
        &lean_spec(1, "").replace("[0.0, -1.0, -2.0, -3.5]", "[0.0, -3.5]"),
    );
    let out = d.join("lib");
    run_all(&spec, &out, None);
    let text = stdout_of(hyq().args(["library", "view"]).arg(&out));
    assert!(text.contains("gallery.html"), "{text}");
    let html = std::fs::read_to_string(out.join("gallery.html")).unwrap();
    assert!(html.contains("default-src 'none'") && !html.contains("<script src"));
    let url = format!("file://{}", out.join("gallery.html").display());
    let (dom, log) = crate::cli::headless(&browser, &url, &["--dump-dom"]);
    assert!(
        dom.contains("data-status=\"ok\""),
        "{}",
        &dom[..dom.len().min(400)]
    );
    assert!(
        dom.contains("data-entries=\"4\""),
        "{}",
        &dom[..dom.len().min(400)]
    );
    for e in dir::load_plan(&out).unwrap() {
        assert!(dom.contains(&e.id), "{} not shown", e.id);
    }
    let console = crate::cli::page_messages(&log);
    assert!(console.is_empty(), "console messages: {console:?}");
}

#[test]
fn a_failed_entry_fails_alone_and_the_next_library_run_tries_it_again() {
    let d = tmpdir("library-failed");
    let spec = write_spec(
        &d,
        &lean_spec(1, "").replace("[0.0, -1.0, -2.0, -3.5]", "[0.0, -1.0]"),
    );
    let out = d.join("lib");
    // The library made, nothing run (stopped before the first entry) ...
    let mut be = CpuBackend::new(1).unwrap();
    let opts = LibraryOptions {
        spec: spec.clone(),
        out: out.clone(),
        shard: None,
        parallel: 1,
        warm_from: vec![],
    };
    let none = run_library(&opts, &mut be, &|_| {}, &|| true).unwrap();
    assert!(none.iter().all(|(_, s)| *s == EntryState::NotStarted));
    // ... and something else put in the first entry's run directory: its run cannot start.
    let first = "lean-height=0.55-pitch_deg=0";
    std::fs::create_dir_all(dir::entry_dir(&out, first)).unwrap();
    std::fs::write(dir::entry_dir(&out, first).join("notes.txt"), "mine").unwrap();
    let states = run_all(&spec, &out, None);
    let failed: Vec<&String> = states
        .iter()
        .filter(|(_, s)| matches!(s, EntryState::Failed(_)))
        .map(|(id, _)| id)
        .collect();
    assert_eq!(failed, [first]);
    assert!(
        states
            .iter()
            .filter(|(id, _)| id != first)
            .all(|(_, s)| matches!(s, EntryState::Finished(_)))
    );
    let record = dir::load_record(&out, first).unwrap().unwrap();
    assert!(record.error.unwrap().contains("notes.txt"));
    std::fs::remove_file(dir::entry_dir(&out, first).join("notes.txt")).unwrap();
    let again = run_all(&spec, &out, None);
    assert!(
        again
            .iter()
            .all(|(_, s)| matches!(s, EntryState::Finished(_))),
        "{again:?}"
    );
    assert_eq!(dir::load_record(&out, first).unwrap().unwrap().error, None);
    // A folder that holds something else is refused, and nothing is written into it.
    let foreign = d.join("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("thesis.tex"), "x").unwrap();
    let err = run_library(
        &LibraryOptions {
            spec,
            out: foreign.clone(),
            shard: None,
            parallel: 1,
            warm_from: vec![],
        },
        &mut be,
        &|_| {},
        &|| false,
    )
    .unwrap_err();
    assert!(matches!(err, LibraryError::NotALibrary(_)), "{err}");
    assert_eq!(std::fs::read_dir(&foreign).unwrap().count(), 1);
}

#[test]
fn the_shipped_library_specs_plan_every_entry() {
    let docs = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs/libraries");
    let rear = Plan::new(LibrarySpec::load(&docs.join("rear.toml")).unwrap(), 4).unwrap();
    assert_eq!(rear.entries.len(), 16);
    assert!(
        rear.tasks
            .iter()
            .all(|t| t.robust.as_ref().is_some_and(|r| r.randomises()))
    );
    let low = rear
        .entries
        .iter()
        .position(|e| e.id == "rear-pitch_deg=-70-height=low")
        .unwrap();
    assert_eq!(rear.tasks[low].goal.pitch_deg, -70.0);
    assert!((rear.tasks[low].goal.height - 0.85).abs() < 1e-3);
    assert!((rear.tasks[low].success.height_min.unwrap() - 0.80).abs() < 1e-3);
    // Recover on two robots: the original HyQ's URDF comes from the fetch script.
    let hyq = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/example-robots/hyq.urdf");
    if !hyq.exists() {
        assert!(
            std::env::var("HYQ_GPU_REQUIRE_ROBOTS").is_err(),
            "no {}: run scripts/fetch-example-robots.sh",
            hyq.display()
        );
        return;
    }
    let recover = Plan::new(LibrarySpec::load(&docs.join("recover.toml")).unwrap(), 1).unwrap();
    assert_eq!(recover.entries.len(), 8);
    let robots: std::collections::BTreeSet<&str> =
        recover.entries.iter().map(|e| e.robot.as_str()).collect();
    assert_eq!(robots.len(), 2, "{robots:?}");
    // Four falls: four steps, each its own group (no warm start across falls).
    let steps: std::collections::BTreeSet<String> = recover
        .tasks
        .iter()
        .map(|t| format!("{:?}", t.scenario.boxes))
        .collect();
    assert_eq!(
        steps.len(),
        8,
        "each robot's four steps, in its own standing heights"
    );
    assert!(recover.entries.iter().all(|e| e.source.is_none()));
}

#[test]
fn a_warm_start_skips_the_nominal_stages_and_starts_at_the_warm_step_size() {
    let warm = |sigma0: f64| {
        let mut rear = hyq_gpu::task::Task::load("rear").unwrap();
        rear.warm_start(sigma0);
        rear
    };
    let rear = warm(0.01);
    let full = hyq_gpu::task::Task::load("rear").unwrap().search.max_evals;
    // The first nominal stage (30000 rollouts) is the neighbour's motion's; the second runs
    // only after a miss, which a warm start is not: its 15000 stay the run's.
    assert_eq!(rear.search.max_evals, full - 30000);
    assert_eq!(rear.search.stages.len(), 4);
    assert!(rear.search.stages.iter().all(|s| !s.nominal()));
    assert_eq!(rear.search.stages[0].range_scale, Some(0.5));
    let sigmas = |t: &hyq_gpu::task::Task| -> Vec<f64> {
        t.search.stages.iter().map(|s| s.sigma0.unwrap()).collect()
    };
    // No stage starts wider than the warm step size.
    assert_eq!(sigmas(&rear), [0.01; 4]);
    assert_eq!(sigmas(&warm(0.02)), [0.02, 0.02, 0.02, 0.015]);
    // A task without stages: its one search starts at the warm step size.
    let mut plain = crate::common::short_rear(None);
    plain.warm_start(0.01);
    assert_eq!(plain.search.sigma0, 0.01);
}

#[test]
fn a_warm_start_of_a_task_whose_stages_are_all_nominal_keeps_its_last_stage() {
    // The bug: every stage dropped with its budget, so the warm entry had 0 rollouts to search.
    let mut rear = hyq_gpu::task::Task::load("rear").unwrap();
    for s in &mut rear.search.stages {
        s.worlds = Some(1);
        s.range_scale = None;
    }
    rear.robust = None;
    rear.search.stages.truncate(3);
    let budgets: Vec<usize> = rear
        .search
        .stages
        .iter()
        .map(|s| s.max_evals.unwrap())
        .collect();
    rear.search.max_evals = budgets.iter().sum();
    rear.validate().unwrap();
    rear.warm_start(0.02);
    assert_eq!(rear.search.stages.len(), 1);
    assert_eq!(rear.search.max_evals, budgets[2]);
    assert_eq!(rear.search.stages[0].sigma0, Some(0.02));
    rear.validate().unwrap();
}
