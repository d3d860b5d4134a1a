//! Issue 11 (contact geometry): collision meshes (STL, OBJ, COLLADA) become contact spheres where
//! their files are found, from the URDF's folder or the package path; run directories keep copies.

use std::path::{Path, PathBuf};

use hyq_gpu::model::shapes::{Shape, spheres_for_shape};
use hyq_gpu::spatial::Vec3;

use crate::common::{example_robots, failure_of, hyq, stdout_of, tmpdir};

/// A URDF of one 1 kg box link whose collision is the mesh `filename` (scaled by `scale`).
fn one_link_urdf(filename: &str, scale: &str) -> String {
    format!(
        r#"<robot name="meshed">
  <link name="base">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.1 0 0.2" rpy="0 0 0"/><geometry><mesh filename="{filename}" scale="{scale}"/></geometry></collision>
  </link>
</robot>"#
    )
}

/// The 8 corners and 12 triangles of an axis-aligned box of `size` centred at the origin.
fn box_triangles(size: [f64; 3]) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let corners = (0..8)
        .map(|i| {
            let s = |bit: usize, k: usize| if i & bit != 0 { 0.5 } else { -0.5 } * size[k];
            [s(1, 0), s(2, 1), s(4, 2)]
        })
        .collect();
    let quads = [
        [0, 1, 3, 2],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 3, 7, 5],
    ];
    let triangles = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    (corners, triangles)
}

/// A binary STL whose 80-byte header begins with "solid" (as Solo12's do).
fn binary_stl(v: &[[f64; 3]], t: &[[usize; 3]]) -> Vec<u8> {
    let mut b = b"solid box".to_vec();
    b.resize(80, b' ');
    b.extend((t.len() as u32).to_le_bytes());
    for tri in t {
        b.extend([0f32; 3].iter().flat_map(|x| x.to_le_bytes()));
        for &i in tri {
            b.extend(v[i].iter().flat_map(|x| (*x as f32).to_le_bytes()));
        }
        b.extend([0u8; 2]);
    }
    b
}

fn ascii_stl(v: &[[f64; 3]], t: &[[usize; 3]]) -> String {
    let mut s = String::from("solid box\n");
    for tri in t {
        s.push_str("facet normal 0 0 0\nouter loop\n");
        for &i in tri {
            s.push_str(&format!("vertex {} {} {}\n", v[i][0], v[i][1], v[i][2]));
        }
        s.push_str("endloop\nendfacet\n");
    }
    s.push_str("endsolid box\n");
    s
}

fn obj(v: &[[f64; 3]], t: &[[usize; 3]]) -> String {
    let mut s = String::new();
    for p in v {
        s.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
    }
    for tri in t {
        s.push_str(&format!("f {} {} {}\n", tri[0] + 1, tri[1] + 1, tri[2] + 1));
    }
    s
}

/// A COLLADA document with the box in millimetres (`<unit meter="0.001">`).
fn collada_mm(v: &[[f64; 3]], t: &[[usize; 3]]) -> String {
    let positions: Vec<String> = v
        .iter()
        .flat_map(|p| p.iter().map(|x| format!("{}", x * 1000.0)))
        .collect();
    let indices: Vec<String> = t.iter().flatten().map(|i| i.to_string()).collect();
    format!(
        r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="millimeter" meter="0.001"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="box" name="box"><mesh>
      <source id="box-positions">
        <float_array id="box-positions-array" count="{n}">{positions}</float_array>
        <technique_common><accessor source="#box-positions-array" count="{nv}" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
        </accessor></technique_common>
      </source>
      <vertices id="box-vertices"><input semantic="POSITION" source="#box-positions"/></vertices>
      <triangles count="{nt}"><input semantic="VERTEX" source="#box-vertices" offset="0"/><p>{indices}</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="scene"><node id="node"><instance_geometry url="#box"/></node></visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
"##,
        n = positions.len(),
        positions = positions.join(" "),
        nv = v.len(),
        nt = t.len(),
        indices = indices.join(" "),
    )
}

