//! Cost before work: what a command will compute, estimated from the validated scene before
//! anything runs, and the limits beyond which stir refuses to start without `--force`.
//!
//! # What is counted
//! - **Event engine** (`[measure.msd]`, R realizations of N swimmers and T tracers, K output
//!   times up to `t_last`, mean run time `τ̄ = λ̄/V`): the loop's own work, and each effect's
//!   share ([`crate::world::EffectSpec::work`], from the run's [`MsdShape`]):
//!   - events (run ends) `≈ R·N·(t_last/τ̄ + 1)` when an effect acts through the swimmers'
//!     runs; straight swimmers (`law = "infinite"`) never end a run, so only their `R·N` first
//!     runs;
//!   - the far field's pair evaluations: every run end evaluates its run on every tracer
//!     (`events × T`), and every output time splits every run in progress on every tracer
//!     (`R·N·T·K`); and its folded pieces: a periodic run of length `s` is cut by the faces
//!     into `≈ 1 + s(|k_x|+|k_y|+|k_z|)/L` pieces, `1 + 1.5 s/L` on average over directions; an
//!     antipodal run costs at most two chords more than one piece whatever its length;
//!   - the near field's integrations of its near pairs, and its own proximity pass when no
//!     effect hands it the pairs;
//!   - thermal increments `R·T·t_last/h` (step `h`), and `R·T·K` observations;
//!   - with `[measure.pdf]` at `K_p` times, `R·T·K_p` histogram records (four values each);
//!   - memory: the per-realization sums (`R·K` points of 4 numbers, more with several
//!     effects; with `[measure.pdf]` up to `R·K_p·min(4T, PDF_BINS)` sparse bins of 16 bytes)
//!     and, on each worker, one box's pairs (48 bytes each) and two dense histograms.
//! - **Time stepping** (`method = "timestep"`, step `dt`): the same events, plus
//!   `steps ≈ t_last/dt + K` Heun steps per realization (steps are cut at output times),
//!   each evaluating every (swimmer, tracer) pair twice with the far field on, and four
//!   single-swimmer passes per run end inside a step: `R·(2·steps·N + 4·events)·T` stresslet
//!   lanes (weighted [`STEP_LANE_UNITS`]), the near field's squirmer evaluations, one thermal
//!   increment per tracer and step, and a classification pass over the tracers at each run
//!   start.
//! - **Fast estimator** (`[measure.drr]`, and each point of `[measure.scan]`): the sampled
//!   runs, `samples × chain_runs(lags)`, and their folded pieces as above. With `samples = n`
//!   that is exact. With `rel_error = r` the samples needed are
//!   `(DRR_SPREAD/r)²`, rounded up the way the estimator's rounds double (8, 16, 32, … blocks
//!   of [`BLOCK`]) and capped by `max_samples`.
//!
//! # Units and limits
//! The ledger ([`WorkEstimate`] and the weights) is [`crate::work`]'s. A work unit is one
//! far-field evaluation of a (run, tracer) pair in the event engine's pass,
//! about [`UNITS_PER_SECOND`] a second on the 2-core machine the README's timings come from;
//! the other operations are weighted by their measured cost relative to it (the `*_UNITS`
//! constants). The estimate is an order of magnitude, not a promise: it is what decides
//! whether a command starts. Above [`MAX_WORK_UNITS`] (≈ 17 minutes there) or
//! [`MAX_MEMORY_BYTES`] a command is refused unless it is given `--force`. Every shipped
//! scenario is far below: the largest, `paper_msd_25.toml` (≈ 50 s), estimates at about 5e9.

use crate::estimate::drr::{chain_runs, DrrConfig, BLOCK};
use crate::estimate::scan::sweep_configs;
use crate::numfmt::{duration, sig};
use crate::scene::{DrrStop, MsdMethod, Scene};
use crate::swimmer::RunLaw;
use crate::world::EffectRegistry;

