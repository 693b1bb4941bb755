//! Fast, time-free estimators. [`drr`]: the tracer diffusivity due to swimmer reorientations,
//! single-run and long-time (with run–run correlations), by importance-sampled Monte Carlo over
//! run geometries. [`scan`]: sweeps of `D/D_bulk` against `λ/L`. [`split`]: the
//! entrainment–reorientation split of the full model's diffusivity in open space, its
//! entrainment part in [`entrainment`]. [`pdf`]: the time-free prediction of the displacement
//! distribution `P_t(Δx)` through its characteristic function, inverted by [`pdf_invert`], with
//! the near field and its trapped rides in [`pdf_near`]. [`mixing`]: the bound on run–run
//! correlations in a periodic box that shortens the automatic chain for long runs.

pub mod chain;
pub mod drr;
mod drr_units;
pub mod entrainment;
pub mod mixing;
pub mod pdf;
pub mod pdf_invert;
pub mod pdf_near;
mod pdf_sample;
pub(crate) mod proposal;
pub mod scan;
pub mod split;
pub mod split_capture;
