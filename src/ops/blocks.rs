//! The estimators' blocks with a journal: `stir drr`, `stir split`, `stir scan` and `stir pdf`
//! with `--out DIR`, and `stir run`'s `[measure.drr]`, `[measure.scan]` and
//! `[measure.split]`. Each unit's sums are journaled as it completes; `--resume` uses the
//! journaled units instead of running them again, replaying a relative-error target's rounds
//! exactly; `--shard I/N` runs the `I`-th of `N` ranges of the units of a fixed sample count,
//! and `stir merge` merges the units of all shards in index order as the estimator does
//! (units are seeded by index), which gives the same bits as the estimate in one piece.
//!
//! The units, by journal kind:
//! - [`BLOCK`]: the fast estimator's blocks (`crate::estimate::drr`);
//! - [`SPLIT_BLOCK`]: the split's blocks, point after point of a `[measure.split]` sweep
//!   (unit `p·B + b` is block `b` of point `p`, `crate::estimate::split::point_units`);
//! - [`SCAN_BLOCK`]: the same for the points of a `[measure.scan]` sweep;
//! - [`PDF_GROUP`]: the prediction's groups of blocks (`crate::estimate::pdf::units`).

use std::path::Path;

use serde::de::DeserializeOwned;
use serde::Serialize;

use super::journal::Header;
use super::{header_for, JournalOptions, OpsError};
use crate::driver::{Driver, Journal, Opened, Progress};
use crate::estimate::drr::{self, BlockTally, DrrConfig, DrrResult};
use crate::estimate::pdf::{self, BlockSums, PdfPredictConfig, PdfPrediction};
use crate::estimate::scan::{self, Sweep};
use crate::estimate::split::{self, SplitConfig, SplitResult, SplitTally};
use crate::scene::{DrrStop, Scene};

/// What a unit of the fast estimator is called in a journal header.
pub const BLOCK: &str = "block";
/// What a unit of the split is called in a journal header.
pub const SPLIT_BLOCK: &str = "split-block";
/// What a unit of a `[measure.scan]` sweep is called in a journal header.
pub const SCAN_BLOCK: &str = "scan-block";
/// What a unit of the displacement-distribution prediction is called in a journal header.
pub const PDF_GROUP: &str = "pdf-group";

/// The journal of a `stir run` scene's `[measure.drr]` blocks, next to the event engine's
/// `journal.stir` (`stir drr --out` uses `journal.stir`, so that `stir merge` finds it).
pub const DRR_JOURNAL_FILE: &str = "journal-drr.stir";
/// The journal of a `stir run` scene's `[measure.scan]` blocks.
pub const SCAN_JOURNAL_FILE: &str = "journal-scan.stir";
/// The journal of a `stir run` scene's `[measure.split]` blocks.
pub const SPLIT_JOURNAL_FILE: &str = "journal-split.stir";
/// The journals `stir run` keeps for its estimates, besides `journal.stir`.
pub const ESTIMATE_JOURNAL_FILES: [&str; 3] =
    [DRR_JOURNAL_FILE, SCAN_JOURNAL_FILE, SPLIT_JOURNAL_FILE];

/// What a journaled estimate did.
#[derive(Debug)]
pub struct Journaled<R> {
    /// The estimate over the units done (the shard's, with `--shard`; incomplete when
    /// interrupted).
    pub result: R,
    /// Whether an interruption stopped it (the result is then incomplete and not written).
    pub interrupted: bool,
    /// Units taken from the journal.
    pub resumed: u64,
    /// The journal's path, why its tail was dropped and redone and how many records it held,
    /// if it was (`crate::driver::journal::Loaded::dropped`).
    pub dropped: Option<String>,
}

/// What a journaled fast estimate did.
pub type BlockRun = Journaled<DrrResult>;

/// A relative-error target cannot be split into shards: its rounds stop on the error of all
/// blocks together.
fn shardable(stop: &DrrStop, opts: &JournalOptions) -> Result<(), OpsError> {
    match (opts.shard, stop) {
        (Some(shard), DrrStop::RelError { .. }) => Err(OpsError::ShardRelError(shard)),
        _ => Ok(()),
    }
}

/// The journal header of the estimate `cfg` of `scene` run with `opts`, or why it cannot be
/// journaled that way (a relative-error target split into shards, more shards than blocks):
/// callers check this before the output folder is touched.
pub fn block_header(
    scene: &Scene,
    cfg: &DrrConfig,
    opts: &JournalOptions,
) -> Result<Header, OpsError> {
    shardable(&cfg.stop, opts)?;
    header_for(
        scene,
        opts,
        BLOCK,
        drr::drr_blocks(&cfg.stop),
        String::new(),
    )
}

/// The journal header of the splits `configs` of `scene` (one, or a `[measure.split]` sweep)
/// run with `opts`, or why they cannot be journaled that way (see [`block_header`]).
pub fn split_header(
    scene: &Scene,
    configs: &[SplitConfig],
    opts: &JournalOptions,
) -> Result<Header, OpsError> {
    let per = configs.first().map_or(0, split::point_units);
    if let Some(c) = configs.first() {
        shardable(&c.stop, opts)?;
    }
    // The capture weights are the one setting of a split that no scene key holds: chosen by
    // flags, they are the header's params (the defaults leave it empty).
    let params = match configs.first().map(|c| c.capture) {
        Some(c @ split::CaptureChoice::Weights(_)) => serde_json::to_string(&c).unwrap_or_default(),
        _ => String::new(),
    };
    header_for(scene, opts, SPLIT_BLOCK, configs.len() as u64 * per, params)
}

