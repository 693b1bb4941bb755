//! The fast `D_rr` estimator: importance-sampled Monte Carlo over run geometries.
//!
//! # What is estimated
//! For a swimmer suspension of number density `n`, runs of mean duration `τ̄ = λ̄/V`:
//! - single-run value (the paper's): `D₁ = (n / 6τ̄) ∫ E_k |Δ|² d³r`;
//! - long-time value over a stationary chain of runs of one swimmer:
//!   `D = (n / 6τ̄) ∫ E[ |Δ₀|² + 2 Σ_{l=1..m} Δ₀·Δ_l ] d³r`,
//!   the Green–Kubo sum of run–run correlations truncated at `m` lags ([`ChainLength`]).
//!
//! `Δ_l` is the far-field displacement ([`crate::run::run_effect`], folded by the domain) of
//! run `l`, zeroed when that run's folded path passes within the exclusion radius `ε` of the
//! tracer (decided per whole run). `r` is the start of run 0 relative to the tracer, over the box
//! (or all space).
//!
//! # Why importance sampling
//! `|Δ|²` diverges like `1/ρ²` at each run end (`ρ` = distance from the end to the tracer), so
//! with uniformly drawn starts `E[(|Δ|²/q)²] = ∫ ρ⁻⁴ ρ² dρ` diverges: infinite variance, and error
//! bars that mean nothing. We draw the start from a mixture (multiple importance sampling with
//! the balance heuristic, weight `1/q_mix`):
//! - `uniform` in the cube (box domains only), weight `w_u`;
//! - `start`: the start of run 0 at `ρ û` from the tracer, `û` uniform, `ρ` from the radial law
//!   `g(ρ) = R/(ρ+R)²` truncated at `ρ_max` (`L/2` in a box, ∞ in open space), so the 3-D
//!   density is `q(ρ) = g(ρ) / (4πρ² G(ρ_max))`, `∝ 1/(Rρ²)` near the tracer and `∝ R/ρ⁴` far away;
//! - `end`: the same law for the end of run 0; run 0 is then evaluated backwards from its end
//!   (folding preserves volume, so the start's density is `q(|end|)`). A chain of runs
//!   places any of its vertices this way.
//!
//! With `R ≈ λ̄` this density tracks `|Δ|²` both near the ends (`1/ρ²`) and in the far field
//! (`λ²/ρ⁴`), so `|Δ|²/q_mix` is bounded: finite variance, and a relative error per sample that
//! does not grow as `λ/L → 0`. Products `Δ₀·Δ_l` with `l ≥ 2` have only integrable `1/ρ`
//! singularities, and `Δ₀·Δ₁` shares run 0's end, which the `end` component covers.
//!
//! # Reproducibility
//! Samples come in blocks of [`BLOCK`], block `b` drawing from
//! `rng::stream(seed, Purpose::DrrBlock, b)`. Blocks are the units of a [`Driver`]: they run in
//! parallel and are merged in index order, so results are bit-identical for any thread count,
//! resumed or sharded. With a relative-error target, blocks are run in rounds whose sizes
//! depend only on the results so far ([`Driver::rounds`]).

use std::time::Instant;

pub use super::chain::{chain_runs, BlockTally};
use super::chain::{push_integrands, ChainBuf, Proposal};
use crate::domain::Boundary;
use crate::driver::{self, Driver, Exec, PoolError};
use crate::model::Model;
use crate::rng::{stream, Purpose};
use crate::scene::{ChainLength, DrrStop, Scene};
use crate::simd::{dispatch, Isa, Kernel, SimdPath};
use crate::stats::{Estimate, Tally};

/// Samples per block (one random stream each).
pub const BLOCK: u64 = 1 << 14;

/// Lags the automatic chain length adds in a box (see [`lags`]).
pub const BOX_LAGS: u32 = 16;

/// Most lags the automatic chain length will choose: enough for `|g|^l < 1e-4` up to
/// `|g| ≈ 0.866` in open space. A tumble law closer to `|g| = 1` gets this many and a
/// warning with the correlation left ([`DrrResult::warnings`]): the lag tallies cost about
/// `lags²` per chain, so a longer chain is the user's choice (`chain = N`).
pub const MAX_AUTO_LAGS: u32 = 64;

