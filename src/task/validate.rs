//! The checks on a task's values that TOML's types cannot make: finite, positive, in range.

use crate::task::system::Stance;
use crate::task::{Height, MAX_SUBSTEPS, Pose, Task, TaskError};

/// The most control steps one stretch of simulation may take (the policy's horizon, a phase, the
/// balancing hold): 1000 s at 1 ms. Past it, a typo costs hours and gigabytes.
pub const MAX_CONTROL_STEPS: f64 = 1e6;

/// The most seconds the phases before the policy may last together.
pub const MAX_PHASE_SECONDS: f64 = 60.0;
/// The most kernels per policy (the paper uses 16): CMA-ES's covariance grows with the square of
/// the parameter count, its eigendecomposition with the cube.
pub const MAX_KERNELS: usize = 256;
/// The largest CMA-ES population a task may ask for (five million candidates of 192 parameters
/// are 7.7 GB of samples).
pub const MAX_POPULATION: usize = 5_000_000;
/// The largest rollout budget a task may ask for.
pub const MAX_EVALS: usize = 1_000_000_000;
/// The largest factor by which an IPOP restart may grow the population.
pub const MAX_RESTART_POPULATION_FACTOR: usize = 10;

/// The largest CMA-ES step size, rad (the task's `sigma0`, a checkpoint's sigma): the step is in
/// joint angles; past this the search is noise.
pub const MAX_SIGMA: f64 = 1e3;
/// The most terrain boxes a task may place.
pub const MAX_BOXES: usize = 256;

/// Why a restart population factor at `field` is refused, if it is.
pub(crate) fn restart_population_factor_error(field: &str, factor: usize) -> Option<String> {
    (!(1..=MAX_RESTART_POPULATION_FACTOR).contains(&factor)).then(|| {
        format!(
            "{field} is {factor}, it must be 1 (the same population) to \
             {MAX_RESTART_POPULATION_FACTOR}"
        )
    })
}

/// The 1-based line of `field` (`table.key`, as validation messages name it) in a task file's
/// text: the key's line inside its `[table]`, or the table's header for a field not written.
pub fn line_of(text: &str, field: &str) -> Option<usize> {
    let (table, key) = field.split_once('.')?;
    let key = key.split(['.', '[']).next()?;
    let mut in_table = false;
    let mut header = None;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with('[') {
            let name = t
                .trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim();
            in_table = name == table;
            if in_table && header.is_none() {
                header = Some(i + 1);
            }
            continue;
        }
        if in_table
            && let Some((k, _)) = t.split_once('=')
            && k.trim().trim_matches('"') == key
        {
            return Some(i + 1);
        }
    }
    header
}

