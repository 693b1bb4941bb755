//! The near field of the time-free prediction (`stir pdf --near-radius R`): the runs of one
//! swimmer's path that pass within `R` of the tracer move it in the full squirmer field, trapped
//! rides included, and the rides are sampled on purpose by the split's capture component.
//!
//! # The model
//! As without the near field, swimmers are independent and the tracer is held fixed against
//! the far field (`super::pdf`). A run whose examined path (folded, to the exclusion horizon
//! for the run in progress at `t`) passes within `R` of the tracer is instead integrated in the
//! full two-mode field with the tracer moving, piece by folded piece, exactly as the event
//! engine's near field does it (`crate::effects::near_field`): a piece within `R` by
//! [`moving_tracer_displacement`] (a tracer on or in the body lifted off it by
//! [`off_surface`]), the other pieces by the far field at the tracer's current position. The far
//! field's exclusion radius is `R` (the engine's hand-off), so every run is counted once. The
//! tracer keeps what the near runs moved it: the swimmer's later runs meet it there, so a
//! tracer released at the end of a ride, in front of the tumbling swimmer, can be caught again
//! (the re-captures that carry rides across tumbles). What other swimmers did to the tracer is
//! not seen (independence; the engine moves every tracer by every swimmer, `docs/tails.md`
//! measures the difference).
//!
//! # The capture component
//! A ride happens when, at a tumble, the tracer lies in the new run's closed region
//! ([`ClosedRegion`], `V_c` in closed form), a rare event at its natural rate. Component `j`
//! (weight `w_c/M`, `M` runs in the path, `j` uniform) draws `r` uniform in `C(k_j)`:
//! - `j = 0`: the start of the path is `X₀ = −r` (the tracer at `r` from the swimmer);
//! - `j ≥ 1`: the tracer ends run `j − 1` at `r` from vertex `j`: the start of run `j − 1` by
//!   time reversal ([`start_for_end`]), `p = −start` (the swimmer relative to the tracer),
//!   vertex `j` at `P_j = p + s_{j−1} k_{j−1}`, and `X₀ = P_j − U_j` (folded in a box) with
//!   `U_j` the path's offset of vertex `j`. In a box, `P_j` must lie in the cube (else the
//!   draw counts as a zero sample).
//!
//! The map `X₀ ↦ Φ_j(X₀)` (vertex `j`'s minimum image `P_j`, the run `j − 1` of the full field
//! from `P_j − s k`, unfolded, the tracer at rest before it) is one-to-one and preserves
//! volume (the flow is incompressible; translations), so the component's density at a sample
//! is `(w_c/M) 1_C(Φ_j(X₀))/V_c`, summed over `j`: multiple importance sampling with the
//! balance heuristic, like the split's ([`crate::estimate::split_capture`]), unbiased for any
//! weight. `Φ_j` is a proposal map, not the estimator's model: where the two differ (earlier
//! near runs moved the tracer, run `j − 1` wraps in a box), draws land beside the ride and the
//! estimator stays unbiased, only less efficient. `Φ_j` needs an integration only when the end
//! can lie in `C` ([`Reach`], exact); the estimator's own integration of the same run from the
//! same point is reused.

use nalgebra::Vector3;
use rand::Rng;

use crate::domain::{segment_min_dist_sq, Domain, Piece};
use crate::kernel::far_field::run_displacement;
use crate::kernel::near_field::{
    moving_tracer_displacement, off_surface, start_for_end, ClosedRegion, Reach,
};
use crate::kernel::squirmer::Squirmer;
use crate::swimmer::{RunLaw, SwimmerParams};

/// The near field of a prediction: `stir pdf --near-radius R` (journaled with the prediction's
/// parameters).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PdfNear {
    /// `R` (length, > the swimmer radius): runs whose examined path passes within it are
    /// integrated in the full field; also the far field's exclusion radius.
    pub radius: f64,
    /// The near-field integrator's tolerance (relative).
    pub tolerance: f64,
    /// Weight `w_c` of the capture component, in `[0, 0.9]` (0 without a closed region).
    pub capture: f64,
    /// What a path that starts with the tracer inside the swimmer's body (`|X₀| < a`) does.
    /// `false` (the default, `stir pdf`): nothing, since a tracer is in the fluid, never in a
    /// body (as in the split); the model is then exactly symmetric under `β → −β`. `true`: the
    /// event engine's convention, whose tracers start uniform in the box: the first near run
    /// lifts the tracer onto the surface ([`off_surface`]) and moves it from there, at a rate
    /// of `n·(4π/3)a³` per tracer (`docs/tails.md` gives its size).
    #[serde(default)]
    pub lift_body_starts: bool,
}

impl PdfNear {
    /// The largest capture weight: the far-field components keep the rest.
    pub const MAX_CAPTURE: f64 = 0.9;

