//! `hyq-gpu view`: one self-contained HTML file that replays a motion in 3D (three.js, vendored
//! into the page: WebGL, no network).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::dynamics::kinematics::fwd_position;
use crate::dynamics::{Data, State};
use crate::model::{Model, Shape};
use crate::report::{ReportError, Table};
use crate::run::{load_run_task, write_atomic};
use crate::spatial::{Mat3, Mat3Ext, Quat, QuatExt, Transform, Vec3};
use crate::task::problem::Problem;
use crate::urdf::mesh::{self, TriangleMesh};

const TEMPLATE: &str = include_str!("view.html");

/// three.js, bundled into one classic script (scripts/vendor-three.sh; MIT, vendor/three.LICENSE).
const THREE_JS: &str = include_str!("vendor/three.min.js");

/// JSON made safe inside an HTML element: `<`, `>`, `&`, U+2028 and U+2029 as `\u` escapes (JSON
/// reads them back unchanged), so no name in the data can end the element or open markup.
pub fn json_for_html(json: &str) -> String {
    let mut out = String::with_capacity(json.len());
    for c in json.chars() {
        match c {
            '<' => out.push_str("\\u003c"),
            '>' => out.push_str("\\u003e"),
            '&' => out.push_str("\\u0026"),
            '\u{2028}' => out.push_str("\\u2028"),
            '\u{2029}' => out.push_str("\\u2029"),
            c => out.push(c),
        }
    }
    out
}

/// The text between `open` and the next `close` in the template.
pub(crate) fn element_text<'a>(html: &'a str, open: &str, close: &str) -> &'a str {
    let start = html.find(open).expect("the template has the element") + open.len();
    let len = html[start..].find(close).expect("the element is closed");
    &html[start..start + len]
}

/// `'sha256-...'` of a script or style element's text (a Content-Security-Policy source).
pub(crate) fn csp_hash(text: &str) -> String {
    use base64::Engine;
    use sha2::Digest;
    let digest = sha2::Sha256::digest(text.as_bytes());
    format!(
        "'sha256-{}'",
        base64::engine::general_purpose::STANDARD.encode(digest)
    )
}

/// The replay page's script and style sources (CSP hashes): three.js and its own script, its
/// style.
pub(crate) fn page_sources() -> (Vec<String>, Vec<String>) {
    let template = TEMPLATE.replace("\r\n", "\n");
    let three = THREE_JS.replace("\r\n", "\n");
    let script = element_text(&template, "<script>", "</script>");
    let style = element_text(&template, "<style>", "</style>");
    (
        vec![csp_hash(&three), csp_hash(script)],
        vec![csp_hash(style)],
    )
}

/// The replay page for `json` (the view data): the data in a JSON element read with JSON.parse,
/// and a Content-Security-Policy that runs only the page's own script and style (by hash) and
/// allows no network at all.
pub fn page(json: &str) -> String {
    // Browsers hash the text with LF line ends; a CRLF checkout of the template must not differ.
    let template = TEMPLATE.replace("\r\n", "\n");
    let three = THREE_JS.replace("\r\n", "\n");
    let script = element_text(&template, "<script>", "</script>");
    let style = element_text(&template, "<style>", "</style>");
    let csp = format!(
        "default-src 'none'; script-src {} {}; style-src {}; base-uri 'none'; form-action 'none'",
        csp_hash(&three),
        csp_hash(script),
        csp_hash(style)
    );
    // The data last: no text of it is taken for a placeholder.
    template
        .replacen("/*CSP*/", &csp, 1)
        .replacen("/*THREE*/", &three, 1)
        .replacen("/*DATA*/", &json_for_html(json), 1)
}
/// Frames per second of the replay.
const FPS: f64 = 50.0;

#[derive(Serialize)]
struct ShapeJson {
    kind: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    size: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    radius: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    length: Option<f64>,
    /// A mesh: its index in [`ViewJson::meshes`].
    #[serde(skip_serializing_if = "Option::is_none")]
    mesh: Option<usize>,
}

