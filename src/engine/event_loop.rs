//! One realization: the event loop.
//!
//! Time advances from one event to the next, not by time steps. The events are the swimmers'
//! run ends (the [`Population`]'s queue) and the effects' clock ticks, processed in time order
//! (a tick before a run end at the same instant; run ends at the same instant by swimmer index),
//! up to each output time in turn:
//! - **run end** of swimmer `j`: every swimmer effect returns its displacement of the tracers
//!   by the run that ends, the loop applies it ([`Tracers::apply`]), stores the pairs of the
//!   next run ([`Pairs::restart`]), and the swimmer tumbles and draws its next run;
//! - **tick** of an effect's clock (thermal steps): the effect's displacement is applied;
//! - **output time**: each effect adds what it has done but not yet applied (runs in progress,
//!   the Brownian path since the last step) to the reported displacement, and every observer
//!   records the snapshot.
//!
//! The realization draws from `rng::stream(seed, Purpose::Realization, r)`: tracers uniform in
//! the box, then the swimmers ([`Population::draw`]), then one tumble and one run length per
//! event. Effects with their own randomness have their own streams.

use crate::domain::Cube;
use crate::measure::{Counters, ObserverSet, RealizationSums, Snapshot};
use crate::rng::{stream, Purpose, Stream};
use crate::world::place::{draw_tracers, outside_bodies};
use crate::world::{Candidates, Effect, Pairs, Plan, Population, Report, TimeLoop, Tracers, World};

/// The event loop ([`TimeLoop`]): `method = "events"`.
#[derive(Debug, Clone, Copy, Default)]
pub struct EventLoop;

impl TimeLoop for EventLoop {
    fn simulate(&self, plan: &Plan, r: u64, observers: &ObserverSet) -> RealizationSums {
        simulate(plan, r, observers)
    }
}

/// The swimmers and their pairs, when any swimmer effect is on.
struct Swimmers {
    pop: Population,
    pairs: Pairs,
    /// The candidates one effect hands the next at a run end (scratch).
    candidates: Vec<u32>,
    /// Their radius (length).
    radius: f64,
}

/// The effects of one realization, with what the loop needs to know of each.
struct Effects {
    list: Vec<Box<dyn Effect>>,
    /// Per effect: whether it acts through the swimmers' runs.
    swimmer: Vec<bool>,
    /// Per effect: whether an effect after it resolves pairs itself, so that what it hands on
    /// at a run end is kept for them.
    hands_on: Vec<bool>,
}

impl Effects {
    fn new(plan: &Plan, r: u64) -> Effects {
        let specs = &plan.effects;
        Effects {
            list: specs
                .iter()
                .enumerate()
                .map(|(i, e)| e.events(plan, i, r))
                .collect(),
            swimmer: specs.iter().map(|e| e.uses_swimmers()).collect(),
            hands_on: (0..specs.len())
                .map(|i| specs[i + 1..].iter().any(|e| e.resolves_within().is_some()))
                .collect(),
        }
    }
}

