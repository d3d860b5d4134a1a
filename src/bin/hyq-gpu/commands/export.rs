//! `hyq-gpu export`: a run's joint position and torque references for a robot's controller.

use anyhow::Result;

use hyq_gpu::run;

use super::classify_run_error;
use crate::args::{ExportArgs, FormatArg};

pub fn run(args: ExportArgs) -> Result<()> {
    let format = match args.format {
        FormatArg::Csv => run::export::Format::Csv,
        FormatArg::Json => run::export::Format::Json,
    };
    let path =
        run::export::export(&args.dir, args.rate, format, args.out).map_err(classify_run_error)?;
    println!("wrote {}", path.display());
    Ok(())
}
