//! `hyq-gpu view`: a self-contained HTML page that replays the motion in 3D.

use anyhow::Result;

use hyq_gpu::report::view;

use super::classify_report_error;
use crate::args::ViewArgs;

pub fn run(args: ViewArgs) -> Result<()> {
    let path = view::view(&args.path, args.out).map_err(classify_report_error)?;
    println!("wrote {} (open it in a browser)", path.display());
    Ok(())
}
