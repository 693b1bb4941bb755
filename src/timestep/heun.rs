//! The stages of one Heun step (the scheme of the module docs of [`super`]): the predictor,
//! the pieces of the runs that end inside the step, the corrector and the bodies' constraint.

use super::{At, Stepper};
use crate::rng::Stream;
use crate::world::{Motion, Population, Soa, Stage};

impl Stepper<'_> {
    /// One Heun step from `t0` to `t1` (module docs), with the run ends strictly inside it
    /// (drawing from `rng`); returns how many there were.
    pub(super) fn step(
        &mut self,
        t0: f64,
        t1: f64,
        pos: &mut Soa,
        mut pop: Option<&mut Population>,
        rng: &mut Stream,
    ) -> u64 {
        let h = t1 - t0;
        if h <= 0.0 {
            return 0;
        }
        self.steps += 1;
        for (e, p) in self.parts.iter_mut().enumerate() {
            if p.motion == Motion::Increment {
                self.inc_on[e] = p.step.increment(h, &mut self.inc[e]);
            }
        }
        let moving = self
            .parts
            .iter()
            .any(|p| p.motion == Motion::Velocity && (!p.swimmer || pop.is_some()));
        if !moving {
            self.apply(pos, h, false);
            return 0;
        }
        if let Some(pop) = pop.as_deref() {
            self.swimmers_at(pop, t0);
        }
        self.velocities(t0, pop.as_deref(), Some(pos));
        self.predict(pos, h);
        let events = match pop.as_deref_mut() {
            Some(p) => self.run_ends_inside(t0, t1, pos, p, rng),
            None => 0,
        };
        if let Some(pop) = pop.as_deref() {
            self.swimmers_at(pop, t1);
        }
        self.velocities(t1, pop.as_deref(), None);
        if let Some(pop) = pop.as_deref() {
            self.last_pieces(t0, t1, pos, pop);
        }
        self.apply(pos, h, events > 0);
        if let Some(pop) = pop.as_deref() {
            self.constrain(pos, pop);
        }
        events
    }

    /// `pred = h Σ v(x, t₀) + Σ increments` (the sums in channel order) and `x* = x + pred`,
    /// wrapped.
    fn predict(&mut self, pos: &Soa, h: f64) {
        let mut first = true;
        for (e, p) in self.parts.iter().enumerate() {
            if p.motion != Motion::Velocity {
                continue;
            }
            for (pr, v) in self.pred.iter_mut().zip(&self.v1[e]) {
                if first {
                    pr.copy_from_slice(v);
                } else {
                    for (d, x) in pr.iter_mut().zip(v) {
                        *d += x;
                    }
                }
            }
            first = false;
        }
        for pr in self.pred.iter_mut() {
            for d in pr.iter_mut() {
                *d = if first { 0.0 } else { h * *d };
            }
        }
        for (e, p) in self.parts.iter().enumerate() {
            if p.motion == Motion::Increment && self.inc_on[e] {
                for (pr, x) in self.pred.iter_mut().zip(&self.inc[e]) {
                    for (d, x) in pr.iter_mut().zip(x) {
                        *d += x;
                    }
                }
            }
        }
        let c = self.cube;
        for ((st, p), d) in self.star.iter_mut().zip(pos).zip(&self.pred) {
            for ((st, p), d) in st.iter_mut().zip(p).zip(d) {
                *st = c.wrap(p + d);
            }
        }
    }

    /// Run ends inside the step: each swimmer's share is integrated by the trapezoid on each
    /// of its straight pieces, at the predictor's positions (module docs). Returns how many.
    fn run_ends_inside(
        &mut self,
        t0: f64,
        t1: f64,
        pos: &Soa,
        pop: &mut Population,
        rng: &mut Stream,
    ) -> u64 {
        let h = t1 - t0;
        self.seg.clear();
        let mut events = 0;
        while pop.next_time() < t1 {
            let Some(ev) = pop.pop_until(t1) else { break };
            let (j, tau) = (ev.swimmer as usize, ev.time.max(t0));
            if events == 0 {
                for cc in self.corr.iter_mut() {
                    for a in cc.iter_mut() {
                        a.fill(0.0);
                    }
                }
            }
            events += 1;
            let start = self.seg.iter().position(|e| e.0 == j);
            let s_prev = start.map_or(t0, |m| self.seg[m].1);
            if start.is_none() {
                // The start term is in the stage at t0 with weight h/2, not (τ − t0)/2.
                self.interpolate(pos, 0.0);
                self.correct(pop, j, t0, At::Xt, 0.5 * (tau - t0) - 0.5 * h);
            } else {
                self.interpolate(pos, (s_prev - t0) / h);
                self.correct(pop, j, s_prev, At::Xt, 0.5 * (tau - s_prev));
            }
            self.interpolate(pos, (tau - t0) / h);
            self.correct(pop, j, tau, At::Xt, 0.5 * (tau - s_prev));
            pop.advance_position(j, self.cube);
            pop.start_next_run(j, ev.time, self.t_final, self.plan, rng);
            let xt = std::mem::take(&mut self.xt);
            self.run_start(j, pop, &xt);
            self.xt = xt;
            match start {
                Some(m) => self.seg[m].1 = tau,
                None => self.seg.push((j, tau)),
            }
        }
        events
    }

    /// The last piece of every run that ended inside the step: its end term is in the stage
    /// at `t1` with weight `h/2`, not `(t1 − s)/2`, and its start term at `s` is new.
    fn last_pieces(&mut self, t0: f64, t1: f64, pos: &Soa, pop: &Population) {
        let h = t1 - t0;
        let seg = std::mem::take(&mut self.seg);
        for &(j, s_prev) in &seg {
            self.correct(pop, j, t1, At::Star, 0.5 * (t1 - s_prev) - 0.5 * h);
            self.interpolate(pos, (s_prev - t0) / h);
            self.correct(pop, j, s_prev, At::Xt, 0.5 * (t1 - s_prev));
        }
        self.seg = seg;
    }

    /// The step's displacement: each effect's share (`h/2 (v(x, t₀) + v(x*, t₁))`, with the
    /// corrections when a run ended inside, or its increment) to its channel, their sum in
    /// channel order to the total and the positions.
    fn apply(&mut self, pos: &mut Soa, h: f64, corrected: bool) {
        let half = 0.5 * h;
        let mut first = true;
        for (e, p) in self.parts.iter().enumerate() {
            let active = match p.motion {
                Motion::Velocity => !self.v1[e][0].is_empty(),
                Motion::Increment => self.inc_on[e],
            };
            if !active {
                continue;
            }
            let ch = self.channels.get_mut(e);
            match p.motion {
                Motion::Velocity => {
                    let (v1, v2) = (&self.v1[e], &self.v2[e]);
                    let corr = (corrected && p.swimmer).then(|| &self.corr[e]);
                    add_part(first, &mut self.d, ch, |a, i| {
                        let d = half * (v1[a][i] + v2[a][i]);
                        match corr {
                            Some(c) => d + c[a][i],
                            None => d,
                        }
                    });
                }
                Motion::Increment => {
                    let inc = &self.inc[e];
                    add_part(first, &mut self.d, ch, |a, i| inc[a][i]);
                }
            }
            first = false;
        }
        if first {
            return;
        }
        let c = self.cube;
        for ((u, p), d) in self.u.iter_mut().zip(pos.iter_mut()).zip(&self.d) {
            for ((u, p), d) in u.iter_mut().zip(p.iter_mut()).zip(d) {
                *u += d;
                *p = c.wrap(*p + d);
            }
        }
    }

    /// After the step, the swimmers at `xs`: the effects with bodies move the tracers left
    /// inside one; the moves are theirs.
    fn constrain(&mut self, pos: &mut Soa, pop: &Population) {
        let nt = pos[0].len();
        for (e, p) in self.parts.iter_mut().enumerate() {
            if !p.constrains {
                continue;
            }
            for a in self.moved.iter_mut() {
                a.fill(0.0);
            }
            let stage = Stage {
                population: pop,
                at: &self.xs,
            };
            p.step.constrain(&stage, pos, &mut self.moved);
            for a in 0..3 {
                for i in 0..nt {
                    let d = self.moved[a][i];
                    if d != 0.0 {
                        self.u[a][i] += d;
                        if let Some(ch) = self.channels.get_mut(e) {
                            ch[a][i] += d;
                        }
                    }
                }
            }
        }
    }
}

/// One effect's share of a step, `part(axis, tracer)` (length): into the step's displacement
/// `d` (`first`: the first share, else added) and into the effect's channel `ch`.
#[inline(always)]
fn add_part(first: bool, d: &mut Soa, ch: Option<&mut Soa>, part: impl Fn(usize, usize) -> f64) {
    match ch {
        Some(ch) => {
            for (a, (d, ch)) in d.iter_mut().zip(ch.iter_mut()).enumerate() {
                for (i, (d, ch)) in d.iter_mut().zip(ch.iter_mut()).enumerate() {
                    let x = part(a, i);
                    *d = if first { x } else { *d + x };
                    *ch += x;
                }
            }
        }
        None => {
            for (a, d) in d.iter_mut().enumerate() {
                for (i, d) in d.iter_mut().enumerate() {
                    let x = part(a, i);
                    *d = if first { x } else { *d + x };
                }
            }
        }
    }
}
