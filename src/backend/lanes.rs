//! Which lane vector the CPU backend steps rollouts in, and the functions compiled for each
//! processor's vector width. The lane code is generic and inlined into one function per width,
//! compiled with that width's instructions enabled (`#[target_feature]`); the width is chosen at
//! run time from what the processor reports, so one binary runs everywhere.

use std::fmt;

use crate::dynamics::State;
use crate::spatial::{F32x4, F32x8, F32x16};
use crate::task::TaskError;
use crate::task::lanes::{LaneJob, balance_lanes, rollout_lanes};
use crate::task::problem::Problem;
use crate::task::robust::WorldParams;
use crate::task::rollout::{RolloutSummary, rollout_in};
use crate::task::success::{BalanceOutcome, balance};
use crate::task::system::System;

/// Rollouts stepped together on one core.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaneWidth {
    /// One rollout at a time in scalar `f32` (the path before lanes, kept for comparison).
    One,
    /// 4 lanes: 128-bit vectors (SSE2 on x86-64, NEON on aarch64).
    Four,
    /// 8 lanes: 256-bit AVX2.
    Eight,
    /// 16 lanes: 512-bit AVX-512.
    Sixteen,
}

/// A lane count the processor cannot step.
#[derive(Debug, thiserror::Error)]
pub enum LaneError {
    #[error("--lanes {0}: lanes are 1, 4, 8 or 16 (or 0: the widest this processor has)")]
    Count(String),
    #[error(
        "--lanes {0}: this processor has no {1} instructions; the widest it steps is --lanes {2}"
    )]
    Unsupported(usize, &'static str, usize),
}

impl LaneWidth {
    pub fn count(self) -> usize {
        match self {
            Self::One => 1,
            Self::Four => 4,
            Self::Eight => 8,
            Self::Sixteen => 16,
        }
    }

    /// How many times the throughput of one lane per thread this width gives, for the plan's
    /// estimate: round figures below BENCHMARKS.md's one-core ratios (issue 12).
    pub fn speedup(self) -> f64 {
        match self {
            Self::One => 1.0,
            Self::Four => 2.0,
            Self::Eight => 3.0,
            Self::Sixteen => 4.0,
        }
    }

    /// Wall time of one group of this width, in one-lane rollouts: 16 lanes cost about 3.1
    /// rollouts' time on the 2-core Xeon of BENCHMARKS.md (5.2x the throughput), 8 lanes 2.2, 4
    /// lanes 2.0. Only the ratios matter: they decide how a batch splits into groups.
    fn group_cost(self) -> f64 {
        match self {
            Self::One => 1.0,
            Self::Four => 2.0,
            Self::Eight => 2.2,
            Self::Sixteen => 3.1,
        }
    }

    /// How `n` rollouts split into groups of lanes no wider than `self`, quickest
    /// first: 17 on 16 lanes is a group of 16 and one rollout alone, not two groups of 16 with
    /// 15 lanes of padding. Every width gives the same bits, so the split changes only the time.
    pub fn split(self, n: usize) -> Vec<LaneWidth> {
        let widths: Vec<LaneWidth> = [Self::One, Self::Four, Self::Eight, Self::Sixteen]
            .into_iter()
            .filter(|w| w.count() <= self.count() && w.supported())
            .collect();
        // cost[m]: the least time for m rollouts; last[m]: the group that ends it.
        let mut cost = vec![0.0f64; n + 1];
        let mut last = vec![Self::One; n + 1];
        for m in 1..=n {
            cost[m] = f64::INFINITY;
            for &w in &widths {
                let c = cost[m.saturating_sub(w.count())] + w.group_cost();
                if c < cost[m] {
                    cost[m] = c;
                    last[m] = w;
                }
            }
        }
        let mut groups = vec![];
        let mut m = n;
        while m > 0 {
            groups.push(last[m]);
            m = m.saturating_sub(last[m].count());
        }
        groups.sort_by_key(|w| std::cmp::Reverse(w.count()));
        groups
    }

    /// [`LaneWidth::split`] as consecutive ranges of the `n` items: (first item, width) per
    /// group, the last group's range cut at `n`.
    pub fn groups(self, n: usize) -> Vec<(std::ops::Range<usize>, LaneWidth)> {
        let mut first = 0;
        self.split(n)
            .into_iter()
            .map(|width| {
                let range = first..(first + width.count()).min(n);
                first += width.count();
                (range, width)
            })
            .collect()
    }

