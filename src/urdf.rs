//! URDF (through urdf-rs) to [`Model`]: the loader sits above `model` and `dynamics` (it checks
//! the loaded model's inertias with the dynamics), and builds the embedded HyQ2Max.
//!
//! The root link becomes the floating base; links joined by fixed joints are merged into their
//! parent (mass, COM, inertia, frames, collision and visual shapes carried over); every revolute or
//! continuous joint gives a body. Bodies are numbered in depth-first order, so parents come first.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::error::ModelError;

mod checks;
pub mod mesh;
use crate::model::shapes::{Shape, VisualShape, spheres_for_shape};
use crate::model::{CollisionSphere, Frame, JointInfo, JointKind, Model};
use crate::spatial::{Mat3, Mat3Ext, RigidInertia, Transform, Vec3, Vec3Ext};
use checks::{check_dynamically_valid, check_finite, check_inertial, check_name, pose_values};

/// The default robot: IIT's HyQ2Max, written from its published figures (`models/hyq2max.urdf`).
pub const HYQ2MAX_URDF: &str = include_str!("../models/hyq2max.urdf");

impl Model<f64> {
    /// The embedded default robot (HyQ2Max).
    pub fn hyq2max() -> Self {
        let mut model = load_from_str(HYQ2MAX_URDF).expect("the embedded HyQ2Max model is valid");
        crate::robot::RobotSpec::builtin("hyq2max")
            .expect("HyQ2Max has a built-in description")
            .apply(&mut model)
            .expect("the built-in HyQ2Max description fits the embedded model");
        model
    }
}

/// Loads a URDF file; its collision meshes are found from its folder and the default package
/// path ([`mesh::package_path`]).
pub fn load_from_file(path: impl AsRef<Path>) -> Result<Model<f64>, ModelError> {
    load_from_file_with(path, &mesh::package_path())
}

/// Loads a URDF file; its `package://` collision meshes are found in `packages` only.
pub fn load_from_file_with(
    path: impl AsRef<Path>,
    packages: &[PathBuf],
) -> Result<Model<f64>, ModelError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| ModelError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    load(&text, Some(dir), packages)
}

/// Loads a URDF from its text (collision meshes with relative paths are not found: the text has
/// no folder; `package://` ones are, in the default package path).
pub fn load_from_str(text: &str) -> Result<Model<f64>, ModelError> {
    load(text, None, &mesh::package_path())
}

fn load(
    text: &str,
    urdf_dir: Option<&Path>,
    packages: &[PathBuf],
) -> Result<Model<f64>, ModelError> {
    let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Xml(e.to_string()))?;
    build(&robot, urdf_dir, packages)
}

fn pose_transform(p: &urdf_rs::Pose) -> Transform<f64> {
    let [r, pi, y] = p.rpy.0;
    Transform::new(Mat3::from_rpy(r, pi, y), Vec3::from_f64(p.xyz.0))
}

fn shape_of(g: &urdf_rs::Geometry, element: &str) -> Result<Shape, ModelError> {
    let bad = |message: &str| ModelError::BadGeometry {
        element: element.to_string(),
        message: message.to_string(),
    };
    let shape = match g {
        urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: *radius },
        urdf_rs::Geometry::Box { size } => Shape::Box { size: size.0 },
        urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Mesh { filename, scale } => Shape::Mesh {
            filename: filename.clone(),
            scale: scale.map(|s| s.0).unwrap_or([1.0; 3]),
        },
    };
    let dims: Vec<f64> = match &shape {
        Shape::Sphere { radius } => vec![*radius],
        Shape::Box { size } => size.to_vec(),
        Shape::Cylinder { radius, length } | Shape::Capsule { radius, length } => {
            vec![*radius, *length]
        }
        Shape::Mesh { scale, .. } => scale.to_vec(),
    };
    check_finite(element, "geometry", &dims)?;
    let positive = match &shape {
        Shape::Capsule { radius, length } => *radius > 0.0 && *length >= 0.0,
        _ => dims.iter().all(|d| *d > 0.0),
    };
    if !positive {
        return Err(bad("geometry sizes must be positive"));
    }
    Ok(shape)
}

fn link_inertia(link: &urdf_rs::Link) -> RigidInertia<f64> {
    let i = &link.inertial;
    let t = &i.inertia;
    let x_link_from_inertial = pose_transform(&i.origin);
    RigidInertia {
        mass: i.mass.value,
        com: Vec3::zeros(),
        inertia_com: Mat3::symmetric(t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz),
    }
    .transformed(&x_link_from_inertial)
}

