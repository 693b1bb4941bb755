//! Straight passes and the output rows of the `stir pass` command.
//!
//! # Intended command line (wired elsewhere)
//! ```text
//! stir pass --beta B --rho R[,R2,...] --length S [--radius a --speed V --tolerance TOL] [--csv] [--drift]
//! ```
//! - one [`straight_pass`] per `ρ` (a comma list), printed as [`summary`] text or, with
//!   `--csv`, as [`PassRow`] rows (columns `beta, rho, length, dz, drho, psi_error, steps,
//!   wall_s`);
//! - `--drift`: [`drift_integrals`](super::drift_integrals) over `ρ ∈ [0, max ρ]`, one
//!   [`DriftRow`] (columns `drift_volume, drift_volume_error, entrainment, entrainment_error,
//!   rho_min, rho_max, length, wall_s`).
//!
//! Defaults: `a = V = 1`, `TOL =` [`DEFAULT_TOLERANCE`](super::DEFAULT_TOLERANCE).

use super::drift::DriftResult;
use super::run::moving_tracer_displacement;
use crate::kernel::squirmer::Squirmer;
use nalgebra::Vector3;
use serde::Serialize;
use std::fmt::Write as _;

/// One straight pass: the swimmer moves along `+z` from `z = −S/2` to `z = +S/2` relative to
/// the tracer's start `(ρ, 0, 0)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassResult {
    /// Start distance from the path `ρ` (length).
    pub rho: f64,
    /// Path length `S` (length).
    pub length: f64,
    /// Lab displacement along the path (length).
    pub dz: f64,
    /// Lab displacement away from the path (length), along `+x` at the start.
    pub drho: f64,
    /// Stream-function drift, as [`NearRun::psi_error`](super::NearRun::psi_error).
    pub psi_error: f64,
    /// Accepted integration steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Steps that tried to end inside the body (zero for every `ρ > 0` pass).
    pub body_contacts: u64,
    /// Whether the start lies in the closed-streamline region (only for `ρ ≤ a` with the
    /// swimmer's start inside `S/2 ≲ 2a`).
    pub trapped: bool,
    /// Whether the integration reached the end of the path.
    pub complete: bool,
}

/// The [`PassResult`] of a swimmer moving along `+z` from `z = −length/2` to `+length/2`
/// (relative to the tracer's start `(ρ, 0, 0)`, lengths in the squirmer's units) at tolerance
/// `tol` ([`moving_tracer_displacement`]). A negative `rho` is taken as `|rho|`.
pub fn straight_pass(sq: &Squirmer, rho: f64, length: f64, tol: f64) -> PassResult {
    let rho = rho.abs();
    let length = if length > 0.0 { length } else { 0.0 };
    // p = x_swimmer − x_tracer = (0, 0, −S/2) − (ρ, 0, 0)
    let p = Vector3::new(-rho, 0.0, -0.5 * length);
    let run = moving_tracer_displacement(sq, &p, &Vector3::z(), length, tol);
    PassResult {
        rho,
        length,
        dz: run.delta.z,
        drho: run.delta.x,
        psi_error: run.psi_error,
        steps: run.steps,
        rejected: run.rejected,
        body_contacts: run.body_contacts,
        trapped: run.trapped,
        complete: run.complete,
    }
}

/// One CSV row of `stir pass --csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PassRow {
    /// Dipole strength `β` (dimensionless).
    pub beta: f64,
    /// Start distance from the path (length).
    pub rho: f64,
    /// Path length (length).
    pub length: f64,
    /// Displacement along the path (length).
    pub dz: f64,
    /// Displacement away from the path (length).
    pub drho: f64,
    /// Stream-function drift (dimensionless, [`PassResult::psi_error`]).
    pub psi_error: f64,
    /// Accepted integration steps.
    pub steps: u64,
    /// Wall-clock time of the pass (s).
    pub wall_s: f64,
}

impl PassRow {
    /// The row of `pass` for a swimmer of dipole strength `beta`, timed at `wall_s` seconds.
    pub fn new(beta: f64, pass: &PassResult, wall_s: f64) -> Self {
        Self {
            beta,
            rho: pass.rho,
            length: pass.length,
            dz: pass.dz,
            drho: pass.drho,
            psi_error: pass.psi_error,
            steps: pass.steps,
            wall_s,
        }
    }
}

/// The CSV row of `stir pass --drift`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DriftRow {
    /// `∫ Δz 2πρ dρ / a³`.
    pub drift_volume: f64,
    /// Its quadrature error estimate (units of `a³`).
    pub drift_volume_error: f64,
    /// `(1/6) ∫ |Δ|² 2πρ dρ / a⁴` (`D_entr` per unit active flux `nV`, in units of `a⁴`).
    pub entrainment: f64,
    /// Its quadrature error estimate (units of `a⁴`).
    pub entrainment_error: f64,
    /// The range of starts `ρ` (length).
    pub rho_min: f64,
    /// See `rho_min`.
    pub rho_max: f64,
    /// Path length (length).
    pub length: f64,
    /// Wall-clock time (s).
    pub wall_s: f64,
}

impl DriftRow {
    /// The row of `drift`, timed at `wall_s` seconds.
    pub fn new(drift: &DriftResult, wall_s: f64) -> Self {
        Self {
            drift_volume: drift.drift_volume,
            drift_volume_error: drift.drift_volume_error,
            entrainment: drift.entrainment,
            entrainment_error: drift.entrainment_error,
            rho_min: drift.rho_min,
            rho_max: drift.rho_max,
            length: drift.length,
            wall_s,
        }
    }
}

