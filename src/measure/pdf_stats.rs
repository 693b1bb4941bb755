//! Densities, exceedances and tail statistics of the [`super::pdf`] histograms.
//!
//! Tracers in one box share its swimmers, so every error here comes from the spread between
//! realizations (boxes), as in `msd`: a quantity is computed per realization and its standard
//! error is that of the mean over realizations. With one realization no error is estimated
//! (left empty, never NaN).
//!
//! - **Densities** (`pdf.csv`): of the magnitudes `|Δ_x|` (component `x`: the three axes
//!   pooled, so `3 T R` values per time) and `|Δ|` (component `r`, `T R` values), in
//!   [`BINS_PER_DECADE`] log-spaced bins per decade whose edges are moved onto histogram bin
//!   edges, so every count is exact. `density = count / (samples · width)`, normalised over
//!   `[0, ∞)`: the density of the signed `Δ_x` is half that of `|Δ_x|`. Two rows per time and
//!   component are not log bins: `[0, q)` (the zero bin, `q` the quantum) and the values
//!   beyond the recordable range (`lo` its bound, `hi` and the densities empty).
//! - **Exceedances** (`exceedance.csv`): `P(|Δ_x| > x)` (axes pooled) and `P(|Δ| > x)` at
//!   the thresholds `measure.pdf.exceed`, counted exactly at each requested `x` by the
//!   observer ([`super::pdf::PdfSums::exact`]) and reported as requested; or by default at
//!   `DEFAULT_EXCEED_PER_DECADE` per decade over the recorded range, each moved to the
//!   nearest histogram bin edge (a relative shift ≤ 0.39 %), the `x` reported, at which the
//!   count is exact (`P(|Δ| ≥ x)` there).
//! - **Tails** (`tails.csv`): per time, the tail exponent `α` of the density of `|Δ_x|`
//!   ([`crate::tails::fit_tail`]: CSN with a KS-chosen `x_min`, the stability check, a
//!   bootstrap over realizations, Vuong and goodness-of-fit tests), and the excess kurtosis of
//!   `Δ_x` and `P(|Δ_x| > 3σ)` against the Gaussian's 0.0027 ([`crate::tails::moments`],
//!   jackknife over realizations). Both take each bin at its midpoint (the zero bin at 0): a
//!   relative error of at most 0.39 % in each value.

use std::borrow::Cow;

use serde::Serialize;

use super::observer::RealizationSums;
use super::pdf::{Bins, Quantization};
use crate::stats::Tally;
use crate::tails::{self, TailConfig, TailFit, Weighted, GAUSSIAN_MASS_BEYOND_3SIGMA};

/// Log-spaced density bins per decade in `pdf.csv`.
pub const BINS_PER_DECADE: f64 = 10.0;
/// Default exceedance thresholds per decade.
pub const DEFAULT_EXCEED_PER_DECADE: f64 = 10.0;

/// One row of `pdf.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PdfRow {
    /// Output time (time).
    pub t: f64,
    /// `x` (`|Δ_x|, |Δ_y|, |Δ_z|` pooled) or `r` (`|Δ|`).
    pub component: &'static str,
    /// Bin `[lo, hi)` (length); `hi` empty for the values beyond the recordable range.
    pub lo: f64,
    /// See `lo`.
    pub hi: Option<f64>,
    /// Values in the bin, all realizations.
    pub count: u64,
    /// `count / (samples · (hi − lo))` (1/length).
    pub density: Option<f64>,
    /// Its standard error between realizations.
    pub density_stderr: Option<f64>,
}

/// One row of `exceedance.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExceedRow {
    /// Output time (time).
    pub t: f64,
    /// Threshold (length): as requested (`[measure.pdf] exceed`), or on the default grid, a
    /// histogram bin edge.
    pub x: f64,
    /// `P(|Δ_x| > x)`, the three axes pooled.
    pub p_x: Option<f64>,
    /// Its standard error between realizations.
    pub p_x_stderr: Option<f64>,
    /// `P(|Δ| > x)`.
    pub p_r: Option<f64>,
    /// Its standard error between realizations.
    pub p_r_stderr: Option<f64>,
}

