//! Gaussian-kernel policies (method.md) and the maps from a CMA-ES parameter vector to the joints.
//!
//! Per joint j: `f_j(t) = sum_i w_ij phi_i(t) / sum_i phi_i(t)`,
//! `phi_i(t) = exp(-(t - mu_i)^2 / (2 sigma^2))`, centres `mu_i` evenly spaced over [0, T].

use serde::{Deserialize, Serialize};

use crate::model::MirrorPair;

/// The kernel layout shared by every joint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KernelPolicy {
    /// Number of kernels M.
    pub kernels: usize,
    /// Kernel width sigma in s.
    pub sigma: f64,
    /// Horizon T in s.
    pub horizon: f64,
}

impl Default for KernelPolicy {
    /// The paper's values: 16 kernels, sigma 0.1 s, T = 3 s.
    fn default() -> Self {
        Self {
            kernels: 16,
            sigma: 0.1,
            horizon: 3.0,
        }
    }
}

impl KernelPolicy {
    /// Kernel centres `mu_i = i T / (M - 1)`.
    pub fn centres(&self) -> Vec<f64> {
        let m = self.kernels;
        (0..m)
            .map(|i| {
                if m == 1 {
                    0.0
                } else {
                    self.horizon * i as f64 / (m - 1) as f64
                }
            })
            .collect()
    }

    /// Normalised basis `phi_i(t) / sum_k phi_k(t)` at time `t`.
    pub fn basis(&self, t: f64) -> Vec<f64> {
        let phi: Vec<f64> = self
            .centres()
            .iter()
            .map(|mu| (-(t - mu).powi(2) / (2.0 * self.sigma * self.sigma)).exp())
            .collect();
        let sum: f64 = phi.iter().sum();
        phi.iter().map(|p| p / sum).collect()
    }

    /// The normalised basis at every control step `k dt`, k = 0..steps, row-major `[steps][M]`.
    pub fn basis_table(&self, dt: f64, steps: usize) -> Vec<f32> {
        (0..steps)
            .flat_map(|k| self.basis(k as f64 * dt).into_iter().map(|v| v as f32))
            .collect()
    }

    /// `f(t)` for one joint's weights.
    pub fn eval(&self, weights: &[f64], t: f64) -> f64 {
        self.basis(t).iter().zip(weights).map(|(b, w)| b * w).sum()
    }
}

/// How the CMA-ES parameters map onto the joints' kernel weights.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MapKind {
    /// Every joint has its own policy (12 x M parameters on a quadruped).
    Independent,
    /// Left and right legs share the policy of each front/hind joint (6 x M on a quadruped), as
    /// the robot description's mirror table pairs them: the right joint takes its partner's
    /// values, with a sign flip where the table says so (HyQ2Max's frames are mirrored already;
    /// ANYmal's and Solo12's HAA flip).
    MirrorLeftRight,
}

/// The map for a concrete model: which policy drives each joint, and with which sign.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ParamMap {
    pub kind: MapKind,
    pub kernels: usize,
    /// Policy index of each joint. `[nq]`
    pub policy_of_joint: Vec<usize>,
    /// Sign each joint takes its policy with (a right joint that mirrors its left partner with a
    /// sign flip: -1). `[nq]`; left out (older runs): every joint +1.
    #[serde(default, skip_serializing_if = "all_positive")]
    pub sign_of_joint: Vec<f64>,
    /// Number of distinct policies.
    pub npolicies: usize,
}

/// A mirrored map asked of a robot whose description does not pair every joint.
#[derive(Debug, thiserror::Error)]
#[error(
    "a mirrored map (policy.map or search.start_map = \"mirror-left-right\") needs every joint \
     paired with its mirror partner, and the robot's description pairs none (give it a [mirror] table: left joint = right joint, \
     \"-NAME\" for a sign flip) or use map = \"independent\""
)]
pub struct NoMirrorPairs;

/// Maps are equal when they drive every joint alike (signs left out are +1).
impl PartialEq for ParamMap {
    fn eq(&self, other: &Self) -> bool {
        self.kind == other.kind
            && self.kernels == other.kernels
            && self.policy_of_joint == other.policy_of_joint
            && self.npolicies == other.npolicies
            && (0..self.policy_of_joint.len()).all(|j| self.sign(j) == other.sign(j))
    }
}

/// Whether every sign is +1 (then the map is stored without them, as before signs existed).
fn all_positive(signs: &[f64]) -> bool {
    signs.iter().all(|&s| s == 1.0)
}

