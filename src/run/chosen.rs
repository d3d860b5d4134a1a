//! The candidate a run keeps (`checkpoint.json`'s `chosen`) and what it is chosen by.

use serde::{Deserialize, Serialize};

use crate::task::rollout::RolloutSummary;

/// The candidate a run keeps.
#[serde_with::serde_as]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Chosen {
    pub params: Vec<f64>,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub cost: f64,
    pub rollouts: usize,
    pub generation: usize,
    /// Whether its success rate reached `search.target_success`.
    pub success: bool,
    /// The share of its generation's worlds in which every check held.
    #[serde(default = "unrecorded")]
    #[serde_as(as = "crate::lossless::Lossless")]
    pub success_rate: f64,
    /// Its cost in each of its generation's worlds.
    #[serde(default)]
    #[serde_as(as = "Vec<crate::lossless::Lossless>")]
    pub world_costs: Vec<f64>,
    /// Its summary in its generation's first world.
    pub summary: RolloutSummary,
    /// The share of the run's validation worlds in which every check held (None: not judged in
    /// them).
    #[serde(default)]
    #[serde_as(as = "Option<crate::lossless::Lossless>")]
    pub validation_rate: Option<f64>,
    /// The share of the run's confirmation worlds in which every check held (None: not judged
    /// in them).
    #[serde(default)]
    #[serde_as(as = "Option<crate::lossless::Lossless>")]
    pub confirmation_rate: Option<f64>,
}

impl Chosen {
    /// What the kept candidate is chosen by: judged in the validation worlds first, then in the
    /// confirmation worlds, then the higher confirmation rate, then the higher validation rate
    /// (the generation's where there is none), then the lower cost.
    pub fn beats(&self, other: &Chosen) -> bool {
        let key = |c: &Chosen| {
            let validation = c.validation_rate.unwrap_or(c.success_rate);
            (
                c.validation_rate.is_some(),
                c.confirmation_rate.is_some(),
                c.confirmation_rate.unwrap_or(validation),
                validation,
            )
        };
        let (a, b) = (key(self), key(other));
        a.0.cmp(&b.0)
            .then(a.1.cmp(&b.1))
            .then(a.2.total_cmp(&b.2))
            .then(a.3.total_cmp(&b.3))
            .then(other.cost.total_cmp(&self.cost))
            .is_gt()
    }

    /// The rate a candidate must reach to beat this one: its confirmation rate where it was
    /// judged there, else its validation rate (0 where it was judged in neither).
    pub fn rate_to_beat(&self) -> f64 {
        self.confirmation_rate
            .or(self.validation_rate)
            .unwrap_or(0.0)
    }
}

/// The success rate of a file from before rates were recorded (one world): its loader sets it
/// from the success itself.
pub(crate) fn unrecorded() -> f64 {
    f64::NAN
}
