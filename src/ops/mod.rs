//! Long runs: journals of completed units in the output folder, `--resume` after an
//! interruption, shards of one run and their exact merge, on the driver
//! ([`crate::driver`]).
//!
//! - [`journal`]: the file format (checked frames, atomic appends).
//! - [`run_journaled`]: `[measure.msd]` with a journal: each completed realization's
//!   [`RealizationSums`] is appended as it completes; with `resume` the realizations already
//!   in a compatible journal are skipped, and a journal of another scene, seed, version or
//!   shard is refused.
//! - [`blocks`]: the same for the estimators (`stir drr`, `stir split`, `stir scan`,
//!   `stir pdf` and their `[measure.*]` tables): their blocks are the units.
//! - [`measures`]: every `[measure.*]` table of a scene as a [`Measure`] (its work, its
//!   journaled run, its outputs), which `stir run` loops over.
//! - [`Shard`]: `--shard I/N`, the `I`-th of `N` contiguous ranges of unit indices.
//! - [`merge`]: `stir merge`: the journals of the `N` shards of one run, checked (same scene
//!   and version, each shard once and complete) and assembled into the run's result.
//!
//! Every unit draws from streams seeded by its index, and results merge the units in index
//! order, so a run resumed any number of times, or split into shards and merged, gives the
//! same bits as the run in one piece (`tests/ops.rs`, `tests/ops_drr.rs`,
//! `tests/ops_estimators.rs`).

pub mod blocks;
pub mod measures;
pub mod merge;

use std::path::Path;

pub use crate::driver::{journal, Shard};
use crate::driver::{Journal, Opened, PoolError};
use crate::engine::{self, EngineError, MsdResult, RealizationSums, RunRange, Supervisor};
use crate::scene::Scene;
use journal::{Header, JournalError, JOURNAL_FILE};

pub use blocks::{
    block_header, pdf_header, run_blocks_journaled, run_pdf_journaled, run_scan_journaled,
    run_split_journaled, scan_header, split_header, BlockRun, Journaled, BLOCK, DRR_JOURNAL_FILE,
    ESTIMATE_JOURNAL_FILES, PDF_GROUP, SCAN_BLOCK, SCAN_JOURNAL_FILE, SPLIT_BLOCK,
    SPLIT_JOURNAL_FILE,
};
pub use measures::{measures_of, work_of, Measure, Outcome};
pub use merge::{
    merge, MergeError, Merged, MergedDrr, MergedMsd, MergedPdf, MergedScan, MergedSplit,
};

/// What a unit of the event engine is called in a journal header.
pub const REALIZATION: &str = "realization";

/// Why a journaled run could not run.
#[derive(Debug, thiserror::Error)]
pub enum OpsError {
    /// The journal is unusable (another run's, damaged) or could not be written.
    #[error(transparent)]
    Journal(#[from] JournalError),
    /// The engine refused the scene or failed.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The fast estimator failed.
    #[error(transparent)]
    Drr(#[from] crate::estimate::drr::DrrError),
    /// The prediction refused the scene or failed.
    #[error(transparent)]
    Pdf(#[from] crate::estimate::pdf::PdfPredictError),
    /// The worker threads could not be started.
    #[error(transparent)]
    Pool(#[from] PoolError),
    /// More shards than units of work.
    #[error(
        "--shard {shard}: the run has {total} {units}s, fewer than {n} shards; use at most \
         {total} shards",
        n = shard.n
    )]
    TooManyShards {
        /// The shard asked for.
        shard: Shard,
        /// What a unit is (`realization`, `block`).
        units: String,
        /// Units in the run.
        total: u64,
    },
    /// A relative-error target cannot be split.
    #[error(
        "--shard {0}: a relative-error target stops on the error of all blocks together, so \
         its blocks cannot be split; give a sample count (samples = N, or --samples) instead"
    )]
    ShardRelError(Shard),
}

impl crate::error::Classify for OpsError {
    fn class(&self) -> crate::error::ErrorClass {
        match self {
            OpsError::Journal(e) => e.class(),
            OpsError::Engine(e) => e.class(),
            OpsError::Drr(e) => e.class(),
            OpsError::Pdf(e) => e.class(),
            OpsError::Pool(e) => e.class(),
            OpsError::TooManyShards { .. } | OpsError::ShardRelError(_) => {
                crate::error::ErrorClass::BadInput
            }
        }
    }
}

/// How a journaled run runs.
#[derive(Debug, Clone, Default)]
pub struct JournalOptions {
    /// Master seed.
    pub seed: u64,
    /// Worker threads (0 = all cores).
    pub threads: usize,
    /// No progress report.
    pub quiet: bool,
    /// Continue the journal in the folder (else a new journal replaces it).
    pub resume: bool,
    /// Run only this shard.
    pub shard: Option<Shard>,
}