/// A visual mesh's triangles, in the mesh's frame (its URDF scale applied), as base64 of
/// little-endian arrays: the page makes typed arrays of them.
#[derive(Serialize)]
struct MeshJson {
    /// x y z of each vertex, f32.
    positions: String,
    /// Three vertex indices per triangle, u32.
    indices: String,
}

impl MeshJson {
    fn of(mesh: &TriangleMesh) -> Self {
        use base64::Engine;
        let b64 = |bytes: Vec<u8>| base64::engine::general_purpose::STANDARD.encode(bytes);
        let positions = mesh
            .vertices
            .iter()
            .flat_map(|v| [v.x, v.y, v.z])
            .flat_map(|c| (c as f32).to_le_bytes())
            .collect();
        let indices = mesh
            .triangles
            .iter()
            .flatten()
            .flat_map(|&i| (i as u32).to_le_bytes())
            .collect();
        Self {
            positions: b64(positions),
            indices: b64(indices),
        }
    }
}

#[derive(Serialize)]
struct VisualJson {
    body: usize,
    /// x_body_from_shape: rotation row-major, then translation.
    x: [f64; 12],
    rgb: [u8; 3],
    shape: ShapeJson,
}

#[derive(Serialize)]
struct ContactJson {
    p: [f64; 3],
    f: [f64; 3],
}

#[derive(Serialize)]
struct FrameJson {
    t: f64,
    bodies: Vec<[f64; 12]>,
    contacts: Vec<ContactJson>,
}

#[derive(Serialize)]
struct BoxJson {
    center: [f64; 3],
    size: [f64; 3],
}

#[derive(Serialize)]
struct PlotJson {
    t: Vec<f64>,
    z: Vec<f64>,
    pitch: Vec<f64>,
    goal_z: Option<f64>,
    goal_pitch: Option<f64>,
}

#[derive(Serialize)]
struct ViewJson {
    title: String,
    visuals: Vec<VisualJson>,
    meshes: Vec<MeshJson>,
    boxes: Vec<BoxJson>,
    frames: Vec<FrameJson>,
    goal: Option<[f64; 12]>,
    trunk_size: [f64; 3],
    plot: PlotJson,
}

fn flat(x: &Transform<f64>) -> [f64; 12] {
    let r = x.rot.to_f64();
    [
        r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2], x.pos.x,
        x.pos.y, x.pos.z,
    ]
}

/// Writes the replay of a run directory (its best motion) or of a `simulate` CSV; returns the path.
pub fn view(path: &Path, out: Option<PathBuf>) -> Result<PathBuf, ReportError> {
    let html = page(&view_json(path)?);
    let out = out.unwrap_or_else(|| {
        if path.is_dir() {
            path.join("view.html")
        } else {
            path.with_extension("html")
        }
    });
    write_atomic(&out, html.as_bytes())?;
    Ok(out)
}

