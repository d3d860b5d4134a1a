//! The evolving CMA-ES state with `ask` / `tell` / `stop`.

use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::cmaes::params::CmaParams;

/// The largest magnitude of a value in CMA-ES's state (mean, step size, covariance, its
/// decomposition, paths): past it the update's products near overflow. A checkpoint holding more
/// is refused; an update that would reach it is not applied.
pub const MAX_STATE_VALUE: f64 = 1e100;

/// Why a run stopped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum StopReason {
    /// The evaluation budget is spent.
    MaxEvals(usize),
    /// The best cost reached the target.
    TargetCost(f64),
    /// Best costs of the recent generations and the current one span less than tolfun.
    TolFun(f64),
    /// Every coordinate's standard deviation (and the path) is below tolx.
    TolX(f64),
    /// The covariance matrix's condition number exceeds the limit.
    ConditionNumber(f64),
    /// An update would have made the distribution non-finite (it was not applied).
    NotFinite,
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::MaxEvals(n) => write!(f, "maxevals: {n} evaluations"),
            Self::TargetCost(c) => write!(f, "target cost reached: {c:.6e}"),
            Self::TolFun(v) => write!(f, "tolfun: recent best costs span {v:.3e}"),
            Self::TolX(v) => write!(f, "tolx: step size times largest deviation {v:.3e}"),
            Self::ConditionNumber(v) => write!(f, "condition number {v:.3e}"),
            Self::NotFinite => write!(
                f,
                "the distribution's update was not finite (or past 1e100), and was not applied"
            ),
        }
    }
}

/// Stopping thresholds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StopCriteria {
    pub max_evals: usize,
    pub target_cost: f64,
    pub tolfun: f64,
    pub tolx: f64,
    pub max_condition: f64,
}

impl Default for StopCriteria {
    fn default() -> Self {
        Self {
            max_evals: usize::MAX,
            target_cost: f64::NEG_INFINITY,
            tolfun: 1e-11,
            tolx: 1e-11,
            max_condition: 1e14,
        }
    }
}

/// Everything needed to continue a run exactly (serialisable for checkpoints).
#[serde_with::serde_as]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CmaState {
    pub seed: u64,
    pub generation: usize,
    pub evaluations: usize,
    pub mean: Vec<f64>,
    pub sigma: f64,
    /// Covariance matrix, column-major `n x n`.
    pub cov: Vec<f64>,
    /// Eigenvectors (column-major) and square roots of the eigenvalues of `cov`, as last decomposed.
    pub eig_vectors: Vec<f64>,
    pub eig_sqrt: Vec<f64>,
    /// Evaluation count at the last eigendecomposition.
    pub eig_evaluations: usize,
    pub path_c: Vec<f64>,
    pub path_sigma: Vec<f64>,
    /// Best cost of each generation so far.
    #[serde_as(as = "Vec<crate::lossless::Lossless>")]
    pub best_history: Vec<f64>,
    /// Best candidate and cost seen so far.
    pub best_x: Vec<f64>,
    #[serde_as(as = "crate::lossless::Lossless")]
    pub best_cost: f64,
    /// Whether an update was refused for not being finite ([`StopReason::NotFinite`]).
    #[serde(default)]
    pub diverged: bool,
}

/// A value of a CMA-ES state outside what a distribution may hold.
#[derive(Clone, Debug, PartialEq)]
pub enum OutOfBounds {
    /// A value of a vector or matrix field (named as in a checkpoint: `cma.cov`) at an index:
    /// not finite, or past [`MAX_STATE_VALUE`] in size.
    Value {
        field: &'static str,
        index: usize,
        value: f64,
    },
    /// A variance (a diagonal entry of the covariance) that is not positive.
    Variance { index: usize, value: f64 },
    /// A step size that is not positive, not finite, or past [`MAX_STATE_VALUE`].
    Sigma(f64),
}

impl CmaState {
    /// The first value outside what a distribution may hold: every value finite and at most
    /// [`MAX_STATE_VALUE`] in size, positive variances and step size (None: it can be continued
    /// from). The bound of both a checkpoint's check and [`Cma::tell`].
    pub fn out_of_bounds(&self) -> Option<OutOfBounds> {
        for (field, values) in [
            ("cma.mean", &self.mean),
            ("cma.cov", &self.cov),
            ("cma.eig_vectors", &self.eig_vectors),
            ("cma.eig_sqrt", &self.eig_sqrt),
            ("cma.path_c", &self.path_c),
            ("cma.path_sigma", &self.path_sigma),
        ] {
            if let Some((index, &value)) = values
                .iter()
                .enumerate()
                .find(|(_, v)| !v.is_finite() || v.abs() > MAX_STATE_VALUE)
            {
                return Some(OutOfBounds::Value {
                    field,
                    index,
                    value,
                });
            }
        }
        let n = self.mean.len();
        if self.cov.len() == n * n
            && let Some(index) = (0..n).find(|&i| self.cov[i * n + i] <= 0.0)
        {
            return Some(OutOfBounds::Variance {
                index,
                value: self.cov[index * n + index],
            });
        }
        if !(self.sigma.is_finite() && self.sigma > 0.0 && self.sigma <= MAX_STATE_VALUE) {
            return Some(OutOfBounds::Sigma(self.sigma));
        }
        None
    }
}