/// Most work a command starts without `--force` (units): about 17 minutes on the reference
/// machine, twenty times the largest shipped scenario.
pub const MAX_WORK_UNITS: f64 = 1e11;
/// Most memory a command may need without `--force` (bytes): a third of the reference
/// machine's 24 GiB.
pub const MAX_MEMORY_BYTES: f64 = 8.0 * (1u64 << 30) as f64;
/// Most journal a command may write without `--force` (bytes).
pub const MAX_JOURNAL_BYTES: f64 = 2.0 * (1u64 << 30) as f64;
/// Journal bytes of one realization's record besides its output times (frame, counters,
/// index; measured on `tests/golden/scenes/straight_antipodal.toml`: about 690).
pub const JOURNAL_RECORD_BYTES: f64 = 700.0;
/// Journal bytes of one output time of one MSD series in a record (measured: about 87 with
/// the sums written as exact decimal `f64`).
pub const JOURNAL_TIME_BYTES: f64 = 90.0;

/// Most distinct bins one pdf histogram can hold (2 significant digits over `[0, 2⁶²]`
/// units: `hdrhistogram` allocates 7296 counters; see `measure::pdf`).
pub const PDF_BINS: f64 = 7296.0;
/// Bytes of one dense pdf histogram on a worker.
pub const PDF_DENSE_BYTES: f64 = 8.0 * PDF_BINS;
/// The relative spread of one sample of the fast estimator assumed with `rel_error`: measured
/// 0.9–1.5 in boxes and up to 2.05 in open space with `ε = a = λ`.
pub const DRR_SPREAD: f64 = 2.0;
/// Bytes of one (swimmer, tracer) pair in the event engine, with the antipodal stamp.
pub const PAIR_BYTES: f64 = 48.0;

pub use crate::work::{
    extra_pieces, MsdShape, WorkEstimate, DRR_RUN_UNITS, EVENT_UNITS, MEAN_AXIS_SUM,
    NEAR_PAIR_UNITS, OBSERVE_UNITS, PDF_Q_UNITS, PDF_RECORD_UNITS, PIECE_UNITS, STEP_LANE_UNITS,
    THERMAL_UNITS, UNITS_PER_SECOND,
};

/// Why a command was refused before it started.
#[derive(Debug, thiserror::Error)]
pub enum CostError {
    /// More work than [`MAX_WORK_UNITS`].
    #[error(
        "{file}: estimated work {} units (≈ {} on the reference machine's 2 cores: {}) exceeds the \
         limit {} (≈ {}); \
         run with --force to start it anyway, or use {}",
        sig(estimate.units(), 2),
        duration(estimate.seconds()),
        estimate.describe(),
        sig(MAX_WORK_UNITS, 2),
        duration(MAX_WORK_UNITS / UNITS_PER_SECOND),
        estimate.hint()
    )]
    TooMuchWork {
        /// The scene file, or `command line`.
        file: String,
        /// The estimate (boxed: it is large, and errors travel by value).
        estimate: Box<WorkEstimate>,
    },
    /// More memory than [`MAX_MEMORY_BYTES`].
    #[error(
        "{file}: estimated memory {} GiB ({}) exceeds the limit {} GiB; run with --force to \
         start it anyway, or use fewer realizations, output times or tracers",
        sig(estimate.memory_bytes / (1u64 << 30) as f64, 2),
        estimate.describe(),
        sig(MAX_MEMORY_BYTES / (1u64 << 30) as f64, 2)
    )]
    TooMuchMemory {
        /// The scene file, or `command line`.
        file: String,
        /// The estimate (boxed: it is large, and errors travel by value).
        estimate: Box<WorkEstimate>,
    },
    /// More journal than [`MAX_JOURNAL_BYTES`].
    #[error(
        "{file}: estimated journal {} GiB (one record per realization: {}) exceeds the limit \
         {} GiB; run with --force to start it anyway, or use fewer realizations or output times",
        sig(estimate.journal_bytes / (1u64 << 30) as f64, 2),
        estimate.describe(),
        sig(MAX_JOURNAL_BYTES / (1u64 << 30) as f64, 2)
    )]
    TooMuchJournal {
        /// The scene file, or `command line`.
        file: String,
        /// The estimate (boxed: it is large, and errors travel by value).
        estimate: Box<WorkEstimate>,
    },
}