/// The correlation `|g|^l` below which the automatic chain stops.
pub const AUTO_CHAIN_TAIL: f64 = 1e-4;

/// Everything the estimator needs, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct DrrConfig {
    /// The swimmers, laws, domain, density and exclusion radius (infinite runs have no
    /// reorientation diffusivity).
    pub model: Model,
    /// Stopping rule.
    pub stop: DrrStop,
    /// Lags of run–run correlation in the long-time value.
    pub chain: ChainLength,
    /// Seed and threads.
    pub exec: Exec,
    /// Sample antithetic pairs where they are valid ([`antithetic`]; on by default). Off only
    /// to test them against the plain chains.
    pub antithetic: bool,
}

/// Why a configuration cannot be estimated.
#[derive(Debug, thiserror::Error)]
pub enum DrrError {
    /// The scene has no `[measure.drr]`.
    #[error("the scene has no [measure.drr] table")]
    NoMeasure,
    /// `measure.drr` needs the far field.
    #[error("measure.drr estimates the far-field diffusivity: add effects.far_field (e.g. far_field = {{ exclusion = 1.0 }})")]
    NoFarField,
    /// Infinite runs.
    #[error("swimmer.run.law = \"infinite\": straight swimmers never reorient, so D_rr is not defined; use measure.msd")]
    InfiniteRuns,
    /// A tumble law that keeps or exactly reverses the direction (`|g| = 1`) with an automatic
    /// chain: the runs never decorrelate.
    #[error(
        "swimmer.tumble has mean cosine g = {g}: every tumble keeps or reverses the direction, \
         so the runs never decorrelate and the long-time D does not exist (it grows with the \
         number of runs); give a chain length (chain = N, or --chain N) for the D of runs \
         correlated over N lags, or a tumble law with |g| < 1"
    )]
    NoDecorrelation {
        /// The mean cosine of the tumble angle.
        g: f64,
    },
    /// The thread pool could not be built.
    #[error(transparent)]
    ThreadPool(#[from] PoolError),
}

impl crate::error::Classify for DrrError {
    /// The worker threads are a failure while running; the rest are refusals of the scene.
    fn class(&self) -> crate::error::ErrorClass {
        match self {
            DrrError::ThreadPool(e) => crate::error::Classify::class(e),
            DrrError::NoMeasure
            | DrrError::NoFarField
            | DrrError::InfiniteRuns
            | DrrError::NoDecorrelation { .. } => crate::error::ErrorClass::BadInput,
        }
    }
}

impl DrrConfig {
    /// The estimate of `model` with `stop` and `chain`, run as `exec`.
    pub fn new(model: Model, stop: DrrStop, chain: ChainLength, exec: Exec) -> DrrConfig {
        DrrConfig {
            model,
            stop,
            chain,
            exec,
            antithetic: true,
        }
    }

    /// Build from a validated scene with a `[measure.drr]` table and a far field.
    pub fn from_scene(scene: &Scene) -> Result<DrrConfig, DrrError> {
        let m = scene.measures.drr.ok_or(DrrError::NoMeasure)?;
        scene.effects.far_field.ok_or(DrrError::NoFarField)?;
        if matches!(scene.run_law, crate::swimmer::RunLaw::Infinite) {
            return Err(DrrError::InfiniteRuns);
        }
        let g = scene.tumble.mean_cosine();
        if matches!(m.chain, ChainLength::Auto) && g.abs() >= 1.0 - 1e-12 {
            return Err(DrrError::NoDecorrelation { g });
        }
        Ok(DrrConfig::new(
            Model::from_scene(scene),
            m.stop,
            m.chain,
            Exec::from_scene(scene),
        ))
    }

    /// Number of correlation lags used: as given, or chosen automatically ([`lags`]).
    pub fn lags(&self) -> u32 {
        lags(&self.model, self.chain)
    }
}

/// The largest relative tail `2 μ*^m/(1 − μ*)` of `D₁` ([`super::mixing::tail_bound`]) that the
/// automatic chain leaves out when it stops early on the mixing bound ([`lags`]).
pub const MIXING_TAIL: f64 = 1e-5;

