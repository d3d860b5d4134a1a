//! The one place that loads the WGSL: each file sits beside its Rust twin (`src/spatial.wgsl`
//! beside `src/spatial.rs`, `src/dynamics/aba.wgsl` beside `aba.rs`, ...); they are embedded at
//! compile time and assembled in this order behind the constants that size the model's arrays.

use crate::gpu::layout::ShaderSizes;

/// The shader files (paths relative to `src/`), in the order they are concatenated: buffer
/// structs, spatial algebra, the per-invocation state, the stages of a step, the step, then the
/// policy, running cost and entry points.
pub const SOURCES: [(&str, &str); 11] = [
    ("gpu/layout.wgsl", include_str!("layout.wgsl")),
    ("spatial.wgsl", include_str!("../spatial.wgsl")),
    (
        "dynamics/state.wgsl",
        include_str!("../dynamics/state.wgsl"),
    ),
    (
        "dynamics/kinematics.wgsl",
        include_str!("../dynamics/kinematics.wgsl"),
    ),
    (
        "dynamics/actuation.wgsl",
        include_str!("../dynamics/actuation.wgsl"),
    ),
    (
        "dynamics/contact.wgsl",
        include_str!("../dynamics/contact.wgsl"),
    ),
    ("dynamics/aba.wgsl", include_str!("../dynamics/aba.wgsl")),
    (
        "dynamics/integrate.wgsl",
        include_str!("../dynamics/integrate.wgsl"),
    ),
    ("dynamics/step.wgsl", include_str!("../dynamics/step.wgsl")),
    ("task/rollout.wgsl", include_str!("../task/rollout.wgsl")),
    ("gpu/probe.wgsl", include_str!("probe.wgsl")),
];

/// Invocations per workgroup (one invocation per candidate).
pub const WORKGROUP_SIZE: u32 = 64;

/// The entry points of the assembled module.
pub const ROLLOUT_ENTRY: &str = "rollout";
pub const PROBE_ENTRY: &str = "probe_stages";
pub const SPATIAL_PROBE_ENTRY: &str = "probe_spatial";

/// The pipeline-overridable constant that compiles the trace writing into `rollout` (true only in
/// the traced pipeline).
pub const TRACE_CONSTANT: &str = "TRACE";

/// Floats per case of `probe_spatial`'s input and output (see `src/gpu/probe.wgsl`).
pub const SPATIAL_IN_FLOATS: usize = 72;
pub const SPATIAL_OUT_FLOATS: usize = 231;

/// The WGSL module for a model of these sizes.
pub fn assemble(sizes: &ShaderSizes) -> String {
    let nbox_slots = (sizes.ngeom - 1).max(1);
    let mut src = format!(
        "// Assembled by src/gpu/shaders.rs.\n\
         const NBODY: u32 = {}u;\n\
         const NQ: u32 = {}u;\n\
         const NSPHERE: u32 = {}u;\n\
         const NGEOM: u32 = {}u;\n\
         const NBOX_SLOTS: u32 = {}u;\n\
         const NKERNEL: u32 = {}u;\n\
         const NPARAM: u32 = {}u;\n\
         const NPAIR: u32 = {}u;\n\
         const WORKGROUP_SIZE: u32 = {}u;\n\
         const SPATIAL_IN_FLOATS: u32 = {}u;\n\
         const SPATIAL_OUT_FLOATS: u32 = {}u;\n\
         const SCRATCH_VEC4: u32 = {}u;\n",
        sizes.nbody,
        sizes.nq,
        sizes.nsphere,
        sizes.ngeom,
        nbox_slots,
        sizes.nkernel,
        sizes.nparam,
        sizes.npair(),
        WORKGROUP_SIZE,
        SPATIAL_IN_FLOATS,
        SPATIAL_OUT_FLOATS,
        crate::gpu::buffers::SCRATCH_VEC4_PER_BODY,
    );
    for (name, text) in SOURCES {
        src.push_str(&format!("\n// ---- src/{name} ----\n"));
        src.push_str(text);
        if name == "spatial.wgsl" {
            src.push_str(&spatial_solve_wgsl());
        }
    }
    src
}

/// WGSL `spatial_solve`: src/spatial/algebra.rs `solve_lanes` (Cholesky of the dense 6x6, then
/// forward and back substitution) with its loops unrolled, in the same order of operations, each
/// entry a `let` (`l_i_j` the factor, `y_i` and `x_i` the substitutions).
fn spatial_solve_wgsl() -> String {
    // The dense entry (i, j), i >= j, of [[a, b], [b^T, c]] (WGSL matrices index [column][row]).
    let dense = |i: usize, j: usize| match (i < 3, j < 3) {
        (true, _) => format!("m.a[{j}][{i}]"),
        (false, true) => format!("m.b[{}][{j}]", i - 3),
        (false, false) => format!("m.c[{j}][{i}]", i = i - 3, j = j - 3),
    };
    let mut w = String::from(
        "fn spatial_solve(m: SpatialMat, f: Force) -> SolveResult {\n    var ok = true;\n",
    );
    for j in 0..6 {
        let mut d = dense(j, j);
        for k in 0..j {
            d = format!("{d} - l_{j}_{k} * l_{j}_{k}");
        }
        w.push_str(&format!(
            "    let d_{j} = {d};\n    ok = ok && d_{j} > 0.0;\n    let l_{j}_{j} = sqrt(d_{j});\n"
        ));
        for i in j + 1..6 {
            let mut s = dense(i, j);
            for k in 0..j {
                s = format!("{s} - l_{i}_{k} * l_{j}_{k}");
            }
            w.push_str(&format!("    let l_{i}_{j} = ({s}) / l_{j}_{j};\n"));
        }
    }
    let b = [
        "f.ang.x", "f.ang.y", "f.ang.z", "f.lin.x", "f.lin.y", "f.lin.z",
    ];
    for i in 0..6 {
        let mut s = b[i].to_string();
        for k in 0..i {
            s = format!("{s} - l_{i}_{k} * y_{k}");
        }
        w.push_str(&format!("    let y_{i} = ({s}) / l_{i}_{i};\n"));
    }
    for i in (0..6).rev() {
        let mut s = format!("y_{i}");
        for k in i + 1..6 {
            s = format!("{s} - l_{k}_{i} * x_{k}");
        }
        w.push_str(&format!("    let x_{i} = ({s}) / l_{i}_{i};\n"));
    }
    w.push_str(
        "    if !ok {\n        return SolveResult(motion_zero(), false);\n    }\n    \
         return SolveResult(Motion(vec3<f32>(x_0, x_1, x_2), vec3<f32>(x_3, x_4, x_5)), true);\n}\n",
    );
    w
}