/// What a straight-pass study is asked for (`stir pass`, Python's `stir.straight_pass`): the
/// squirmer `(β, a, V)`, the path length, the impact parameters, the integrator tolerance and,
/// for the drift integrals, their largest impact parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct PassParams {
    /// `β`, `|β| ≤ 1e6`.
    pub beta: f64,
    /// Radius `a` (length), > 0.
    pub radius: f64,
    /// Speed `V` (length/time), > 0.
    pub speed: f64,
    /// Path length `S` (length), > 0.
    pub length: f64,
    /// Impact parameters `ρ` (length), each ≥ 0.
    pub rho: Vec<f64>,
    /// Relative tolerance of the integrator, in `[TOL_MIN, TOL_MAX]`.
    pub tolerance: f64,
    /// Largest impact parameter of the drift integrals (length); default `30 a`.
    pub rho_max: Option<f64>,
    /// Whether the drift integrals are asked for.
    pub drift: bool,
}

/// A pass parameter out of its range. `name` is the parameter's (`beta`, `rho_max`, …): the
/// command line shows it as its flag (`--rho-max`), Python as its keyword.
#[derive(Debug, thiserror::Error)]
#[error("{name} = {value}: {rule}")]
pub struct PassParamError {
    /// The parameter.
    pub name: &'static str,
    /// Its value, as text.
    pub value: String,
    /// The allowed range.
    pub rule: String,
}

impl crate::error::Classify for PassParamError {
    fn class(&self) -> crate::error::ErrorClass {
        crate::error::ErrorClass::BadInput
    }
}

impl PassParams {
    /// Check every parameter, in order, and return the drift integrals' `ρ_max`.
    pub fn validate(&self) -> Result<f64, PassParamError> {
        let check = |ok: bool, name: &'static str, x: f64, rule: &str| {
            if ok {
                Ok(())
            } else {
                Err(PassParamError {
                    name,
                    value: crate::numfmt::short(x),
                    rule: rule.to_string(),
                })
            }
        };
        let b = self.beta;
        check(
            b.is_finite() && b.abs() <= 1e6,
            "beta",
            b,
            "must be a finite number with |beta| ≤ 1e6",
        )?;
        for (name, x) in [
            ("radius", self.radius),
            ("speed", self.speed),
            ("length", self.length),
        ] {
            check(
                x.is_finite() && x > 0.0,
                name,
                x,
                "must be a finite number > 0",
            )?;
        }
        for &r in &self.rho {
            check(
                r.is_finite() && r >= 0.0,
                "rho",
                r,
                "must be a finite number ≥ 0",
            )?;
        }
        let t = self.tolerance;
        let tol_rule = format!(
            "must be a relative tolerance in [{}, {}]",
            crate::numfmt::short(super::TOL_MIN),
            crate::numfmt::short(super::TOL_MAX)
        );
        check(
            t.is_finite() && (super::TOL_MIN..=super::TOL_MAX).contains(&t),
            "tolerance",
            t,
            &tol_rule,
        )?;
        let rho_max = self.rho_max.unwrap_or(30.0 * self.radius);
        check(
            rho_max.is_finite() && rho_max > 0.0,
            "rho_max",
            rho_max,
            "must be a finite number > 0",
        )?;
        if self.rho.is_empty() && !self.drift {
            return Err(PassParamError {
                name: "rho",
                value: "(none)".into(),
                rule: "give impact parameters (rho) or ask for the drift integrals (drift)".into(),
            });
        }
        Ok(rho_max)
    }
}

/// Plain-text summary of `stir pass` output: the squirmer, one line per pass and, if given,
/// the drift integrals with their errors.
pub fn summary(sq: &Squirmer, passes: &[PassRow], drift: Option<&DriftRow>) -> String {
    let beta = -sq.b2 / (2.0 * sq.speed);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "squirmer a = {} V = {} beta = {} (B1 = {}, B2 = {})",
        // `+ 0.0` prints β = 0's B2 = −0 as 0.
        sq.radius,
        sq.speed,
        beta + 0.0,
        sq.b1,
        sq.b2 + 0.0
    );
    match super::stagnation_point(sq) {
        Some(z) => {
            let _ = writeln!(out, "off-body stagnation point on the axis at z = {z:.6}");
        }
        None => {
            let _ = writeln!(out, "no off-body stagnation point (|beta| <= 3/4)");
        }
    }
    if !passes.is_empty() {
        let _ = writeln!(
            out,
            "{:>12} {:>12} {:>16} {:>16} {:>10} {:>7} {:>10}",
            "rho", "length", "dz", "drho", "psi_err", "steps", "wall_s"
        );
    }
    for p in passes {
        let _ = writeln!(
            out,
            "{:>12.6} {:>12.4} {:>16.9e} {:>16.9e} {:>10.2e} {:>7} {:>10.3e}",
            p.rho, p.length, p.dz, p.drho, p.psi_error, p.steps, p.wall_s
        );
    }
    if let Some(d) = drift {
        let _ = writeln!(
            out,
            "drift volume  = {:.9} a^3 ± {:.2e}   (rho in [{}, {}], length {})",
            d.drift_volume, d.drift_volume_error, d.rho_min, d.rho_max, d.length
        );
        let _ = writeln!(
            out,
            "entrainment   = {:.9} a^4 ± {:.2e}   ({:.3} s)",
            d.entrainment, d.entrainment_error, d.wall_s
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::swimmer::SwimmerParams;

    #[test]
    fn the_summary_of_beta_zero_prints_no_negative_zero() {
        for beta in [0.0, -0.0] {
            let sq = Squirmer::new(&SwimmerParams {
                radius: 1.0,
                speed: 1.0,
                beta,
            });
            let s = summary(&sq, &[], None);
            assert!(
                s.starts_with("squirmer a = 1 V = 1 beta = 0 (B1 = 1.5, B2 = 0)"),
                "{s}"
            );
        }
    }
}