/// Simulate realization `r` of `plan`, observed by `observers`, and return its sums and
/// counters.
pub fn simulate(plan: &Plan, r: u64, observers: &ObserverSet) -> RealizationSums {
    let mut rng = stream(plan.seed, Purpose::Realization, r);
    let cube = Cube::new(plan.side);
    let nt = plan.tracers;
    let periodic = plan.periodic();
    let fixed = plan.fixed_tracers();
    let mut lab = draw_tracers(plan, &mut rng);
    let mut effects = Effects::new(plan, r);
    let names = plan.effect_names();
    let channels = plan.channels();
    let t_final = plan.t_final();
    let mut sw = plan.with_swimmers().then(|| {
        let (pop, swimmer_lab) = Population::draw(plan, &mut rng, t_final);
        if plan.has_bodies() {
            outside_bodies(plan, r, &swimmer_lab, &mut lab);
        }
        let pairs = Pairs::new(&swimmer_lab, &lab, periodic, fixed, cube, plan.simd);
        Swimmers {
            pop,
            pairs,
            candidates: Vec::new(),
            radius: 0.0,
        }
    });
    let mut tracers = Tracers::new(&lab, periodic, fixed, cube, channels, plan.simd);
    let mut counters = Counters::with_names(plan.counters.iter().copied().chain(["events"]));
    let mut recording = observers.start(&names);
    let mut rep = ReportBuffers::new(nt, channels);
    for (m, &t_out) in plan.times.iter().enumerate() {
        advance(
            plan,
            t_out,
            t_final,
            &mut effects,
            &mut sw,
            &mut tracers,
            &mut rng,
            &mut counters,
        );
        let last = m + 1 == plan.times.len();
        rep.report(plan, m, t_out, last, &mut effects.list, &sw, &tracers);
        let views: Vec<(&'static str, [&[f64]; 3])> = names
            .iter()
            .zip(&rep.channels)
            .map(|(n, [x, y, z])| (*n, [&x[..], &y[..], &z[..]]))
            .collect();
        recording.observe(&Snapshot {
            m,
            t: t_out,
            total: [&rep.total[0], &rep.total[1], &rep.total[2]],
            channels: &views,
        });
    }
    for e in &effects.list {
        for (name, v) in e.counters() {
            counters.add(name, v);
        }
    }
    recording.finish(r, nt as u64, counters)
}

/// Process every run end and tick at or before `t`, in time order.
#[allow(clippy::too_many_arguments)]
fn advance(
    plan: &Plan,
    t: f64,
    t_final: f64,
    effects: &mut Effects,
    sw: &mut Option<Swimmers>,
    tracers: &mut Tracers,
    rng: &mut Stream,
    counters: &mut Counters,
) {
    loop {
        // An interrupted run abandons its realizations in flight (their sums are discarded).
        if crate::interrupt::requested() {
            return;
        }
        let t_run = sw.as_ref().map_or(f64::INFINITY, |s| s.pop.next_time());
        let (tick_at, tick_of) = effects
            .list
            .iter()
            .enumerate()
            .map(|(i, e)| (e.next_tick(), i))
            .fold(
                (f64::INFINITY, usize::MAX),
                |a, b| if b.0 < a.0 { b } else { a },
            );
        if tick_at <= t && tick_at <= t_run {
            let e = &mut effects.list[tick_of];
            let world = world(plan, sw, tracers);
            let d = e.tick(tick_at, &world);
            tracers.apply(d, tick_of);
            continue;
        }
        let Some(s) = sw.as_mut() else { return };
        let Some(ev) = s.pop.pop_until(t) else { return };
        end_run(
            plan,
            ev.swimmer as usize,
            ev.time,
            t_final,
            effects,
            s,
            tracers,
            rng,
        );
        counters.add("events", 1);
    }
}

/// Swimmer `j`'s run ends at `time`: the effects' displacements, the next run's pairs, the
/// tumble and the next run.
#[allow(clippy::too_many_arguments)]
fn end_run(
    plan: &Plan,
    j: usize,
    time: f64,
    t_final: f64,
    effects: &mut Effects,
    s: &mut Swimmers,
    tracers: &mut Tracers,
    rng: &mut Stream,
) {
    let mut handed = false;
    for (e_idx, e) in effects.list.iter_mut().enumerate() {
        if !effects.swimmer[e_idx] {
            continue;
        }
        let world = World {
            plan,
            population: Some(&s.pop),
            pairs: Some(&s.pairs),
            tracers,
            candidates: handed.then_some(Candidates {
                radius: s.radius,
                tracers: &s.candidates,
            }),
        };
        let d = e.run_end(j, time, &world);
        tracers.apply(d, e_idx);
        if effects.hands_on[e_idx] {
            if let Some(c) = e.candidates() {
                s.candidates.clear();
                s.candidates.extend_from_slice(c.tracers);
                s.radius = c.radius;
                handed = true;
            }
        }
    }
    if plan.periodic() {
        s.pop.advance_position(j, Cube::new(plan.side));
    }
    s.pairs.restart(j, &s.pop, tracers, &plan.domain);
    s.pop.start_next_run(j, time, t_final, plan, rng);
}

fn world<'a>(plan: &'a Plan, sw: &'a Option<Swimmers>, tracers: &'a Tracers) -> World<'a> {
    World {
        plan,
        population: sw.as_ref().map(|s| &s.pop),
        pairs: sw.as_ref().map(|s| &s.pairs),
        tracers,
        candidates: None,
    }
}

/// The reported displacement at an output time: the tracers' applied displacement plus what
/// each effect adds, total and per channel (scratch reused between output times).
struct ReportBuffers {
    total: [Vec<f64>; 3],
    channels: Vec<[Vec<f64>; 3]>,
}

impl ReportBuffers {
    fn new(nt: usize, channels: usize) -> ReportBuffers {
        let z = || [vec![0.0; nt], vec![0.0; nt], vec![0.0; nt]];
        ReportBuffers {
            total: z(),
            channels: (0..channels).map(|_| z()).collect(),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn report(
        &mut self,
        plan: &Plan,
        m: usize,
        t: f64,
        last: bool,
        effects: &mut [Box<dyn Effect>],
        sw: &Option<Swimmers>,
        tracers: &Tracers,
    ) {
        self.total[0].copy_from_slice(&tracers.ux);
        self.total[1].copy_from_slice(&tracers.uy);
        self.total[2].copy_from_slice(&tracers.uz);
        for (c, u) in self.channels.iter_mut().zip(&tracers.channels) {
            for a in 0..3 {
                c[a].copy_from_slice(&u[a]);
            }
        }
        let world = world(plan, sw, tracers);
        for (e_idx, e) in effects.iter_mut().enumerate() {
            let [tx, ty, tz] = &mut self.total;
            let channel = self
                .channels
                .get_mut(e_idx)
                .map(|[x, y, z]| [&mut x[..], &mut y[..], &mut z[..]]);
            e.report(
                m,
                t,
                last,
                &world,
                Report {
                    total: [&mut tx[..], &mut ty[..], &mut tz[..]],
                    channel,
                },
            );
        }
    }
}
