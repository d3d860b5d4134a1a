//! How a generation's K worlds are drawn from `[robust]`'s ranges (`robust.sampling`): each on its
//! own, or as a Latin hypercube. The drawing itself is `RobustSpec::draw_generation`'s.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

/// How the K worlds of a generation are drawn from the ranges.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Sampling {
    /// Each world on its own: every value uniform in its range.
    #[default]
    Independent,
    /// Latin hypercube: every range cut into K equal strata, and each stratum of each value met
    /// by exactly one of the K worlds (which world meets which stratum drawn at random, value by
    /// value). Every value stays uniform in its range, but every generation meets both ends of
    /// every range, and the mean over K worlds varies less from generation to generation.
    Stratified,
}

impl Sampling {
    pub(crate) fn is_independent(&self) -> bool {
        *self == Sampling::Independent
    }
}

/// The strata the `k` worlds of a stratified draw meet in one value slot: world `i` meets
/// stratum `order[i]`, a random permutation of 0..k drawn from `slot_seed` (Fisher-Yates).
pub(crate) fn strata(slot_seed: u64, k: usize) -> Vec<usize> {
    let mut rng = StdRng::seed_from_u64(slot_seed);
    let mut order: Vec<usize> = (0..k).collect();
    for i in (1..k).rev() {
        order.swap(i, rng.random_range(0..=i));
    }
    order
}
