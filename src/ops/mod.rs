//! Long runs: a journal of completed realizations in the output folder, `--resume` after an
//! interruption, shards of one run and their exact merge.
//!
//! - [`journal`]: the file format (checked frames, atomic appends).
//! - [`run_journaled`]: `[measure.msd]` with a journal: each completed realization's
//!   [`RealizationSums`] is appended as it completes; with `resume` the realizations already
//!   in a compatible journal are skipped, and a journal of another scene, seed, version or
//!   shard is refused.
//! - [`Shard`]: `--shard I/N`, the `I`-th of `N` contiguous ranges of realization indices.
//! - [`merge`]: `stir merge`: the journals of the `N` shards of one run, checked (same scene
//!   and version, each shard once and complete) and assembled into the run's result.
//!
//! Every realization draws from streams seeded by its index, and [`MsdResult::assemble`]
//! orders the sums by index, so a run resumed any number of times, or split into shards and
//! merged, gives the same bits as the run in one piece (`tests/ops.rs`).

pub mod blocks;
pub mod journal;
pub mod merge;

use std::path::Path;
use std::sync::Mutex;

use crate::engine::{self, EngineError, MsdResult, RealizationSums, RunRange, Supervisor};
use crate::scene::Scene;
use journal::{Entry, Header, JournalError, JournalWriter, JOURNAL_FILE};

pub use blocks::{block_header, run_blocks_journaled, BlockRun, BLOCK, DRR_JOURNAL_FILE};
pub use merge::{merge, MergeError, Merged, MergedDrr, MergedMsd};

/// What a unit of the event engine is called in a journal header.
pub const REALIZATION: &str = "realization";

/// `--shard I/N`: the `I`-th (1-based) of `N` contiguous, disjoint ranges of indices that
/// together cover `0..R`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which shard, `1 ≤ i ≤ n`.
    pub i: u64,
    /// How many.
    pub n: u64,
}

impl Shard {
    /// Parse `I/N` (integers, `1 ≤ I ≤ N`).
    pub fn parse(text: &str) -> Option<Shard> {
        let (i, n) = text.trim().split_once('/')?;
        let (i, n) = (i.trim().parse::<u64>().ok()?, n.trim().parse::<u64>().ok()?);
        (i >= 1 && i <= n).then_some(Shard { i, n })
    }

    /// Its indices among `0..total`: `[⌊(I−1)R/N⌋, ⌊IR/N⌋)`, so shard sizes differ by at most
    /// one.
    pub fn range(&self, total: u64) -> std::ops::Range<u64> {
        let at = |k: u64| (u128::from(k) * u128::from(total) / u128::from(self.n)) as u64;
        at(self.i - 1)..at(self.i)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.i, self.n)
    }
}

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
         its blocks cannot be split; give a sample count (--samples) instead"
    )]
    ShardRelError(Shard),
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
    header_for(scene, opts, REALIZATION, total)
}

/// The journal header of `total` units of kind `kind` of `scene` run with `opts`.
pub(crate) fn header_for(
    scene: &Scene,
    opts: &JournalOptions,
    kind: &str,
    total: u64,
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
        scene_hash: scene_hash(scene, opts.seed),
        seed: opts.seed,
        total,
        shard: opts.shard.map(|s| (s.i, s.n)),
        range: (range.start, range.end),
        scene_toml: crate::scene::to_toml(&resolved, env!("CARGO_PKG_VERSION")),
    })
}

/// The journal at `path` for a run with header `head`: with `resume`, its valid records and a
/// writer after them (refusing another run's journal); otherwise a new journal.
#[allow(clippy::type_complexity)]
pub(crate) fn open_journal<T: serde::de::DeserializeOwned>(
    path: &Path,
    head: &Header,
    resume: bool,
) -> Result<(Vec<Entry<T>>, JournalWriter, Option<String>), JournalError> {
    if resume {
        match journal::read::<T>(path)? {
            Some(l) if !l.header.compatible(head) => Err(JournalError::Mismatch {
                path: path.display().to_string(),
                found: l.header.describe(),
                wanted: head.describe(),
            }),
            Some(l) => Ok((
                l.entries,
                JournalWriter::append_to(path, l.valid_len)?,
                l.dropped,
            )),
            None => Ok((Vec::new(), JournalWriter::create(path, head)?, None)),
        }
    } else {
        Ok((Vec::new(), JournalWriter::create(path, head)?, None))
    }
}

/// Run `scene`'s `[measure.msd]` with a journal in `dir` (which the caller holds locked, see
/// `crate::output::OutputSet`): see the module docs.
pub fn run_journaled(
    scene: &Scene,
    dir: &Path,
    opts: &JournalOptions,
) -> Result<JournaledRun, OpsError> {
    let head = header(scene, opts)?;
    let path = dir.join(JOURNAL_FILE);
    let (mut entries, writer, dropped) =
        open_journal::<RealizationSums>(&path, &head, opts.resume)?;
    let range = head.range.0..head.range.1;
    entries.retain(|e| range.contains(&e.index) && e.sums.index == e.index);
    let mut sup = Supervisor::new(&progress_label(&scene.name, opts.shard));
    sup.skip = entries.iter().map(|e| e.index).collect();
    if !entries.is_empty() {
        sup.context = format!(
            "{} of {} realizations from the journal",
            entries.len(),
            range.end - range.start
        );
    }
    let spec = RunRange {
        seed: opts.seed,
        threads: opts.threads,
        quiet: opts.quiet,
        range: range.clone(),
    };
    let writer = Mutex::new(writer);
    let run = engine::run_supervised(scene, &spec, &sup, |sums, seconds| {
        let entry = Entry {
            index: sums.index,
            seconds,
            sums,
        };
        match writer.lock() {
            Ok(mut w) => w.append(&entry),
            // A worker panicked while appending: the process is going down anyway.
            Err(_) => Ok(()),
        }
    })?;
    if let Ok(mut w) = writer.lock() {
        w.sync()?;
    }
    if let Some(e) = run.failure {
        return Err(e.into());
    }
    let resumed = entries.len() as u64;
    let mut per: Vec<RealizationSums> = entries.into_iter().map(|e| e.sums).collect();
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_the_range_disjointly() {
        for total in [1u64, 2, 7, 16, 300, 1001] {
            for n in 1..=total.min(9) {
                let mut next = 0;
                for i in 1..=n {
                    let r = Shard { i, n }.range(total);
                    assert_eq!(r.start, next);
                    let len = r.end - r.start;
                    assert!(len == total / n || len == total / n + 1, "{total} {i}/{n}");
                    next = r.end;
                }
                assert_eq!(next, total);
            }
        }
        assert_eq!(Shard::parse(" 2/4 "), Some(Shard { i: 2, n: 4 }));
        for bad in ["0/4", "5/4", "2", "a/b", "-1/3", "1/0", ""] {
            assert_eq!(Shard::parse(bad), None, "{bad}");
        }
    }
}
