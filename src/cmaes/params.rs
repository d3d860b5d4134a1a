//! Default strategy parameters (Hansen's tutorial, Table 1), with active (negative) weights.

use serde::{Deserialize, Serialize};

/// CMA-ES constants for a problem of dimension `n` and population `lambda`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CmaParams {
    /// Dimension.
    pub n: usize,
    /// Population size lambda.
    pub lambda: usize,
    /// Number of parents mu = floor(lambda / 2).
    pub mu: usize,
    /// Recombination weights, best first: mu positive (sum 1), then negative (active CMA) or zero.
    pub weights: Vec<f64>,
    /// Variance-effective selection mass of the positive weights.
    pub mueff: f64,
    /// The same for the negative weights.
    pub mueff_minus: f64,
    /// Cumulation constant of the rank-one evolution path.
    pub c_c: f64,
    /// Cumulation constant of the step-size path.
    pub c_sigma: f64,
    /// Step-size damping.
    pub d_sigma: f64,
    /// Rank-one learning rate.
    pub c1: f64,
    /// Rank-mu learning rate.
    pub c_mu: f64,
    /// Scale of the negative weights, min(alpha_mu-, alpha_mueff-, alpha_posdef-).
    pub alpha_min: f64,
    /// E|N(0, I)|.
    pub chi_n: f64,
    /// Mean learning rate.
    pub c_m: f64,
}

impl CmaParams {
    /// Default population size `4 + floor(3 ln n)`.
    pub fn default_lambda(n: usize) -> usize {
        4 + (3.0 * (n as f64).ln()).floor() as usize
    }

    /// The tutorial's defaults; `active` switches the negative weights on (default) or off.
    pub fn new(n: usize, lambda: usize, active: bool) -> Self {
        assert!(n >= 1 && lambda >= 2, "CMA-ES needs n >= 1 and lambda >= 2");
        let nf = n as f64;
        let mu = lambda / 2;
        // w'_i = ln((lambda + 1) / 2) - ln i
        let raw: Vec<f64> = (1..=lambda)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let pos = &raw[..mu];
        let neg = &raw[mu..];
        let sum_pos: f64 = pos.iter().sum();
        let mueff = sum_pos * sum_pos / pos.iter().map(|w| w * w).sum::<f64>();
        let sum_neg: f64 = neg.iter().sum();
        let sq_neg: f64 = neg.iter().map(|w| w * w).sum();
        let mueff_minus = if sq_neg > 0.0 {
            sum_neg * sum_neg / sq_neg
        } else {
            0.0
        };
        let c_c = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
        // Tutorial: c_s = (mueff + 2) / (n + mueff + 5). Capped at 1/2 as pycma 4.6 does; the cap
        // only binds for large populations (mueff > n).
        let c_sigma = ((mueff + 2.0) / (nf + mueff + 5.0)).min(0.5);
        let c1 = 2.0 / ((nf + 1.3).powi(2) + mueff);
        let c_mu = (1.0 - c1).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((nf + 2.0).powi(2) + mueff));
        // Tutorial: d_s = 1 + 2 max(0, sqrt((mueff - 1) / (n + 1)) - 1) + c_s. pycma 4.6 scales the
        // square root by f(n) = max(1, 3 (1 - 2^(-n/9))), which damps the step size more for large
        // populations and is 0 inside the max for default populations (the tutorial's values).
        let inner = (3.0 * (1.0 - 0.5f64.powf(nf / 9.0))).max(1.0);
        let d_sigma =
            1.0 + 2.0 * (inner * ((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let alpha_mu_minus = 1.0 + c1 / c_mu;
        let alpha_mueff_minus = 1.0 + 2.0 * mueff_minus / (mueff + 2.0);
        let alpha_posdef_minus = (1.0 - c1 - c_mu) / (nf * c_mu);
        let alpha_min = alpha_mu_minus
            .min(alpha_mueff_minus)
            .min(alpha_posdef_minus);
        let sum_abs_neg: f64 = neg.iter().map(|w| w.abs()).sum();
        let weights = raw
            .iter()
            .enumerate()
            .map(|(i, &w)| {
                if i < mu {
                    w / sum_pos
                } else if active && sum_abs_neg > 0.0 {
                    alpha_min * w / sum_abs_neg
                } else {
                    0.0
                }
            })
            .collect();
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Self {
            n,
            lambda,
            mu,
            weights,
            mueff,
            mueff_minus,
            c_c,
            c_sigma,
            d_sigma,
            c1,
            c_mu,
            alpha_min,
            chi_n,
            c_m: 1.0,
        }
    }

    /// Sum of all weights (1 - alpha_min with active weights).
    pub fn sum_weights(&self) -> f64 {
        self.weights.iter().sum()
    }
}