/// Every format gives the spheres of the box primitive of the same size, at the collision's
/// origin (scale included), from a file beside the URDF.
#[test]
fn stl_obj_and_collada_boxes_become_the_box_primitives_spheres() {
    let d = tmpdir("mesh-formats");
    let size = [0.3, 0.1, 0.05];
    let (v, t) = box_triangles(size);
    std::fs::write(d.join("binary.stl"), binary_stl(&v, &t)).unwrap();
    std::fs::write(d.join("ascii.stl"), ascii_stl(&v, &t)).unwrap();
    std::fs::write(d.join("box.obj"), obj(&v, &t)).unwrap();
    std::fs::write(d.join("box.dae"), collada_mm(&v, &t)).unwrap();
    // Scaled by 2 along x: the spheres of a 0.6 x 0.1 x 0.05 box.
    let (expected, radius) = spheres_for_shape(&Shape::Box {
        size: [0.6, 0.1, 0.05],
    })
    .unwrap();
    for file in ["binary.stl", "ascii.stl", "box.obj", "box.dae"] {
        let urdf = d.join(format!("{file}.urdf"));
        std::fs::write(&urdf, one_link_urdf(file, "2 1 1")).unwrap();
        let model = hyq_gpu::urdf::load_from_file(&urdf).unwrap();
        assert!(
            !model
                .warnings
                .iter()
                .any(|w| w.contains("collision mesh skipped")),
            "{file}: {:?}",
            model.warnings
        );
        assert_eq!(model.spheres.len(), expected.len(), "{file}");
        for (s, e) in model.spheres.iter().zip(&expected) {
            assert!((s.radius - radius).abs() < 1e-6, "{file}: {}", s.radius);
            let want = Vec3::new(0.1, 0.0, 0.2) + e;
            assert!((s.center - want).norm() < 1e-6, "{file}: {:?}", s.center);
            assert!(s.from_mesh);
        }
    }
}

/// A mesh that is not found is skipped with a warning that says where it looked and what to set;
/// one that is found but broken is an error (exit 2) naming the link and the file.
#[test]
fn a_missing_mesh_is_a_warning_and_a_broken_one_an_error() {
    let d = tmpdir("mesh-errors");
    let urdf = d.join("missing.urdf");
    std::fs::write(
        &urdf,
        one_link_urdf("package://my_robot/meshes/base.stl", "1 1 1"),
    )
    .unwrap();
    let model = hyq_gpu::urdf::load_from_file(&urdf).unwrap();
    assert!(model.spheres.is_empty());
    let warning = model
        .warnings
        .iter()
        .find(|w| w.contains("collision mesh skipped"))
        .unwrap_or_else(|| panic!("{:?}", model.warnings));
    assert!(
        warning.contains("package 'my_robot'") && warning.contains("--package-path"),
        "{warning}"
    );
    // Found through --package-path: the folder holding `my_robot/`.
    let (v, t) = box_triangles([0.2, 0.2, 0.2]);
    std::fs::create_dir_all(d.join("pkgs/my_robot/meshes")).unwrap();
    std::fs::write(d.join("pkgs/my_robot/meshes/base.stl"), binary_stl(&v, &t)).unwrap();
    let text = stdout_of(
        hyq()
            .arg("model")
            .arg(&urdf)
            .arg("--package-path")
            .arg(d.join("pkgs")),
    );
    assert!(text.contains("1 collision spheres"), "{text}");
    // A broken file: exit 2, the link's element and the path.
    std::fs::write(d.join("broken.stl"), b"solid nothing\nthis is not an STL\n").unwrap();
    let broken = d.join("broken.urdf");
    std::fs::write(&broken, one_link_urdf("broken.stl", "1 1 1")).unwrap();
    let (code, err) = failure_of(hyq().arg("model").arg(&broken));
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("link 'base' <collision> #1") && err.contains("broken.stl"),
        "{err}"
    );
}

/// The vertices of a binary STL (independent of the loader: the format is 50-byte records).
fn stl_vertices(path: &Path) -> Vec<[f64; 3]> {
    let b = std::fs::read(path).unwrap();
    let n = u32::from_le_bytes(b[80..84].try_into().unwrap()) as usize;
    assert_eq!(b.len(), 84 + 50 * n, "{} is a binary STL", path.display());
    let f = |o: usize| f32::from_le_bytes(b[o..o + 4].try_into().unwrap()) as f64;
    (0..n)
        .flat_map(|i| (0..3).map(move |k| 84 + 50 * i + 12 + 12 * k))
        .map(|o| [f(o), f(o + 4), f(o + 8)])
        .collect()
}