/// One row of `tails.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TailRow {
    /// Output time (time).
    pub t: f64,
    /// Values of `|Δ_x|` (3 T R).
    pub samples: u64,
    /// Realizations.
    pub realizations: u64,
    /// `σ_x = ⟨Δ_x²⟩^{1/2}` from the MSD sums (exact, not binned) (length).
    pub sigma_x: f64,
    /// Density exponent `α` of `p(|Δ_x|) ∝ |Δ_x|^{−α}` on the selected tail.
    pub alpha: Option<f64>,
    /// Bootstrap percentile interval of `α` (over realizations).
    pub alpha_ci_low: Option<f64>,
    /// See `alpha_ci_low`.
    pub alpha_ci_high: Option<f64>,
    /// Its confidence level.
    pub level: f64,
    /// Threshold `x_min` chosen by the KS scan (length).
    pub x_min: Option<f64>,
    /// Upper cut-off of the fit window (length); empty: none.
    pub x_max: Option<f64>,
    /// Values in the tail.
    pub n_tail: Option<u64>,
    /// `PowerLaw`, `Exponential`, `NotPowerLaw` or `Undecided` (see `crate::tails`).
    pub verdict: Option<String>,
    /// Goodness-of-fit p-value of the power law (CSN).
    pub gof_p: Option<f64>,
    /// Excess kurtosis of `Δ_x`, `⟨Δ_x⁴⟩/⟨Δ_x²⟩² − 3` (0 for a Gaussian).
    pub kurtosis: Option<f64>,
    /// Its jackknife standard error.
    pub kurtosis_stderr: Option<f64>,
    /// `P(|Δ_x| > 3σ)`.
    pub mass_beyond_3sigma: Option<f64>,
    /// Its jackknife standard error.
    pub mass_beyond_3sigma_stderr: Option<f64>,
    /// The Gaussian's `P(|x| > 3σ) = 0.0027`.
    pub gaussian_mass_beyond_3sigma: f64,
    /// Why a statistic is empty, and values left out.
    pub note: String,
}

/// What [`PdfResult::assemble`] needs besides the sums.
#[derive(Debug, Clone, PartialEq)]
pub struct PdfOptions {
    /// Exceedance thresholds (length); `None`: the default log grid.
    pub exceed: Option<Vec<f64>>,
    /// Settings of the tail fit (its `x_max`, seed, replicates).
    pub tail: TailConfig,
    /// Swimmer radius `a` (length): the default thresholds stay in `[1e-9 a, 1e6 a]`.
    pub radius: f64,
}

/// Everything `[measure.pdf]` produced.
#[derive(Debug, Clone, PartialEq)]
pub struct PdfResult {
    /// Observed times (time).
    pub times: Vec<f64>,
    /// `σ_x(t)` (length), exact from the MSD sums.
    pub sigma_x: Vec<f64>,
    /// `pdf.csv`.
    pub pdf: Vec<PdfRow>,
    /// `exceedance.csv`.
    pub exceed: Vec<ExceedRow>,
    /// `tails.csv`.
    pub tails: Vec<TailRow>,
    /// The tail fits behind `tails` (`None` where none could be made).
    pub fits: Vec<Option<TailFit>>,
    /// Realizations.
    pub realizations: u64,
}

/// `value` when finite.
fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// A standard error between realizations, when there are at least two.
fn se(t: &Tally) -> Option<f64> {
    (t.n >= 2).then(|| t.stderr()).and_then(finite)
}

/// Bin edges in histogram units.
struct Edges {
    h: hdrhistogram::Histogram<u64>,
    q: Quantization,
}

impl Edges {
    /// One past the highest value of the bin whose lowest value is `lo` (units).
    fn end(&self, lo: u64) -> u64 {
        self.h.highest_equivalent(lo).saturating_add(1)
    }

    /// The bin edge nearest `x` (length), in units.
    fn nearest(&self, x: f64) -> u64 {
        let u = (x / self.q.quantum).min(self.q.high as f64);
        let lo = self.h.lowest_equivalent(u.floor() as u64);
        let hi = self.end(lo);
        if u - lo as f64 <= hi as f64 - u {
            lo
        } else {
            hi
        }
    }

    /// A bin's midpoint (length); the zero bin at 0.
    fn mid(&self, lo: u64) -> f64 {
        if lo == 0 {
            0.0
        } else {
            0.5 * (lo as f64 + self.end(lo) as f64) * self.q.quantum
        }
    }

    /// Log-spaced edges (units) covering the positive bins of `b`, on bin edges.
    fn log_edges(&self, b: &Bins) -> Vec<u64> {
        let pos: Vec<&[u64; 2]> = b.bins.iter().filter(|v| v[0] > 0).collect();
        let (Some(first), Some(last)) = (pos.first(), pos.last()) else {
            return Vec::new();
        };
        let (lo, hi) = (first[0], self.end(last[0]));
        let k0 = (BINS_PER_DECADE * (lo as f64).log10()).floor() as i64;
        let k1 = (BINS_PER_DECADE * (hi as f64).log10()).ceil() as i64;
        let mut e: Vec<u64> = (k0..=k1)
            .map(|k| {
                let u = 10f64.powf(k as f64 / BINS_PER_DECADE).round();
                let u = (u.max(1.0) as u64).min(self.q.high);
                self.h.lowest_equivalent(u).max(1)
            })
            .collect();
        e.dedup();
        e
    }
}

