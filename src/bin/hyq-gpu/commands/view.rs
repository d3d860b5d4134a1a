//! `hyq-gpu view`: a self-contained HTML page that replays the motion in 3D.

use anyhow::Result;

use hyq_gpu::report::{ReportError, view};

use crate::args::ViewArgs;
use crate::bad_input;

pub fn run(args: ViewArgs) -> Result<()> {
    let path = view::view(&args.path, args.out).map_err(|e| match e {
        ReportError::Draw { .. } => anyhow::Error::new(e),
        other => bad_input(other),
    })?;
    println!("wrote {} (open it in a browser)", path.display());
    Ok(())
}
