//! Property-based tests of the readers of task files, checkpoints and best.json (issue 10): a
//! real file with random leaves replaced (any f64, NaN and infinities included, huge and negative
//! integers, strings, nothing) or arrays cut and lengthened is either refused with an error that
//! names the file, or accepted and then used without a panic, a non-finite candidate or a hang.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use proptest::prelude::*;

use hyq_gpu::cmaes::Cma;
use hyq_gpu::run;
use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;

use crate::common::hyq;

/// A finished short run of rear (4 candidates, 8 rollouts), made once for all cases.
fn short_run() -> &'static PathBuf {
    static RUN: OnceLock<PathBuf> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("hyq-gpu-test-{}-readers", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        hyq()
            .args(["optimize", "--task", "rear", "--pop", "4", "--worlds", "1"])
            .args(["--max-evals", "8", "--holdout", "2", "--seed", "2"])
            .args(["--backend", "cpu", "--no-progress-bar", "--out"])
            .arg(&dir)
            .assert()
            .success();
        dir
    })
}

/// A replacement for one leaf of a file.
#[derive(Clone, Debug)]
enum Edit {
    Float(f64),
    Int(i64),
    Text(String),
    Remove,
    /// An array cut to this many entries, or lengthened with copies of its last.
    Resize(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        any::<f64>().prop_map(Edit::Float),
        prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(-1.0),
            Just(0.0),
            Just(1e300)
        ]
        .prop_map(Edit::Float),
        any::<i64>().prop_map(Edit::Int),
        (0i64..5).prop_map(Edit::Int),
        "[a-z_ .]{0,8}|NaN|inf|-inf|nominal|cvar|mean".prop_map(Edit::Text),
        Just(Edit::Remove),
        (0usize..40).prop_map(Edit::Resize),
    ]
}

/// The paths of a JSON value's leaves and arrays, depth first.
fn json_paths(v: &serde_json::Value, at: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, c) in m {
                at.push(k.clone());
                json_paths(c, at, out);
                at.pop();
            }
        }
        serde_json::Value::Array(a) => {
            out.push(at.clone());
            // Arrays of numbers: a few entries stand for all (cov has thousands).
            for (i, c) in a.iter().enumerate().take(3) {
                at.push(i.to_string());
                json_paths(c, at, out);
                at.pop();
            }
        }
        _ => out.push(at.clone()),
    }
}

fn apply_json(root: &mut serde_json::Value, path: &[String], e: &Edit) {
    let (last, parents) = path.split_last().expect("not the root");
    let mut v = &mut *root;
    for p in parents {
        v = match v {
            serde_json::Value::Object(m) => m.get_mut(p).expect("a path of the value"),
            serde_json::Value::Array(a) => &mut a[p.parse::<usize>().unwrap()],
            _ => unreachable!(),
        };
    }
    let slot = match v {
        serde_json::Value::Object(m) => {
            if matches!(e, Edit::Remove) {
                m.remove(last);
                return;
            }
            m.get_mut(last).unwrap()
        }
        serde_json::Value::Array(a) => &mut a[last.parse::<usize>().unwrap()],
        _ => unreachable!(),
    };
    *slot = match (e, &*slot) {
        (Edit::Resize(n), serde_json::Value::Array(a)) => {
            let mut a = a.clone();
            let fill = a.last().cloned().unwrap_or(serde_json::Value::Null);
            a.resize(*n, fill);
            serde_json::Value::Array(a)
        }
        // JSON has no NaN: the lossless fields spell non-finite numbers as strings.
        (Edit::Float(f), _) => serde_json::Number::from_f64(*f)
            .map(serde_json::Value::Number)
            .unwrap_or_else(|| serde_json::Value::String(format!("{f}"))),
        (Edit::Int(i), _) => (*i).into(),
        (Edit::Text(t), _) => t.clone().into(),
        _ => serde_json::Value::Null,
    };
}

