//! The measures of a scene behind one interface: each `[measure.*]` table that `stir run` runs
//! is a [`Measure`] (its work estimate, its journaled run, its outputs), and
//! [`measures_of`] builds them from a validated scene, checking every journal header before
//! any output folder is touched. The binary's `stir run` is a loop over these (the Python
//! bindings call the estimators and the same staging, `crate::measure::drr_out` and
//! `split_out`, directly); nothing here writes to a terminal: progress is the driver's callback
//! ([`crate::driver::Progress`]) and what a measure has to say comes back as lines.

use std::path::Path;

use super::{
    block_header, run_blocks_journaled, run_journaled, run_scan_journaled, run_split_journaled,
    scan_header, split_header, JournalOptions, Journaled, OpsError, Shard, DRR_JOURNAL_FILE,
    SCAN_JOURNAL_FILE, SPLIT_JOURNAL_FILE,
};
use crate::cost;
use crate::driver::journal::JOURNAL_FILE;
use crate::driver::Progress;
use crate::engine::MsdResult;
use crate::estimate::drr::{DrrConfig, DrrResult};
use crate::estimate::split::{self, SplitConfig, SplitResult};
use crate::measure::{drr_out, split_out};
use crate::output::{OutputError, OutputSet};
use crate::scene::{Scene, Sweep};
use crate::work::WorkEstimate;

/// What one run of a measure did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Outcome {
    /// Whether an interruption stopped it.
    pub interrupted: bool,
    /// Units taken from its journal (realizations or blocks).
    pub resumed: u64,
    /// Why its journal's tail was dropped and redone, if it was.
    pub dropped: Option<String>,
    /// For a measure that stages partial outputs ([`Measure::stages_partial`]): the units its
    /// result holds and the units planned.
    pub kept: Option<(u64, u64)>,
}

/// One `[measure.*]` table of a scene, ready to run.
pub trait Measure {
    /// The scene table, e.g. `[measure.drr]`.
    fn table(&self) -> &'static str;
    /// The journal it keeps in the output folder (its kind: `stir merge` reads it).
    fn journal_file(&self) -> &'static str;
    /// What its units of work are called (`blocks`, `realizations`) and how many it plans.
    fn units(&self) -> (&'static str, u64);
    /// Its estimated work beyond the scene's own estimate (`cost::estimate_scene` counts
    /// `[measure.drr]`, `[measure.scan]` and `[measure.msd]`), for the shard `shard` when
    /// given: nothing by default.
    fn cost(&self, scene: &Scene, shard: Option<Shard>) -> WorkEstimate {
        let _ = (scene, shard);
        WorkEstimate::default()
    }
    /// Whether its outputs are staged after an interruption (a partial set, marked so) or
    /// not (nothing but its journal is kept).
    fn stages_partial(&self) -> bool {
        false
    }
    /// Run it with its journal in `dir` (which the caller holds locked), reporting to
    /// `progress`.
    fn run(
        &mut self,
        scene: &Scene,
        dir: &Path,
        opts: &JournalOptions,
        progress: &dyn Progress,
    ) -> Result<Outcome, OpsError>;
    /// Stage its outputs in `out` after [`Measure::run`] and return the lines to show (its
    /// summary; a shard says what it holds).
    fn stage(
        &self,
        scene: &Scene,
        opts: &JournalOptions,
        out: &mut OutputSet,
    ) -> Result<Vec<String>, OutputError>;
}

/// The outcome of a journaled estimate, whose result the measure keeps in `into`.
fn keep<R>(run: Journaled<R>, into: &mut Option<R>) -> Outcome {
    *into = Some(run.result);
    Outcome {
        interrupted: run.interrupted,
        resumed: run.resumed,
        dropped: run.dropped,
        kept: None,
    }
}

/// The note of a shard's estimate.
fn shard_note(shard: Option<Shard>, what: &str) -> Vec<String> {
    shard
        .map(|s| format!("shard {s} of {what}: merge the shards' folders with `stir merge`"))
        .into_iter()
        .collect()
}

/// `[measure.drr]` alone.
pub struct DrrMeasure {
    cfg: DrrConfig,
    result: Option<DrrResult>,
}

impl Measure for DrrMeasure {
    fn table(&self) -> &'static str {
        "[measure.drr]"
    }
    fn journal_file(&self) -> &'static str {
        DRR_JOURNAL_FILE
    }
    fn units(&self) -> (&'static str, u64) {
        ("blocks", cost::drr_blocks(&self.cfg))
    }
    fn run(
        &mut self,
        scene: &Scene,
        dir: &Path,
        opts: &JournalOptions,
        progress: &dyn Progress,
    ) -> Result<Outcome, OpsError> {
        let run = run_blocks_journaled(scene, &self.cfg, (dir, DRR_JOURNAL_FILE), opts, progress)?;
        Ok(keep(run, &mut self.result))
    }
    fn stage(
        &self,
        scene: &Scene,
        opts: &JournalOptions,
        out: &mut OutputSet,
    ) -> Result<Vec<String>, OutputError> {
        let Some(r) = &self.result else {
            return Ok(Vec::new());
        };
        let mut lines = shard_note(
            opts.shard,
            "[measure.drr] (drr.csv holds the shard's blocks)",
        );
        lines.extend(drr_out::stage_drr(scene, &self.cfg, r, out)?);
        Ok(lines)
    }
}

