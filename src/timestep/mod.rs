//! Time stepping (`[measure.msd] method = "timestep"`): the paper's kind of simulation, as a
//! baseline for the event engine. Only the time loop differs from the event loop
//! (`crate::engine::event_loop`): the same plan, random streams, population, domain, kernels,
//! observers and per-realization sums ([`crate::world`]).
//!
//! # The model
//! Every tracer moves with the superposed velocities of the effects ([`StepEffect`],
//! [`Motion::Velocity`]: the stresslet of every swimmer with `far_field`, the full squirmer
//! field for the pairs within `R_near` with `near_field`), plus their increments
//! ([`Motion::Increment`]: thermal noise with `thermal`). Nothing is held fixed. The swimmers are those of the
//! event engine, drawn identically: the same run starts, directions, run lengths and tumbles
//! for the same seed and realization (they do not feel the tracers), so the two methods differ
//! only in how the tracers move.
//!
//! # The scheme
//! Explicit second-order Runge–Kutta (Heun's method, the trapezoidal predictor–corrector), with
//! a fixed step `dt` (`[measure.msd.timestep] dt`): from `t₀` to `t₁ = t₀ + h`,
//! `x* = x + h v(x, t₀) + σ ξ`, `x₁ = x + (h/2)[v(x, t₀) + v(x*, t₁)] + σ ξ`, where the swimmers
//! are at their exact positions at `t₀` and `t₁`. Increments are additive (thermal noise:
//! `σ ξ`, `σ = √(2 D_T h)` times three standard normal deviates per tracer, the stochastic
//! Heun scheme). Steps lie on
//! the grid `n·dt`, cut at every output time so that each is reached exactly.
//!
//! A run end at `τ` inside a step changes one swimmer's field there. Its share of the step is
//! integrated by the trapezoid on each of its straight pieces, `[t₀, τ]` with the old run and
//! `[τ, t₁]` with the new one, at positions interpolated along the predictor,
//! `x(τ) = x + ((τ − t₀)/h)(x* − x)`: the stage terms at `t₀` and `t₁` are reweighted from `h/2`
//! to the pieces' halves, and the two terms at `τ` added (four passes of that swimmer over the
//! tracers, [`StepEffect::velocity_of`]; the new run's pairs are classified at `x(τ)`,
//! [`StepEffect::run_start`]). The step stays second order
//! (`tests/timestep.rs`: without the pieces the order drops to 1), at a cost of `4T` lanes per
//! run end instead of another `2NT` step. Local error `O(h³)`, global `O(dt²)` for the
//! deterministic part.
//!
//! # Streams
//! `rng::stream(seed, Purpose::Realization, r)` as in the event engine (tracers, then the
//! swimmers, then one tumble and one run per run end), and
//! `rng::stream(seed, Purpose::TimestepThermal, r)` for the noise (`crate::effects::thermal`).
//!
//! # Domain
//! Periodic boxes only (validation refuses the antipodal convention for this method: its
//! re-injection is about each tracer, so moving tracers have no common frame). Swimmers keep
//! lab positions wrapped into the cube; each pair acts through the minimum image.
//!
//! # Per effect
//! Each effect's share of a step (its velocity integrated by the scheme, or its increment) goes
//! to its channel; the total is their sum in channel order. After a step, effects with bodies
//! move the tracers left inside one ([`StepEffect::constrain`]); the move is that effect's.

use nalgebra::Vector3;

use crate::domain::Cube;
use crate::measure::{Counters, ObserverSet, RealizationSums, Snapshot};
use crate::rng::{stream, Purpose};
use crate::world::place::{draw_tracers, outside_bodies};
use crate::world::{
    soa, Candidates, EngineError, Motion, Plan, Population, Soa, Stage, StepEffect, TimeLoop,
};

mod heun;

/// Counters of time stepping only (with the event engine's, see `summary.csv`).
pub const COUNTERS: [&str; 1] = ["time_steps"];

/// Time stepping with step `dt` (time, > 0) ([`TimeLoop`]): `method = "timestep"`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timestep {
    /// The step (time).
    pub dt: f64,
}

impl TimeLoop for Timestep {
    fn check(&self, plan: &Plan) -> Result<(), EngineError> {
        if plan.periodic() {
            Ok(())
        } else {
            Err(EngineError::TimestepNeedsPeriodic)
        }
    }

    fn simulate(&self, plan: &Plan, r: u64, observers: &ObserverSet) -> RealizationSums {
        simulate(plan, self.dt, r, observers)
    }
}

/// One effect of the realization, with what the loop needs to know of it.
struct Part {
    step: Box<dyn StepEffect>,
    motion: Motion,
    /// It acts through the swimmers' runs.
    swimmer: bool,
    /// An effect after it resolves pairs itself, so what it hands on at a run start is kept.
    hands_on: bool,
    constrains: bool,
}

