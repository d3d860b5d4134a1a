//! The `hyq-gpu` binary: parses the command line, runs it, prints the error chain on failure.
//!
//! Exit codes: 0 on success, 2 for bad input (a flag, a task file, a URDF, a run directory),
//! 1 for a failure while running.

mod args;
mod bench;
mod commands;
mod watchdog;

use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;

use args::{Cli, Command};

/// An error caused by the user's input (exit code 2), as opposed to a failure while running (1).
/// It shows as the error it wraps.
#[derive(Debug)]
struct BadInput(anyhow::Error);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Display::fmt(&self.0, f)
    }
}

impl std::error::Error for BadInput {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

/// A run stopped by a signal after writing its checkpoint: exits with `code` (130 for Ctrl-C, 143
/// for SIGTERM) and prints `message`, not as an error.
#[derive(Debug)]
struct Interrupted {
    code: u8,
    message: String,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Interrupted {}

/// Marks an error as the user's (exit code 2).
fn bad_input(e: impl Into<anyhow::Error>) -> anyhow::Error {
    anyhow::Error::new(BadInput(e.into()))
}

fn main() -> ExitCode {
    // A closed pipe (`hyq-gpu model | head`) ends the program quietly, as it does `cat`, instead
    // of a panic in `println!`: Rust ignores SIGPIPE by default.
    #[cfg(unix)]
    // SAFETY: called before any thread starts; SIG_DFL is a valid handler.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    quiet_device_select();
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<Interrupted>().is_some() => {
            let i = e.downcast_ref::<Interrupted>().expect("checked");
            eprintln!("{i}");
            ExitCode::from(i.code)
        }
        Err(e) => {
            let mut chain = e.chain();
            if let Some(first) = chain.next() {
                eprintln!("error: {first}");
            }
            for cause in chain {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::from(if e.downcast_ref::<BadInput>().is_some() {
                2
            } else {
                1
            })
        }
    }
}

/// Mesa's Vulkan device-select layer asks the Wayland compositor which GPU drives the display;
/// without a usable `XDG_RUNTIME_DIR` (a server, a container, CI) libwayland prints "error:
/// XDG_RUNTIME_DIR is invalid or not set in the environment." twice while adapters are listed,
/// which reads as a failure of the command. The GPU backend draws no window and ranks the adapters
/// itself, so the layer is switched off then (`NODEVICE_SELECT=1`), unless the user set it or
/// picks a device through it (`MESA_VK_DEVICE_SELECT`). Nothing else is silenced.
fn quiet_device_select() {
    // libwayland takes only an absolute path.
    let runtime_dir_usable = std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| {
        let d = std::path::Path::new(&d);
        d.is_absolute() && d.is_dir()
    });
    let user_chose = ["NODEVICE_SELECT", "MESA_VK_DEVICE_SELECT"]
        .iter()
        .any(|v| std::env::var_os(v).is_some());
    if !runtime_dir_usable && !user_chose {
        // SAFETY: called at the start of main, before any thread starts.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
}

fn run(cli: Cli) -> Result<()> {
    use commands::*;
    hyq_gpu::urdf::mesh::set_package_path(cli.package_path.clone());
    match cli.command {
        Command::Model(args) => model::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Optimize(args) => optimize::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Evaluate(args) => evaluate::run(args),
        Command::Export(args) => export::run(args),
        Command::Tasks => tasks::run(),
        Command::Plot(args) => plot::run(args),
        Command::View(args) => view::run(args),
        Command::Info => info::run(),
        Command::Bench(args) => bench::run(args),
        Command::Library(args) => library::run(args),
    }
}
