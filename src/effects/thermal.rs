//! Thermal noise (`effects.thermal = { diffusivity = D_T, step = h }`): independent Brownian
//! motion of every tracer.
//!
//! # A clock of its own
//! The tracers take Brownian steps at the times `h, 2h, 3h, …` of a fixed clock, independent of
//! the output grid and of the swimmers' events: each step is `√(2 D_T h)` times three standard
//! normal deviates per tracer, applied as any effect's displacement (so in a periodic box the
//! far field sees the moved tracer at the next run start). Between steps a tracer is held,
//! as the far field holds it during a run. The default step is the mean run time `λ̄/V`
//! (with infinite runs, the box crossing time `L/V`), capped by the simulated duration:
//! finer steps would resolve what the fixed-tracer far field cannot see.
//!
//! # Output times: the Brownian bridge
//! At an output time `t` between two steps `t_a < t < t_b` the reported thermal displacement is
//! the Brownian path at `t`: a sample of the bridge between the last step and the next one,
//! whose increment is drawn one step ahead. Given the path at `t_a` (a step, or the previous
//! output time in the same interval) and at `t_b`, each axis is normal with mean
//! `w_a + (t − t_a)/(t_b − t_a) (w_b − w_a)` and variance `2 D_T (t − t_a)(t_b − t)/(t_b − t_a)`.
//! The bridge draws come from their own stream, so the dynamics (the steps, and everything
//! they touch) are the same whatever the output grid; two grids give the same path at their
//! common times in distribution, and MSD(t) = `6 D_T t` exactly for free diffusion.
//!
//! Streams: `rng::stream(seed, Purpose::Thermal, r)` for the steps and
//! `rng::stream(seed, Purpose::ThermalBridge, r)` for the bridge, so switching thermal noise on
//! or off changes no swimmer draw.
//!
//! # Time stepping
//! Additive noise ([`Motion::Increment`]): each step of `h` adds `√(2 D_T h)` times three
//! standard normal deviates per tracer to both stages of the scheme (the stochastic Heun
//! scheme), drawn from `rng::stream(seed, Purpose::TimestepThermal, r)`.

use std::sync::Arc;

use rand_distr::StandardNormal;

use crate::rng::{stream, Purpose, Stream};
use crate::scene::{MsdMethod, Scene};
use crate::work::{MsdShape, WorkEstimate};
use crate::world::{
    Displacement, Effect, EffectKind, EffectSpec, Motion, Plan, Report, Soa, StepEffect, World,
};
use rand::RngExt;

/// Counter names, as written in `summary.csv`.
pub const COUNTERS: [&str; 2] = ["thermal_increments", "thermal_bridges"];

/// The kind: `effects.thermal` in the scene.
#[derive(Debug, Clone, Copy)]
pub struct ThermalKind;

impl EffectKind for ThermalKind {
    fn name(&self) -> &'static str {
        "thermal"
    }

    fn counters(&self) -> &'static [&'static str] {
        &COUNTERS
    }

    fn configure(&self, scene: &Scene) -> Option<Arc<dyn EffectSpec>> {
        let cfg = scene.effects.thermal?;
        Some(Arc::new(ThermalSpec { cfg }))
    }
}

/// Thermal noise with its settings.
#[derive(Debug, Clone, Copy)]
pub struct ThermalSpec {
    /// `D_T` and the step.
    pub cfg: crate::scene::Thermal,
}

impl EffectSpec for ThermalSpec {
    fn name(&self) -> &'static str {
        "thermal"
    }

    /// Event loop: one increment per tracer and step of its clock; time stepping: one per
    /// tracer and time step.
    fn work(&self, shape: &MsdShape) -> WorkEstimate {
        let (r, t, t_last) = (shape.realizations, shape.tracers, shape.t_last());
        let thermal_increments = match shape.method {
            MsdMethod::Timestep { .. } => shape.steps * t,
            MsdMethod::Events => {
                let tau = shape.run_law.mean() / shape.speed;
                let h = self
                    .cfg
                    .step
                    .unwrap_or(if tau.is_finite() {
                        tau
                    } else {
                        shape.side / shape.speed
                    })
                    .min(t_last);
                if h > 0.0 {
                    r * t * (t_last / h).ceil()
                } else {
                    0.0
                }
            }
        };
        WorkEstimate {
            thermal_increments,
            ..WorkEstimate::default()
        }
    }

    fn events(&self, plan: &Plan, _index: usize, r: u64) -> Box<dyn Effect> {
        Box::new(Thermal::new(self.cfg, plan, r))
    }

    fn stepping(&self, plan: &Plan, _index: usize, r: u64) -> Box<dyn StepEffect> {
        Box::new(ThermalStep {
            diffusivity: self.cfg.diffusivity,
            tracers: plan.tracers,
            rng: stream(plan.seed, Purpose::TimestepThermal, r),
            increments: 0,
        })
    }
}

/// The thermal effect of one realization.
pub struct Thermal {
    /// `D_T` (length²/time).
    diffusivity: f64,
    /// Step `h` of the clock (time).
    step: f64,
    /// The clock's next tick (time); ∞ past the last output time.
    next: f64,
    /// The last tick (time).
    last: f64,
    /// The last output time (time): no tick after it.
    t_final: f64,
    /// The increment each tracer takes at the next tick, `[x, y, z]` (length), drawn one step
    /// ahead for the bridge.
    ahead: [Vec<f64>; 3],
    /// The increment being applied (returned by [`Effect::tick`]).
    now: [Vec<f64>; 3],
    /// The bridge's last point: time and each tracer's path there relative to the last tick.
    bridge_t: f64,
    bridge_w: [Vec<f64>; 3],
    steps: Stream,
    bridge: Stream,
    increments: u64,
    bridges: u64,
}

