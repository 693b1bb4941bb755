//! Log-spaced grids, the one place they are made: the scene's time and sweep grids
//! ([`log_grid`], by number of points), the displacement-distribution prediction's `q` grids
//! and thresholds ([`log_grid_per_decade`], by density per decade), and the plots' curves and
//! ticks (their steps, [`exp_step`] and [`pow_step`]).
//!
//! The two steps are the two roundings the recorded outputs were made with: `lo · e^{r i/n}`
//! with `r = ln(hi/lo)` ([`exp_step`]: the scene's grids, the plots' axes) and
//! `lo · (hi/lo)^{i/n}` ([`pow_step`]: the prediction's grids, its plots' reference curves).
//! A point of one can differ from the same point of the other in the last bit, and the grids
//! are inputs of the results (the times of `msd.csv`, the nodes of the Filon inversion), so
//! each use keeps its step.

/// Point `i` of `n` steps from `lo` with log-ratio `r = ln(hi/lo)`: `lo · e^{r i/n}`.
#[inline]
pub fn exp_step(lo: f64, r: f64, i: usize, n: usize) -> f64 {
    lo * (r * i as f64 / n as f64).exp()
}

/// Point `i` of `n` steps from `lo` to `hi`: `lo · (hi/lo)^{i/n}`.
#[inline]
pub fn pow_step(lo: f64, hi: f64, i: usize, n: usize) -> f64 {
    lo * (hi / lo).powf(i as f64 / n as f64)
}

/// `points` log-spaced values from `from` to `to` (both > 0, `from ≤ to`), the last exactly
/// `to`, sorted and deduplicated.
pub fn log_grid(from: f64, to: f64, points: usize) -> Vec<f64> {
    let mut v: Vec<f64> = if points <= 1 || from == to {
        vec![from]
    } else {
        // `to/from` overflows for grids spanning more than the f64 range (1e-300 to 1e300),
        // where the logarithms' difference does not (the quotient's form is kept otherwise:
        // it is what every recorded grid was made with).
        let q = to / from;
        let r = if q.is_finite() {
            q.ln()
        } else {
            to.ln() - from.ln()
        };
        // The last point is pushed below as exactly `to`.
        (0..points - 1)
            .map(|i| exp_step(from, r, i, points - 1).clamp(from, to))
            .collect()
    };
    v.push(to);
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// Log-spaced grid from `lo` to `hi` (both > 0, `lo < hi`) at `per_decade` points per decade:
/// `n = ⌈log₁₀(hi/lo) · per_decade⌉` (at least 1) intervals, `n + 1` points, the first
/// exactly `lo`, the last `hi` to rounding.
pub fn log_grid_per_decade(lo: f64, hi: f64, per_decade: f64) -> Vec<f64> {
    let n = ((hi / lo).log10() * per_decade).ceil().max(1.0) as usize;
    (0..=n).map(|i| pow_step(lo, hi, i, n)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_are_log_spaced_with_exact_ends() {
        let g = log_grid(1e-2, 10.0, 13);
        assert_eq!((g.len(), g[0], g[12]), (13, 1e-2, 10.0));
        assert!(g
            .windows(2)
            .all(|w| (w[1] / w[0] - 10f64.powf(0.25)).abs() < 1e-12));
        assert_eq!(log_grid(3.0, 3.0, 5), [3.0]);
        let p = log_grid_per_decade(1e-3, 1e3, 4.0);
        assert_eq!((p.len(), p[0]), (25, 1e-3));
        assert!((p[24] - 1e3).abs() < 1e-9);
        assert!(p
            .windows(2)
            .all(|w| (w[1] / w[0] - 10f64.powf(0.25)).abs() < 1e-12));
    }
}
