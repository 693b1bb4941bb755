//! The near field (`effects.near_field = { radius = R_near, tolerance = TOL }`): close passes
//! integrated in the full squirmer field, with the tracer moving.
//!
//! # Which pairs
//! A (run, tracer) pair is *near* when the run's folded path (its whole examined length, as for
//! the far field's exclusion) passes within `R_near` of the tracer. Every other pair keeps the
//! far field's closed form, and with the far field on it hands the near field exactly the pairs
//! it excludes (its exclusion radius is `R_near`), so each pair is counted once.
//!
//! # How a near pair moves
//! The run is folded into its pieces, relative to the tracer held at its run-start position
//! (the pairs of [`crate::world::Pairs`]). The pieces are taken in order, each from the
//! tracer's current position (its start minus what the earlier pieces moved the tracer):
//! - a piece that passes within `R_near` is integrated in the full two-mode squirmer field with
//!   the tracer moving ([`moving_tracer_displacement`]): the body, the higher modes,
//!   entrainment, trapping in the closed streamlines (`|β| > 3/4`);
//! - the other pieces of a long run that wraps (periodic, or the chords of the antipodal
//!   convention) take the far field's closed form `(κ/V)[A_k]` when an effect hands the pairs
//!   within `R_near` on with it ([`crate::world::HandOff`]: the far field), and nothing
//!   otherwise.
//!
//! # The seam
//! At the seam, a pair just outside `R_near` takes the stresslet of a fixed tracer, a pair just
//! inside the full field of a moving one. The difference is the squirmer's higher modes,
//! `(a³/2)[r/r³] − (B2 a⁴/6V)[(k − 3(k·r̂)r̂)/r³]`, of order `a³/R_near²` at a run end within
//! `R_near`, plus the tracer's own motion, of order `(κ/V)²/R_near³`; the README's table of `D`
//! against `R_near` measures what it does to `D`.
//!
//! # Finding the near pairs
//! With the far field on, its classification already visits every pair and knows each closest
//! approach: the exclusions it hands on are the near pairs, at no cost. Otherwise a vectorized
//! proximity pass over the tracers (the far field's classification, [`Proximity`]) finds them,
//! or, when no other effect moves tracers in a periodic box with many tracers, a k-d tree
//! ([`TracerTree`]). The runs in progress at output times are found by the pass.
//!
//! # Time stepping
//! [`step`]: the full squirmer field on the pairs within `R_near` of each run, and the bodies
//! kept out of the tracers.
//!
//! # Bodies
//! Tracers start uniform in the box, so a tracer can start inside a swimmer's body, and other
//! effects (the far field's kicks, thermal steps) can move one into a body between runs. When
//! a near run starts with the tracer inside the body, the integrator moves it radially onto the
//! surface and counts a `body_contacts`; the move is part of the displacement. During a run the
//! integrator never lets the tracer enter the body.

pub mod step;

use std::sync::Arc;

use nalgebra::Vector3;

use super::proximity::{Proximity, TracerTree};
use crate::domain::{segment_min_dist_sq, Domain, Piece};
use crate::kernel::far_field::run_displacement;
use crate::kernel::near_field::{moving_tracer_displacement, off_surface};
use crate::kernel::squirmer::Squirmer;
use crate::scene::{MsdMethod, Scene};
use crate::swimmer::RunLaw;
use crate::work::{MsdShape, WorkEstimate};
use crate::world::{
    Displacement, Effect, EffectKind, EffectSpec, Pairs, Plan, Population, Report, StepEffect,
    Tracers, World,
};

pub use step::NearFieldStep;

/// Counter names, as written in `summary.csv`.
pub const COUNTERS: [&str; 6] = [
    // (run, tracer) pairs integrated at run ends (the runs in progress at output times are
    // integrated too, and their steps counted, but not counted here).
    "near_pairs",
    "integrator_steps",
    "trapped_runs",
    "body_contacts",
    // The trapped rides of whole runs (at run ends; `trapped_runs` also counts the runs in
    // progress integrated at output times) and their Σ |Δ|², in units of 10⁻³ length²
    // (rounded; counters are integers): the share of the MSD that a few rides carry
    // (`crate::measure::msd`'s rare-event note).
    "rides",
    "ride_sq_milli",
];

/// Tracers from which the k-d tree search replaces the pass over all pairs (when it is
/// valid: periodic box, no other effect moving tracers).
pub const TREE_MIN_TRACERS: usize = 512;