/// Number of correlation lags of `chain` for `model`: as given, or chosen automatically.
///
/// Automatic rule: a tumble law with mean cosine `g` keeps memory over `l` runs like `|g|^l`;
/// we keep lags until `|g|^l <` [`AUTO_CHAIN_TAIL`] (at most [`MAX_AUTO_LAGS`]). In a box, positions and
/// the box fold correlate consecutive runs even for uniform tumbles. Measured at
/// `λ/L = 0.8` they alternate in sign and shrink by a factor ≈ 0.45 per lag (antipodal;
/// faster for periodic), so a box adds [`BOX_LAGS`] lags, which leaves a tail below 1e-5
/// of `D_bulk` (checked by `tests/drr.rs::chain_length_is_converged`). Uniform tumbles in open
/// space are uncorrelated (the Oseen field is transverse, the mean of the next run's
/// displacement longitudinal), so 0 lags there.
///
/// In a periodic box with uniform tumbles the lags after `m` add at most
/// `2 μ*^m/(1 − μ*)` of `D₁` ([`super::mixing`]: the positions forget their start at the rate
/// `μ*` per run). When fewer than [`BOX_LAGS`] lags bring that below [`MIXING_TAIL`], the chain
/// stops there: 6 lags at `λ = L` (fixed runs), 3 at `λ = 10 L`. The omitted lags cost as much
/// as the others and, being near zero, add only variance.
pub fn lags(model: &Model, chain: ChainLength) -> u32 {
    let memory = memory_lags(model, chain);
    match (chain, mixing_lags(model)) {
        (ChainLength::Auto, Some(m)) => memory.min(m),
        _ => memory,
    }
}

/// The lags the mixing bound allows in `model`'s domain, when it applies (a periodic box,
/// uniform tumbles) and needs fewer than [`BOX_LAGS`].
pub fn mixing_lags(model: &Model) -> Option<u32> {
    let side = match (model.domain.boundary(), model.domain.side()) {
        (Boundary::Periodic, Some(l)) => l,
        _ => return None,
    };
    if !matches!(model.tumble, crate::swimmer::TumbleLaw::Uniform) {
        return None;
    }
    let mu = super::mixing::second_eigenvalue(&model.run_law, side);
    super::mixing::lags_for(mu, MIXING_TAIL, BOX_LAGS)
}

/// [`lags`] without the mixing bound: the tumble law's memory and, in a box, [`BOX_LAGS`]
/// (the split's rule, whose near field the bound does not cover).
pub fn memory_lags(model: &Model, chain: ChainLength) -> u32 {
    match chain {
        ChainLength::Lags(m) => m,
        ChainLength::Auto => {
            let g = model.tumble.mean_cosine().abs();
            let tumble_lags = if g < 1e-12 {
                0
            } else if g >= 1.0 {
                MAX_AUTO_LAGS
            } else {
                (AUTO_CHAIN_TAIL.ln() / g.ln())
                    .ceil()
                    .clamp(1.0, f64::from(MAX_AUTO_LAGS)) as u32
            };
            let box_lags = if matches!(model.domain.boundary(), Boundary::Unbounded) {
                0
            } else {
                BOX_LAGS
            };
            (tumble_lags + box_lags).min(MAX_AUTO_LAGS)
        }
    }
}

/// Result of a `D_rr` estimate, with its cost.
#[derive(Debug, Clone, PartialEq)]
pub struct DrrResult {
    /// Long-time diffusivity `D` (length²/time).
    pub d: Estimate,
    /// Bulk value `D_bulk = (4π/3)(κ/V)² n V`.
    pub d_bulk: f64,
    /// `D / D_bulk`.
    pub ratio: Estimate,
    /// Single-run value `D₁ / D_bulk`.
    pub single_run_ratio: Estimate,
    /// Correlation correction `(D − D₁)/D_bulk`, with the standard error of the difference.
    pub correlation_ratio: Estimate,
    /// Per-lag contributions `2 (n/6τ̄) ∫E[Δ₀·Δ_l] / D_bulk`, `l = 1..m`.
    pub lag_ratios: Vec<Estimate>,
    /// Lags used.
    pub chain: u32,
    /// Sampled chains.
    pub samples: u64,
    /// Sampled runs (`samples × M`, [`chain_runs`]).
    pub runs: u64,
    /// Runs excluded by `ε`.
    pub excluded_runs: u64,
    /// Wall time (s).
    pub wall_s: f64,
    /// What the user should know about this estimate: an automatic chain cut at
    /// [`MAX_AUTO_LAGS`] with correlation left, or every run excluded (then `D = 0 ± 0` says
    /// only that `D` is below what these samples resolve).
    pub warnings: Vec<String>,
}

