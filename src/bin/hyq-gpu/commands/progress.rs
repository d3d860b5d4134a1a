//! What `optimize` shows and how it stops: the progress (a bar per run on a terminal, plain lines
//! otherwise), the outcome of a run, and Ctrl-C / SIGTERM.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Result;
use signal_hook::consts::{SIGINT, SIGTERM};

use hyq_gpu::run::{self, Checkpoint, GenerationRow};

use crate::Interrupted;

/// Ctrl-C (SIGINT) and SIGTERM: the generation in flight finishes, its checkpoint and the best so
/// far are written, and the command exits 130 or 143. A second signal of the same kind exits at
/// once; the run directory stays resumable (every file is written atomically).
pub struct Interrupts {
    int: Arc<AtomicBool>,
    term: Arc<AtomicBool>,
}

impl Interrupts {
    pub fn install() -> Result<Self> {
        let int = Arc::new(AtomicBool::new(false));
        let term = Arc::new(AtomicBool::new(false));
        for (signal, flag, code) in [(SIGINT, &int, 130), (SIGTERM, &term, 143)] {
            // The exit is checked before the flag is set, so it only fires on the second signal.
            signal_hook::flag::register_conditional_shutdown(signal, code, Arc::clone(flag))?;
            signal_hook::flag::register(signal, Arc::clone(flag))?;
        }
        Ok(Self { int, term })
    }

    /// The signal caught so far, as (name, exit code).
    pub fn caught(&self) -> Option<(&'static str, u8)> {
        if self.int.load(Ordering::SeqCst) {
            Some(("Ctrl-C", 130))
        } else if self.term.load(Ordering::SeqCst) {
            Some(("SIGTERM", 143))
        } else {
            None
        }
    }

    /// After the runs in `dirs`: an error that exits with the signal's code and says how to go
    /// on.
    pub fn check(&self, dirs: &[PathBuf]) -> Result<()> {
        match self.caught() {
            None => Ok(()),
            Some((name, code)) => Err(anyhow::Error::new(Interrupted {
                code,
                message: format!(
                    "interrupted by {name}: the checkpoint and the best candidate so far are written; continue with `hyq-gpu optimize --resume {}`",
                    dirs.iter()
                        .map(|d| d.display().to_string())
                        .collect::<Vec<_>>()
                        .join(" ")
                ),
            })),
        }
    }
}

/// Progress: a bar on a terminal, otherwise a plain line at most every second.
pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
    last_line: std::time::Instant,
    start_rollouts: usize,
    start: std::time::Instant,
    /// The stage of the last generation shown.
    stage: Option<usize>,
    /// What each line starts with where several runs go together ("seed 3: ").
    label: String,
}

impl Progress {
    pub fn new(total: usize, plain: bool, done: usize) -> Self {
        Self::of_run(total, plain, done, None)
    }

    /// The progress of one of several runs going together: its bar in `bars`, `label` before
    /// each of its lines.
    pub fn of_run(
        total: usize,
        plain: bool,
        done: usize,
        together: Option<(&indicatif::MultiProgress, String)>,
    ) -> Self {
        use std::io::IsTerminal;
        let label = together
            .as_ref()
            .map_or(String::new(), |(_, l)| format!("{l}: "));
        let bar = (!plain && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(total as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{prefix}{bar:30.cyan/blue} {pos}/{len} rollouts  {msg}  ETA {eta}",
                )
                .expect("valid template"),
            );
            b.set_prefix(label.clone());
            b.set_position(done as u64);
            match &together {
                Some((bars, _)) => bars.add(b),
                None => b,
            }
        });
        Self {
            bar,
            last_line: std::time::Instant::now() - std::time::Duration::from_secs(10),
            start_rollouts: done,
            start: std::time::Instant::now(),
            stage: None,
            label,
        }
    }

    /// Shows a generation; always asks the run to go on.
    pub fn update(&mut self, row: &GenerationRow, ck: &Checkpoint) -> bool {
        let rate = (row.rollouts - self.start_rollouts) as f64
            / self.start.elapsed().as_secs_f64().max(1e-9);
        if let Some(before) = self.stage.filter(|&s| s != row.stage) {
            let line = format!(
                "{}stage {}: from the kept motion of stage {}",
                self.label,
                row.stage + 1,
                before + 1
            );
            match &self.bar {
                Some(b) => b.println(line),
                None => eprintln!("{line}"),
            }
        }
        self.stage = Some(row.stage);
        let msg = format!(
            "{}gen {} best {:.3} median {:.3} sigma {:.4} success {:.0}%{} {:.0} rollouts/s{}",
            if row.stage > 0 {
                format!("stage {} ", row.stage + 1)
            } else {
                String::new()
            },
            row.generation,
            row.best_so_far,
            row.median,
            row.sigma,
            row.success_rate * 100.0,
            match ck
                .chosen
                .as_ref()
                .map(|c| (c.validation_rate, c.confirmation_rate))
            {
                Some((Some(v), Some(c))) => format!(
                    " (kept: {:.0}% validated, {:.0}% confirmed)",
                    v * 100.0,
                    c * 100.0
                ),
                Some((Some(v), None)) => format!(" (kept: {:.0}% validated)", v * 100.0),
                _ => String::new(),
            },
            rate,
            match ck.first_success_rollouts {
                Some(n) => format!(" goal reached at {n}"),
                None => String::new(),
            }
        );
        match &self.bar {
            Some(b) => {
                b.set_position(row.rollouts as u64);
                b.set_message(msg);
            }
            None => {
                if self.last_line.elapsed().as_secs_f64() >= 1.0 || ck.stop_reason.is_some() {
                    eprintln!(
                        "{}rollouts {}/{}: {msg}",
                        self.label, row.rollouts, ck.max_evals
                    );
                    self.last_line = std::time::Instant::now();
                }
            }
        }
        true
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        }
    }
}

