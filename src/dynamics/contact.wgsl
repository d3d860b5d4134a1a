// Stage fwd_contact (src/dynamics/contact.rs), one body at a time.

// Closest-surface query of a sphere centre against one terrain geometry.
struct SurfaceHit {
    normal: vec3<f32>,
    distance: f32,
}

// An axis-aligned box: the closest point outside, or the nearest face inside (the first of equal
// gaps), both computed and one selected, as the CPU's lanes do.
fn box_hit(b: TerrainBox, p: vec3<f32>) -> SurfaceHit {
    let l = p - b.center;
    let h = b.half_extents;
    let clamped = min(max(l, -h), h);
    let d = l - clamped;
    let dist = length(d);
    let outside = dist > 1e-9;
    // Inside: k = argmin of the gaps (no dynamic indexing: see spatial_solve's note).
    let gaps = h - abs(l);
    let k1 = gaps.y < gaps.x;
    let gap01 = select(gaps.x, gaps.y, k1);
    let comp01 = select(l.x, l.y, k1);
    let k2 = gaps.z < gap01;
    let gap = select(gap01, gaps.z, k2);
    let comp = select(comp01, l.z, k2);
    let s = select(1.0, -1.0, comp < 0.0);
    let inside_normal = vec3<f32>(
        select(0.0, s, !k1 && !k2),
        select(0.0, s, k1 && !k2),
        select(0.0, s, k2),
    );
    return SurfaceHit(select(inside_normal, d * (1.0 / dist), outside), select(-gap, dist, outside));
}

// Stage fwd_contact, body i (world pose x, twist v): penalty normal force f_n = max(0, k d - c v_n),
// stiction spring f_t = -k_t (p - a)_t - c_t v_t limited by |f_t| <= mu f_n (anchor dragged when
// sliding), of each of its spheres against each geometry; returns their sum as a body-frame force.
fn fwd_contact_body(i: u32, x: Transform, v: Motion) -> Force {
    var ext = force_zero();
    let first = select(model.bodies[max(i, 1u) - 1u].sphere_end, 0u, i == 0u);
    for (var s = first; s < model.bodies[i].sphere_end; s++) {
        let sphere = model.spheres[s];
        let centre = transform_point(x, sphere.center);
        for (var g = 0u; g < NGEOM; g++) {
            let slot = pair_slot(sphere.index * NGEOM + g);
            var hit: SurfaceHit;
            if g == 0u {
                if params.ground == 0u {
                    contacts[slot] = vec4<f32>(0.0);
                    anchors[slot].is_active = 0u;
                    continue;
                }
                hit = SurfaceHit(vec3<f32>(0.0, 0.0, 1.0), centre.z);
            } else {
                hit = box_hit(model.boxes[g - 1u], centre);
            }
            let depth = sphere.radius - hit.distance;
            if depth <= 0.0 {
                contacts[slot] = vec4<f32>(0.0, 0.0, 0.0, depth);
                anchors[slot].is_active = 0u;
                continue;
            }
            let n = hit.normal;
            let point = centre - n * hit.distance;
            // Velocity of the body's material point there, in the world.
            let omega_w = x.rot * v.ang;
            let vel = x.rot * v.lin + cross(omega_w, point - x.pos);
            let vn = dot(vel, n);
            let fn_mag = max(world.contact_stiffness * depth - world.contact_damping * vn, 0.0);
            // A contact that begins anchors where it touches.
            let held = anchors[slot];
            let anchor = select(point, held.point, held.is_active != 0u);
            let delta = point - anchor;
            let delta_t = delta - n * dot(delta, n);
            let vel_t = vel - n * vn;
            let stuck = -(delta_t * params.tangential_stiffness + vel_t * params.tangential_damping);
            let ft_norm = length(stuck);
            let limit = world.friction * fn_mag;
            let sliding = ft_norm > limit;
            // Sliding: Coulomb force against the motion, anchor dragged to the cone's edge.
            let coulomb = select(vec3<f32>(0.0), stuck * (limit / ft_norm), ft_norm > 0.0);
            let ft = select(stuck, coulomb, sliding);
            anchors[slot] = Anchor(select(anchor, point + ft * (1.0 / params.tangential_stiffness), sliding), 1u);
            let f = n * fn_mag + ft;
            contacts[slot] = vec4<f32>(f, depth);
            total_normal_force += fn_mag;
            let rt = transpose(x.rot);
            ext = force_add(ext, force_at_point(rt * f, rt * (point - x.pos)));
        }
    }
    return ext;
}