fn solo12() -> Option<(PathBuf, PathBuf)> {
    let urdf = example_robots()
        .into_iter()
        .find(|p| p.file_stem().is_some_and(|s| s == "solo12"))?;
    let packages = urdf.parent().unwrap().to_path_buf();
    Some((urdf, packages))
}

/// Solo12's URDF has only mesh collisions: with its meshes (example-robot-data's STL files, whose
/// binary headers begin with "solid") every link gets spheres, each foot one ball that holds its
/// mesh and reaches as low; the robot then stands on them under a description that uses the
/// meshes, where without the meshes it fell through the floor.
#[test]
fn solo12_stands_on_the_spheres_of_its_collision_meshes() {
    let Some((urdf, packages)) = solo12() else {
        return;
    };
    let model = hyq_gpu::urdf::load_from_file_with(&urdf, std::slice::from_ref(&packages)).unwrap();
    assert!(
        !model
            .warnings
            .iter()
            .any(|w| w.contains("collision mesh skipped")),
        "{:?}",
        model.warnings
    );
    let feet: Vec<_> = model.spheres.iter().filter(|s| s.is_foot).collect();
    assert_eq!(feet.len(), 4, "one foot sphere per foot link");
    for link in ["FL_FOOT", "base_link", "HR_LOWER_LEG", "FR_UPPER_LEG"] {
        assert!(model.spheres.iter().any(|s| s.link == link), "{link}");
    }
    // The foot mesh in the foot frame (the URDF's collision origin is the frame's).
    let foot_mesh = packages
        .join("example-robot-data/robots/solo_description/meshes/stl/with_foot/solo_foot.stl");
    let vertices = stl_vertices(&foot_mesh);
    let frame = model.frame("FL_FOOT").unwrap();
    let foot = feet.iter().find(|s| s.link == "FL_FOOT").unwrap();
    let centre_in_foot = frame.x_body_from_frame.inverse().point(foot.center);
    let reach = vertices
        .iter()
        .map(|v| (Vec3::from(*v) - centre_in_foot).norm())
        .fold(0.0, f64::max);
    assert!(
        reach <= foot.radius + 1e-6,
        "{reach} against {}",
        foot.radius
    );
    let lowest = vertices.iter().map(|v| v[2]).fold(f64::INFINITY, f64::min);
    let bottom = centre_in_foot.z - foot.radius;
    assert!((bottom - lowest).abs() < 2e-3, "{bottom} against {lowest}");

    // Standing: the built-in description's pose and gains, the meshes' spheres.
    let d = tmpdir("solo12-meshes");
    let builtin = hyq_gpu::robot::RobotSpec::builtin("solo12").unwrap();
    let mut spec = builtin.clone();
    spec.spheres.clear();
    spec.collision_meshes = true;
    spec.urdf = Some(urdf.display().to_string());
    let file = d.join("solo12-meshes.toml");
    std::fs::write(&file, toml::to_string(&spec).unwrap()).unwrap();
    let text = stdout_of(
        hyq()
            .args(["simulate", "--scenario", "drop", "--height", "0.05"])
            .args(["--duration", "1.5", "--substeps", "16", "--robot"])
            .arg(&file)
            .arg("--package-path")
            .arg(&packages)
            .arg("--out")
            .arg(d.join("drop.csv")),
    );
    let z: f64 = text
        .split("base (")
        .nth(1)
        .and_then(|r| r.split(')').next())
        .and_then(|r| r.split(", ").nth(2))
        .and_then(|z| z.trim().parse().ok())
        .unwrap_or_else(|| panic!("{text}"));
    assert!(z > 0.15, "the trunk at {z} m: {text}");
}

