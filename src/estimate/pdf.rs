//! The time-free prediction of the displacement distribution (`stir pdf`).
//!
//! # What is estimated
//! For independent swimmers of number density `n` (positions uniform, directions isotropic,
//! run phases stationary at `t = 0`), the tracer's displacement is a sum of independent
//! one-swimmer displacements, so in open space
//! `log φ_t(q) = n ∫ d³r E[cos(q Δx_t(r)) − 1]` (isotropy: the x component), where `Δ_t(r)` is
//! the far-field displacement ([`crate::run::run_effect`], times `κ/V`) of a fixed tracer by
//! one swimmer that starts at `r` relative to it: first run's length from the stationary
//! residual law ([`RunLaw::sample_residual`]), then the run and tumble laws, the run in
//! progress at `t` cut there. As in the event engine, a run whose path passes within the
//! exclusion radius `ε` of the tracer contributes nothing; the path examined for the run in
//! progress at `t` runs up to the **exclusion horizon** `T ≥ t` (the engine examines its runs
//! up to the end of the simulation, so `T` is the last output time there).
//!
//! In a periodic cube of side `L` holding exactly `N = nL³` swimmers (the engine's boxes) the
//! swimmers are independent and uniform, and `log φ = N ln(1 + I/L³)` with
//! `I = ∫_cube E[cos(qΔx) − 1] d³r`, `Δ` from the folded runs: the same estimator, so the
//! prediction can be compared with the engine in the very box it runs, and open space with a
//! box large enough not to matter.
//!
//! Then `P(|Δx| > x)` and the density of `|Δx|` follow by inverting `φ`
//! ([`super::pdf_invert`]).
//!
//! # Importance sampling
//! The integrand is bounded by 2, and its support is concentrated around the path's vertices
//! (the start, the tumbles, the point at `t`): the displacement is a sum over runs of
//! `A_k(end) − A_k(start)`, so near a vertex at distance `ρ` it is `∝ κ/(Vρ)`, and far from the
//! whole path (distance `ρ` beyond its extent `S`) `∝ κS/(Vρ²)`, so `cos − 1 ∝ ρ⁻⁴` there
//! (integrable). We draw the tracer's position relative to the sampled path from a mixture
//! (balance heuristic, weight `1/q_mix`):
//! - around a vertex chosen uniformly, at distance `ρ` from the radial law
//!   `g(ρ) = R/(ρ+R)²` of `crate::estimate::drr` (3-D density `∝ 1/(Rρ²)` near the vertex,
//!   `∝ R/ρ⁴` far away), at three scales `R = R_a, R_a/30, R_a/1000`, `R_a = min(λ̄, Vt)`, so
//!   that the regions that give displacements from `κ/(V R_a)` up to the exclusion's cut-off
//!   are all sampled;
//! - around the start with `R` = the path's extent, which follows the `ρ⁻⁴` far field;
//! - uniform in the cube (boxes only).
//!
//! In a box the radial laws are truncated at `L/2` and distances are minimum-image ones, as in
//! `crate::estimate::drr`. The far field of the `ρ⁻⁴` tail is thus sampled, not cut off: no
//! analytic tail correction is needed.
//!
//! # Errors and reproducibility
//! Samples come in blocks of [`BLOCK`] per output time, block `b` of time `m` drawing from
//! `rng::stream(seed, Purpose::PdfPredictBlock, m·2³² + b)`; blocks are merged in index
//! order, so results are identical for any thread count. Errors of `log φ` come from the
//! per-sample spread; those of the exceedances and densities (nonlinear in `φ`) from a
//! delete-one-group jackknife over [`GROUPS`] contiguous groups of blocks. The groups are the
//! units of a [`Driver`] (unit `m·G + g` is group `g` of time `m`, [`units`]): journaled,
//! resumed and sharded like every estimator's blocks. Each time's pilot (which sets its `q`
//! grid) is recomputed wherever it is needed: it is a few blocks, and deterministic.

use std::time::Instant;

use rayon::prelude::*;

