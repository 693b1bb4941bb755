//! The effects' interfaces: what an effect says about itself ([`EffectSpec`]), how it is found
//! and configured ([`EffectKind`], [`EffectRegistry`]), and its state in one realization under
//! the event loop ([`Effect`]) and under time stepping ([`StepEffect`]).
//!
//! # What an effect answers
//! - whether it moves tracers, and whether it acts through the swimmers' runs (then the loops
//!   draw swimmers and keep pairs);
//! - whether the flow has the swimmers' bodies in it (then tracers start outside them);
//! - what it hands on at a run end: an effect that excludes the pairs within a radius of a
//!   run's path ([`HandOff`]) gives their list to an effect that resolves that radius
//!   ([`EffectSpec::resolves_within`]), which then finds them at no cost;
//! - its share of the work ([`EffectSpec::work`]) and its counters ([`EffectKind::counters`]);
//! - its state for a realization: its displacements at run ends, clock ticks and output times
//!   under the event loop, its velocity or increment under time stepping.
//!
//! # Adding an effect
//! A type implementing [`EffectKind`] (its name, its counters, and which scenes turn it on with
//! which settings) and [`EffectSpec`] (the answers above), registered in an
//! [`EffectRegistry`]. The built-in effects (`crate::effects`) read their settings from the
//! scene's `[effects]` table; an effect registered from outside the crate carries its settings
//! itself (it is built in code, not read from TOML, whose schema is fixed) and turns itself on
//! for every scene run with its registry.

use std::fmt;
use std::sync::Arc;

use nalgebra::Vector3;

use super::frames::{Pairs, PairsOf, Tracers};
use super::population::Population;
use super::{Plan, Soa};
use crate::scene::Scene;
use crate::work::{MsdShape, WorkEstimate};

/// A kind of effect stir can build: its name, its counters, and whether (with which settings)
/// a scene turns it on.
pub trait EffectKind: Send + Sync {
    /// The effect's name (`far_field`, `thermal`): names its channel and its columns.
    fn name(&self) -> &'static str;

    /// Its counter names, as written in `summary.csv` (every registered effect's counters are
    /// written, 0 when it is off).
    fn counters(&self) -> &'static [&'static str];

    /// The effect with its settings when `scene` turns it on, else `None`.
    fn configure(&self, scene: &Scene) -> Option<Arc<dyn EffectSpec>>;
}

/// The effect kinds a plan is built from, in channel order. [`EffectRegistry::builtin`] holds
/// stir's own (far field, near field, thermal noise); [`EffectRegistry::register`] adds one.
#[derive(Clone, Default)]
pub struct EffectRegistry {
    kinds: Vec<Arc<dyn EffectKind>>,
}

impl EffectRegistry {
    /// A registry with no effect.
    pub fn empty() -> EffectRegistry {
        EffectRegistry::default()
    }

    /// Add `kind` after the others; a kind of the same name is replaced in its place.
    pub fn register(&mut self, kind: Arc<dyn EffectKind>) -> &mut EffectRegistry {
        match self.kinds.iter().position(|k| k.name() == kind.name()) {
            Some(i) => self.kinds[i] = kind,
            None => self.kinds.push(kind),
        }
        self
    }

    /// [`EffectRegistry::register`], by value.
    pub fn with(mut self, kind: Arc<dyn EffectKind>) -> EffectRegistry {
        self.register(kind);
        self
    }

    /// The registered kinds' names, in order.
    pub fn names(&self) -> Vec<&'static str> {
        self.kinds.iter().map(|k| k.name()).collect()
    }

    /// The effects `scene` turns on, in registry order (the order of their channels).
    pub fn configure(&self, scene: &Scene) -> Vec<Arc<dyn EffectSpec>> {
        self.kinds
            .iter()
            .filter_map(|k| k.configure(scene))
            .collect()
    }

    /// Every registered kind's counters, in registry order.
    pub fn counter_names(&self) -> Vec<&'static str> {
        self.kinds
            .iter()
            .flat_map(|k| k.counters().iter().copied())
            .collect()
    }
}

impl fmt::Debug for EffectRegistry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_tuple("EffectRegistry")
            .field(&self.names())
            .finish()
    }
}

