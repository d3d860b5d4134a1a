//! `library view`: one self-contained HTML page of a library: every entry in a list (where it
//! stands, its held-out success), and the chosen one's 3D replay (the `view` page, built in the
//! browser from the entry's data and one shared copy of the page's script) and figures (the
//! `plot` figures, embedded as SVG).

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::library::LibraryError;
use crate::library::dir::{self, EntryState};
use crate::report::{ReportError, plots, view};
use crate::run::write_atomic;

const TEMPLATE: &str = include_str!("gallery.html");

/// The figures shown for an entry, in order (those its run has); the others (policy, torques:
/// twelve joints each, the largest) are in its `plots/`.
const FIGURES: [&str; 4] = ["trunk", "contacts", "robustness", "convergence"];

#[derive(Serialize)]
struct FigureJson {
    name: String,
    svg: String,
}

#[derive(Serialize)]
struct EntryJson {
    id: String,
    /// solved, reached (the goal, not robustly), missed, or pending.
    class: &'static str,
    summary: String,
    /// The replay page's data (HTML-safe JSON), None without a finished motion.
    view: Option<String>,
    figures: Vec<FigureJson>,
}

#[derive(Serialize)]
struct GalleryJson {
    title: String,
    summary: String,
    /// The replay page before and after its data.
    head: String,
    tail: String,
    entries: Vec<EntryJson>,
}

fn report_error(e: ReportError) -> LibraryError {
    LibraryError::Report(Box::new(e))
}

/// Writes the gallery of library directory `dir` (default `dir/gallery.html`); returns its path.
/// Each finished entry's figures are drawn into its run's `plots/` on the way.
pub fn gallery(dir: &Path, out: Option<PathBuf>) -> Result<PathBuf, LibraryError> {
    use base64::Engine;
    let meta = dir::load_meta(dir)?;
    let plan = dir::load_plan(dir)?;
    let mut entries = vec![];
    let (mut solved, mut finished, mut shown) = (0, 0, 0);
    for e in &plan {
        if meta.shard.is_some_and(|s| s != e.shard) {
            continue;
        }
        shown += 1;
        let state = dir::entry_state(dir, e)?;
        let run_dir = dir::entry_dir(dir, &e.id);
        let goal = format!(
            "goal pitch {} deg, roll {} deg, height {} m; {}, seed {}",
            e.goal.pitch_deg, e.goal.roll_deg, e.goal.height, e.robot, e.seed
        );
        let (class, summary) = match &state {
            EntryState::Finished(r) => {
                finished += 1;
                let is_solved = state.solved(e, meta.solved_success);
                solved += usize::from(is_solved);
                (
                    match (is_solved, r.goal) {
                        (true, _) => "solved",
                        (false, true) => "reached",
                        _ => "missed",
                    },
                    format!(
                        "{}; {} rollouts{}; {goal}",
                        if r.goal {
                            "goal reached"
                        } else {
                            "goal missed"
                        },
                        r.rollouts,
                        r.holdout.map_or(String::new(), |h| format!(
                            ", held-out success {:.1}%",
                            h * 100.0
                        ))
                    ),
                )
            }
            other => ("pending", format!("{}; {goal}", other.word())),
        };
        let has_motion =
            matches!(state, EntryState::Finished(_)) && run_dir.join("best.json").is_file();
        let (view, figures) = if has_motion {
            let data = view::view_json(&run_dir).map_err(report_error)?;
            let plot_data = plots::PlotData::load(&run_dir).map_err(report_error)?;
            let plot_dir = run_dir.join("plots");
            plots::plot(&plot_data, &plot_dir).map_err(report_error)?;
            let mut figures = vec![];
            for name in FIGURES {
                let svg = plot_dir.join(format!("{name}.svg"));
                if let Ok(bytes) = std::fs::read(&svg) {
                    figures.push(FigureJson {
                        name: name.to_string(),
                        svg: base64::engine::general_purpose::STANDARD.encode(bytes),
                    });
                }
            }
            (Some(view::json_for_html(&data)), figures)
        } else {
            (None, vec![])
        };
        entries.push(EntryJson {
            id: e.id.clone(),
            class,
            summary,
            view,
            figures,
        });
    }
    // The replay page around a marker: what every entry's page shares.
    const MARKER: &str = "\u{1}ENTRY-DATA\u{1}";
    let page = view::page(MARKER);
    let (head, tail) = page.split_once(MARKER).expect("the page holds its data");
    let data = GalleryJson {
        title: format!("library {}", meta.name),
        summary: format!(
            "{} ({}): {shown} entries, {finished} finished, {solved} solved",
            meta.name,
            dir::describe_shard(meta.shard, meta.shards)
        ),
        head: head.to_string(),
        tail: tail.to_string(),
        entries,
    };
    let json = serde_json::to_string(&data).expect("gallery data serialises");
    let template = TEMPLATE.replace("\r\n", "\n");
    let script = view::element_text(&template, "<script>", "</script>");
    let style = view::element_text(&template, "<style>", "</style>");
    let (mut scripts, styles) = view::page_sources();
    scripts.push(view::csp_hash(script));
    let csp = format!(
        "default-src 'none'; script-src {}; style-src {} {}; img-src data:; base-uri 'none'; \
         form-action 'none'",
        scripts.join(" "),
        view::csp_hash(style),
        styles.join(" ")
    );
    let html =
        template
            .replacen("/*CSP*/", &csp, 1)
            .replacen("/*DATA*/", &view::json_for_html(&json), 1);
    let out = out.unwrap_or_else(|| dir.join("gallery.html"));
    write_atomic(&out, html.as_bytes())?;
    Ok(out)
}
