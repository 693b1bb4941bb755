//! `stir pass`: straight passes of one squirmer past a tracer, integrated in the full squirmer
//! field with the tracer moving, and (`--drift`) the drift volume and entrainment integral.

use std::io::Write;
use std::time::Instant;

use anyhow::Result;
use clap::Args;

use stir::kernel::near_field::{
    drift_integrals, straight_pass, summary, DriftRow, PassRow, DEFAULT_TOLERANCE, TOL_MAX, TOL_MIN,
};
use stir::kernel::squirmer::Squirmer;
use stir::scene::error::fmt_num;
use stir::swimmer::SwimmerParams;

/// `stir pass`.
#[derive(Args)]
pub struct PassArgs {
    /// Dimensionless dipole strength β = κ/(V a²); > 0 pusher, < 0 puller.
    #[arg(long, default_value_t = 2.0, allow_hyphen_values = true)]
    beta: f64,
    /// Impact parameters ρ of the tracer's start (length), comma separated.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    rho: Vec<f64>,
    /// Path length S: the swimmer moves from z = −S/2 to z = +S/2 past the tracer (length).
    #[arg(long, default_value_t = 1000.0, allow_hyphen_values = true)]
    length: f64,
    /// Swimmer radius a (length).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    radius: f64,
    /// Swimming speed V (length/time).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    speed: f64,
    /// Integrator tolerance (relative).
    #[arg(long, default_value_t = DEFAULT_TOLERANCE, allow_hyphen_values = true)]
    tolerance: f64,
    /// Also the drift volume ∫Δz 2πρ dρ and the entrainment integral (1/6)∫|Δ|² 2πρ dρ over
    /// ρ ∈ [0, --rho-max].
    #[arg(long)]
    drift: bool,
    /// Largest ρ of the drift integrals (length); default 30 a.
    #[arg(long, allow_hyphen_values = true)]
    rho_max: Option<f64>,
    /// CSV rows instead of a summary.
    #[arg(long)]
    csv: bool,
}

/// A `stir pass` flag out of its range.
#[derive(Debug, thiserror::Error)]
#[error("command line: {flag} = {value}: {rule}")]
pub struct PassError {
    flag: &'static str,
    value: String,
    rule: String,
}

impl stir::Classify for PassError {
    fn class(&self) -> stir::ErrorClass {
        stir::ErrorClass::BadInput
    }
}

fn check(ok: bool, flag: &'static str, x: f64, rule: impl Into<String>) -> Result<(), PassError> {
    if ok {
        Ok(())
    } else {
        Err(PassError {
            flag,
            value: fmt_num(x),
            rule: rule.into(),
        })
    }
}

impl PassArgs {
    fn validate(&self) -> Result<f64, PassError> {
        let b = self.beta;
        check(
            b.is_finite() && b.abs() <= 1e6,
            "--beta",
            b,
            "must be a finite number with |beta| ≤ 1e6",
        )?;
        for (flag, x) in [
            ("--radius", self.radius),
            ("--speed", self.speed),
            ("--length", self.length),
        ] {
            check(
                x.is_finite() && x > 0.0,
                flag,
                x,
                "must be a finite number > 0",
            )?;
        }
        for &r in &self.rho {
            check(
                r.is_finite() && r >= 0.0,
                "--rho",
                r,
                "must be a finite number ≥ 0",
            )?;
        }
        let t = self.tolerance;
        check(
            t.is_finite() && (TOL_MIN..=TOL_MAX).contains(&t),
            "--tolerance",
            t,
            format!(
                "must be a relative tolerance in [{}, {}]",
                fmt_num(TOL_MIN),
                fmt_num(TOL_MAX)
            ),
        )?;
        let rho_max = self.rho_max.unwrap_or(30.0 * self.radius);
        check(
            rho_max.is_finite() && rho_max > 0.0,
            "--rho-max",
            rho_max,
            "must be a finite number > 0",
        )?;
        if self.rho.is_empty() && !self.drift {
            return Err(PassError {
                flag: "--rho",
                value: "(none)".into(),
                rule: "give impact parameters (--rho 0.5,1,2) or --drift".into(),
            });
        }
        Ok(rho_max)
    }
}

/// `stir pass`.
pub fn cmd_pass(a: PassArgs) -> Result<()> {
    let rho_max = a.validate()?;
    let sq = Squirmer::new(&SwimmerParams {
        radius: a.radius,
        speed: a.speed,
        beta: a.beta,
    });
    let rows: Vec<PassRow> = a
        .rho
        .iter()
        .map(|&rho| {
            let t0 = Instant::now();
            let p = straight_pass(&sq, rho, a.length, a.tolerance);
            PassRow::new(a.beta, &p, t0.elapsed().as_secs_f64())
        })
        .collect();
    let drift = a.drift.then(|| {
        let t0 = Instant::now();
        let d = drift_integrals(&sq, a.length, rho_max, a.tolerance);
        DriftRow::new(&d, t0.elapsed().as_secs_f64())
    });
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if a.csv {
        if !rows.is_empty() {
            stir::output::write_csv_to(&mut out, &rows)?;
        }
        if let Some(d) = &drift {
            stir::output::write_csv_to(&mut out, &[d])?;
        }
    } else {
        write!(out, "{}", summary(&sq, &rows, drift.as_ref()))?;
    }
    Ok(())
}
