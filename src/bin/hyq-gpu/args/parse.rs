//! The value parsers of the command line's numbers: each says what it accepts.

/// A finite number greater than zero.
pub(super) fn positive(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|e| format!("{e}"))?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("must be a positive finite number, got {v}"))
    }
}

/// A finite number greater than or equal to zero.
pub(super) fn non_negative(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|e| format!("{e}"))?;
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("must be a finite number >= 0, got {v}"))
    }
}

/// A whole number of at least 1.
pub(super) fn at_least_one(s: &str) -> Result<usize, String> {
    let v: usize = s.parse().map_err(|e| format!("{e}"))?;
    if v >= 1 {
        Ok(v)
    } else {
        Err("must be at least 1".to_string())
    }
}

/// A CMA-ES population: at least two candidates to rank.
pub(super) fn population(s: &str) -> Result<usize, String> {
    let v: usize = s.parse().map_err(|e| format!("{e}"))?;
    if v < 2 {
        Err(format!("--pop must be at least 2, got {v}"))
    } else if v > hyq_gpu::task::MAX_POPULATION {
        Err(format!(
            "--pop must be at most {}, got {v}",
            hyq_gpu::task::MAX_POPULATION
        ))
    } else {
        Ok(v)
    }
}

/// A whole number in `[lo, hi]`.
pub(super) fn bounded(s: &str, lo: usize, hi: usize) -> Result<usize, String> {
    let v: usize = s.parse().map_err(|e| format!("{e}"))?;
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(format!("must be between {lo} and {hi}, got {v}"))
    }
}

/// A rollout budget.
pub(super) fn budget(s: &str) -> Result<usize, String> {
    bounded(s, 1, hyq_gpu::task::MAX_EVALS)
}

/// Worker threads (0: every core).
pub(super) fn threads(s: &str) -> Result<usize, String> {
    bounded(s, 0, 1024)
}

/// Physics substeps per control step.
pub(super) fn substeps(s: &str) -> Result<usize, String> {
    bounded(s, 1, hyq_gpu::task::MAX_SUBSTEPS)
}

/// A finite number in `(0, hi]`.
pub(super) fn positive_at_most(s: &str, hi: f64) -> Result<f64, String> {
    let v = positive(s)?;
    if v <= hi {
        Ok(v)
    } else {
        Err(format!("must be at most {hi}, got {v}"))
    }
}

/// An export rate in Hz (at most 1 MHz).
pub(super) fn rate(s: &str) -> Result<f64, String> {
    positive_at_most(s, 1e6)
}

/// Seconds of the balancing hold (at most 1000 s).
pub(super) fn balance_seconds(s: &str) -> Result<f64, String> {
    let v = non_negative(s)?;
    if v <= 1000.0 {
        Ok(v)
    } else {
        Err(format!("must be at most 1000 s, got {v}"))
    }
}