fn material_rgba(robot: &urdf_rs::Robot, m: &Option<urdf_rs::Material>) -> [f64; 4] {
    let default = [0.6, 0.6, 0.62, 1.0];
    let Some(m) = m else { return default };
    if let Some(c) = &m.color {
        return c.rgba.0;
    }
    robot
        .materials
        .iter()
        .find(|g| g.name == m.name)
        .and_then(|g| g.color.as_ref())
        .map(|c| c.rgba.0)
        .unwrap_or(default)
}

/// Sphere centres (in a shape's frame) and their radius.
type Spheres = (Vec<Vec3<f64>>, f64);

struct Builder<'a> {
    robot: &'a urdf_rs::Robot,
    urdf_dir: Option<&'a Path>,
    packages: &'a [PathBuf],
    /// The spheres of each mesh file read so far (a leg's mesh serves four legs), by path and scale.
    mesh_spheres: HashMap<(PathBuf, [u64; 3]), Spheres>,
    /// Collision meshes not found: element, filename, why.
    skipped_meshes: Vec<(String, String, String)>,
    children: HashMap<&'a str, Vec<usize>>,
    link_index: HashMap<&'a str, usize>,
    model: Model<f64>,
}

impl<'a> Builder<'a> {
    /// The spheres that stand in for a collision shape; `None` (with a warning) for a mesh whose
    /// file is not found.
    fn spheres_of(&mut self, shape: &Shape, element: &str) -> Result<Option<Spheres>, ModelError> {
        let Shape::Mesh { filename, scale } = shape else {
            return Ok(spheres_for_shape(shape));
        };
        let path = match mesh::resolve(filename, self.urdf_dir, self.packages) {
            Ok(path) => path,
            Err(why) => {
                self.skipped_meshes
                    .push((element.to_string(), filename.clone(), why));
                return Ok(None);
            }
        };
        let key = (path.clone(), scale.map(f64::to_bits));
        if let Some(found) = self.mesh_spheres.get(&key) {
            return Ok(Some(found.clone()));
        }
        let triangles = mesh::read(&path, *scale).map_err(|message| ModelError::BadMesh {
            element: element.to_string(),
            path: path.clone(),
            message,
        })?;
        let spheres = mesh::spheres_for_mesh(&triangles);
        self.mesh_spheres.insert(key, spheres.clone());
        Ok(Some(spheres))
    }

