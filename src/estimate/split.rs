//! The entrainment–reorientation split (`stir split`, `[measure.split]`): in open space, for a
//! dilute suspension of uncorrelated swimmers,
//!
//! `D_total = D_rr + D_entr + residual`, all in units of `n V a⁴`:
//! - `D_rr`: the far-field point-dipole diffusivity of the run and tumble laws (the fast
//!   estimator of [`super::drr`] with no exclusion, long-time value); `(4π/3) β²` for uniform
//!   tumbles;
//! - `D_entr = (1/6) ∫ |Δ_pass(ρ)|² 2πρ dρ`: infinite straight passes at impact parameter `ρ`
//!   with the tracer moving in the full squirmer field
//!   ([`drift_integrals`](crate::kernel::near_field::drift_integrals)), with a path length and a
//!   `ρ` range large enough that the value no longer changes ([`EntrainmentSettings`]);
//! - `D_total`: the full model, finite runs with the near field on: the same long-time
//!   estimator, each run acting on the tracer through the far-field closed form, except the runs
//!   whose straight path passes within `R_near` of the tracer, which move it by the moving-tracer
//!   integration in the full field (no exclusion radius: the body excludes);
//! - `residual = D_total − D_rr − D_entr`.
//!
//! # Shared samples
//! `D_total` and `D_rr` come from the same sampled chains, weights and runs: for most samples no
//! run comes within `R_near` and the two integrands are equal, so their difference (and the
//! residual's error) is estimated from the joint samples (a [`PairTally`]), not by adding the
//! variances of two unrelated runs. The chain geometry is the fast estimator's: a tracer held
//! at the origin, runs as straight translations of the swimmer. A near run's displacement is
//! the moving tracer's, but the tracer's own displacement does not move the later runs of the
//! chain (which the event engine does: see the README's engine cross-check).
//!
//! # The body excludes
//! A run that would start with the tracer inside the swimmer's body (`|p| < a`) contributes
//! nothing to `D_total`: a tracer is never inside a body (the event engine keeps them out), and
//! the moving-tracer integration would otherwise push such a tracer along the whole run.
//! `D_rr` is the point-dipole value and keeps those starts.
//!
//! # Variance
//! The importance sampler of [`super::drr`] places chain vertices with density `∝ 1/ρ²` near
//! the tracer; the far-field integrand diverges like `1/ρ²` at a run end, and the near field
//! caps it at the body. The moving-tracer integration runs only for the samples whose run
//! passes within `R_near` (counted in [`SplitResult::near_runs`]).

use super::chain::Proposal;
use super::drr::{first_expectation, DrrError, BLOCK};
use crate::domain::Domain;
use crate::driver::{self, Driver, Exec};
use crate::kernel::near_field::ClosedRegion;
use crate::kernel::squirmer::Squirmer;
use crate::model::Model;
use crate::scene::{ChainLength, DrrStop, Scene};
use crate::simd::{dispatch, Isa, Kernel, SimdPath};
use crate::stats::{Estimate, PairTally, Tally};
use std::time::Instant;

mod chain;

use chain::{run_block, SplitProposal};

pub use super::entrainment::{entrainment, entrainment_by_sampling, EntrainmentSettings};
use super::split_capture::{Capture, CaptureCost};
pub use super::split_capture::{CaptureChoice, CaptureWeights};

/// Everything `stir split` needs.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitConfig {
    /// The swimmer and laws; its domain must be unbounded and its exclusion 0 (the far field
    /// of `D_rr`, [`Model::point_dipoles_in_open_space`]).
    pub model: Model,
    /// Stopping rule.
    pub stop: DrrStop,
    /// Lags of run–run correlation ([`split_lags`]).
    pub chain: ChainLength,
    /// `R_near` (length).
    pub near_radius: f64,
    /// The near-field integrator's tolerance.
    pub tolerance: f64,
    /// `D_entr`'s quadrature.
    pub entrainment: EntrainmentSettings,
    /// Seed and threads.
    pub exec: Exec,
    /// The capture components of the chains' proposal ([`super::split_capture`]);
    /// [`CaptureWeights::OFF`] is the natural-rate estimator.
    pub capture: CaptureChoice,
}