/// What an effect that excludes close pairs hands on: the pairs a run's path passes within
/// `radius` of get nothing from it, and an effect that resolves that radius takes them over,
/// adding `far_scale · [A_k]` (the far field's closed form, `crate::kernel::far_field`) for
/// the pieces of such a run that pass farther than `radius` (a run folded by the box).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandOff {
    /// The exclusion radius (length).
    pub radius: f64,
    /// `κ/V` (length²): the factor of the closed form on the far pieces.
    pub far_scale: f64,
}

/// A configured effect: what the loops and the cost estimate need to know about it, and its
/// state for each realization.
pub trait EffectSpec: fmt::Debug + Send + Sync {
    /// The effect's name, as its kind's.
    fn name(&self) -> &'static str;

    /// Whether it moves tracers (an effect that only counts, say, does not).
    fn moves_tracers(&self) -> bool {
        true
    }

    /// Whether it acts through the swimmers' runs: the loops then draw the swimmers and keep
    /// every (swimmer, tracer) pair.
    fn uses_swimmers(&self) -> bool {
        false
    }

    /// Whether the flow it computes has the swimmers' bodies in it: tracers then start
    /// outside every body, and other effects' fields need not reach inside one.
    fn has_bodies(&self) -> bool {
        false
    }

    /// The pairs it excludes and hands on (see [`HandOff`]), if any.
    fn hand_off(&self) -> Option<HandOff> {
        None
    }

    /// The radius within which it resolves (run, tracer) pairs itself (length), if any: a
    /// [`HandOff`] at this radius is taken.
    fn resolves_within(&self) -> Option<f64> {
        None
    }

    /// Its share of the work of a run of shape `shape` (see [`crate::work`]).
    fn work(&self, shape: &MsdShape) -> WorkEstimate;

    /// Its state under the event loop for realization `r` of `plan`, where it is effect
    /// `index` (its channel).
    fn events(&self, plan: &Plan, index: usize, r: u64) -> Box<dyn Effect>;

    /// Its state under time stepping for realization `r` of `plan` (a periodic box), where it
    /// is effect `index`.
    fn stepping(&self, plan: &Plan, index: usize, r: u64) -> Box<dyn StepEffect>;
}

/// At a run end: the tracers an earlier effect found within `radius` of the run's path,
/// ascending (see [`HandOff`]).
#[derive(Debug, Clone, Copy)]
pub struct Candidates<'a> {
    /// The radius (length).
    pub radius: f64,
    /// The tracers, ascending.
    pub tracers: &'a [u32],
}

/// What the event loop shows an effect: the realization's plan, its swimmers (when any swimmer
/// effect is on) and its tracers.
pub struct World<'a> {
    /// The resolved scene.
    pub plan: &'a Plan,
    /// Swimmers: directions, run lengths and clocks; `None` without swimmer effects.
    pub population: Option<&'a Population>,
    /// Every (swimmer, tracer) pair's relative position at the swimmer's run start.
    pub pairs: Option<&'a Pairs>,
    /// Tracer positions and displacements.
    pub tracers: &'a Tracers,
    /// At a run end: what an earlier effect handed on (see [`HandOff`]).
    pub candidates: Option<Candidates<'a>>,
}

/// One effect's displacement of the tracers at an event or a tick.
pub enum Displacement<'a> {
    /// Nothing moves.
    None,
    /// Every tracer `i` moves by `scale · (dx[i], dy[i], dz[i])` (length); `scale` lets an
    /// effect keep its results in its own units (the far field's `κ/V`) so that the one
    /// multiplication happens in the loop's pass over the tracers.
    Dense {
        /// The three components, one entry per tracer.
        d: [&'a [f64]; 3],
        /// Factor turning `d` into lengths.
        scale: f64,
    },
    /// Only the listed tracers move: tracer `idx[m]` by `d[m]` (length).
    Sparse {
        /// Tracer indices.
        idx: &'a [u32],
        /// Their displacements (length).
        d: &'a [Vector3<f64>],
    },
}