/// A CMA-ES run.
#[derive(Clone, Debug)]
pub struct Cma {
    pub params: CmaParams,
    pub stop_criteria: StopCriteria,
    pub seed: u64,
    pub generation: usize,
    pub evaluations: usize,
    pub mean: DVector<f64>,
    pub sigma: f64,
    pub cov: DMatrix<f64>,
    eig_vectors: DMatrix<f64>,
    eig_sqrt: DVector<f64>,
    eig_evaluations: usize,
    path_c: DVector<f64>,
    path_sigma: DVector<f64>,
    best_history: Vec<f64>,
    pub best_x: DVector<f64>,
    pub best_cost: f64,
    diverged: bool,
}

/// Standard normal deviates by Box-Muller (deterministic for a given generator).
fn normals(rng: &mut StdRng, n: usize) -> DVector<f64> {
    let mut v = DVector::zeros(n);
    let mut i = 0;
    while i < n {
        let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
        let u2: f64 = rng.random::<f64>();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (2.0 * std::f64::consts::PI * u2).sin_cos();
        v[i] = r * c;
        if i + 1 < n {
            v[i + 1] = r * s;
        }
        i += 2;
    }
    v
}

impl Cma {
    /// Starts at `x0` with step size `sigma0`; each generation's samples come from a generator seeded
    /// by (`seed`, generation), so a run resumed from a checkpoint continues exactly.
    pub fn new(x0: &[f64], sigma0: f64, lambda: usize, active: bool, seed: u64) -> Self {
        let n = x0.len();
        let params = CmaParams::new(n, lambda, active);
        Self {
            params,
            stop_criteria: StopCriteria::default(),
            seed,
            generation: 0,
            evaluations: 0,
            mean: DVector::from_column_slice(x0),
            sigma: sigma0,
            cov: DMatrix::identity(n, n),
            eig_vectors: DMatrix::identity(n, n),
            eig_sqrt: DVector::from_element(n, 1.0),
            eig_evaluations: 0,
            path_c: DVector::zeros(n),
            path_sigma: DVector::zeros(n),
            best_history: vec![],
            best_x: DVector::from_column_slice(x0),
            best_cost: f64::INFINITY,
            diverged: false,
        }
    }

    pub fn n(&self) -> usize {
        self.params.n
    }

    /// Best cost of each generation so far.
    pub fn best_history(&self) -> &[f64] {
        &self.best_history
    }

    /// This generation's random generator.
    fn generation_rng(&self) -> StdRng {
        // splitmix64 of (seed, generation): decorrelated streams per generation.
        let mut z = self
            .seed
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(self.generation as u64 + 1);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        StdRng::seed_from_u64(z ^ (z >> 31))
    }

    /// The candidates of the current generation: `x_k = m + sigma B D z_k`. Calling it twice in
    /// the same generation gives the same candidates.
    pub fn ask(&self) -> Vec<Vec<f64>> {
        let mut rng = self.generation_rng();
        (0..self.params.lambda)
            .map(|_| {
                let z = normals(&mut rng, self.n());
                let y = &self.eig_vectors * z.component_mul(&self.eig_sqrt);
                (&self.mean + y * self.sigma).iter().cloned().collect()
            })
            .collect()
    }

    /// `C^{-1/2} v = B D^-1 B^T v`.
    fn inv_sqrt_mul(&self, v: &DVector<f64>) -> DVector<f64> {
        let t = self.eig_vectors.transpose() * v;
        &self.eig_vectors * t.component_div(&self.eig_sqrt)
    }

    /// Whether the distribution is one a checkpoint may hold ([`CmaState::out_of_bounds`]).
    pub fn state_is_sane(&self) -> bool {
        self.state().out_of_bounds().is_none()
    }