impl SplitConfig {
    /// The split of a validated scene: its swimmer and laws as point dipoles in open space;
    /// the stopping rule and chain of `[measure.split]`, else of `[measure.drr]` (which the
    /// `stir split` flags fill), else the estimator's defaults; `R_near` and the tolerance of
    /// its near field, else their defaults; the capture weights by default
    /// ([`CaptureChoice::Auto`]).
    pub fn from_scene(scene: &Scene) -> SplitConfig {
        let (stop, chain) = match (&scene.measures.split, &scene.measures.drr) {
            (Some(m), _) => (m.stop, m.chain),
            (None, Some(d)) => (d.stop, d.chain),
            (None, None) => (
                DrrStop::Samples(crate::scene::validate::DEFAULT_DRR_SAMPLES),
                ChainLength::Auto,
            ),
        };
        let nf = scene.effects.near_field.unwrap_or(crate::scene::NearField {
            radius: crate::scene::NearField::DEFAULT_RADIUS * scene.swimmer.radius,
            tolerance: crate::scene::NearField::DEFAULT_TOLERANCE,
        });
        SplitConfig {
            model: Model::from_scene(scene).point_dipoles_in_open_space(),
            stop,
            chain,
            near_radius: nf.radius,
            tolerance: nf.tolerance,
            entrainment: EntrainmentSettings::default_for(scene.swimmer.radius),
            exec: Exec::from_scene(scene),
            capture: CaptureChoice::Auto,
        }
    }
}

/// `stir split`'s result; diffusivities in units of `n V a⁴`.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitResult {
    /// `D_total`.
    pub d_total: Estimate,
    /// `D_rr`.
    pub d_rr: Estimate,
    /// `D_entr` (the error is the quadrature's estimate).
    pub d_entr: Estimate,
    /// `D_total − D_rr − D_entr`, its error from the joint samples and the quadrature.
    pub residual: Estimate,
    /// `D_total − D_rr` from the joint samples.
    pub near_part: Estimate,
    /// Correlation lags summed.
    pub chain: u32,
    /// Sampled chains.
    pub samples: u64,
    /// Runs integrated in the full field (within `R_near`).
    pub near_runs: u64,
    /// Of those, runs with the tracer in the closed-streamline region at the start.
    pub trapped_runs: u64,
    /// Integrator steps.
    pub steps: u64,
    /// Sampled runs that would start with the tracer inside the body (left out of `D_total`).
    pub inside_body: u64,
    /// The rides' share of `D_total`: the `|Δ_j|²` terms of the runs marked `trapped`.
    pub d_ride: Estimate,
    /// The lag terms `Δ_j·Δ_{j+l}` with a trapped run on either side.
    pub d_ride_lag: Estimate,
    /// The capture weights used.
    pub capture: CaptureWeights,
    /// Chains drawn by a capture component.
    pub capture_drawn: u64,
    /// Near-field integrations the capture components made (inverse runs of the draws and the
    /// forward runs of their densities), and their steps (not in `near_runs`, `steps`).
    pub capture_runs: u64,
    pub capture_steps: u64,
    /// Wall time (s).
    pub wall_s: f64,
}

/// Per-block sums (journaled by `crate::ops` for resumed and sharded splits).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SplitTally {
    /// (total, rr) long-time integrands, jointly.
    long: PairTally,
    /// The total's ride terms and ride lag terms ([`ride_parts`]).
    ride: Tally,
    ride_lag: Tally,
    near_runs: u64,
    trapped: u64,
    steps: u64,
    inside: u64,
    capture: CaptureCost,
}

impl driver::Sums for SplitTally {
    fn merge(&mut self, o: &SplitTally) {
        self.long.merge(&o.long);
        self.ride.merge(&o.ride);
        self.ride_lag.merge(&o.ride_lag);
        self.inside += o.inside;
        self.near_runs += o.near_runs;
        self.trapped += o.trapped;
        self.steps += o.steps;
        self.capture.merge(&o.capture);
    }
}

/// Correlation lags of `D_total` (and `D_rr`, from the same chains): the scene's, or with
/// `chain = auto` at least [`SPLIT_MIN_LAGS`]. The far field of point dipoles needs none for
/// uniform tumbles, but the near field does: the tracer's displacement by a run that ends near
/// it is undone, to first order, by the next run that starts there (the source dipole's
/// displacement `(a³/2) r/r³` does not depend on the direction), and only the lag-1 term sees
/// that. At β = 0, λ = 3 a, `D_total` is 0.303 nVa⁴ without lags and 0.147 with 1 to 30.
pub fn split_lags(cfg: &SplitConfig) -> u32 {
    match cfg.chain {
        ChainLength::Lags(m) => m,
        ChainLength::Auto => super::drr::memory_lags(&cfg.model, cfg.chain).max(SPLIT_MIN_LAGS),
    }
}

/// The fewest lags of `chain = auto` in the split (see [`split_lags`]).
pub const SPLIT_MIN_LAGS: u32 = 8;

