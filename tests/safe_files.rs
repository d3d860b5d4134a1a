//! Shared files are safe to open: names and descriptions from task files and URDFs cannot run as
//! script in the replay page, and any name survives the CSV files (RFC 4180 quoting).

use hyq_gpu::report::Table;
use hyq_gpu::sim::{Scenario, initial_state, simulate_pd};
use hyq_gpu::task::Task;
use hyq_gpu::{Model, SimConfig};

use crate::cli::{chromium, headless};
use crate::common::{brief_optimize, hyq, stdout_of, tmpdir};

/// Sets `data-pwned` on the page's body if it ever runs, as a script or an event handler.
const PAYLOAD: &str = r#"x</script><script>document.body.dataset.pwned="1"</script><img src=x onerror="document.body.dataset.pwned='2'">&amp;"#;

fn xml_attr(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The embedded HyQ2Max's URDF with the robot, link and joint names replaced (`(old, new)`).
fn renamed_urdf(renames: &[(&str, &str)]) -> String {
    let mut text = hyq_gpu::urdf::HYQ2MAX_URDF.to_string();
    for (old, new) in renames {
        text = text.replace(&format!("\"{old}\""), &format!("\"{}\"", xml_attr(new)));
    }
    text
}

/// A rear task on the URDF at `urdf` (in the task file's folder), named and described `label`.
fn task_file(dir: &std::path::Path, urdf: &str, label: &str) -> std::path::PathBuf {
    let mut task = Task::load("rear").unwrap();
    task.name = label.to_string();
    task.description = label.to_string();
    task.model = urdf.to_string();
    // Renamed joints have no mirror partners by name: every joint its own policy.
    task.policy.map = hyq_gpu::policy::MapKind::Independent;
    let path = dir.join("task.toml");
    std::fs::write(&path, task.to_toml()).unwrap();
    path
}

fn optimize_briefly(task: &std::path::Path, out: &std::path::Path) {
    stdout_of(
        brief_optimize()
            .arg("--task")
            .arg(task)
            .arg("--out")
            .arg(out),
    );
}

#[test]
fn script_payloads_in_names_never_run_in_the_replay_page() {
    let d = tmpdir("payload");
    let urdf = renamed_urdf(&[
        ("hyq2max", PAYLOAD),
        ("lf_haa_joint", &format!("lf_haa{PAYLOAD}")),
        ("lf_hipassembly", &format!("lf_hip{PAYLOAD}")),
    ]);
    std::fs::write(d.join("robot.urdf"), urdf).unwrap();
    // The loader keeps the names as they are.
    let model = hyq_gpu::urdf::load_from_file(d.join("robot.urdf")).unwrap();
    assert_eq!(model.name, PAYLOAD);
    assert!(
        model
            .joints
            .iter()
            .any(|j| j.name == format!("lf_haa{PAYLOAD}"))
    );
    let task = task_file(&d, "robot.urdf", PAYLOAD);
    let run = d.join("run");
    optimize_briefly(&task, &run);
    stdout_of(hyq().arg("view").arg(&run));
    stdout_of(
        hyq()
            .args(["simulate", "--duration", "0.2", "--urdf"])
            .arg(d.join("robot.urdf"))
            .arg("--out")
            .arg(d.join("sim.csv")),
    );
    stdout_of(hyq().arg("view").arg(d.join("sim.csv")));
    for page in [run.join("view.html"), d.join("sim.html")] {
        let html = std::fs::read_to_string(&page).unwrap();
        // The data cannot end its element: no raw '<' of a payload anywhere in the page.
        assert!(!html.contains("pwned=\"1\"</script>"), "{}", page.display());
        assert!(!html.contains("<img src=x"), "{}", page.display());
        assert!(
            html.contains("Content-Security-Policy"),
            "{}",
            page.display()
        );
        assert!(html.contains("default-src 'none'"), "{}", page.display());
        let Some(browser) = chromium() else { continue };
        let url = format!("file://{}#t=0.1", page.display());
        let (dom, log) = headless(&browser, &url, &["--dump-dom"]);
        assert!(
            dom.contains("data-status=\"ok\""),
            "{}: page did not finish: {}",
            page.display(),
            &dom[..dom.len().min(400)]
        );
        assert!(
            !dom.contains("data-pwned"),
            "{}: a payload ran",
            page.display()
        );
        let console = crate::cli::page_messages(&log);
        assert!(console.is_empty(), "console messages: {console:?}");
        if page.starts_with(&run) {
            // The task's name is shown, as text.
            assert!(
                dom.contains("x&lt;/script&gt;&lt;script&gt;document.body.dataset.pwned"),
                "{}",
                &dom[..dom.len().min(2000)]
            );
        }
    }
}

/// Joint and foot names with a comma, quotes, spaces and non-ASCII letters.
const ODD: [(&str, &str); 4] = [
    ("lf_haa_joint", "lf_haa,joint"),
    ("rf_haa_joint", "rf \"haa\" joint"),
    ("lh_haa_joint", " lh haa jöint "),
    ("lf_foot", "lf_foot, \"front\" left"),
];

#[test]
fn names_with_commas_quotes_spaces_and_non_ascii_round_trip_through_every_csv() {
    let d = tmpdir("odd-names");
    std::fs::write(d.join("robot.urdf"), renamed_urdf(&ODD)).unwrap();
    // simulate -> plot, view.
    let sim = d.join("sim.csv");
    stdout_of(
        hyq()
            .args(["simulate", "--duration", "0.2", "--urdf"])
            .arg(d.join("robot.urdf"))
            .arg("--out")
            .arg(&sim),
    );
    let table = Table::read(&sim).unwrap();
    for (_, name) in ODD.iter().take(3) {
        for kind in ["q", "qd", "tau"] {
            assert!(table.has(&format!("{kind}_{name}")), "{:?}", table.names);
        }
    }
    assert_eq!(table.rows[0].len(), table.names.len());
    stdout_of(
        hyq()
            .arg("plot")
            .arg(&sim)
            .arg("--out")
            .arg(d.join("sim-plots")),
    );
    stdout_of(hyq().arg("view").arg(&sim));
    // optimize -> best_trajectory.csv, generations.csv -> plot, view, export (CSV and JSON).
    let task = task_file(&d, "robot.urdf", "odd names");
    let run = d.join("run");
    optimize_briefly(&task, &run);
    let best = Table::read(&run.join("best_trajectory.csv")).unwrap();
    assert!(best.has("target_lf_haa,joint"), "{:?}", best.names);
    assert!(
        best.has("force_lf_foot, \"front\" left_z"),
        "{:?}",
        best.names
    );
    Table::read(&run.join("generations.csv")).unwrap();
    stdout_of(hyq().arg("plot").arg(&run));
    stdout_of(hyq().arg("view").arg(&run));
    stdout_of(hyq().arg("export").arg(&run));
    let mut refs = csv::Reader::from_path(run.join("references.csv")).unwrap();
    let header: Vec<String> = refs.headers().unwrap().iter().map(String::from).collect();
    for (_, name) in ODD.iter().take(3) {
        assert!(header.contains(&format!("q_ref_{name}")), "{header:?}");
        assert!(header.contains(&format!("tau_ref_{name}")), "{header:?}");
    }
    let first = refs.records().next().unwrap().unwrap();
    assert_eq!(first.len(), header.len());
    stdout_of(hyq().arg("export").arg(&run).args(["--format", "json"]));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("references.json")).unwrap())
            .unwrap();
    assert!(
        json["joints"]
            .as_array()
            .unwrap()
            .iter()
            .any(|n| n == "rf \"haa\" joint")
    );
}

#[test]
fn a_newline_in_a_name_survives_the_trajectory_csv() {
    // The URDF loader refuses control characters in names; the CSV layer still quotes them.
    let model: Model<f32> = Model::hyq2max().cast();
    let cfg = SimConfig::<f32>::default();
    let (mut state, pose) = initial_state(&model, &cfg, Scenario::Stand);
    let mut traj = simulate_pd(&model, &cfg, &mut state, &pose, 600.0, 10.0, 0.01);
    traj.joint_names[0] = "two\nlines, \"quoted\"".to_string();
    let path = tmpdir("newline").join("t.csv");
    traj.write_csv(&path).unwrap();
    let table = Table::read(&path).unwrap();
    assert!(table.has("q_two\nlines, \"quoted\""), "{:?}", table.names);
    assert_eq!(table.rows.len(), traj.samples.len());
}