/// What a journaled run did.
#[derive(Debug)]
pub struct JournaledRun {
    /// The result over every realization done (journal and this run), partial when
    /// interrupted ([`MsdResult::complete`]).
    pub result: MsdResult,
    /// Whether an interruption stopped the run.
    pub interrupted: bool,
    /// Realizations taken from the journal.
    pub resumed: u64,
    /// Why the journal's tail was dropped (a torn or corrupt last record), if it was.
    pub dropped: Option<String>,
}

/// The fingerprint of `scene` run with `seed`: FNV-1a 64 (hex) of its resolved text with the
/// thread count set to 0 (threads change no bit of a result).
pub fn scene_hash(scene: &Scene, seed: u64) -> String {
    let mut s = scene.clone();
    s.settings.seed = seed;
    s.settings.threads = 0;
    let text = crate::scene::to_toml(&s, env!("CARGO_PKG_VERSION"));
    format!("{:016x}", crate::output::set::fnv1a64(text.as_bytes()))
}

/// The journal header of `scene`'s event engine run with `opts`.
pub fn header(scene: &Scene, opts: &JournalOptions) -> Result<Header, OpsError> {
    let total = scene
        .measures
        .msd
        .as_ref()
        .ok_or(EngineError::NoMsdMeasure)?
        .realizations;
    header_for(scene, opts, REALIZATION, total, String::new())
}

/// The journal header of `total` units of kind `kind` of `scene` run with `opts`, with the
/// run's settings that the scene does not hold, `params` (JSON, empty for most kinds; part of
/// the fingerprint).
pub(crate) fn header_for(
    scene: &Scene,
    opts: &JournalOptions,
    kind: &str,
    total: u64,
    params: String,
) -> Result<Header, OpsError> {
    let range = match opts.shard {
        Some(shard) if shard.n > total => {
            return Err(OpsError::TooManyShards {
                shard,
                units: kind.to_string(),
                total,
            })
        }
        Some(shard) => shard.range(total),
        None => 0..total,
    };
    let mut resolved = scene.clone();
    resolved.settings.seed = opts.seed;
    resolved.settings.threads = opts.threads;
    Ok(Header {
        format: journal::FORMAT,
        stir_version: env!("CARGO_PKG_VERSION").to_string(),
        kind: kind.to_string(),
        scene: scene.name.clone(),
        scene_hash: if params.is_empty() {
            scene_hash(scene, opts.seed)
        } else {
            let both = format!("{}\n{params}", scene_hash(scene, opts.seed));
            format!("{:016x}", crate::output::set::fnv1a64(both.as_bytes()))
        },
        seed: opts.seed,
        total,
        shard: opts.shard.map(|s| (s.i, s.n)),
        range: (range.start, range.end),
        scene_toml: crate::scene::to_toml(&resolved, env!("CARGO_PKG_VERSION")),
        params,
    })
}

/// Run `scene`'s `[measure.msd]` with a journal in `dir` (which the caller holds locked, see
/// `crate::output::OutputSet`), reporting to `progress`: see the module docs.
pub fn run_journaled(
    scene: &Scene,
    dir: &Path,
    opts: &JournalOptions,
    progress: &dyn crate::driver::Progress,
) -> Result<JournaledRun, OpsError> {
    let head = header(scene, opts)?;
    let path = dir.join(JOURNAL_FILE);
    let Opened {
        journal,
        mut done,
        dropped,
    } = Journal::<RealizationSums>::open(&path, &head, opts.resume)?;
    let range = head.range.0..head.range.1;
    done.retain(|&i, sums| sums.index == i);
    let mut sup = Supervisor::new(&progress_label(&scene.name, opts.shard));
    sup.skip = done.keys().copied().collect();
    if !done.is_empty() {
        sup.context = format!(
            "{} of {} realizations from the journal",
            done.len(),
            range.end - range.start
        );
    }
    let spec = RunRange {
        seed: opts.seed,
        threads: opts.threads,
        quiet: opts.quiet,
        range: range.clone(),
    };
    let run = engine::run_supervised(scene, &spec, &sup, progress, |sums, seconds| {
        // The journal keeps the error for `finish`.
        if journal.record(sums.index, sums, seconds) {
            Ok(())
        } else {
            Err(())
        }
    })?;
    journal.finish()?;
    let resumed = done.len() as u64;
    let mut per: Vec<RealizationSums> = done.into_values().collect();
    let mut meta = run.meta;
    meta.resumed = resumed;
    meta.resumed_pair_evaluations = per.iter().map(|s| s.counters.get("pair_evaluations")).sum();
    per.extend(run.done.into_iter().map(|(s, _)| s));
    meta.shard = opts.shard.map(|s| (s.i, s.n));
    Ok(JournaledRun {
        result: MsdResult::assemble(meta, per),
        interrupted: run.interrupted,
        resumed,
        dropped,
    })
}

/// The progress label of a run of scene `name`, with its shard.
fn progress_label(name: &str, shard: Option<Shard>) -> String {
    match shard {
        Some(s) => format!("{name} [shard {s}]"),
        None => name.to_string(),
    }
}
