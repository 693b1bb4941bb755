//! The far field (`effects.far_field`): each run's stresslet displacement of every tracer, held
//! at its run-start position (the paper's approximation, made exact in the bookkeeping).
//!
//! # The model
//! Run `ρ` of swimmer `j` displaces tracer `i` by `(κ/V)·run_effect(p_ij, k, s).delta`, where
//! `p_ij` is the swimmer's position relative to the tracer **at the start of the run** (the
//! loop's [`crate::world::Pairs`]) and the tracer is held there for the whole run. The
//! displacement (one kernel call or one fold, which also decides the exclusion) is computed
//! from `p_ij` and applied when the run ends. Displacements of different runs add. One run's
//! displacement is exactly the integrand of the fast estimator (a uniform start relative to a
//! fixed tracer, exclusion decided on the same path). Whether the whole realization is the
//! estimator's model depends on `[tracers] motion`: with `"fixed"` every run starts relative
//! to the tracer's initial position, as in the estimator, and the two agree for any density
//! (`tests/models.rs`); with `"advected"` (the default) the next run starts relative to the
//! moved tracer, which differs from it by an amount that grows with β (in the dense box of
//! `docs/models.md`, MSD about 0.5% apart at β = 0.2 and 2% at β = 2), and agrees with it only
//! as β → 0 or in dilute boxes.
//!
//! Two tempting shortcuts break that agreement, and were measured to (in a periodic box
//! `L = 100`, `N = 2000`, `λ = 5`, `ε = a`, where the fast estimator gives `D/D_bulk = 0.633`):
//! applying each split segment to the tracer as it goes, then evaluating the rest of the run
//! from the moved tracer, gave `0.756 ± 0.035`, because a run that passes near a tracer no
//! longer telescopes when the tracer jumps halfway through it; and evaluating a run against the
//! tracer's position at the run's end (moved meanwhile by other swimmers) decouples the
//! exclusion test from the displacement it gates.
//!
//! # Exclusion
//! Decided per run over the run's whole path inside the simulated interval: if the folded path
//! passes within `ε` of tracer `i`, the run contributes nothing to tracer `i`, neither at output
//! times nor at its end. The part of a run beyond the last output time is never simulated and
//! is not examined; the first run (already in progress at `t = 0`) is examined from `t = 0`;
//! an infinite run is examined over the whole simulated interval.
//!
//! # Output times
//! At an output time every run in progress contributes its partial displacement, from its
//! start to the swimmer's current point, to the reported positions only. Nothing is applied,
//! so later segments of the run are unaffected, and MSD(t) is exact within the model at every
//! output time.
//!
//! # Hand-off
//! The pairs a run excludes are handed on ([`HandOff`]): an effect that resolves the radius
//! `ε` (the near field, whose radius the scene makes the exclusion) takes them, and adds the
//! closed form for their pieces that pass farther than `ε`.
//!
//! # The pass
//! [`pass`] holds the vectorized pass over the tracers at one event, [`pieces`] the folds of
//! the runs that leave the cube; [`KernelPass`] exposes it for benches and tests. [`step`] is
//! the far field under time stepping.

pub(super) mod pass;
mod pieces;
pub mod step;
#[cfg(test)]
mod tests;

use std::sync::Arc;

pub use pass::KernelPass;
pub use step::{stresslet_stage, FarFieldStep};

use pass::{run_effects, Scratch};

use crate::domain::{Cube, Domain};
use crate::scene::{MsdMethod, Scene};
use crate::simd::{dispatch, Isa, Kernel, SimdPath};
use crate::swimmer::RunLaw;
use crate::work::{extra_pieces, MsdShape, WorkEstimate};
use crate::world::{
    Candidates, Displacement, Effect, EffectKind, EffectSpec, HandOff, Pairs, Plan, Population,
    Report, StepEffect, World,
};

/// Counter names, as written in `summary.csv`.
pub const COUNTERS: [&str; 3] = ["pair_evaluations", "excluded_passes", "splits"];

/// The kind: `effects.far_field` in the scene.
#[derive(Debug, Clone, Copy)]
pub struct FarFieldKind;

impl EffectKind for FarFieldKind {
    fn name(&self) -> &'static str {
        "far_field"
    }

    fn counters(&self) -> &'static [&'static str] {
        &COUNTERS
    }

    fn configure(&self, scene: &Scene) -> Option<Arc<dyn EffectSpec>> {
        let cfg = scene.effects.far_field?;
        Some(Arc::new(FarFieldSpec {
            cfg,
            kappa_over_v: scene.swimmer.kappa_over_v(),
        }))
    }
}

/// The far field with its settings.
#[derive(Debug, Clone, Copy)]
pub struct FarFieldSpec {
    /// The exclusion radius `ε`.
    pub cfg: crate::scene::FarField,
    /// `κ/V` (length²).
    pub kappa_over_v: f64,
}

