//! Collision meshes (STL, OBJ, COLLADA, read by mesh-loader) as contact spheres.
//!
//! A mesh's file is found from its URDF `filename`: `package://PKG/rest` in the package path
//! (each folder either holds a folder `PKG` or is itself named `PKG`), `file://` or an absolute
//! path as it is, a relative path against the URDF's folder. The package path is a list of
//! folders: by default ([`package_path`]) what [`set_package_path`] set (the CLI's
//! `--package-path`), then `ROS_PACKAGE_PATH`'s folders.
//!
//! The spheres come from the mesh's bounding box (whichever of the box along the mesh's own axes
//! and the box along its principal axes is smaller). A compact part (no side more than twice
//! another: a foot ball) gets one sphere that holds every vertex; a longer one the box rule of
//! `model::shapes` (a grid of spheres of half the smallest side), keeping the spheres that reach
//! the mesh's surface (a centre within one radius of a triangle): an L-shaped part's box has
//! empty corners that would touch the ground where the part does not.

use std::path::{Path, PathBuf};
use std::sync::RwLock;

use crate::model::shapes::{MAX_PER_AXIS, MESH_SKIPPED};
use crate::spatial::Vec3;

static PACKAGE_PATH: RwLock<Vec<PathBuf>> = RwLock::new(Vec::new());

/// Folders searched for `package://` meshes before `ROS_PACKAGE_PATH`'s (the CLI's
/// `--package-path`).
pub fn set_package_path(dirs: Vec<PathBuf>) {
    *PACKAGE_PATH.write().unwrap_or_else(|e| e.into_inner()) = dirs;
}

/// The folders searched for `package://` meshes, in order.
pub fn package_path() -> Vec<PathBuf> {
    let mut dirs = PACKAGE_PATH
        .read()
        .unwrap_or_else(|e| e.into_inner())
        .clone();
    if let Some(ros) = std::env::var_os("ROS_PACKAGE_PATH") {
        dirs.extend(std::env::split_paths(&ros).filter(|d| !d.as_os_str().is_empty()));
    }
    dirs
}