impl PdfResult {
    /// The statistics of the pdf sums of `per` (realizations in index order), or `None` when
    /// no realization carries pdf sums.
    pub fn assemble(per: &[RealizationSums], opts: &PdfOptions) -> Option<PdfResult> {
        let held: Vec<Cow<super::pdf::PdfSums>> = per
            .iter()
            .filter_map(|r| r.get::<super::pdf::PdfSums>())
            .collect();
        let sums: Vec<&super::pdf::PdfSums> = held.iter().map(|s| s.as_ref()).collect();
        let boxes = super::msd::BoxSums::of(per);
        let first = *sums.first()?;
        let q = first.quantization;
        let edges = Edges {
            h: q.histogram(),
            q,
        };
        let times = first.times.clone();
        let realizations = sums.len() as u64;
        let sigma_x: Vec<f64> = first
            .indices
            .iter()
            .map(|&m| {
                let mut t = Tally::default();
                for r in &boxes {
                    let v = r.mean(m);
                    t.push((v[1] + v[2] + v[3]) / 3.0);
                }
                finite(t.mean().max(0.0).sqrt()).unwrap_or(0.0)
            })
            .collect();
        let mut pdf = Vec::new();
        for (m, &t) in times.iter().enumerate() {
            for (component, pick) in [("x", 0), ("r", 1)] {
                let groups: Vec<&Bins> = sums
                    .iter()
                    .map(|s| if pick == 0 { &s.x[m] } else { &s.r[m] })
                    .collect();
                pdf.extend(density_rows(&edges, t, component, &groups));
            }
        }
        let mut exceed = Vec::new();
        if let Some(th) = exact_thresholds(&sums, opts) {
            for (m, &t) in times.iter().enumerate() {
                for (i, &x) in th.iter().enumerate() {
                    let px = exact_exceedance(sums.iter().map(|s| (s.exact[m][i][0], &s.x[m])));
                    let pr = exact_exceedance(sums.iter().map(|s| (s.exact[m][i][1], &s.r[m])));
                    exceed.push(ExceedRow {
                        t,
                        x,
                        p_x: px.0,
                        p_x_stderr: px.1,
                        p_r: pr.0,
                        p_r_stderr: pr.1,
                    });
                }
            }
        }
        let thresholds = if exceed.is_empty() {
            thresholds(&edges, &sums, opts)
        } else {
            Vec::new()
        };
        for (m, &t) in times.iter().enumerate() {
            for &e in &thresholds {
                let px = exceedance(sums.iter().map(|s| &s.x[m]), e);
                let pr = exceedance(sums.iter().map(|s| &s.r[m]), e);
                exceed.push(ExceedRow {
                    t,
                    x: e as f64 * q.quantum,
                    p_x: px.0,
                    p_x_stderr: px.1,
                    p_r: pr.0,
                    p_r_stderr: pr.1,
                });
            }
        }
        let mut tails_rows = Vec::new();
        let mut fits = Vec::new();
        for (m, &t) in times.iter().enumerate() {
            let (row, fit) = tail_row(&edges, t, sigma_x[m], &sums, m, opts);
            tails_rows.push(row);
            fits.push(fit);
        }
        Some(PdfResult {
            times,
            sigma_x,
            pdf,
            exceed,
            tails: tails_rows,
            fits,
            realizations,
        })
    }
}

impl PdfResult {
    /// One line per time: `σ_x`, the tail exponent with its interval and verdict, the
    /// kurtosis.
    pub fn summary_text(&self) -> String {
        let f = |v: Option<f64>| v.map_or("—".to_string(), |v| crate::numfmt::sig(v, 4));
        let mut s = format!(
            "pdf: {} times, {} realizations (pdf.csv, exceedance.csv, tails.csv, pdf.svg)",
            self.times.len(),
            self.realizations
        );
        for r in &self.tails {
            s.push_str(&format!(
                "\n  t = {}: σ_x = {}, α = {} [{}, {}] from x_min = {} ({}), kurtosis {} ± {}",
                crate::numfmt::sig(r.t, 4),
                crate::numfmt::sig(r.sigma_x, 4),
                f(r.alpha),
                f(r.alpha_ci_low),
                f(r.alpha_ci_high),
                f(r.x_min),
                r.verdict.as_deref().unwrap_or("no fit"),
                f(r.kurtosis),
                f(r.kurtosis_stderr),
            ));
        }
        s
    }
}