use super::pdf_invert::{density_functional, exceedance_functional};
use super::pdf_near::CLASSES;
pub use super::pdf_near::{NearCounts, PdfNear};
pub use super::pdf_sample::BlockSums;
use super::pdf_sample::Sampler;
use super::proposal::finite_or_zero;
use crate::domain::Boundary;
use crate::driver::{self, Driver, Exec, PoolError, Sums};
use crate::grid::log_grid_per_decade as log_grid;
use crate::model::Model;
use crate::stats::{jackknife, Estimate};

/// Samples per block (one random stream each).
pub const BLOCK: u64 = 2048;

/// Jackknife groups of blocks (fewer when there are fewer blocks).
pub const GROUPS: usize = 32;

/// Pilot blocks per time, used only to choose the `q` grid and the default thresholds.
pub const PILOT_BLOCKS: u64 = 4;

/// The inversion's floor: an exceedance `P(|Δx| > x)` below it, and a density `f(x)` with
/// `x f(x)` below it, is not resolved, and is reported as below the floor, never as a number
/// ([`PredRow::exceed_resolved`], [`PredRow::density_resolved`]). The piecewise-linear
/// inversion has an absolute error of a few `1e-8` on Student's t₃ and up to about `2e-7` on
/// the engine's scenes (`docs/tails.md`), which the jackknife errors do not include; its
/// derivative, the density, errs by about that over `x`. The default grid of thresholds stops
/// at the first threshold below it.
pub const P_FLOOR: f64 = 1e-6;

/// Points per decade of the `q` grid: the piecewise-linear inversion is then good to about
/// 1e-5 relative in the core and a few 1e-8 absolute in the far tail (Student t₃ test).
pub const Q_PER_DECADE: f64 = 200.0;

/// Everything the prediction needs, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct PdfPredictConfig {
    /// The swimmers, laws, domain (open space or a periodic cube; antipodal boxes are not
    /// supported), density (in a box, `nL³` swimmers, rounded) and exclusion radius.
    pub model: Model,
    /// The times, horizon, samples and thresholds.
    pub params: PdfPredictParams,
    /// Seed and threads.
    pub exec: Exec,
}

/// What the prediction computes, besides the model: the settings of `stir pdf` that a scene
/// does not hold (journaled with its blocks, see `crate::ops`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PdfPredictParams {
    /// Output times (time, ≥ 0), ascending.
    pub times: Vec<f64>,
    /// Exclusion horizon `T` (time, ≥ every output time): see the module docs.
    pub horizon: f64,
    /// Samples per time (rounded up to whole blocks).
    pub samples: u64,
    /// The near field (`stir pdf --near-radius`, [`PdfNear`]); `None`: the far field alone.
    /// With it the model's exclusion radius is not used: the near radius takes its place.
    #[serde(default)]
    pub near: Option<PdfNear>,
    /// Thresholds `x > 0` (length); `None`: 8 per decade from `0.03/q½` to `3000/q½`, where
    /// `φ(q½) = 1/2` (per time), ending at the first threshold whose exceedance is below
    /// [`P_FLOOR`].
    pub thresholds: Option<Vec<f64>>,
}

/// Why a configuration cannot be predicted.
#[derive(Debug, thiserror::Error)]
pub enum PdfPredictError {
    /// An antipodal box.
    #[error("the prediction supports open space and periodic boxes, not antipodal ones")]
    Antipodal,
    /// The thread pool could not be built.
    #[error(transparent)]
    ThreadPool(#[from] PoolError),
    /// An interruption (`crate::interrupt`) stopped the prediction before every block ran.
    #[error("interrupted before every block of the prediction ran")]
    Interrupted,
}

impl crate::error::Classify for PdfPredictError {
    fn class(&self) -> crate::error::ErrorClass {
        match self {
            PdfPredictError::Antipodal => crate::error::ErrorClass::BadInput,
            PdfPredictError::ThreadPool(e) => crate::error::Classify::class(e),
            PdfPredictError::Interrupted => crate::error::ErrorClass::Interrupted,
        }
    }
}

/// One threshold's prediction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PredRow {
    /// Threshold `x` (length).
    pub x: f64,
    /// `P(|Δx| > x)`.
    pub exceed: Estimate,
    /// Density of `|Δx|` at `x` (1/length).
    pub density: Estimate,
    /// With the near field: the expected number of swimmers that alone move the tracer by
    /// `|Δx| > x` (`n ∫ P(|Δx₁| > x) d³r`, the tail's single-jump rate, which `exceed` approaches
    /// where it is small), split by what the swimmer's path did: `[far field only, close
    /// passes without a ride, at least one ride]`. Plain Monte Carlo sums (no inversion, so no
    /// floor), errors from the per-sample spread with the importance weights.
    pub rates: Option<[Estimate; 3]>,
    /// The floor below which `exceed` (and `x · density`) is not resolved: [`P_FLOOR`] for an
    /// inversion, 0 for the exact zeros of a trivial case (no swimmers, `t = 0`, `κ = 0`).
    pub floor: f64,
}

