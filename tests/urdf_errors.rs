//! Loading URDFs: other robots load without edits; bad input gets a clear error naming the element.

use hyq_gpu::ModelError;
use hyq_gpu::urdf::{load_from_file, load_from_str};

use crate::common::example_robots;

const LINK: &str = r#"<link name="NAME"><inertial><origin xyz="0 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"#;

fn link(name: &str) -> String {
    LINK.replace("NAME", name)
}

fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><origin xyz="0 0 0.1"/><parent link="{parent}"/><child link="{child}"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="5"/></joint>"#
    )
}

fn robot(body: &str) -> String {
    format!(r#"<?xml version="1.0"?><robot name="test">{body}</robot>"#)
}

/// A valid two-link robot, to be broken by each test.
fn valid() -> String {
    robot(&format!(
        "{}{}{}",
        link("base"),
        link("arm"),
        joint("j1", "revolute", "base", "arm")
    ))
}

fn error_of(text: &str) -> String {
    match load_from_str(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn assert_mentions(msg: &str, words: &[&str]) {
    for w in words {
        assert!(msg.contains(w), "message {msg:?} does not mention {w:?}");
    }
}

#[test]
fn the_valid_fixture_loads() {
    let m = load_from_str(&valid()).unwrap();
    assert_eq!((m.nbody(), m.nq()), (2, 1));
}

#[test]
fn malformed_xml_is_reported() {
    let msg = error_of(r#"<robot name="x"><link name="a"></robot>"#);
    assert_mentions(&msg, &["not valid XML"]);
}

#[test]
fn a_missing_file_is_reported_with_its_path() {
    let e = load_from_file("/no/such/robot.urdf").unwrap_err();
    assert!(matches!(e, ModelError::Read { .. }));
    assert_mentions(&e.to_string(), &["/no/such/robot.urdf"]);
}

#[test]
fn a_joint_with_an_unknown_parent_or_child_is_reported() {
    let msg = error_of(&robot(&format!(
        "{}{}",
        link("base"),
        joint("j1", "revolute", "ghost", "base")
    )));
    assert_mentions(&msg, &["joint 'j1'", "parent link 'ghost'"]);
    let msg = error_of(&robot(&format!(
        "{}{}",
        link("base"),
        joint("j1", "revolute", "base", "ghost")
    )));
    assert_mentions(&msg, &["joint 'j1'", "child link 'ghost'"]);
}

#[test]
fn several_roots_are_reported_by_name() {
    let msg = error_of(&robot(&format!("{}{}", link("base"), link("loose"))));
    assert_mentions(&msg, &["several root links", "'base'", "'loose'"]);
}

#[test]
fn a_cycle_is_reported() {
    let msg = error_of(&robot(&format!(
        "{}{}{}{}{}",
        link("base"),
        link("a"),
        link("b"),
        joint("ab", "revolute", "a", "b"),
        joint("ba", "revolute", "b", "a")
    )));
    assert_mentions(&msg, &["cycle"]);
}

#[test]
fn a_link_with_two_parents_is_reported() {
    let msg = error_of(&robot(&format!(
        "{}{}{}{}{}",
        link("base"),
        link("a"),
        link("b"),
        joint("j1", "revolute", "base", "b"),
        joint("j2", "revolute", "a", "b")
    )));
    assert_mentions(&msg, &["link 'b'", "'j1'", "'j2'", "tree"]);
}

#[test]
fn unsupported_joint_types_are_named() {
    for kind in ["prismatic", "planar", "floating"] {
        let msg = error_of(&valid().replace("\"revolute\"", &format!("\"{kind}\"")));
        assert_mentions(&msg, &["joint 'j1'", kind, "not supported"]);
    }
}

#[test]
fn a_negative_mass_is_reported() {
    let text = valid().replacen(r#"<mass value="1"/>"#, r#"<mass value="-2"/>"#, 1);
    let msg = error_of(&text);
    assert_mentions(&msg, &["link 'base'", "negative mass"]);
}

#[test]
fn an_inertia_that_is_not_positive_definite_is_reported() {
    let text = valid().replacen(r#"ixx="0.01""#, r#"ixx="-0.5""#, 1);
    let msg = error_of(&text);
    assert_mentions(&msg, &["link 'base'", "not positive definite"]);
}

#[test]
fn a_joint_that_moves_nothing_is_reported() {
    let text = robot(&format!(
        r#"{}<link name="arm"/>{}"#,
        link("base"),
        joint("j1", "revolute", "base", "arm")
    ));
    let msg = error_of(&text);
    assert_mentions(&msg, &["joint 'j1'", "no mass or inertia"]);
}

#[test]
fn non_finite_numbers_are_reported() {
    let msg = error_of(&valid().replacen(r#"<mass value="1"/>"#, r#"<mass value="nan"/>"#, 1));
    assert_mentions(&msg, &["link 'base'", "non-finite", "mass"]);
    let msg =
        error_of(&valid().replace(r#"<origin xyz="0 0 0.1"/>"#, r#"<origin xyz="inf 0 0.1"/>"#));
    assert_mentions(&msg, &["joint 'j1'", "non-finite", "origin"]);
}

#[test]
fn duplicate_names_and_zero_axes_are_reported() {
    let msg = error_of(&robot(&format!("{}{}", link("base"), link("base"))));
    assert_mentions(&msg, &["'base'", "more than one"]);
    let msg = error_of(&valid().replace(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 0 0"/>"#));
    assert_mentions(&msg, &["joint 'j1'", "zero axis"]);
}

#[test]
fn dozens_of_fixed_joints_and_massless_links_are_merged() {
    // base -> 30 massless links on fixed joints -> a revolute joint -> arm -> 10 more fixed links.
    let mut body = link("base");
    let mut parent = "base".to_string();
    for i in 0..30 {
        let name = format!("frame{i}");
        body += &format!(r#"<link name="{name}"/>"#);
        body += &joint(&format!("fix{i}"), "fixed", &parent, &name);
        parent = name;
    }
    body += &link("arm");
    body += &joint("hinge", "revolute", &parent, "arm");
    let mut parent = "arm".to_string();
    for i in 0..10 {
        let name = format!("tip{i}");
        body += &link(&name);
        body += &joint(&format!("tipfix{i}"), "fixed", &parent, &name);
        parent = name;
    }
    let m = load_from_str(&robot(&body)).unwrap();
    assert_eq!((m.nbody(), m.nq()), (2, 1));
    assert!((m.total_mass() - 12.0).abs() < 1e-12);
    // The hinge sits 31 x 0.1 m above the base; the ten tip links are stacked on the arm.
    assert!((m.body_x_parent_from_joint[1].pos.z - 3.1).abs() < 1e-9);
    // Arm (1 kg at 0) plus tips of 1 kg at 0.1, 0.2, ..., 1.0 m: COM at 5.5 / 11 = 0.5 m.
    assert!((m.body_inertia[1].com.z - 0.5).abs() < 1e-12);
    assert_eq!(m.frames.len(), 42);
}

#[test]
fn other_robots_load_without_edits() {
    for path in example_robots() {
        let m = load_from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(m.nq() >= 12, "{}: {} joints", path.display(), m.nq());
        assert!(m.total_mass() > 1.0, "{}", path.display());
    }
}

#[test]
fn empty_names_and_names_with_control_characters_are_refused_naming_the_element() {
    let err = error_of(&valid().replace(r#"name="j1""#, r#"name="""#));
    assert!(err.contains("<joint> #1") && err.contains("empty"), "{err}");
    let err = error_of(&valid().replace(r#"name="arm""#, r#"name="a&#10;rm""#));
    assert!(
        err.contains("<link> #2") && err.contains("control character"),
        "{err}"
    );
    let err = error_of(&valid().replace(r#"robot name="test""#, r#"robot name="t&#9;""#));
    assert!(err.contains("<robot>"), "{err}");
    // Everything printable is accepted as it is.
    let odd = valid().replace(r#"name="arm""#, r#"name="a, &quot;r&quot; m &lt;ö&gt;""#);
    let odd = odd.replace(
        r#"child link="arm""#,
        r#"child link="a, &quot;r&quot; m &lt;ö&gt;""#,
    );
    let m = load_from_str(&odd).unwrap();
    assert_eq!(m.body_name[1], "a, \"r\" m <ö>");
}

/// Regression: `effort="0"` or `"-5"` was taken as an unlimited torque, and an inertia that no
/// rigid body has (ixx 1, iyy 0.1, izz 0.1; MuJoCo's compiler refuses it) was accepted silently:
/// it is now a warning naming the link (shipped URDFs such as ANYmal C's carry such inertias).
#[test]
fn impossible_limits_are_refused_and_impossible_inertias_named() {
    for (from, to, what) in [
        (r#"effort="10""#, r#"effort="0""#, "effort"),
        (r#"effort="10""#, r#"effort="-5""#, "effort"),
        (r#"velocity="5""#, r#"velocity="-1""#, "velocity"),
    ] {
        let err = error_of(&valid().replace(from, to));
        assert!(err.contains("joint 'j1'") && err.contains(what), "{err}");
    }
    // A continuous joint may leave its limits out (0 there means none); negative is still refused.
    let continuous = valid().replace("\"revolute\"", "\"continuous\"");
    load_from_str(&continuous.replace(r#"effort="10""#, r#"effort="0""#)).unwrap();
    let err = error_of(&continuous.replace(r#"effort="10""#, r#"effort="-5""#));
    assert!(err.contains("joint 'j1'"), "{err}");
    let m = load_from_str(&valid().replacen(
        r#"ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01""#,
        r#"ixx="1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1""#,
        1,
    ))
    .unwrap();
    assert!(
        m.warnings
            .iter()
            .any(|w| w.contains("link 'base'") && w.contains("triangle")),
        "{:?}",
        m.warnings
    );
    let fixture = load_from_str(&valid()).unwrap();
    assert!(
        !fixture.warnings.iter().any(|w| w.contains("triangle")),
        "{:?}",
        fixture.warnings
    );
}

/// Regression (issue 10): a URDF mass of 1e300 was blamed on another joint; absurd magnitudes
/// (a unit error or a typo) are refused naming the element and the field.
#[test]
fn absurd_magnitudes_are_refused_naming_the_element_and_field() {
    for (from, to, words) in [
        (
            r#"<mass value="1"/>"#,
            r#"<mass value="1e300"/>"#,
            &["link 'base'", "mass", "1e300"][..],
        ),
        (
            r#"ixx="0.01" ixy="0" ixz="0" iyy="0.01""#,
            r#"ixx="1e9" ixy="0" ixz="0" iyy="1e9""#,
            &["link 'base'", "inertia"][..],
        ),
        (
            r#"<origin xyz="0 0 0.1"/>"#,
            r#"<origin xyz="0 0 1e7"/>"#,
            &["joint 'j1'", "origin"][..],
        ),
        (
            r#"effort="10""#,
            r#"effort="1e12""#,
            &["joint 'j1'", "effort"][..],
        ),
        (
            r#"velocity="5""#,
            r#"velocity="1e9""#,
            &["joint 'j1'", "velocity"][..],
        ),
    ] {
        let text = valid().replacen(from, to, 1);
        assert_ne!(text, valid(), "{from}");
        assert_mentions(&error_of(&text), words);
    }
}

/// Issue 10: the contact spheres a robot's shapes make are bounded (each costs every step).
#[test]
fn a_robot_with_thousands_of_contact_spheres_is_refused() {
    let plate = r#"<collision><geometry><box size="10 10 0.1"/></geometry></collision>"#;
    let base = LINK
        .replace("NAME", "base")
        .replace("</inertial>", &format!("</inertial>{}", plate.repeat(120)));
    let text = robot(&format!(
        "{base}{}{}",
        link("arm"),
        joint("j1", "revolute", "base", "arm")
    ));
    assert_mentions(&error_of(&text), &["4320 contact spheres", "at most 4096"]);
}

/// Issue 11 (contact geometry): a robot with no contact spheres, none on a foot, or none on its
/// trunk loads with a warning saying so; a task refuses it (tests/cli.rs).
#[test]
fn missing_contact_geometry_is_warned_about() {
    let no_spheres = load_from_str(&valid()).unwrap();
    assert!(
        no_spheres
            .warnings
            .iter()
            .any(|w| w.contains("no contact spheres")),
        "{:?}",
        no_spheres.warnings
    );
    let ball = r#"<collision><geometry><sphere radius="0.02"/></geometry></collision>"#;
    let arm_ball = valid().replacen(
        r#"<link name="arm"><inertial>"#,
        &format!(r#"<link name="arm">{ball}<inertial>"#),
        1,
    );
    let m = load_from_str(&arm_ball).unwrap();
    for words in [
        "no contact sphere is a foot",
        "the trunk (the root link) has no contact sphere",
    ] {
        assert!(
            m.warnings.iter().any(|w| w.contains(words)),
            "{words}: {:?}",
            m.warnings
        );
    }
}