/// A run on a robot whose contact comes from meshes keeps copies of them: after the run directory
/// is moved and without a package path, replay gives the same report as before.
#[test]
fn a_run_directory_keeps_its_collision_meshes() {
    let Some((urdf, packages)) = solo12() else {
        return;
    };
    let d = tmpdir("run-meshes");
    let mut spec = hyq_gpu::robot::RobotSpec::builtin("solo12").unwrap();
    spec.spheres.clear();
    spec.collision_meshes = true;
    spec.urdf = Some(urdf.display().to_string());
    let file = d.join("solo12-meshes.toml");
    std::fs::write(&file, toml::to_string(&spec).unwrap()).unwrap();
    let run = d.join("run");
    stdout_of(
        crate::common::brief_optimize()
            .args([
                "--backend",
                "cpu",
                "--holdout",
                "0",
                "--task",
                "rear",
                "--robot",
            ])
            .arg(&file)
            .arg("--package-path")
            .arg(&packages)
            .arg("--out")
            .arg(&run),
    );
    let copy = std::fs::read_to_string(run.join("robot.urdf")).unwrap();
    assert!(
        !copy.contains("package://"),
        "the copy names the run's meshes"
    );
    assert!(copy.contains("filename=\"meshes/"), "{copy}");
    // One copy per collision mesh file the URDF names.
    let robot = urdf_rs::read_file(&urdf).unwrap();
    let mut files: Vec<String> = vec![];
    for link in &robot.links {
        for c in &link.collision {
            if let urdf_rs::Geometry::Mesh { filename, .. } = &c.geometry
                && !files.contains(filename)
            {
                files.push(filename.clone());
            }
        }
    }
    let meshes = std::fs::read_dir(run.join("meshes")).unwrap().count();
    assert_eq!(meshes, files.len(), "{files:?}");
    let before = stdout_of(hyq().arg("replay").arg(&run));
    let moved = d.join("elsewhere/run");
    std::fs::create_dir_all(moved.parent().unwrap()).unwrap();
    std::fs::rename(&run, &moved).unwrap();
    let after = stdout_of(
        hyq()
            .current_dir(d.join("elsewhere"))
            .arg("replay")
            .arg(&moved),
    );
    let numbers = |t: &str| {
        t.lines()
            .filter(|l| l.contains("["))
            .map(String::from)
            .collect::<Vec<_>>()
    };
    assert!(!numbers(&before).is_empty(), "{before}");
    assert_eq!(numbers(&before), numbers(&after));
    // --force over it removes the meshes with the rest of the run.
    stdout_of(
        crate::common::brief_optimize()
            .args(["--backend", "cpu", "--holdout", "0", "--force", "--out"])
            .arg(&moved),
    );
    assert!(!moved.join("meshes").exists());
}

/// The built-in HyQ and Solo12 descriptions stand in for their URDFs' meshes with spheres of their
/// own (`collision_meshes = false`): the same model with the mesh files found or not.
#[test]
fn builtin_descriptions_give_the_same_robot_with_the_meshes_or_without() {
    let Some((_, packages)) = solo12() else {
        return;
    };
    for robot in ["hyq", "solo12"] {
        let urdf = packages.join(format!("{robot}.urdf"));
        let model = |with_meshes: bool| {
            let mut cmd = hyq();
            cmd.args(["model", "--robot", robot]).arg(&urdf);
            if with_meshes {
                cmd.arg("--package-path").arg(&packages);
            }
            stdout_of(&mut cmd)
        };
        let (without, with) = (model(false), model(true));
        assert!(!with.contains("(mesh)"), "{robot}: {with}");
        assert_eq!(without, with, "{robot}");
        // Without the description the meshes are there.
        let bare = stdout_of(
            hyq()
                .arg("model")
                .arg(&urdf)
                .arg("--package-path")
                .arg(&packages),
        );
        assert!(bare.contains("(mesh)"), "{robot}: {bare}");
    }
}

/// Regression: Solo12's URDF without its package printed 17 warnings of four lines each, one per
/// collision element, all for the same missing package; now one, with the count.
#[test]
fn meshes_missing_for_one_reason_give_one_warning() {
    let Some((urdf, _)) = solo12() else {
        return;
    };
    let model = hyq_gpu::urdf::load_from_file_with(&urdf, &[]).unwrap();
    let skipped: Vec<&String> = model
        .warnings
        .iter()
        .filter(|w| w.contains("collision mesh skipped"))
        .collect();
    assert_eq!(skipped.len(), 1, "{skipped:?}");
    assert!(
        skipped[0].contains("and 16 other collision elements")
            && skipped[0].contains("package 'example-robot-data'"),
        "{}",
        skipped[0]
    );
}

/// The page's data of a `view` file: the JSON of its view-data element.
fn view_data(html: &Path) -> serde_json::Value {
    let html = std::fs::read_to_string(html).unwrap();
    let start = html.find("id=\"view-data\">").unwrap() + "id=\"view-data\">".len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end]).unwrap()
}