/// The replay page's data for a run directory or a `simulate` CSV (JSON).
pub fn view_json(path: &Path) -> Result<String, ReportError> {
    if !path.exists() {
        return Err(ReportError::Missing(path.to_path_buf()));
    }
    let (model, boxes, table, goal, title) = if path.is_dir() {
        let task = load_run_task(path)?;
        let problem = Problem::new(&task)?;
        let table = Table::read(&path.join("best_trajectory.csv"))?;
        let boxes = task
            .scenario
            .boxes
            .iter()
            .map(|b| BoxJson {
                center: b.center,
                size: b.size,
            })
            .collect();
        let model: Model<f64> = problem.system.model.cast();
        (
            model,
            boxes,
            table,
            Some(task.goal.clone()),
            format!("{}: best motion", task.name),
        )
    } else {
        let table = Table::read(path)?;
        let title = path
            .file_name()
            .map_or("simulation".into(), |f| f.to_string_lossy().to_string());
        (
            crate::report::sidecar::read(path)?,
            vec![],
            table,
            None,
            title,
        )
    };
    for need in ["time", "base_x", "base_y", "base_z", "roll", "pitch", "yaw"] {
        if !table.has(need) {
            return Err(ReportError::BadCsv {
                path: path.to_path_buf(),
                message: format!("no {need} column"),
            });
        }
    }
    let qcols: Vec<Option<usize>> = model
        .joints
        .iter()
        .map(|j| table.index.get(&format!("q_{}", j.name)).copied())
        .collect();
    let feet: Vec<(usize, Option<[usize; 3]>)> = model
        .foot_spheres()
        .into_iter()
        .map(|s| {
            let link = &model.spheres[s].link;
            let c = |a: &str| table.index.get(&format!("force_{link}_{a}")).copied();
            (
                s,
                match (c("x"), c("y"), c("z")) {
                    (Some(x), Some(y), Some(z)) => Some([x, y, z]),
                    _ => None,
                },
            )
        })
        .collect();
    let i = |n: &str| table.index[n];
    let (it, ix, iy, iz, ir, ip, iw) = (
        i("time"),
        i("base_x"),
        i("base_y"),
        i("base_z"),
        i("roll"),
        i("pitch"),
        i("yaw"),
    );
    let mut state = State::new(&model, 1);
    let mut data = Data::new(&model, 1);
    let mut frames = vec![];
    let mut plot = PlotJson {
        t: vec![],
        z: vec![],
        pitch: vec![],
        goal_z: goal.as_ref().map(|g| g.height),
        goal_pitch: goal.as_ref().map(|g| g.pitch_deg),
    };
    let mut next = f64::NEG_INFINITY;
    for row in &table.rows {
        let t = row[it];
        if t + 1e-9 < next {
            continue;
        }
        next = t + 1.0 / FPS;
        state.base_pos = Vec3::new(row[ix], row[iy], row[iz]);
        state.base_quat = Quat::from_rpy(row[ir], row[ip], row[iw]);
        for (j, c) in qcols.iter().enumerate() {
            state.q[j] = c.map_or(0.0, |c| row[c]);
        }
        fwd_position(&model, &state, &mut data);
        let contacts = feet
            .iter()
            .filter_map(|(s, cols)| {
                let cols = (*cols)?;
                let sp = &model.spheres[*s];
                let c = data.x_world_from_body[sp.body].point(sp.center);
                Some(ContactJson {
                    p: [c.x, c.y, c.z - sp.radius],
                    f: [row[cols[0]], row[cols[1]], row[cols[2]]],
                })
            })
            .collect();
        frames.push(FrameJson {
            t,
            bodies: data.x_world_from_body.iter().map(flat).collect(),
            contacts,
        });
        plot.t.push(t);
        plot.z.push(row[iz]);
        plot.pitch.push(row[ip].to_degrees());
    }
    // Each mesh file (at each scale) once, where it is found and reads.
    let mut meshes: Vec<MeshJson> = vec![];
    // Each mesh's bounding-box size in its frame.
    let mut mesh_sizes: Vec<[f64; 3]> = vec![];
    let mut mesh_index: HashMap<(PathBuf, [u64; 3]), Option<usize>> = HashMap::new();
    let mut mesh_of = |file: &Option<PathBuf>, scale: &[f64; 3]| {
        let file = file.as_ref()?;
        *mesh_index
            .entry((file.clone(), scale.map(f64::to_bits)))
            .or_insert_with(|| {
                let mesh = mesh::read(file, *scale).ok()?;
                meshes.push(MeshJson::of(&mesh));
                let size = bounding_size(mesh.vertices.iter().map(|v| (*v, 0.0)));
                mesh_sizes.push(size.expect("a mesh read has triangles"));
                Some(meshes.len() - 1)
            })
    };
    let shown: Vec<Option<usize>> = model
        .visuals
        .iter()
        .map(|v| match &v.shape {
            Shape::Mesh { scale, .. } => mesh_of(&v.mesh_file, scale),
            _ => None,
        })
        .collect();
    let drawable =
        |i: usize| !matches!(model.visuals[i].shape, Shape::Mesh { .. }) || shown[i].is_some();
    let mut visuals: Vec<VisualJson> = model
        .visuals
        .iter()
        .enumerate()
        .filter(|&(i, _)| drawable(i))
        .map(|(i, v)| {
            let shape = match &v.shape {
                Shape::Box { size } => ShapeJson {
                    kind: "box",
                    size: Some(*size),
                    radius: None,
                    length: None,
                    mesh: None,
                },
                Shape::Cylinder { radius, length } | Shape::Capsule { radius, length } => {
                    ShapeJson {
                        kind: "cylinder",
                        size: None,
                        radius: Some(*radius),
                        length: Some(*length),
                        mesh: None,
                    }
                }
                Shape::Sphere { radius } => ShapeJson {
                    kind: "sphere",
                    size: None,
                    radius: Some(*radius),
                    length: None,
                    mesh: None,
                },
                Shape::Mesh { .. } => ShapeJson {
                    kind: "mesh",
                    size: None,
                    radius: None,
                    length: None,
                    mesh: shown[i],
                },
            };
            VisualJson {
                body: v.body,
                x: flat(&v.x_body_from_shape),
                rgb: v.rgba.map(|c| (c.clamp(0.0, 1.0) * 255.0) as u8)[..3]
                    .try_into()
                    .unwrap(),
                shape,
            }
        })
        .collect();
    // A body the page cannot draw whole (a visual of it is a mesh whose file is not there, or it
    // has none) shows its contact spheres too: what touches the ground in the simulation.
    let drawn: Vec<usize> = (0..model.body_name.len())
        .filter(|&b| {
            let mut own = (0..model.visuals.len())
                .filter(|&i| model.visuals[i].body == b)
                .peekable();
            own.peek().is_some() && own.all(drawable)
        })
        .collect();
    visuals.extend(
        model
            .spheres
            .iter()
            .filter(|s| !drawn.contains(&s.body))
            .map(|s| VisualJson {
                body: s.body,
                x: flat(&Transform::new(Mat3::identity(), s.center)),
                rgb: [150, 150, 158],
                shape: ShapeJson {
                    kind: "sphere",
                    size: None,
                    radius: Some(s.radius),
                    length: None,
                    mesh: None,
                },
            }),
    );
    // The goal's ghost: the trunk's largest box or drawn mesh (its bounding box), else the
    // bounding box of the trunk's contact spheres (Solo12 without its meshes), else HyQ2Max's.
    let trunk_size = (0..model.visuals.len())
        .filter(|&i| model.visuals[i].body == 0)
        .filter_map(|i| match model.visuals[i].shape {
            Shape::Box { size } => Some(size),
            Shape::Mesh { .. } => shown[i].map(|m| mesh_sizes[m]),
            _ => None,
        })
        .max_by(|a, b| (a[0] * a[1] * a[2]).total_cmp(&(b[0] * b[1] * b[2])))
        .or_else(|| {
            bounding_size(
                model
                    .spheres
                    .iter()
                    .filter(|s| s.body == 0)
                    .map(|s| (s.center, s.radius)),
            )
        })
        .unwrap_or([1.22, 0.29, 0.30]);
    let last = table.rows.last().expect("a table has rows");
    let goal_pose = goal.as_ref().map(|g| {
        let rot = Mat3::from_rpy(
            g.roll_deg.to_radians(),
            g.pitch_deg.to_radians(),
            g.yaw_deg.to_radians(),
        );
        flat(&Transform::new(
            rot,
            Vec3::new(last[ix], last[iy], g.height),
        ))
    });
    let json = serde_json::to_string(&ViewJson {
        title,
        visuals,
        meshes,
        boxes,
        frames,
        goal: goal_pose,
        trunk_size,
        plot,
    })
    .expect("view data serialises");
    Ok(json)
}

/// The size of the box that bounds balls (centre, radius) in one frame; None for no balls.
fn bounding_size(balls: impl Iterator<Item = (Vec3<f64>, f64)>) -> Option<[f64; 3]> {
    let bounds = balls.fold(None, |bounds: Option<(Vec3<f64>, Vec3<f64>)>, (c, r)| {
        let (lo, hi) = (c.add_scalar(-r), c.add_scalar(r));
        Some(bounds.map_or((lo, hi), |(l, h)| (l.inf(&lo), h.sup(&hi))))
    });
    bounds.map(|(lo, hi)| (hi - lo).into())
}