/// `[measure.scan]`: a sweep of `[measure.drr]` (which gives each point's stopping rule and
/// chain).
pub struct ScanMeasure {
    base: DrrConfig,
    sweep: Sweep,
    results: Option<Vec<(DrrConfig, DrrResult)>>,
}

impl Measure for ScanMeasure {
    fn table(&self) -> &'static str {
        "[measure.scan]"
    }
    fn journal_file(&self) -> &'static str {
        SCAN_JOURNAL_FILE
    }
    fn units(&self) -> (&'static str, u64) {
        ("blocks", cost::sweep_blocks(&self.base, &self.sweep))
    }
    fn run(
        &mut self,
        scene: &Scene,
        dir: &Path,
        opts: &JournalOptions,
        progress: &dyn Progress,
    ) -> Result<Outcome, OpsError> {
        let point = (&self.base, &self.sweep);
        let run = run_scan_journaled(scene, point, (dir, SCAN_JOURNAL_FILE), opts, progress)?;
        Ok(keep(run, &mut self.results))
    }
    fn stage(
        &self,
        _: &Scene,
        opts: &JournalOptions,
        out: &mut OutputSet,
    ) -> Result<Vec<String>, OutputError> {
        let Some(results) = &self.results else {
            return Ok(Vec::new());
        };
        if opts.shard.is_some() {
            // The points of a sweep need every shard's blocks.
            return Ok(shard_note(opts.shard, "[measure.scan]"));
        }
        let lines = drr_out::sweep_lines(results);
        drr_out::stage_scan(out, &self.sweep, results)?;
        Ok(lines)
    }
}

/// `[measure.split]`: its points in open space.
pub struct SplitMeasure {
    configs: Vec<SplitConfig>,
    results: Option<Vec<SplitResult>>,
}

impl Measure for SplitMeasure {
    fn table(&self) -> &'static str {
        "[measure.split]"
    }
    fn journal_file(&self) -> &'static str {
        SPLIT_JOURNAL_FILE
    }
    fn units(&self) -> (&'static str, u64) {
        let per = self
            .configs
            .first()
            .map_or(0, |c| cost::stop_blocks(&c.stop));
        ("blocks", per * self.configs.len() as u64)
    }
    fn cost(&self, _: &Scene, _: Option<Shard>) -> WorkEstimate {
        match self.configs.as_slice() {
            [first, ..] => cost::estimate_split(first, self.configs.len()),
            [] => WorkEstimate::default(),
        }
    }
    fn run(
        &mut self,
        scene: &Scene,
        dir: &Path,
        opts: &JournalOptions,
        progress: &dyn Progress,
    ) -> Result<Outcome, OpsError> {
        let file = (dir, SPLIT_JOURNAL_FILE);
        let run = run_split_journaled(scene, &self.configs, file, opts, progress)?;
        Ok(keep(run, &mut self.results))
    }
    fn stage(
        &self,
        scene: &Scene,
        opts: &JournalOptions,
        out: &mut OutputSet,
    ) -> Result<Vec<String>, OutputError> {
        let Some(results) = &self.results else {
            return Ok(Vec::new());
        };
        if opts.shard.is_some() {
            return Ok(shard_note(opts.shard, "[measure.split]"));
        }
        let lines = split_out::sweep_lines(&self.configs, results, scene.units);
        split_out::stage_splits(scene, &self.configs, results, out)?;
        Ok(lines)
    }
}