/// With `rel_error`, the split does not stop before this many rides (runs that start with the
/// tracer in the closed region, `trapped_runs`) have been sampled, when the swimmer has one:
/// the rides carry most of `D_total` at long runs, and a standard error computed before any is
/// seen says nothing about them (at capture weight 0, β = −1, λ = 300 a once stopped at
/// 5.33 ± 0.02 against 26 ± 8). With the capture components they come within the first
/// round.
pub const SPLIT_MIN_RIDES: u64 = 100;

/// Blocks of the first round with `rel_error` (then doubling the total): two, one per core,
/// since the capture components reach 1% at β = 2, λ = 100 a within one block; a stop also
/// waits for [`SPLIT_MIN_RIDES`].
pub const SPLIT_FIRST_ROUND: u64 = 2;

/// Run the split.
///
/// # Errors
/// [`DrrError::ThreadPool`] when the worker threads cannot be started.
pub fn estimate_split(cfg: &SplitConfig) -> Result<SplitResult, DrrError> {
    estimate_split_with(cfg, &driver::Silent)
}

/// [`estimate_split`], reporting each finished block to `progress` (as
/// `super::drr::estimate_drr_with`).
///
/// # Errors
/// [`DrrError::ThreadPool`] when the worker threads cannot be started.
pub fn estimate_split_with(
    cfg: &SplitConfig,
    progress: &dyn driver::Progress,
) -> Result<SplitResult, DrrError> {
    let d = Driver::new(cfg.exec.threads)?.progress(progress);
    d.expect(first_expectation(&cfg.stop));
    Ok(estimate_split_on(cfg, &d, 0))
}

/// The split on `driver`, whose units `first..first + drr_blocks(&cfg.stop)` are its blocks
/// (unit `first + b` is block `b`, from stream `b`), as `super::drr::estimate_drr_on`: resumed
/// blocks are used, the shard's others run, a relative-error target's rounds are replayed
/// exactly. After a halt the result is incomplete (callers check [`Driver::halted`]).
pub fn estimate_split_on(
    cfg: &SplitConfig,
    driver: &Driver<SplitTally>,
    first: u64,
) -> SplitResult {
    let start = Instant::now();
    let lags = split_lags(cfg);
    let sq = Squirmer::new(&cfg.model.swimmer);
    let weights = capture_weights(cfg);
    let prop = SplitProposal::new(
        Proposal::new(Domain::unbounded(), cfg.model.run_law.mean()),
        cfg.near_radius,
        cfg.model.swimmer.radius,
        Capture::new(&sq, weights, cfg.near_radius, cfg.tolerance),
    );
    let path = SimdPath::detect().folds();
    struct Op<'a> {
        cfg: &'a SplitConfig,
        sq: &'a Squirmer,
        prop: &'a SplitProposal,
        lags: u32,
        block: u64,
        n: u64,
    }
    impl Kernel for Op<'_> {
        type Out = SplitTally;
        #[inline(always)]
        fn run<I: Isa>(self) -> SplitTally {
            run_block::<I>(self.cfg, self.sq, self.prop, self.lags, self.block, self.n)
        }
    }
    let blocks = super::drr::drr_blocks(&cfg.stop);
    // Samples over all blocks: the last block of `samples = N` is partial.
    let total = match cfg.stop {
        DrrStop::Samples(n) => n,
        DrrStop::RelError { .. } => blocks * BLOCK,
    };
    let unit = |u: u64| {
        let b = u - first;
        let op = Op {
            cfg,
            sq: &sq,
            prop: &prop,
            lags,
            block: b,
            n: (total - b * BLOCK).min(BLOCK),
        };
        dispatch(path, op)
    };
    // Rides carry most of D_total where they exist, and their error is only seen once some
    // have been sampled (SPLIT_MIN_RIDES).
    let min_rides = if ClosedRegion::new(&sq).is_some() {
        SPLIT_MIN_RIDES
    } else {
        0
    };
    let tally = match cfg.stop {
        DrrStop::Samples(_) => driver.fold(first..first + blocks, SplitTally::default(), unit),
        DrrStop::RelError { target, .. } => driver.rounds(
            first,
            driver::RelError {
                target,
                max_units: blocks,
                first_round: SPLIT_FIRST_ROUND,
            },
            SplitTally::default(),
            unit,
            |t| (t.trapped >= min_rides).then(|| (t.long.x.mean(), t.long.x.stderr())),
        ),
    };
    finish(cfg, &sq, lags, tally, start.elapsed().as_secs_f64())
}