/// Issue 11: `view` drew no mesh (contact spheres stood in for them); Solo12's visuals, STL files,
/// are drawn with three.js from their triangles where the files are found: every visual a mesh,
/// each file's triangles those its binary header counts, and no contact spheres. In a browser
/// (WebGL) the page draws it without an error.
#[test]
fn the_view_draws_solo12_from_its_visual_meshes_in_a_browser() {
    let Some((urdf, packages)) = solo12() else {
        return;
    };
    let d = tmpdir("view-solo-meshes");
    let csv = d.join("solo.csv");
    let with_packages = |cmd: &mut assert_cmd::Command| {
        cmd.arg("--package-path").arg(&packages);
    };
    let mut sim = hyq();
    sim.args(["simulate", "--duration", "0.3", "--substeps", "16"])
        .args(["--robot", "solo12", "--urdf"])
        .arg(&urdf)
        .arg("--out")
        .arg(&csv);
    with_packages(&mut sim);
    stdout_of(&mut sim);
    let mut view = hyq();
    view.arg("view").arg(&csv);
    with_packages(&mut view);
    stdout_of(&mut view);
    let html = d.join("solo.html");
    let data = view_data(&html);
    let visuals = data["visuals"].as_array().unwrap();
    let text = std::fs::read_to_string(&urdf).unwrap();
    assert_eq!(visuals.len(), text.matches("<visual").count());
    assert!(visuals.iter().all(|v| v["shape"]["kind"] == "mesh"));
    // Each distinct file once; its triangles as many as the STL's header says (a count read here
    // from the file's bytes, not by the mesh reader).
    let files: std::collections::BTreeSet<&str> = text
        .split("<visual")
        .skip(1)
        .map(|v| {
            let f = v.split("filename=\"").nth(1).unwrap();
            &f[..f.find('"').unwrap()]
        })
        .collect();
    let meshes = data["meshes"].as_array().unwrap();
    assert_eq!(meshes.len(), files.len());
    use base64::Engine;
    let decoded = |m: &serde_json::Value, key: &str| {
        base64::engine::general_purpose::STANDARD
            .decode(m[key].as_str().unwrap())
            .unwrap()
    };
    let mut want: Vec<usize> = files
        .iter()
        .map(|f| {
            let path = packages.join(f.strip_prefix("package://").unwrap());
            let bytes = std::fs::read(path).unwrap();
            u32::from_le_bytes(bytes[80..84].try_into().unwrap()) as usize
        })
        .collect();
    let mut got: Vec<usize> = meshes
        .iter()
        .map(|m| decoded(m, "indices").len() / 12)
        .collect();
    want.sort();
    got.sort();
    assert_eq!(got, want);
    for m in meshes {
        let vertices = decoded(m, "positions").len() / 12;
        let indices = decoded(m, "indices");
        assert!(
            indices
                .chunks(4)
                .all(|c| (u32::from_le_bytes(c.try_into().unwrap()) as usize) < vertices)
        );
    }
    // Without the package path the same robot is drawn by its contact spheres.
    stdout_of(hyq().arg("view").arg(&csv));
    let bare = view_data(&html);
    assert!(bare["meshes"].as_array().unwrap().is_empty());
    let Some(browser) = crate::cli::chromium() else {
        return;
    };
    let mut view = hyq();
    view.arg("view").arg(&csv);
    with_packages(&mut view);
    stdout_of(&mut view);
    let url = format!("file://{}#t=0.2", html.display());
    let (dom, log) = crate::cli::headless(&browser, &url, &["--dump-dom"]);
    assert!(
        dom.contains("data-status=\"ok\""),
        "{}",
        &dom[..dom.len().min(300)]
    );
    let errors = crate::cli::page_messages(&log);
    assert!(errors.is_empty(), "console messages: {errors:?}");
    let png = d.join("solo.png");
    crate::cli::headless(
        &browser,
        &url,
        &[
            "--window-size=1000,600",
            &format!("--screenshot={}", png.display()),
        ],
    );
    // The robot's grey meshes in the middle of the 3D view, on the light background.
    let img = image::open(&png).unwrap().to_rgb8();
    let background = *img.get_pixel(5, 5);
    let robot = (200..440)
        .flat_map(|x| (150..450).map(move |y| (x, y)))
        .filter(|&(x, y)| {
            let p = img.get_pixel(x, y);
            (0..3)
                .map(|k| p[k].abs_diff(background[k]) as u32)
                .sum::<u32>()
                > 60
        })
        .count();
    assert!(
        robot > 2000,
        "the robot covers {robot} pixels of the view's middle"
    );
}