/// `[measure.msd]` (with `[measure.pdf]`): the event engine or time stepping over
/// realizations, each journaled as it completes.
pub struct MsdRunMeasure {
    realizations: u64,
    result: Option<MsdResult>,
}

impl MsdRunMeasure {
    /// The result of the last [`Measure::run`] (partial when interrupted).
    pub fn result(&self) -> Option<&MsdResult> {
        self.result.as_ref()
    }
}

impl Measure for MsdRunMeasure {
    fn table(&self) -> &'static str {
        "[measure.msd]"
    }
    fn journal_file(&self) -> &'static str {
        JOURNAL_FILE
    }
    fn units(&self) -> (&'static str, u64) {
        ("realizations", self.realizations)
    }
    fn stages_partial(&self) -> bool {
        true
    }
    fn run(
        &mut self,
        scene: &Scene,
        dir: &Path,
        opts: &JournalOptions,
        progress: &dyn Progress,
    ) -> Result<Outcome, OpsError> {
        let run = run_journaled(scene, dir, opts, progress)?;
        let kept = Some((run.result.realizations, run.result.meta.planned));
        self.result = Some(run.result);
        Ok(Outcome {
            interrupted: run.interrupted,
            resumed: run.resumed,
            dropped: run.dropped,
            kept,
        })
    }
    fn stage(
        &self,
        scene: &Scene,
        _: &JournalOptions,
        out: &mut OutputSet,
    ) -> Result<Vec<String>, OutputError> {
        match &self.result {
            Some(r) => crate::measure::stage_outputs(scene, r, out),
            None => Ok(Vec::new()),
        }
    }
}

/// The measures of `scene` in the order `stir run` runs them (`[measure.scan]`, else
/// `[measure.drr]`; `[measure.split]`; `[measure.msd]`), with their journal headers checked
/// for `opts` (a shard of a relative-error target, more shards than units) before anything is
/// written. Empty when the scene asks for no measure.
pub fn measures_of(
    scene: &Scene,
    opts: &JournalOptions,
) -> Result<Vec<Box<dyn Measure>>, OpsError> {
    let m = &scene.measures;
    let mut out: Vec<Box<dyn Measure>> = Vec::new();
    if m.scan.is_some() || m.drr.is_some() {
        // [measure.drr] supplies the stopping rule and chain of every point of a sweep; its
        // configuration refuses straight swimmers.
        let base = DrrConfig::from_scene(scene)?;
        match &m.scan {
            Some(sweep) => {
                scan_header(scene, &base, sweep, opts)?;
                out.push(Box::new(ScanMeasure {
                    base,
                    sweep: sweep.clone(),
                    results: None,
                }));
            }
            None => {
                block_header(scene, &base, opts)?;
                out.push(Box::new(DrrMeasure {
                    cfg: base,
                    result: None,
                }));
            }
        }
    }
    if m.split.is_some() {
        let configs = split::configs_of_scene(scene);
        split_header(scene, &configs, opts)?;
        out.push(Box::new(SplitMeasure {
            configs,
            results: None,
        }));
    }
    if let Some(msd) = &m.msd {
        // A shard count beyond the realizations is refused here too.
        super::header(scene, opts)?;
        out.push(Box::new(MsdRunMeasure {
            realizations: msd.realizations,
            result: None,
        }));
    }
    Ok(out)
}

/// The work of `scene`'s measures `measures`: a shard does its share of the realizations
/// (the estimates are counted whole).
pub fn work_of(scene: &Scene, measures: &[Box<dyn Measure>], shard: Option<Shard>) -> WorkEstimate {
    let w = match (shard, &scene.measures.msd) {
        (Some(shard), Some(msd)) => {
            let mut part = scene.clone();
            if let Some(pm) = part.measures.msd.as_mut() {
                let r = shard.range(msd.realizations);
                pm.realizations = (r.end - r.start).max(1);
            }
            cost::estimate_scene(&part)
        }
        _ => cost::estimate_scene(scene),
    };
    measures.iter().fold(w, |w, m| w.plus(m.cost(scene, shard)))
}
