//! The figures of `hyq-gpu plot`, each drawable on any plotters backend.

use std::ops::Range;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::report::Table;
use crate::report::plots::{Figure, PlotData};

fn span(vs: &[&[f64]]) -> Range<f64> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in vs {
        for &x in v.iter().filter(|x| x.is_finite()) {
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let pad = ((hi - lo) * 0.08).max(1e-3);
    (lo - pad)..(hi + pad)
}

// Okabe and Ito's colours, told apart with any colour vision.
const COLORS: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(0, 0, 0),
    RGBColor(86, 180, 233),
];

fn e<T: std::fmt::Display>(x: T) -> String {
    x.to_string()
}

/// Draws named series on one chart with a legend; `hlines` are dashed-grey reference levels.
#[allow(clippy::too_many_arguments)]
fn chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    x: &[f64],
    series: &[(&str, Vec<f64>)],
    hlines: &[(&str, f64)],
    ylabel: &str,
    vline: Option<f64>,
    font: u32,
) -> Result<(), String> {
    let mut all: Vec<&[f64]> = series.iter().map(|(_, v)| v.as_slice()).collect();
    let levels: Vec<f64> = hlines.iter().map(|(_, v)| *v).collect();
    all.push(&levels);
    let yr = span(&all);
    let xr = span(&[x]);
    let mut c = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", font))
        .margin(6)
        .x_label_area_size(28)
        .y_label_area_size(52)
        .build_cartesian_2d(xr.clone(), yr.clone())
        .map_err(e)?;
    c.configure_mesh()
        .x_desc("time (s)")
        .y_desc(ylabel)
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(e)?;
    if let Some(t) = vline {
        c.draw_series(LineSeries::new(
            vec![(t, yr.start), (t, yr.end)],
            BLACK.mix(0.3),
        ))
        .map_err(e)?;
    }
    for (k, (name, level)) in hlines.iter().enumerate() {
        let col = COLORS[k % COLORS.len()].mix(0.6);
        c.draw_series(LineSeries::new(
            vec![(xr.start, *level), (xr.end, *level)],
            col.stroke_width(1),
        ))
        .map_err(e)?
        .label(*name)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], col));
    }
    for (k, (name, v)) in series.iter().enumerate() {
        let col = COLORS[k % COLORS.len()];
        c.draw_series(LineSeries::new(
            x.iter().cloned().zip(v.iter().cloned()),
            col.stroke_width(2),
        ))
        .map_err(e)?
        .label(*name)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], col.stroke_width(2)));
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .label_font(("sans-serif", 12))
        .draw()
        .map_err(e)?;
    Ok(())
}

pub(super) struct Trunk<'a>(pub(super) &'a PlotData);

impl Figure for Trunk<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 700)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let d = self.0;
        root.fill(&WHITE).map_err(e)?;
        let root = root
            .titled(&format!("Trunk: {}", d.title), ("sans-serif", 20))
            .map_err(e)?;
        let parts = root.split_evenly((2, 1));
        let t = d.trajectory.col("time").unwrap_or_default();
        let col = |n: &str| d.trajectory.col(n).unwrap_or_default();
        let deg = |n: &str| col(n).iter().map(|v| v.to_degrees()).collect::<Vec<f64>>();
        let mut hz = vec![];
        let mut ha = vec![];
        if let Some(g) = &d.goal {
            hz.push(("goal height", g.height));
            ha.push(("goal pitch", g.pitch_deg));
            if g.roll_deg != 0.0 {
                ha.push(("goal roll", g.roll_deg));
            }
        }
        let start = (d.policy_start > 0.0).then_some(d.policy_start);
        chart(
            &parts[0],
            "position (m)",
            &t,
            &[
                ("x", col("base_x")),
                ("y", col("base_y")),
                ("z", col("base_z")),
            ],
            &hz,
            "m",
            start,
            16,
        )?;
        chart(
            &parts[1],
            "roll / pitch / yaw (deg)",
            &t,
            &[
                ("roll", deg("roll")),
                ("pitch", deg("pitch")),
                ("yaw", deg("yaw")),
            ],
            &ha,
            "deg",
            start,
            16,
        )?;
        Ok(())
    }
}

pub(super) struct Grid<'a> {
    pub(super) d: &'a PlotData,
    pub(super) what: GridKind,
}