/// Where an effect adds its share of the reported displacement at an output time (length):
/// the total and, with more than one effect, the effect's own channel.
pub struct Report<'a> {
    /// Every tracer's reported total displacement.
    pub total: [&'a mut [f64]; 3],
    /// The effect's own channel, when channels are kept.
    pub channel: Option<[&'a mut [f64]; 3]>,
}

/// One effect of the event loop, in one realization. Every method has a default that does
/// nothing, so an effect implements only the hooks it uses.
pub trait Effect: Send {
    /// Swimmer `j`'s current run (still in `world.population`) ends at `time`: how it moves
    /// the tracers.
    fn run_end(&mut self, _j: usize, _time: f64, _world: &World) -> Displacement<'_> {
        Displacement::None
    }

    /// The time of the effect's next clock tick (∞ without a clock).
    fn next_tick(&self) -> f64 {
        f64::INFINITY
    }

    /// The clock ticks at `time`: how the tracers move.
    fn tick(&mut self, _time: f64, _world: &World) -> Displacement<'_> {
        Displacement::None
    }

    /// At output time `t` (index `m`, `last` for the last one), add what the effect has done to
    /// the tracers but not yet applied (the runs in progress; the path since the last tick).
    fn report(&mut self, _m: usize, _t: f64, _last: bool, _world: &World, _out: Report) {}

    /// After [`Effect::run_end`]: the pairs it excluded and hands on (see [`HandOff`]).
    fn candidates(&self) -> Option<Candidates<'_>> {
        None
    }

    /// The effect's work counters, `(name, count)`, names as in its kind's list.
    fn counters(&self) -> Vec<(&'static str, u64)> {
        Vec::new()
    }
}

/// How an effect moves tracers under time stepping (`crate::timestep`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motion {
    /// A velocity field, integrated by the scheme (Heun's predictor and corrector).
    Velocity,
    /// An increment drawn once per step and added to both stages (additive noise).
    Increment,
}

/// The swimmers at one instant of a time step.
pub struct Stage<'a> {
    /// Directions and runs.
    pub population: &'a Population,
    /// Lab positions at the instant, wrapped into the cube.
    pub at: &'a [Vector3<f64>],
}

/// One effect under time stepping, in one realization (a periodic box; tracers move with the
/// velocity or increment of every effect, nothing is held fixed).
pub trait StepEffect: Send {
    /// How it moves the tracers.
    fn motion(&self) -> Motion;

    /// Whether it moves anything in this realization (steps are taken only when some effect
    /// does).
    fn moves(&self) -> bool {
        true
    }

    /// Swimmer `j` starts a run (direction and examined length in `pop`), its pairs `rel`
    /// (swimmer minus tracer, minimum image, at the run's start), with what an earlier effect
    /// handed on.
    fn run_start(
        &mut self,
        _j: usize,
        _pop: &Population,
        _rel: PairsOf,
        _handed: Option<Candidates>,
    ) {
    }

    /// After [`StepEffect::run_start`]: the pairs it excluded and hands on.
    fn candidates(&self) -> Option<Candidates<'_>> {
        None
    }

    /// [`Motion::Velocity`]: add every tracer's velocity (length/time) at positions `pos` at
    /// time `t` to `out`, the swimmers (when drawn) at `stage`.
    fn velocity(&mut self, _t: f64, _stage: Option<&Stage>, _pos: &Soa, _out: &mut Soa) {}

    /// [`Motion::Velocity`] through the swimmers: add `scale` times swimmer `j`'s field alone
    /// (at lab position `x`, along `k`, with the classes of its current run) at the tracers at
    /// `pos` to `out` (the pieces of a step with a run end inside).
    #[allow(clippy::too_many_arguments)]
    fn velocity_of(
        &mut self,
        _j: usize,
        _x: &Vector3<f64>,
        _k: &Vector3<f64>,
        _pos: &Soa,
        _scale: f64,
        _out: &mut Soa,
    ) {
    }

    /// [`Motion::Increment`]: this step's increment for a step of `h` (time), written to
    /// `out` (length); `false` when it adds nothing.
    fn increment(&mut self, _h: f64, _out: &mut Soa) -> bool {
        false
    }

    /// Whether it moves tracers out of where a step left them ([`StepEffect::constrain`]).
    fn constrains(&self) -> bool {
        false
    }

    /// After a step, with the swimmers at `stage`: move the tracers at `pos` that the step left
    /// where they cannot be (inside a body), adding the moves to `moved` (length, zeroed by
    /// the loop).
    fn constrain(&mut self, _stage: &Stage, _pos: &mut Soa, _moved: &mut Soa) {}

    /// The effect's work counters, `(name, count)`.
    fn counters(&self) -> Vec<(&'static str, u64)> {
        Vec::new()
    }
}