impl Thermal {
    /// Thermal noise of `plan` with settings `cfg`, for realization `r`.
    pub fn new(cfg: crate::scene::Thermal, plan: &Plan, r: u64) -> Thermal {
        let nt = plan.tracers;
        let t_final = plan.times.last().copied().unwrap_or(0.0);
        let step = cfg.step.unwrap_or_else(|| default_step(plan)).min(t_final);
        let zeros = || [vec![0.0; nt], vec![0.0; nt], vec![0.0; nt]];
        let mut th = Thermal {
            diffusivity: cfg.diffusivity,
            step,
            next: if step > 0.0 && nt > 0 {
                step
            } else {
                f64::INFINITY
            },
            last: 0.0,
            t_final,
            ahead: zeros(),
            now: zeros(),
            bridge_t: 0.0,
            bridge_w: zeros(),
            steps: stream(plan.seed, Purpose::Thermal, r),
            bridge: stream(plan.seed, Purpose::ThermalBridge, r),
            increments: 0,
            bridges: 0,
        };
        if th.next.is_finite() {
            th.draw_ahead();
        }
        th
    }

    /// Draw the next tick's increments, tracer by tracer (x, y, z).
    fn draw_ahead(&mut self) {
        let sigma = (2.0 * self.diffusivity * self.step).sqrt();
        let [ax, ay, az] = &mut self.ahead;
        for i in 0..ax.len() {
            ax[i] = sigma * self.steps.sample::<f64, _>(StandardNormal);
            ay[i] = sigma * self.steps.sample::<f64, _>(StandardNormal);
            az[i] = sigma * self.steps.sample::<f64, _>(StandardNormal);
        }
    }
}

/// The default step: the mean run time `λ̄/V`, or `L/V` for infinite runs.
pub fn default_step(plan: &Plan) -> f64 {
    let tau = plan.run_law.mean() / plan.speed;
    if tau.is_finite() && tau > 0.0 {
        tau
    } else {
        plan.side / plan.speed
    }
}

impl Effect for Thermal {
    fn next_tick(&self) -> f64 {
        self.next
    }

    fn tick(&mut self, time: f64, _world: &World) -> Displacement<'_> {
        std::mem::swap(&mut self.now, &mut self.ahead);
        self.increments += self.now[0].len() as u64;
        self.last = time;
        self.bridge_t = time;
        for w in &mut self.bridge_w {
            w.fill(0.0);
        }
        // The clock's times are multiples of the step (no accumulated rounding).
        let n = (time / self.step).round() + 1.0;
        let next = n * self.step;
        self.next = if next <= self.t_final {
            next
        } else {
            f64::INFINITY
        };
        if self.next.is_finite() {
            self.draw_ahead();
        }
        let [x, y, z] = &self.now;
        Displacement::Dense {
            d: [x, y, z],
            scale: 1.0,
        }
    }

    fn report(&mut self, _m: usize, t: f64, _last: bool, _world: &World, out: Report) {
        if t <= self.last || t.is_nan() || self.diffusivity == 0.0 {
            // At a tick (or before the first output time moved anything): nothing pending.
            return;
        }
        let t_b = if self.next.is_finite() {
            self.next
        } else {
            // Past the last tick: free diffusion from it (no tick ahead to bridge to).
            f64::INFINITY
        };
        let (t_a, d) = (self.bridge_t, self.diffusivity);
        let (frac, var) = if t_b.is_finite() {
            let span = t_b - t_a;
            ((t - t_a) / span, 2.0 * d * (t - t_a) * (t_b - t) / span)
        } else {
            (0.0, 2.0 * d * (t - t_a))
        };
        let sd = var.max(0.0).sqrt();
        let Report { total, mut channel } = out;
        for c in 0..3 {
            let w = &mut self.bridge_w[c];
            let ahead = &self.ahead[c];
            for i in 0..w.len() {
                let target = if t_b.is_finite() { ahead[i] } else { w[i] };
                let g: f64 = self.bridge.sample(StandardNormal);
                w[i] += frac * (target - w[i]) + sd * g;
                total[c][i] += w[i];
                if let Some(ch) = channel.as_mut() {
                    ch[c][i] += w[i];
                }
            }
        }
        self.bridge_t = t;
        self.bridges += self.bridge_w[0].len() as u64;
    }

    fn counters(&self) -> Vec<(&'static str, u64)> {
        vec![(COUNTERS[0], self.increments), (COUNTERS[1], self.bridges)]
    }
}

/// Thermal noise under time stepping, in one realization.
pub struct ThermalStep {
    diffusivity: f64,
    tracers: usize,
    rng: Stream,
    increments: u64,
}

impl StepEffect for ThermalStep {
    fn motion(&self) -> Motion {
        Motion::Increment
    }

    fn moves(&self) -> bool {
        self.diffusivity > 0.0 && self.tracers > 0
    }

    fn increment(&mut self, h: f64, out: &mut Soa) -> bool {
        if !self.moves() {
            return false;
        }
        let s = (2.0 * self.diffusivity * h).sqrt();
        for i in 0..self.tracers {
            for c in out.iter_mut() {
                c[i] = s * self.rng.sample::<f64, _>(StandardNormal);
            }
        }
        self.increments += self.tracers as u64;
        true
    }

    fn counters(&self) -> Vec<(&'static str, u64)> {
        vec![(COUNTERS[0], self.increments)]
    }
}
