//! Randomised worlds (`[robust]` in a task file): the ranges a world's physics is drawn from, how a
//! candidate's costs over its worlds are combined, and the drawing itself. Every candidate of a
//! generation meets the same worlds (common random numbers), drawn from the run's seed and the
//! generation number, so a resumed run draws them again exactly.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::task::SimSpec;
pub use crate::task::sampling::Sampling;
use crate::task::sampling::strata;

/// How a candidate's costs over its K worlds become the one cost CMA-ES ranks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Aggregate {
    /// The mean cost.
    Mean,
    /// The mean of the worst `alpha` share of the costs (conditional value at risk).
    #[default]
    Cvar,
    /// The highest cost.
    Worst,
}

/// A uniform range `[min, max]`.
pub type Range = [f64; 2];

/// `[robust]`: how many worlds judge each candidate, and the ranges each world's physics is drawn
/// from. A range left out is fixed at its nominal value (the task's `[sim]`, the model as loaded).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobustSpec {
    /// K: worlds per candidate in every generation.
    #[serde(default = "default_scenarios")]
    pub scenarios: usize,
    #[serde(default)]
    pub aggregate: Aggregate,
    /// The share of worst worlds `cvar` averages (0 < alpha <= 1).
    #[serde(default = "default_alpha")]
    pub alpha: f64,
    /// Added to a candidate's aggregate cost for each share of its K worlds it fails (0: none):
    /// CMA-ES then ranks by success first where costs are close, not by cost alone.
    #[serde(default)]
    pub failure_penalty: f64,
    /// Generations the same K worlds judge the candidates before new ones are drawn (1: new
    /// worlds every generation; 0: the same K worlds for the whole run, so that CMA-ES ranks one
    /// objective rather than a different draw every generation).
    #[serde(default = "default_redraw_every")]
    pub redraw_every: usize,
    /// The candidate of each generation is CMA-ES's mean, not its best sample: the mean is judged
    /// in the generation's K worlds too (K more rollouts, not told to CMA-ES), and it is what the
    /// validation worlds judge and what the run keeps. A sample that passes one generation's
    /// worlds is as often lucky as good; the mean averages what the generations' worlds favoured.
    #[serde(default)]
    pub keep_mean: bool,
    /// How each generation's K worlds are drawn (the validation, confirmation and held-out worlds
    /// are always drawn each on its own, as a real robot's world would be).
    #[serde(default, skip_serializing_if = "Sampling::is_independent")]
    pub sampling: Sampling,
    /// Coulomb friction coefficient.
    #[serde(default)]
    pub friction: Option<Range>,
    /// Contact normal stiffness, N/m.
    #[serde(default)]
    pub contact_stiffness: Option<Range>,
    /// Contact normal damping, N s/m.
    #[serde(default)]
    pub contact_damping: Option<Range>,
    /// Scale of the trunk's mass (and its rotational inertia with it).
    #[serde(default)]
    pub trunk_mass_scale: Option<Range>,
    /// Offset of the trunk's centre of mass, m, drawn for each axis.
    #[serde(default)]
    pub trunk_com_offset: Option<Range>,
    /// Scale of every other link's mass, drawn for each link.
    #[serde(default)]
    pub link_mass_scale: Option<Range>,
    /// Scale of every actuator's torque limit.
    #[serde(default)]
    pub effort_scale: Option<Range>,
    /// Scale of the PD gains (kp and kd alike), the phases' and the policy's.
    #[serde(default)]
    pub gain_scale: Option<Range>,
    /// Control delay in whole control steps: the PD sees the target of that many steps ago.
    #[serde(default)]
    pub delay_steps: Option<[usize; 2]>,
    /// Offset of every initial joint angle, rad, drawn for each joint.
    #[serde(default)]
    pub joint_noise: Option<Range>,
    /// Offset of the initial trunk height, m.
    #[serde(default)]
    pub height_noise: Option<Range>,
    /// Offset of the initial trunk roll and of its pitch, degrees, drawn for each.
    #[serde(default)]
    pub roll_pitch_noise_deg: Option<Range>,
}

fn default_scenarios() -> usize {
    8
}

fn default_alpha() -> f64 {
    0.25
}

fn default_redraw_every() -> usize {
    1
}

impl RobustSpec {
    /// The draw of worlds generation `generation` meets (`redraw_every` generations share one).
    pub fn world_epoch(&self, generation: usize) -> usize {
        generation.checked_div(self.redraw_every).unwrap_or(0)
    }
}