    /// The default capture weight for the swimmer `sw` and run law `law`: the split's
    /// ([`crate::estimate::split_capture::CaptureWeights::default_for`], which follows the
    /// rides' share of `D_total`), at most [`PdfNear::DEFAULT_CAPTURE_CAP`] so that the
    /// distribution's core, which the far-field components sample, keeps most of the samples,
    /// and at least [`PdfNear::DEFAULT_CAPTURE_MIN`] where the swimmer has a closed region: the
    /// split turns its components off where the rides carry little of `D`, but beyond a few
    /// `a` the rides are the whole tail of `P(|Δx| > x)`. 0 without a closed region
    /// (`|β| ≤ 3/4`) and for infinite runs.
    pub fn default_capture(sw: &SwimmerParams, law: &RunLaw) -> f64 {
        let closed = ClosedRegion::new(&Squirmer::new(sw)).is_some();
        if !closed || matches!(law, RunLaw::Infinite) {
            return 0.0;
        }
        let w = crate::estimate::split_capture::CaptureWeights::default_for(sw, law);
        w.capture
            .clamp(Self::DEFAULT_CAPTURE_MIN, Self::DEFAULT_CAPTURE_CAP)
    }

    /// See [`PdfNear::default_capture`] (the split's own lower clamp).
    pub const DEFAULT_CAPTURE_MIN: f64 = 0.05;

    /// See [`PdfNear::default_capture`].
    pub const DEFAULT_CAPTURE_CAP: f64 = 0.3;
}

/// What a path's near runs did, for the contributions' split and the counters.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct NearOutcome {
    /// Runs integrated in the full field.
    pub(super) near_runs: u64,
    /// Of those, rides (the tracer started in the closed region).
    pub(super) rides: u64,
    /// Integrator steps.
    pub(super) steps: u64,
}

/// The contribution classes of a sampled path: no near run, near runs without a ride, a ride.
pub(super) const CLASSES: usize = 3;

impl NearOutcome {
    /// The path's class: 0 far field only, 1 close passes (no ride), 2 at least one ride.
    pub(super) fn class(&self) -> usize {
        if self.rides > 0 {
            2
        } else if self.near_runs > 0 {
            1
        } else {
            0
        }
    }
}

/// Counters of the capture component (per block).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NearCounts {
    /// Runs integrated in the full field by the estimator.
    pub near_runs: u64,
    /// Of those, rides.
    pub rides: u64,
    /// Their integrator steps.
    pub steps: u64,
    /// Samples drawn by the capture component.
    pub drawn: u64,
    /// Draws that counted as zero samples (no start in the cube).
    pub void: u64,
    /// Integrations of the capture maps (draws and densities) not shared with the estimator,
    /// and their steps.
    pub capture_runs: u64,
    pub capture_steps: u64,
}

impl NearCounts {
    pub(super) fn merge(&mut self, o: &NearCounts) {
        self.near_runs += o.near_runs;
        self.rides += o.rides;
        self.steps += o.steps;
        self.drawn += o.drawn;
        self.void += o.void;
        self.capture_runs += o.capture_runs;
        self.capture_steps += o.capture_steps;
    }
}

/// The near field of one time's sampler.
pub(super) struct NearSampler {
    sq: Squirmer,
    domain: Domain,
    r2: f64,
    tol: f64,
    kv: f64,
    /// The capture component, when on: its region, the reach test and `w_c`.
    capture: Option<(ClosedRegion, Reach)>,
    pub(super) w_cap: f64,
    /// [`PdfNear::lift_body_starts`].
    lift: bool,
}

/// A run of the path: direction, length up to `t` (length).
pub(super) struct RunGeom<'a> {
    pub(super) k: &'a [Vector3<f64>],
    pub(super) s: &'a [f64],
    /// Unfolded vertices relative to the start (`U_0 = 0`).
    pub(super) u: &'a [Vector3<f64>],
}

impl NearSampler {
    pub(super) fn new(sw: &SwimmerParams, domain: Domain, near: &PdfNear) -> NearSampler {
        let sq = Squirmer::new(sw);
        let capture = ClosedRegion::new(&sq)
            .filter(|_| near.capture > 0.0)
            .map(|c| (c, Reach::new(&sq, c.outer_radius())));
        NearSampler {
            lift: near.lift_body_starts,
            sq,
            domain,
            r2: near.radius * near.radius,
            tol: near.tolerance,
            kv: sw.kappa_over_v(),
            w_cap: if capture.is_some() { near.capture } else { 0.0 },
            capture,
        }
    }

    /// Whether the path that starts at `x0` (the swimmer relative to the tracer) contributes
    /// nothing because the tracer would start inside the body ([`PdfNear::lift_body_starts`]).
    pub(super) fn excluded_start(&self, x0: &Vector3<f64>) -> bool {
        !self.lift && x0.norm_squared() < self.sq.radius * self.sq.radius
    }