/// The `pdf.csv` rows of one time and component from the realizations' `groups`.
fn density_rows(e: &Edges, t: f64, component: &'static str, groups: &[&Bins]) -> Vec<PdfRow> {
    let mut merged = Bins::default();
    for g in groups {
        merged.merge(g);
    }
    let samples: u64 = groups.iter().map(|g| g.total()).sum();
    let q = e.q.quantum;
    let row = |lo: u64, hi: u64, count_of: &dyn Fn(&Bins) -> u64| {
        let w = (hi - lo) as f64 * q;
        let mut tl = Tally::default();
        for g in groups {
            let n = g.total();
            if n > 0 {
                tl.push(count_of(g) as f64 / (n as f64 * w));
            }
        }
        let count = count_of(&merged);
        PdfRow {
            t,
            component,
            lo: lo as f64 * q,
            hi: Some(hi as f64 * q),
            count,
            density: (samples > 0).then(|| count as f64 / (samples as f64 * w)),
            density_stderr: se(&tl),
        }
    };
    let zeros = |b: &Bins| b.bins.first().filter(|v| v[0] == 0).map_or(0, |v| v[1]);
    let mut rows = vec![row(0, 1, &zeros)];
    let edges = e.log_edges(&merged);
    for w in edges.windows(2) {
        let (a, b) = (w[0], w[1]);
        rows.push(row(a, b, &|g: &Bins| {
            g.count_at_least(a) - g.count_at_least(b)
        }));
    }
    rows.push(PdfRow {
        t,
        component,
        lo: e.q.high as f64 * q,
        hi: None,
        count: merged.above,
        density: None,
        density_stderr: None,
    });
    rows
}

/// The thresholds (units, ascending, on bin edges).
fn thresholds(e: &Edges, sums: &[&super::pdf::PdfSums], opts: &PdfOptions) -> Vec<u64> {
    let (lo, hi) = (1e-9 * opts.radius, 1e6 * opts.radius);
    let wanted = match &opts.exceed {
        Some(v) => v.clone(),
        None => {
            let mut range: Option<(f64, f64)> = None;
            for s in sums {
                for b in s.x.iter().chain(&s.r) {
                    let pos = b.bins.iter().filter(|v| v[0] > 0);
                    for v in pos {
                        let (a, z) = (v[0] as f64, e.end(v[0]) as f64);
                        range = Some(match range {
                            None => (a, z),
                            Some((x, y)) => (x.min(a), y.max(z)),
                        });
                    }
                }
            }
            let (from, to, per) = match range {
                Some((a, z)) => (
                    (a * e.q.quantum).max(lo),
                    (z * e.q.quantum).min(hi),
                    DEFAULT_EXCEED_PER_DECADE,
                ),
                None => (lo, hi, 1.0),
            };
            let k0 = (per * from.log10()).ceil() as i64;
            let k1 = (per * to.log10()).floor() as i64;
            (k0..=k1).map(|k| 10f64.powf(k as f64 / per)).collect()
        }
    };
    let mut u: Vec<u64> = wanted.iter().map(|&x| e.nearest(x).max(1)).collect();
    u.sort_unstable();
    u.dedup();
    u
}

/// The thresholds of the exact exceedances, when `[measure.pdf] exceed` gave them and every
/// realization counted at them (sums of an older build count only in the histogram: then
/// `None`, and the thresholds move to bin edges).
fn exact_thresholds<'a>(sums: &[&'a super::pdf::PdfSums], opts: &PdfOptions) -> Option<&'a [f64]> {
    let wanted = opts.exceed.as_ref()?;
    let first = sums.first()?;
    let ok = sums.iter().all(|s| {
        s.thresholds.len() == wanted.len()
            && s.thresholds.iter().zip(wanted).all(|(a, b)| a == b)
            && s.exact.len() == s.times.len()
            && s.exact.iter().all(|e| e.len() == wanted.len())
    });
    ok.then_some(&first.thresholds[..])
}

/// `P(value > x)` pooled over the groups `(count above x, the group's histogram)`, and its
/// standard error between them.
fn exact_exceedance<'a>(
    groups: impl Iterator<Item = (u64, &'a Bins)>,
) -> (Option<f64>, Option<f64>) {
    let (mut c, mut n) = (0u64, 0u64);
    let mut tl = Tally::default();
    for (gc, g) in groups {
        let gn = g.total();
        if gn > 0 {
            tl.push(gc as f64 / gn as f64);
        }
        c += gc;
        n += gn;
    }
    ((n > 0).then(|| c as f64 / n as f64), se(&tl))
}