impl PredRow {
    /// `P(|Δx| > x)`, or `None` when it is below [`PredRow::floor`] (never a negative
    /// probability).
    pub fn exceed_resolved(&self) -> Option<Estimate> {
        (self.exceed.value >= self.floor).then_some(self.exceed)
    }

    /// The density at `x` (1/length), or `None` when `x · density` is below
    /// [`PredRow::floor`] (the inversion's floor as a probability per unit of `ln x`) or the
    /// exceedance is (the density, a derivative, is the less accurate of the two).
    pub fn density_resolved(&self) -> Option<Estimate> {
        let resolved =
            self.exceed_resolved().is_some() && self.x * self.density.value >= self.floor;
        resolved.then_some(self.density)
    }
}

/// The prediction at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct TimePrediction {
    /// Time.
    pub t: f64,
    /// The `q` grid (1/length).
    pub q: Vec<f64>,
    /// `log φ_t(q)` on the grid.
    pub log_phi: Vec<Estimate>,
    /// `σ_x² = n ∫ E[Δx²] d³r` (length²): the variance, `−2 log φ/q²` as `q → 0`.
    pub var_x: Estimate,
    /// `φ` at the top of the grid, beyond which it is taken as 0 (the truncation's size).
    pub phi_top: f64,
    /// Exceedances and densities at the thresholds.
    pub rows: Vec<PredRow>,
    /// Samples used (excluding the pilot).
    pub samples: u64,
    /// Runs sampled, of which excluded by `ε`.
    pub runs: u64,
    /// Runs excluded by `ε`.
    pub excluded_runs: u64,
    /// The near field's counters (zero without it).
    pub near: NearCounts,
}

/// The whole prediction.
#[derive(Debug, Clone, PartialEq)]
pub struct PdfPrediction {
    /// Per output time.
    pub times: Vec<TimePrediction>,
    /// Wall time (s).
    pub wall_s: f64,
}

impl TimePrediction {
    /// Whether the prediction had the near field (its rows carry the contributions' rates).
    pub fn near_field(&self) -> bool {
        self.rows.iter().any(|r| r.rates.is_some())
    }
}

impl PdfPrediction {
    /// Samples per second of wall time, all times together.
    pub fn samples_per_s(&self) -> f64 {
        let n: u64 = self.times.iter().map(|t| t.samples).sum();
        if self.wall_s > 0.0 {
            n as f64 / self.wall_s
        } else {
            0.0
        }
    }
}

/// `log φ` from the integral `I` (per swimmer's integral over the cube or all space), and
/// its derivative `d log φ/dI` (for the standard error).
fn log_phi_of(cfg: &PdfPredictConfig, i: f64) -> (f64, f64) {
    let m = &cfg.model;
    match m.domain.volume() {
        None => (m.density * i, m.density),
        Some(vol) => {
            let n = (m.density * vol).round();
            // I/V is the mean over the cube of E[cos − 1] ∈ [−2, 0]; for a symmetric Δx,
            // 1 + I/V = E cos(qΔx) of one swimmer, ≥ −1. Clamped just above −1 against
            // sampling noise, so the logarithm stays finite.
            let a = (i / vol).max(-1.0 + 1e-300);
            (n * a.ln_1p(), n / (vol * (1.0 + a)))
        }
    }
}

