//! The world of one realization, below both time loops: what is simulated ([`Plan`]), the
//! swimmers ([`population`]), the tracers and the (swimmer, tracer) pairs ([`frames`]), the
//! placement of tracers outside the swimmers' bodies ([`place`]), and the interfaces through
//! which the loops drive the effects ([`effect`]) and observers ([`crate::measure`]).
//!
//! - **The plan** is resolved once from the scene and an [`EffectRegistry`]: the box, the
//!   swimmer, the laws, the counts, the output times and the configured effects, in channel
//!   order ([`Plan::from_scene`]).
//! - **The loops** ([`TimeLoop`]): the event loop (`crate::engine::event_loop`) and time
//!   stepping (`crate::timestep`) each simulate one realization of a plan and return its
//!   [`RealizationSums`]. They draw the same tracers and swimmers from the same streams
//!   (`rng::stream(seed, Purpose::Realization, r)`: tracers, then swimmers, then one tumble and
//!   one run per run end), and differ only in how the tracers move.
//! - **The effects** describe themselves ([`EffectSpec`]): whether they act through the
//!   swimmers' runs, whether the flow has bodies, what they hand on to each other, their share
//!   of the work, and their state under either loop. No loop and no effect tests for another
//!   effect by name.

pub mod effect;
pub mod frames;
pub mod place;
pub mod population;
pub mod queue;

use std::sync::Arc;

pub use effect::{
    Candidates, Displacement, Effect, EffectKind, EffectRegistry, EffectSpec, HandOff, Motion,
    Report, Stage, StepEffect, World,
};
pub use frames::{Pairs, Tracers};
pub use population::Population;

use crate::domain::{Boundary, Domain};
use crate::measure::{ObserverSet, RealizationSums};
use crate::scene::{Scene, TracerMotion};
use crate::simd::SimdPath;
use crate::swimmer::{RunLaw, SwimmerParams, TumbleLaw};

/// Tracer coordinates, displacements or velocities, structure of arrays `[x, y, z]`, one
/// entry per tracer.
pub type Soa = [Vec<f64>; 3];

/// A zeroed [`Soa`] of `n` entries.
pub fn soa(n: usize) -> Soa {
    [vec![0.0; n], vec![0.0; n], vec![0.0; n]]
}

/// Each (swimmer, tracer) pair stores its run-start position (24 bytes; 48 with the antipodal
/// stamp); above this many pairs per box the run is refused rather than exhausting memory
/// (each worker thread holds one box).
pub const MAX_PAIRS: u64 = crate::scene::validate::MAX_PAIRS;

/// Everything one realization needs, resolved once from the scene.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Periodic or antipodal cube.
    pub domain: Domain,
    /// Its side `L` (length).
    pub side: f64,
    /// `κ/V` (length²): far-field kernel displacements are in these units.
    pub kappa_over_v: f64,
    /// Swimming speed `V` (length/time).
    pub speed: f64,
    /// The swimmer `(a, V, β)`.
    pub swimmer: SwimmerParams,
    /// Run-length law.
    pub run_law: RunLaw,
    /// Tumble law.
    pub tumble: TumbleLaw,
    /// Swimmers per box `N`.
    pub swimmers: usize,
    /// Tracers per box `T`.
    pub tracers: usize,
    /// `[tracers] motion`: whether runs act on the moved tracer or on its initial position.
    pub motion: TracerMotion,
    /// The effects that are on, with their settings, in channel order.
    pub effects: Vec<Arc<dyn EffectSpec>>,
    /// Every counter of the registry the effects came from (all are reported, 0 for an effect
    /// that is off, which shows that it cost nothing).
    pub counters: Vec<&'static str>,
    /// Output times, ascending (time).
    pub times: Vec<f64>,
    /// Master seed.
    pub seed: u64,
    /// Vector path of the hot loops.
    pub simd: SimdPath,
}

impl Plan {
    /// Resolve the plan of `scene`'s `[measure.msd]` with seed `seed`, its effects configured
    /// by `registry` (the built-in effects: [`EffectRegistry::builtin`]).
    pub fn from_scene(
        scene: &Scene,
        seed: u64,
        registry: &EffectRegistry,
    ) -> Result<Plan, EngineError> {
        let msd = scene
            .measures
            .msd
            .as_ref()
            .ok_or(EngineError::NoMsdMeasure)?;
        let side = match (scene.domain.boundary(), scene.domain.side()) {
            (Boundary::Unbounded, _) | (_, None) => return Err(EngineError::Unbounded),
            (_, Some(l)) => l,
        };
        let swimmers = scene
            .suspension
            .swimmers
            .ok_or(EngineError::NoSwimmerCount)?;
        let limit = u32::MAX as u64;
        for (what, value) in [("swimmers", swimmers), ("tracers", scene.tracers)] {
            if value > limit {
                return Err(EngineError::TooLarge {
                    what,
                    value,
                    max: limit,
                });
            }
        }
        let effects = registry.configure(scene);
        if effects.iter().any(|e| e.uses_swimmers()) {
            let pairs = swimmers.saturating_mul(scene.tracers);
            if pairs > MAX_PAIRS {
                return Err(EngineError::TooManyPairs {
                    swimmers,
                    tracers: scene.tracers,
                    pairs,
                    max: MAX_PAIRS,
                });
            }
        }
        Ok(Plan {
            domain: scene.domain,
            side,
            kappa_over_v: scene.swimmer.kappa_over_v(),
            speed: scene.swimmer.speed,
            swimmer: scene.swimmer,
            run_law: scene.run_law,
            tumble: scene.tumble,
            swimmers: swimmers as usize,
            tracers: scene.tracers as usize,
            motion: scene.motion,
            effects,
            counters: registry.counter_names(),
            times: crate::measure::output_times(msd),
            seed,
            simd: SimdPath::detect(),
        })
    }

