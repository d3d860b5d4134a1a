//! Every function of `src/spatial.wgsl` against its Rust twin in `src/spatial/` (f32), and
//! `box_hit` of `src/dynamics/contact.wgsl` (from outside and inside), on random inputs, through
//! the `probe_spatial` entry point (as dimforge's wgebra tests its WGSL against nalgebra). Runs on
//! an adapter (lavapipe in CI); skips without one unless one is required.

use hyq_gpu::dynamics::TerrainBox;
use hyq_gpu::dynamics::contact::box_hit;
use hyq_gpu::gpu::shaders::{SPATIAL_IN_FLOATS, SPATIAL_OUT_FLOATS};
use hyq_gpu::spatial::{
    Force, Mat3, Mat3Ext, Motion, Quat, QuatExt, RigidInertia, SpatialMat, Transform, Vec3, Vec3Ext,
};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// A spatial force `[n; f]`.
fn force(ang: Vec3<f32>, lin: Vec3<f32>) -> Force<f32> {
    Force { ang, lin }
}

use crate::gpu::{problem, with_gpu};

/// One random case: the probe's input floats, in `src/gpu/probe.wgsl`'s order.
struct Case {
    v: [Vec3<f32>; 4],
    qa: Quat<f32>,
    qb: Quat<f32>,
    s: f32,
    t: f32,
    r: Mat3<f32>,
    m: Mat3<f32>,
    sm: SpatialMat<f32>,
    finite_checks: [f32; 3],
}

fn unit_quat(rng: &mut StdRng) -> Quat<f32> {
    let mut u = || rng.random::<f32>() * 2.0 - 1.0;
    Quat::from_xyzw(u(), u(), u(), u()).renormalized()
}

fn random_case(rng: &mut StdRng) -> Case {
    let mut u = |scale: f32| (rng.random::<f32>() * 2.0 - 1.0) * scale;
    let v = [0; 4].map(|_| Vec3::new(u(2.0), u(2.0), u(2.0)));
    let (s, t) = (u(3.0), u(1.0));
    let m = Mat3::from_fn(|_, _| u(2.0));
    // Symmetric positive definite: A A^T + I, its eigenvalues at least 1.
    let a6: Vec<Vec<f32>> = (0..6).map(|_| (0..6).map(|_| u(1.0)).collect()).collect();
    let spd = |i: usize, j: usize| {
        (0..6).map(|k| a6[i][k] * a6[j][k]).sum::<f32>() + if i == j { 1.0 } else { 0.0 }
    };
    let block = |r0: usize, c0: usize| Mat3::from_fn(|i, j| spd(r0 + i, c0 + j));
    let sm = SpatialMat {
        a: block(0, 0),
        b: block(0, 3),
        c: block(3, 3),
    };
    let finite_checks = [
        u(10.0),
        [f32::INFINITY, f32::NEG_INFINITY, 1.0e38][(u(1.5) + 1.5) as usize % 3],
        [f32::NAN, 0.0, -f32::NAN][(u(1.5) + 1.5) as usize % 3],
    ];
    let qa = unit_quat(rng);
    let qb = unit_quat(rng);
    let r = unit_quat(rng).to_mat3();
    Case {
        v,
        qa,
        qb,
        s,
        t,
        r,
        m,
        sm,
        finite_checks,
    }
}

fn mat_floats(m: &Mat3<f32>) -> Vec<f32> {
    m.transpose().iter().copied().collect()
}

fn inputs(c: &Case) -> Vec<f32> {
    let mut x = vec![];
    for v in &c.v {
        x.extend([v.x, v.y, v.z]);
    }
    for q in [c.qa, c.qb] {
        x.extend(q.xyzw());
    }
    x.extend([c.s, c.t]);
    x.extend(mat_floats(&c.r));
    x.extend(mat_floats(&c.m));
    for b in [c.sm.a, c.sm.b, c.sm.c] {
        x.extend(mat_floats(&b));
    }
    x.extend(c.finite_checks);
    x.resize(SPATIAL_IN_FLOATS, 0.0);
    x
}