/// The prediction of a trivial case (`t = 0`, no swimmers or `κ = 0`): `Δx = 0`, so `φ = 1`,
/// `P(|Δx| > x) = 0` and the density is 0 at every `x > 0` (a δ at 0), exactly.
fn trivial(cfg: &PdfPredictConfig, t: f64) -> TimePrediction {
    let zero = Estimate {
        value: 0.0,
        stderr: 0.0,
    };
    let a = cfg.model.swimmer.radius;
    let xs = cfg
        .params
        .thresholds
        .clone()
        .unwrap_or_else(|| log_grid(1e-6 * a, a, 1.0));
    TimePrediction {
        t,
        q: Vec::new(),
        log_phi: Vec::new(),
        var_x: zero,
        phi_top: 1.0,
        rows: xs
            .iter()
            .map(|&x| PredRow {
                x,
                exceed: zero,
                density: zero,
                rates: cfg.params.near.map(|_| [zero; 3]),
                floor: 0.0,
            })
            .collect(),
        samples: 0,
        runs: 0,
        excluded_runs: 0,
        near: NearCounts::default(),
    }
}

/// Run the prediction.
///
/// # Errors
/// [`PdfPredictError::Antipodal`] for an antipodal box, [`PdfPredictError::ThreadPool`] when
/// the worker threads cannot be started, [`PdfPredictError::Interrupted`] after an
/// interruption.
pub fn predict(cfg: &PdfPredictConfig) -> Result<PdfPrediction, PdfPredictError> {
    predict_with(cfg, &driver::Silent)
}

/// [`predict`], reporting each finished group of blocks ([`units`]) to `progress`.
///
/// # Errors
/// As [`predict`].
pub fn predict_with(
    cfg: &PdfPredictConfig,
    progress: &dyn driver::Progress,
) -> Result<PdfPrediction, PdfPredictError> {
    check(cfg)?;
    let d = Driver::new(cfg.exec.threads)?.progress(progress);
    d.expect(units(cfg));
    predict_on(cfg, &d).ok_or(PdfPredictError::Interrupted)
}

/// Whether `cfg`'s domain is one the prediction supports.
///
/// # Errors
/// [`PdfPredictError::Antipodal`] for an antipodal box.
pub fn check(cfg: &PdfPredictConfig) -> Result<(), PdfPredictError> {
    if matches!(cfg.model.domain.boundary(), Boundary::Antipodal) {
        return Err(PdfPredictError::Antipodal);
    }
    Ok(())
}

/// Blocks per time: the samples rounded up to whole blocks (at least 2, for the jackknife).
pub fn blocks_per_time(cfg: &PdfPredictConfig) -> u64 {
    cfg.params.samples.div_ceil(BLOCK).max(2)
}

/// Jackknife groups of blocks per time: [`GROUPS`], fewer when there are fewer blocks.
pub fn groups_per_time(cfg: &PdfPredictConfig) -> u64 {
    (GROUPS as u64).min(blocks_per_time(cfg))
}

/// The prediction's units of work: the [`groups_per_time`] groups `G` of every output time,
/// unit `m·G + g` being group `g` of time `m`.
pub fn units(cfg: &PdfPredictConfig) -> u64 {
    cfg.params.times.len() as u64 * groups_per_time(cfg)
}

