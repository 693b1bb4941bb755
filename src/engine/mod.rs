//! The event-driven engine (`[measure.msd]`): swimmer suspensions in a periodic or antipodal
//! box, tracers, MSD(t) and the long-time diffusivity.
//!
//! Time advances from one run end to the next, not by time steps ([`event_loop`]); time
//! stepping (`crate::timestep`) is the other [`TimeLoop`] over the same world
//! ([`crate::world`]):
//! - **Realizations** are `R` independent boxes, each with its own random streams derived from
//!   its index (`rng::stream(seed, Purpose::Realization, r)`, and per effect), run in parallel
//!   with rayon and reduced in index order, so every output bit is the same on any number of
//!   threads, and any subset of indices ([`RunRange`]) can run on its own and be merged.
//! - **The population** ([`crate::world::population`]): `N` swimmers uniform in position and
//!   direction, each in a stationary run phase; every run end is an event in a queue, processed
//!   in time order. The swimmer then tumbles and starts a new run; `run.law = "infinite"` never
//!   tumbles.
//! - **Tracers and pairs** ([`crate::world::frames`]): each tracer's displacement (total and per
//!   effect) and, for every (swimmer, tracer) pair, the swimmer's position relative to the
//!   tracer at the start of its run, in the tracer's cube (periodic: minimum image; antipodal: a
//!   frame per tracer).
//! - **Effects** ([`crate::effects`]) move the tracers: the far field at run ends, thermal noise
//!   on its own clock. Only the effects the scene lists are built ([`EffectRegistry`]): without
//!   a swimmer effect no swimmer is drawn and no pair is stored.
//! - **Observers** ([`crate::measure`]) record the reported displacements at output times: MSD
//!   sums per realization; errors come from the spread between realizations.

pub mod event_loop;

use std::ops::Range;
use std::time::Instant;

pub use crate::effects::far_field::KernelPass;
pub use crate::measure::msd::{DiffusivityFit, MsdPoint, MsdResult, ResultMeta};
pub use crate::measure::{Counters, RealizationSums};
pub use crate::world::{EngineError, Plan, MAX_PAIRS};
pub use event_loop::EventLoop;

use crate::driver::{Driver, Progress};
use crate::measure::ObserverSet;
use crate::scene::{MsdMethod, Scene};
use crate::world::{EffectRegistry, TimeLoop};

/// Which realizations to run, and how.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunRange {
    /// Master seed.
    pub seed: u64,
    /// Worker threads (0 = all cores).
    pub threads: usize,
    /// No progress report (neither the bar nor the lines, see `crate::progress`).
    pub quiet: bool,
    /// Realization indices `a..b` (within `0..R`).
    pub range: Range<u64>,
}

/// Resolve the engine's plan from a validated scene and a seed, with the built-in effects.
pub fn plan_from_scene(scene: &Scene, seed: u64) -> Result<Plan, EngineError> {
    Plan::from_scene(scene, seed, &EffectRegistry::builtin())
}

/// The time loop of `[measure.msd] method`.
pub fn time_loop(method: MsdMethod) -> Box<dyn TimeLoop> {
    match method {
        MsdMethod::Events => Box::new(EventLoop),
        MsdMethod::Timestep { dt } => Box::new(crate::timestep::Timestep { dt }),
    }
}

/// Run `[measure.msd]` of `scene`: all `R` realizations on `threads` workers (0 = all cores),
/// seeded by `seed`, with progress on standard error (a bar on a terminal, a line a minute
/// otherwise) unless `quiet`.
pub fn run_msd(
    scene: &Scene,
    seed: u64,
    threads: usize,
    quiet: bool,
) -> Result<MsdResult, EngineError> {
    run_msd_with(scene, &EffectRegistry::builtin(), seed, threads, quiet)
}

/// [`run_msd`] with the effects of `registry`.
pub fn run_msd_with(
    scene: &Scene,
    registry: &EffectRegistry,
    seed: u64,
    threads: usize,
    quiet: bool,
) -> Result<MsdResult, EngineError> {
    let r = scene
        .measures
        .msd
        .as_ref()
        .ok_or(EngineError::NoMsdMeasure)?
        .realizations;
    let spec = RunRange {
        seed,
        threads,
        quiet,
        range: 0..r,
    };
    let sup = Supervisor::new(&scene.name);
    // A bar on a terminal, a line a minute otherwise (crate::progress).
    let bar = crate::progress::Progress::new(&sup.label, "realizations", r, quiet);
    let run = run_supervised_with(scene, registry, &spec, &sup, &bar, |_, _| Ok::<(), ()>(()))?;
    bar.finish();
    let per = run.done.into_iter().map(|(s, _)| s).collect();
    Ok(MsdResult::assemble(run.meta, per))
}

/// Run the realizations `spec.range` of `scene`'s `[measure.msd]` and return their sums, in
/// index order, with the result's metadata (its wall time is this run's).
pub fn run_realizations(
    scene: &Scene,
    spec: &RunRange,
) -> Result<(ResultMeta, Vec<RealizationSums>), EngineError> {
    let sup = Supervisor::new(&scene.name);
    let bar = crate::progress::Progress::new(
        &sup.label,
        "realizations",
        spec.range.end.saturating_sub(spec.range.start),
        spec.quiet,
    );
    let run = run_supervised(scene, spec, &sup, &bar, |_, _| Ok::<(), ()>(()))?;
    bar.finish();
    Ok((run.meta, run.done.into_iter().map(|(s, _)| s).collect()))
}

/// What a supervised run does besides simulating: the indices to skip (done in an earlier
/// run, see `crate::ops`) and the progress report's label and context.
#[derive(Debug, Clone, Default)]
pub struct Supervisor {
    /// Indices within the range that are already done: not run again.
    pub skip: std::collections::BTreeSet<u64>,
    /// Progress label (the scene's name, with the shard).
    pub label: String,
    /// Progress context (e.g. how many came from the journal).
    pub context: String,
}

