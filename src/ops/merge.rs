//! `stir merge`: the journals of the shards of one run (event engine realizations, the
//! estimators' blocks), checked and assembled into the result of the run in one piece.
//!
//! A folder may hold several journals (`stir run` keeps one per measure: `journal.stir` and
//! [`super::ESTIMATE_JOURNAL_FILES`]): each journal the first folder holds is merged with the
//! same journal of the others.
//!
//! Checks, each refused with a message naming the folders: every folder holds the journal;
//! all come from the same scene (resolved, with its seed and parameters), stir version and
//! number of shards `N`; no shard is given twice; none of `1..N` is missing (the missing ones
//! are named); each shard holds every unit of its range (an interrupted shard is named, with
//! the command that finishes it). The sums are then assembled in index order
//! ([`MsdResult::assemble`], or the estimator's own merge on a driver that resumes every
//! unit and runs none), which gives the same bits as the run in one piece.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::de::{DeserializeOwned, IgnoredAny};

use super::journal::{self, Entry, Header, JournalError, JOURNAL_FILE};
use super::{Shard, BLOCK, PDF_GROUP, REALIZATION, SCAN_BLOCK, SPLIT_BLOCK};
use crate::driver::{Driver, Exec, PoolError};
use crate::engine::{self, EngineError, MsdResult, RealizationSums, RunRange};
use crate::estimate::drr::{self, BlockTally, DrrConfig, DrrError, DrrResult};
use crate::estimate::pdf::{self, BlockSums, PdfPredictConfig, PdfPredictParams, PdfPrediction};
use crate::estimate::scan::{self, Sweep};
use crate::estimate::split::{self, SplitConfig, SplitResult, SplitTally};
use crate::model::Model;
use crate::scene::{Scene, SceneError};