    /// Updates the distribution from the candidates of [`Cma::ask`] and their costs (lower is
    /// better; NaN counts as +infinity). An update that would leave the distribution outside
    /// [`Cma::state_is_sane`] is not applied, and the run stops ([`StopReason::NotFinite`]).
    pub fn tell(&mut self, candidates: &[Vec<f64>], costs: &[f64]) {
        let before = (
            self.mean.clone(),
            self.sigma,
            self.cov.clone(),
            self.eig_vectors.clone(),
            self.eig_sqrt.clone(),
            self.path_c.clone(),
            self.path_sigma.clone(),
        );
        self.update(candidates, costs);
        let ok = self.state_is_sane();
        if !ok {
            (
                self.mean,
                self.sigma,
                self.cov,
                self.eig_vectors,
                self.eig_sqrt,
                self.path_c,
                self.path_sigma,
            ) = before;
            self.diverged = true;
        }
    }

    fn update(&mut self, candidates: &[Vec<f64>], costs: &[f64]) {
        let p = self.params.clone();
        let n = p.n;
        assert_eq!(candidates.len(), p.lambda);
        assert_eq!(costs.len(), p.lambda);
        let key = |c: f64| if c.is_nan() { f64::INFINITY } else { c };
        let mut order: Vec<usize> = (0..p.lambda).collect();
        // Stable sort: ties keep sampling order, so the ranking is deterministic.
        order.sort_by(|&a, &b| key(costs[a]).total_cmp(&key(costs[b])));
        self.evaluations = self.evaluations.saturating_add(p.lambda);
        let best = order[0];
        self.best_history.push(key(costs[best]));
        if key(costs[best]) < self.best_cost {
            self.best_cost = key(costs[best]);
            self.best_x = DVector::from_column_slice(&candidates[best]);
        }
        let old_mean = self.mean.clone();
        // y_i = (x_i - m) / sigma, sorted best first.
        let ys: Vec<DVector<f64>> = order
            .iter()
            .map(|&k| (DVector::from_column_slice(&candidates[k]) - &old_mean) / self.sigma)
            .collect();
        // y_w = sum_{i <= mu} w_i y_i;  m += c_m sigma y_w
        let mut y_w = DVector::zeros(n);
        for i in 0..p.mu {
            y_w += &ys[i] * p.weights[i];
        }
        self.mean = &old_mean + &y_w * (p.c_m * self.sigma);
        // p_sigma = (1 - c_s) p_sigma + sqrt(c_s (2 - c_s) mueff) C^-1/2 y_w
        let c_inv_sqrt_yw = self.inv_sqrt_mul(&y_w);
        self.path_sigma = &self.path_sigma * (1.0 - p.c_sigma)
            + c_inv_sqrt_yw * (p.c_sigma * (2.0 - p.c_sigma) * p.mueff).sqrt();
        let ps_norm = self.path_sigma.norm();
        let g = (self.generation + 1) as f64;
        // h_sigma: stall the rank-one path while |p_sigma| is large.
        let h_sigma = ps_norm / (1.0 - (1.0 - p.c_sigma).powf(2.0 * g)).sqrt()
            < (1.4 + 2.0 / (n as f64 + 1.0)) * p.chi_n;
        let h = if h_sigma { 1.0 } else { 0.0 };
        // p_c = (1 - c_c) p_c + h_sigma sqrt(c_c (2 - c_c) mueff) y_w
        self.path_c =
            &self.path_c * (1.0 - p.c_c) + &y_w * (h * (p.c_c * (2.0 - p.c_c) * p.mueff).sqrt());
        // w°_i = w_i (1 if w_i >= 0, else n / |C^-1/2 y_i|^2)
        let delta_h = (1.0 - h) * p.c_c * (2.0 - p.c_c);
        let sum_w = p.sum_weights();
        // C = (1 + c1 delta(h) - c1 - c_mu sum w) C + c1 p_c p_c^T + c_mu sum w°_i y_i y_i^T
        let mut cov = &self.cov * (1.0 + p.c1 * delta_h - p.c1 - p.c_mu * sum_w);
        cov.ger(p.c1, &self.path_c, &self.path_c, 1.0);
        for (i, y) in ys.iter().enumerate() {
            let w = p.weights[i];
            if w == 0.0 {
                continue;
            }
            let w_circ = if w >= 0.0 {
                w
            } else {
                let s = self.inv_sqrt_mul(y).norm_squared();
                w * n as f64 / s.max(1e-300)
            };
            cov.ger(p.c_mu * w_circ, y, y, 1.0);
        }
        // Keep C exactly symmetric.
        self.cov = (&cov + cov.transpose()) * 0.5;
        // sigma *= exp((c_s / d_s) (|p_sigma| / E|N(0,I)| - 1))
        self.sigma *= ((p.c_sigma / p.d_sigma) * (ps_norm / p.chi_n - 1.0)).exp();
        self.generation += 1;
        // Eigendecomposition, at most every lambda / ((c1 + c_mu) n 10) evaluations.
        let gap = (p.lambda as f64 / ((p.c1 + p.c_mu) * n as f64 * 10.0)).max(1.0);
        if self.evaluations.saturating_sub(self.eig_evaluations) as f64 >= gap {
            self.decompose();
        }
    }

