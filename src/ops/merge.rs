//! `stir merge`: the journals of the shards of one run (event engine realizations, or the
//! fast estimator's blocks), checked and assembled into the result of the run in one piece.
//!
//! Checks, each refused with a message naming the folders: every folder holds a journal; all
//! come from the same scene (resolved, with its seed), stir version and number of shards `N`;
//! no shard is given twice; none of `1..N` is missing (the missing ones are named); each shard
//! holds every realization of its range (an interrupted shard is named, with the command that
//! finishes it). The sums are then assembled in index order ([`MsdResult::assemble`]), which
//! gives the same bits as the run in one piece.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::de::{DeserializeOwned, IgnoredAny};

use super::journal::{self, Entry, Header, JournalError, JOURNAL_FILE};
use super::{Shard, BLOCK, REALIZATION};
use crate::engine::{self, EngineError, MsdResult, RealizationSums, RunRange};
use crate::estimate::drr::{self, BlockTally, DrrConfig, DrrError, DrrResult};
use crate::scene::{Scene, SceneError};

/// Why shards cannot be merged.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// No folder given.
    #[error("stir merge: no shard folders given")]
    Nothing,
    /// A folder has no journal.
    #[error("{0}: no {JOURNAL_FILE} (not the output folder of `stir run --shard`)")]
    NoJournal(String),
    /// A journal is unreadable.
    #[error(transparent)]
    Journal(#[from] JournalError),
    /// Two journals belong to different runs.
    #[error("{dir} holds {found}, but {first} holds {wanted}: shards of different runs")]
    Different {
        /// The folder that differs.
        dir: String,
        /// Its header.
        found: String,
        /// The first folder.
        first: String,
        /// Its header.
        wanted: String,
    },
    /// A shard given twice.
    #[error("shard {shard} is given twice: {a} and {b}")]
    Duplicate {
        /// The shard.
        shard: String,
        /// One folder.
        a: String,
        /// The other.
        b: String,
    },
    /// Shards missing.
    #[error("{} missing (given: {given}); run {} with --shard I/N and merge again", list(missing), if missing.len() == 1 { "it" } else { "them" })]
    Missing {
        /// The missing shards, `I/N`.
        missing: Vec<String>,
        /// The given ones.
        given: String,
    },
    /// A shard is not finished.
    #[error(
        "{dir}: shard {shard} holds {have} of its {want} {units}s (interrupted?); finish it \
         by running it again with --shard {shard} --resume --out {dir}"
    )]
    Incomplete {
        /// Its folder.
        dir: String,
        /// The shard.
        shard: String,
        /// What a unit is.
        units: String,
        /// Realizations in its journal.
        have: u64,
        /// Realizations in its range.
        want: u64,
    },
    /// The scene text in a journal does not load.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The engine refused the scene.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The estimator refused the scene.
    #[error(transparent)]
    Drr(#[from] DrrError),
    /// A journal of a kind this stir does not merge.
    #[error("{dir}: a journal of {kind}s, which stir merge does not know")]
    UnknownKind {
        /// The folder.
        dir: String,
        /// Its kind.
        kind: String,
    },
}

fn list(missing: &[String]) -> String {
    match missing {
        [one] => format!("shard {one} is"),
        many => format!("shards {} are", many.join(", ")),
    }
}

/// A merged event-engine run.
#[derive(Debug)]
pub struct MergedMsd {
    /// The scene, as the shards ran it.
    pub scene: Scene,
    /// The result over all realizations (its wall time is the sum of the realizations'
    /// seconds on their worker threads).
    pub result: MsdResult,
    /// Every realization's journal entry, in index order (for the merged journal).
    pub entries: Vec<Entry<RealizationSums>>,
    /// The header of a journal of the whole run (shard `None`).
    pub header: Header,
}

/// A merged estimate of the fast estimator.
#[derive(Debug)]
pub struct MergedDrr {
    /// The scene, as the shards ran it.
    pub scene: Scene,
    /// Its estimator configuration.
    pub cfg: DrrConfig,
    /// The estimate over all blocks (its wall time is the sum of the blocks' seconds).
    pub result: DrrResult,
    /// Every block's journal entry, in index order.
    pub entries: Vec<Entry<BlockTally>>,
    /// The header of a journal of the whole estimate (shard `None`).
    pub header: Header,
}

/// What `stir merge` merged.
#[derive(Debug)]
pub enum Merged {
    /// Shards of an event-engine run.
    Msd(MergedMsd),
    /// Shards of an estimate.
    Drr(MergedDrr),
}

/// The shard of a header (`1/1` for a run in one piece).
fn shard_of(h: &Header) -> Shard {
    let (i, n) = h.shard.unwrap_or((1, 1));
    Shard { i, n }
}

/// Merge the shards in `dirs` (see the module docs).
pub fn merge(dirs: &[PathBuf], quiet: bool) -> Result<Merged, MergeError> {
    let first = dirs.first().ok_or(MergeError::Nothing)?;
    let path = first.join(JOURNAL_FILE);
    let kind = journal::read::<IgnoredAny>(&path)?
        .ok_or_else(|| MergeError::NoJournal(first.display().to_string()))?
        .header
        .kind;
    match kind.as_str() {
        REALIZATION => merge_msd(dirs, quiet).map(Merged::Msd),
        BLOCK => merge_drr(dirs).map(Merged::Drr),
        _ => Err(MergeError::UnknownKind {
            dir: first.display().to_string(),
            kind,
        }),
    }
}

