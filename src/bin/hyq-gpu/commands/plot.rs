//! `hyq-gpu plot`: PNG and SVG figures of a run directory or a trajectory CSV.

use anyhow::Result;

use hyq_gpu::report::{ReportError, plots};

use crate::args::PlotArgs;
use crate::bad_input;

pub fn run(args: PlotArgs) -> Result<()> {
    let data = plots::PlotData::load(&args.path).map_err(|e| match e {
        ReportError::Draw { .. } => anyhow::Error::new(e),
        other => bad_input(other),
    })?;
    let out = args.out.unwrap_or_else(|| {
        if args.path.is_dir() {
            args.path.join("plots")
        } else {
            args.path
                .parent()
                .unwrap_or(std::path::Path::new("."))
                .join("plots")
        }
    });
    for f in plots::plot(&data, &out)? {
        println!("wrote {}", f.display());
    }
    Ok(())
}