/// The ranges of a `[robust]` table (or of an `evaluate --ranges` file) by name, for checks and
/// reports: (field, range).
pub fn ranges_of(spec: &RobustSpec) -> Vec<(&'static str, Option<Range>)> {
    vec![
        ("friction", spec.friction),
        ("contact_stiffness", spec.contact_stiffness),
        ("contact_damping", spec.contact_damping),
        ("trunk_mass_scale", spec.trunk_mass_scale),
        ("trunk_com_offset", spec.trunk_com_offset),
        ("link_mass_scale", spec.link_mass_scale),
        ("effort_scale", spec.effort_scale),
        ("gain_scale", spec.gain_scale),
        (
            "delay_steps",
            spec.delay_steps.map(|[a, b]| [a as f64, b as f64]),
        ),
        ("joint_noise", spec.joint_noise),
        ("height_noise", spec.height_noise),
        ("roll_pitch_noise_deg", spec.roll_pitch_noise_deg),
    ]
}

impl RobustSpec {
    /// The nominal world only: one scenario, nothing drawn.
    pub fn nominal() -> Self {
        Self {
            scenarios: 1,
            aggregate: Aggregate::Mean,
            alpha: default_alpha(),
            failure_penalty: 0.0,
            redraw_every: default_redraw_every(),
            keep_mean: false,
            sampling: Sampling::Independent,
            friction: None,
            contact_stiffness: None,
            contact_damping: None,
            trunk_mass_scale: None,
            trunk_com_offset: None,
            link_mass_scale: None,
            effort_scale: None,
            gain_scale: None,
            delay_steps: None,
            joint_noise: None,
            height_noise: None,
            roll_pitch_noise_deg: None,
        }
    }

    /// The ranges shrunk about the nominal world by `scale` (0: the nominal world, 1: as they
    /// are): [n + scale (lo - n), n + scale (hi - n)], n the nominal value clamped into the range.
    pub fn shrunk(&self, scale: f64, sim: &SimSpec) -> Self {
        let about = |range: Option<Range>, nominal: f64| {
            range.map(|[lo, hi]| {
                let n = nominal.clamp(lo, hi);
                [n + scale * (lo - n), n + scale * (hi - n)]
            })
        };
        Self {
            friction: about(self.friction, sim.friction),
            contact_stiffness: about(self.contact_stiffness, sim.contact_stiffness),
            contact_damping: about(self.contact_damping, sim.contact_damping),
            trunk_mass_scale: about(self.trunk_mass_scale, 1.0),
            trunk_com_offset: about(self.trunk_com_offset, 0.0),
            link_mass_scale: about(self.link_mass_scale, 1.0),
            effort_scale: about(self.effort_scale, 1.0),
            gain_scale: about(self.gain_scale, 1.0),
            // Whole control steps: the upper end rounded to the nearest step.
            delay_steps: self.delay_steps.map(|[lo, hi]| {
                let n = lo as f64;
                [lo, (n + scale * (hi as f64 - n)).round() as usize]
            }),
            joint_noise: about(self.joint_noise, 0.0),
            height_noise: about(self.height_noise, 0.0),
            roll_pitch_noise_deg: about(self.roll_pitch_noise_deg, 0.0),
            ..self.clone()
        }
    }

    /// Whether any range is set (else every world is the nominal one).
    pub fn randomises(&self) -> bool {
        ranges_of(self).iter().any(|(_, r)| r.is_some())
    }

    /// The worlds each candidate meets per generation (K): `scenarios`, or 1 where no range is
    /// set (every world would be the nominal one). Used for `robust = None` too.
    pub fn worlds_per_candidate(robust: Option<&RobustSpec>) -> usize {
        match robust {
            Some(r) if r.randomises() => r.scenarios,
            _ => 1,
        }
    }