impl crate::error::Classify for CostError {
    /// Work or memory beyond the limits is refused as input (`--force` overrides it).
    fn class(&self) -> crate::error::ErrorClass {
        crate::error::ErrorClass::BadInput
    }
}

/// Refuse `estimate` beyond the limits unless `force`. A NaN estimate is refused too (it is
/// not comparable, so it is not within the limit).
pub fn check(estimate: &WorkEstimate, force: bool, file: &str) -> Result<(), CostError> {
    if force {
        return Ok(());
    }
    let within = |x: f64, limit: f64| x.partial_cmp(&limit).is_some_and(|o| o.is_le());
    if !within(estimate.units(), MAX_WORK_UNITS) {
        return Err(CostError::TooMuchWork {
            file: file.to_string(),
            estimate: Box::new(*estimate),
        });
    }
    if !within(estimate.memory_bytes, MAX_MEMORY_BYTES) {
        return Err(CostError::TooMuchMemory {
            file: file.to_string(),
            estimate: Box::new(*estimate),
        });
    }
    if !within(estimate.journal_bytes, MAX_JOURNAL_BYTES) {
        return Err(CostError::TooMuchJournal {
            file: file.to_string(),
            estimate: Box::new(*estimate),
        });
    }
    Ok(())
}

/// What `stir run` computes for `scene`: its sweep (or else its `[measure.drr]`), then its
/// `[measure.msd]`. A measure that cannot run (the estimator with straight swimmers) counts
/// nothing; it fails on its own before any work.
pub fn estimate_scene(scene: &Scene) -> WorkEstimate {
    estimate_scene_with(scene, &EffectRegistry::builtin())
}

/// [`estimate_scene`] with the engine's effects from `registry`.
pub fn estimate_scene_with(scene: &Scene, registry: &EffectRegistry) -> WorkEstimate {
    let mut w = WorkEstimate::default();
    if let Ok(cfg) = DrrConfig::from_scene(scene) {
        w = match &scene.measures.scan {
            Some(sweep) => estimate_sweep(&cfg, sweep),
            None => estimate_drr(&cfg),
        };
    }
    if scene.measures.msd.is_some() {
        w = w.plus(estimate_msd_with(scene, registry));
    }
    w
}

/// Weight of one run of the split's chains in sampled-run units: the moving-tracer
/// integrations of its near runs make a run about 20 times a far-field one (measured:
/// 6.2e4 chains of 16 runs a second on 2 cores at β = 2, λ = 100 a).
pub const SPLIT_RUN_WEIGHT: f64 = 20.0;

/// A chain of the split costs `1 + SPLIT_CAPTURE_COST·(w_c + w_s)` times one of the natural-rate
/// estimator with capture weights `w_c`, `w_s` (each capture draw brings its rides, their
/// inverse runs and the near runs around them; measured at β = 1–3, λ = 30–1000 a: 1.9× at
/// w = 0.1, 5.2× at 0.5, 8.1× at 0.9).
pub const SPLIT_CAPTURE_COST: f64 = 8.0;

/// Work of the entrainment–reorientation split: `points` points of `cfg`'s chains (each
/// `chain_runs(split_lags)` runs, weighted [`SPLIT_RUN_WEIGHT`] and the capture cost).
pub fn estimate_split(cfg: &crate::estimate::split::SplitConfig, points: usize) -> WorkEstimate {
    let chains = stop_samples(&cfg.stop) * points as f64;
    let runs = chain_runs(crate::estimate::split::split_lags(cfg)) as f64;
    let w = crate::estimate::split::capture_weights(cfg);
    let capture = 1.0 + SPLIT_CAPTURE_COST * (w.capture + w.shell);
    WorkEstimate {
        samples: chains,
        sampled_runs: chains * runs * SPLIT_RUN_WEIGHT * capture,
        drr_points: points as f64,
        ..WorkEstimate::default()
    }
}

