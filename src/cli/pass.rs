//! `stir pass`: straight passes of one squirmer past a tracer, integrated in the full squirmer
//! field with the tracer moving, and (`--drift`) the drift volume and entrainment integral.

use std::io::Write;
use std::time::Instant;

use anyhow::Result;
use clap::Args;

use stir::kernel::near_field::{
    drift_integrals, straight_pass, summary, DriftRow, PassParams, PassRow, DEFAULT_TOLERANCE,
};
use stir::kernel::squirmer::Squirmer;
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

/// A `stir pass` flag out of its range: the library's check ([`PassParams::validate`]) under
/// the flag's name.
#[derive(Debug, thiserror::Error)]
#[error("command line: {flag} = {value}: {rule}")]
pub struct PassError {
    flag: String,
    value: String,
    rule: String,
}

impl stir::Classify for PassError {
    fn class(&self) -> stir::ErrorClass {
        stir::ErrorClass::BadInput
    }
}

impl PassArgs {
    fn params(&self) -> PassParams {
        PassParams {
            beta: self.beta,
            radius: self.radius,
            speed: self.speed,
            length: self.length,
            rho: self.rho.clone(),
            tolerance: self.tolerance,
            rho_max: self.rho_max,
            drift: self.drift,
        }
    }

    fn validate(&self) -> Result<f64, PassError> {
        self.params().validate().map_err(|e| PassError {
            flag: format!("--{}", e.name.replace('_', "-")),
            value: e.value,
            rule: e.rule,
        })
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