/// Simulate realization `r` of `plan` with time step `dt` (time, > 0), observed by
/// `observers`, and return its sums and counters, as the event loop does. `plan` must be
/// periodic ([`Timestep::check`]).
pub fn simulate(plan: &Plan, dt: f64, r: u64, observers: &ObserverSet) -> RealizationSums {
    let mut rng = stream(plan.seed, Purpose::Realization, r);
    let cube = Cube::new(plan.side);
    let nt = plan.tracers;
    let mut lab = draw_tracers(plan, &mut rng);
    let names = plan.effect_names();
    let t_final = plan.t_final();
    let drawn = plan
        .with_swimmers()
        .then(|| Population::draw(plan, &mut rng, t_final));
    if let (Some((_, swimmer_lab)), true) = (&drawn, plan.has_bodies()) {
        // As in the event engine: tracers are fluid particles, outside the bodies.
        outside_bodies(plan, r, swimmer_lab, &mut lab);
    }
    let mut pos: Soa = [
        lab.iter().map(|p| p.x).collect(),
        lab.iter().map(|p| p.y).collect(),
        lab.iter().map(|p| p.z).collect(),
    ];
    let mut st = Stepper::new(plan, r);
    let mut pop = drawn.map(|(pop, _)| pop);
    if let Some(pop) = &pop {
        for j in 0..pop.len() {
            st.run_start(j, pop, &pos);
        }
    }
    let moves = pop.is_some() || st.parts.iter().any(|p| !p.swimmer && p.step.moves());
    let mut counters = Counters::with_names(
        plan.counters
            .iter()
            .copied()
            .chain(["events"])
            .chain(COUNTERS),
    );
    let mut recording = observers.start(&names);
    let (mut t, mut n) = (0.0f64, 1u64);
    for (m, &t_out) in plan.times.iter().enumerate() {
        while moves && t < t_out {
            while (n as f64) * dt <= t {
                n += 1;
            }
            let t1 = ((n as f64) * dt).min(t_out);
            let inside = st.step(t, t1, &mut pos, pop.as_mut(), &mut rng);
            counters.add("events", inside);
            t = t1;
            if let Some(pop) = pop.as_mut() {
                while let Some(ev) = pop.pop_until(t) {
                    let j = ev.swimmer as usize;
                    pop.advance_position(j, cube);
                    pop.start_next_run(j, ev.time, t_final, plan, &mut rng);
                    st.run_start(j, pop, &pos);
                    counters.add("events", 1);
                }
            }
        }
        let views: Vec<(&'static str, [&[f64]; 3])> = names
            .iter()
            .zip(&st.channels)
            .map(|(n, [x, y, z])| (*n, [&x[..], &y[..], &z[..]]))
            .collect();
        recording.observe(&Snapshot {
            m,
            t: t_out,
            total: [&st.u[0], &st.u[1], &st.u[2]],
            channels: &views,
        });
    }
    for p in &st.parts {
        for (name, v) in p.step.counters() {
            counters.add(name, v);
        }
    }
    counters.add("time_steps", st.steps);
    recording.finish(r, nt as u64, counters)
}

/// The state a step updates, and its scratch.
struct Stepper<'a> {
    plan: &'a Plan,
    cube: Cube,
    parts: Vec<Part>,
    /// Unwrapped total displacement since `t = 0` (length).
    u: Soa,
    /// Per effect (with two or more effects), in channel order.
    channels: Vec<Soa>,
    /// Predicted positions `x*`.
    star: Soa,
    /// Per effect with a velocity: the velocity at `t₀` and at `t₁` (empty for the others).
    v1: Vec<Soa>,
    v2: Vec<Soa>,
    /// Per effect with an increment: this step's, and whether it has one.
    inc: Vec<Soa>,
    inc_on: Vec<bool>,
    /// Per swimmer effect with a velocity: the sub-interval corrections of this step.
    corr: Vec<Soa>,
    /// This step's displacement (length), and one effect's constraint moves.
    d: Soa,
    moved: Soa,
    /// Swimmer lab positions at the stage time (scratch).
    xs: Vec<Vector3<f64>>,
    /// The predictor's increment `h Σ v(x, t₀) + Σ increments` of this step.
    pred: Soa,
    /// Positions along the predictor at a run end inside the step (scratch).
    xt: Soa,
    /// One swimmer's pairs at its run start (scratch), and what an effect hands on.
    rel: Soa,
    handed: Vec<u32>,
    handed_radius: f64,
    /// The swimmers with a run end inside this step, and their current piece's start (time).
    seg: Vec<(usize, f64)>,
    /// The last output time.
    t_final: f64,
    steps: u64,
}