/// Samples the fast estimator draws for `cfg`: `samples` exactly, or with `rel_error` the
/// expected `(DRR_SPREAD/r)²` rounded up to the estimator's rounds and capped by
/// `max_samples`.
pub fn drr_samples(cfg: &DrrConfig) -> f64 {
    stop_samples(&cfg.stop)
}

/// Samples a fast estimate with stopping rule `stop` draws (see [`drr_samples`]).
pub fn stop_samples(stop: &DrrStop) -> f64 {
    match *stop {
        DrrStop::Samples(n) => n as f64,
        DrrStop::RelError {
            target,
            max_samples,
        } => {
            let max_blocks = max_samples.div_ceil(BLOCK).max(1) as f64;
            let needed = ((DRR_SPREAD / target).powi(2) / BLOCK as f64).ceil();
            // Rounds of 8, 8, 16, 32, … blocks: the totals run 8, 16, 32, …
            let mut blocks = 8.0f64;
            while blocks < needed && blocks < max_blocks {
                blocks *= 2.0;
            }
            blocks.min(max_blocks) * BLOCK as f64
        }
    }
}

/// Blocks of [`BLOCK`] samples the fast estimator runs for `cfg` (the progress total).
pub fn drr_blocks(cfg: &DrrConfig) -> u64 {
    stop_blocks(&cfg.stop)
}

/// Blocks of [`BLOCK`] samples a fast estimate (or a point of the split) with stopping rule
/// `stop` runs (see [`drr_blocks`]).
pub fn stop_blocks(stop: &DrrStop) -> u64 {
    let b = (stop_samples(stop) / BLOCK as f64).ceil();
    if b.is_finite() && b < u64::MAX as f64 {
        (b as u64).max(1)
    } else {
        u64::MAX
    }
}

/// Blocks of every point of a sweep (the progress total of a scan).
pub fn sweep_blocks(base: &DrrConfig, sweep: &crate::scene::Sweep) -> u64 {
    sweep_configs(base, sweep)
        .iter()
        .map(drr_blocks)
        .fold(0u64, u64::saturating_add)
}

/// One fast estimate.
pub fn estimate_drr(cfg: &DrrConfig) -> WorkEstimate {
    let samples = drr_samples(cfg);
    let runs = samples * chain_runs(cfg.lags()) as f64;
    WorkEstimate {
        samples,
        sampled_runs: runs,
        folded_pieces: runs * extra_pieces(&cfg.model.domain, cfg.model.run_law.mean()),
        drr_points: 1.0,
        // Per-block lag tallies of one round (at most half the blocks), 32 bytes each.
        memory_bytes: drr_blocks(cfg) as f64 * 0.5 * (cfg.lags() as f64 + 1.0) * 32.0,
        ..Default::default()
    }
}

/// The time-free prediction of `stir pdf` (`crate::estimate::pdf`): per time, the samples
/// (rounded up to blocks, plus the pilot) with about `V t/λ̄ + 1` runs each, evaluated on
/// about [`crate::estimate::pdf::EXPECTED_Q_POINTS`] points of `q`.
pub fn estimate_pdf_predict(cfg: &crate::estimate::pdf::PdfPredictConfig) -> WorkEstimate {
    use crate::estimate::pdf::{blocks_per_time, BLOCK, EXPECTED_Q_POINTS, GROUPS, PILOT_BLOCKS};
    let per_time = (blocks_per_time(cfg) + PILOT_BLOCKS) as f64 * BLOCK as f64;
    let mut e = WorkEstimate {
        samples: per_time * cfg.params.times.len() as f64,
        memory_bytes: GROUPS as f64 * EXPECTED_Q_POINTS * 24.0,
        ..Default::default()
    };
    let (m, lam) = (&cfg.model, cfg.model.run_law.mean());
    for &t in &cfg.params.times {
        let runs = per_time * (m.swimmer.speed * t / lam + 1.0);
        e.sampled_runs += runs;
        e.folded_pieces += runs * extra_pieces(&m.domain, lam.min(m.swimmer.speed * t));
        e.pdf_q_evaluations += per_time * EXPECTED_Q_POINTS;
        if cfg.params.near.is_some() {
            e.near_pairs += per_time * PDF_NEAR_INTEGRATIONS;
        }
    }
    e
}