#[derive(Clone, Copy, PartialEq)]
pub(super) enum GridKind {
    Policy,
    Torques,
}

impl Figure for Grid<'_> {
    fn size(&self) -> (u32, u32) {
        (1400, 1000)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let d = self.d;
        root.fill(&WHITE).map_err(e)?;
        let title = match self.what {
            GridKind::Policy => format!("Kernel policies f_j(t) and weights: {}", d.title),
            GridKind::Torques => format!("Joint torques and limits: {}", d.title),
        };
        let root = root.titled(&title, ("sans-serif", 20)).map_err(e)?;
        let n = d.joint_names.len();
        let cols = 3;
        let rows = n.div_ceil(cols).max(1);
        let parts = root.split_evenly((rows, cols));
        let t = d.trajectory.col("time").unwrap_or_default();
        for (j, name) in d.joint_names.iter().enumerate() {
            let area = &parts[j];
            match self.what {
                GridKind::Torques => {
                    let tau = d.trajectory.col(&format!("tau_{name}")).unwrap_or_default();
                    let lim = d.effort[j];
                    let h: Vec<(&str, f64)> = if lim.is_finite() {
                        vec![("+limit", lim), ("-limit", -lim)]
                    } else {
                        vec![]
                    };
                    chart(area, name, &t, &[("tau (N m)", tau)], &h, "N m", None, 14)?;
                }
                GridKind::Policy => {
                    let Some(best) = &d.best else {
                        // No policy: show the joint angle and its PD target.
                        let q = d.trajectory.col(&format!("q_{name}")).unwrap_or_default();
                        chart(area, name, &t, &[("q", q)], &[], "rad", None, 14)?;
                        continue;
                    };
                    let p = &best.policy;
                    let w = &best.joint_weights[j];
                    let ts: Vec<f64> = (0..=300).map(|k| p.horizon * k as f64 / 300.0).collect();
                    let f: Vec<f64> = ts.iter().map(|&t| p.eval(w, t)).collect();
                    let q: Vec<f64> = d.trajectory.col(&format!("q_{name}")).unwrap_or_default();
                    let tq: Vec<(f64, f64)> = t
                        .iter()
                        .zip(&q)
                        .filter(|(t, _)| **t >= d.policy_start - 1e-9)
                        .map(|(t, q)| (t - d.policy_start, *q))
                        .collect();
                    let centres = p.centres();
                    let yr = span(&[&f, w, &tq.iter().map(|x| x.1).collect::<Vec<_>>()]);
                    let mut c = ChartBuilder::on(area)
                        .caption(name, ("sans-serif", 14))
                        .margin(6)
                        .x_label_area_size(28)
                        .y_label_area_size(52)
                        .build_cartesian_2d(0.0..p.horizon, yr)
                        .map_err(e)?;
                    c.configure_mesh()
                        .x_desc("policy time (s)")
                        .y_desc("rad")
                        .label_style(("sans-serif", 12))
                        .draw()
                        .map_err(e)?;
                    c.draw_series(LineSeries::new(tq, COLORS[1].mix(0.7).stroke_width(1)))
                        .map_err(e)?
                        .label("q measured")
                        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], COLORS[1]));
                    c.draw_series(LineSeries::new(
                        ts.iter().cloned().zip(f),
                        COLORS[0].stroke_width(2),
                    ))
                    .map_err(e)?
                    .label("f_j(t)")
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], COLORS[0].stroke_width(2))
                    });
                    c.draw_series(
                        centres
                            .iter()
                            .zip(w)
                            .map(|(c, w)| Circle::new((*c, *w), 4, COLORS[2].filled())),
                    )
                    .map_err(e)?
                    .label("weights w_ij")
                    .legend(|(x, y)| Circle::new((x + 8, y), 4, COLORS[2].filled()));
                    c.configure_series_labels()
                        .background_style(WHITE.mix(0.85))
                        .border_style(BLACK.mix(0.4))
                        .label_font(("sans-serif", 11))
                        .draw()
                        .map_err(e)?;
                }
            }
        }
        Ok(())
    }
}

pub(super) struct Contacts<'a>(pub(super) &'a PlotData);