impl EffectSpec for FarFieldSpec {
    fn name(&self) -> &'static str {
        "far_field"
    }

    fn uses_swimmers(&self) -> bool {
        true
    }

    fn hand_off(&self) -> Option<HandOff> {
        (self.cfg.exclusion > 0.0).then_some(HandOff {
            radius: self.cfg.exclusion,
            far_scale: self.kappa_over_v,
        })
    }

    /// Event loop: every run end evaluates its run on every tracer (`events × T`), every
    /// output time every run in progress (`R·N·T·K`), with their folded pieces. Time
    /// stepping: `R·(2·steps·N + 4·events)·T` stresslet lanes (two stages a step, four
    /// single-swimmer passes per run end inside a step) and a classification of every pair at
    /// each run start.
    fn work(&self, shape: &MsdShape) -> WorkEstimate {
        let (r, n, t) = (shape.realizations, shape.swimmers, shape.tracers);
        let mut w = WorkEstimate::default();
        if let MsdMethod::Timestep { .. } = shape.method {
            if t > 0.0 {
                w.step_lanes = 2.0 * shape.steps * n * t + 4.0 * shape.events * t;
            }
            w.pair_evaluations = (shape.events + r * n) * t;
            return w;
        }
        if !shape.with_swimmers() {
            return w;
        }
        let (k, domain, speed) = (shape.output_times(), &shape.domain, shape.speed);
        let (at_ends, split_extra) = match shape.run_law {
            // One run from t = 0: at output time t_m it is V t_m long.
            RunLaw::Infinite => {
                let extra: f64 = shape
                    .times
                    .iter()
                    .map(|&tm| extra_pieces(domain, speed * tm))
                    .sum();
                (0.0, r * n * t * extra)
            }
            // The run in progress at an output time is half a run long on average.
            law => (
                shape.events * t,
                r * n * t * k * extra_pieces(domain, 0.5 * law.mean()),
            ),
        };
        w.pair_evaluations = at_ends + r * n * t * k;
        // Straight swimmers end no run (at_ends = 0) and their mean run is infinite: 0, not
        // 0 × ∞.
        let ended = if at_ends > 0.0 {
            at_ends * extra_pieces(domain, shape.run_law.mean())
        } else {
            0.0
        };
        w.folded_pieces = ended + split_extra;
        w
    }

    fn events(&self, plan: &Plan, _index: usize, _r: u64) -> Box<dyn Effect> {
        Box::new(FarField::new(self.cfg, plan))
    }

    fn stepping(&self, plan: &Plan, index: usize, _r: u64) -> Box<dyn StepEffect> {
        Box::new(FarFieldStep::new(self.cfg, plan, index))
    }
}

/// The far-field effect of one realization.
pub struct FarField {
    /// `ε²`; 0 means nothing is ever excluded and no decision is made.
    eps_sq: f64,
    /// `κ/V` (length²): the pass's results are in these units.
    kv: f64,
    /// Weight per tracer for the run in progress being reported: 1, or 0 when excluded.
    mask: Vec<f64>,
    /// Per-pass scratch for the batch kernel.
    sc: Scratch,
    domain: Domain,
    cube: Cube,
    path: SimdPath,
    /// Tracer–run evaluations: one per (run, tracer) when the run ends (the same evaluation
    /// decides its exclusion), plus one per (run in progress, tracer it is not excluded from)
    /// at each output time.
    pair_evaluations: u64,
    /// (run, tracer) pairs excluded because the run passes within `ε` of the tracer: counted
    /// when the run ends, or at the last output time for the runs still in progress.
    excluded_passes: u64,
    /// Runs in progress evaluated at output times.
    splits: u64,
    /// `ε` (length).
    exclusion: f64,
}

impl FarField {
    /// The far field of `plan` with its settings `cfg`.
    pub fn new(cfg: crate::scene::FarField, plan: &Plan) -> FarField {
        FarField {
            eps_sq: cfg.exclusion * cfg.exclusion,
            kv: plan.kappa_over_v,
            mask: vec![1.0; plan.tracers],
            sc: Scratch::new(plan.tracers),
            domain: plan.domain,
            cube: Cube::new(plan.side),
            path: plan.simd,
            pair_evaluations: 0,
            excluded_passes: 0,
            splits: 0,
            exclusion: cfg.exclusion,
        }
    }

