//! The `robustness` figure: a motion's success rate on held-out worlds against each randomised
//! parameter, one panel per parameter, one bar per bin (`robustness.json`).

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::report::plots::Figure;
use crate::run::RobustnessReport;

pub(crate) struct Robustness<'a>(pub &'a RobustnessReport);

fn e<T: std::fmt::Display>(x: T) -> String {
    x.to_string()
}

impl Figure for Robustness<'_> {
    fn size(&self) -> (u32, u32) {
        let rows = self.0.bins.len().div_ceil(3).max(1) as u32;
        (1100, 90 + 230 * rows)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let r = self.0;
        root.fill(&WHITE).map_err(e)?;
        let root = root
            .titled(
                &format!(
                    "{}: success in {} of {} held-out worlds ({:.1}%), by parameter",
                    r.task,
                    r.successes,
                    r.worlds,
                    r.success_rate * 100.0
                ),
                ("sans-serif", 20),
            )
            .map_err(e)?;
        let rows = r.bins.len().div_ceil(3).max(1);
        let panels = root.split_evenly((rows, 3));
        for (b, area) in r.bins.iter().zip(panels.iter()) {
            let lo = b.edges.first().copied().unwrap_or(0.0);
            let hi = b.edges.last().copied().unwrap_or(1.0);
            let hi = if hi > lo { hi } else { lo + 1.0 };
            let mut c = ChartBuilder::on(area)
                .caption(&b.parameter, ("sans-serif", 15))
                .margin(8)
                .x_label_area_size(26)
                .y_label_area_size(40)
                .build_cartesian_2d(lo..hi, 0.0..1.05)
                .map_err(e)?;
            c.configure_mesh()
                .y_desc("success")
                .x_labels(4)
                .y_labels(3)
                .label_style(("sans-serif", 11))
                .draw()
                .map_err(e)?;
            let bars = b
                .edges
                .windows(2)
                .zip(b.success_rate.iter().zip(&b.worlds))
                .filter(|(_, (_, n))| **n > 0)
                .map(|(w, (rate, _))| {
                    let pad = (w[1] - w[0]) * 0.08;
                    Rectangle::new(
                        [(w[0] + pad, 0.0), (w[1] - pad, *rate)],
                        RGBColor(0, 114, 178).mix(0.75).filled(),
                    )
                });
            c.draw_series(bars).map_err(e)?;
        }
        Ok(())
    }
}