    /// `R²` (length²): a run whose examined path passes closer is a near run.
    pub(super) fn r2(&self) -> f64 {
        self.r2
    }

    /// The displacement (length) of the tracer by a near run from `p` (the swimmer relative to
    /// the tracer, in the cube) along `k` over `s`, piece by folded piece as the engine's near
    /// field (module docs); the run's outcome into `out`. Also returns whether the run was one
    /// piece integrated from `p` itself (then reusable by the capture density).
    pub(super) fn near_run(
        &self,
        p: &Vector3<f64>,
        k: &Vector3<f64>,
        s: f64,
        out: &mut NearOutcome,
        pieces: &mut Vec<Piece>,
    ) -> (Vector3<f64>, bool) {
        pieces.clear();
        self.domain.fold_run(p, k, s, |pc| pieces.push(*pc));
        let mut moved = Vector3::zeros();
        let mut reusable = pieces.len() == 1;
        out.near_runs += 1;
        for pc in pieces.iter() {
            let start = pc.start - moved;
            if segment_min_dist_sq(&pc.start, k, pc.length) < self.r2 {
                let (start, lift) = off_surface(&start, k, self.sq.radius);
                reusable &= lift == Vector3::zeros();
                moved += lift;
                let r = moving_tracer_displacement(&self.sq, &start, k, pc.length, self.tol);
                out.steps += r.steps;
                out.rides += u64::from(r.trapped);
                moved += r.delta;
            } else {
                reusable = false;
                moved += run_displacement(&start, k, pc.length) * self.kv;
            }
        }
        (moved, reusable)
    }

    /// Draw the path's start `X₀` (the swimmer relative to the tracer, in the cube) from the
    /// capture component that `y ∈ [0, 1)` selects (module docs); `None` for a zero sample.
    pub(super) fn place<R: Rng + ?Sized>(
        &self,
        g: &RunGeom,
        y: f64,
        rng: &mut R,
        counts: &mut NearCounts,
    ) -> Option<Vector3<f64>> {
        let (region, _) = self.capture.as_ref()?;
        let m = g.k.len();
        let j = ((y * m as f64) as usize).min(m - 1);
        let r = region.sample(&g.k[j], rng);
        counts.drawn += 1;
        let h = self.domain.half();
        let in_cube = |x: &Vector3<f64>| x.amax() <= h;
        if j == 0 {
            let x0 = -r;
            return if in_cube(&x0) {
                Some(x0)
            } else {
                counts.void += 1;
                None
            };
        }
        let (k, s) = (g.k[j - 1], g.s[j - 1]);
        let (start, run) = start_for_end(&self.sq, &r, &k, s, self.tol);
        counts.capture_runs += 1;
        counts.capture_steps += run.steps;
        let p_j = -start + k * s;
        if !in_cube(&p_j) {
            counts.void += 1;
            return None;
        }
        Some(self.domain.fold_point(&(p_j - g.u[j])))
    }

    /// The capture component's density (weight included, per unit volume) at the sample
    /// whose vertices are `v` (`v[j]` vertex `j` relative to the tracer's start, in the cube,
    /// as the estimator laid them out). `cache[j]` is the estimator's own integration of run
    /// `j` when it was one piece from the start `p` with the tracer at rest: `(p, Δ)`.
    pub(super) fn density(
        &self,
        g: &RunGeom,
        v: &[Vector3<f64>],
        cache: &[Option<(Vector3<f64>, Vector3<f64>)>],
        counts: &mut NearCounts,
    ) -> f64 {
        let Some((region, reach)) = &self.capture else {
            return 0.0;
        };
        let m = g.k.len();
        let a2 = self.sq.radius * self.sq.radius;
        let mut n = 0u32;
        if region.contains(&(-v[0]), &g.k[0]) {
            n += 1;
        }
        for j in 1..m {
            let (k, s) = (g.k[j - 1], g.s[j - 1]);
            let p = v[j] - k * s;
            if p.norm_squared() < a2 || !reach.may_end_within(&(-p), &k) {
                continue;
            }
            let delta = match cache[j - 1] {
                Some((pc, d)) if (pc - p).norm() <= 1e-12 * (1.0 + p.norm()) => d,
                _ => {
                    let r = moving_tracer_displacement(&self.sq, &p, &k, s, self.tol);
                    counts.capture_runs += 1;
                    counts.capture_steps += r.steps;
                    r.delta
                }
            };
            if region.contains(&(delta - p - k * s), &g.k[j]) {
                n += 1;
            }
        }
        match &self.capture {
            Some((region, _)) if n > 0 => self.w_cap * f64::from(n) / (m as f64 * region.volume()),
            _ => 0.0,
        }
    }
}
