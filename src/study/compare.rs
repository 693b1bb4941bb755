//! Accuracy against cost: the rows of `stir cost` (`cost.csv`), the speed ratio of two methods
//! at equal error, and the paired difference of two results on the same realizations.
//!
//! # Error and bias
//! Each row is one run of one method at one budget: its estimate of the long-time `D` with
//! the standard error it reports, and its wall time. Its `bias` is `estimate − reference`,
//! where the reference is the most precise estimate of the comparison (the row with the
//! smallest standard error); the plotted error is `√(stderr² + bias²)`, what a user of that
//! row would see against the best answer available.
//!
//! # Speed ratio at equal error
//! A statistical error falls as `c/√wall`; each method's constant `c = stderr·√wall` is taken
//! from its largest budget (the one least affected by start-up costs). The wall times needed
//! for one error `σ` are `(c/σ)²`, so the ratio of two methods' wall times at equal error is
//! `(c_a/c_b)²`, whatever `σ`. This is the statistical part only: a biased method (time
//! stepping at a finite `dt`) reaches an error below its bias at no cost.

use serde::Serialize;

use crate::measure::msd::{BoxSums, MsdResult};
use crate::stats::Estimate;

/// One row of `cost.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CostRow {
    /// `drr`, `events` or `timestep`.
    pub method: String,
    /// Samples (drr) or realizations (events, timestep).
    pub budget: u64,
    /// Long-time diffusivity `D` (length²/time).
    pub estimate: f64,
    /// Its standard error (length²/time).
    pub stderr: f64,
    /// `estimate − reference` (module docs; length²/time).
    pub bias: f64,
    /// Wall time of the run (s).
    pub wall_s: f64,
}

impl CostRow {
    /// The row of `method` at `budget`: estimate `d` (length²/time) in `wall_s` seconds, its
    /// bias not yet set.
    pub fn new(method: &str, budget: u64, d: Estimate, wall_s: f64) -> CostRow {
        CostRow {
            method: method.to_string(),
            budget,
            estimate: d.value,
            stderr: d.stderr,
            bias: 0.0,
            wall_s,
        }
    }

    /// `√(stderr² + bias²)` (length²/time).
    pub fn error(&self) -> f64 {
        self.stderr.hypot(self.bias)
    }
}

/// Set every row's bias against the most precise row (smallest positive stderr); returns the
/// reference row's index, or `None` when no row has a positive finite standard error.
pub fn set_bias(rows: &mut [CostRow]) -> Option<usize> {
    let best = rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.stderr.is_finite() && r.stderr > 0.0 && r.estimate.is_finite())
        .min_by(|a, b| a.1.stderr.total_cmp(&b.1.stderr))
        .map(|(i, _)| i)?;
    let reference = rows[best].estimate;
    for r in rows.iter_mut() {
        r.bias = r.estimate - reference;
    }
    Some(best)
}

/// `stderr·√wall` of `method`'s largest budget (module docs), if it has a usable row.
pub fn error_constant(rows: &[CostRow], method: &str) -> Option<f64> {
    rows.iter()
        .filter(|r| r.method == method && r.stderr > 0.0 && r.wall_s > 0.0)
        .max_by_key(|r| r.budget)
        .map(|r| r.stderr * r.wall_s.sqrt())
        .filter(|c| c.is_finite())
}

/// How many times longer method `slow` runs than method `fast` for the same statistical
/// error: `(c_slow/c_fast)²` (module docs).
pub fn speed_ratio(rows: &[CostRow], fast: &str, slow: &str) -> Option<f64> {
    let (f, s) = (error_constant(rows, fast)?, error_constant(rows, slow)?);
    let r = (s / f).powi(2);
    r.is_finite().then_some(r)
}

/// `D_a − D_b` for two results over the same realizations (same indices, same seed: the same
/// swimmers), with its jackknife standard error over realizations, which keeps their
/// correlation: far smaller than the two errors combined when the results differ little.
/// `None` without a fit in both, or with fewer than three common realizations.
pub fn paired_difference(a: &MsdResult, b: &MsdResult) -> Option<Estimate> {
    let d = |r: &MsdResult| r.fit.map(|f| f.d);
    let full = d(a)? - d(b)?;
    let (pa, pb) = (&a.per_realization, &b.per_realization);
    let n = pa.len();
    if n < 3 || pb.len() != n || pa.iter().zip(pb).any(|(x, y)| x.index != y.index) {
        return None;
    }
    let leave_out = |res: &MsdResult, i: usize| {
        let mut per = res.per_realization.clone();
        per.remove(i);
        MsdResult::assemble(res.meta.clone(), per).fit.map(|f| f.d)
    };
    let mut parts = Vec::with_capacity(n);
    for i in 0..n {
        parts.push(leave_out(a, i)? - leave_out(b, i)?);
    }
    let mean = parts.iter().sum::<f64>() / n as f64;
    let var = parts.iter().map(|x| (x - mean).powi(2)).sum::<f64>() * (n as f64 - 1.0) / n as f64;
    let e = Estimate {
        value: full,
        stderr: var.sqrt(),
    };
    (e.value.is_finite() && e.stderr.is_finite()).then_some(e)
}

/// `MSD_a(t_m) − MSD_b(t_m)` for two results over the same realizations, with the standard
/// error of the mean of the per-realization differences (length²). `None` with fewer than two
/// common realizations.
pub fn paired_msd_difference(a: &MsdResult, b: &MsdResult, m: usize) -> Option<Estimate> {
    let (pa, pb) = (&a.per_realization, &b.per_realization);
    let n = pa.len();
    if n < 2 || pb.len() != n || pa.iter().zip(pb).any(|(x, y)| x.index != y.index) {
        return None;
    }
    let (ba, bb) = (BoxSums::of(pa), BoxSums::of(pb));
    let d: Vec<f64> = ba
        .iter()
        .zip(&bb)
        .map(|(x, y)| x.mean(m)[0] - y.mean(m)[0])
        .collect();
    let mean = d.iter().sum::<f64>() / n as f64;
    let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0);
    let e = Estimate {
        value: mean,
        stderr: (var / n as f64).sqrt(),
    };
    (e.value.is_finite() && e.stderr.is_finite()).then_some(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(method: &str, budget: u64, estimate: f64, stderr: f64, wall_s: f64) -> CostRow {
        CostRow {
            method: method.into(),
            budget,
            estimate,
            stderr,
            bias: 0.0,
            wall_s,
        }
    }

    #[test]
    fn ratio_and_bias_follow_the_definitions() {
        let mut rows = vec![
            row("events", 2, 1.0, 0.4, 0.01),
            row("events", 8, 1.1, 0.2, 0.04),
            row("timestep", 2, 1.3, 0.3, 10.0),
        ];
        assert_eq!(set_bias(&mut rows), Some(1));
        assert!((rows[2].bias - 0.2).abs() < 1e-12);
        assert_eq!(rows[1].bias, 0.0);
        // c_events = 0.2·√0.04 = 0.04, c_timestep = 0.3·√10: ratio (0.3·√10/0.04)².
        let r = speed_ratio(&rows, "events", "timestep").unwrap();
        assert!((r - 0.09 * 10.0 / 0.0016).abs() < 1e-9 * r);
        assert_eq!(speed_ratio(&rows, "drr", "timestep"), None);
    }
}
