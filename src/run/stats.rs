//! Statistics of a run's progress: CMA-ES stalling, the median of a generation's costs.

use crate::cmaes::Cma;

/// Whether the current CMA-ES run's best cost improved by less than 1% over the last
/// `stall_rollouts` rollouts (at least 30 generations).
pub(super) fn stalled(cma: &Cma, stall_rollouts: usize) -> bool {
    let gens = (stall_rollouts / cma.params.lambda).max(30);
    let h = cma.best_history();
    if h.len() <= gens {
        return false;
    }
    let before = h[..h.len() - gens]
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let now = h.iter().cloned().fold(f64::INFINITY, f64::min);
    // NaN-safe: a history without any finite cost counts as stalled.
    now.is_nan() || now >= before - 0.01 * before.abs()
}

pub(super) fn median(v: &[f64]) -> f64 {
    let mut s: Vec<f64> = v
        .iter()
        .map(|c| if c.is_nan() { f64::INFINITY } else { *c })
        .collect();
    s.sort_by(|a, b| a.total_cmp(b));
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}