/// The kind: `effects.near_field` in the scene.
#[derive(Debug, Clone, Copy)]
pub struct NearFieldKind;

impl EffectKind for NearFieldKind {
    fn name(&self) -> &'static str {
        "near_field"
    }

    fn counters(&self) -> &'static [&'static str] {
        &COUNTERS
    }

    fn configure(&self, scene: &Scene) -> Option<Arc<dyn EffectSpec>> {
        let cfg = scene.effects.near_field?;
        Some(Arc::new(NearFieldSpec { cfg }))
    }
}

/// The near field with its settings.
#[derive(Debug, Clone, Copy)]
pub struct NearFieldSpec {
    /// `R_near` and the integrator's tolerance.
    pub cfg: crate::scene::NearField,
}

impl EffectSpec for NearFieldSpec {
    fn name(&self) -> &'static str {
        "near_field"
    }

    fn uses_swimmers(&self) -> bool {
        true
    }

    fn has_bodies(&self) -> bool {
        true
    }

    fn resolves_within(&self) -> Option<f64> {
        Some(self.cfg.radius)
    }

    /// A pair is near for a run of length `s` with probability `(π R² s + 4π R³/3)/L³` (the
    /// volume within `R_near` of the path, at most the box). Event loop: every near pair of a
    /// run end and of a run in progress at an output time (half a run on average) is
    /// integrated ([`NEAR_PAIR_UNITS`](crate::work::NEAR_PAIR_UNITS)); without a hand-off at
    /// `R_near` the pairs are found by a pass over the tracers, counted as the far field's
    /// pair evaluations (an upper bound: the tree search is cheaper). Time stepping: two
    /// squirmer evaluations per near pair and step, [`step::SQUIRMER_LANES`] lanes each, and
    /// the classification at each run start without a hand-off.
    fn work(&self, shape: &MsdShape) -> WorkEstimate {
        let mut w = WorkEstimate::default();
        if !shape.with_swimmers() {
            return w;
        }
        let (r, n, t, k) = (
            shape.realizations,
            shape.swimmers,
            shape.tracers,
            shape.output_times(),
        );
        let radius = self.cfg.radius;
        let volume = shape.side.powi(3);
        let near = |s: f64| {
            let v = std::f64::consts::PI * radius * radius * s
                + 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
            (v / volume).min(1.0)
        };
        let run = match shape.run_law {
            RunLaw::Infinite => shape.speed * shape.t_last(),
            law => law.mean().min(shape.speed * shape.t_last()),
        };
        let handed = shape.hand_offs.contains(&radius);
        match shape.method {
            MsdMethod::Events => {
                w.near_pairs = t * (shape.events * near(run) + r * n * k * near(0.5 * run));
                if !handed {
                    let at_ends = match shape.run_law {
                        RunLaw::Infinite => 0.0,
                        _ => shape.events * t,
                    };
                    w.pair_evaluations = at_ends + r * n * t * k;
                }
            }
            MsdMethod::Timestep { .. } => {
                let evaluations = 2.0 * shape.steps * n * t * near(run);
                w.step_lanes = evaluations * step::SQUIRMER_LANES;
                if !handed {
                    w.pair_evaluations = (shape.events + r * n) * t;
                }
            }
        }
        w
    }

    fn events(&self, plan: &Plan, index: usize, _r: u64) -> Box<dyn Effect> {
        Box::new(NearField::new(self.cfg, plan, index))
    }

    fn stepping(&self, plan: &Plan, _index: usize, _r: u64) -> Box<dyn StepEffect> {
        Box::new(NearFieldStep::new(self.cfg, plan))
    }
}

/// Whether the tree search pays for `tracers` tracers: from [`TREE_MIN_TRACERS`] on, unless the
/// environment variable `STIR_NEAR_SEARCH` says `tree` or `pass` (for tests and benches; both
/// searches give the same pairs, so the same bits).
fn search_by_tree(tracers: usize) -> bool {
    match std::env::var("STIR_NEAR_SEARCH").as_deref() {
        Ok("tree") => true,
        Ok("pass") => false,
        _ => tracers >= TREE_MIN_TRACERS,
    }
}

