//! Stage 4: penalty contact between collision spheres and the terrain.
//!
//! Normal: a spring-damper on the penetration depth that only pushes,
//! `f_n = max(0, k d - c v_n)`. Tangential: a stiction spring from an anchor set where the contact
//! began, `f_t = -k_t (p - a)_t - c_t v_t`, limited by Coulomb's cone `|f_t| <= mu f_n`; when the
//! limit is hit the contact slides and the anchor is dragged along so that `k_t |p - a| = mu f_n`.
//! A resting foot therefore does not creep, and a pushed one slides.

use crate::dynamics::config::{SimConfig, TerrainBox};
use crate::dynamics::state::{Data, State};
use crate::dynamics::world::World;
use crate::model::Model;
use crate::spatial::{Force, Lane, Mat3Ext, Vec3, Vec3Ext, norm, select_vec, splat_vec};

/// Closest-surface query of a sphere centre against one terrain geometry.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit<T: Lane> {
    /// Outward surface normal (world).
    pub normal: Vec3<T>,
    /// Signed distance from the centre to the surface (negative inside).
    pub distance: T,
}

/// The ground plane z = 0.
#[inline(always)]
pub fn ground_hit<L: Lane>(p: Vec3<L>) -> SurfaceHit<L> {
    SurfaceHit {
        normal: Vec3::new(L::zero(), L::zero(), L::one()),
        distance: p.z,
    }
}

/// An axis-aligned box: the closest point outside, or the nearest face inside.
#[inline(always)]
pub fn box_hit<L: Lane>(b: &TerrainBox<L::Elem>, p: Vec3<L>) -> SurfaceHit<L> {
    let l = p - splat_vec(b.center);
    let h = splat_vec::<L>(b.half_extents);
    let clamped = Vec3::new(
        l.x.vmax(-h.x).vmin(h.x),
        l.y.vmax(-h.y).vmin(h.y),
        l.z.vmax(-h.z).vmin(h.z),
    );
    let d = l - clamped;
    let dist = norm(&d);
    let outside = dist.vgt(L::of(1e-9));
    let outside_hit = SurfaceHit {
        normal: d * (L::one() / dist),
        distance: dist,
    };
    if L::all(outside) {
        return outside_hit;
    }
    // Inside: leave through the nearest face (the first of equal gaps), k = argmin of the gaps.
    let gaps = [h.x - l.x.vabs(), h.y - l.y.vabs(), h.z - l.z.vabs()];
    let k1 = gaps[1].vlt(gaps[0]);
    let gap01 = L::select(k1, gaps[1], gaps[0]);
    let comp01 = L::select(k1, l.y, l.x);
    let k2 = gaps[2].vlt(gap01);
    let gap = L::select(k2, gaps[2], gap01);
    let comp = L::select(k2, l.z, comp01);
    let s = L::select(comp.vlt(L::zero()), -L::one(), L::one());
    let z = L::zero();
    let inside_normal = Vec3::new(
        L::select(!k1 & !k2, s, z),
        L::select(k1 & !k2, s, z),
        L::select(k2, s, z),
    );
    SurfaceHit {
        normal: select_vec(outside, outside_hit.normal, inside_normal),
        distance: L::select(outside, dist, -gap),
    }
}

/// Stage `fwd_contact`: contact forces of every (sphere, geometry) pair, accumulated as body-frame
/// external forces, with the world's normal spring and friction (the tangential spring is the
/// settings'); updates the stiction anchors in `state`. Lanes that do not touch get zero
/// force; a pair no lane touches is skipped.
#[inline(always)]
pub fn fwd_contact<L: Lane>(
    model: &Model<L::Elem>,
    cfg: &SimConfig<L::Elem>,
    world: &World<L>,
    state: &mut State<L>,
    data: &mut Data<L>,
) {
    for f in data.body_ext_force.iter_mut() {
        *f = Force::zero();
    }
    data.total_normal_force = L::zero();
    let ngeom = cfg.terrain.ngeom();
    let p = &cfg.contact;
    let (stiffness, damping) = (world.contact_stiffness, world.contact_damping);
    let friction = world.friction;
    let (k_t, c_t) = (
        L::splat(p.tangential_stiffness),
        L::splat(p.tangential_damping),
    );
    let zero = L::zero();
    for (s, sphere) in model.spheres.iter().enumerate() {
        let x = data.x_world_from_body[sphere.body];
        let centre = x.point(splat_vec(sphere.center));
        for g in 0..ngeom {
            let slot = s * ngeom + g;
            let hit = if g == 0 {
                if !cfg.terrain.ground {
                    data.contact_depth[slot] = zero;
                    data.contact_force[slot] = Vec3::zeros();
                    state.anchors[slot].active = L::mask(false);
                    continue;
                }
                ground_hit(centre)
            } else {
                box_hit(&cfg.terrain.boxes[g - 1], centre)
            };
            let depth = L::splat(sphere.radius) - hit.distance;
            data.contact_depth[slot] = depth;
            let touching = depth.vgt(zero);
            if !L::any(touching) {
                data.contact_force[slot] = Vec3::zeros();
                state.anchors[slot].active = L::mask(false);
                continue;
            }
            let n = hit.normal;
            // Contact point on the terrain surface.
            let point = centre - n * hit.distance;
            // Velocity of the body's material point there: v_o + omega x (p - o), in the world.
            let v = data.body_vel[sphere.body];
            let omega_w = x.rot.mul_vec(v.ang);
            let vel = x.rot.mul_vec(v.lin) + omega_w.vcross(&(point - x.pos));
            let vn = vel.dot(&n);
            let fn_mag = (stiffness * depth - damping * vn).vmax(zero);
            let anchor = &mut state.anchors[slot];
            // A contact that begins anchors where it touches.
            let anchor_point = select_vec(anchor.active, anchor.point, point);
            let delta = point - anchor_point;
            let delta_t = delta - n * delta.dot(&n);
            let vel_t = vel - n * vn;
            let stuck = -(delta_t * k_t + vel_t * c_t);
            let ft_norm = norm(&stuck);
            let limit = friction * fn_mag;
            let sliding = ft_norm.vgt(limit);
            // Sliding: Coulomb force against the motion, anchor dragged to the cone's edge.
            let coulomb = select_vec(ft_norm.vgt(zero), stuck * (limit / ft_norm), Vec3::zeros());
            let ft = select_vec(sliding, coulomb, stuck);
            let dragged = select_vec(sliding, point + ft * (L::one() / k_t), anchor_point);
            anchor.point = select_vec(touching, dragged, anchor.point);
            anchor.active = touching;
            let f = select_vec(touching, n * fn_mag + ft, Vec3::zeros());
            data.contact_force[slot] = f;
            data.total_normal_force += L::select(touching, fn_mag, zero);
            // World force at a world point -> spatial force in the body frame.
            let f_body = x.rot.tr_mul_vec(f);
            let p_body = x.rot.tr_mul_vec(point - x.pos);
            let wrench = Force::at_point(f_body, p_body);
            let e = &mut data.body_ext_force[sphere.body];
            *e += Force {
                ang: select_vec(touching, wrench.ang, Vec3::zeros()),
                lin: select_vec(touching, wrench.lin, Vec3::zeros()),
            };
        }
    }
}