impl<'a> Stepper<'a> {
    fn new(plan: &'a Plan, r: u64) -> Stepper<'a> {
        let nt = plan.tracers;
        let specs = &plan.effects;
        let parts: Vec<Part> = specs
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let step = e.stepping(plan, i, r);
                Part {
                    motion: step.motion(),
                    constrains: step.constrains(),
                    swimmer: e.uses_swimmers(),
                    hands_on: specs[i + 1..].iter().any(|e| e.resolves_within().is_some()),
                    step,
                }
            })
            .collect();
        let per = |f: &dyn Fn(&Part) -> bool| -> Vec<Soa> {
            parts
                .iter()
                .map(|p| if f(p) { soa(nt) } else { soa(0) })
                .collect()
        };
        let velocity = |p: &Part| p.motion == Motion::Velocity;
        Stepper {
            plan,
            cube: Cube::new(plan.side),
            u: soa(nt),
            channels: (0..plan.channels()).map(|_| soa(nt)).collect(),
            star: soa(nt),
            v1: per(&velocity),
            v2: per(&velocity),
            inc: per(&|p| p.motion == Motion::Increment),
            inc_on: vec![false; parts.len()],
            corr: per(&|p| velocity(p) && p.swimmer),
            d: soa(nt),
            moved: soa(nt),
            xs: Vec::new(),
            pred: soa(nt),
            xt: soa(nt),
            rel: soa(nt),
            handed: Vec::new(),
            handed_radius: 0.0,
            seg: Vec::new(),
            t_final: plan.t_final(),
            steps: 0,
            parts,
        }
    }

    /// Swimmer `j` starts a run (its run start `pop.pos[j]`, direction and examined length in
    /// `pop`) with the tracers at `pos`: every swimmer effect classifies its pairs for the run,
    /// each handed what an earlier one excluded.
    fn run_start(&mut self, j: usize, pop: &Population, pos: &Soa) {
        let x = pop.pos[j];
        let c = self.cube;
        for a in 0..3 {
            for (r, y) in self.rel[a].iter_mut().zip(&pos[a]) {
                *r = c.near_sel(x[a] - y);
            }
        }
        let rel = [&self.rel[0][..], &self.rel[1][..], &self.rel[2][..]];
        let mut handed = false;
        for p in self.parts.iter_mut().filter(|p| p.swimmer) {
            let given = handed.then_some(Candidates {
                radius: self.handed_radius,
                tracers: &self.handed,
            });
            p.step.run_start(j, pop, rel, given);
            if p.hands_on {
                if let Some(c) = p.step.candidates() {
                    self.handed.clear();
                    self.handed.extend_from_slice(c.tracers);
                    self.handed_radius = c.radius;
                    handed = true;
                }
            }
        }
    }

    /// Swimmer positions at `t` (lab, wrapped): the run start plus `V (t − t_start) k`.
    fn swimmers_at(&mut self, pop: &Population, t: f64) {
        self.xs.clear();
        for j in 0..pop.len() {
            let x = swimmer_at(pop, j, t, self.plan.speed, self.cube);
            self.xs.push(x);
        }
    }

    /// `xt` = the positions at the fraction `theta` of the step along the predictor (the
    /// tracers at `pos`, moving by `pred` over the step), wrapped.
    fn interpolate(&mut self, pos: &Soa, theta: f64) {
        let c = self.cube;
        for ((xt, p), d) in self.xt.iter_mut().zip(pos).zip(&self.pred) {
            for ((x, p), d) in xt.iter_mut().zip(p).zip(d) {
                *x = c.wrap(p + theta * d);
            }
        }
    }

    /// Add `scale` times swimmer `j`'s field (its current run) at time `s`, at the tracers at
    /// `pos`, to the corrections.
    fn correct(&mut self, pop: &Population, j: usize, s: f64, at: At, scale: f64) {
        let x = match at {
            At::Xt => swimmer_at(pop, j, s, self.plan.speed, self.cube),
            At::Star => self.xs[j],
        };
        let pos = match at {
            At::Xt => &self.xt,
            At::Star => &self.star,
        };
        for (p, corr) in self.parts.iter_mut().zip(self.corr.iter_mut()) {
            if p.swimmer && p.motion == Motion::Velocity {
                p.step.velocity_of(j, &x, &pop.k[j], pos, scale, corr);
            }
        }
    }

    /// Every effect's velocity at time `t` (the swimmers, when drawn, at `xs`): at the tracers
    /// at `pos` into `v1`, or, with `pos = None`, at the predicted positions into `v2`.
    fn velocities(&mut self, t: f64, pop: Option<&Population>, pos: Option<&Soa>) {
        let stage = pop.map(|population| Stage {
            population,
            at: &self.xs,
        });
        let (pos, v) = match pos {
            Some(p) => (p, &mut self.v1),
            None => (&self.star, &mut self.v2),
        };
        for (p, v) in self.parts.iter_mut().zip(v.iter_mut()) {
            if p.motion == Motion::Velocity {
                for a in v.iter_mut() {
                    a.fill(0.0);
                }
                p.step.velocity(t, stage.as_ref(), pos, v);
            }
        }
    }
}

/// Where a correction is evaluated: at the positions along the predictor (`xt`, the swimmer
/// at its position at the correction's time), or at the predicted positions (`star`, the
/// swimmer at the end of the step, `xs`).
#[derive(Clone, Copy)]
enum At {
    Xt,
    Star,
}

/// Swimmer `j`'s lab position at `t` (wrapped), in its current run.
fn swimmer_at(pop: &Population, j: usize, t: f64, speed: f64, c: Cube) -> Vector3<f64> {
    let x = pop.pos[j] + pop.k[j] * (speed * (t - pop.t_start[j]));
    Vector3::new(c.wrap(x.x), c.wrap(x.y), c.wrap(x.z))
}
