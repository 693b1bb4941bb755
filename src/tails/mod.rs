//! Tail statistics of displacement distributions, with honest confidence intervals.
//!
//! stir records displacement histograms per realization. A realization (one box) is the unit
//! of independent resampling, because tracers stirred by the same swimmers are correlated.
//! The input here is therefore a list of **groups**, each a list of [`Weighted`] points
//! `(x, count)`: histogram bins with a representative value `x`, or raw samples with count 1.
//! The values are magnitudes (|displacement|, in the caller's length unit), so `x ≥ 0`.
//!
//! # Tail exponent ([`fit_tail`])
//!
//! The density is modelled as `p(x) ∝ x^{−α}` on `x_min ≤ x (≤ x_max)`, following
//! Clauset, Shalizi & Newman, *Power-law distributions in empirical data*, SIAM Review 51,
//! 661 (2009) ("CSN"):
//!
//! - **Estimator at a fixed threshold.** Writing `t = ln(x/x_min)`, a power law is an
//!   exponential law of `t` with rate `λ = α − 1`. Without an upper cut-off the MLE is the
//!   Hill (1975) estimator `α̂ = 1 + n / Σ ln(x_i/x_min)` (CSN eq. 3.1, [`hill`]). With an
//!   upper cut-off `x_max` (stir's exclusion radius bounds a run's displacement) `t` is a
//!   truncated exponential on `[0, ln(x_max/x_min)]` and the MLE solves
//!   `mean(t) = 1/λ − L/(e^{λL} − 1)` numerically ([`power_law_mle`]); `α ≤ 1` is then allowed.
//! - **Choice of `x_min`.** CSN choose `x_min` minimising the Kolmogorov–Smirnov distance
//!   between the empirical tail CDF and the fitted one. Candidates here are the data values
//!   whose tail holds a count on a geometric grid from `n_tail_min` up to all points
//!   ([`TailConfig::n_candidates`] of them), so a fit costs `O(n_candidates × evaluated points)`
//!   whatever the total count. Two adaptations for histogram data:
//!   1. *Continuity correction.* The model's lower bound is not the smallest tail value but
//!      the midpoint between it and the next smaller value present ([`TailFit::x_lower`]). For
//!      binned data that is the bin edge (it is exact for rounding to nearest, and for any
//!      fixed position of the representative value in bins of constant relative width); for
//!      raw continuous samples the shift is a fraction of one order-statistic gap (a bias of
//!      `O(1/n)`, below the MLE's own). When the tail starts at the smallest value, half the
//!      gap to the next larger value is used instead (at most `x_min/2`): every value then
//!      stands for the interval halfway to its neighbours. A distribution with a hard lower
//!      edge inside its lowest bin breaks that reading by up to half a bin.
//!   2. *Mid-jump KS.* The empirical CDF at a value with count `c` is taken halfway up its
//!      jump. Otherwise a bin holding a fraction `α × 10⁻³` of the tail would add that
//!      jump to the distance and push `x_min` away from dense regions. For raw data this
//!      lowers the usual KS distance by `1/(2n)` only.
//!
//!   The distance is evaluated at every distinct value when the tail holds fewer than
//!   `1/ks_resolution` points; beyond that, at a subset whose gaps each hold at most a
//!   fraction `ks_resolution` of the mass above them, which bounds the error of the distance
//!   by `ks_resolution` (and in practice by `√ks_resolution` times its sampling noise).
//! - **Stability check** (a departure from CSN; [`TailConfig::stability`], default on).
//!   Minimising KS picks `x_min` too low when the power law is only asymptotic (Drees,
//!   Janßen, Resnick & Wang, SIAM J. Math. Data Sci. 2, 2020): for a Student-t with ν = 3
//!   (density `∝ x^{−4}(1 + 3/x²)^{−2}`, local exponent `4x²/(3 + x²)`) plain CSN gives
//!   `α̂ ≈ 3.7–3.9`, and its 95% interval covers 4 in half the samples or fewer (31/60 at
//!   2·10⁴ points, 7/16 at 2·10⁵, 0/4 at 10⁶). So each candidate tail is also fitted on its top quarter (by count), and
//!   the candidate is admissible only if the two exponents agree:
//!   `|α̂_top − α̂| ≤ z σ`, with `σ² = Var(α̂_top) − Var(α̂)` (nested MLEs under a pure power
//!   law, from the Fisher information) and `z` the two-sided normal quantile at the given
//!   significance. A pure power law passes 90% of the time at 0.1, which widens its interval
//!   by about a third but leaves coverage unchanged; for ν = 3 coverage rises to 43/60,
//!   14/16 and 4/4 at those sizes (a residual bias of about one standard error remains: a
//!   threshold chosen from the data cannot remove an unknown second-order term completely). Tails under 80 points are not tested. If no
//!   candidate passes, the KS-best one is used and marked unstable ([`TailFit::stable`]).
//! - **Confidence interval.** A percentile bootstrap ([`TailConfig::replicates`] replicates):
//!   groups are drawn with replacement, their points merged, and the whole fit — including the
//!   choice of `x_min` — repeated (CSN §3.5 do the same with points). Replicate `b` draws from
//!   `rng::stream(seed, Purpose::Resample, b)`, so the interval is a deterministic function of
//!   the data and the seed, whatever the thread count. With a single group there is nothing to
//!   resample but points, which is only right if the points are independent;
//!   [`Bootstrap::resampling`] says which was done.
//! - **Power law or exponential?** On the selected tail, the Vuong (1989) normalised
//!   log-likelihood ratio of the power law against an exponential tail `p ∝ e^{−μx}` (both
//!   fitted, both truncated at `x_max` when there is one; CSN §5) decides the sign, with the
//!   two-sided p-value saying whether that sign means anything. The CSN goodness-of-fit
//!   p-value comes from the semi-parametric bootstrap (CSN §4.1): synthetic data sets draw
//!   the tail from the fitted law and the rest from the data, and are refitted (`x_min`
//!   included); `p` is the fraction whose KS distance reaches the observed one. For
//!   histogram data (at least 8 points per distinct tail value) the synthetic tail is drawn
//!   on the data's own values, each taking the model mass between the midpoints to its
//!   neighbours, so that synthetic and real data are binned alike and a replicate costs
//!   `O(distinct values)`; otherwise synthetic tail values are continuous draws. With a
//!   fixed `x_min` the p-value is uniform under the null (tested); with the `x_min` scan it
//!   came out conservative in our simulations (300 samples of 1000 points: pure Pareto
//!   `P(p < 0.1) ≈ 0.04–0.05`, `P(p < 0.5) ≈ 0.36`; uniform body with a Pareto tail 0.05 and
//!   0.40). It thus rarely rejects a true power law, at some cost in power.
//!   The rule, applied in this order with `s = TailConfig::significance` (default 0.1, CSN's):
//!   1. exponential favoured (`R < 0`, `p_Vuong < s`) → [`Verdict::Exponential`] and
//!      [`TailFit::exponential_preferred`];
//!   2. goodness-of-fit computed and `p_gof < s`, or no candidate tail stable →
//!      [`Verdict::NotPowerLaw`];
//!   3. power law favoured (`R > 0`, `p_Vuong < s`) → [`Verdict::PowerLaw`];
//!   4. otherwise [`Verdict::Undecided`]: the data cannot tell a power law from an exponential
//!      on this tail.
//!
//!   `alpha` and its interval are always returned, but they describe a power-law tail only
//!   under [`Verdict::PowerLaw`] ([`TailFit::supported_interval`] returns the interval only
//!   then). Far out, an exponential tail mimics a power law of exponent `1 + μ x_min` over
//!   the short range the data reach, so `α̂` alone cannot be trusted: the KS scan then picks
//!   a short tail (tens to hundreds of points) on which the two models are hard to tell
//!   apart, and the verdict is `Exponential` or `Undecided`, never `PowerLaw` unless the data
//!   really favour it. Conversely a true power law is sometimes `NotPowerLaw` (the
//!   goodness-of-fit test's false rejections, above) or `Undecided` (short tails).
//!
//! # Moments ([`moments`])
//!
//! Excess kurtosis `⟨x⁴⟩/⟨x²⟩² − 3` of a symmetric variable from its magnitudes, and the
//! mass beyond three standard deviations `P(|x| > 3σ)`, `σ² = ⟨x²⟩`, to compare with the
//! Gaussian [`GAUSSIAN_MASS_BEYOND_3SIGMA`]. Errors are delete-one-group jackknife errors
//! ([`crate::stats::jackknife`]); with a single group, the points are split at random into
//! blocks and the blocks are deleted instead (a delete-d jackknife, which unlike the
//! delete-one jackknife stays consistent for the non-smooth mass beyond 3σ).
//!
//! # Helpers
//!
//! [`merge`] pools groups into sorted distinct values with summed counts; [`ccdf`] gives the
//! empirical complementary CDF.