impl Figure for Contacts<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 500)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let d = self.0;
        root.fill(&WHITE).map_err(e)?;
        let root = root
            .titled(&format!("Contact forces: {}", d.title), ("sans-serif", 20))
            .map_err(e)?;
        let t = d.trajectory.col("time").unwrap_or_default();
        let feet: Vec<(String, Vec<f64>)> = d
            .trajectory
            .names
            .iter()
            .filter_map(|n| n.strip_prefix("force_").and_then(|s| s.strip_suffix("_z")))
            .map(|f| {
                (
                    format!("{f} normal"),
                    d.trajectory
                        .col(&format!("force_{f}_z"))
                        .unwrap_or_default(),
                )
            })
            .collect();
        let mut series: Vec<(&str, Vec<f64>)> = if feet.is_empty() {
            vec![(
                "all contacts",
                d.trajectory.col("contact_normal_force").unwrap_or_default(),
            )]
        } else {
            feet.iter().map(|(n, v)| (n.as_str(), v.clone())).collect()
        };
        // A knock on the trunk or a knee (trajectories written before it have no such column).
        if let Some(body) = d.trajectory.col("body_contact_force") {
            series.push(("rest of the robot |F|", body));
        }
        let start = (d.policy_start > 0.0).then_some(d.policy_start);
        chart(
            &root,
            "normal force per foot, |F| on the rest (N)",
            &t,
            &series,
            &[],
            "N",
            start,
            16,
        )
    }
}

pub(super) struct Convergence<'a>(pub(super) &'a Table, pub(super) &'a str);

impl Figure for Convergence<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 700)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let g = self.0;
        root.fill(&WHITE).map_err(e)?;
        let root = root
            .titled(
                &format!("CMA-ES convergence: {}", self.1),
                ("sans-serif", 20),
            )
            .map_err(e)?;
        let parts = root.split_evenly((2, 1));
        let x = g.col("rollouts").unwrap_or_default();
        let xr = 0.0..x.last().cloned().unwrap_or(1.0).max(1.0);
        let logspan = |vs: &[&[f64]]| {
            let lo = vs
                .iter()
                .flat_map(|v| v.iter())
                .cloned()
                .filter(|v| v.is_finite() && *v > 0.0)
                .fold(f64::INFINITY, f64::min);
            let hi = vs
                .iter()
                .flat_map(|v| v.iter())
                .cloned()
                .filter(|v| v.is_finite() && *v > 0.0)
                .fold(0.0, f64::max);
            if lo.is_finite() && hi > lo {
                (lo * 0.8)..(hi * 1.25)
            } else {
                0.1..10.0
            }
        };
        let draw = |area: &DrawingArea<DB, Shift>,
                    cap: &str,
                    series: Vec<(&str, Vec<f64>)>|
         -> Result<(), String> {
            let refs: Vec<&[f64]> = series.iter().map(|(_, v)| v.as_slice()).collect();
            let mut c = ChartBuilder::on(area)
                .caption(cap, ("sans-serif", 16))
                .margin(6)
                .x_label_area_size(28)
                .y_label_area_size(60)
                .build_cartesian_2d(xr.clone(), logspan(&refs).log_scale())
                .map_err(e)?;
            c.configure_mesh()
                .x_desc("rollouts")
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(e)?;
            for (k, (name, v)) in series.iter().enumerate() {
                let col = COLORS[k % COLORS.len()];
                let pts: Vec<(f64, f64)> = x
                    .iter()
                    .cloned()
                    .zip(v.iter().cloned())
                    .filter(|(_, y)| y.is_finite() && *y > 0.0)
                    .collect();
                c.draw_series(LineSeries::new(pts, col.stroke_width(2)))
                    .map_err(e)?
                    .label(*name)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], col.stroke_width(2))
                    });
            }
            c.configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.4))
                .label_font(("sans-serif", 12))
                .draw()
                .map_err(e)?;
            Ok(())
        };
        let col = |n: &str| g.col(n).unwrap_or_default();
        draw(
            &parts[0],
            "cost (log)",
            vec![
                ("best so far", col("best_so_far")),
                ("generation best", col("best")),
                ("median", col("median")),
            ],
        )?;
        draw(
            &parts[1],
            "step size and axis ratio (log)",
            vec![("sigma", col("sigma")), ("axis ratio", col("axis_ratio"))],
        )?;
        Ok(())
    }
}
