// Test entry points (src/gpu/probe.rs): `probe_stages` runs the stages once on given states, for
// the parity tests against the CPU stages.

// Stage outputs of `probe_stages`, [population][PROBE_FLOATS].
@group(0) @binding(8) var<storage, read_write> probe: array<f32>;

// Per candidate: world pose of every body (rotation row-major, then translation), contact force
// and depth of every pair, base acceleration [angular; linear], qdd, tau.
const PROBE_FLOATS: u32 = NBODY * 12u + NPAIR * 4u + 6u + 2u * NQ;

@compute @workgroup_size(WORKGROUP_SIZE)
fn probe_stages(@builtin(global_invocation_id) gid: vec3<u32>) {
    let r = gid.x;
    if r >= params.population {
        return;
    }
    load_state(r);
    eval_policy(r, params.first_step);
    fwd_position();
    fwd_velocity();
    fwd_actuation();
    fwd_contact();
    let ok = fwd_acceleration();
    store_state(r);
    var o = r * PROBE_FLOATS;
    for (var i = 0u; i < NBODY; i++) {
        let x = x_world_from_body[i];
        for (var row = 0u; row < 3u; row++) {
            for (var col = 0u; col < 3u; col++) {
                probe[o] = x.rot[col][row];
                o++;
            }
        }
        for (var c = 0u; c < 3u; c++) {
            probe[o] = x.pos[c];
            o++;
        }
    }
    for (var p = 0u; p < NPAIR; p++) {
        for (var c = 0u; c < 3u; c++) {
            probe[o] = contact_force[p][c];
            o++;
        }
        probe[o] = contact_depth[p];
        o++;
    }
    var acc6 = array<f32, 6>(base_acc.ang.x, base_acc.ang.y, base_acc.ang.z, base_acc.lin.x, base_acc.lin.y, base_acc.lin.z);
    for (var c = 0u; c < 6u; c++) {
        probe[o] = select(0.0, acc6[c], ok);
        o++;
    }
    for (var j = 0u; j < NQ; j++) {
        probe[o] = qdd[j];
        o++;
    }
    for (var j = 0u; j < NQ; j++) {
        probe[o] = tau[j];
        o++;
    }
}
