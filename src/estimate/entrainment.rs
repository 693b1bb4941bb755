//! `D_entr`, the entrainment part of the split ([`super::split`]): infinite straight passes of
//! a squirmer by a moving tracer, `D_entr = (1/6) ∫ |Δ_pass(ρ)|² 2πρ dρ` in units of `n V a⁴`,
//! by quadrature ([`entrainment`]) and, as an independent check, by sampling
//! ([`entrainment_by_sampling`]).

use rand::RngExt;

use super::chain::finite_or_zero;
use crate::kernel::near_field::drift_integrals;
use crate::kernel::squirmer::Squirmer;
use crate::rng::{stream, Purpose};
use crate::stats::{Estimate, Tally};

/// How `D_entr` is computed: straight passes of length `length` over `ρ ∈ [0, rho_max]`
/// (lengths, in units of the swimmer radius when built by [`EntrainmentSettings::default_for`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EntrainmentSettings {
    /// Path length `S` (length).
    pub length: f64,
    /// Largest impact parameter (length).
    pub rho_max: f64,
}

impl EntrainmentSettings {
    /// `S = 10⁵ a`, `ρ_max = 50 a`: the README's convergence table shows `D_entr` unchanged
    /// there to `1e-5` relative (the far-field tail beyond `ρ_max` falls like `ρ_max⁻⁴`, the
    /// finite-path correction like `(ρ_max/S)²`).
    pub fn default_for(radius: f64) -> EntrainmentSettings {
        EntrainmentSettings {
            length: 1e5 * radius,
            rho_max: 50.0 * radius,
        }
    }
}

/// `D_entr` in units of `n V a⁴`, with its quadrature error.
pub fn entrainment(sq: &Squirmer, e: EntrainmentSettings, tol: f64) -> Estimate {
    let d = drift_integrals(sq, e.length, e.rho_max, tol);
    let a4 = sq.radius.powi(4);
    Estimate {
        value: d.entrainment * sq.radius.powi(4) / a4,
        stderr: d.entrainment_error,
    }
}

/// `D_entr` (units of `n V a⁴`) sampled, not integrated: `samples` straight passes of length
/// `e.length` at impact parameters `ρ` drawn with density `p(ρ) ∝ 1/(ρ + a)` on
/// `[0, e.rho_max]`, averaging `(1/6)|Δ|² 2πρ / p(ρ)`: an independent check of the quadrature.
pub fn entrainment_by_sampling(
    sq: &Squirmer,
    e: EntrainmentSettings,
    tol: f64,
    samples: u64,
    seed: u64,
) -> Estimate {
    use crate::kernel::near_field::straight_pass;
    let a = sq.radius;
    let norm = ((e.rho_max + a) / a).ln();
    let mut rng = stream(seed, Purpose::SplitBlock, u64::MAX);
    let mut t = Tally::default();
    for _ in 0..samples {
        // Inverse CDF of p(ρ) = 1/((ρ + a) ln((ρ_max + a)/a)).
        let u: f64 = rng.random();
        let rho = a * (u * norm).exp() - a;
        let p = 1.0 / ((rho + a) * norm);
        let r = straight_pass(sq, rho, e.length, tol);
        let d2 = r.dz * r.dz + r.drho * r.drho;
        t.push(finite_or_zero(
            d2 * 2.0 * std::f64::consts::PI * rho / (6.0 * p),
        ));
    }
    Estimate {
        value: t.mean(),
        stderr: t.stderr(),
    }
    .scaled(1.0 / a.powi(4))
}