impl DrrResult {
    /// Sampled runs per second of wall time.
    pub fn runs_per_s(&self) -> f64 {
        if self.wall_s > 0.0 {
            self.runs as f64 / self.wall_s
        } else {
            0.0
        }
    }
}

/// Run one block of `n` sampled chains from stream `block`.
///
/// One sample is a stationary chain of `M` runs ([`chain_runs`]) with vertices `x_0..x_M`
/// (run ends, relative to the tracer). The tracer's position relative to the chain is drawn
/// from the mixture of a uniform component and radial components around *every* vertex
/// (choose a vertex, place it, evaluate the chain outwards from it), so the `1/ρ`
/// singularity of every run end is covered. The sample's integrands are
/// `C₀ = (1/M) Σ_j |Δ_j|² / q` and `C_l = (1/(M−l)) Σ_j Δ_j·Δ_{j+l} / q`, each unbiased for its
/// run–run correlation integral by stationarity.
fn run_block(
    path: SimdPath,
    cfg: &DrrConfig,
    prop: &Proposal,
    lags: u32,
    block: u64,
    n: u64,
) -> BlockTally {
    struct Op<'a> {
        cfg: &'a DrrConfig,
        prop: &'a Proposal,
        lags: u32,
        block: u64,
        n: u64,
    }
    impl Kernel for Op<'_> {
        type Out = BlockTally;
        #[inline(always)]
        fn run<I: Isa>(self) -> BlockTally {
            run_block_on::<I>(self.cfg, self.prop, self.lags, self.block, self.n)
        }
    }
    dispatch(
        path,
        Op {
            cfg,
            prop,
            lags,
            block,
            n,
        },
    )
}

/// [`run_block`]'s body, compiled for vector path `I`.
#[inline(always)]
fn run_block_on<I: Isa>(
    cfg: &DrrConfig,
    prop: &Proposal,
    lags: u32,
    block: u64,
    n: u64,
) -> BlockTally {
    let mut rng = stream(cfg.exec.seed, Purpose::DrrBlock, block);
    let eps2 = cfg.model.exclusion * cfg.model.exclusion;
    let domain = &cfg.model.domain;
    let m = chain_runs(lags);
    let mut t = BlockTally {
        lags: vec![Tally::default(); lags as usize],
        ..Default::default()
    };
    let mut b = ChainBuf::new(m);
    let w_vertex = prop.w_ends * 2.0 / (m as f64 + 1.0);
    if cfg.antithetic && antithetic(&cfg.model, m) {
        run_antithetic::<I, _>(cfg, prop, lags, (&mut b, w_vertex), (n, &mut rng), &mut t);
        return t;
    }
    for _ in 0..n {
        b.draw(&cfg.model, &mut rng);
        let v = b.place(prop, domain, &mut rng);
        let q = prop.w_uniform * prop.inv_volume
            + w_vertex * prop.radial_density(b.x[v].norm_squared());
        let q = b.evaluate::<I>(domain, v, prop, (q, w_vertex), eps2, &mut t.excluded);
        // 1/q → 0 where q → ∞ (a run end exactly at the tracer): the right limit of Δ²/q,
        // since Δ² grows only like 1/ρ² there while q grows like 1/ρ².
        let w = if q.is_finite() { 1.0 / q } else { 0.0 };
        b.tally(lags, w, &mut t);
    }
    t
}

/// Whether the samples of `model` with chains of `m` runs are antithetic pairs
/// ([`run_antithetic`]): uniform tumbles (each direction independent of the others, so
/// reversing one keeps the chain's law) and at least two runs (a vertex shared by two runs).
pub fn antithetic(model: &Model, m: usize) -> bool {
    m >= 2 && matches!(model.tumble, crate::swimmer::TumbleLaw::Uniform)
}

