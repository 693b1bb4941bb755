//! The driver every estimator and the event engine run on: units of work indexed by `u64`
//! (the estimators' blocks, the engine's realizations), each a deterministic function of its
//! index (its random streams are seeded by it, `crate::rng`), run on a rayon pool and merged in
//! index order, so results are the same bits on any thread count, resumed any number of
//! times, or split into shards and merged.
//!
//! A [`Driver`] holds what a run does besides computing units:
//! - the pool ([`Exec::threads`]);
//! - progress, as callbacks ([`Progress`]): the library draws nothing (the binary passes its
//!   terminal report, `crate::progress::Progress`);
//! - interruption: no unit starts after `crate::interrupt::requested()` or [`Driver::halt`];
//! - units done before ([`Driver::resume`]: their sums are used in their place) or to leave
//!   out ([`Driver::skip`]);
//! - a shard ([`Shard`], [`Driver::shard`]): only the units of one contiguous range run;
//! - a recorder of each unit completed ([`Driver::record`]; the [`Journal`] of completed units
//!   is one).
//!
//! [`Driver::run`] returns the units run, [`Driver::fold`] merges a range of units in index
//! order, [`Driver::rounds`] runs rounds of units until a relative-error target is met (round
//! sizes depend only on the results so far, so a resumed run replays them exactly).

pub mod journal;
mod journal_tail;
mod journaled;
mod shard;

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use rayon::prelude::*;

pub use journaled::{open_journal, Journal, Opened};
pub use shard::Shard;

/// How a computation runs: its master seed (every stream is `rng::stream(seed, purpose,
/// index)`) and worker threads (0 = all cores; changes no bit of a result).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Exec {
    /// Master seed.
    pub seed: u64,
    /// Worker threads (0 = all cores).
    pub threads: usize,
}

impl Exec {
    /// A scene's `[run] seed, threads`.
    pub fn from_scene(scene: &crate::scene::Scene) -> Exec {
        Exec {
            seed: scene.settings.seed,
            threads: scene.settings.threads,
        }
    }
}

/// Sums of units that merge exactly: merging units in index order is the result.
pub trait Sums: Clone + Send + Sync {
    /// Add `other`'s sums to these.
    fn merge(&mut self, other: &Self);
}

/// Progress callbacks (all optional). Called from worker threads.
pub trait Progress: Sync {
    /// `units` more units done.
    fn advance(&self, units: u64) {
        let _ = units;
    }
    /// The units this run now expects to do in all (raised when a relative-error target needs
    /// more rounds, lowered by the units resumed from a journal).
    fn expect(&self, total: u64) {
        let _ = total;
    }
    /// How it goes (e.g. the relative error reached against the target).
    fn note(&self, message: String) {
        let _ = message;
    }
    /// What is being done (e.g. the point of a sweep).
    fn context(&self, context: String) {
        let _ = context;
    }
}

/// No progress report.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {}

static SILENT: Silent = Silent;

/// The worker threads could not be started.
#[derive(Debug, thiserror::Error)]
#[error("could not start {threads} worker threads")]
pub struct PoolError {
    /// Threads requested.
    pub threads: usize,
    /// The cause.
    #[source]
    pub source: rayon::ThreadPoolBuildError,
}

impl crate::error::Classify for PoolError {
    fn class(&self) -> crate::error::ErrorClass {
        crate::error::ErrorClass::Runtime
    }
}

/// A relative-error stop: rounds of units until the relative standard error of the estimate
/// is at most `target`, or `max_units` have run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelError {
    /// Target relative standard error.
    pub target: f64,
    /// Most units.
    pub max_units: u64,
    /// Units in the first round ([`FIRST_ROUND`] unless an estimator knows better); each later
    /// round doubles the total.
    pub first_round: u64,
}

/// Units in the first round of [`Driver::rounds`] by default; each later round doubles the
/// total.
pub const FIRST_ROUND: u64 = 8;

/// One unit run by [`Driver::run`].
#[derive(Debug, Clone)]
pub struct Ran<S> {
    /// Its index.
    pub index: u64,
    /// Its sums.
    pub sums: S,
    /// Seconds it took on its worker thread.
    pub seconds: f64,
}

/// A recorder of completed units: `(index, sums, seconds)`; `false` halts the run.
pub type Recorder<'a, S> = &'a (dyn Fn(u64, &S, f64) -> bool + Sync);

/// Runs units (see the module docs).
pub struct Driver<'a, S> {
    pool: rayon::ThreadPool,
    resumed: BTreeMap<u64, S>,
    skip: BTreeSet<u64>,
    shard: Option<Range<u64>>,
    record: Option<Recorder<'a, S>>,
    progress: &'a dyn Progress,
    halted: AtomicBool,
    ran: AtomicU64,
    expected: AtomicU64,
}

