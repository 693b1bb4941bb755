//! The swimmers of one realization: their current runs, their clocks and the event queue.
//!
//! Every swimmer is in a stationary run phase at `t = 0`: uniform position and direction, and
//! a first run whose remaining length is drawn from [`RunLaw::sample_residual`]. A run of
//! length `ℓ` that starts at `t₀` ends at `t₀ + ℓ/V`; that end is an event in the queue when it
//! falls inside the simulated interval `[0, t_final]` (the last output time). The part of a
//! run inside the interval is its *examined* length, which decides the far field's exclusion.
//! At a run end the swimmer tumbles ([`TumbleLaw::tumble`]) and draws its next run.
//!
//! [`RunLaw::sample_residual`]: crate::swimmer::RunLaw::sample_residual
//! [`TumbleLaw::tumble`]: crate::swimmer::TumbleLaw::tumble

use nalgebra::Vector3;

use super::place::draw_point;
use super::queue::{Event, EventQueue};
use super::Plan;
use crate::domain::Cube;
use crate::rng::Stream;
use crate::swimmer::unit_vector;

/// The swimmers: structure of arrays, index = swimmer.
pub struct Population {
    /// Direction of each swimmer's current run (unit).
    pub k: Vec<Vector3<f64>>,
    /// Length of each swimmer's current run as drawn (length; ∞ for infinite runs).
    pub len: Vec<f64>,
    /// The part of it inside the simulated interval (length): the whole run when it ends by
    /// the last output time.
    pub exam: Vec<f64>,
    /// Start time of each swimmer's current run (time).
    pub t_start: Vec<f64>,
    /// Periodic box: each swimmer's run start in the lab frame, wrapped into the cube. Empty
    /// otherwise (the antipodal convention has no common lab frame).
    pub pos: Vec<Vector3<f64>>,
    queue: EventQueue,
}

impl Population {
    /// Draw `plan.swimmers` swimmers in the stationary state (per swimmer: position, direction,
    /// residual run length, in that order) and schedule the run ends inside `[0, t_final]`.
    /// Returns the population and the swimmers' lab positions.
    pub fn draw(plan: &Plan, rng: &mut Stream, t_final: f64) -> (Population, Vec<Vector3<f64>>) {
        let n = plan.swimmers;
        let mut lab = Vec::with_capacity(n);
        let mut k = Vec::with_capacity(n);
        let mut len = Vec::with_capacity(n);
        for _ in 0..n {
            lab.push(draw_point(rng, plan.side));
            k.push(unit_vector(rng));
            len.push(plan.run_law.sample_residual(rng));
        }
        let mut pop = Population {
            k,
            len,
            exam: vec![0.0; n],
            t_start: vec![0.0; n],
            pos: if plan.periodic() {
                lab.clone()
            } else {
                Vec::new()
            },
            queue: EventQueue::with_capacity(n),
        };
        for j in 0..n {
            let l = pop.len[j];
            let t_end = l / plan.speed;
            pop.exam[j] = if t_end <= t_final {
                l
            } else {
                plan.speed * t_final
            };
            if t_end <= t_final {
                pop.queue.push(t_end, j as u32);
            }
        }
        (pop, lab)
    }

    /// Number of swimmers.
    pub fn len(&self) -> usize {
        self.k.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.k.is_empty()
    }

    /// The time of the next run end (∞ when none is pending).
    #[inline]
    pub fn next_time(&self) -> f64 {
        self.queue.peek().map_or(f64::INFINITY, |e| e.time)
    }

    /// Remove and return the next run end if it happens at or before `t`.
    #[inline]
    pub fn pop_until(&mut self, t: f64) -> Option<Event> {
        self.queue.pop_until(t)
    }

    /// Periodic box: move swimmer `j`'s lab position to the end of its current run.
    #[inline]
    pub fn advance_position(&mut self, j: usize, cube: Cube) -> Vector3<f64> {
        let x = self.pos[j] + self.k[j] * self.len[j];
        let x_new = Vector3::new(cube.wrap(x.x), cube.wrap(x.y), cube.wrap(x.z));
        self.pos[j] = x_new;
        x_new
    }

    /// Swimmer `j` tumbles at `time` and starts its next run (tumble, then length, from `rng`);
    /// its end is scheduled if it falls by `t_final`.
    #[inline]
    pub fn start_next_run(
        &mut self,
        j: usize,
        time: f64,
        t_final: f64,
        plan: &Plan,
        rng: &mut Stream,
    ) {
        let k_new = plan.tumble.tumble(&self.k[j], rng);
        let len_new = plan.run_law.sample(rng);
        let t_end = time + len_new / plan.speed;
        let ends_inside = t_end <= t_final;
        self.k[j] = k_new;
        self.len[j] = len_new;
        self.exam[j] = if ends_inside {
            len_new
        } else {
            plan.speed * (t_final - time)
        };
        self.t_start[j] = time;
        if ends_inside {
            self.queue.push(t_end, j as u32);
        }
    }
}