mod bootstrap;
mod compare;
mod data;
mod fit;
mod mle;
mod moments;

use serde::{Deserialize, Serialize};

pub use data::{ccdf, merge};
pub use fit::{fit_tail, hill, power_law_mle};
pub use moments::{moments, ErrorBlocks, MomentStats, GAUSSIAN_MASS_BEYOND_3SIGMA};

/// One weighted point: a value `x ≥ 0` (a displacement magnitude, in the caller's length
/// unit) seen `count` times.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Weighted {
    /// The value (a histogram bin's representative value, or a raw sample).
    pub x: f64,
    /// How many samples have this value.
    pub count: u64,
}

impl From<(f64, u64)> for Weighted {
    fn from((x, count): (f64, u64)) -> Self {
        Weighted { x, count }
    }
}

/// Why a tail statistic could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TailError {
    /// No point with a nonzero count.
    #[error("no data: no point with a nonzero count")]
    Empty,
    /// A value that is negative, NaN or infinite.
    #[error(
        "invalid value x = {x} (point {index} of group {group}): values must be finite and ≥ 0"
    )]
    InvalidValue {
        /// Group index.
        group: usize,
        /// Point index inside the group.
        index: usize,
        /// The offending value.
        x: f64,
    },
    /// The total count exceeds 2⁵³, beyond which counts are not exact as `f64`.
    #[error("total count exceeds 2^53")]
    TooManyPoints,
    /// Fewer points than the statistic needs.
    #[error("too few points: {have} usable, {need} needed")]
    TooFewPoints {
        /// Usable count.
        have: u64,
        /// Required count.
        need: u64,
    },
    /// The data admit no finite answer (identical values, zero variance, ...).
    #[error("degenerate data: {0}")]
    Degenerate(&'static str),
    /// A configuration value out of range.
    #[error("invalid configuration: {0}")]
    InvalidConfig(&'static str),
    /// Too many bootstrap replicates could not be fitted for the interval to be trusted.
    #[error("bootstrap failed: {failed} of {replicates} replicates could not be fitted")]
    BootstrapFailed {
        /// Replicates without a fit.
        failed: usize,
        /// Replicates attempted.
        replicates: usize,
    },
}

impl crate::error::Classify for TailError {
    /// A tail statistic the data cannot give is a failure of the run, not of its input.
    fn class(&self) -> crate::error::ErrorClass {
        crate::error::ErrorClass::Runtime
    }
}

/// Settings of [`fit_tail`]. `Default` gives the values documented on each field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TailConfig {
    /// Smallest tail count (summed weights) a candidate `x_min` may leave. Default 50.
    pub n_tail_min: u64,
    /// Number of candidate `x_min`, geometric in tail count. Default 100.
    pub n_candidates: usize,
    /// Upper cut-off (same unit as `x`): fit the truncated power law on `[x_min, x_max]` and
    /// ignore larger values. Default `None` (no cut-off).
    pub x_max: Option<f64>,
    /// Bootstrap replicates for the interval (at least 20). Default 200.
    pub replicates: usize,
    /// Confidence level of the interval, in (0, 1). Default 0.95.
    pub level: f64,
    /// Seed of the resampling streams. Default 0.
    pub seed: u64,
    /// Semi-parametric bootstrap replicates for the goodness-of-fit p-value (each costs
    /// one refit, like an interval replicate); 0 skips the test. Default 100, enough to
    /// decide `p < 0.1` (the p-value's own Monte-Carlo error is `√(p(1−p)/replicates)`).
    pub gof_replicates: usize,
    /// Resolution of the KS distance (see the module docs), in (0, 0.1]. Default 1e-3.
    pub ks_resolution: f64,
    /// Significance level of the verdict's tests, in (0, 1). Default 0.1 (CSN's).
    pub significance: f64,
    /// Significance of the threshold-stability check on candidate tails, in (0, 1); `None`
    /// is plain CSN. Default `Some(0.1)`.
    pub stability: Option<f64>,
}

