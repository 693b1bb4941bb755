//! An effect defined here, outside the crate, and registered through the public API: a uniform
//! drift of every tracer. It runs under both time loops, has its own channel in the MSD (where
//! it must be exactly `|u|² t²`), its counter in `summary.csv`, and its share in the cost
//! estimate.
//!
//! Its settings are built in code (the scene's TOML schema is fixed): the kind carries them and
//! turns the effect on for every scene run with its registry.

use std::sync::Arc;

use stir::engine::{run_msd_with, MsdResult};
use stir::measure::msd::MsdSums;
use stir::scene::{parse_str, Scene};
use stir::work::{MsdShape, WorkEstimate};
use stir::world::{
    Displacement, Effect, EffectKind, EffectRegistry, EffectSpec, Motion, Plan, Report, Soa,
    StepEffect, World,
};

/// Drift velocity (length/time) and the event loop's clock step (time).
#[derive(Debug, Clone, Copy)]
struct Drift {
    u: [f64; 3],
    step: f64,
}

const COUNTERS: [&str; 1] = ["drift_ticks"];

/// Work units the effect states per tracer and tick.
const UNITS_PER_TICK: f64 = 3.0;

impl EffectKind for Drift {
    fn name(&self) -> &'static str {
        "drift"
    }
    fn counters(&self) -> &'static [&'static str] {
        &COUNTERS
    }
    fn configure(&self, _scene: &Scene) -> Option<Arc<dyn EffectSpec>> {
        Some(Arc::new(*self))
    }
}

impl EffectSpec for Drift {
    fn name(&self) -> &'static str {
        "drift"
    }
    fn work(&self, shape: &MsdShape) -> WorkEstimate {
        WorkEstimate {
            effect_units: shape.realizations
                * shape.tracers
                * (shape.t_last() / self.step).ceil()
                * UNITS_PER_TICK,
            ..WorkEstimate::default()
        }
    }
    fn events(&self, plan: &Plan, _index: usize, _r: u64) -> Box<dyn Effect> {
        let nt = plan.tracers;
        Box::new(DriftClock {
            drift: *self,
            last: 0.0,
            next: self.step,
            t_final: plan.t_final(),
            d: [vec![0.0; nt], vec![0.0; nt], vec![0.0; nt]],
            ticks: 0,
        })
    }
    fn stepping(&self, _plan: &Plan, _index: usize, _r: u64) -> Box<dyn StepEffect> {
        Box::new(DriftField(self.u))
    }
}

/// The drift under the event loop: a clock that moves every tracer by `u·step` at each tick.
struct DriftClock {
    drift: Drift,
    last: f64,
    next: f64,
    t_final: f64,
    d: [Vec<f64>; 3],
    ticks: u64,
}

impl Effect for DriftClock {
    fn next_tick(&self) -> f64 {
        if self.next <= self.t_final {
            self.next
        } else {
            f64::INFINITY
        }
    }
    fn tick(&mut self, time: f64, _world: &World) -> Displacement<'_> {
        let h = time - self.last;
        for (c, u) in self.d.iter_mut().zip(self.drift.u) {
            c.fill(u * h);
        }
        self.last = time;
        self.ticks += 1;
        self.next = (self.ticks + 1) as f64 * self.drift.step;
        let [x, y, z] = &self.d;
        Displacement::Dense {
            d: [x, y, z],
            scale: 1.0,
        }
    }
    fn report(&mut self, _m: usize, t: f64, _last: bool, _world: &World, out: Report) {
        let h = t - self.last;
        let Report { total, mut channel } = out;
        for (c, u) in self.drift.u.iter().enumerate() {
            for i in 0..total[c].len() {
                total[c][i] += u * h;
                if let Some(ch) = channel.as_mut() {
                    ch[c][i] += u * h;
                }
            }
        }
    }
    fn counters(&self) -> Vec<(&'static str, u64)> {
        vec![(COUNTERS[0], self.ticks)]
    }
}

/// The drift under time stepping: a uniform velocity field.
struct DriftField([f64; 3]);

impl StepEffect for DriftField {
    fn motion(&self) -> Motion {
        Motion::Velocity
    }
    fn velocity(
        &mut self,
        _t: f64,
        _stage: Option<&stir::world::Stage>,
        _pos: &Soa,
        out: &mut Soa,
    ) {
        for (c, u) in out.iter_mut().zip(self.0) {
            for v in c.iter_mut() {
                *v += u;
            }
        }
    }
}

const DRIFT: Drift = Drift {
    u: [0.03, -0.04, 0.12],
    step: 2.5,
};

fn registry() -> EffectRegistry {
    EffectRegistry::builtin().with(Arc::new(DRIFT))
}