/// The near field's work per sample of `stir pdf --near-radius`, in engine near-pair
/// integrations ([`NEAR_PAIR_UNITS`] each): the close runs and the capture components' extra
/// integrations, 1–3 per sample of 17–40 integrator steps in all. Measured against the far
/// field alone (`--samples 2e6`, 2 threads, R_near = 3 a, load about 2): 35 µs more per sample
/// at β = 2, λ = 100 a, t = 10³; 24 µs at β = 2, λ = 20 a in a box of 20 a, t = 50 and 200;
/// 11 µs at β = 1, λ = 30 a, t = 100. The largest sets the constant, so that the gate never
/// underestimates (it overestimates the other two by 1.5× and 3.3×).
pub const PDF_NEAR_INTEGRATIONS: f64 = 20.0;

/// Every point of a sweep of `base` (see [`crate::estimate::scan::run_sweep`]).
pub fn estimate_sweep(base: &DrrConfig, sweep: &crate::scene::Sweep) -> WorkEstimate {
    sweep_configs(base, sweep)
        .iter()
        .map(estimate_drr)
        .fold(WorkEstimate::default(), WorkEstimate::plus)
}

/// The event engine on `scene`'s `[measure.msd]` (nothing without one, or outside a box), with
/// the built-in effects.
pub fn estimate_msd(scene: &Scene) -> WorkEstimate {
    estimate_msd_with(scene, &EffectRegistry::builtin())
}