impl Supervisor {
    /// Skip nothing; progress labelled `label`.
    pub fn new(label: &str) -> Supervisor {
        Supervisor {
            label: label.to_string(),
            ..Default::default()
        }
    }
}

/// What a supervised run did.
#[derive(Debug)]
pub struct Supervised<E> {
    /// Metadata (its wall time is this run's).
    pub meta: ResultMeta,
    /// The realizations completed by this run, in index order, with the seconds each took.
    pub done: Vec<(RealizationSums, f64)>,
    /// Whether an interruption ([`crate::interrupt`]) stopped the run before its end.
    pub interrupted: bool,
    /// The first error of the completion hook, which stopped the run.
    pub failure: Option<E>,
}

/// Run the realizations of `spec.range` not in `sup.skip`, reporting to `progress` (told how
/// many are to do, and `sup.context`), calling `on_done` with each one
/// completed and the seconds it took (on its worker thread, in completion order; an error
/// stops the run: no realization starts after it). An interruption ([`crate::interrupt`])
/// abandons the realizations in flight and starts no other; what was completed before it is
/// returned, and has been passed to `on_done`.
pub fn run_supervised<E, F>(
    scene: &Scene,
    spec: &RunRange,
    sup: &Supervisor,
    progress: &dyn Progress,
    on_done: F,
) -> Result<Supervised<E>, EngineError>
where
    E: Send,
    F: Fn(&RealizationSums, f64) -> Result<(), E> + Sync,
{
    run_supervised_with(
        scene,
        &EffectRegistry::builtin(),
        spec,
        sup,
        progress,
        on_done,
    )
}

/// [`run_supervised`] with the effects of `registry`.
pub fn run_supervised_with<E, F>(
    scene: &Scene,
    registry: &EffectRegistry,
    spec: &RunRange,
    sup: &Supervisor,
    progress: &dyn Progress,
    on_done: F,
) -> Result<Supervised<E>, EngineError>
where
    E: Send,
    F: Fn(&RealizationSums, f64) -> Result<(), E> + Sync,
{
    let (plan, time_loop) = prepare(scene, registry, spec)?;
    let (a, b) = (spec.range.start, spec.range.end);

    let todo = (a..b).filter(|r| !sup.skip.contains(r)).count() as u64;
    progress.expect(todo);
    if !sup.context.is_empty() {
        progress.context(sup.context.clone());
    }
    let failure = std::sync::Mutex::new(None);
    // An error of `on_done` halts the driver: no realization starts after it.
    let record = |_: u64, sums: &RealizationSums, secs: f64| match on_done(sums, secs) {
        Ok(()) => true,
        Err(e) => {
            if let Ok(mut f) = failure.lock() {
                f.get_or_insert(e);
            }
            false
        }
    };
    let driver = Driver::new(spec.threads)
        .map_err(|e| EngineError::ThreadPool {
            threads: e.threads,
            source: e.source,
        })?
        .skip(sup.skip.clone())
        .record(&record)
        .progress(progress);
    let start = Instant::now();
    let observers = ObserverSet::from_scene(scene);
    let per = driver.run(a..b, |r| {
        let out = time_loop.simulate(&plan, r, &observers);
        // The event loop stops early when interrupted: such sums are incomplete.
        (!crate::interrupt::requested()).then_some(out)
    });
    drop(driver);
    let done: Vec<(RealizationSums, f64)> = per.into_iter().map(|r| (r.sums, r.seconds)).collect();
    let interrupted = crate::interrupt::requested() && (done.len() as u64) < todo;
    let wall = start.elapsed().as_secs_f64();
    Ok(Supervised {
        meta: result_meta(scene, &plan, spec, wall),
        done,
        interrupted,
        failure: failure.into_inner().ok().flatten(),
    })
}

/// The plan of `scene` with the effects of `registry` and the time loop of its
/// `[measure.msd]`, checked, with `spec`'s range checked against its realizations.
fn prepare(
    scene: &Scene,
    registry: &EffectRegistry,
    spec: &RunRange,
) -> Result<(Plan, Box<dyn TimeLoop>), EngineError> {
    let plan = Plan::from_scene(scene, spec.seed, registry)?;
    let msd = scene
        .measures
        .msd
        .as_ref()
        .ok_or(EngineError::NoMsdMeasure)?;
    let (a, b) = (spec.range.start, spec.range.end);
    if a > b || b > msd.realizations {
        return Err(EngineError::BadRange {
            start: a,
            end: b,
            count: msd.realizations,
        });
    }
    let time_loop = time_loop(msd.method);
    time_loop.check(&plan)?;
    Ok((plan, time_loop))
}

/// The result's metadata for `scene` run as `spec` with `plan`, taking `wall_s` seconds.
pub fn result_meta(scene: &Scene, plan: &Plan, spec: &RunRange, wall_s: f64) -> ResultMeta {
    let side = plan.side;
    let n = plan.swimmers as f64 / (side * side * side);
    ResultMeta {
        name: scene.name.clone(),
        seed: spec.seed,
        threads: spec.threads,
        boundary: scene.domain.boundary(),
        side,
        swimmers: plan.swimmers as u64,
        tracers: plan.tracers as u64,
        times: plan.times.clone(),
        fit_window: scene.measures.msd.as_ref().and_then(|m| m.fit),
        d_bulk: scene.swimmer.d_bulk(n),
        wall_s,
        resumed: 0,
        resumed_pair_evaluations: 0,
        planned: spec.range.end - spec.range.start,
        shard: None,
        simd: plan.simd.name(),
        effects: plan.effect_names(),
    }
}