/// The journal header of the sweep `sweep` of `base` in `scene` run with `opts` (see
/// [`block_header`]).
pub fn scan_header(
    scene: &Scene,
    base: &DrrConfig,
    sweep: &Sweep,
    opts: &JournalOptions,
) -> Result<Header, OpsError> {
    shardable(&base.stop, opts)?;
    let points = scan::sweep_configs(base, sweep).len() as u64;
    header_for(
        scene,
        opts,
        SCAN_BLOCK,
        points * scan::point_units(base),
        String::new(),
    )
}

/// The journal header of the prediction `cfg` of `scene` run with `opts`: its times,
/// thresholds and samples are the header's parameters.
pub fn pdf_header(
    scene: &Scene,
    cfg: &PdfPredictConfig,
    opts: &JournalOptions,
) -> Result<Header, OpsError> {
    pdf::check(cfg)?;
    let params = serde_json::to_string(&cfg.params).unwrap_or_default();
    header_for(scene, opts, PDF_GROUP, pdf::units(cfg), params)
}

/// Run `body` on a driver journaled in `path` for the run `head` (see the module docs):
/// resumed from a compatible journal with `opts.resume`, recording each unit completed,
/// restricted to the shard's units with `opts.shard`, reporting to `progress`, which is told
/// to expect `expected` units (a shard's: its range).
fn run_units<S, R>(
    head: &Header,
    path: &Path,
    opts: &JournalOptions,
    (progress, expected): (&dyn Progress, u64),
    body: impl FnOnce(&Driver<S>) -> R,
) -> Result<Journaled<R>, OpsError>
where
    S: Clone + Send + Sync + Serialize + DeserializeOwned,
{
    let Opened {
        journal,
        done,
        dropped,
    } = Journal::<S>::open(path, head, opts.resume)?;
    let resumed = done.len() as u64;
    if resumed > 0 {
        progress.context(format!("{resumed} {}s from the journal", head.kind));
    }
    let record = |u: u64, s: &S, seconds: f64| journal.record(u, s, seconds);
    let mut driver = Driver::new(opts.threads)?
        .progress(progress)
        .resume(done)
        .record(&record);
    let expected = match opts.shard {
        Some(_) => {
            driver = driver.shard(head.range.0..head.range.1);
            head.range.1 - head.range.0
        }
        None => expected,
    };
    driver.expect(expected);
    let result = body(&driver);
    drop(driver);
    journal.finish()?;
    Ok(Journaled {
        result,
        interrupted: crate::interrupt::requested(),
        resumed,
        dropped,
    })
}

/// Run the estimate `cfg` of `scene` (its `[measure.drr]`) with the journal `file` in `dir`
/// (which the caller holds locked; [`super::journal::JOURNAL_FILE`] or [`DRR_JOURNAL_FILE`]),
/// reporting to `progress`.
pub fn run_blocks_journaled(
    scene: &Scene,
    cfg: &DrrConfig,
    (dir, file): (&Path, &str),
    opts: &JournalOptions,
    progress: &dyn Progress,
) -> Result<BlockRun, OpsError> {
    let head = block_header(scene, cfg, opts)?;
    let expected = (progress, crate::cost::drr_blocks(cfg));
    run_units::<BlockTally, _>(&head, &dir.join(file), opts, expected, |d| {
        drr::estimate_drr_on(cfg, d, 0)
    })
}

/// Run the splits `configs` of `scene` (one, or the points of its `[measure.split]` sweep)
/// with the journal `file` in `dir` (see [`run_blocks_journaled`]).
pub fn run_split_journaled(
    scene: &Scene,
    configs: &[SplitConfig],
    (dir, file): (&Path, &str),
    opts: &JournalOptions,
    progress: &dyn Progress,
) -> Result<Journaled<Vec<SplitResult>>, OpsError> {
    let head = split_header(scene, configs, opts)?;
    let per = configs
        .first()
        .map_or(0, |c| crate::cost::stop_blocks(&c.stop));
    let expected = (progress, per.saturating_mul(configs.len() as u64));
    run_units::<SplitTally, _>(&head, &dir.join(file), opts, expected, |d| {
        split::estimate_splits_on(configs, d)
    })
}

/// Run the sweep `sweep` of `base` in `scene` with the journal `file` in `dir` (see
/// [`run_blocks_journaled`]).
pub fn run_scan_journaled(
    scene: &Scene,
    (base, sweep): (&DrrConfig, &Sweep),
    (dir, file): (&Path, &str),
    opts: &JournalOptions,
    progress: &dyn Progress,
) -> Result<Journaled<Vec<(DrrConfig, DrrResult)>>, OpsError> {
    let head = scan_header(scene, base, sweep, opts)?;
    let expected = (progress, crate::cost::sweep_blocks(base, sweep));
    run_units::<BlockTally, _>(&head, &dir.join(file), opts, expected, |d| {
        scan::run_sweep_on(base, sweep, d)
    })
}

/// Run the prediction `cfg` of `scene` with the journal `file` in `dir` (see
/// [`run_blocks_journaled`]); the result is `None` for a shard or an interrupted run, which
/// do not reach every unit.
pub fn run_pdf_journaled(
    scene: &Scene,
    cfg: &PdfPredictConfig,
    (dir, file): (&Path, &str),
    opts: &JournalOptions,
    progress: &dyn Progress,
) -> Result<Journaled<Option<PdfPrediction>>, OpsError> {
    let head = pdf_header(scene, cfg, opts)?;
    let expected = (progress, pdf::units(cfg));
    run_units::<BlockSums, _>(&head, &dir.join(file), opts, expected, |d| {
        pdf::predict_on(cfg, d)
    })
}