/// Units of each point of a split sweep on a driver: the blocks of its stopping rule
/// ([`super::drr::drr_blocks`]); point `p`'s block `b` is unit `p·B + b`.
pub fn point_units(cfg: &SplitConfig) -> u64 {
    super::drr::drr_blocks(&cfg.stop)
}

/// The splits `configs` (which share one stopping rule, as [`sweep_configs`] makes them) on
/// `driver`, point after point, units as [`point_units`].
pub fn estimate_splits_on(
    configs: &[SplitConfig],
    driver: &Driver<SplitTally>,
) -> Vec<SplitResult> {
    let n = configs.len();
    configs
        .iter()
        .enumerate()
        .map(|(i, c)| {
            if n > 1 {
                driver.context(format!("point {}/{n}", i + 1));
            }
            estimate_split_on(c, driver, i as u64 * point_units(c))
        })
        .collect()
}

/// The result of blocks `tallies` (each block's, in index order) merged as the split merges
/// them with `samples = N`, with wall time `wall_s`: how `stir merge` assembles the shards of
/// a split.
pub fn result_from_blocks(cfg: &SplitConfig, tallies: &[SplitTally], wall_s: f64) -> SplitResult {
    use driver::Sums;
    let mut acc = SplitTally::default();
    for t in tallies {
        acc.merge(t);
    }
    let sq = Squirmer::new(&cfg.model.swimmer);
    finish(cfg, &sq, split_lags(cfg), acc, wall_s)
}

/// The capture weights of `cfg`'s point (its choice resolved for its swimmer and run law).
pub fn capture_weights(cfg: &SplitConfig) -> CaptureWeights {
    cfg.capture.weights(&cfg.model.swimmer, &cfg.model.run_law)
}

fn finish(cfg: &SplitConfig, sq: &Squirmer, lags: u32, t: SplitTally, wall_s: f64) -> SplitResult {
    let a = cfg.model.swimmer.radius;
    // D = (n/6τ) ∫ E[...] d³r with τ = λ̄/V: in units of n V a⁴ that is E[...]/(6 λ̄ a⁴).
    let c = 1.0 / (6.0 * cfg.model.run_law.mean() * a.powi(4));
    let est = |x: &Tally| Estimate {
        value: x.mean(),
        stderr: x.stderr(),
    };
    let d_total = est(&t.long.x).scaled(c);
    let d_rr = est(&t.long.y).scaled(c);
    let near_part = Estimate {
        value: t.long.x.mean() - t.long.y.mean(),
        stderr: t.long.diff_stderr(),
    }
    .scaled(c);
    let d_entr = entrainment(sq, cfg.entrainment, cfg.tolerance);
    let residual = Estimate {
        value: near_part.value - d_entr.value,
        stderr: near_part.stderr.hypot(d_entr.stderr),
    };
    SplitResult {
        d_total,
        d_rr,
        d_entr,
        residual,
        near_part,
        chain: lags,
        samples: t.long.x.n,
        near_runs: t.near_runs,
        trapped_runs: t.trapped,
        steps: t.steps,
        inside_body: t.inside,
        d_ride: est(&t.ride).scaled(c),
        d_ride_lag: est(&t.ride_lag).scaled(c),
        capture: {
            // What ran: no capture components without a closed region.
            let w = capture_weights(cfg);
            Capture::new(sq, w, cfg.near_radius, cfg.tolerance).map_or(CaptureWeights::OFF, |_| w)
        },
        capture_drawn: t.capture.drawn,
        capture_runs: t.capture.runs,
        capture_steps: t.capture.steps,
        wall_s,
    }
}

/// The splits `scene` asks for: the points of its `[measure.split]` sweep, or else the one
/// split of its model (`stir split`).
pub fn configs_of_scene(scene: &Scene) -> Vec<SplitConfig> {
    let base = SplitConfig::from_scene(scene);
    match &scene.measures.split {
        Some(m) => sweep_configs(&base, m),
        None => vec![base],
    }
}

/// The configurations of a `[measure.split]` sweep: every `β` of `m.betas` with every run
/// length of `m.lambdas` (the run law's kind kept), from `base`.
pub fn sweep_configs(base: &SplitConfig, m: &crate::scene::SplitMeasure) -> Vec<SplitConfig> {
    let mut v = Vec::new();
    for &beta in &m.betas {
        for &lambda in &m.lambdas {
            let mut c = base.clone();
            c.model.swimmer.beta = beta;
            c.model = c.model.with_run_length(lambda);
            c.stop = m.stop;
            c.chain = m.chain;
            v.push(c);
        }
    }
    v
}