/// The prediction on `driver`, whose units are [`units`]: resumed ones are used, the shard's
/// others run. `None` when some unit did not run here (another shard's, or a halted run): the
/// prediction of a time needs all its groups.
pub fn predict_on(cfg: &PdfPredictConfig, driver: &Driver<BlockSums>) -> Option<PdfPrediction> {
    let start = Instant::now();
    let g = groups_per_time(cfg);
    let mut times = Vec::with_capacity(cfg.params.times.len());
    let mut complete = true;
    for (m, &t) in cfg.params.times.iter().enumerate() {
        let first = m as u64 * g;
        let range = first..first + g;
        if !driver.has_work(range.clone()) && driver.resumed().range(range.clone()).count() == 0 {
            complete = false;
            continue;
        }
        // The pilot, on the driver's pool.
        let plan = driver.install(|| TimePlan::new(cfg, m as u64, t));
        let groups = driver.units(range, |u| {
            plan.as_ref()
                .map_or_else(BlockSums::default, |p| p.group(u - first))
        });
        if groups.len() as u64 != g {
            complete = false;
            continue;
        }
        times.push(match &plan {
            Some(p) => p.finish(&groups),
            None => trivial(cfg, t),
        });
    }
    complete.then(|| PdfPrediction {
        times,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// The default grid's rows up to the first at or beyond `keep` whose exceedance is below the
/// floor, which is kept to say where the floor was reached: beyond it the inversion resolves
/// nothing.
fn default_grid_end(mut rows: Vec<PredRow>, keep: f64) -> Vec<PredRow> {
    if let Some(i) = rows
        .iter()
        .position(|r| r.x >= keep && r.exceed_resolved().is_none())
    {
        rows.truncate(i + 1);
    }
    rows
}

/// How far the default grid reaches at time `t` whatever the floor: with the near field, `2λ̄`
/// (rides and re-captures carry the tracer by up to several run lengths; their rates are
/// resolved below the inversion's floor), at most `2Vt`; 0 without it.
fn near_reach(cfg: &PdfPredictConfig, t: f64) -> f64 {
    if cfg.params.near.is_none() {
        return 0.0;
    }
    let vt = cfg.model.swimmer.speed * t;
    let lam = cfg.model.run_law.mean();
    2.0 * if lam.is_finite() { lam.min(vt) } else { vt }
}

/// The `q` grid points a time is expected to use (for the cost estimate): about 7 decades.
pub const EXPECTED_Q_POINTS: f64 = 7.0 * Q_PER_DECADE;

/// Blocks `first..first+count` of time `m` on grid `q`, each block's sums in index order.
fn run_blocks(s: &Sampler, q: &[f64], m: u64, first: u64, count: u64) -> Vec<BlockSums> {
    (first..first + count)
        .into_par_iter()
        .map(|b| s.block(q, &[], (m << 32) | b, BLOCK))
        .collect()
}

/// One output time's sampler, `q` grid and thresholds, chosen by its pilot.
struct TimePlan<'a> {
    cfg: &'a PdfPredictConfig,
    /// Output time and its index.
    t: f64,
    m: u64,
    sampler: Sampler<'a>,
    q: Vec<f64>,
    xs: Vec<f64>,
}

impl<'a> TimePlan<'a> {
    /// The plan of time `t` (index `m`), `None` for a trivial case (see [`trivial`]).
    fn new(cfg: &'a PdfPredictConfig, m: u64, t: f64) -> Option<TimePlan<'a>> {
        let model = &cfg.model;
        let trivial_case = t <= 0.0
            || model.density <= 0.0
            || model.swimmer.kappa_over_v() == 0.0
            || model
                .domain
                .volume()
                .is_some_and(|v| (model.density * v).round() == 0.0);
        if trivial_case {
            return None;
        }
        let s = Sampler::new(cfg, t);
        // Pilot on a coarse, wide grid (its own blocks, after the main ones' indices): the
        // range of q where φ moves from 1 − 1e-10 to e^{−50}, and the scale q½ where φ = 1/2.
        let unit = model.swimmer.kappa_over_v().abs().max(f64::MIN_POSITIVE);
        let coarse = log_grid(1e-14 / unit, 1e14 / unit, 4.0);
        let mut pilot = BlockSums::new(coarse.len());
        for b in run_blocks(&s, &coarse, m, u32::MAX as u64 - PILOT_BLOCKS, PILOT_BLOCKS) {
            pilot.merge(&b);
        }
        let lp: Vec<f64> = pilot
            .f
            .iter()
            .map(|f| log_phi_of(cfg, f.mean()).0)
            .collect();
        let hi_idx = lp.iter().position(|&l| l < -50.0).unwrap_or(lp.len() - 1);
        let lo_idx = lp[..hi_idx].iter().rposition(|&l| l > -1e-10).unwrap_or(0);
        let half_idx = lp.iter().position(|&l| l < -std::f64::consts::LN_2);
        let q_half = half_idx.map_or(coarse[hi_idx], |i| coarse[i]);
        let xs = cfg.params.thresholds.clone().unwrap_or_else(|| {
            let top = (3000.0 / q_half).max(near_reach(cfg, t));
            log_grid(0.03 / q_half, top, 8.0)
        });
        let x_max = xs.iter().copied().fold(0.0, f64::max);
        let q_lo = coarse[lo_idx].min(1e-2 / x_max.max(f64::MIN_POSITIVE));
        let q = log_grid(q_lo, coarse[hi_idx], Q_PER_DECADE);
        Some(TimePlan {
            cfg,
            t,
            m,
            sampler: s,
            q,
            xs,
        })
    }

    /// Group `g` of the main run: its contiguous blocks (the jackknife's), merged in index
    /// order, so memory is one grid per group whatever the sample count.
    fn group(&self, g: u64) -> BlockSums {
        let blocks = blocks_per_time(self.cfg);
        let groups = groups_per_time(self.cfg);
        let mut acc = BlockSums::new(self.q.len());
        for b in g * blocks / groups..(g + 1) * blocks / groups {
            acc.merge(
                &self
                    .sampler
                    .block(&self.q, &self.xs, (self.m << 32) | b, BLOCK),
            );
        }
        acc
    }

    /// The prediction at this time from every group's sums, in index order.
    fn finish(&self, group_sums: &[BlockSums]) -> TimePrediction {
        let (cfg, q, xs) = (self.cfg, &self.q, &self.xs);
        let mut total = BlockSums::new(q.len());
        for g in group_sums {
            total.merge(g);
        }
        let phi_of = |sums: &[f64], n: f64| -> Vec<f64> {
            sums.iter()
                .map(|&x| log_phi_of(cfg, x / n).0.exp())
                .collect()
        };
        let total_n = total.var.n as f64;
        let full_sums: Vec<f64> = total.f.iter().map(|f| f.sum).collect();
        let phi = phi_of(&full_sums, total_n);
        let loo: Vec<Vec<f64>> = group_sums
            .iter()
            .map(|g| {
                let sums: Vec<f64> = full_sums.iter().zip(&g.f).map(|(a, b)| a - b.sum).collect();
                phi_of(&sums, total_n - g.var.n as f64)
            })
            .collect();
        let (_, d0) = log_phi_of(cfg, 0.0);
        // The Gaussian reference of the inversion: the estimated variance (any fixed value is
        // exact; this one makes the remainder O(q³)).
        let s2_ref = finite_or_zero(d0 * total.var.mean()).max(0.0);
        let rows = xs
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                let fe = exceedance_functional(q, x, s2_ref);
                let fd = density_functional(q, x, s2_ref);
                let est = |f: &super::pdf_invert::Functional| {
                    let all = f.apply(&phi);
                    let reps: Vec<f64> = loo.iter().map(|p| f.apply(p)).collect();
                    Estimate {
                        value: all,
                        stderr: jackknife(all, &reps).stderr,
                    }
                };
                PredRow {
                    x,
                    exceed: est(&fe),
                    density: est(&fd),
                    rates: cfg.params.near.map(|_| {
                        std::array::from_fn(|c| {
                            let t = total
                                .rates
                                .get(i * CLASSES + c)
                                .copied()
                                .unwrap_or_default();
                            Estimate {
                                value: d0 * t.mean(),
                                stderr: d0 * t.stderr(),
                            }
                        })
                    }),
                    floor: P_FLOOR,
                }
            })
            .collect::<Vec<_>>();
        let rows = if cfg.params.thresholds.is_none() {
            default_grid_end(rows, near_reach(cfg, self.t))
        } else {
            rows
        };
        let log_phi = total
            .f
            .iter()
            .map(|f| {
                let (v, d) = log_phi_of(cfg, f.mean());
                Estimate {
                    value: v,
                    stderr: (d * f.stderr()).abs(),
                }
            })
            .collect();
        let var_x = Estimate {
            value: d0 * total.var.mean(),
            stderr: d0 * total.var.stderr(),
        };
        TimePrediction {
            t: self.t,
            phi_top: *phi.last().unwrap_or(&1.0),
            q: q.clone(),
            log_phi,
            var_x,
            rows,
            samples: total.var.n,
            runs: total.runs,
            excluded_runs: total.excluded,
            near: total.near,
        }
    }
}