    /// The instruction set a width needs.
    fn instructions(self) -> &'static str {
        match self {
            Self::One => "scalar",
            Self::Four => "128-bit vector",
            Self::Eight => "AVX2",
            Self::Sixteen => "AVX-512F",
        }
    }

    /// Whether this processor has the width's instructions.
    pub fn supported(self) -> bool {
        match self {
            Self::One | Self::Four => true,
            #[cfg(target_arch = "x86_64")]
            Self::Eight => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Self::Sixteen => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            Self::Eight | Self::Sixteen => false,
        }
    }

    /// The widest lanes this processor steps.
    pub fn detect() -> Self {
        [Self::Sixteen, Self::Eight, Self::Four]
            .into_iter()
            .find(|w| w.supported())
            .unwrap_or(Self::One)
    }

    /// `--lanes N`: 0 detects the widest.
    pub fn from_count(n: usize) -> Result<Self, LaneError> {
        let w = match n {
            0 => return Ok(Self::detect()),
            1 => Self::One,
            4 => Self::Four,
            8 => Self::Eight,
            16 => Self::Sixteen,
            _ => return Err(LaneError::Count(n.to_string())),
        };
        if !w.supported() {
            return Err(LaneError::Unsupported(
                n,
                w.instructions(),
                Self::detect().count(),
            ));
        }
        Ok(w)
    }

    /// Rollouts `jobs` (at most [`LaneWidth::count`] candidates, each in its world), stepped
    /// together: one summary and final state each, bit for bit what one-lane rollouts give.
    pub fn rollouts(
        self,
        problem: &Problem,
        jobs: &[LaneJob],
    ) -> Vec<(RolloutSummary, State<f32>)> {
        assert!(self.supported(), "{self} lanes on a processor without them");
        match self {
            Self::One => jobs
                .iter()
                .map(|(world, params)| rollout_in(problem, world, params, None))
                .collect(),
            Self::Four => rollout_lanes::<F32x4>(problem, jobs),
            // SAFETY: `supported()` checked that the processor has the instructions.
            #[cfg(target_arch = "x86_64")]
            Self::Eight => unsafe { rollouts_avx2(problem, jobs) },
            #[cfg(target_arch = "x86_64")]
            Self::Sixteen => unsafe { rollouts_avx512(problem, jobs) },
            // Not supported elsewhere (the assert above).
            #[cfg(not(target_arch = "x86_64"))]
            Self::Eight | Self::Sixteen => unreachable!(),
        }
    }
}

impl LaneWidth {
    /// [`Problem::world`] of each of `params` (at most [`LaneWidth::count`]), their phases
    /// before the policy stepped together: the same systems, bit for bit.
    pub fn worlds(
        self,
        problem: &Problem,
        params: &[WorldParams],
    ) -> Vec<Result<System, TaskError>> {
        assert!(self.supported(), "{self} lanes on a processor without them");
        match self {
            Self::One => params.iter().map(|p| problem.world(p)).collect(),
            Self::Four => problem.worlds_in_lanes::<F32x4>(params),
            // SAFETY: `supported()` checked that the processor has the instructions.
            #[cfg(target_arch = "x86_64")]
            Self::Eight => unsafe { worlds_avx2(problem, params) },
            #[cfg(target_arch = "x86_64")]
            Self::Sixteen => unsafe { worlds_avx512(problem, params) },
            // Not supported elsewhere (the assert above).
            #[cfg(not(target_arch = "x86_64"))]
            Self::Eight | Self::Sixteen => unreachable!(),
        }
    }
}

impl LaneWidth {
    /// The balance hold of `seconds` after each of `jobs` (at most [`LaneWidth::count`]: a world
    /// and the state its rollout ended in), stepped together: what one hold at a time gives, bit
    /// for bit.
    pub fn balances(
        self,
        problem: &Problem,
        jobs: &[(&System, &State<f32>)],
        seconds: f64,
    ) -> Vec<BalanceOutcome> {
        assert!(self.supported(), "{self} lanes on a processor without them");
        match self {
            Self::One => jobs
                .iter()
                .map(|&(world, from)| balance(problem, world, from, seconds, None))
                .collect(),
            Self::Four => balance_lanes::<F32x4>(problem, jobs, seconds),
            // SAFETY: `supported()` checked that the processor has the instructions.
            #[cfg(target_arch = "x86_64")]
            Self::Eight => unsafe { balances_avx2(problem, jobs, seconds) },
            #[cfg(target_arch = "x86_64")]
            Self::Sixteen => unsafe { balances_avx512(problem, jobs, seconds) },
            // Not supported elsewhere (the assert above).
            #[cfg(not(target_arch = "x86_64"))]
            Self::Eight | Self::Sixteen => unreachable!(),
        }
    }
}

/// `--lanes N` (0: the widest this processor has).
impl std::str::FromStr for LaneWidth {
    type Err = LaneError;
    fn from_str(s: &str) -> Result<Self, LaneError> {
        let n = s
            .trim()
            .parse()
            .map_err(|_| LaneError::Count(s.to_string()))?;
        Self::from_count(n)
    }
}

impl fmt::Display for LaneWidth {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.count())
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2")]
fn rollouts_avx2(problem: &Problem, jobs: &[LaneJob]) -> Vec<(RolloutSummary, State<f32>)> {
    rollout_lanes::<F32x8>(problem, jobs)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,avx512f")]
fn rollouts_avx512(problem: &Problem, jobs: &[LaneJob]) -> Vec<(RolloutSummary, State<f32>)> {
    rollout_lanes::<F32x16>(problem, jobs)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2")]
fn worlds_avx2(problem: &Problem, params: &[WorldParams]) -> Vec<Result<System, TaskError>> {
    problem.worlds_in_lanes::<F32x8>(params)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,avx512f")]
fn worlds_avx512(problem: &Problem, params: &[WorldParams]) -> Vec<Result<System, TaskError>> {
    problem.worlds_in_lanes::<F32x16>(params)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2")]
fn balances_avx2(
    problem: &Problem,
    jobs: &[(&System, &State<f32>)],
    seconds: f64,
) -> Vec<BalanceOutcome> {
    balance_lanes::<F32x8>(problem, jobs, seconds)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,avx512f")]
fn balances_avx512(
    problem: &Problem,
    jobs: &[(&System, &State<f32>)],
    seconds: f64,
) -> Vec<BalanceOutcome> {
    balance_lanes::<F32x16>(problem, jobs, seconds)
}