impl ParamMap {
    /// Builds the map for `nq` joints: `MirrorLeftRight` gives each of the robot description's
    /// pairs one policy (the right joint takes it with the pair's sign), `Independent` one
    /// policy per joint. Policies are numbered in the order of their first joint.
    pub fn new(
        kind: MapKind,
        pairs: &[MirrorPair],
        nq: usize,
        kernels: usize,
    ) -> Result<Self, NoMirrorPairs> {
        if kind == MapKind::MirrorLeftRight && pairs.is_empty() && nq > 0 {
            return Err(NoMirrorPairs);
        }
        let mut policy_of_joint = vec![usize::MAX; nq];
        let mut sign_of_joint = vec![1.0; nq];
        let mut npolicies = 0;
        for j in 0..nq {
            if policy_of_joint[j] != usize::MAX {
                continue;
            }
            policy_of_joint[j] = npolicies;
            let partner = pairs
                .iter()
                .filter(|_| kind == MapKind::MirrorLeftRight)
                .find_map(|p| {
                    (p.left == j)
                        .then_some((p.right, p.sign))
                        .or((p.right == j).then_some((p.left, p.sign)))
                });
            if let Some((k, sign)) = partner
                && policy_of_joint[k] == usize::MAX
            {
                policy_of_joint[k] = npolicies;
                sign_of_joint[k] = sign;
            }
            npolicies += 1;
        }
        Ok(Self {
            kind,
            kernels,
            policy_of_joint,
            sign_of_joint,
            npolicies,
        })
    }

    /// The sign of joint `j` (+1 where the map records none).
    pub fn sign(&self, j: usize) -> f64 {
        self.sign_of_joint.get(j).copied().unwrap_or(1.0)
    }

    /// Length of the parameter vector.
    pub fn nparams(&self) -> usize {
        self.npolicies * self.kernels
    }

    /// Per-joint kernel weights `[nq][M]` from a parameter vector (times each joint's sign).
    pub fn joint_weights(&self, params: &[f64]) -> Vec<Vec<f64>> {
        self.policy_of_joint
            .iter()
            .enumerate()
            .map(|(j, &p)| {
                let sign = self.sign(j);
                params[p * self.kernels..(p + 1) * self.kernels]
                    .iter()
                    .map(|w| sign * w)
                    .collect()
            })
            .collect()
    }

    /// The parameter vector that holds the pose `q0` (every weight of joint j = q0_j, through its
    /// sign; where partners disagree, the later joint's).
    pub fn holding(&self, q0: &[f64]) -> Vec<f64> {
        let mut params = vec![0.0; self.nparams()];
        for (j, &p) in self.policy_of_joint.iter().enumerate() {
            for i in 0..self.kernels {
                params[p * self.kernels + i] = self.sign(j) * q0[j];
            }
        }
        params
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_normalised_and_peaks_at_its_centre() {
        let p = KernelPolicy::default();
        let c = p.centres();
        assert_eq!(c.len(), 16);
        assert!((c[1] - 0.2).abs() < 1e-12 && (c[15] - 3.0).abs() < 1e-12);
        for t in [0.0, 0.1, 1.234, 3.0] {
            let b = p.basis(t);
            assert!((b.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
        // At a centre, phi = 1 there and exp(-0.04 / 0.02) = exp(-2) at the neighbours.
        let b = p.basis(1.0);
        let e2 = (-2.0f64).exp();
        let e8 = (-8.0f64).exp();
        let sum = 1.0 + 2.0 * e2 + 2.0 * e8 + 2.0 * (-18.0f64).exp() + 2.0 * (-32.0f64).exp();
        assert!((b[5] - 1.0 / sum).abs() < 1e-9, "{}", b[5]);
    }

    #[test]
    fn constant_weights_hold_a_constant() {
        let p = KernelPolicy::default();
        for t in [0.0, 0.77, 2.5] {
            assert!((p.eval(&[0.63; 16], t) - 0.63).abs() < 1e-12);
        }
    }

    #[test]
    fn mirror_map_shares_left_and_right() {
        // HyQ2Max's joint order: lf, rf, lh, rh x haa, hfe, kfe; right HAA flipped.
        let pairs: Vec<MirrorPair> = [(0, 3), (1, 4), (2, 5), (6, 9), (7, 10), (8, 11)]
            .iter()
            .map(|&(left, right)| MirrorPair {
                left,
                right,
                sign: if left % 3 == 0 { -1.0 } else { 1.0 },
            })
            .collect();
        let m = ParamMap::new(MapKind::MirrorLeftRight, &pairs, 12, 2).unwrap();
        assert_eq!(m.nparams(), 12);
        assert_eq!(m.policy_of_joint, vec![0, 1, 2, 0, 1, 2, 3, 4, 5, 3, 4, 5]);
        let params: Vec<f64> = (0..12).map(|i| i as f64).collect();
        let w = m.joint_weights(&params);
        assert_eq!(w[0], vec![0.0, 1.0]);
        assert_eq!(w[3], vec![-0.0, -1.0]);
        assert_eq!(w[4], w[1]);
        // Holding a mirrored pose gives the same weights on both sides, through the sign.
        let pose = [
            0.1, 0.6, -1.3, -0.1, 0.6, -1.3, 0.2, -0.6, 1.3, -0.2, -0.6, 1.3,
        ];
        let held = m.joint_weights(&m.holding(&pose));
        for (j, q) in pose.iter().enumerate() {
            assert_eq!(held[j], vec![*q; 2], "joint {j}");
        }
        let i = ParamMap::new(MapKind::Independent, &pairs, 12, 16).unwrap();
        assert_eq!(i.nparams(), 192);
        assert!(ParamMap::new(MapKind::MirrorLeftRight, &[], 12, 16).is_err());
    }
}