pub fn print_outcome(outcome: &run::RunOutcome) {
    let ck = &outcome.checkpoint;
    println!(
        "\nstopped: {}",
        ck.stop_reason.as_deref().unwrap_or("interrupted")
    );
    let last = ck.rows.last();
    println!(
        "{} rollouts, {} generations, {:.1} s",
        last.map_or(0, |r| r.rollouts),
        last.map_or(0, |r| r.generation),
        ck.wall_seconds
    );
    // A staged run: what each stage did (its goal, where it reached one).
    if ck.rows.iter().any(|r| r.stage > 0) {
        for stage in 0..=ck.stage {
            let rows: Vec<_> = ck.rows.iter().filter(|r| r.stage == stage).collect();
            let (Some(first), Some(last)) = (rows.first(), rows.last()) else {
                if stage < ck.stage {
                    // Passed over at the goal of the last stage before it that reached one.
                    let why = ck.rows.iter().rev().find(|r| r.stage < stage && r.success);
                    match why {
                        Some(r) => println!(
                            "stage {}: not run (stage {} reached its goal)",
                            stage + 1,
                            r.stage + 1
                        ),
                        None => println!("stage {}: not run", stage + 1),
                    }
                }
                continue;
            };
            let goal = rows.iter().find(|r| r.success).map_or(String::new(), |r| {
                format!(", goal reached at rollout {}", r.rollouts)
            });
            // The best rate of the stage's rows, as ", best NAME N%" (nothing where none was judged).
            let best = |rate: fn(&GenerationRow) -> Option<f64>, name: &str| {
                rows.iter()
                    .filter_map(|r| rate(r))
                    .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))))
                    .map_or(String::new(), |v| {
                        format!(", best {name} {:.0}%", v * 100.0)
                    })
            };
            let validated = best(|r| r.validation_rate, "validated");
            let confirmed = best(|r| r.confirmation_rate, "confirmed");
            println!(
                "stage {}: generations {} to {}, rollouts to {}{goal}{validated}{confirmed}",
                stage + 1,
                first.generation,
                last.generation,
                last.rollouts
            );
        }
    }
    match (ck.first_success_rollouts, &ck.chosen) {
        (Some(n), _) => println!(
            "goal first reached after {n} rollouts ({:.1} s)",
            ck.first_success_seconds.unwrap_or(0.0)
        ),
        (None, Some(c)) if c.validation_rate.is_some() => println!(
            "goal not reached: the kept motion passes {:.0}% of the validation worlds{}, short \
             of search.target_success",
            c.validation_rate.unwrap_or(0.0) * 100.0,
            c.confirmation_rate.map_or(String::new(), |v| format!(
                " and {:.0}% of the confirmation worlds",
                v * 100.0
            ))
        ),
        (None, _) => println!("goal not reached"),
    }
    if let Some(c) = &ck.chosen {
        println!(
            "kept candidate: cost {:.4} (rollout {}), success in {:.0}% of its {} worlds",
            c.cost,
            c.rollouts,
            c.success_rate * 100.0,
            c.world_costs.len().max(1)
        );
        if let Some(v) = c.validation_rate {
            println!("  and in {:.0}% of the run's validation worlds", v * 100.0);
        }
        if let Some(v) = c.confirmation_rate {
            println!(
                "  and in {:.0}% of the run's confirmation worlds",
                v * 100.0
            );
        }
    }
    if let Some(r) = &outcome.report {
        println!("in the nominal world:\n{r}");
    }
    if let Some(r) = &outcome.robustness {
        println!("{r}");
    }
    println!("run directory: {}", outcome.dir.display());
}