/// The near-field effect of one realization.
pub struct NearField {
    sq: Squirmer,
    /// `R_near` (length) and `R_near²` (length²).
    radius: f64,
    r2: f64,
    tol: f64,
    /// `κ/V` when an effect hands the near pairs on with the far field's closed form for
    /// their other pieces (see the module docs), else `None`.
    far_kv: Option<f64>,
    domain: Domain,
    speed: f64,
    prox: Proximity,
    /// The k-d tree search, when it is valid and pays (see [`NearField::new`]).
    tree: Option<TracerTree>,
    use_tree: bool,
    /// `M`: the sum of the magnitudes of every displacement this effect applied (length), and
    /// its value at the tree's build and at each swimmer's run start: a tracer's run-start
    /// position is within `|M_build − M_start|` of its position in the tree.
    m_total: f64,
    m_build: f64,
    m_start: Vec<f64>,
    /// `motion = "fixed"`: the tracers' frame positions never move, so the tree never goes
    /// stale and `M` stays 0.
    fixed: bool,
    /// Scratch: one pair's pieces.
    pieces: Vec<Piece>,
    /// The displacement of the last run end, sparse.
    idx: Vec<u32>,
    d: Vec<Vector3<f64>>,
    near_pairs: u64,
    steps: u64,
    trapped: u64,
    contacts: u64,
    rides: u64,
    ride_sq_milli: u64,
    /// Whether the pairs integrated now are runs in progress at an output time.
    reporting: bool,
}

impl NearField {
    /// The near field of `plan` with settings `cfg`, where it is effect `index`.
    pub fn new(cfg: crate::scene::NearField, plan: &Plan, index: usize) -> NearField {
        NearField {
            sq: Squirmer::new(&plan.swimmer),
            radius: cfg.radius,
            r2: cfg.radius * cfg.radius,
            tol: cfg.tolerance,
            far_kv: plan.hand_off_at(cfg.radius).map(|h| h.far_scale),
            domain: plan.domain,
            speed: plan.speed,
            prox: Proximity::new(plan.domain, plan.side, plan.tracers, plan.simd),
            tree: None,
            // The tree needs one lab frame (periodic) and tracers that only this effect moves
            // (fixed tracers: none moves the positions in the tree); it pays from
            // `TREE_MIN_TRACERS` on (`benches/near_field.rs`, proximity group).
            use_tree: plan.periodic()
                && (plan.fixed_tracers() || !plan.others_move_tracers(index))
                && search_by_tree(plan.tracers),
            m_total: 0.0,
            m_build: 0.0,
            m_start: vec![0.0; plan.swimmers],
            fixed: plan.fixed_tracers(),
            pieces: Vec::new(),
            idx: Vec::new(),
            d: Vec::new(),
            near_pairs: 0,
            steps: 0,
            trapped: 0,
            contacts: 0,
            rides: 0,
            ride_sq_milli: 0,
            reporting: false,
        }
    }

    /// The displacement of the tracer by the run from `p` (swimmer relative to the tracer at
    /// the run's start) along `k` over the length `s` (see the module docs).
    fn pair(&mut self, p: &Vector3<f64>, k: &Vector3<f64>, s: f64) -> Vector3<f64> {
        self.pieces.clear();
        let pieces = &mut self.pieces;
        self.domain.fold_run(p, k, s, |pc| pieces.push(*pc));
        let mut moved = Vector3::zeros();
        for pc in &self.pieces {
            let start = pc.start - moved;
            if segment_min_dist_sq(&pc.start, k, pc.length) < self.r2 {
                let (start, lift) = off_surface(&start, k, self.sq.radius);
                if lift != Vector3::zeros() {
                    self.contacts += 1;
                    moved += lift;
                }
                let r = moving_tracer_displacement(&self.sq, &start, k, pc.length, self.tol);
                self.steps += r.steps;
                self.trapped += u64::from(r.trapped);
                if r.trapped && !self.reporting {
                    let sq = (r.delta.norm_squared() * 1e3).round();
                    self.rides += 1;
                    self.ride_sq_milli = self.ride_sq_milli.saturating_add(sq as u64);
                }
                self.contacts += r.body_contacts;
                moved += r.delta;
            } else if let Some(kv) = self.far_kv {
                moved += run_displacement(&start, k, pc.length) * kv;
            }
        }
        moved
    }