/// The Rust twins' outputs, named, in the probe's order.
fn expected(c: &Case) -> Vec<(&'static str, Vec<f32>)> {
    let [a, b, cv, d] = c.v;
    let v3 = |v: Vec3<f32>| vec![v.x, v.y, v.z];
    let q4 = |q: Quat<f32>| q.xyzw().to_vec();
    let mo = |m: Motion<f32>| [v3(m.ang), v3(m.lin)].concat();
    let fo = |f: Force<f32>| [v3(f.ang), v3(f.lin)].concat();
    let sp = |s: SpatialMat<f32>| [mat_floats(&s.a), mat_floats(&s.b), mat_floats(&s.c)].concat();
    let flag = |ok: bool| vec![if ok { 1.0 } else { 0.0 }];
    let x = Transform::new(c.r, a);
    let xc = x.compose(&Transform::new(c.m, b));
    let body = RigidInertia {
        mass: c.s.abs() + 0.1,
        com: d,
        inertia_com: Mat3::zeros(),
    };
    let mut added = c.sm;
    added.add_assign(&SpatialMat {
        a: c.m,
        b: c.r,
        c: c.m,
    });
    let solved = c.sm.solve(force(cv, d));
    let [f0, f1, f2] = c.finite_checks;
    vec![
        ("skew", mat_floats(&Mat3::skew(a))),
        ("outer", mat_floats(&Mat3::outer(a, b))),
        (
            "axis_angle",
            mat_floats(&Mat3::axis_angle(b.scale(1.0 / b.norm()), c.s)),
        ),
        ("quat_to_mat3", mat_floats(&c.qa.to_mat3())),
        ("quat_mul", q4(c.qa.hamilton(&c.qb))),
        ("quat_integrate_local", q4(c.qa.integrate_local(cv, c.t))),
        (
            "quat_integrate_local_small",
            q4(c.qa.integrate_local(cv * 1e-14, c.t)),
        ),
        ("compose", [mat_floats(&xc.rot), v3(xc.pos)].concat()),
        ("transform_point", v3(x.point(cv))),
        ("motion_to_child", mo(x.motion_to_child(Motion::new(b, cv)))),
        ("force_to_parent", fo(x.force_to_parent(force(b, cv)))),
        (
            "cross_motion",
            mo(Motion::new(a, b).cross_motion(Motion::new(cv, d))),
        ),
        (
            "cross_force",
            fo(Motion::new(a, b).cross_force(force(cv, d))),
        ),
        ("force_at_point", fo(Force::at_point(a, b))),
        (
            "rigid_mul_motion",
            fo(body.mul_motion(&c.m, Motion::new(b, cv))),
        ),
        ("spatial_mul_motion", fo(c.sm.mul_motion(Motion::new(a, b)))),
        ("spatial_mul_angular", fo(c.sm.mul_angular(cv))),
        (
            "spatial_sub_outer_scaled",
            sp(c.sm.sub_outer_scaled(force(a, b), c.t)),
        ),
        ("spatial_to_parent", sp(c.sm.to_parent(&x))),
        ("spatial_add", sp(added)),
        (
            "spatial_solve",
            [mo(solved.unwrap_or_default()), flag(solved.is_some())].concat(),
        ),
        ("motion_add", mo(Motion::new(a, b) + Motion::new(cv, d))),
        ("force_add", fo(force(a, b) + force(cv, d))),
        ("force_sub", fo(force(a, b) - force(cv, d))),
        ("force_scale", fo(force(a, b).scale(c.s))),
        (
            "is_finite_f32",
            [
                flag(f0.is_finite()),
                flag(f1.is_finite()),
                flag(f2.is_finite()),
            ]
            .concat(),
        ),
        ("is_finite_vec3", flag(Vec3::new(f0, f1, f2).is_finite())),
        ("box_hit", {
            let hit = box_hit(&case_box(c), cv);
            [v3(hit.normal), vec![hit.distance]].concat()
        }),
    ]
}

/// The case's box: about `v[0]`, half extents `|v[1]| + 0.1`.
fn case_box(c: &Case) -> TerrainBox<f32> {
    TerrainBox {
        center: c.v[0],
        half_extents: c.v[1].abs().add_scalar(0.1),
    }
}

#[test]
fn every_spatial_wgsl_function_equals_its_rust_twin_on_random_inputs() {
    let mut rng = StdRng::seed_from_u64(11);
    let cases: Vec<Case> = (0..512).map(|_| random_case(&mut rng)).collect();
    let input: Vec<f32> = cases.iter().flat_map(inputs).collect();
    // The box cases hit it from inside (the nearest face) as well as from outside.
    let inside = cases
        .iter()
        .filter(|c| box_hit(&case_box(c), c.v[2]).distance < 0.0)
        .count();
    assert!(inside > 10 && inside < cases.len() - 10, "{inside} inside");
    // The layout of the outputs is the same length as the probe's.
    assert_eq!(
        expected(&cases[0])
            .iter()
            .map(|(_, v)| v.len())
            .sum::<usize>(),
        SPATIAL_OUT_FLOATS
    );
    with_gpu("spatial_wgsl", |gpu| {
        let p = problem("rear");
        let out = gpu.probe_spatial(&p.system, &input).unwrap();
        assert_eq!(out.len(), cases.len() * SPATIAL_OUT_FLOATS);
        let mut worst: Vec<(&str, f64)> = vec![];
        for (k, case) in cases.iter().enumerate() {
            let mut at = k * SPATIAL_OUT_FLOATS;
            for (i, (name, want)) in expected(case).into_iter().enumerate() {
                let got = &out[at..at + want.len()];
                at += want.len();
                // Error relative to the output's size, or absolute below 1.
                let num: f64 = got
                    .iter()
                    .zip(&want)
                    .map(|(g, w)| ((g - w) as f64).powi(2))
                    .sum();
                let den: f64 = want.iter().map(|w| (*w as f64).powi(2)).sum();
                let err = (num / den.max(1.0)).sqrt();
                if worst.len() <= i {
                    worst.push((name, 0.0));
                }
                worst[i].1 = worst[i].1.max(err);
                assert!(
                    err <= 2e-5,
                    "{name}, case {k}: gpu {got:?} vs cpu {want:?} (error {err:.2e})"
                );
            }
        }
        for (name, err) in &worst {
            eprintln!("spatial.wgsl {name:<26} worst error {err:.1e}");
        }
    });
}
