//! `hyq-gpu plot`: PNG and SVG figures of a run directory or a trajectory CSV.

use anyhow::Result;

use hyq_gpu::report::plots;

use super::classify_report_error;
use crate::args::PlotArgs;

pub fn run(args: PlotArgs) -> Result<()> {
    let data = plots::PlotData::load(&args.path).map_err(classify_report_error)?;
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
    for f in plots::plot(&data, &out).map_err(classify_report_error)? {
        println!("wrote {}", f.display());
    }
    Ok(())
}