/// The checked shards in `dirs`: the first header, every unit's entry in index order, and the
/// scene.
fn checked<T: DeserializeOwned>(
    dirs: &[PathBuf],
) -> Result<(Header, Vec<Entry<T>>, Scene), MergeError> {
    let mut loaded = Vec::new();
    for d in dirs {
        let path = d.join(JOURNAL_FILE);
        let l = journal::read::<T>(&path)?
            .ok_or_else(|| MergeError::NoJournal(d.display().to_string()))?;
        loaded.push((d.as_path(), l));
    }
    let Some((first_dir, first)) = loaded.first() else {
        return Err(MergeError::Nothing);
    };
    let first_dir: &Path = first_dir;
    let first_h = first.header.clone();
    let show = |p: &Path| p.display().to_string();
    let mut by_shard: BTreeMap<u64, &Path> = BTreeMap::new();
    for (d, l) in &loaded {
        let h = &l.header;
        let same = h.kind == first_h.kind
            && h.stir_version == first_h.stir_version
            && h.scene_hash == first_h.scene_hash
            && h.seed == first_h.seed
            && h.total == first_h.total
            && shard_of(h).n == shard_of(&first_h).n
            && shard_of(h).range(h.total) == (h.range.0..h.range.1);
        if !same {
            return Err(MergeError::Different {
                dir: show(d),
                found: h.describe(),
                first: show(first_dir),
                wanted: first_h.describe(),
            });
        }
        let s = shard_of(h);
        if let Some(other) = by_shard.insert(s.i, d) {
            return Err(MergeError::Duplicate {
                shard: s.to_string(),
                a: show(other),
                b: show(d),
            });
        }
    }
    let n = shard_of(&first_h).n;
    let missing: Vec<String> = (1..=n)
        .filter(|i| !by_shard.contains_key(i))
        .map(|i| Shard { i, n }.to_string())
        .collect();
    if !missing.is_empty() {
        let given = by_shard
            .iter()
            .map(|(i, d)| format!("{} in {}", Shard { i: *i, n }, show(d)))
            .collect::<Vec<_>>()
            .join(", ");
        return Err(MergeError::Missing { missing, given });
    }
    let mut entries = Vec::new();
    for (d, l) in loaded {
        let h = &l.header;
        let range = h.range.0..h.range.1;
        let mine: Vec<_> = l
            .entries
            .into_iter()
            .filter(|e| range.contains(&e.index))
            .collect();
        if (mine.len() as u64) < range.end - range.start {
            return Err(MergeError::Incomplete {
                dir: show(d),
                shard: shard_of(h).to_string(),
                units: h.kind.clone(),
                have: mine.len() as u64,
                want: range.end - range.start,
            });
        }
        entries.extend(mine);
    }
    entries.sort_by_key(|e| e.index);
    let label = show(&first_dir.join(JOURNAL_FILE));
    let scene = crate::scene::parse_str(&first_h.scene_toml, &label)?;
    let header = Header {
        shard: None,
        range: (0, first_h.total),
        ..first_h
    };
    Ok((header, entries, scene))
}

/// The sum of the entries' seconds, to the nanosecond (the resolution of the clock that timed
/// them): a sum of floats would print as `43.834512430000025` where a run's own wall time
/// prints as `43.83451243`.
fn total_seconds<T>(entries: &[Entry<T>]) -> f64 {
    let ns: u128 = entries
        .iter()
        .map(|e| (e.seconds * 1e9).round() as u128)
        .sum();
    ns as f64 / 1e9
}

/// Merge the shards of an event-engine run.
fn merge_msd(dirs: &[PathBuf], quiet: bool) -> Result<MergedMsd, MergeError> {
    let (header, mut entries, scene) = checked::<RealizationSums>(dirs)?;
    entries.retain(|e| e.sums.index == e.index);
    let plan = engine::plan_from_scene(&scene, header.seed)?;
    let spec = RunRange {
        seed: header.seed,
        threads: scene.settings.threads,
        quiet,
        range: 0..header.total,
    };
    let seconds = total_seconds(&entries);
    let meta = engine::result_meta(&scene, &plan, &spec, seconds);
    let result = MsdResult::assemble(meta, entries.iter().map(|e| e.sums.clone()).collect());
    Ok(MergedMsd {
        scene,
        result,
        entries,
        header,
    })
}

/// Merge the shards of an estimate: the blocks in index order, as the estimator merges them.
fn merge_drr(dirs: &[PathBuf]) -> Result<MergedDrr, MergeError> {
    let (header, entries, scene) = checked::<BlockTally>(dirs)?;
    let cfg = DrrConfig::from_scene(&scene)?;
    let seconds = total_seconds(&entries);
    let tallies: Vec<BlockTally> = entries.iter().map(|e| e.sums.clone()).collect();
    let result = drr::result_from_blocks(&cfg, &tallies, seconds);
    Ok(MergedDrr {
        scene,
        cfg,
        result,
        entries,
        header,
    })
}