impl<'a, S: Send + Sync + Clone> Driver<'a, S> {
    /// A driver on `threads` workers (0 = all cores) that runs every unit, silently.
    ///
    /// # Errors
    /// [`PoolError`] when the threads cannot be started.
    pub fn new(threads: usize) -> Result<Driver<'a, S>, PoolError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|source| PoolError { threads, source })?;
        Ok(Driver {
            pool,
            resumed: BTreeMap::new(),
            skip: BTreeSet::new(),
            shard: None,
            record: None,
            progress: &SILENT,
            halted: AtomicBool::new(false),
            ran: AtomicU64::new(0),
            expected: AtomicU64::new(0),
        })
    }

    /// Report to `progress`.
    pub fn progress(mut self, progress: &'a dyn Progress) -> Self {
        self.progress = progress;
        self
    }

    /// Units done before, with their sums: not run again, merged in their place.
    pub fn resume(mut self, done: BTreeMap<u64, S>) -> Self {
        self.resumed = done;
        self
    }

    /// Units not to run (done before, their sums kept by the caller).
    pub fn skip(mut self, skip: BTreeSet<u64>) -> Self {
        self.skip = skip;
        self
    }

    /// Run only the units of `range` (a shard).
    pub fn shard(mut self, range: Range<u64>) -> Self {
        self.shard = Some(range);
        self
    }

    /// Call `record` with each unit completed here (from its worker thread, in completion
    /// order); a `false` halts the run.
    pub fn record(mut self, record: Recorder<'a, S>) -> Self {
        self.record = Some(record);
        self
    }

    /// The run expects `total` units in all, of which those resumed are done: the progress
    /// is told the rest.
    pub fn expect(&self, total: u64) {
        let rest = total.saturating_sub(self.resumed.len() as u64);
        self.expected.store(rest, Ordering::Relaxed);
        self.progress.expect(rest);
    }

    /// Tell the progress what is being done.
    pub fn context(&self, context: String) {
        self.progress.context(context);
    }

    /// Start no more units.
    pub fn halt(&self) {
        self.halted.store(true, Ordering::Relaxed);
    }

    /// Whether units have stopped starting: [`Driver::halt`], or an interruption
    /// (`crate::interrupt`).
    pub fn halted(&self) -> bool {
        self.halted.load(Ordering::Relaxed) || crate::interrupt::requested()
    }

    /// Units run here so far.
    pub fn ran(&self) -> u64 {
        self.ran.load(Ordering::Relaxed)
    }

    /// The units resumed (done before, with their sums).
    pub fn resumed(&self) -> &BTreeMap<u64, S> {
        &self.resumed
    }

    /// Whether unit `u` is this run's (in the shard and not skipped).
    fn mine(&self, u: u64) -> bool {
        self.shard.as_ref().is_none_or(|r| r.contains(&u)) && !self.skip.contains(&u)
    }

    /// Run unit `u` unless halted: `None` when it does not start, is abandoned (`unit` gives
    /// `None`) or its record halts the run.
    fn run_one<F>(&self, u: u64, unit: &F) -> Option<Ran<S>>
    where
        F: Fn(u64) -> Option<S> + Sync,
    {
        if self.halted() {
            return None;
        }
        let t0 = Instant::now();
        let sums = unit(u)?;
        let seconds = t0.elapsed().as_secs_f64();
        if let Some(record) = self.record {
            if !record(u, &sums, seconds) {
                self.halt();
                return None;
            }
        }
        self.ran.fetch_add(1, Ordering::Relaxed);
        self.progress.advance(1);
        Some(Ran {
            index: u,
            sums,
            seconds,
        })
    }

    /// Run `f` on the driver's pool.
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        self.pool.install(f)
    }

    /// Run the units of `range` that are this run's and not resumed, in parallel; `unit(u)`
    /// computes unit `u` (`None`: abandoned, e.g. cut short by an interruption). Returns the
    /// units completed, in index order.
    pub fn run<F>(&self, range: Range<u64>, unit: F) -> Vec<Ran<S>>
    where
        F: Fn(u64) -> Option<S> + Sync,
    {
        self.pool.install(|| {
            range
                .into_par_iter()
                .filter(|&u| self.mine(u) && !self.resumed.contains_key(&u))
                .filter_map(|u| self.run_one(u, &unit))
                .collect()
        })
    }

    /// Whether some unit of `range` would run here (this run's, not resumed).
    pub fn has_work(&self, range: Range<u64>) -> bool {
        range
            .clone()
            .any(|u| self.mine(u) && !self.resumed.contains_key(&u))
    }

    /// The units of `range` that are this run's, each resumed or run by `unit` (in parallel),
    /// in index order. Units that did not run (halted) are left out: callers check
    /// [`Driver::halted`] or count.
    pub fn units<F>(&self, range: Range<u64>, unit: F) -> Vec<S>
    where
        F: Fn(u64) -> S + Sync,
    {
        let some = |u| Some(unit(u));
        let parts: Vec<Option<S>> = self.pool.install(|| {
            range
                .into_par_iter()
                .filter(|&u| self.mine(u))
                .map(|u| match self.resumed.get(&u) {
                    Some(s) => Some(s.clone()),
                    None => self.run_one(u, &some).map(|r| r.sums),
                })
                .collect()
        });
        parts.into_iter().flatten().collect()
    }

    /// [`Driver::units`] merged into `init` in index order.
    pub fn fold<F>(&self, range: Range<u64>, init: S, unit: F) -> S
    where
        S: Sums,
        F: Fn(u64) -> S + Sync,
    {
        let mut acc = init;
        for p in &self.units(range, unit) {
            acc.merge(p);
        }
        acc
    }

    /// Units `first..first + stop.max_units` in a first round of `stop.first_round`, then
    /// rounds that double the total, until `error(sums)` = `Some((mean, standard error))` of
    /// the merged sums meets `stop.target` (relative), the units run out, or the run is halted.
    /// `error` returns `None` while the sums cannot judge their own error yet (the split's
    /// rides before enough are seen): the rounds go on. Each round is
    /// [`Driver::fold`]ed from `init` and merged into the total, in order: the rounds depend
    /// only on the results, never on the thread count, and are replayed exactly from resumed
    /// units.
    pub fn rounds<F, E>(&self, first: u64, stop: RelError, init: S, unit: F, error: E) -> S
    where
        S: Sums,
        F: Fn(u64) -> S + Sync,
        E: Fn(&S) -> Option<(f64, f64)>,
    {
        let max = stop.max_units;
        let mut acc = init.clone();
        let (mut done, mut round) = (0u64, stop.first_round.max(1));
        while done < max {
            let count = round.min(max - done);
            let start = first + done;
            acc.merge(&self.fold(start..start + count, init.clone(), &unit));
            done += count;
            if self.halted() {
                break;
            }
            match error(&acc) {
                Some((m, se)) if m != 0.0 && se.is_finite() && se <= stop.target * m.abs() => {
                    break;
                }
                Some((m, se)) => self.progress.note(format!(
                    "rel. error {} (target {})",
                    crate::numfmt::sig(se / m.abs(), 2),
                    crate::numfmt::sig(stop.target, 2)
                )),
                None => self.progress.note("waiting for rare events".to_string()),
            }
            round = done.min(max - done).max(1);
            let want = self.ran() + round;
            if want > self.expected.load(Ordering::Relaxed) {
                self.expected.store(want, Ordering::Relaxed);
                self.progress.expect(want);
            }
        }
        acc
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, Default, PartialEq)]
    struct Sum(Vec<u64>);

    impl Sums for Sum {
        fn merge(&mut self, o: &Sum) {
            self.0.extend_from_slice(&o.0);
        }
    }

    #[test]
    fn folds_merge_in_index_order_with_resumed_units_in_their_place() {
        let resumed: BTreeMap<u64, Sum> = [(3, Sum(vec![30])), (5, Sum(vec![50]))].into();
        let d = Driver::new(2).unwrap().resume(resumed).shard(2..9);
        let s = d.fold(0..12, Sum::default(), |u| Sum(vec![u]));
        assert_eq!(s.0, [2, 30, 4, 50, 6, 7, 8]);
        assert_eq!(d.ran(), 5);
        let ran = d.run(0..12, |u| (u != 6).then_some(Sum(vec![u])));
        let idx: Vec<u64> = ran.iter().map(|r| r.index).collect();
        assert_eq!(idx, [2, 4, 7, 8]);
    }

    #[test]
    fn rounds_double_and_stop_on_the_target() {
        // Each unit's sums are its index: the "error" falls as 1/units.
        let d: Driver<Sum> = Driver::new(1).unwrap();
        let stop = RelError {
            target: 1.0 / 40.0,
            max_units: 1000,
            first_round: FIRST_ROUND,
        };
        let s = d.rounds(
            0,
            stop,
            Sum::default(),
            |u| Sum(vec![u]),
            |s| Some((1.0, 1.0 / s.0.len() as f64)),
        );
        // 8, 16, 32, 64 units: 1/32 > 1/40 ≥ 1/64.
        assert_eq!(s.0, (0..64).collect::<Vec<_>>());
    }
}
