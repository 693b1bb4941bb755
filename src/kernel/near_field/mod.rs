//! Near field: the displacement of a tracer that moves in the full two-mode squirmer field
//! during a straight run (the tracer is *not* held fixed, unlike
//! [`Squirmer::fixed_tracer_displacement`](crate::kernel::squirmer::Squirmer::fixed_tracer_displacement)),
//! straight passes and their drift integrals.
//!
//! # Model
//! A squirmer of radius `a` swims at `V` along the unit vector `k`; a passive tracer obeys
//! `dx/dt = u_sq(x − x_s(t))` ([`Squirmer::velocity`](crate::kernel::squirmer::Squirmer::velocity)).
//! In the swimmer frame `r = x − x_s` obeys the steady, axisymmetric `dr/dt = u_sq(r) − V k`, so
//! the tracer stays in its meridional plane on a level set of the Stokes stream function
//! ([`flow`]). The 2-D system is integrated in the tracer's lab-frame displacement (module
//! `orbit`) by an embedded Dormand–Prince 8(5,3) method (module `integrate`, hand-written for
//! the measured reasons given there and in `docs/near_field.md`), with the body excluded (a
//! step never ends inside `r < a`) and the tracer kept on its streamline. On the two invariant
//! lines, the axis and the body surface, the motion is one-dimensional and integrated as such
//! (module `invariant`). A tracer in the region of closed streamlines (`|β| > 3/4`) is followed
//! for one period and extrapolated.
//!
//! # Entry points
//! - [`moving_tracer_displacement`]: one run piece, one tracer (what the event engine calls
//!   for pairs that pass within a near radius). Allocation-free.
//! - [`straight_pass`]: the swimmer from `z = −S/2` to `+S/2` past a tracer at `(ρ, 0, 0)`.
//! - [`drift_integrals`]: the drift volume `∫ Δz 2πρ dρ` and the entrainment integral
//!   `(1/6) ∫ |Δ|² 2πρ dρ` over the plane of starts.
//! - [`PassRow`], [`DriftRow`], [`summary`]: output for the `stir pass` command.
//! - [`ClosedRegion`], [`SeparatrixShell`], [`start_for_end`]: tracer positions in the closed
//!   region and around its separatrix with exactly known densities, and the start of a run
//!   that ends at a given point (module `capture`).
//!
//! Derivations, checks and measured accuracy/cost tables: `docs/near_field.md`.

pub mod capture;
pub mod drift;
pub mod flow;
pub(crate) mod integrate;
pub(crate) mod invariant;
pub(crate) mod orbit;
pub mod pass;
pub mod run;

pub use capture::{end_for_start, start_for_end, ClosedRegion, Reach, SeparatrixShell};
pub use drift::{drift_integrals, DriftResult};
pub use flow::{
    closed_region_width, in_closed_region, lab_frame_velocity, stagnation_point, stream_function,
    swimmer_frame_velocity,
};
pub use pass::{straight_pass, summary, DriftRow, PassParamError, PassParams, PassResult, PassRow};
pub use run::{moving_tracer_displacement, off_surface, NearRun, SURFACE_LIFT, TOL_MAX, TOL_MIN};

/// The proposed default tolerance for [`moving_tracer_displacement`] and [`straight_pass`]:
/// a pass of `200 a` past a `β = 2` swimmer is then accurate to `1e-8`–`5e-8` relative at
/// 30–56 steps (`docs/near_field.md`), far below the statistical errors of the estimators
/// that use it, at ~35 000 passes/s.
pub const DEFAULT_TOLERANCE: f64 = 1e-8;