    fn decompose(&mut self) {
        self.eig_evaluations = self.evaluations;
        // A covariance that is not finite (or whose decomposition does not converge: nalgebra's
        // unbounded iteration never ends on NaN) starts again from the identity, keeping sigma.
        let n = self.cov.nrows();
        let eig = if self.cov.iter().all(|v| v.is_finite()) {
            self.cov
                .clone()
                .try_symmetric_eigen(f64::EPSILON, 1000 * n.max(1))
        } else {
            None
        };
        let Some(eig) = eig else {
            self.diverged = true;
            self.cov = DMatrix::identity(n, n);
            self.eig_vectors = DMatrix::identity(n, n);
            self.eig_sqrt = DVector::from_element(n, 1.0);
            return;
        };
        self.eig_vectors = eig.eigenvectors;
        self.eig_sqrt = eig.eigenvalues.map(|v| v.max(1e-300).sqrt());
    }

    /// Ratio of the largest to the smallest axis of the distribution (sqrt of C's condition number).
    pub fn axis_ratio(&self) -> f64 {
        let max = self.eig_sqrt.max();
        let min = self.eig_sqrt.min();
        max / min
    }

    /// Why the run should stop, if it should.
    pub fn stop(&self) -> Option<StopReason> {
        let s = &self.stop_criteria;
        if self.evaluations >= s.max_evals {
            return Some(StopReason::MaxEvals(self.evaluations));
        }
        if self.best_cost <= s.target_cost {
            return Some(StopReason::TargetCost(self.best_cost));
        }
        if self.diverged {
            return Some(StopReason::NotFinite);
        }
        let n = self.n();
        let window = 10 + (30.0 * n as f64 / self.params.lambda as f64).ceil() as usize;
        if self.best_history.len() >= window {
            let recent = &self.best_history[self.best_history.len() - window..];
            let hi = recent.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let lo = recent.iter().cloned().fold(f64::INFINITY, f64::min);
            if hi.is_finite() && hi - lo < s.tolfun {
                return Some(StopReason::TolFun(hi - lo));
            }
        }
        let max_dev = (0..n)
            .map(|i| self.cov[(i, i)].sqrt())
            .fold(0.0f64, f64::max)
            .max(self.path_c.amax());
        if self.sigma * max_dev < s.tolx {
            return Some(StopReason::TolX(self.sigma * max_dev));
        }
        let cond = self.axis_ratio().powi(2);
        if cond > s.max_condition {
            return Some(StopReason::ConditionNumber(cond));
        }
        None
    }

    /// The state, for a checkpoint.
    pub fn state(&self) -> CmaState {
        CmaState {
            seed: self.seed,
            generation: self.generation,
            evaluations: self.evaluations,
            mean: self.mean.iter().cloned().collect(),
            sigma: self.sigma,
            cov: self.cov.as_slice().to_vec(),
            eig_vectors: self.eig_vectors.as_slice().to_vec(),
            eig_sqrt: self.eig_sqrt.iter().cloned().collect(),
            eig_evaluations: self.eig_evaluations,
            path_c: self.path_c.iter().cloned().collect(),
            path_sigma: self.path_sigma.iter().cloned().collect(),
            best_history: self.best_history.clone(),
            best_x: self.best_x.iter().cloned().collect(),
            best_cost: self.best_cost,
            diverged: self.diverged,
        }
    }

    /// Continues from a checkpointed state (with the same population size and weights).
    pub fn from_state(state: &CmaState, lambda: usize, active: bool) -> Self {
        let n = state.mean.len();
        Self {
            params: CmaParams::new(n, lambda, active),
            stop_criteria: StopCriteria::default(),
            seed: state.seed,
            generation: state.generation,
            evaluations: state.evaluations,
            mean: DVector::from_column_slice(&state.mean),
            sigma: state.sigma,
            cov: DMatrix::from_column_slice(n, n, &state.cov),
            eig_vectors: DMatrix::from_column_slice(n, n, &state.eig_vectors),
            eig_sqrt: DVector::from_column_slice(&state.eig_sqrt),
            eig_evaluations: state.eig_evaluations,
            path_c: DVector::from_column_slice(&state.path_c),
            path_sigma: DVector::from_column_slice(&state.path_sigma),
            best_history: state.best_history.clone(),
            best_x: DVector::from_column_slice(&state.best_x),
            best_cost: state.best_cost,
            diverged: state.diverged,
        }
    }
}
