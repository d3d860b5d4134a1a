//! Stage 4: penalty contact between collision spheres and the terrain.
//!
//! Normal: a spring-damper on the penetration depth that only pushes,
//! `f_n = max(0, k d - c v_n)`. Tangential: a stiction spring from an anchor set where the contact
//! began, `f_t = -k_t (p - a)_t - c_t v_t`, limited by Coulomb's cone `|f_t| <= mu f_n`; when the
//! limit is hit the contact slides and the anchor is dragged along so that `k_t |p - a| = mu f_n`.
//! A resting foot therefore does not creep, and a pushed one slides.

use crate::dynamics::config::{SimConfig, TerrainBox};
use crate::dynamics::state::{Data, State};
use crate::model::Model;
use crate::spatial::{Force, Mat3Ext, Real, Vec3};

/// Closest-surface query of a sphere centre against one terrain geometry.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit<T: Real> {
    /// Outward surface normal (world).
    pub normal: Vec3<T>,
    /// Signed distance from the centre to the surface (negative inside).
    pub distance: T,
}

/// The ground plane z = 0.
#[inline(always)]
pub fn ground_hit<T: Real>(p: Vec3<T>) -> SurfaceHit<T> {
    SurfaceHit {
        normal: Vec3::new(T::zero(), T::zero(), T::one()),
        distance: p.z,
    }
}

/// An axis-aligned box: the closest point outside, or the nearest face inside.
#[inline(always)]
pub fn box_hit<T: Real>(b: &TerrainBox<T>, p: Vec3<T>) -> SurfaceHit<T> {
    let l = p - b.center;
    let h = b.half_extents;
    let clamped = Vec3::new(
        l.x.max(-h.x).min(h.x),
        l.y.max(-h.y).min(h.y),
        l.z.max(-h.z).min(h.z),
    );
    let d = l - clamped;
    let dist = d.norm();
    if dist > T::of(1e-9) {
        return SurfaceHit {
            normal: d.scale(T::one() / dist),
            distance: dist,
        };
    }
    // Inside: leave through the nearest face.
    let gaps = [h.x - l.x.abs(), h.y - l.y.abs(), h.z - l.z.abs()];
    let mut k = 0;
    for a in 1..3 {
        if gaps[a] < gaps[k] {
            k = a;
        }
    }
    let comps = [l.x, l.y, l.z];
    let s = if comps[k] < T::zero() {
        -T::one()
    } else {
        T::one()
    };
    let mut n = [T::zero(); 3];
    n[k] = s;
    SurfaceHit {
        normal: Vec3::new(n[0], n[1], n[2]),
        distance: -gaps[k],
    }
}

/// Stage `fwd_contact`: contact forces of every (sphere, geometry) pair, accumulated as body-frame
/// external forces; updates the stiction anchors in `state`.
pub fn fwd_contact<T: Real>(
    model: &Model<T>,
    cfg: &SimConfig<T>,
    state: &mut State<T>,
    data: &mut Data<T>,
) {
    for f in data.body_ext_force.iter_mut() {
        *f = Force::zero();
    }
    data.total_normal_force = T::zero();
    let ngeom = cfg.terrain.ngeom();
    let p = &cfg.contact;
    for (s, sphere) in model.spheres.iter().enumerate() {
        let x = data.x_world_from_body[sphere.body];
        let centre = x.point(sphere.center);
        for g in 0..ngeom {
            let slot = s * ngeom + g;
            let hit = if g == 0 {
                if !cfg.terrain.ground {
                    data.contact_depth[slot] = T::zero();
                    data.contact_force[slot] = Vec3::zeros();
                    state.anchors[slot].active = false;
                    continue;
                }
                ground_hit(centre)
            } else {
                box_hit(&cfg.terrain.boxes[g - 1], centre)
            };
            let depth = sphere.radius - hit.distance;
            data.contact_depth[slot] = depth;
            if depth <= T::zero() {
                data.contact_force[slot] = Vec3::zeros();
                state.anchors[slot].active = false;
                continue;
            }
            let n = hit.normal;
            // Contact point on the terrain surface.
            let point = centre - n.scale(hit.distance);
            // Velocity of the body's material point there: v_o + omega x (p - o), in the world.
            let v = data.body_vel[sphere.body];
            let omega_w = x.rot.mul_vec(v.ang);
            let vel = x.rot.mul_vec(v.lin) + omega_w.cross(&(point - x.pos));
            let vn = vel.dot(&n);
            let fn_mag = (p.stiffness * depth - p.damping * vn).max(T::zero());
            let anchor = &mut state.anchors[slot];
            if !anchor.active {
                anchor.active = true;
                anchor.point = point;
            }
            let delta = point - anchor.point;
            let delta_t = delta - n.scale(delta.dot(&n));
            let vel_t = vel - n.scale(vn);
            let mut ft =
                -(delta_t.scale(p.tangential_stiffness) + vel_t.scale(p.tangential_damping));
            let ft_norm = ft.norm();
            let limit = p.friction * fn_mag;
            if ft_norm > limit {
                // Sliding: Coulomb force against the motion, anchor dragged to the cone's edge.
                ft = if ft_norm > T::zero() {
                    ft.scale(limit / ft_norm)
                } else {
                    Vec3::zeros()
                };
                anchor.point = point + ft.scale(T::one() / p.tangential_stiffness);
            }
            let f = n.scale(fn_mag) + ft;
            data.contact_force[slot] = f;
            data.total_normal_force += fn_mag;
            // World force at a world point -> spatial force in the body frame.
            let f_body = x.rot.tr_mul_vec(f);
            let p_body = x.rot.tr_mul_vec(point - x.pos);
            data.body_ext_force[sphere.body] += Force::at_point(f_body, p_body);
        }
    }
}
