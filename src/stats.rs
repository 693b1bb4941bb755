//! Tallies and estimates with standard errors.
//!
//! A [`Tally`] keeps `n`, `Σx` and `Σx²` (the OpenMC habit): tallies from blocks or
//! realizations merge exactly by addition, so runs can be split, checkpointed and merged.
//! Means and standard errors are derived only at the end.

use serde::{Deserialize, Serialize};

/// Running sums of one scalar observable.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Tally {
    /// Number of samples.
    pub n: u64,
    /// Σ x.
    pub sum: f64,
    /// Σ x².
    pub sum_sq: f64,
}

impl Tally {
    /// Add one sample.
    #[inline]
    pub fn push(&mut self, x: f64) {
        self.n += 1;
        self.sum += x;
        self.sum_sq += x * x;
    }

    /// Merge another tally into this one (exact: sums add).
    #[inline]
    pub fn merge(&mut self, other: &Tally) {
        self.n += other.n;
        self.sum += other.sum;
        self.sum_sq += other.sum_sq;
    }

    /// Sample mean (0 when empty).
    pub fn mean(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            self.sum / self.n as f64
        }
    }

    /// Unbiased sample variance (0 with fewer than two samples).
    pub fn variance(&self) -> f64 {
        if self.n < 2 {
            return 0.0;
        }
        let n = self.n as f64;
        let m = self.sum / n;
        ((self.sum_sq - n * m * m) / (n - 1.0)).max(0.0)
    }

    /// Standard error of the mean, `sqrt(var / n)`. Infinite with fewer than two samples,
    /// because a single sample says nothing about its spread; callers print it as such.
    pub fn stderr(&self) -> f64 {
        if self.n < 2 {
            return f64::INFINITY;
        }
        (self.variance() / self.n as f64).sqrt()
    }
}

/// Covariance tally of two observables sampled together (for ratios and differences of
/// correlated estimates).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PairTally {
    /// Tally of the first observable.
    pub x: Tally,
    /// Tally of the second observable.
    pub y: Tally,
    /// Σ x y.
    pub sum_xy: f64,
}

impl PairTally {
    /// Add one joint sample.
    #[inline]
    pub fn push(&mut self, x: f64, y: f64) {
        self.x.push(x);
        self.y.push(y);
        self.sum_xy += x * y;
    }

    /// Merge (exact).
    pub fn merge(&mut self, o: &PairTally) {
        self.x.merge(&o.x);
        self.y.merge(&o.y);
        self.sum_xy += o.sum_xy;
    }

    /// Sample covariance of x and y.
    pub fn covariance(&self) -> f64 {
        let n = self.x.n;
        if n < 2 {
            return 0.0;
        }
        let nf = n as f64;
        (self.sum_xy - nf * self.x.mean() * self.y.mean()) / (nf - 1.0)
    }

    /// Standard error of `mean(x) − mean(y)`.
    pub fn diff_stderr(&self) -> f64 {
        let n = self.x.n;
        if n < 2 {
            return f64::INFINITY;
        }
        let v = self.x.variance() + self.y.variance() - 2.0 * self.covariance();
        (v.max(0.0) / n as f64).sqrt()
    }
}

/// A value with its standard error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// Point estimate.
    pub value: f64,
    /// One standard error.
    pub stderr: f64,
}

impl Estimate {
    /// Multiply value and error by a constant.
    pub fn scaled(self, c: f64) -> Estimate {
        Estimate {
            value: self.value * c,
            stderr: self.stderr * c.abs(),
        }
    }
}

/// Two-sided Student-t quantile `t_{1−α/2, ν}` (e.g. `alpha = 0.05` for a 95% interval).
pub fn student_t_quantile(alpha: f64, dof: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    if dof.is_nan() || dof <= 0.0 {
        return f64::INFINITY;
    }
    if dof > 1e7 {
        use statrs::distribution::Normal;
        return Normal::new(0.0, 1.0)
            .expect("standard normal")
            .inverse_cdf(1.0 - alpha / 2.0);
    }
    StudentsT::new(0.0, 1.0, dof)
        .expect("dof > 0 checked")
        .inverse_cdf(1.0 - alpha / 2.0)
}

/// Ordinary least-squares line `y = c0 + c1 x`; returns `(c0, c1)`, or `None` with fewer than
/// two distinct abscissae.
pub fn fit_line(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let n = x.len().min(y.len());
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let mx = x[..n].iter().sum::<f64>() / nf;
    let my = y[..n].iter().sum::<f64>() / nf;
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for i in 0..n {
        sxx += (x[i] - mx) * (x[i] - mx);
        sxy += (x[i] - mx) * (y[i] - my);
    }
    if sxx.is_nan() || sxx <= 0.0 {
        return None;
    }
    let c1 = sxy / sxx;
    Some((my - c1 * mx, c1))
}

/// Jackknife estimate and standard error of a statistic `f` over `m` groups:
/// `f_all` is `f` on all groups and `f_loo[g]` is `f` with group `g` left out.
pub fn jackknife(f_all: f64, f_loo: &[f64]) -> Estimate {
    let m = f_loo.len();
    if m < 2 {
        return Estimate {
            value: f_all,
            stderr: f64::INFINITY,
        };
    }
    let mf = m as f64;
    let mean_loo = f_loo.iter().sum::<f64>() / mf;
    let var = f_loo.iter().map(|v| (v - mean_loo).powi(2)).sum::<f64>() * (mf - 1.0) / mf;
    Estimate {
        value: f_all,
        stderr: var.sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tally_merge_is_exact_and_stderr_matches_definition() {
        let xs = [1.0, 2.0, 4.0, 8.0];
        let mut a = Tally::default();
        let mut b = Tally::default();
        let mut all = Tally::default();
        for (i, x) in xs.iter().enumerate() {
            all.push(*x);
            if i < 2 {
                a.push(*x)
            } else {
                b.push(*x)
            }
        }
        a.merge(&b);
        assert_eq!(a, all);
        let m = 15.0 / 4.0;
        let var = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / 3.0;
        assert!((all.stderr() - (var / 4.0).sqrt()).abs() < 1e-14);
    }

    #[test]
    fn fit_line_recovers_slope() {
        let x = [0.0, 1.0, 2.0, 3.0];
        let y: Vec<f64> = x.iter().map(|v| 2.0 + 3.0 * v).collect();
        let (c0, c1) = fit_line(&x, &y).unwrap();
        assert!((c0 - 2.0).abs() < 1e-12 && (c1 - 3.0).abs() < 1e-12);
    }

    #[test]
    fn t_quantile_known_values() {
        assert!((student_t_quantile(0.05, 1e9) - 1.959964).abs() < 1e-5);
        assert!((student_t_quantile(0.05, 10.0) - 2.228139).abs() < 1e-5);
    }
}
