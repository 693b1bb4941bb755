//! Kernel self-check: the closed-form run displacements against adaptive quadrature of the
//! velocity fields they integrate, on a handful of representative runs.
//!
//! Two independent paths: the closed forms ([`far_field::run_displacement`],
//! [`Squirmer::fixed_tracer_displacement`]) never evaluate a velocity; the quadrature
//! ([`quadrature::integrate_vec`]) only evaluates velocities ([`far_field::stresslet_velocity`],
//! [`Squirmer::velocity`]). Agreement to ~1e-12 means signs, factors and conditioning agree.
//! The whole check costs a few milliseconds.

use super::quadrature::{integrate_vec, QuadOptions};
use super::squirmer::Squirmer;
use super::{far_field, quadrature};
use crate::rng::{stream, Purpose};
use crate::swimmer::{unit_vector, SwimmerParams};
use nalgebra::{Rotation3, Unit, Vector3};
use rand::RngExt;
use std::fmt;

/// Relative difference above which a row is reported as failing.
pub const SELFCHECK_TOL: f64 = 1e-10;

/// One comparison of a closed form with quadrature.
#[derive(Debug, Clone, PartialEq)]
pub struct SelfCheckRow {
    /// The representative run, e.g. `"short run"`, `"near pass"`.
    pub case: &'static str,
    /// Which kernel: `"far_field"` (units of κ/V, 1/length) or `"squirmer"` (length, a = V = 1).
    pub kernel: &'static str,
    /// `|Δ_closed|` (units as in `kernel`).
    pub closed_norm: f64,
    /// `|Δ_closed − Δ_quad| / |Δ_quad|`, dimensionless.
    pub rel_diff: f64,
    /// The quadrature's own error estimate relative to `|Δ_quad|`, dimensionless.
    pub quad_rel_error: f64,
    /// Integrand evaluations the quadrature used.
    pub evaluations: usize,
}

impl SelfCheckRow {
    /// `true` if the closed form agrees with quadrature within [`SELFCHECK_TOL`] and the
    /// quadrature converged to a tighter error than that.
    pub fn ok(&self) -> bool {
        self.rel_diff <= SELFCHECK_TOL && self.quad_rel_error <= SELFCHECK_TOL
    }

    /// Column header matching the [`fmt::Display`] layout.
    pub const HEADER: &'static str =
        "case                    kernel       |closed|      rel diff    quad rel err  evals  ok";
}

impl fmt::Display for SelfCheckRow {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:<23} {:<10} {:>12.6e} {:>12.3e} {:>12.3e} {:>6}  {}",
            self.case,
            self.kernel,
            self.closed_norm,
            self.rel_diff,
            self.quad_rel_error,
            self.evaluations,
            if self.ok() { "yes" } else { "NO" }
        )
    }
}

/// The rows as a text table: [`SelfCheckRow::HEADER`], one line per row, and a summary line
/// (`all N checks passed` or `K of N checks FAILED`, tolerance [`SELFCHECK_TOL`]).
pub fn format_table(rows: &[SelfCheckRow]) -> String {
    let mut t = String::from(SelfCheckRow::HEADER);
    for r in rows {
        t.push('\n');
        t.push_str(&r.to_string());
    }
    let failed = rows.iter().filter(|r| !r.ok()).count();
    t.push('\n');
    if failed == 0 {
        t.push_str(&format!(
            "all {} checks passed (rel diff ≤ {SELFCHECK_TOL:e})",
            rows.len()
        ));
    } else {
        t.push_str(&format!(
            "{failed} of {} checks FAILED (rel diff ≤ {SELFCHECK_TOL:e})",
            rows.len()
        ));
    }
    t
}

/// A representative run: swimmer starts at `p = x_swimmer − x_tracer`, moves `s` along `k`.
struct Case {
    label: &'static str,
    p: Vector3<f64>,
    k: Vector3<f64>,
    s: f64,
    /// Rotate by the seeded random rotation (off for the axis-aligned case).
    rotate: bool,
}