    /// Whether every run acts on the tracers' initial positions (`motion = "fixed"`).
    pub fn fixed_tracers(&self) -> bool {
        self.motion == TracerMotion::Fixed
    }

    /// Whether the box is periodic (else antipodal).
    pub fn periodic(&self) -> bool {
        self.domain.boundary() == Boundary::Periodic
    }

    /// The last output time (time; 0 without output times).
    pub fn t_final(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    /// The effects' names, in channel order.
    pub fn effect_names(&self) -> Vec<&'static str> {
        self.effects.iter().map(|e| e.name()).collect()
    }

    /// Per-effect channels kept: one per effect with two or more effects, else none (a single
    /// effect's channel is the total).
    pub fn channels(&self) -> usize {
        if self.effects.len() > 1 {
            self.effects.len()
        } else {
            0
        }
    }

    /// Whether some effect acts through the swimmers' runs and there are swimmers and tracers
    /// for it to act on: only then are swimmers drawn and pairs stored.
    pub fn with_swimmers(&self) -> bool {
        self.effects.iter().any(|e| e.uses_swimmers()) && self.swimmers > 0 && self.tracers > 0
    }

    /// Whether the flow has the swimmers' bodies in it (some effect resolves them): tracers
    /// then start outside every body ([`place::outside_bodies`]).
    pub fn has_bodies(&self) -> bool {
        self.effects.iter().any(|e| e.has_bodies())
    }

    /// Whether an effect other than the one at `index` moves tracers.
    pub fn others_move_tracers(&self, index: usize) -> bool {
        self.effects
            .iter()
            .enumerate()
            .any(|(i, e)| i != index && e.moves_tracers())
    }

    /// The hand-off of the pairs within `radius` of a run's path, when an effect makes one
    /// (see [`HandOff`]).
    pub fn hand_off_at(&self, radius: f64) -> Option<HandOff> {
        self.effects
            .iter()
            .filter_map(|e| e.hand_off())
            .find(|h| h.radius == radius)
    }

    /// Whether an effect other than the one at `index` resolves the pairs within `radius`
    /// (so that what the effect at `index` hands on at that radius is taken).
    pub fn resolved_by_other(&self, index: usize, radius: f64) -> bool {
        self.effects
            .iter()
            .enumerate()
            .any(|(i, e)| i != index && e.resolves_within() == Some(radius))
    }
}

/// A time loop: simulates one realization of a plan, feeding the observers at every output
/// time, and returns the realization's sums and work counters. The realization's random
/// streams are derived from its index `r` alone, so the result is a function of `(plan, r)`.
pub trait TimeLoop: Sync {
    /// Refuse a plan the loop cannot simulate (before any realization runs).
    fn check(&self, _plan: &Plan) -> Result<(), EngineError> {
        Ok(())
    }

    /// Simulate realization `r` of `plan`, observed by `observers`.
    fn simulate(&self, plan: &Plan, r: u64, observers: &ObserverSet) -> RealizationSums;
}

/// Why the engine refused a scene, or failed to run it.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// The scene has no `[measure.msd]` table.
    #[error("the scene has no [measure.msd] table: the event engine has nothing to measure")]
    NoMsdMeasure,
    /// The event engine needs a finite box.
    #[error(
        "[domain] bc = \"unbounded\": the event engine simulates a finite box; use \
         bc = \"periodic\" or \"antipodal\" with a box side (or `stir drr` for open space)"
    )]
    Unbounded,
    /// No swimmer count could be resolved.
    #[error("[suspension]: the swimmer count in the box is not known")]
    NoSwimmerCount,
    /// Too many swimmers or tracers to index.
    #[error("{what} = {value} is too large for the event engine (at most {max})")]
    TooLarge {
        /// Which quantity.
        what: &'static str,
        /// Its value.
        value: u64,
        /// The limit.
        max: u64,
    },
    /// The per-pair state would not fit in memory.
    #[error(
        "{swimmers} swimmers × {tracers} tracers = {pairs} pairs per box (at most {max}): each \
         pair holds its own state; use fewer tracers per box and more realizations"
    )]
    TooManyPairs {
        /// Swimmers per box.
        swimmers: u64,
        /// Tracers per box.
        tracers: u64,
        /// Their product.
        pairs: u64,
        /// [`MAX_PAIRS`].
        max: u64,
    },
    /// Time stepping outside a periodic box.
    #[error("[measure.msd] method = \"timestep\" needs a periodic box (domain.bc = \"periodic\")")]
    TimestepNeedsPeriodic,
    /// A realization range outside `0..R`.
    #[error("realizations {start}..{end} are not within 0..{count}")]
    BadRange {
        /// First index.
        start: u64,
        /// One past the last.
        end: u64,
        /// Realizations in the scene.
        count: u64,
    },
    /// The thread pool could not be built.
    #[error("could not start {threads} worker threads")]
    ThreadPool {
        /// Threads requested.
        threads: usize,
        /// The cause.
        #[source]
        source: rayon::ThreadPoolBuildError,
    },
}

impl crate::error::Classify for EngineError {
    /// The worker threads are a failure while running; every other refusal is of the scene.
    fn class(&self) -> crate::error::ErrorClass {
        match self {
            EngineError::ThreadPool { .. } => crate::error::ErrorClass::Runtime,
            _ => crate::error::ErrorClass::BadInput,
        }
    }
}