impl Task {
    /// Checks values that TOML's types cannot: finite, positive where needed.
    pub fn validate(&self) -> Result<(), TaskError> {
        let finite = |what: &str, v: f64| -> Result<(), TaskError> {
            if v.is_finite() {
                Ok(())
            } else {
                Err(self.invalid(format!("{what} must be a finite number, got {v}")))
            }
        };
        let positive = |what: &str, v: f64| -> Result<(), TaskError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(self.invalid(format!("{what} must be a positive number, got {v}")))
            }
        };
        let non_negative = |what: &str, v: f64| -> Result<(), TaskError> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(self.invalid(format!("{what} must be a number >= 0, got {v}")))
            }
        };
        if self.policy.kernels < 1 {
            return Err(self.invalid("policy.kernels must be at least 1"));
        }
        let sim = &self.sim;
        positive("sim.dt", sim.dt)?;
        if !(1..=MAX_SUBSTEPS).contains(&sim.substeps) {
            return Err(self.invalid(format!(
                "sim.substeps must be between 1 and {MAX_SUBSTEPS}, got {}",
                sim.substeps
            )));
        }
        positive("sim.contact_stiffness", sim.contact_stiffness)?;
        non_negative("sim.contact_damping", sim.contact_damping)?;
        non_negative("sim.tangential_stiffness", sim.tangential_stiffness)?;
        non_negative("sim.tangential_damping", sim.tangential_damping)?;
        non_negative("sim.friction", sim.friction)?;
        non_negative("sim.joint_stop_stiffness", sim.joint_stop_stiffness)?;
        non_negative("sim.joint_stop_damping", sim.joint_stop_damping)?;
        if sim.dt > self.policy.horizon {
            return Err(self.invalid(format!(
                "sim.dt ({} s) is longer than policy.horizon ({} s)",
                sim.dt, self.policy.horizon
            )));
        }
        positive("policy.sigma", self.policy.sigma)?;
        positive("policy.horizon", self.policy.horizon)?;
        non_negative("policy.kp", self.policy.kp)?;
        non_negative("policy.kd", self.policy.kd)?;
        non_negative("balance.kp", self.balance.kp)?;
        non_negative("balance.kd", self.balance.kd)?;
        positive("search.sigma0", self.search.sigma0)?;
        if self.search.sigma0 > MAX_SIGMA {
            return Err(self.invalid(format!(
                "search.sigma0 is {:e}, at most {MAX_SIGMA} (rad)",
                self.search.sigma0
            )));
        }
        if let Some(t) = self.search.target_cost {
            finite("search.target_cost", t)?;
        }
        let sc = &self.success;
        for (what, v) in [
            ("success.roll_tolerance_deg", sc.roll_tolerance_deg),
            ("success.pitch_tolerance_deg", sc.pitch_tolerance_deg),
            ("success.height_tolerance", sc.height_tolerance),
            ("success.max_linear_velocity", sc.max_linear_velocity),
            ("success.max_angular_velocity", sc.max_angular_velocity),
            ("success.balance_seconds", sc.balance_seconds),
            ("success.balance_tilt_deg", sc.balance_tilt_deg),
            ("success.max_airborne", sc.max_airborne),
        ] {
            if let Some(v) = v {
                non_negative(what, v)?;
            }
        }
        if let Some(h) = sc.height_min {
            finite("success.height_min", h)?;
        }
        for (what, f) in [
            ("success.max_foot_force", sc.max_foot_force),
            ("success.max_body_force", sc.max_body_force),
        ] {
            if let Some(f) = f {
                positive(what, f)?;
            }
        }
        non_negative("success.max_support_flight", sc.max_support_flight)?;
        non_negative("success.limit_grace", sc.limit_grace)?;
        non_negative("success.still_window", sc.still_window)?;
        if sc.still_window > self.policy.horizon {
            return Err(self.invalid(format!(
                "success.still_window is {} s, longer than the policy's horizon ({} s)",
                sc.still_window, self.policy.horizon
            )));
        }
        let t = self.search.target_success;
        if !(t.is_finite() && (0.0..=1.0).contains(&t)) {
            return Err(self.invalid(format!(
                "search.target_success must be a share between 0 and 1, got {t}"
            )));
        }
        if let Some(r) = &self.robust {
            let steps = (self.policy.horizon / self.sim.dt).round() as usize;
            r.check(steps).map_err(|m| self.invalid(m))?;
        }
        if self.search.population < 2 {
            return Err(self.invalid("search.population must be at least 2"));
        }
        if self.search.max_evals < 1 {
            return Err(self.invalid("search.max_evals must be at least 1"));
        }
        if let Some(m) = restart_population_factor_error(
            "search.restart_population_factor",
            self.search.restart_population_factor,
        ) {
            return Err(self.invalid(m));
        }
        self.validate_stages()?;
        for (i, p) in self.scenario.phases.iter().enumerate() {
            non_negative(&format!("scenario.phases[{i}].duration"), p.duration)?;
            non_negative(&format!("scenario.phases[{i}].kp"), p.kp)?;
            non_negative(&format!("scenario.phases[{i}].kd"), p.kd)?;
        }
        if self.scenario.boxes.len() > MAX_BOXES {
            return Err(self.invalid(format!(
                "scenario.boxes has {} boxes, at most {MAX_BOXES} (every contact sphere meets every box at each physics step)",
                self.scenario.boxes.len()
            )));
        }
        for (i, b) in self.scenario.boxes.iter().enumerate() {
            for k in 0..3 {
                finite(&format!("scenario.boxes[{i}].center"), b.center[k])?;
                positive(&format!("scenario.boxes[{i}].size"), b.size[k])?;
            }
        }
        for v in self.scenario.rpy_deg {
            finite("scenario.rpy_deg", v)?;
        }
        match &self.scenario.height {
            Height::Metres(h) => finite("scenario.height", *h)?,
            Height::Keyword(k) if k == "stand" => {}
            Height::Keyword(k) => {
                return Err(self.invalid(format!(
                    "scenario.height must be \"stand\" or a number of metres, got \"{k}\""
                )));
            }
        }
        match &self.scenario.pose {
            Pose::Keyword(k) if k == "nominal" => {}
            Pose::Keyword(k) => {
                return Err(self.invalid(format!(
                    "scenario.pose must be \"nominal\" or a table of joint angles, got \"{k}\""
                )));
            }
            Pose::Joints(j) => {
                for (name, v) in j {
                    finite(&format!("scenario.pose.{name}"), *v)?;
                }
            }
        }
        for (what, v) in [
            ("goal.roll_deg", self.goal.roll_deg),
            ("goal.pitch_deg", self.goal.pitch_deg),
            ("goal.yaw_deg", self.goal.yaw_deg),
            ("goal.height", self.goal.height),
        ] {
            finite(what, v)?;
        }
        let c = &self.cost;
        for (what, v) in [
            ("cost.effort", c.effort),
            ("cost.torque_excess", c.torque_excess),
            ("cost.limit_violation", c.limit_violation),
            ("cost.limit_margin", c.limit_margin),
            ("cost.roll", c.roll),
            ("cost.pitch", c.pitch),
            ("cost.yaw", c.yaw),
            ("cost.height_below", c.height_below),
            ("cost.height", c.height),
            ("cost.linear_velocity", c.linear_velocity),
            ("cost.angular_velocity", c.angular_velocity),
            ("cost.feet_height", c.feet_height),
            ("cost.feet_off_ground", c.feet_off_ground),
            ("cost.other_contacts", c.other_contacts),
            ("cost.trunk_contact", c.trunk_contact),
            ("cost.settle", c.settle),
            ("cost.settle_window", c.settle_window),
            ("cost.foot_force", c.foot_force),
            ("cost.support_lift", c.support_lift),
            ("cost.support_flight", c.support_flight),
            ("cost.airborne", c.airborne),
            ("cost.foot_force_peak", c.foot_force_peak),
            ("cost.body_force_peak", c.body_force_peak),
            ("cost.still_peak", c.still_peak),
            ("cost.still_margin", c.still_margin),
            ("cost.force_margin", c.force_margin),
            ("cost.pose_excess", c.pose_excess),
            ("cost.pose_margin", c.pose_margin),
            ("cost.stance", c.stance),
            ("cost.stance_window", c.stance_window),
            ("cost.friction_excess", c.friction_excess),
            ("cost.friction_ratio", c.friction_ratio),
        ] {
            non_negative(what, v)?;
        }
        for (what, margin, of) in [
            (
                "cost.still_margin",
                c.still_margin,
                "the still checks' limits, below 1 (0.5 counts from half of them)",
            ),
            (
                "cost.force_margin",
                c.force_margin,
                "the force limits, below 1 (0.2 counts from 80% of them)",
            ),
            (
                "cost.pose_margin",
                c.pose_margin,
                "the pose tolerances, below 1 (0.5 counts from half of them)",
            ),
        ] {
            if margin >= 1.0 {
                return Err(self.invalid(format!("{what} is {margin}: a share of {of}")));
            }
        }
        if c.stance > 0.0 {
            if c.stance_window <= 0.0 {
                return Err(self.invalid(
                    "cost.stance needs cost.stance_window, the seconds at the end of the policy \
                     over which the pose error counts (1.0 say)",
                ));
            }
            if !Stance::of(self, self.sim.dt, 1).counts() {
                return Err(self.invalid(
                    "cost.stance counts the pose error in the success check's tolerances: set \
                     a positive success.roll_tolerance_deg, pitch_tolerance_deg or \
                     height_tolerance, or a height_min below goal.height",
                ));
            }
        }
        if c.body_force_peak > 0.0 && self.success.max_body_force.is_none() {
            return Err(self.invalid(
                "cost.body_force_peak counts the body's peak contact force beyond \
                 success.max_body_force: set it (N; 3000 say)",
            ));
        }
        if c.friction_excess > 0.0 && c.friction_ratio <= 0.0 {
            return Err(self.invalid(
                "cost.friction_excess needs cost.friction_ratio, the friction coefficient a foot \
                 may use before it counts (below the lowest friction of the ground, 0.5 say)",
            ));
        }
        // Upper bounds on what costs memory or time.
        if self.policy.kernels > MAX_KERNELS {
            return Err(self.invalid(format!(
                "policy.kernels is {}, at most {MAX_KERNELS}",
                self.policy.kernels
            )));
        }
        if self.search.population > MAX_POPULATION {
            return Err(self.invalid(format!(
                "search.population is {}, at most {MAX_POPULATION}",
                self.search.population
            )));
        }
        for (field, n) in [
            ("validation_worlds", self.search.validation_worlds),
            ("confirmation_worlds", self.search.confirmation_worlds),
        ] {
            if n > crate::task::robust::MAX_SCENARIOS {
                return Err(self.invalid(format!(
                    "search.{field} is {n}, at most {}",
                    crate::task::robust::MAX_SCENARIOS
                )));
            }
        }
        if self.search.confirmation_worlds > 0 && self.search.validation_worlds == 0 {
            return Err(self.invalid(format!(
                "search.confirmation_worlds is {}, but search.validation_worlds is 0: the \
                 confirmation worlds judge the candidates that the validation worlds pass; set \
                 both",
                self.search.confirmation_worlds
            )));
        }
        if self.search.max_evals > MAX_EVALS {
            return Err(self.invalid(format!(
                "search.max_evals is {}, at most {MAX_EVALS}",
                self.search.max_evals
            )));
        }
        let mut stretches = vec![
            ("policy.horizon".to_string(), self.policy.horizon),
            (
                "success.balance_seconds".to_string(),
                self.success.balance_seconds.unwrap_or(0.0),
            ),
        ];
        for (i, p) in self.scenario.phases.iter().enumerate() {
            stretches.push((format!("scenario.phases[{i}].duration"), p.duration));
        }
        for (what, seconds) in stretches {
            let steps = seconds / self.sim.dt;
            if steps > MAX_CONTROL_STEPS {
                return Err(self.invalid(format!(
                    "{what} is {seconds} s, {steps:.0} control steps of sim.dt = {} s; at most {MAX_CONTROL_STEPS:.0} steps",
                    self.sim.dt
                )));
            }
        }
        // The phases before the policy are simulated whenever a task's problem is built (every
        // command, every world): a minute of them is already a long fall.
        let phases: f64 = self.scenario.phases.iter().map(|p| p.duration).sum();
        if phases > MAX_PHASE_SECONDS {
            return Err(self.invalid(format!(
                "scenario.phases last {phases} s in all; at most {MAX_PHASE_SECONDS} s before the policy"
            )));
        }
        Ok(())
    }
}
