//! One run's effect on one tracer in a domain: the far-field displacement, the end position and
//! the closest approach. Shared by the fast estimator and the event engine, so both fold runs
//! and call the kernel the same way.
//!
//! Positions are the swimmer's relative to the tracer, `p = x_swimmer − x_tracer` (length), in
//! the tracer-centred cube of the [`Domain`]; the run moves `p → p + s k`.
//!
//! * Unbounded: `Δ = run_displacement(p, k, s)`, one piece.
//! * Periodic: `Δ = Σ_pieces run_displacement(start, k, length)`; the kicks at the crossings
//!   are the jumps of the minimum image between pieces. One pass over the fold.
//! * Antipodal: `A_k` is even and each re-entry maps `q → −q`, so the piece sum telescopes to
//!   `A_k(end) − A_k(p)`; without a crossing the accurate short-run form
//!   `run_displacement(p, k, s)` is used. O(1).

use crate::domain::{Boundary, Domain, Piece};
use crate::kernel::far_field::{a_k, run_displacement};
use nalgebra::Vector3;

pub use crate::domain::segment_min_dist_sq;

/// The effect of one run on one tracer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunEffect {
    /// Far-field displacement of the tracer, in units of `κ/V` (multiply by `κ/V`, length², to
    /// get a length).
    pub delta: Vector3<f64>,
    /// End position of the swimmer relative to the tracer (length), in the cube.
    pub end: Vector3<f64>,
    /// Closest approach² of the folded path to the tracer (length²).
    pub min_dist_sq: f64,
    /// Number of straight pieces of the folded run (≥ 1; saturates at `u32::MAX`).
    pub pieces: u32,
}

/// The effect of the run from `p` (swimmer relative to tracer, length, inside the cube up to
/// rounding) along unit `k` of length `s ≥ 0` (length) on the tracer at the origin.
///
/// Fast path: a run that stays in the cube (always, when unbounded) is one kernel call and
/// one closest-approach evaluation. Longer runs go through [`Domain::fold_run`] (periodic) or
/// the O(1) chord arithmetic (antipodal).
#[inline]
pub fn run_effect(domain: &Domain, p: &Vector3<f64>, k: &Vector3<f64>, s: f64) -> RunEffect {
    let end = p + k * s;
    // `half()` is +∞ when unbounded; NaN fails the test and takes the careful path.
    if end.amax() <= domain.half() {
        return RunEffect {
            delta: run_displacement(p, k, s),
            end,
            min_dist_sq: segment_min_dist_sq(p, k, s),
            pieces: 1,
        };
    }
    run_effect_folded(domain, p, k, s)
}

/// The runs that leave the cube (kept out of line so the fast path stays small).
#[inline(never)]
fn run_effect_folded(domain: &Domain, p: &Vector3<f64>, k: &Vector3<f64>, s: f64) -> RunEffect {
    match domain.boundary() {
        Boundary::Unbounded | Boundary::Antipodal => {
            let sum = domain.run_summary(p, k, s);
            let delta = if sum.pieces == 1 {
                // No crossing (or a parked run, whose only piece has `first_len`).
                run_displacement(&sum.first_start, k, sum.first_len)
            } else {
                a_k(&sum.end, k) - a_k(&sum.first_start, k)
            };
            RunEffect {
                delta,
                end: sum.end,
                min_dist_sq: sum.min_dist_sq,
                pieces: u32::try_from(sum.pieces).unwrap_or(u32::MAX),
            }
        }
        Boundary::Periodic => {
            let mut delta = Vector3::zeros();
            let mut min_dist_sq = f64::INFINITY;
            let mut pieces = 0u32;
            let end = domain.fold_run(p, k, s, |pc: &Piece| {
                delta += run_displacement(&pc.start, k, pc.length);
                min_dist_sq = min_dist_sq.min(segment_min_dist_sq(&pc.start, k, pc.length));
                pieces = pieces.saturating_add(1);
            });
            RunEffect {
                delta,
                end,
                min_dist_sq,
                pieces,
            }
        }
    }
}