/// The text of a JSON file with `edits` applied to its leaves (each picks a path by index).
fn edited_json(text: &str, edits: &[(usize, Edit)]) -> String {
    let mut v: serde_json::Value = serde_json::from_str(text).unwrap();
    for (i, e) in edits {
        let mut paths = vec![];
        json_paths(&v, &mut vec![], &mut paths);
        if paths.is_empty() {
            break;
        }
        let p = paths[i % paths.len()].clone();
        apply_json(&mut v, &p, e);
    }
    v.to_string()
}

/// The paths of a TOML value's leaves, depth first.
fn toml_paths(v: &toml::Value, at: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        toml::Value::Table(t) => {
            for (k, c) in t {
                at.push(k.clone());
                toml_paths(c, at, out);
                at.pop();
            }
        }
        toml::Value::Array(a) => {
            out.push(at.clone());
            for (i, c) in a.iter().enumerate() {
                at.push(i.to_string());
                toml_paths(c, at, out);
                at.pop();
            }
        }
        _ => out.push(at.clone()),
    }
}

fn apply_toml(root: &mut toml::Value, path: &[String], e: &Edit) {
    let (last, parents) = path.split_last().expect("not the root");
    let mut v = &mut *root;
    for p in parents {
        v = match v {
            toml::Value::Table(t) => t.get_mut(p).unwrap(),
            toml::Value::Array(a) => &mut a[p.parse::<usize>().unwrap()],
            _ => unreachable!(),
        };
    }
    let slot = match v {
        toml::Value::Table(t) => {
            if matches!(e, Edit::Remove) {
                t.remove(last);
                return;
            }
            t.get_mut(last).unwrap()
        }
        toml::Value::Array(a) => &mut a[last.parse::<usize>().unwrap()],
        _ => unreachable!(),
    };
    *slot = match (e, &*slot) {
        (Edit::Resize(n), toml::Value::Array(a)) => {
            let mut a = a.clone();
            if let Some(fill) = a.last().cloned() {
                a.resize(*n, fill);
            }
            toml::Value::Array(a)
        }
        (Edit::Float(f), _) => toml::Value::Float(*f),
        (Edit::Int(i), _) => toml::Value::Integer(*i),
        (Edit::Text(t), _) => toml::Value::String(t.clone()),
        (_, other) => other.clone(),
    };
}

fn edited_toml(text: &str, edits: &[(usize, Edit)]) -> String {
    let mut v: toml::Value = toml::from_str(text).unwrap();
    for (i, e) in edits {
        let mut paths = vec![];
        toml_paths(&v, &mut vec![], &mut paths);
        if paths.is_empty() {
            break;
        }
        let p = paths[i % paths.len()].clone();
        apply_toml(&mut v, &p, e);
    }
    toml::to_string(&v).unwrap()
}