/// [`estimate_msd`] with the effects of `registry`: the loop's own work (events, observations,
/// memory), each effect's share ([`crate::world::EffectSpec::work`]) and the pdf histograms'.
pub fn estimate_msd_with(scene: &Scene, registry: &EffectRegistry) -> WorkEstimate {
    let (Some(m), Some(side)) = (&scene.measures.msd, scene.domain.side()) else {
        return WorkEstimate::default();
    };
    let effects = registry.configure(scene);
    let swimmer_effects = effects.iter().any(|e| e.uses_swimmers());
    let r = m.realizations as f64;
    let n = scene.suspension.swimmers.unwrap_or(0) as f64;
    let t = scene.tracers as f64;
    let k = m.times.len() as f64;
    let t_last = m.times.last().copied().unwrap_or(0.0);
    let speed = scene.swimmer.speed;
    let tau = scene.run_law.mean() / speed;
    // Swimmers are drawn, and their runs processed, only with a swimmer effect and tracers to
    // act on; straight swimmers (`law = "infinite"`) end no run, counted as their first runs.
    let events = match scene.run_law {
        _ if !(swimmer_effects && n > 0.0 && t > 0.0) => 0.0,
        RunLaw::Infinite => r * n,
        _ => r * n * (t_last / tau + 1.0),
    };
    let steps = match m.method {
        // Per realization: the grid steps, cut once more at every output time.
        MsdMethod::Timestep { dt } => r * ((t_last / dt).ceil() + k),
        MsdMethod::Events => 0.0,
    };
    let shape = MsdShape {
        realizations: r,
        swimmers: n,
        tracers: t,
        times: m.times.clone(),
        side,
        domain: scene.domain,
        speed,
        run_law: scene.run_law,
        method: m.method,
        events,
        steps,
        hand_offs: effects
            .iter()
            .filter_map(|e| e.hand_off())
            .map(|h| h.radius)
            .collect(),
    };
    let mut w = WorkEstimate {
        output_times: k,
        observations: r * t * k,
        events,
        ..Default::default()
    };
    for e in &effects {
        w = w.plus(e.work(&shape));
    }
    let channels = match effects.len() {
        e if e > 1 => (e * (e + 1) / 2) as f64,
        _ => 0.0,
    };
    let workers = match scene.settings.threads {
        0 => std::thread::available_parallelism().map_or(1, |p| p.get()),
        n => n,
    } as f64;
    let per_box = if swimmer_effects {
        n * t * PAIR_BYTES
    } else {
        0.0
    } + (n + t) * 200.0;
    let (pdf_sums, pdf_dense) = match &scene.measures.pdf {
        Some(p) => {
            let kp = p.times.len() as f64;
            w.pdf_records = r * t * kp;
            let bins = (3.0 * t).min(PDF_BINS) + t.min(PDF_BINS);
            (r * kp * bins * 16.0, 2.0 * PDF_DENSE_BYTES)
        }
        None => (0.0, 0.0),
    };
    w.memory_bytes =
        r * k * (4.0 + channels) * 8.0 + pdf_sums + workers.min(r) * (per_box + pdf_dense);
    // The histograms' sums go into the records too, as text about twice their bytes.
    w.journal_bytes =
        r * (JOURNAL_RECORD_BYTES + JOURNAL_TIME_BYTES * k * channels.max(1.0)) + 2.0 * pdf_sums;
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(text: &str) -> Scene {
        crate::scene::parse_str(text, "t.toml").unwrap()
    }

    const BOX: &str = "version = 1\nname = \"t\"\n[swimmer]\nrun = { law = \"fixed\", length = 40.0 }\n\
        [domain]\nbc = \"periodic\"\nbox = 200.0\n[suspension]\nswimmers = 200\n[tracers]\ncount = 100\n\
        [effects]\nfar_field = {}\n";

    #[test]
    fn msd_counts_follow_the_formulas() {
        let s = scene(&format!(
            "{BOX}[measure.msd]\nduration = 2000.0\nrealizations = 16\ntimes = {{ log = [1.0, 2000.0, 30] }}\n"
        ));
        let w = estimate_msd(&s);
        let events = 16.0 * 200.0 * (2000.0 / 40.0 + 1.0);
        assert_eq!(w.events, events);
        assert_eq!(w.output_times, 30.0);
        assert_eq!(
            w.pair_evaluations,
            events * 100.0 + 16.0 * 200.0 * 100.0 * 30.0
        );
        let extra =
            events * 100.0 * 1.5 * 40.0 / 200.0 + 16.0 * 200.0 * 100.0 * 30.0 * 1.5 * 20.0 / 200.0;
        assert!((w.folded_pieces - extra).abs() < 1e-6 * extra);
        assert!(w.units() > 2e7 && w.units() < 1e8, "{}", w.units());
        check(&w, false, "t.toml").unwrap();
    }

    #[test]
    fn rel_error_samples_follow_the_rounds() {
        let mut s = scene(&format!("{BOX}[measure.drr]\nrel_error = 2e-3\n"));
        let cfg = DrrConfig::from_scene(&s).unwrap();
        // (2/2e-3)² = 1e6 samples = 61.04 blocks → rounds reach 64 blocks.
        assert_eq!(drr_samples(&cfg), 64.0 * BLOCK as f64);
        assert_eq!(drr_blocks(&cfg), 64);
        if let Some(m) = &mut s.measures.drr {
            m.stop = DrrStop::RelError {
                target: 1e-9,
                max_samples: 1_000_000,
            };
        }
        let cfg = DrrConfig::from_scene(&s).unwrap();
        assert_eq!(
            drr_samples(&cfg),
            62.0 * BLOCK as f64,
            "capped at max_samples' blocks"
        );
        // 16 box lags: 32 runs per chain.
        assert_eq!(estimate_drr(&cfg).sampled_runs, 62.0 * BLOCK as f64 * 32.0);
    }

    #[test]
    fn straight_swimmers_in_a_periodic_box_have_a_finite_estimate() {
        let s = scene(
            &format!(
                "{BOX}[measure.msd]\nduration = 200.0\nrealizations = 2\ntimes = {{ log = [1.0, 200.0, 10] }}\n"
            )
            .replace("law = \"fixed\", length = 40.0", "law = \"infinite\""),
        );
        assert!(matches!(s.run_law, crate::swimmer::RunLaw::Infinite));
        let w = estimate_scene(&s);
        assert!(w.units().is_finite() && w.folded_pieces > 0.0, "{w:?}");
        check(&w, false, "t.toml").unwrap();
    }

    #[test]
    fn long_periodic_runs_are_refused_and_nan_is_never_accepted() {
        let s = scene(
            &format!("{BOX}[measure.drr]\nsamples = 1000000\n")
                .replace("length = 40.0", "length = 1e11"),
        );
        let w = estimate_drr(&DrrConfig::from_scene(&s).unwrap());
        assert!(w.folded_pieces > 1e15);
        let e = check(&w, false, "t.toml").unwrap_err().to_string();
        assert!(e.starts_with("t.toml: estimated work"), "{e}");
        assert!(e.contains("--force") && e.contains("1e11"), "{e}");
        check(&w, true, "t.toml").unwrap();
        let nan = WorkEstimate {
            events: f64::NAN,
            ..Default::default()
        };
        assert!(check(&nan, false, "t.toml").is_err());
    }

    #[test]
    fn journal_bytes_follow_the_records_of_the_realizations() {
        // The constants against a real journal: straight_antipodal (2 realizations, 20
        // tracers) wrote 2775 bytes with 8 output times and 15254 with 80.
        let bytes = |k: f64| 2.0 * (JOURNAL_RECORD_BYTES + JOURNAL_TIME_BYTES * k);
        for (k, measured) in [(8.0, 2775.0), (80.0, 15254.0)] {
            let e = bytes(k);
            assert!(
                (e - measured).abs() < 0.2 * measured,
                "{k} times: {e} vs {measured}"
            );
        }
        let s = scene(&format!(
            "{BOX}[measure.msd]\nduration = 1.0\nrealizations = 1000\ntimes = {{ log = [1e-3, 1.0, 10] }}\n"
        ));
        let w = estimate_msd(&s);
        assert_eq!(
            w.journal_bytes,
            1000.0 * (JOURNAL_RECORD_BYTES + JOURNAL_TIME_BYTES * 10.0)
        );
        check(&w, false, "t.toml").unwrap();
        let big = WorkEstimate {
            journal_bytes: 2.0 * MAX_JOURNAL_BYTES,
            ..Default::default()
        };
        assert!(matches!(
            check(&big, false, "t.toml"),
            Err(CostError::TooMuchJournal { .. })
        ));
        check(&big, true, "t.toml").unwrap();
    }

    #[test]
    fn memory_counts_realization_sums() {
        let s = scene(&format!(
            "{BOX}[measure.msd]\nduration = 1.0\nrealizations = 1000000\ntimes = {{ log = [1e-6, 1.0, 100000] }}\n"
        ));
        let w = estimate_msd(&s);
        assert!(w.memory_bytes >= 1e6 * 1e5 * 32.0);
        assert!(matches!(
            check(
                &WorkEstimate {
                    memory_bytes: w.memory_bytes,
                    ..Default::default()
                },
                false,
                "t.toml"
            ),
            Err(CostError::TooMuchMemory { .. })
        ));
    }

    #[test]
    fn pdf_records_and_histograms_are_counted() {
        let h = crate::measure::pdf::Quantization::for_radius(1.0).histogram();
        assert!(
            h.distinct_values() as f64 <= PDF_BINS,
            "{}",
            h.distinct_values()
        );
        let msd = "[measure.msd]\nduration = 100.0\nrealizations = 16\ntimes = { log = [1.0, 100.0, 30] }\n";
        let without = estimate_msd(&scene(&format!("{BOX}{msd}")));
        let with = estimate_msd(&scene(&format!(
            "{BOX}{msd}[measure.pdf]\ntimes = {{ log = [1.0, 100.0, 30] }}\n"
        )));
        assert_eq!(without.pdf_records, 0.0);
        assert_eq!(with.pdf_records, 16.0 * 100.0 * 30.0);
        assert!(with.units() > without.units());
        // 16 × 30 times × (300 + 100) bins of 16 bytes, and two dense histograms per worker.
        assert!(with.memory_bytes >= without.memory_bytes + 16.0 * 30.0 * 400.0 * 16.0);
        assert!(with.describe().contains("histogram records"));
    }
}
