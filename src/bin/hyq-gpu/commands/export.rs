//! `hyq-gpu export`: a run's joint position and torque references for a robot's controller.

use anyhow::Result;

use super::classify_run_error;
use crate::args::ExportArgs;

pub fn run(args: ExportArgs) -> Result<()> {
    let path = args
        .references
        .export(&args.dir)
        .map_err(classify_run_error)?;
    println!("wrote {}", path.display());
    Ok(())
}