/// [`run_block_on`]'s samples as antithetic pairs. A chain whose placed vertex `v` is shared by
/// two runs is evaluated twice: as drawn, and with the direction of one of those two runs
/// reversed (run `v`, or run `v − 1` when fewer runs lie before `v`), the other half of the
/// chain and `x_v` kept, only the changed half re-evaluated. The sample is the mean of the two
/// integrands, each with its own weight `1/q`.
///
/// Why: near the placed vertex the two runs' displacements are `≈ ±A_k(x_v)`, singular like
/// `1/ρ`, and `A_{−k} = −A_k`; so reversing one of them flips the sign of the lag-1 product
/// `Δ_{v−1}·Δ_v` and of that run's products with the rest of the chain, the integrands' largest
/// fluctuations, and leaves `|Δ|²` as it was. With uniform tumbles the directions are
/// independent and isotropic, so the partner is a chain of the same law, placed by the same
/// rule: each of the two is an unbiased sample, and so is their mean.
#[inline(always)]
fn run_antithetic<I: Isa, R: rand::Rng + ?Sized>(
    cfg: &DrrConfig,
    prop: &Proposal,
    lags: u32,
    (b, w_vertex): (&mut ChainBuf, f64),
    (n, rng): (u64, &mut R),
    t: &mut BlockTally,
) {
    let eps2 = cfg.model.exclusion * cfg.model.exclusion;
    let domain = &cfg.model.domain;
    let m = b.k.len();
    let pw = (prop, w_vertex);
    let mut first = vec![0.0; lags as usize + 1];
    let mut second = first.clone();
    let mut unused = 0u64;
    let weight = |q: f64| if q.is_finite() { 1.0 / q } else { 0.0 };
    for _ in 0..n {
        b.draw(&cfg.model, rng);
        let v = b.place(prop, domain, rng);
        let q_v = prop.w_uniform * prop.inv_volume
            + w_vertex * prop.radial_density(b.x[v].norm_squared());
        let fwd = b.half::<I>(domain, (v, true), pw, (0.0, eps2), &mut t.excluded);
        let bwd = b.half::<I>(domain, (v, false), pw, (0.0, eps2), &mut t.excluded);
        b.integrands(lags, weight(q_v + fwd + bwd), &mut first);
        if v == 0 || v == m {
            push_integrands(&first, t);
            continue;
        }
        let q2 = if m - v <= v {
            b.k[v] = -b.k[v];
            q_v + b.half::<I>(domain, (v, true), pw, (0.0, eps2), &mut unused) + bwd
        } else {
            b.k[v - 1] = -b.k[v - 1];
            q_v + fwd + b.half::<I>(domain, (v, false), pw, (0.0, eps2), &mut unused)
        };
        b.integrands(lags, weight(q2), &mut second);
        for (a, c) in first.iter_mut().zip(&second) {
            *a = 0.5 * (*a + c);
        }
        push_integrands(&first, t);
    }
}

/// The weight of the proposal's uniform component in a box: 0.05, except for periodic runs
/// longer than the box side, where it rises (log-linearly in `λ̄/L`) to 0.5 at `λ̄ ≥ 4L`.
///
/// Short runs concentrate the integrand near the run ends, where the radial components put
/// their draws; runs many times the box side spread it over the whole cube. Measured with
/// `stir drr --beta 2 --box 250 --exclusion 1 --samples 1e6` (relative error × √(CPU s/2),
/// weights 0.02–0.95): the best weight was 0.02–0.05 at `λ/L = 0.1` (12% below 0.2's figure),
/// 0.05 at `λ/L = 1` in both conventions (2–5%), and 0.5–0.8 at `λ/L = 10` periodic (17%),
/// where antipodal runs still did best with 0.05 (their displacements stay bounded, so the
/// integrand keeps its peaks at the run ends).
pub fn uniform_weight(model: &Model) -> f64 {
    let Some(l) = model.domain.side() else {
        return 0.0;
    };
    let x = model.run_law.mean() / l;
    // NaN (a degenerate box) takes the short-run weight too.
    if x.is_nan() || x <= 1.0 || model.domain.boundary() != Boundary::Periodic {
        return 0.05;
    }
    // 0.05 · 10^(log10(x)/log10(4)) reaches 0.5 at x = 4.
    (0.05 * x.powf(std::f64::consts::LN_10 / 4f64.ln())).min(0.5)
}