fn assert_names(err: &impl std::fmt::Display, what: &str) {
    let msg = err.to_string();
    assert!(msg.contains(what), "the error does not name {what}: {msg}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, failure_persistence: None, ..ProptestConfig::default() })]

    /// A task file with random values either fails to load or validate with an error naming the
    /// task, or builds its problem, and writes itself back to the same task.
    #[test]
    fn a_task_file_with_random_values_is_refused_or_round_trips(
        builtin in prop_oneof![Just("rear"), Just("recover"), Just("recover-side")],
        edits in proptest::collection::vec((any::<usize>(), edit()), 1..4),
    ) {
        let text = Task::load(builtin).unwrap().to_toml();
        let edited = edited_toml(&text, &edits);
        match Task::from_toml(&edited, "edited.toml") {
            Err(e) => assert_names(&e, "edited.toml"),
            Ok(task) => match task.validate() {
                Err(e) => assert_names(&e, &task.name),
                Ok(()) => {
                    if let Ok(problem) = Problem::new(&task) {
                        prop_assert!(problem.nparams() > 0);
                    }
                    let again = Task::from_toml(&task.to_toml(), "again").unwrap();
                    prop_assert_eq!(again.to_toml(), task.to_toml());
                }
            },
        }
    }

    /// A checkpoint with random values is refused naming checkpoint.json, or continues: CMA-ES
    /// from it asks finite candidates and takes their costs, twice. Whatever it holds, it writes
    /// back to the same text (non-finite numbers included).
    #[test]
    fn a_checkpoint_with_random_values_is_refused_or_continues(
        edits in proptest::collection::vec((any::<usize>(), edit()), 1..4),
        costs in proptest::collection::vec(prop_oneof![any::<f64>(), 0.0..1e4], 8),
    ) {
        let dir = short_run();
        let path = dir.join("checkpoint.json");
        let original = run::load_checkpoint(dir).unwrap();
        let text = edited_json(&std::fs::read_to_string(&path).unwrap(), &edits);
        let ck = match run::parse_checkpoint(&text, &path) {
            Err(e) => return { assert_names(&e, "checkpoint.json"); Ok(()) },
            Ok(ck) => ck,
        };
        let written = serde_json::to_string(&ck).unwrap();
        let back = run::parse_checkpoint(&written, &path).unwrap();
        prop_assert_eq!(serde_json::to_string(&back).unwrap(), written);
        let dims = original.cma.mean.len();
        if let Err(e) = run::check_checkpoint(dir, &ck, dims, original.population, 2) {
            assert_names(&e, "checkpoint.json");
            return Ok(());
        }
        let mut cma = Cma::from_state(&ck.cma, ck.population, false);
        for _ in 0..2 {
            let xs = cma.ask();
            prop_assert!(xs.iter().flatten().all(|v| v.is_finite()), "a non-finite candidate");
            let c: Vec<f64> = (0..xs.len()).map(|i| costs[i % costs.len()]).collect();
            cma.tell(&xs, &c);
        }
    }

    /// A best.json with random values is refused naming best.json, or exports its motion.
    #[test]
    fn a_best_json_with_random_values_is_refused_or_exports(
        edits in proptest::collection::vec((any::<usize>(), edit()), 1..3),
    ) {
        let src = short_run();
        let dir = tempdir_copy(src);
        let path = dir.join("best.json");
        let text = edited_json(&std::fs::read_to_string(&path).unwrap(), &edits);
        std::fs::write(&path, &text).unwrap();
        let task = run::load_run_task(&dir).unwrap();
        let problem = Problem::new(&task).unwrap();
        match run::load_best_checked(&dir, &problem) {
            Err(e) => assert_names(&e, "best.json"),
            Ok(_) => {
                let out = run::export::export(&dir, 50.0, run::export::Format::Csv, None);
                prop_assert!(out.is_ok(), "{:?}", out.err());
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// A copy of a run directory's files, for one case to edit.
fn tempdir_copy(src: &Path) -> PathBuf {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = N.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    let dir = src.with_file_name(format!(
        "{}-copy-{n}",
        src.file_name().unwrap().to_string_lossy()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for e in std::fs::read_dir(src).unwrap().flatten() {
        if e.file_type().unwrap().is_file() && e.file_name() != ".lock" {
            std::fs::copy(e.path(), dir.join(e.file_name())).unwrap();
        }
    }
    dir
}

/// Regression (found by the checkpoint fuzz target): a checkpoint whose last eigendecomposition
/// is past its evaluations made CMA-ES subtract with overflow; refused now, naming the field.
#[test]
fn a_checkpoint_decomposed_after_its_evaluations_is_refused() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let path = root.join("regressions/checkpoint/eig-evaluations-past-evaluations.json");
    let ck = run::parse_checkpoint(&std::fs::read_to_string(&path).unwrap(), &path).unwrap();
    let err = run::check_checkpoint(&root, &ck, 6, 4, 2)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("checkpoint.json") && err.contains("cma.eig_evaluations (19)"),
        "{err}"
    );
}
