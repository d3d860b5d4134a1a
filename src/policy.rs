//! Gaussian-kernel policies (method.md) and the maps from a CMA-ES parameter vector to the joints.
//!
//! Per joint j: `f_j(t) = sum_i w_ij phi_i(t) / sum_i phi_i(t)`,
//! `phi_i(t) = exp(-(t - mu_i)^2 / (2 sigma^2))`, centres `mu_i` evenly spaced over [0, T].

use serde::{Deserialize, Serialize};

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
    /// Left and right legs share the policy of each front/hind joint (6 x M on a quadruped); the
    /// right leg takes the left leg's values as they are (the HyQ2Max frames are mirrored already).
    MirrorLeftRight,
}

/// The map for a concrete model: which policy drives each joint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamMap {
    pub kind: MapKind,
    pub kernels: usize,
    /// Policy index of each joint. `[nq]`
    pub policy_of_joint: Vec<usize>,
    /// Number of distinct policies.
    pub npolicies: usize,
}

impl ParamMap {
    /// Builds the map from joint names. `MirrorLeftRight` pairs `l*`/`r*` leg prefixes
    /// (`lf`/`rf`, `lh`/`rh`, case-insensitive); a joint without a partner keeps its own policy.
    pub fn new(kind: MapKind, joint_names: &[String], kernels: usize) -> Self {
        let mut policy_of_joint = vec![usize::MAX; joint_names.len()];
        let mut npolicies = 0;
        for (j, name) in joint_names.iter().enumerate() {
            if policy_of_joint[j] != usize::MAX {
                continue;
            }
            policy_of_joint[j] = npolicies;
            let partner = (kind == MapKind::MirrorLeftRight)
                .then(|| mirror_name(name))
                .flatten()
                .and_then(|p| joint_names.iter().position(|n| n.to_lowercase() == p));
            if let Some(k) = partner
                && policy_of_joint[k] == usize::MAX
            {
                policy_of_joint[k] = npolicies;
            }
            npolicies += 1;
        }
        Self {
            kind,
            kernels,
            policy_of_joint,
            npolicies,
        }
    }

    /// Length of the parameter vector.
    pub fn nparams(&self) -> usize {
        self.npolicies * self.kernels
    }

    /// Per-joint kernel weights `[nq][M]` from a parameter vector.
    pub fn joint_weights(&self, params: &[f64]) -> Vec<Vec<f64>> {
        self.policy_of_joint
            .iter()
            .map(|&p| params[p * self.kernels..(p + 1) * self.kernels].to_vec())
            .collect()
    }

    /// The parameter vector that holds the pose `q0` (every weight of joint j = q0_j).
    pub fn holding(&self, q0: &[f64]) -> Vec<f64> {
        let mut params = vec![0.0; self.nparams()];
        for (j, &p) in self.policy_of_joint.iter().enumerate() {
            for i in 0..self.kernels {
                params[p * self.kernels + i] = q0[j];
            }
        }
        params
    }
}

/// `lf_x` -> `rf_x`, `rh_x` -> `lh_x` (lower case); `None` for names without a leg prefix.
fn mirror_name(name: &str) -> Option<String> {
    let n = name.to_lowercase();
    let swapped = if let Some(rest) = n.strip_prefix('l') {
        format!("r{rest}")
    } else if let Some(rest) = n.strip_prefix('r') {
        format!("l{rest}")
    } else {
        return None;
    };
    let leg = &n[..2.min(n.len())];
    matches!(leg, "lf" | "rf" | "lh" | "rh").then_some(swapped)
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
        let names: Vec<String> = ["lf", "rf", "lh", "rh"]
            .iter()
            .flat_map(|l| ["haa", "hfe", "kfe"].map(|j| format!("{l}_{j}_joint")))
            .collect();
        let m = ParamMap::new(MapKind::MirrorLeftRight, &names, 16);
        assert_eq!(m.nparams(), 96);
        assert_eq!(m.policy_of_joint, vec![0, 1, 2, 0, 1, 2, 3, 4, 5, 3, 4, 5]);
        let i = ParamMap::new(MapKind::Independent, &names, 16);
        assert_eq!(i.nparams(), 192);
    }
}