/// Run the estimator.
///
/// # Errors
/// [`DrrError::ThreadPool`] when the worker threads cannot be started.
pub fn estimate_drr(cfg: &DrrConfig) -> Result<DrrResult, DrrError> {
    estimate_drr_with(cfg, &driver::Silent)
}

/// [`estimate_drr`], reporting each finished block to `progress` and, with a relative-error
/// target, the error reached after each round. After an interruption ([`crate::interrupt`])
/// no block starts and the result is incomplete: callers check `interrupt::requested()`.
/// The progress is told to expect [`drr_blocks`] blocks, or with a relative-error target
/// the blocks of the rounds so far (a caller that knows better sets up its own [`Driver`]
/// and calls [`estimate_drr_on`]).
///
/// # Errors
/// [`DrrError::ThreadPool`] when the worker threads cannot be started.
pub fn estimate_drr_with(
    cfg: &DrrConfig,
    progress: &dyn driver::Progress,
) -> Result<DrrResult, DrrError> {
    let d = Driver::new(cfg.exec.threads)?.progress(progress);
    d.expect(first_expectation(&cfg.stop));
    Ok(estimate_drr_on(cfg, &d, 0))
}

/// The blocks a progress report first expects: all of a fixed-sample estimate, the first
/// round of a relative-error one.
pub fn first_expectation(stop: &DrrStop) -> u64 {
    match stop {
        DrrStop::Samples(_) => drr_blocks(stop),
        DrrStop::RelError { .. } => drr_blocks(stop).min(driver::FIRST_ROUND),
    }
}

/// The blocks of a fixed-sample estimate (`samples = N`: `⌈N / BLOCK⌉`), or the most a
/// relative-error target may run (`⌈max_samples / BLOCK⌉`).
pub fn drr_blocks(stop: &DrrStop) -> u64 {
    match *stop {
        DrrStop::Samples(n) => n.div_ceil(BLOCK),
        DrrStop::RelError { max_samples, .. } => max_samples.div_ceil(BLOCK).max(1),
    }
}

/// The result of blocks `tallies` (each block's tally, in index order) merged as the
/// estimator merges them with `samples = N`, with wall time `wall_s`: how `stir merge`
/// assembles the shards of an estimate.
pub fn result_from_blocks(cfg: &DrrConfig, tallies: &[BlockTally], wall_s: f64) -> DrrResult {
    let mut acc = BlockTally::default();
    for t in tallies {
        acc.merge(t);
    }
    finish(cfg, cfg.lags(), acc, wall_s)
}

/// The estimate on `driver`, whose units `first..first + drr_blocks(&cfg.stop)` are its
/// blocks (unit `first + b` is block `b`, from stream `b`): the resumed ones are used, the
/// others run (only the shard's, if the driver has one). With a relative-error target the
/// rounds are replayed exactly (their sizes depend only on the results so far), so a resumed
/// estimate gives the same bits. After a halt the result is incomplete (callers check
/// [`Driver::halted`]).
pub fn estimate_drr_on(cfg: &DrrConfig, driver: &Driver<BlockTally>, first: u64) -> DrrResult {
    let start = Instant::now();
    let lags = cfg.lags();
    // The radial scale is the run length, or the exclusion radius when that is larger: the
    // integrand lives outside the exclusion capsule, at ρ ≳ ε, and a scale λ ≪ ε would put
    // all but a fraction λ/ε of the radial draws inside it (every run excluded, and the
    // estimate carried by a few rare draws, with error bars that do not cover each other).
    let scale = cfg.model.run_law.mean().max(cfg.model.exclusion);
    let prop = Proposal::with_uniform(cfg.model.domain, scale, uniform_weight(&cfg.model));
    // One vector path for the whole estimate (see `SimdPath::folds`).
    let path = SimdPath::detect().folds();
    let blocks = drr_blocks(&cfg.stop);
    // Samples over all blocks: the last block of `samples = N` is partial.
    let total = match cfg.stop {
        DrrStop::Samples(n) => n,
        DrrStop::RelError { .. } => blocks * BLOCK,
    };
    let unit = |u: u64| {
        let b = u - first;
        run_block(path, cfg, &prop, lags, b, (total - b * BLOCK).min(BLOCK))
    };
    let tally = match cfg.stop {
        DrrStop::Samples(_) => driver.fold(first..first + blocks, BlockTally::default(), unit),
        DrrStop::RelError { target, .. } => driver.rounds(
            first,
            driver::RelError {
                target,
                max_units: blocks,
                first_round: driver::FIRST_ROUND,
            },
            BlockTally::default(),
            unit,
            |t| Some((t.pair.x.mean(), t.pair.x.stderr())),
        ),
    };
    finish(cfg, lags, tally, start.elapsed().as_secs_f64())
}