impl Default for TailConfig {
    fn default() -> Self {
        TailConfig {
            n_tail_min: 50,
            n_candidates: 100,
            x_max: None,
            replicates: 200,
            level: 0.95,
            seed: 0,
            gof_replicates: 100,
            ks_resolution: 1e-3,
            significance: 0.1,
            stability: Some(0.1),
        }
    }
}

/// Power-law MLE at a fixed threshold ([`hill`], [`power_law_mle`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PowerLawMle {
    /// Density exponent `α̂` in `p(x) ∝ x^{−α}`.
    pub alpha: f64,
    /// Asymptotic standard error of `α̂` from the Fisher information (`(α̂ − 1)/√n` without
    /// cut-off). It ignores correlations between points and any choice of the threshold.
    pub stderr: f64,
    /// Tail count `n` (summed weights of the points in the window).
    pub n_tail: u64,
    /// Lower bound of the model.
    pub x_lower: f64,
    /// Upper cut-off, if any.
    pub x_max: Option<f64>,
}

/// Vuong's test of the power law against an exponential tail on the same window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Vuong {
    /// Normalised log-likelihood ratio `R / (σ √n)`; positive favours the power law.
    pub statistic: f64,
    /// Log-likelihood ratio `R = Σ ln p_pl(x_i) − ln p_exp(x_i)` (nats).
    pub log_ratio: f64,
    /// Two-sided p-value of the sign of `R` (1 when the pointwise ratios do not vary).
    pub p_value: f64,
    /// Fitted exponential rate `μ` (inverse unit of `x`; negative only with a cut-off).
    pub exp_rate: f64,
}