    /// Every near pair of swimmer `j`'s run over the length `s` (its whole examined path
    /// `exam` decides which pairs are near), displacements into `idx`, `d`.
    fn run_pairs(&mut self, pop: &Population, pairs: &Pairs, j: usize, s: f64, exam: f64) {
        let rel = pairs.of(j);
        let k = pop.k[j];
        self.idx.clear();
        self.idx
            .extend_from_slice(self.prox.within(rel, &k, exam, self.r2));
        self.d.clear();
        for m in 0..self.idx.len() {
            let i = self.idx[m] as usize;
            let p = Vector3::new(rel[0][i], rel[1][i], rel[2][i]);
            let d = self.pair(&p, &k, s);
            self.d.push(d);
        }
    }
}

impl NearField {
    /// [`NearField::run_pairs`] through the k-d tree: candidates from the tree, decided exactly
    /// from their pairs.
    fn tree_pairs(&mut self, tr: &Tracers, pop: &Population, pairs: &Pairs, j: usize, s: f64) {
        let r = self.r2.sqrt();
        if self.tree.is_none() {
            let side = 2.0 * self.domain.half();
            self.tree = Some(TracerTree::new(&tr.x, &tr.y, &tr.z, side));
            self.m_build = self.m_total;
        }
        let Some(tree) = self.tree.as_mut() else {
            return;
        };
        // Rebuild when the positions in the tree may be off by more than `R` (the skin).
        if self.m_total - self.m_build > r {
            tree.rebuild(&tr.x, &tr.y, &tr.z);
            self.m_build = self.m_total;
        }
        let reach = r + (self.m_build - self.m_start[j]).abs();
        let k = pop.k[j];
        let mut cand = std::mem::take(&mut self.idx);
        tree.near_path(&self.domain, &pop.pos[j], &k, s, reach, &mut cand);
        cand.sort_unstable();
        let rel = pairs.of(j);
        self.idx.clear();
        self.d.clear();
        for &i in &cand {
            let p = Vector3::new(rel[0][i as usize], rel[1][i as usize], rel[2][i as usize]);
            if self.domain.run_min_dist_sq(&p, &k, s) < self.r2 {
                self.idx.push(i);
                let d = self.pair(&p, &k, s);
                self.d.push(d);
            }
        }
    }
}

impl Effect for NearField {
    fn run_end(&mut self, j: usize, _time: f64, world: &World) -> Displacement<'_> {
        let (Some(pop), Some(pairs)) = (world.population, world.pairs) else {
            return Displacement::None;
        };
        let (k, s) = (pop.k[j], pop.len[j]);
        match world.candidates {
            Some(c) if c.radius == self.radius => {
                self.idx.clear();
                self.idx.extend_from_slice(c.tracers);
                self.d.clear();
                let rel = pairs.of(j);
                for m in 0..self.idx.len() {
                    let i = self.idx[m] as usize;
                    let p = Vector3::new(rel[0][i], rel[1][i], rel[2][i]);
                    let d = self.pair(&p, &k, s);
                    self.d.push(d);
                }
            }
            _ if self.use_tree => self.tree_pairs(world.tracers, pop, pairs, j, s),
            _ => self.run_pairs(pop, pairs, j, s, s),
        }
        self.near_pairs += self.idx.len() as u64;
        if self.use_tree && !self.fixed {
            self.m_total += self.d.iter().map(|d| d.norm()).sum::<f64>();
            self.m_start[j] = self.m_total;
        }
        Displacement::Sparse {
            idx: &self.idx,
            d: &self.d,
        }
    }

    fn report(&mut self, _m: usize, t: f64, _last: bool, world: &World, out: Report) {
        let (Some(pop), Some(pairs)) = (world.population, world.pairs) else {
            return;
        };
        let Report { total, mut channel } = out;
        for j in 0..pop.len() {
            let s = (self.speed * (t - pop.t_start[j])).min(pop.len[j]);
            if s.is_nan() || s <= 0.0 {
                continue;
            }
            self.reporting = true;
            self.run_pairs(pop, pairs, j, s, pop.exam[j]);
            self.reporting = false;
            for (&i, d) in self.idx.iter().zip(&self.d) {
                let i = i as usize;
                for c in 0..3 {
                    total[c][i] += d[c];
                    if let Some(ch) = channel.as_mut() {
                        ch[c][i] += d[c];
                    }
                }
            }
        }
    }

    fn counters(&self) -> Vec<(&'static str, u64)> {
        vec![
            (COUNTERS[0], self.near_pairs),
            (COUNTERS[1], self.steps),
            (COUNTERS[2], self.trapped),
            (COUNTERS[3], self.contacts),
            (COUNTERS[4], self.rides),
            (COUNTERS[5], self.ride_sq_milli),
        ]
    }
}