    /// Add every run in progress at `t` to `out` (see the module docs); `last`: `t` is the last
    /// output time, where the runs in progress are examined for the only time, so their
    /// exclusions are counted.
    #[inline(always)]
    fn report_body<I: Isa>(
        &mut self,
        t: f64,
        last: bool,
        plan: &Plan,
        pop: &Population,
        pairs: &Pairs,
        out: Report,
    ) {
        let nt = self.mask.len();
        let Report { total, mut channel } = out;
        let [vx, vy, vz] = total;
        let kv = self.kv;
        for j in 0..pop.len() {
            let s = (plan.speed * (t - pop.t_start[j])).min(pop.len[j]);
            let k = pop.k[j];
            let rel = pairs.of(j);
            // The exclusions are decided by the whole examined run; when the part in progress
            // is the whole of it (at the last output time), that one evaluation is the result.
            let exam = pop.exam[j];
            let whole = s == exam;
            let (domain, cube, eps_sq) = (&self.domain, self.cube, self.eps_sq);
            if whole {
                run_effects::<I, true>(domain, cube, rel, &mut self.sc, &k, exam, eps_sq);
            } else {
                run_effects::<I, false>(domain, cube, rel, &mut self.sc, &k, exam, eps_sq);
            }
            if last {
                self.excluded_passes += self.sc.excluded.len() as u64;
            }
            // Also skips a NaN length (never produced; kept out of the sums regardless).
            if s.is_nan() || s <= 0.0 {
                continue;
            }
            self.splits += 1;
            self.pair_evaluations += (nt - self.sc.excluded.len()) as u64;
            if !whole {
                for &i in &self.sc.excluded {
                    self.mask[i as usize] = 0.0;
                }
                // The part in progress, as the event would evaluate a run of length `s` (its
                // own exclusions, a subset of the whole run's, are then covered by the mask).
                run_effects::<I, true>(domain, cube, rel, &mut self.sc, &k, s, eps_sq);
            }
            let sc = &self.sc;
            let d = [&sc.dx[..nt], &sc.dy[..nt], &sc.dz[..nt]];
            let mask = (!whole).then_some(&self.mask[..nt]);
            add_scaled([&mut *vx, &mut *vy, &mut *vz], d, kv, mask);
            if let Some([cx, cy, cz]) = channel.as_mut() {
                add_scaled([&mut **cx, &mut **cy, &mut **cz], d, kv, mask);
            }
            if !whole {
                self.mask.fill(1.0);
            }
        }
    }
}

/// `v += d · kv` per tracer, or `v += d · (mask · kv)` with a mask (the same arithmetic as
/// the engine has always used, so reported positions keep their bits).
#[inline(always)]
fn add_scaled(v: [&mut [f64]; 3], d: [&[f64]; 3], kv: f64, mask: Option<&[f64]>) {
    let nt = d[0].len();
    let [vx, vy, vz] = v;
    let (vx, vy, vz) = (&mut vx[..nt], &mut vy[..nt], &mut vz[..nt]);
    let (dx, dy, dz) = (&d[0][..nt], &d[1][..nt], &d[2][..nt]);
    match mask {
        None => {
            for i in 0..nt {
                vx[i] += dx[i] * kv;
                vy[i] += dy[i] * kv;
                vz[i] += dz[i] * kv;
            }
        }
        Some(mask) => {
            let mask = &mask[..nt];
            for i in 0..nt {
                let w = mask[i] * kv;
                vx[i] += dx[i] * w;
                vy[i] += dy[i] * w;
                vz[i] += dz[i] * w;
            }
        }
    }
}

impl Effect for FarField {
    fn run_end(&mut self, j: usize, _time: f64, world: &World) -> Displacement<'_> {
        let (Some(pop), Some(pairs)) = (world.population, world.pairs) else {
            return Displacement::None;
        };
        struct Op<'a> {
            ff: &'a mut FarField,
            rel: [&'a [f64]; 3],
            k: &'a nalgebra::Vector3<f64>,
            s: f64,
        }
        impl Kernel for Op<'_> {
            type Out = ();
            #[inline(always)]
            fn run<I: Isa>(self) {
                let ff = self.ff;
                run_effects::<I, true>(
                    &ff.domain, ff.cube, self.rel, &mut ff.sc, self.k, self.s, ff.eps_sq,
                );
            }
        }
        let path = self.path;
        dispatch(
            path,
            Op {
                ff: self,
                rel: pairs.of(j),
                k: &pop.k[j],
                s: pop.len[j],
            },
        );
        let nt = self.mask.len();
        self.pair_evaluations += nt as u64;
        self.excluded_passes += self.sc.excluded.len() as u64;
        Displacement::Dense {
            d: [&self.sc.dx[..nt], &self.sc.dy[..nt], &self.sc.dz[..nt]],
            scale: self.kv,
        }
    }

    fn report(&mut self, _m: usize, t: f64, last: bool, world: &World, out: Report) {
        let (Some(pop), Some(pairs)) = (world.population, world.pairs) else {
            return;
        };
        struct Op<'a> {
            ff: &'a mut FarField,
            t: f64,
            last: bool,
            plan: &'a Plan,
            pop: &'a Population,
            pairs: &'a Pairs,
            out: Report<'a>,
        }
        impl Kernel for Op<'_> {
            type Out = ();
            #[inline(always)]
            fn run<I: Isa>(self) {
                self.ff
                    .report_body::<I>(self.t, self.last, self.plan, self.pop, self.pairs, self.out);
            }
        }
        let path = self.path;
        dispatch(
            path,
            Op {
                ff: self,
                t,
                last,
                plan: world.plan,
                pop,
                pairs,
                out,
            },
        );
    }

    fn candidates(&self) -> Option<Candidates<'_>> {
        Some(Candidates {
            radius: self.exclusion,
            tracers: &self.sc.excluded,
        })
    }

    fn counters(&self) -> Vec<(&'static str, u64)> {
        vec![
            (COUNTERS[0], self.pair_evaluations),
            (COUNTERS[1], self.excluded_passes),
            (COUNTERS[2], self.splits),
        ]
    }
}