/// What the tests say about the tail (rule in the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Verdict {
    /// The power law beats the exponential significantly, and is not rejected.
    PowerLaw,
    /// The exponential beats the power law significantly.
    Exponential,
    /// The goodness-of-fit test rejects the power law, or no candidate tail passes the
    /// stability check (and the exponential is not significantly better either).
    NotPowerLaw,
    /// Neither model is significantly better: no claim about the tail's form.
    Undecided,
}

/// How bootstrap replicates were drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Resampling {
    /// Groups drawn with replacement (the number of nonempty groups).
    Groups(usize),
    /// One group only: points drawn with replacement, assuming they are independent.
    Points,
}

/// Bootstrap replicates of `α̂`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bootstrap {
    /// What was resampled.
    pub resampling: Resampling,
    /// `α̂` of each fitted replicate, sorted ascending.
    pub alphas: Vec<f64>,
    /// Replicates that could not be fitted (under `n_tail_min` points or five distinct values
    /// after resampling); they are left out of the interval. At most a tenth may fail.
    pub failed: usize,
}

impl Bootstrap {
    /// Percentile interval `(low, high)` at confidence `level` ∈ (0, 1), interpolating the
    /// sorted replicates linearly.
    pub fn interval(&self, level: f64) -> (f64, f64) {
        let q = (1.0 - level.clamp(0.0, 1.0)) / 2.0;
        (
            bootstrap::quantile(&self.alphas, q),
            bootstrap::quantile(&self.alphas, 1.0 - q),
        )
    }