    fn visit(
        &mut self,
        link_name: &'a str,
        body: usize,
        x_body_from_link: Transform<f64>,
    ) -> Result<(), ModelError> {
        let link = &self.robot.links[self.link_index[link_name]];
        // Merge this link's inertia into its body.
        let inertia = link_inertia(link).transformed(&x_body_from_link);
        self.model.body_inertia[body] = self.model.body_inertia[body].combined(&inertia);
        self.model.frames.push(Frame {
            name: link.name.clone(),
            body,
            x_body_from_frame: x_body_from_link,
        });
        let is_foot = link.name.to_lowercase().contains("foot");
        for (k, c) in link.collision.iter().enumerate() {
            let el = format!("link '{}' <collision> #{}", link.name, k + 1);
            check_finite(&el, "origin", &pose_values(&c.origin))?;
            let shape = shape_of(&c.geometry, &el)?;
            let x_body_from_shape = x_body_from_link.compose(&pose_transform(&c.origin));
            let from_mesh = matches!(shape, Shape::Mesh { .. });
            let Some((centres, radius)) = self.spheres_of(&shape, &el)? else {
                continue;
            };
            for centre in centres {
                self.model.spheres.push(CollisionSphere {
                    body,
                    center: x_body_from_shape.point(centre),
                    radius,
                    link: link.name.clone(),
                    is_foot,
                    from_mesh,
                });
            }
        }
        for (k, v) in link.visual.iter().enumerate() {
            let el = format!("link '{}' <visual> #{}", link.name, k + 1);
            check_finite(&el, "origin", &pose_values(&v.origin))?;
            let shape = shape_of(&v.geometry, &el)?;
            let mesh_file = match &shape {
                Shape::Mesh { filename, .. } => {
                    mesh::resolve(filename, self.urdf_dir, self.packages).ok()
                }
                _ => None,
            };
            self.model.visuals.push(VisualShape {
                mesh_file,
                body,
                link: link.name.clone(),
                x_body_from_shape: x_body_from_link.compose(&pose_transform(&v.origin)),
                shape,
                rgba: material_rgba(self.robot, &v.material),
            });
        }
        let child_joints = self.children.get(link_name).cloned().unwrap_or_default();
        for j in child_joints {
            let joint = &self.robot.joints[j];
            let x_link_from_joint = pose_transform(&joint.origin);
            let child = joint.child.link.as_str();
            match joint.joint_type {
                urdf_rs::JointType::Fixed => {
                    self.visit(child, body, x_body_from_link.compose(&x_link_from_joint))?;
                }
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    let axis = Vec3::from_f64(joint.axis.xyz.0);
                    let n = axis.norm();
                    if n < 1e-9 {
                        return Err(ModelError::ZeroAxis {
                            joint: joint.name.clone(),
                        });
                    }
                    let new_body = self.model.body_parent.len();
                    self.model.body_parent.push(body);
                    self.model.body_name.push(child.to_string());
                    self.model
                        .body_x_parent_from_joint
                        .push(x_body_from_link.compose(&x_link_from_joint));
                    self.model.body_axis.push(axis.scale(1.0 / n));
                    self.model.body_inertia.push(RigidInertia::zero());
                    let continuous = joint.joint_type == urdf_rs::JointType::Continuous;
                    let l = &joint.limit;
                    // A revolute joint must carry `<limit effort velocity>` (URDF); a continuous
                    // one may leave it out, and 0 then means no limit. Negative is never valid.
                    // Past 1e6 N m or 1e4 rad/s a limit is a unit error or a typo.
                    for (what, v, max) in [("effort", l.effort, 1e6), ("velocity", l.velocity, 1e4)]
                    {
                        if v.is_nan() || v > max || v < 0.0 || (!continuous && v <= 0.0) {
                            return Err(ModelError::BadLimit {
                                joint: joint.name.clone(),
                                what,
                                value: v,
                            });
                        }
                    }
                    let positive_or_inf = |v: f64| if v > 0.0 { v } else { f64::INFINITY };
                    let (lower, upper) = if continuous {
                        (f64::NEG_INFINITY, f64::INFINITY)
                    } else {
                        (l.lower, l.upper)
                    };
                    if lower > upper {
                        return Err(ModelError::InvertedLimits {
                            joint: joint.name.clone(),
                            lower,
                            upper,
                        });
                    }
                    self.model.joints.push(JointInfo {
                        name: joint.name.clone(),
                        kind: if continuous {
                            JointKind::Continuous
                        } else {
                            JointKind::Revolute
                        },
                        lower,
                        upper,
                        effort: positive_or_inf(l.effort),
                        velocity: positive_or_inf(l.velocity),
                        damping: joint.dynamics.as_ref().map(|d| d.damping).unwrap_or(0.0),
                    });
                    self.visit(child, new_body, Transform::identity())?;
                }
                _ => unreachable!("joint types are checked before the tree is built"),
            }
        }
        Ok(())
    }
}

