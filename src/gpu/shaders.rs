//! The one place that loads the WGSL: the files in `shaders/`, embedded at compile time and
//! assembled in order behind the constants that size the model's arrays.

use crate::gpu::layout::ShaderSizes;

/// The shader files, in the order they are concatenated.
pub const SOURCES: [(&str, &str); 4] = [
    ("types.wgsl", include_str!("../../shaders/types.wgsl")),
    ("spatial.wgsl", include_str!("../../shaders/spatial.wgsl")),
    ("dynamics.wgsl", include_str!("../../shaders/dynamics.wgsl")),
    ("rollout.wgsl", include_str!("../../shaders/rollout.wgsl")),
];

/// Invocations per workgroup (one invocation per candidate).
pub const WORKGROUP_SIZE: u32 = 64;

/// The entry points of the assembled module.
pub const ROLLOUT_ENTRY: &str = "rollout";
pub const PROBE_ENTRY: &str = "probe_stages";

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
         const WORKGROUP_SIZE: u32 = {}u;\n",
        sizes.nbody,
        sizes.nq,
        sizes.nsphere,
        sizes.ngeom,
        nbox_slots,
        sizes.nkernel,
        sizes.nparam,
        sizes.npair(),
        WORKGROUP_SIZE,
    );
    for (name, text) in SOURCES {
        src.push_str(&format!("\n// ---- shaders/{name} ----\n"));
        src.push_str(text);
    }
    src
}
