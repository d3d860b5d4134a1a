//! The `hyq-gpu` binary: output, files written, error messages and exit codes.

use assert_cmd::Command;

fn hyq() -> Command {
    Command::new(assert_cmd::cargo::cargo_bin!("hyq-gpu"))
}

fn tmpdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("hyq-gpu-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stdout_of(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn failure_of(cmd: &mut Command) -> (i32, String) {
    let out = cmd.output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn model_prints_the_embedded_robot() {
    let out = stdout_of(hyq().arg("model"));
    assert!(out.contains("total mass 80.510 kg"), "{out}");
    assert!(out.contains("lf_kfe_joint") && out.contains("-2.9147"));
    assert!(out.contains("21 collision spheres"));
}

#[test]
fn simulate_writes_a_csv_trajectory() {
    let d = tmpdir("simulate");
    let csv = d.join("stand.csv");
    let out = stdout_of(
        hyq()
            .args(["simulate", "--duration", "0.5", "--out"])
            .arg(&csv),
    );
    assert!(out.contains("wrote"), "{out}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    for col in [
        "time",
        "base_z",
        "roll",
        "pitch",
        "yaw",
        "q_lf_haa_joint",
        "qd_rh_kfe_joint",
        "tau_lh_hfe_joint",
        "contact_normal_force",
    ] {
        assert!(header.split(',').any(|c| c == col), "missing column {col}");
    }
    assert_eq!(lines.count(), 501);
}

#[test]
fn simulate_drop_and_side_run() {
    let d = tmpdir("scenarios");
    for s in ["drop", "side"] {
        let csv = d.join(format!("{s}.csv"));
        stdout_of(
            hyq()
                .args(["simulate", "--scenario", s, "--duration", "0.3", "--out"])
                .arg(&csv),
        );
        assert!(csv.exists());
    }
}

#[test]
fn an_existing_output_is_not_overwritten_without_force() {
    let d = tmpdir("force");
    let csv = d.join("t.csv");
    std::fs::write(&csv, "precious").unwrap();
    let (code, err) = failure_of(
        hyq()
            .args(["simulate", "--duration", "0.1", "--out"])
            .arg(&csv),
    );
    assert_eq!(code, 2);
    assert!(err.contains("--force"), "{err}");
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), "precious");
    stdout_of(
        hyq()
            .args(["simulate", "--duration", "0.1", "--force", "--out"])
            .arg(&csv),
    );
    assert_ne!(std::fs::read_to_string(&csv).unwrap(), "precious");
}

#[test]
fn a_broken_urdf_is_a_clear_error_with_exit_code_2() {
    let d = tmpdir("broken");
    let urdf = d.join("broken.urdf");
    std::fs::write(&urdf, r#"<robot name="x"><link name="a"></robot>"#).unwrap();
    let (code, err) = failure_of(hyq().arg("model").arg(&urdf));
    assert_eq!(code, 2);
    assert!(err.starts_with("error: loading"), "{err}");
    assert!(err.contains("not valid XML"), "{err}");
    let (code, err) = failure_of(hyq().arg("model").arg(d.join("missing.urdf")));
    assert_eq!(code, 2);
    assert!(err.contains("missing.urdf"), "{err}");
}

#[test]
fn impossible_options_are_rejected_with_exit_code_2() {
    for args in [
        vec!["simulate", "--duration=-1"],
        vec!["simulate", "--dt", "0"],
        vec!["simulate", "--substeps", "0"],
        vec!["simulate", "--friction", "nan"],
    ] {
        let (code, err) = failure_of(hyq().args(&args));
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains("must be") || err.contains("at least"),
            "{args:?}: {err}"
        );
    }
}