    /// Standard deviation of the replicates (0 with fewer than two).
    pub fn std_dev(&self) -> f64 {
        let n = self.alphas.len();
        if n < 2 {
            return 0.0;
        }
        let m = self.alphas.iter().sum::<f64>() / n as f64;
        let v = self.alphas.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / (n - 1) as f64;
        v.sqrt()
    }
}

/// Result of [`fit_tail`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TailFit {
    /// Density exponent `α̂` of `p(x) ∝ x^{−α}` on the selected tail.
    pub alpha: f64,
    /// Lower end of the bootstrap percentile interval at `level`.
    pub ci_low: f64,
    /// Upper end of the bootstrap percentile interval at `level`.
    pub ci_high: f64,
    /// Confidence level of `[ci_low, ci_high]`.
    pub level: f64,
    /// Smallest data value in the tail (the selected threshold).
    pub x_min: f64,
    /// Lower bound used by the model: midpoint between `x_min` and the next smaller value
    /// (for the smallest value, `x_min` minus half the gap to the next larger one, at least
    /// `x_min/2`); see the module docs.
    pub x_lower: f64,
    /// Upper cut-off of the window, if any.
    pub x_max: Option<f64>,
    /// Tail count (summed weights with `x_min ≤ x ≤ x_max`).
    pub n_tail: u64,
    /// Distinct values in the tail.
    pub n_distinct_tail: usize,
    /// Count of all positive values in the window `x ≤ x_max`.
    pub n_window: u64,
    /// Fisher-information standard error of `α̂` at the selected `x_min` (for comparison
    /// with the interval, which also carries the `x_min` choice and group correlations).
    pub stderr_fixed: f64,
    /// KS distance (mid-jump) between the empirical and the fitted tail CDF.
    pub ks: f64,
    /// Threshold-stability statistic of the selected tail: `(α̂_top − α̂)/σ`, where `α̂_top`
    /// is the MLE on the top quarter of the tail and `σ` the standard error of the
    /// difference under a pure power law (0 when the top quarter holds under 20 points).
    pub drift_z: f64,
    /// The selected tail passed the stability check (always true when it is off). False
    /// only when no candidate passed, which makes the verdict [`Verdict::NotPowerLaw`].
    pub stable: bool,
    /// Vuong test of the power law against an exponential tail.
    pub vuong: Vuong,
    /// CSN goodness-of-fit p-value (`None` when `gof_replicates == 0`).
    pub gof_p: Option<f64>,
    /// The exponential tail is significantly better than the power law.
    pub exponential_preferred: bool,
    /// Summary of the tests (rule in the module docs).
    pub verdict: Verdict,
    /// The bootstrap replicates behind the interval.
    pub bootstrap: Bootstrap,
}

impl TailFit {
    /// `(ci_low, ci_high)` when the verdict is [`Verdict::PowerLaw`], else `None`: the
    /// interval of a power-law exponent is only reported for a tail the tests support.
    pub fn supported_interval(&self) -> Option<(f64, f64)> {
        (self.verdict == Verdict::PowerLaw).then_some((self.ci_low, self.ci_high))
    }

    /// Half-width of the interval relative to `α̂ − 1` (the CCDF exponent, scale-free).
    pub fn relative_half_width(&self) -> f64 {
        let lam = (self.alpha - 1.0).abs().max(f64::MIN_POSITIVE);
        ((self.ci_high - self.ci_low) / (2.0 * lam)).min(f64::MAX)
    }
}