    /// Checks the table: K >= 1, min <= max, scales and stiffnesses non-negative, finite values.
    /// Errors name the field (`robust.friction`); the caller adds the line.
    pub fn check(&self, horizon_steps: usize) -> Result<(), String> {
        if self.scenarios < 1 {
            return Err("robust.scenarios must be at least 1".into());
        }
        if self.scenarios > MAX_SCENARIOS {
            return Err(format!(
                "robust.scenarios is {}, at most {MAX_SCENARIOS}",
                self.scenarios
            ));
        }
        if !(self.alpha > 0.0 && self.alpha <= 1.0) {
            return Err(format!(
                "robust.alpha must be in (0, 1], got {}",
                self.alpha
            ));
        }
        if !(self.failure_penalty.is_finite() && self.failure_penalty >= 0.0) {
            return Err(format!(
                "robust.failure_penalty must be a finite cost >= 0, got {}",
                self.failure_penalty
            ));
        }
        for (name, range) in ranges_of(self) {
            let Some([lo, hi]) = range else { continue };
            if !lo.is_finite() || !hi.is_finite() {
                return Err(format!(
                    "robust.{name} must be two finite numbers [min, max], got [{lo}, {hi}]"
                ));
            }
            if lo > hi {
                return Err(format!(
                    "robust.{name} has min {lo} > max {hi}; write it as [min, max]"
                ));
            }
            let non_negative = matches!(
                name,
                "friction"
                    | "contact_stiffness"
                    | "contact_damping"
                    | "trunk_mass_scale"
                    | "link_mass_scale"
                    | "effort_scale"
                    | "gain_scale"
            );
            if non_negative && lo < 0.0 {
                return Err(format!(
                    "robust.{name} must not be negative, got [{lo}, {hi}]"
                ));
            }
            if matches!(name, "contact_stiffness" | "trunk_mass_scale") && lo <= 0.0 {
                return Err(format!("robust.{name} must be positive, got [{lo}, {hi}]"));
            }
        }
        if let Some([_, hi]) = self.delay_steps
            && hi >= horizon_steps
        {
            return Err(format!(
                "robust.delay_steps reaches {hi} control steps, as long as the policy's horizon \
                 ({horizon_steps} steps)"
            ));
        }
        Ok(())
    }

    /// World `index` of the set drawn from `seed` (the run's seed and the generation: see
    /// [`world_seed`]). Every slot is drawn whether or not its range is set, so adding a range
    /// leaves the others' values as they were.
    pub fn draw(
        &self,
        seed: u64,
        index: usize,
        sim: &SimSpec,
        nbody: usize,
        nq: usize,
    ) -> WorldParams {
        let mut rng = StdRng::seed_from_u64(mix(seed, index as u64));
        self.draw_with(move || rng.random::<f64>(), sim, nbody, nq)
    }

    /// The K worlds of the generation whose seed is `seed` ([`world_seed`]), drawn as `sampling`
    /// says: [`Sampling::Independent`], world `i` is [`RobustSpec::draw`]'s `i`;
    /// [`Sampling::Stratified`], the same uniform draw of each value is moved into the stratum
    /// a random permutation per value gives world `i`: (stratum + u) / K.
    pub fn draw_generation(
        &self,
        seed: u64,
        sim: &SimSpec,
        nbody: usize,
        nq: usize,
    ) -> Vec<WorldParams> {
        let k = self.scenarios;
        if self.sampling == Sampling::Independent {
            return (0..k)
                .map(|index| self.draw(seed, index, sim, nbody, nq))
                .collect();
        }
        // One permutation per value slot, drawn once for all K worlds.
        let mut slots = 0u64;
        self.draw_with(
            || {
                slots += 1;
                0.0
            },
            sim,
            nbody,
            nq,
        );
        let order: Vec<Vec<usize>> = (0..slots)
            .map(|slot| strata(mix(seed ^ 0x0057_4A7A_0000_0000, slot), k))
            .collect();
        (0..k)
            .map(|index| {
                let mut rng = StdRng::seed_from_u64(mix(seed, index as u64));
                let mut slot = order.iter();
                let u = move || {
                    let stratum = slot.next().expect("a permutation per slot")[index];
                    (stratum as f64 + rng.random::<f64>()) / k as f64
                };
                self.draw_with(u, sim, nbody, nq)
            })
            .collect()
    }

    /// One world from `u`, a source of uniform numbers in [0, 1): one for each slot, in order.
    fn draw_with(
        &self,
        mut u: impl FnMut() -> f64,
        sim: &SimSpec,
        nbody: usize,
        nq: usize,
    ) -> WorldParams {
        let mut pick = |range: Option<Range>, nominal: f64| {
            let t = u();
            match range {
                Some([lo, hi]) => lo + t * (hi - lo),
                None => nominal,
            }
        };
        let friction = pick(self.friction, sim.friction);
        let contact_stiffness = pick(self.contact_stiffness, sim.contact_stiffness);
        let contact_damping = pick(self.contact_damping, sim.contact_damping);
        let trunk_mass_scale = pick(self.trunk_mass_scale, 1.0);
        let trunk_com_offset = [
            pick(self.trunk_com_offset, 0.0),
            pick(self.trunk_com_offset, 0.0),
            pick(self.trunk_com_offset, 0.0),
        ];
        let link_mass_scale = (1..nbody.max(1))
            .map(|_| pick(self.link_mass_scale, 1.0))
            .collect();
        let effort_scale = pick(self.effort_scale, 1.0);
        let gain_scale = pick(self.gain_scale, 1.0);
        let delay = pick(
            self.delay_steps.map(|[a, b]| [a as f64, b as f64 + 1.0]),
            0.0,
        );
        let delay_steps = match self.delay_steps {
            Some([lo, hi]) => (delay.floor() as usize).clamp(lo, hi),
            None => 0,
        };
        let joint_noise = (0..nq).map(|_| pick(self.joint_noise, 0.0)).collect();
        let height_offset = pick(self.height_noise, 0.0);
        let roll_offset_deg = pick(self.roll_pitch_noise_deg, 0.0);
        let pitch_offset_deg = pick(self.roll_pitch_noise_deg, 0.0);
        WorldParams {
            friction,
            contact_stiffness,
            contact_damping,
            trunk_mass_scale,
            trunk_com_offset,
            link_mass_scale,
            effort_scale,
            gain_scale,
            delay_steps,
            joint_noise,
            height_offset,
            roll_offset_deg,
            pitch_offset_deg,
        }
    }
}