fn build(
    robot: &urdf_rs::Robot,
    urdf_dir: Option<&Path>,
    packages: &[PathBuf],
) -> Result<Model<f64>, ModelError> {
    if robot.links.is_empty() {
        return Err(ModelError::NoLinks);
    }
    check_name("<robot>", &robot.name)?;
    for (k, l) in robot.links.iter().enumerate() {
        check_name(&format!("<link> #{}", k + 1), &l.name)?;
    }
    for (k, j) in robot.joints.iter().enumerate() {
        check_name(&format!("<joint> #{}", k + 1), &j.name)?;
    }
    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for (i, l) in robot.links.iter().enumerate() {
        if link_index.insert(l.name.as_str(), i).is_some() {
            return Err(ModelError::DuplicateLink(l.name.clone()));
        }
    }
    let mut joint_names: HashMap<&str, usize> = HashMap::new();
    let mut parent_joint: HashMap<&str, usize> = HashMap::new();
    let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
    for (j, joint) in robot.joints.iter().enumerate() {
        if joint_names.insert(joint.name.as_str(), j).is_some() {
            return Err(ModelError::DuplicateJoint(joint.name.clone()));
        }
        for (role, link) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
            if !link_index.contains_key(link.as_str()) {
                return Err(ModelError::UnknownLink {
                    joint: joint.name.clone(),
                    role,
                    link: link.clone(),
                });
            }
        }
        if let Some(&first) = parent_joint.get(joint.child.link.as_str()) {
            return Err(ModelError::TwoParents {
                link: joint.child.link.clone(),
                first: robot.joints[first].name.clone(),
                second: joint.name.clone(),
            });
        }
        parent_joint.insert(joint.child.link.as_str(), j);
        children
            .entry(joint.parent.link.as_str())
            .or_default()
            .push(j);
    }
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| !parent_joint.contains_key(n))
        .collect();
    if roots.is_empty() {
        return Err(ModelError::Cycle(robot.links[0].name.clone()));
    }
    if roots.len() > 1 {
        return Err(ModelError::SeveralRoots(
            roots
                .iter()
                .map(|r| format!("'{r}'"))
                .collect::<Vec<_>>()
                .join(", "),
        ));
    }
    // Every link must be reachable from the root; those that are not sit on a cycle.
    let mut reached = vec![false; robot.links.len()];
    let mut stack = vec![roots[0]];
    while let Some(l) = stack.pop() {
        reached[link_index[l]] = true;
        for &j in children.get(l).map(|v| v.as_slice()).unwrap_or(&[]) {
            stack.push(robot.joints[j].child.link.as_str());
        }
    }
    if let Some(i) = reached.iter().position(|r| !r) {
        return Err(ModelError::Cycle(robot.links[i].name.clone()));
    }
    for joint in &robot.joints {
        let el = format!("joint '{}'", joint.name);
        let kind = match joint.joint_type {
            urdf_rs::JointType::Revolute
            | urdf_rs::JointType::Continuous
            | urdf_rs::JointType::Fixed => None,
            urdf_rs::JointType::Prismatic => Some("prismatic"),
            urdf_rs::JointType::Floating => Some("floating"),
            urdf_rs::JointType::Planar => Some("planar"),
            urdf_rs::JointType::Spherical => Some("spherical"),
        };
        if let Some(kind) = kind {
            return Err(ModelError::UnsupportedJoint {
                joint: joint.name.clone(),
                kind: kind.to_string(),
            });
        }
        check_finite(&el, "origin", &pose_values(&joint.origin))?;
        check_finite(&el, "axis", &joint.axis.xyz.0)?;
        if joint.joint_type == urdf_rs::JointType::Revolute {
            check_finite(&el, "limit", &[joint.limit.lower, joint.limit.upper])?;
        }
        if let Some(d) = &joint.dynamics {
            check_finite(&el, "dynamics", &[d.damping, d.friction])?;
        }
    }
    let mut inertia_warnings = vec![];
    for link in &robot.links {
        inertia_warnings.extend(check_inertial(link)?);
    }

    let mut b = Builder {
        robot,
        urdf_dir,
        packages,
        mesh_spheres: HashMap::new(),
        skipped_meshes: vec![],
        children,
        link_index,
        model: Model {
            name: robot.name.clone(),
            body_name: vec![roots[0].to_string()],
            body_parent: vec![0],
            body_x_parent_from_joint: vec![Transform::identity()],
            body_axis: vec![Vec3::zeros()],
            body_inertia: vec![RigidInertia::zero()],
            body_inertia_origin: vec![],
            joints: vec![],
            frames: vec![],
            spheres: vec![],
            visuals: vec![],
            warnings: inertia_warnings,
            description: String::new(),
            nominal_pose: vec![],
            mirror_pairs: vec![],
            gains: crate::model::PdGains {
                kp: 600.0,
                kd: 10.0,
            },
        },
    };
    b.visit(roots[0], 0, Transform::identity())?;
    let skipped = std::mem::take(&mut b.skipped_meshes);
    let mut model = b.model;
    model.warnings.extend(mesh::skipped_warnings(&skipped));
    model.body_inertia_origin = model
        .body_inertia
        .iter()
        .map(|i| i.inertia_origin())
        .collect();
    for (i, &p) in model.body_parent.iter().enumerate().skip(1) {
        assert!(p < i, "bodies are built parent-before-child");
    }
    check_dynamically_valid(&model)?;
    if model.spheres.len() > MAX_SPHERES {
        return Err(ModelError::TooManySpheres {
            count: model.spheres.len(),
            max: MAX_SPHERES,
        });
    }
    // The description a URDF without one gets (a built-in or a file replaces it).
    let derived = crate::robot::RobotSpec::derived(&model);
    if let Err(e) = derived.apply(&mut model) {
        model.warnings.push(format!("{e}"));
        model.refresh_contact_warnings();
    }
    Ok(model)
}

/// The most contact spheres a robot may have: every one is checked against the ground and each
/// box at every physics step (HyQ2Max has 21, ANYmal C 282).
pub const MAX_SPHERES: usize = 4096;