/// Where a mesh `filename` of a URDF in `urdf_dir` is, with the package path `packages`, or why
/// it is not found.
pub fn resolve(
    filename: &str,
    urdf_dir: Option<&Path>,
    packages: &[PathBuf],
) -> Result<PathBuf, String> {
    if let Some(rest) = filename.strip_prefix("package://") {
        let (package, inside) = rest.split_once('/').unwrap_or((rest, ""));
        let dirs = packages;
        for dir in dirs {
            let candidates = [
                dir.join(package).join(inside),
                if dir.file_name().is_some_and(|n| n == package) {
                    dir.join(inside)
                } else {
                    PathBuf::new()
                },
            ];
            if let Some(found) = candidates.into_iter().find(|p| p.is_file()) {
                return Ok(found);
            }
        }
        let searched = if dirs.is_empty() {
            "no package path is set".to_string()
        } else {
            format!(
                "not in {}",
                dirs.iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        return Err(format!(
            "package '{package}' ({searched}): give --package-path DIR (or ROS_PACKAGE_PATH) \
             with the folder that holds the folder '{package}'"
        ));
    }
    let path = Path::new(filename.strip_prefix("file://").unwrap_or(filename));
    let path = match urdf_dir {
        Some(dir) if path.is_relative() => dir.join(path),
        None if path.is_relative() => {
            return Err("a relative path, and the URDF was not read from a file".into());
        }
        _ => path.to_path_buf(),
    };
    if path.is_file() {
        Ok(path)
    } else {
        Err(format!("{} does not exist", path.display()))
    }
}

/// The collision meshes of a URDF's text that are found (from `urdf_dir` and `packages`): each
/// `filename` once, with its path.
pub fn collision_mesh_files(
    urdf: &str,
    urdf_dir: &Path,
    packages: &[PathBuf],
) -> Vec<(String, PathBuf)> {
    let Ok(robot) = urdf_rs::read_from_string(urdf) else {
        return vec![];
    };
    let mut found: Vec<(String, PathBuf)> = vec![];
    for c in robot.links.iter().flat_map(|l| &l.collision) {
        if let urdf_rs::Geometry::Mesh { filename, .. } = &c.geometry
            && !found.iter().any(|(f, _)| f == filename)
            && let Ok(path) = resolve(filename, Some(urdf_dir), packages)
        {
            found.push((filename.clone(), path));
        }
    }
    found
}

/// One warning per reason the collision meshes were not found (a missing package is the reason
/// for all of a robot's meshes), naming the first mesh and how many others it held back.
pub(crate) fn skipped_warnings(skipped: &[(String, String, String)]) -> Vec<String> {
    let mut reasons: Vec<&str> = vec![];
    for (_, _, why) in skipped {
        if !reasons.contains(&why.as_str()) {
            reasons.push(why);
        }
    }
    reasons
        .into_iter()
        .map(|why| {
            let mut these = skipped.iter().filter(|(_, _, w)| w == why);
            let (element, filename, _) = these.next().expect("a reason has a mesh");
            match these.count() {
                0 => format!(
                    "{element}: {MESH_SKIPPED}, '{filename}' not found: {why} (or give the link \
                     spheres in a robot description)"
                ),
                n => format!(
                    "{element} and {n} other collision element{s}: {MESH_SKIPPED}, '{filename}' and \
                     the others not found: {why} (or give the links spheres in a robot description)",
                    s = if n == 1 { "" } else { "s" }
                ),
            }
        })
        .collect()
}

/// A mesh file's vertices (scaled) and triangles.
pub struct TriangleMesh {
    pub vertices: Vec<Vec3<f64>>,
    pub triangles: Vec<[usize; 3]>,
}

/// Reads a mesh file (STL, OBJ or COLLADA, by its extension and contents), every part of it
/// merged, scaled per axis.
pub fn read(path: &Path, scale: [f64; 3]) -> Result<TriangleMesh, String> {
    let mut bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    if is_binary_stl(&bytes) {
        // A binary STL's 80-byte header may begin with "solid" (Solo12's do), which reads as
        // ASCII STL to mesh-loader; its size (84 + 50 per triangle) says it is binary.
        bytes[..80].fill(0);
    }
    let scene = mesh_loader::Loader::default()
        .load_from_slice(&bytes, path)
        .map_err(|e| e.to_string())?;
    let mut mesh = TriangleMesh {
        vertices: vec![],
        triangles: vec![],
    };
    for part in &scene.meshes {
        let base = mesh.vertices.len();
        mesh.vertices.extend(part.vertices.iter().map(|v| {
            Vec3::new(
                v[0] as f64 * scale[0],
                v[1] as f64 * scale[1],
                v[2] as f64 * scale[2],
            )
        }));
        for f in &part.faces {
            let t = [f[0] as usize, f[1] as usize, f[2] as usize];
            if t.iter().any(|&i| i >= part.vertices.len()) {
                return Err("a face names a vertex the mesh does not have".into());
            }
            mesh.triangles.push([base + t[0], base + t[1], base + t[2]]);
        }
    }
    if mesh.triangles.is_empty() {
        return Err("no triangles".into());
    }
    if let Some(v) = mesh
        .vertices
        .iter()
        .find(|v| v.norm().partial_cmp(&1e3) != Some(std::cmp::Ordering::Less))
    {
        return Err(format!(
            "a vertex at ({}, {}, {}) m, beyond 1 km or not finite (check the mesh's unit and \
             the URDF's scale)",
            v.x, v.y, v.z
        ));
    }
    Ok(mesh)
}

/// Whether `bytes` are a binary STL: an 80-byte header, a triangle count n and n records of 50
/// bytes, nothing more.
fn is_binary_stl(bytes: &[u8]) -> bool {
    bytes.len() >= 84 && {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        n.checked_mul(50).and_then(|b| b.checked_add(84)) == Some(bytes.len())
    }
}

/// Sphere centres (in the mesh's frame) and radius that stand in for a mesh.
pub fn spheres_for_mesh(mesh: &TriangleMesh) -> (Vec<Vec3<f64>>, f64) {
    let used: Vec<Vec3<f64>> = {
        let mut seen = vec![false; mesh.vertices.len()];
        for t in &mesh.triangles {
            for &i in t {
                seen[i] = true;
            }
        }
        (0..mesh.vertices.len())
            .filter(|&i| seen[i])
            .map(|i| mesh.vertices[i])
            .collect()
    };
    let mean = used.iter().fold(Vec3::zeros(), |a, v| a + v) / used.len() as f64;
    let mut cov = nalgebra::Matrix3::<f64>::zeros();
    for v in &used {
        let d = v - mean;
        cov += d * d.transpose();
    }
    let principal = cov.symmetric_eigen().eigenvectors;
    let boxes = [nalgebra::Matrix3::identity(), principal];
    // The smaller of the two boxes: axes (columns), centre and size.
    let (axes, centre, size) = boxes
        .iter()
        .map(|axes| {
            let mut lo = Vec3::repeat(f64::INFINITY);
            let mut hi = Vec3::repeat(f64::NEG_INFINITY);
            for v in &used {
                let p = axes.transpose() * v;
                lo = lo.inf(&p);
                hi = hi.sup(&p);
            }
            (*axes, axes * ((lo + hi) * 0.5), hi - lo)
        })
        .min_by(|a, b| a.2.product().total_cmp(&b.2.product()))
        .expect("two boxes");
    // A flat mesh (a plane, a single triangle) still gets spheres of some thickness: 1 mm.
    let size = size.map(|s| s.max(1e-3));
    if size.max() <= 2.0 * size.min() {
        // A compact part (a foot ball): one sphere at the box's centre that holds every vertex.
        let radius = used.iter().map(|v| (v - centre).norm()).fold(0.0, f64::max);
        return (vec![centre], radius.max(5e-4));
    }
    let (grid, radius) = box_grid(size);
    let all: Vec<Vec3<f64>> = grid.iter().map(|c| centre + axes * c).collect();
    let touching: Vec<Vec3<f64>> = all
        .iter()
        .copied()
        .filter(|c| {
            mesh.triangles.iter().any(|t| {
                let [a, b, d] = t.map(|i| mesh.vertices[i]);
                (closest_on_triangle(*c, a, b, d) - c).norm() <= radius
            })
        })
        .collect();
    (if touching.is_empty() { all } else { touching }, radius)
}

/// The box rule of [`crate::model::shapes::spheres_for_shape`] for a mesh's box: spheres of half its smallest side,
/// at most that far apart and inset by it from the faces, at most [`MAX_PER_AXIS`] along an
/// axis; along an axis where the box is less than 1.5 radii longer than its smallest side, one
/// layer (a mesh's box is never exactly flat: two layers 0.1 mm apart would double the spheres).
fn box_grid(size: Vec3<f64>) -> (Vec<Vec3<f64>>, f64) {
    let r = 0.5 * size.min();
    let along = |k: usize| -> Vec<f64> {
        let inner = size[k] - 2.0 * r;
        if inner < 0.5 * r {
            return vec![0.0];
        }
        let n = ((inner / r).ceil() as usize + 1).min(MAX_PER_AXIS);
        (0..n)
            .map(|i| -0.5 * inner + inner * i as f64 / (n - 1) as f64)
            .collect()
    };
    let mut centres = vec![];
    for &x in &along(0) {
        for &y in &along(1) {
            for &z in &along(2) {
                centres.push(Vec3::new(x, y, z));
            }
        }
    }
    (centres, r)
}

/// The point of triangle (a, b, c) closest to p (Ericson, Real-Time Collision Detection 5.1.5).
fn closest_on_triangle(p: Vec3<f64>, a: Vec3<f64>, b: Vec3<f64>, c: Vec3<f64>) -> Vec3<f64> {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = va + vb + vc;
    if denom.abs() < f64::MIN_POSITIVE {
        // A degenerate (zero-area) triangle: its nearest vertex.
        return [a, b, c]
            .into_iter()
            .min_by(|x, y| (x - p).norm().total_cmp(&(y - p).norm()))
            .expect("three vertices");
    }
    a + ab * (vb / denom) + ac * (vc / denom)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::shapes::{Shape, spheres_for_shape};

    /// A closed axis-aligned box mesh of `size` centred at `c`.
    fn box_mesh(size: [f64; 3], c: Vec3<f64>) -> TriangleMesh {
        let h = Vec3::from(size) * 0.5;
        let vertices: Vec<Vec3<f64>> = (0..8)
            .map(|i| {
                let s = |bit: usize| if i & bit != 0 { 1.0 } else { -1.0 };
                c + Vec3::new(s(1) * h.x, s(2) * h.y, s(4) * h.z)
            })
            .collect();
        // Two triangles per face (the faces' winding is not needed here).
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
        TriangleMesh {
            vertices,
            triangles,
        }
    }

    #[test]
    fn a_box_mesh_gets_the_box_rule_spheres_at_its_place() {
        let c = Vec3::new(0.1, -0.2, 0.3);
        let (centres, r) = spheres_for_mesh(&box_mesh([0.6, 0.2, 0.2], c));
        let (grid, rr) = spheres_for_shape(&Shape::Box {
            size: [0.6, 0.2, 0.2],
        })
        .unwrap();
        assert!((r - rr).abs() < 1e-12);
        assert_eq!(centres.len(), grid.len());
        for (a, g) in centres.iter().zip(&grid) {
            assert!((a - (c + g)).norm() < 1e-9, "{a:?} against {:?}", c + g);
        }
    }

    #[test]
    fn a_compact_mesh_gets_one_sphere_that_holds_it() {
        let c = Vec3::new(0.0, 0.0, -0.2);
        let (centres, r) = spheres_for_mesh(&box_mesh([0.03, 0.02, 0.03], c));
        assert_eq!(centres.len(), 1);
        assert!((centres[0] - c).norm() < 1e-12);
        let half_diagonal = (0.015f64.powi(2) * 2.0 + 0.01f64.powi(2)).sqrt();
        assert!((r - half_diagonal).abs() < 1e-12, "{r}");
    }

    #[test]
    fn an_l_shaped_mesh_keeps_no_sphere_in_its_empty_corner() {
        // Two thin bars, along x and along y, meeting at the origin: their common box is
        // 0.4 x 0.4 x 0.04, whose far corner (0.35, 0.35) holds nothing.
        let mut mesh = box_mesh([0.4, 0.04, 0.04], Vec3::new(0.2, 0.02, 0.0));
        let other = box_mesh([0.04, 0.4, 0.04], Vec3::new(0.02, 0.2, 0.0));
        let base = mesh.vertices.len();
        mesh.vertices.extend(other.vertices);
        mesh.triangles
            .extend(other.triangles.iter().map(|t| t.map(|i| i + base)));
        let (centres, r) = spheres_for_mesh(&mesh);
        assert!((r - 0.02).abs() < 1e-9);
        assert!(!centres.is_empty());
        for c in &centres {
            // Within one radius of a bar (the spheres of the box lie in the bars' plane).
            let near_x_bar = c.y <= 0.04 + r + 1e-9;
            let near_y_bar = c.x <= 0.04 + r + 1e-9;
            assert!(near_x_bar || near_y_bar, "a sphere at {c:?} off both bars");
        }
    }

    #[test]
    fn the_closest_point_on_a_triangle_matches_a_dense_search() {
        let (a, b, c) = (
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.2),
            Vec3::new(0.3, 0.8, -0.1),
        );
        for p in [
            Vec3::new(0.4, 0.3, 0.5),
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(2.0, 0.1, 0.0),
            Vec3::new(0.5, 1.5, 0.3),
            Vec3::new(0.6, -0.4, -0.2),
        ] {
            let q = closest_on_triangle(p, a, b, c);
            let mut best = f64::INFINITY;
            let n = 400;
            for i in 0..=n {
                for j in 0..=(n - i) {
                    let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                    best = best.min((a + (b - a) * u + (c - a) * v - p).norm());
                }
            }
            let d = (q - p).norm();
            assert!(d <= best + 1e-12 && d >= best - 5e-3, "{d} against {best}");
        }
    }
}