/// `P(value ≥ edge)` pooled over the groups, and its standard error between them.
fn exceedance<'a>(groups: impl Iterator<Item = &'a Bins>, edge: u64) -> (Option<f64>, Option<f64>) {
    let (mut c, mut n) = (0u64, 0u64);
    let mut tl = Tally::default();
    for g in groups {
        let (gc, gn) = (g.count_at_least(edge), g.total());
        if gn > 0 {
            tl.push(gc as f64 / gn as f64);
        }
        c += gc;
        n += gn;
    }
    ((n > 0).then(|| c as f64 / n as f64), se(&tl))
}

/// The `|Δ_x|` values (axes pooled) of pdf time `m`, one group per realization of `per`,
/// each bin at its midpoint (the zero bin at 0) as the tail statistics take them; values beyond
/// the recordable range are left out. Empty when no realization carries pdf sums.
pub fn x_groups(per: &[RealizationSums], m: usize) -> Vec<Vec<Weighted>> {
    let sums: Vec<Cow<super::pdf::PdfSums>> = per
        .iter()
        .filter_map(|r| r.get::<super::pdf::PdfSums>())
        .collect();
    let Some(q) = sums.first().map(|p| p.quantization) else {
        return Vec::new();
    };
    let e = Edges {
        h: q.histogram(),
        q,
    };
    sums.iter().map(|s| bin_points(&e, &s.x[m])).collect()
}

/// The bins of `b` as weighted points at their midpoints.
fn bin_points(e: &Edges, b: &Bins) -> Vec<Weighted> {
    b.bins
        .iter()
        .map(|v| Weighted {
            x: e.mid(v[0]),
            count: v[1],
        })
        .collect()
}

/// The `tails.csv` row of output `m` at time `t`.
fn tail_row(
    e: &Edges,
    t: f64,
    sigma_x: f64,
    sums: &[&super::pdf::PdfSums],
    m: usize,
    opts: &PdfOptions,
) -> (TailRow, Option<TailFit>) {
    let groups: Vec<Vec<Weighted>> = sums.iter().map(|s| bin_points(e, &s.x[m])).collect();
    let samples: u64 = sums.iter().map(|s| s.x[m].total()).sum();
    let above: u64 = sums.iter().map(|s| s.x[m].above).sum();
    let mut notes = Vec::new();
    if above > 0 {
        notes.push(format!(
            "{above} values beyond {:e} left out of the fit and the moments",
            e.q.high as f64 * e.q.quantum
        ));
    }
    let fit = match tails::fit_tail(&groups, &opts.tail) {
        Ok(f) => Some(f),
        Err(err) => {
            notes.push(format!("no tail fit: {err}"));
            None
        }
    };
    let mom = match tails::moments(&groups, opts.tail.seed) {
        Ok(s) => Some(s),
        Err(err) => {
            notes.push(format!("no moments: {err}"));
            None
        }
    };
    let row = TailRow {
        t,
        samples,
        realizations: sums.len() as u64,
        sigma_x,
        alpha: fit.as_ref().and_then(|f| finite(f.alpha)),
        alpha_ci_low: fit.as_ref().and_then(|f| finite(f.ci_low)),
        alpha_ci_high: fit.as_ref().and_then(|f| finite(f.ci_high)),
        level: opts.tail.level,
        x_min: fit.as_ref().and_then(|f| finite(f.x_min)),
        x_max: opts.tail.x_max,
        n_tail: fit.as_ref().map(|f| f.n_tail),
        verdict: fit.as_ref().map(|f| format!("{:?}", f.verdict)),
        gof_p: fit.as_ref().and_then(|f| f.gof_p).and_then(finite),
        kurtosis: mom.and_then(|s| finite(s.kurtosis.value)),
        kurtosis_stderr: mom
            .filter(|_| sums.len() >= 2)
            .and_then(|s| finite(s.kurtosis.stderr)),
        mass_beyond_3sigma: mom.and_then(|s| finite(s.mass_beyond_3sigma.value)),
        mass_beyond_3sigma_stderr: mom
            .filter(|_| sums.len() >= 2)
            .and_then(|s| finite(s.mass_beyond_3sigma.stderr)),
        gaussian_mass_beyond_3sigma: GAUSSIAN_MASS_BEYOND_3SIGMA,
        note: notes.join("; "),
    };
    (row, fit)
}