/// Why shards cannot be merged.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// No folder given.
    #[error("stir merge: no shard folders given")]
    Nothing,
    /// A folder has no journal.
    #[error("{0}: no journal ({JOURNAL_FILE}; not the output folder of a run with --shard)")]
    NoJournal(String),
    /// A folder lacks one of the first folder's journals.
    #[error("{dir}: no {file}, which {first} holds: shards of different runs")]
    MissingJournal {
        /// The folder.
        dir: String,
        /// The journal.
        file: String,
        /// The first folder.
        first: String,
    },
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
        "{dir}: shard {shard} holds {have} of its {want} {units}s ({why}); finish it by \
         running it again with --shard {shard} --resume --out {dir}"
    )]
    Incomplete {
        /// Why, as far as the journal tells: `interrupted?`, or its damaged tail
        /// (`journal::Loaded::dropped`).
        why: String,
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
    /// The prediction's parameters in a journal do not load.
    #[error("{dir}: the journal's prediction parameters do not parse ({why})")]
    Params {
        /// The folder.
        dir: String,
        /// Why.
        why: String,
    },
    /// The worker threads could not be started.
    #[error(transparent)]
    Pool(#[from] PoolError),
    /// The merged units did not make the whole estimate.
    #[error("{dir}: the shards' units do not make the whole {what}")]
    Short {
        /// The first folder.
        dir: String,
        /// What was merged.
        what: &'static str,
    },
    /// A journal of a kind this stir does not merge.
    #[error("{dir}: a journal of {kind}s, which stir merge does not know")]
    UnknownKind {
        /// The folder.
        dir: String,
        /// Its kind.
        kind: String,
    },
}

impl crate::error::Classify for MergeError {
    /// The wrapped errors answer for themselves; shards that do not fit together are input.
    fn class(&self) -> crate::error::ErrorClass {
        match self {
            MergeError::Journal(e) => e.class(),
            MergeError::Scene(e) => e.class(),
            MergeError::Engine(e) => e.class(),
            MergeError::Drr(e) => e.class(),
            MergeError::Pool(e) => e.class(),
            MergeError::Nothing
            | MergeError::NoJournal(_)
            | MergeError::MissingJournal { .. }
            | MergeError::Different { .. }
            | MergeError::Duplicate { .. }
            | MergeError::Missing { .. }
            | MergeError::Incomplete { .. }
            | MergeError::Params { .. }
            | MergeError::Short { .. }
            | MergeError::UnknownKind { .. } => crate::error::ErrorClass::BadInput,
        }
    }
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

/// Merged splits (one, or the points of a `[measure.split]` sweep).
#[derive(Debug)]
pub struct MergedSplit {
    /// The scene, as the shards ran it.
    pub scene: Scene,
    /// The configuration of every point.
    pub configs: Vec<SplitConfig>,
    /// Their results (each point's wall time is the sum of its blocks' seconds).
    pub results: Vec<SplitResult>,
    /// Every block's journal entry, in index order.
    pub entries: Vec<Entry<SplitTally>>,
    /// The header of a journal of the whole run (shard `None`).
    pub header: Header,
}

/// A merged `[measure.scan]` sweep.
#[derive(Debug)]
pub struct MergedScan {
    /// The scene, as the shards ran it.
    pub scene: Scene,
    /// Its sweep.
    pub sweep: Sweep,
    /// Every point's configuration and result (wall times: the sums of its blocks' seconds).
    pub results: Vec<(DrrConfig, DrrResult)>,
    /// Every block's journal entry, in index order.
    pub entries: Vec<Entry<BlockTally>>,
    /// The header of a journal of the whole run (shard `None`).
    pub header: Header,
}

/// A merged prediction of the displacement distribution.
#[derive(Debug)]
pub struct MergedPdf {
    /// The scene, as the shards ran it.
    pub scene: Scene,
    /// The prediction's configuration.
    pub cfg: PdfPredictConfig,
    /// The prediction (its wall time is the sum of the groups' seconds).
    pub prediction: PdfPrediction,
    /// Every group's journal entry, in index order.
    pub entries: Vec<Entry<BlockSums>>,
    /// The header of a journal of the whole run (shard `None`).
    pub header: Header,
}

/// What `stir merge` merged from one journal.
#[derive(Debug)]
pub enum Merged {
    /// Shards of an event-engine run.
    Msd(MergedMsd),
    /// Shards of an estimate.
    Drr(MergedDrr),
    /// Shards of splits.
    Split(MergedSplit),
    /// Shards of a scan.
    Scan(MergedScan),
    /// Shards of a prediction.
    Pdf(MergedPdf),
}

/// The shard of a header (`1/1` for a run in one piece).
fn shard_of(h: &Header) -> Shard {
    let (i, n) = h.shard.unwrap_or((1, 1));
    Shard { i, n }
}

/// Merge the shards in `dirs` (see the module docs): for each journal of the first folder, its
/// file name and what it merged.
pub fn merge(dirs: &[PathBuf], quiet: bool) -> Result<Vec<(&'static str, Merged)>, MergeError> {
    let first = dirs.first().ok_or(MergeError::Nothing)?;
    let files: Vec<&'static str> = std::iter::once(JOURNAL_FILE)
        .chain(super::ESTIMATE_JOURNAL_FILES)
        .filter(|f| first.join(f).exists())
        .collect();
    if files.is_empty() {
        return Err(MergeError::NoJournal(first.display().to_string()));
    }
    let mut merged = Vec::new();
    for file in files {
        let kind = journal::read::<IgnoredAny>(&first.join(file))?
            .ok_or_else(|| MergeError::NoJournal(first.display().to_string()))?
            .header
            .kind;
        let m = match kind.as_str() {
            REALIZATION => merge_msd(dirs, file, quiet).map(Merged::Msd)?,
            BLOCK => merge_drr(dirs, file).map(Merged::Drr)?,
            SPLIT_BLOCK => merge_split(dirs, file).map(Merged::Split)?,
            SCAN_BLOCK => merge_scan(dirs, file).map(Merged::Scan)?,
            PDF_GROUP => merge_pdf(dirs, file).map(Merged::Pdf)?,
            _ => {
                return Err(MergeError::UnknownKind {
                    dir: first.display().to_string(),
                    kind,
                })
            }
        };
        merged.push((file, m));
    }
    Ok(merged)
}

/// The checked shards in `dirs`: the first header, every unit's entry in index order, and the
/// scene.
fn checked<T: DeserializeOwned>(
    dirs: &[PathBuf],
    file: &str,
) -> Result<(Header, Vec<Entry<T>>, Scene), MergeError> {
    let mut loaded = Vec::new();
    for d in dirs {
        let path = d.join(file);
        let l = journal::read::<T>(&path)?.ok_or_else(|| MergeError::MissingJournal {
            dir: d.display().to_string(),
            file: file.to_string(),
            first: dirs[0].display().to_string(),
        })?;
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
            && h.params == first_h.params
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
        entries.extend(complete_shard(d, l)?);
    }
    entries.sort_by_key(|e| e.index);
    let label = show(&first_dir.join(file));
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

/// The entries of shard folder `dir`'s journal `l` within its range, or the error naming an
/// incomplete shard.
fn complete_shard<T>(dir: &Path, l: journal::Loaded<T>) -> Result<Vec<Entry<T>>, MergeError> {
    let h = &l.header;
    let range = h.range.0..h.range.1;
    let mine: Vec<_> = l
        .entries
        .into_iter()
        .filter(|e| range.contains(&e.index))
        .collect();
    if (mine.len() as u64) < range.end - range.start {
        let why = match &l.dropped {
            Some(d) => format!("its journal is damaged; with --resume: {d}"),
            None => "interrupted?".to_string(),
        };
        return Err(MergeError::Incomplete {
            why,
            dir: dir.display().to_string(),
            shard: shard_of(h).to_string(),
            units: h.kind.clone(),
            have: mine.len() as u64,
            want: range.end - range.start,
        });
    }
    Ok(mine)
}

/// Merge the shards of an event-engine run.
fn merge_msd(dirs: &[PathBuf], file: &str, quiet: bool) -> Result<MergedMsd, MergeError> {
    let (header, mut entries, scene) = checked::<RealizationSums>(dirs, file)?;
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
fn merge_drr(dirs: &[PathBuf], file: &str) -> Result<MergedDrr, MergeError> {
    let (header, entries, scene) = checked::<BlockTally>(dirs, file)?;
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

/// A driver that resumes every unit of `entries` and runs none: the estimators merge on it
/// exactly as they merged the units when they ran them.
fn replay<S: Clone + Send + Sync>(
    scene: &Scene,
    entries: &[Entry<S>],
) -> Result<Driver<'static, S>, MergeError> {
    let done = entries.iter().map(|e| (e.index, e.sums.clone())).collect();
    let d = Driver::new(scene.settings.threads)?.resume(done);
    d.halt();
    Ok(d)
}

/// The seconds of the units `first..first + count` of `entries` (to the nanosecond, as
/// [`total_seconds`]).
fn seconds_of<S>(entries: &[Entry<S>], first: u64, count: u64) -> f64 {
    let ns: u128 = entries
        .iter()
        .filter(|e| (first..first + count).contains(&e.index))
        .map(|e| (e.seconds * 1e9).round() as u128)
        .sum();
    ns as f64 / 1e9
}

/// Merge the shards of splits: each point's blocks in index order, as the split merges them.
fn merge_split(dirs: &[PathBuf], file: &str) -> Result<MergedSplit, MergeError> {
    let (header, entries, scene) = checked::<SplitTally>(dirs, file)?;
    let mut configs = split::configs_of_scene(&scene);
    if !header.params.is_empty() {
        let capture: split::CaptureChoice =
            serde_json::from_str(&header.params).map_err(|e| MergeError::Params {
                dir: dirs[0].display().to_string(),
                why: e.to_string(),
            })?;
        for c in &mut configs {
            c.capture = capture;
        }
    }
    let d = replay(&scene, &entries)?;
    let mut results = split::estimate_splits_on(&configs, &d);
    for (p, (c, r)) in configs.iter().zip(&mut results).enumerate() {
        let b = split::point_units(c);
        r.wall_s = seconds_of(&entries, p as u64 * b, b);
    }
    Ok(MergedSplit {
        scene,
        configs,
        results,
        entries,
        header,
    })
}

/// Merge the shards of a scan: each point's blocks in index order, as the sweep merges them.
fn merge_scan(dirs: &[PathBuf], file: &str) -> Result<MergedScan, MergeError> {
    let (header, entries, scene) = checked::<BlockTally>(dirs, file)?;
    let base = DrrConfig::from_scene(&scene)?;
    let sweep = scene
        .measures
        .scan
        .clone()
        .ok_or_else(|| MergeError::UnknownKind {
            dir: dirs[0].display().to_string(),
            kind: format!("{SCAN_BLOCK} (without a [measure.scan])"),
        })?;
    let d = replay(&scene, &entries)?;
    let mut results = scan::run_sweep_on(&base, &sweep, &d);
    let b = scan::point_units(&base);
    for (p, (_, r)) in results.iter_mut().enumerate() {
        r.wall_s = seconds_of(&entries, p as u64 * b, b);
    }
    Ok(MergedScan {
        scene,
        sweep,
        results,
        entries,
        header,
    })
}

/// Merge the shards of a prediction: each time's groups in index order, as the prediction
/// merges them (its pilots, which choose the grids, are recomputed: they are deterministic).
fn merge_pdf(dirs: &[PathBuf], file: &str) -> Result<MergedPdf, MergeError> {
    let (header, entries, scene) = checked::<BlockSums>(dirs, file)?;
    let dir = dirs[0].display().to_string();
    let params: PdfPredictParams =
        serde_json::from_str(&header.params).map_err(|e| MergeError::Params {
            dir: dir.clone(),
            why: e.to_string(),
        })?;
    let cfg = PdfPredictConfig {
        model: Model::from_scene(&scene),
        params,
        exec: Exec::from_scene(&scene),
    };
    let d = replay(&scene, &entries)?;
    let mut prediction = pdf::predict_on(&cfg, &d).ok_or(MergeError::Short {
        dir,
        what: "prediction",
    })?;
    prediction.wall_s = total_seconds(&entries);
    Ok(MergedPdf {
        scene,
        cfg,
        prediction,
        entries,
        header,
    })
}