/// The fixed runs, in units of the squirmer radius `a = 1`. Every path stays at least `1.1 a`
/// from the tracer so that the squirmer field is the fluid's.
fn cases() -> Vec<Case> {
    let z = Vector3::z();
    vec![
        Case {
            label: "short run",
            p: Vector3::new(3.0, 2.0, -1.0),
            k: Vector3::new(1.0, -2.0, 2.0) / 3.0,
            s: 0.01,
            rotate: true,
        },
        Case {
            label: "long run",
            p: Vector3::new(1.5, 2.0, -5.0),
            k: z,
            s: 200.0,
            rotate: true,
        },
        Case {
            label: "near pass (b = 1.2a)",
            p: Vector3::new(1.2, 0.0, -10.0),
            k: z,
            s: 20.0,
            rotate: true,
        },
        Case {
            label: "tracer ahead on axis",
            p: Vector3::new(0.0, 0.0, -5.0),
            k: z,
            s: 3.0,
            rotate: true,
        },
        Case {
            label: "run ends near tracer",
            p: Vector3::new(0.6, -0.8, -7.0),
            k: z,
            s: 6.5,
            rotate: true,
        },
        Case {
            label: "axis-aligned k = x",
            p: Vector3::new(-4.0, 2.0, 0.0),
            k: Vector3::x(),
            s: 6.0,
            rotate: false,
        },
    ]
}

/// Compare both closed forms with quadrature on the fixed runs. `seed` picks one random
/// rotation applied to every case except the axis-aligned one, so repeated calls with
/// different seeds exercise different coordinates. The squirmer is `a = V = 1`, `β = 2`
/// (the paper's value). Returns two rows (far field, squirmer) per case.
pub fn kernel_selfcheck(seed: u64) -> Vec<SelfCheckRow> {
    let mut rng = stream(seed, Purpose::SelfCheck, 0);
    let axis = Unit::new_normalize(unit_vector(&mut rng));
    let angle = std::f64::consts::TAU * rng.random::<f64>();
    let rot = Rotation3::from_axis_angle(&axis, angle);
    let sq = Squirmer::new(&SwimmerParams {
        radius: 1.0,
        speed: 1.0,
        beta: 2.0,
    });
    let opts = QuadOptions {
        rel_tol: 1e-13,
        ..QuadOptions::default()
    };
    let mut rows = Vec::new();
    for c in cases() {
        let (p, k) = if c.rotate {
            (rot * c.p, (rot * c.k).normalize())
        } else {
            (c.p, c.k)
        };
        let closed = far_field::run_displacement(&p, &k, c.s);
        let q = integrate_vec(
            |t| far_field::stresslet_velocity(&(p + k * t), &k),
            0.0,
            c.s,
            &opts,
        );
        rows.push(row(c.label, "far_field", closed, &q));

        let closed = sq.fixed_tracer_displacement(&p, &k, c.s);
        // dt = dσ / V; the field point (tracer) relative to the swimmer is −(p + σk).
        let q = integrate_vec(
            |t| sq.velocity(&(-(p + k * t)), &k) / sq.speed,
            0.0,
            c.s,
            &opts,
        );
        rows.push(row(c.label, "squirmer", closed, &q));
    }
    rows
}

fn row(
    case: &'static str,
    kernel: &'static str,
    closed: Vector3<f64>,
    q: &quadrature::Quadrature<Vector3<f64>>,
) -> SelfCheckRow {
    let qn = q.value.norm();
    let denom = if qn > 0.0 { qn } else { f64::MIN_POSITIVE };
    let finite = |x: f64| if x.is_finite() { x } else { f64::MAX };
    SelfCheckRow {
        case,
        kernel,
        closed_norm: closed.norm(),
        rel_diff: finite((closed - q.value).norm() / denom),
        quad_rel_error: finite(if q.converged {
            q.error / denom
        } else {
            f64::MAX
        }),
        evaluations: q.evaluations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_row_passes_for_two_seeds() {
        for seed in [1, 2] {
            let rows = kernel_selfcheck(seed);
            assert_eq!(rows.len(), 12);
            for r in &rows {
                assert!(r.ok(), "{}\n{r}", SelfCheckRow::HEADER);
            }
            let table = format_table(&rows);
            assert_eq!(table.lines().count(), 14);
            assert!(
                table.ends_with("all 12 checks passed (rel diff ≤ 1e-10)"),
                "{table}"
            );
        }
    }
}