/// The most worlds per candidate a task may ask for.
pub const MAX_SCENARIOS: usize = 4096;

/// splitmix64 of two words: decorrelated streams for (seed, generation) and (stream, world).
pub fn mix(a: u64, b: u64) -> u64 {
    let mut z = a
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(b.wrapping_add(1).wrapping_mul(0xD1B5_4A32_D192_ED03));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of generation `generation`'s worlds in a run of seed `run_seed` (a stream apart from
/// CMA-ES's samples).
pub fn world_seed(run_seed: u64, generation: usize) -> u64 {
    mix(run_seed ^ 0x005E_ED0F_0000_0000, generation as u64)
}

/// The values of one drawn world (what `replay`'s world flags set, what reports show).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldParams {
    pub friction: f64,
    pub contact_stiffness: f64,
    pub contact_damping: f64,
    pub trunk_mass_scale: f64,
    pub trunk_com_offset: [f64; 3],
    /// One scale per body after the trunk (body 1 onwards).
    pub link_mass_scale: Vec<f64>,
    pub effort_scale: f64,
    pub gain_scale: f64,
    pub delay_steps: usize,
    /// One offset per joint, rad.
    pub joint_noise: Vec<f64>,
    pub height_offset: f64,
    pub roll_offset_deg: f64,
    pub pitch_offset_deg: f64,
}

impl WorldParams {
    /// The task's own world: its `[sim]` values, the model as loaded, no delay, no noise.
    pub fn nominal(sim: &SimSpec, nbody: usize, nq: usize) -> Self {
        RobustSpec::nominal().draw(0, 0, sim, nbody, nq)
    }

    /// Scalar parameters by name (for reports binned by parameter).
    pub fn scalars(&self) -> Vec<(&'static str, f64)> {
        let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let mean = |v: &[f64]| {
            if v.is_empty() {
                0.0
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        let rms = |v: &[f64]| {
            if v.is_empty() {
                0.0
            } else {
                (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
            }
        };
        vec![
            ("friction", self.friction),
            ("contact_stiffness", self.contact_stiffness),
            ("contact_damping", self.contact_damping),
            ("trunk_mass_scale", self.trunk_mass_scale),
            ("trunk_com_offset", norm(self.trunk_com_offset)),
            ("link_mass_scale", mean(&self.link_mass_scale)),
            ("effort_scale", self.effort_scale),
            ("gain_scale", self.gain_scale),
            ("delay_steps", self.delay_steps as f64),
            ("joint_noise", rms(&self.joint_noise)),
            ("height_noise", self.height_offset),
            (
                "roll_pitch_noise_deg",
                self.roll_offset_deg.abs().max(self.pitch_offset_deg.abs()),
            ),
        ]
    }
}

/// Combines one candidate's costs over its worlds (non-finite costs count as infinite).
pub fn aggregate(costs: &[f64], how: Aggregate, alpha: f64) -> f64 {
    if costs.is_empty() {
        return f64::INFINITY;
    }
    let clean = |c: f64| if c.is_nan() { f64::INFINITY } else { c };
    match how {
        Aggregate::Mean => costs.iter().map(|&c| clean(c)).sum::<f64>() / costs.len() as f64,
        Aggregate::Worst => costs
            .iter()
            .map(|&c| clean(c))
            .fold(f64::NEG_INFINITY, f64::max),
        Aggregate::Cvar => {
            let mut s: Vec<f64> = costs.iter().map(|&c| clean(c)).collect();
            s.sort_by(|a, b| b.total_cmp(a));
            let n = ((alpha * s.len() as f64).ceil() as usize).clamp(1, s.len());
            s[..n].iter().sum::<f64>() / n as f64
        }
    }
}