fn finish(cfg: &DrrConfig, lags: u32, t: BlockTally, wall_s: f64) -> DrrResult {
    let m = &cfg.model;
    let kv = m.swimmer.kappa_over_v();
    let tau = m.run_law.mean() / m.swimmer.speed;
    // D = (n / 6τ̄) (κ/V)² ∫ E[...] d³r
    let c = m.density / (6.0 * tau) * kv * kv;
    let d_bulk = m.swimmer.d_bulk(m.density);
    let est = |x: &Tally| Estimate {
        value: x.mean(),
        stderr: x.stderr(),
    };
    let d = est(&t.pair.x).scaled(c);
    let d1 = est(&t.pair.y).scaled(c);
    let corr = Estimate {
        value: t.pair.x.mean() - t.pair.y.mean(),
        stderr: t.pair.diff_stderr(),
    }
    .scaled(c);
    // D_bulk = 0 when β = 0 or n = 0: then D = 0 exactly and the ratio is reported as 0 ± 0
    // rather than NaN.
    let ratio_of = |e: Estimate| {
        if d_bulk > 0.0 {
            e.scaled(1.0 / d_bulk)
        } else {
            Estimate {
                value: 0.0,
                stderr: 0.0,
            }
        }
    };
    let samples = t.pair.x.n;
    let runs = samples * chain_runs(lags) as u64;
    let mut warnings = Vec::new();
    let g = m.tumble.mean_cosine().abs();
    let left = g.powi(lags as i32);
    if matches!(cfg.chain, ChainLength::Auto) && g >= 1e-12 && left > AUTO_CHAIN_TAIL {
        let box_lags = match m.domain.boundary() {
            Boundary::Unbounded => 0.0,
            _ => f64::from(BOX_LAGS),
        };
        let needed = (AUTO_CHAIN_TAIL.ln() / g.ln()).ceil() + box_lags;
        warnings.push(format!(
            "the automatic chain stops at {lags} lags, where the tumble correlation |g|^{lags} = \
             {left:.2e} is still above {AUTO_CHAIN_TAIL:e}: the long-time D misses the lags left \
             out (it is low, possibly by much more than its error bar); |g|^l < \
             {AUTO_CHAIN_TAIL:e} needs about {needed} lags (--chain {needed}, chain = {needed}; \
             the lag tallies cost about lags² per chain)"
        ));
    }
    if samples > 0 && runs > 0 && t.excluded >= runs {
        warnings.push(format!(
            "every one of the {runs} runs passed within the exclusion radius ε = {} of its \
             tracer, so no run contributed: D = 0 ± 0 only says that D is below what these \
             samples resolve (λ = {} is small against ε: lower the exclusion or lengthen the \
             runs)",
            crate::numfmt::sig(m.exclusion, 6),
            crate::numfmt::sig(m.run_law.mean(), 6)
        ));
    }
    DrrResult {
        d,
        d_bulk,
        ratio: ratio_of(d),
        single_run_ratio: ratio_of(d1),
        correlation_ratio: ratio_of(corr),
        lag_ratios: t.lags.iter().map(|l| ratio_of(est(l).scaled(c))).collect(),
        chain: lags,
        samples,
        runs,
        excluded_runs: t.excluded,
        wall_s,
        warnings,
    }
}
