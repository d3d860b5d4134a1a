//! A full disk and a read-only disk (issue 10): every command that writes fails with exit 1 and a
//! message naming the file and the cause, the earlier good run survives unchanged, and no
//! temporary file or half-built run is left. Each scenario runs in a private mount namespace
//! (`unshare -rm`) on a small tmpfs, so nothing outside the test sees the full disk.

use std::collections::BTreeMap;

use crate::common::tmpdir;

/// Runs `script` (bash, with `$B` the binary and `$D` an empty tmpfs of 32 MiB) in a private
/// mount namespace; None where this machine cannot make one (the test is then skipped, or fails
/// with HYQ_GPU_REQUIRE_MOUNT=1).
fn in_tmpfs(name: &str, script: &str) -> Option<String> {
    let d = tmpdir(name);
    let prelude = r#"set -u
mount -t tmpfs -o size=32m tmpfs "$D" || { echo "no-mount"; exit 0; }
ARGS="--task rear --pop 4 --worlds 1 --holdout 2 --max-evals 8 --backend cpu --no-progress-bar"
# Every file of the run directory with its hash, sorted.
snap() { (cd "$D/run" && find . -type f ! -name .lock -exec sha256sum {} + | sort); }
# Runs a command; prints "rc NAME CODE" and "err NAME ITS-ERROR-LINE" (with its causes).
try() { local name=$1; shift; local err; err=$("$B" "$@" 2>&1 >/dev/null); local rc=$?;
        echo "rc $name $rc"; echo "err $name $(printf '%s' "$err" | grep -A3 '^error:' | tr '\n' ' ')"; }
leftovers() { find "$D" \( -name '.*.tmp*' -o -name '*.replacing' \) | sed 's/^/leftover /'; }
"$B" optimize $ARGS --seed 1 --out "$D/run" >/dev/null 2>&1 || echo "good-run-failed"
"$B" replay "$D/run" --balance 0.2 --backend cpu >/dev/null 2>&1 || echo "good-replay-failed"
before=$(snap)
"#;
    let out = std::process::Command::new("unshare")
        .args(["-rm", "bash", "-c"])
        .arg(format!("{prelude}{script}"))
        .env("B", assert_cmd::cargo::cargo_bin!("hyq-gpu"))
        .env("D", &d)
        .output();
    let required = std::env::var("HYQ_GPU_REQUIRE_MOUNT").is_ok_and(|v| v == "1");
    let stdout = match out {
        Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout).to_string(),
        other => {
            assert!(!required, "unshare -rm failed: {other:?}");
            eprintln!("skipped: no private mount namespace here ({other:?})");
            return None;
        }
    };
    if stdout.contains("no-mount") {
        assert!(!required, "cannot mount a tmpfs in a private namespace");
        eprintln!("skipped: cannot mount a tmpfs here");
        return None;
    }
    assert!(!stdout.contains("good-"), "the good run failed: {stdout}");
    Some(stdout)
}

/// The exit codes and first error lines of the script's commands, by name.
fn results(stdout: &str) -> (BTreeMap<String, i32>, BTreeMap<String, String>) {
    let (mut rc, mut err) = (BTreeMap::new(), BTreeMap::new());
    for line in stdout.lines() {
        if let Some(rest) = line.strip_prefix("rc ") {
            let (name, code) = rest.rsplit_once(' ').unwrap();
            rc.insert(name.to_string(), code.parse().unwrap());
        } else if let Some(rest) = line.strip_prefix("err ") {
            let (name, msg) = rest.split_once(' ').unwrap_or((rest, ""));
            err.insert(name.to_string(), msg.to_string());
        }
    }
    (rc, err)
}

/// The commands that write into a run directory, each given a name.
const WRITERS: &str = r#"
try force optimize $ARGS --seed 2 --force --out "$D/run"
try resume optimize --resume "$D/run" --no-progress-bar
try replay replay "$D/run" --balance 0.2 --backend cpu
try export export "$D/run"
try export-json export "$D/run" --format json
try plot plot "$D/run"
try view view "$D/run"
try new-run optimize $ARGS --seed 3 --out "$D/other"
[ "$before" = "$(snap)" ] && echo "run unchanged" || { echo "run changed"; snap; }
leftovers
"#;

fn check(stdout: &str, cause: &str) {
    let (rc, err) = results(stdout);
    assert!(stdout.contains("run unchanged"), "{stdout}");
    assert!(!stdout.contains("leftover"), "{stdout}");
    for name in [
        "force",
        "replay",
        "export",
        "export-json",
        "plot",
        "view",
        "new-run",
    ] {
        assert_eq!(rc[name], 1, "{name}: {stdout}");
        let msg = &err[name];
        assert!(
            msg.starts_with("error: cannot write") || msg.starts_with("error: cannot draw"),
            "{name}: {msg}"
        );
        assert!(
            msg.contains(cause),
            "{name}: the cause ({cause}) is not printed: {msg}"
        );
        assert!(
            !msg.contains(".tmp"),
            "{name}: names a temporary file: {msg}"
        );
    }
    // The run had finished; resume cannot take the run's lock on this disk (exit 1) or says the
    // run finished (exit 2): either way it changes nothing.
    assert!(matches!(rc["resume"], 1 | 2), "{stdout}");
}

/// Runs the writers on a tmpfs after `setup` (bash) and checks them against `cause`.
fn writers_fail_after(name: &str, setup: &str, cause: &str) {
    if let Some(stdout) = in_tmpfs(name, &format!("{setup}\n{WRITERS}")) {
        check(&stdout, cause);
    }
}

/// Regression (issue 10): on a full disk `--force` deleted the old run before the new one was
/// written, and both were lost.
#[test]
fn a_full_disk_keeps_the_earlier_run_and_leaves_no_temporary_file() {
    writers_fail_after(
        "full-disk",
        "dd if=/dev/zero of=\"$D/filler\" bs=64k 2>/dev/null",
        "No space left on device",
    );
}

/// Regression (issue 10): on a read-only disk `view` exited 2 and every other command 1.
#[test]
fn a_read_only_disk_fails_every_writer_with_exit_1_and_changes_nothing() {
    writers_fail_after(
        "read-only-disk",
        "mount -o remount,ro \"$D\"",
        "Read-only file system",
    );
}