fn scene(method: &str) -> Scene {
    let text = format!(
        "version = 1\nname = \"drift\"\n[swimmer]\nbeta = 1.0\nrun = {{ law = \"fixed\", length = 10.0 }}\n\
         [domain]\nbc = \"periodic\"\nbox = 40.0\n[suspension]\nswimmers = 20\n[tracers]\ncount = 30\n\
         [effects]\nfar_field = {{ exclusion = 1.0 }}\n[measure.msd]\nduration = 40.0\nrealizations = 4\n\
         times = [0.0, 1.0, 7.5, 13.0, 40.0]\nfit = [7.5, 40.0]\n{method}\n"
    );
    parse_str(&text, "drift.toml").unwrap()
}

/// The drift channel is `|u|² t²` at every output time (to rounding), the channels are the
/// registry's with the drift last, and the drift's counter and fit are reported.
fn check_channels(r: &MsdResult, ticks: bool, what: &str) {
    assert_eq!(r.channels, vec!["far_field", "drift"], "{what}");
    assert_eq!(r.meta.effects, vec!["far_field", "drift"], "{what}");
    let u2: f64 = DRIFT.u.iter().map(|u| u * u).sum();
    let drift = r
        .channel_pairs()
        .iter()
        .position(|(e, f)| e == "drift" && f == "drift")
        .unwrap();
    for p in &r.points {
        let exact = u2 * p.t * p.t;
        let got = p.cross[drift].0;
        assert!(
            (got - exact).abs() <= 1e-12 * exact,
            "{what}: MSD_drift({}) = {got} vs {exact}",
            p.t
        );
        // The total splits into the channels and their cross term.
        let sum = p.cross[0].0 + p.cross[2].0 + 2.0 * p.cross[1].0;
        assert!(
            (p.msd - sum).abs() <= 1e-12 * p.msd,
            "{what}: {} vs {sum}",
            p.msd
        );
    }
    // The far field's channel is the swimmers' stirring: nonzero, and far below the drift's
    // ballistic t² at the end.
    let last = r.points.last().unwrap();
    assert!(last.cross[0].0 > 0.0 && last.cross[0].0 < 0.1 * last.cross[drift].0);
    assert!(r
        .effect_fits
        .iter()
        .any(|(n, f)| n == "drift" && f.is_some()));
    let header = String::from_utf8(r.msd_csv().unwrap()).unwrap();
    assert!(header
        .lines()
        .next()
        .unwrap()
        .contains("msd_drift,msd_drift_stderr"));
    let summary = String::from_utf8(r.summary_csv().unwrap()).unwrap();
    assert!(summary.contains("drift_ticks") && summary.contains("d_drift,d_drift_stderr"));
    // 16 ticks of 2.5 up to t = 40, in each of 4 realizations; none under time stepping.
    let expected = if ticks { 4 * 16 } else { 0 };
    assert_eq!(r.counters.get("drift_ticks"), expected, "{what}");
    for s in &r.per_realization {
        let sums = s.get::<MsdSums>().unwrap();
        assert_eq!(sums.channels, vec!["far_field", "drift"]);
    }
}

#[test]
fn an_effect_defined_outside_the_crate_runs_under_both_loops() {
    let reg = registry();
    let events = run_msd_with(&scene(""), &reg, 3, 0, true).unwrap();
    check_channels(&events, true, "events");
    let ts = "method = \"timestep\"\ntimestep = { dt = 0.1 }";
    let stepping = run_msd_with(&scene(ts), &reg, 3, 0, true).unwrap();
    check_channels(&stepping, false, "timestep");
    assert!(stepping.counters.get("time_steps") > 0);
    // The same swimmers drive both loops.
    assert_eq!(
        events.counters.get("events"),
        stepping.counters.get("events")
    );
    // Without the registration the effect does not exist.
    let plain = stir::engine::run_msd(&scene(""), 3, 0, true).unwrap();
    assert!(plain.channels.is_empty());
    assert_eq!(plain.counters.0.get("drift_ticks"), None);
}

#[test]
fn an_effect_defined_outside_the_crate_has_its_share_of_the_cost() {
    let reg = registry();
    for method in ["", "method = \"timestep\"\ntimestep = { dt = 0.1 }"] {
        let s = scene(method);
        let with = stir::cost::estimate_msd_with(&s, &reg);
        let without = stir::cost::estimate_msd(&s);
        // 4 realizations × 30 tracers × 16 ticks.
        let share = 4.0 * 30.0 * 16.0 * UNITS_PER_TICK;
        assert_eq!(with.effect_units, share, "{method:?}");
        assert_eq!(without.effect_units, 0.0);
        assert!(
            (with.units() - without.units() - share).abs() <= 1e-9 * with.units(),
            "{method:?}: {} vs {}",
            with.units(),
            without.units()
        );
        assert!(with.describe().contains("units of other effects"));
        // Its channel's memory is counted: three channel pairs instead of none.
        assert!(with.memory_bytes > without.memory_bytes);
        let scene_total = stir::cost::estimate_scene_with(&s, &reg);
        assert_eq!(scene_total.effect_units, share);
    }
}
