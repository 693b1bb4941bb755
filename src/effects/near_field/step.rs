//! The near field under time stepping: a pair within `R_near` of a run (classified once per
//! run at its start, as the event engine classifies it: the run's folded path over its examined
//! length from the tracer's position then) feels the full two-mode squirmer field
//! ([`Squirmer::velocity`]) for the whole run; every other pair is left to the far field.
//!
//! A near pair's tracer found inside the body after a step is moved radially just off its
//! surface ([`StepEffect::constrain`], counted as `body_contacts`; the move is part of its
//! displacement, as in the event engine's integrator).

use nalgebra::Vector3;

use crate::domain::{Cube, Domain};
use crate::effects::proximity::Proximity;
use crate::kernel::near_field::SURFACE_LIFT;
use crate::kernel::squirmer::Squirmer;
use crate::world::frames::PairsOf;
use crate::world::{Candidates, Motion, Plan, Population, Soa, Stage, StepEffect};

/// Stresslet lanes of time stepping that one squirmer-field evaluation costs: measured 9 (a
/// periodic box `L = 20`, `N = 20`, `T = 200`, `λ = 10`, `dt = 0.05`: 5.2e6 squirmer
/// evaluations in 0.40 s with the near field alone, 3.2e7 lanes in 0.29 s with the far field
/// alone).
pub const SQUIRMER_LANES: f64 = 9.0;

/// The near field under time stepping, in one realization.
pub struct NearFieldStep {
    sq: Squirmer,
    /// `R_near` (length) and `R_near²`.
    radius: f64,
    r2: f64,
    /// Near pairs of each swimmer's current run: tracer indices, ascending.
    near_of: Vec<Vec<u32>>,
    prox: Proximity,
    cube: Cube,
    /// The body radius `a` (length).
    body: f64,
    /// Squirmer-field evaluations of near pairs.
    evaluations: u64,
    /// (run, tracer) pairs classified near.
    near_pairs: u64,
    /// Tracers moved out of a body onto its surface.
    body_contacts: u64,
}

impl NearFieldStep {
    /// The near field with settings `cfg` of `plan`.
    pub fn new(cfg: crate::scene::NearField, plan: &Plan) -> NearFieldStep {
        NearFieldStep {
            sq: Squirmer::new(&plan.swimmer),
            radius: cfg.radius,
            r2: cfg.radius * cfg.radius,
            near_of: vec![Vec::new(); plan.swimmers],
            prox: Proximity::new(
                Domain::periodic(plan.side),
                plan.side,
                plan.tracers,
                plan.simd,
            ),
            cube: Cube::new(plan.side),
            body: plan.swimmer.radius,
            evaluations: 0,
            near_pairs: 0,
            body_contacts: 0,
        }
    }
}

impl StepEffect for NearFieldStep {
    fn motion(&self) -> Motion {
        Motion::Velocity
    }

    fn run_start(&mut self, j: usize, pop: &Population, rel: PairsOf, handed: Option<Candidates>) {
        let list = match handed {
            Some(c) if c.radius == self.radius => c.tracers,
            _ => self.prox.within(rel, &pop.k[j], pop.exam[j], self.r2),
        };
        self.near_pairs += list.len() as u64;
        self.near_of[j].clear();
        self.near_of[j].extend_from_slice(list);
    }

    fn velocity(&mut self, _t: f64, stage: Option<&Stage>, pos: &Soa, out: &mut Soa) {
        let Some(stage) = stage else { return };
        let c = self.cube;
        for (j, list) in self.near_of.iter().enumerate() {
            let (x, k) = (stage.at[j], stage.population.k[j]);
            for &i in list {
                let i = i as usize;
                let r = c.near3(&(Vector3::new(pos[0][i], pos[1][i], pos[2][i]) - x));
                let v = self.sq.velocity(&r, &k);
                out[0][i] += v.x;
                out[1][i] += v.y;
                out[2][i] += v.z;
            }
            self.evaluations += list.len() as u64;
        }
    }

    fn velocity_of(
        &mut self,
        j: usize,
        x: &Vector3<f64>,
        k: &Vector3<f64>,
        pos: &Soa,
        scale: f64,
        out: &mut Soa,
    ) {
        let c = self.cube;
        let list = &self.near_of[j];
        for &i in list {
            let i = i as usize;
            let r = c.near3(&(Vector3::new(pos[0][i], pos[1][i], pos[2][i]) - x));
            let v = self.sq.velocity(&r, k) * scale;
            for a in 0..3 {
                out[a][i] += v[a];
            }
        }
        self.evaluations += list.len() as u64;
    }

    fn constrains(&self) -> bool {
        true
    }

    /// Every near pair's tracer inside its swimmer's body moves radially out to the gap
    /// `SURFACE_LIFT·a` (not onto the surface itself, where the flow would keep it for ever,
    /// as in the event engine's `off_surface`).
    fn constrain(&mut self, stage: &Stage, pos: &mut Soa, moved: &mut Soa) {
        let (c, a) = (self.cube, self.body);
        for (j, list) in self.near_of.iter().enumerate() {
            for &i in list {
                let i = i as usize;
                let r = c.near3(&(Vector3::new(pos[0][i], pos[1][i], pos[2][i]) - stage.at[j]));
                let rn = r.norm();
                if rn >= a {
                    continue;
                }
                // At the centre itself any direction is as good: the swimming direction.
                let target = a * (1.0 + SURFACE_LIFT);
                let d = if rn > 0.0 {
                    r * (target / rn - 1.0)
                } else {
                    stage.population.k[j] * target
                };
                for ax in 0..3 {
                    moved[ax][i] += d[ax];
                    pos[ax][i] = c.wrap(pos[ax][i] + d[ax]);
                }
                self.body_contacts += 1;
            }
        }
    }

    fn counters(&self) -> Vec<(&'static str, u64)> {
        vec![
            (super::COUNTERS[0], self.near_pairs),
            (super::COUNTERS[1], self.evaluations),
            (super::COUNTERS[3], self.body_contacts),
        ]
    }
}
