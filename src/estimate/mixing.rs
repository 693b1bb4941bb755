//! How fast a swimmer's position forgets where it was, in a periodic box: the bound on the
//! run–run correlations that lets the automatic chain stop early when runs are long.
//!
//! # The bound
//! With uniform tumbles each run's direction and length `(k_j, s_j)` are independent of
//! everything before, so the run starts `x_j` (relative to the tracer, folded into the cube)
//! form a Markov chain, and run `j`'s displacement `Δ_j = F(x_j, k_j, s_j)` (far field,
//! folded, zeroed by the exclusion) depends on the past only through `x_j`. For a lag
//! `l ≥ 1`, conditioning on everything up to `x_l` and then on `x_1`:
//!
//! `C_l = E[Δ_0·Δ_l] = E[a(x_1) · (P^{l−1} m)(x_1)]`, with `m(x) = E[F(x, k, s)]`,
//! `a(y) = E[Δ_0 | x_1 = y]` and `P` the chain's transition operator.
//!
//! The expectation is over the start `x_0` uniform in the cube (the integral of the estimator
//! divided by the volume); `x_1` is then uniform too. In a periodic box the fold is a
//! translation of the torus, so `P` is the convolution with the law of `s k`: diagonal in
//! Fourier modes `e^{iq·x}`, `q = 2πn/L`, `n ∈ ℤ³`, with real eigenvalues
//! `μ(q) = E_s[sin(|q|s)/(|q|s)]`. `m` has no `q = 0` mode: the point reflection through the
//! tracer maps the run `(x, k)` to `(−x, −k)` and the displacement to its opposite (the dipole
//! field is odd in position and even in direction; the cube, the fold and the exclusion are
//! symmetric), so `m` averages to zero. Hence, with `μ* = max_{n ≠ 0} |μ(2πn/L)|` and
//! `‖a‖² ≤ E|Δ|²`, `‖m‖² ≤ E|Δ|²` (Jensen),
//!
//! `|C_l| ≤ μ*^{l−1} E|Δ|²`, and the lags after `m` add at most `2 E|Δ|² μ*^m / (1 − μ*)`
//!
//! to the long-time value, against its single-run part `E|Δ|²`: a relative tail of at most
//! [`tail_bound`]` = 2 μ*^m/(1 − μ*)` of `D₁`.
//!
//! `μ*` is `max_n |sinc(2π|n| λ/L)|` for fixed runs (`|n|²` runs over the sums of three
//! squares; `|sinc x| ≤ 1/x` ends the search) and `arctan(x)/x` at `x = 2πλ̄/L` for
//! exponential runs (decreasing in `x`, so `|n| = 1`). It is small once runs are longer than
//! the box (0.091 at `λ = L` for fixed runs, 0.22 for exponential ones; 0.009 and 0.025 at
//! `λ = 10 L`) and close to 1 for short runs (`1 − (2πλ/L)²/6`), where the bound says
//! nothing and the automatic chain keeps its measured length.
//!
//! The argument needs uniform tumbles (with a memory the state is `(x, k)`, and `P` is not a
//! convolution) and the periodic convention (the antipodal fold is not a translation).

use std::f64::consts::PI;

use crate::swimmer::RunLaw;

/// The largest `|μ(q)|` over the nonzero wave vectors `q = 2πn/L` of a periodic box of side
/// `side` (length), for runs of law `law`: how much of a position's non-uniform part survives
/// one run (see the module docs). In `[0, 1]`; 1 when it cannot be bounded below 1 (infinite
/// runs, a degenerate box).
pub fn second_eigenvalue(law: &RunLaw, side: f64) -> f64 {
    let (lambda, fixed) = match *law {
        RunLaw::Fixed(l) => (l, true),
        RunLaw::Exponential(l) => (l, false),
        RunLaw::Infinite => return 1.0,
    };
    let r = lambda / side;
    if !(r.is_finite() && r > 0.0) {
        return 1.0;
    }
    if !fixed {
        let x = 2.0 * PI * r;
        return (x.atan() / x).clamp(0.0, 1.0);
    }
    // Fixed runs: the maximum over the shells |n|² = N of |sinc(2π√N r)|; |sinc x| ≤ 1/x, so
    // no shell past the one where 1/x falls below the maximum so far can raise it. Short runs
    // need many shells; past `MAX_SHELLS` the remaining ones are bounded by 1/x.
    const MAX_SHELLS: u64 = 1 << 20;
    let mut best = 0.0f64;
    for n2 in 1..=MAX_SHELLS {
        let x = 2.0 * PI * (n2 as f64).sqrt() * r;
        if 1.0 / x <= best {
            return best;
        }
        if sum_of_three_squares(n2) {
            best = best.max((x.sin() / x).abs());
        }
    }
    let x = 2.0 * PI * (MAX_SHELLS as f64).sqrt() * r;
    best.max(1.0 / x).min(1.0)
}

/// Whether `n` is a sum of three squares (Legendre: unless `n = 4^a (8b + 7)`).
fn sum_of_three_squares(mut n: u64) -> bool {
    while n > 0 && n.is_multiple_of(4) {
        n /= 4;
    }
    n % 8 != 7
}

/// The relative tail `2 μ^m / (1 − μ)` of `D₁` that the lags after `m` can add at most, for a
/// second eigenvalue `mu` ([`second_eigenvalue`]); ∞ when `mu ≥ 1`.
pub fn tail_bound(mu: f64, m: u32) -> f64 {
    if mu >= 1.0 {
        return f64::INFINITY;
    }
    2.0 * mu.powi(m as i32) / (1.0 - mu)
}

/// The fewest lags `m ≤ cap` whose [`tail_bound`] is at most `tolerance`, or `None` when even
/// `cap` lags leave more.
pub fn lags_for(mu: f64, tolerance: f64, cap: u32) -> Option<u32> {
    (0..=cap).find(|&m| tail_bound(mu, m) <= tolerance)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_squares() {
        let not: Vec<u64> = (1..40).filter(|&n| !sum_of_three_squares(n)).collect();
        assert_eq!(not, vec![7, 15, 23, 28, 31, 39]);
    }

    #[test]
    fn eigenvalue_against_a_brute_force_lattice_sum() {
        // Every n in a cube of half-width 40, for fixed runs of λ/L from 0.3 to 10: the
        // shells and the 1/x cut find the same maximum.
        for r in [0.3, 0.55, 1.0, 1.7, 3.0, 10.0] {
            let mut best = 0.0f64;
            for i in -40i64..=40 {
                for j in -40i64..=40 {
                    for k in -40i64..=40 {
                        let n2 = (i * i + j * j + k * k) as f64;
                        if n2 > 0.0 {
                            let x = 2.0 * PI * n2.sqrt() * r;
                            best = best.max((x.sin() / x).abs());
                        }
                    }
                }
            }
            let mu = second_eigenvalue(&RunLaw::Fixed(r), 1.0);
            assert!((mu - best).abs() <= 1e-15, "λ/L = {r}: {mu} vs {best}");
        }
        // Exponential runs: E[sinc(qs)] by quadrature of the exponential law at |n| = 1.
        for r in [0.5, 1.0, 10.0] {
            let q = 2.0 * PI / 1.0;
            let n = 200_000;
            let h = 60.0 * r / n as f64;
            let f = |s: f64| {
                (-s / r).exp() / r
                    * if s > 0.0 {
                        (q * s).sin() / (q * s)
                    } else {
                        1.0
                    }
            };
            let mut sum = 0.5 * (f(0.0) + f(60.0 * r));
            for i in 1..n {
                sum += f(i as f64 * h);
            }
            let quad = sum * h;
            let mu = second_eigenvalue(&RunLaw::Exponential(r), 1.0);
            assert!((mu - quad).abs() < 1e-6, "λ/L = {r}: {mu} vs {quad}");
        }
    }

    #[test]
    fn short_runs_and_degenerate_cases_give_no_bound() {
        assert!(second_eigenvalue(&RunLaw::Fixed(0.01), 1.0) > 0.99);
        assert_eq!(second_eigenvalue(&RunLaw::Infinite, 1.0), 1.0);
        assert_eq!(second_eigenvalue(&RunLaw::Fixed(0.0), 1.0), 1.0);
        assert_eq!(lags_for(0.999, 1e-5, 16), None);
        assert_eq!(tail_bound(1.0, 5), f64::INFINITY);
        // λ = L, fixed: μ* = |sinc(2π√3)| = 0.0912, and 6 lags leave less than 1e-5 of D₁.
        let mu = second_eigenvalue(&RunLaw::Fixed(1.0), 1.0);
        let x = 2.0 * PI * 3f64.sqrt();
        assert!((mu - (x.sin() / x).abs()).abs() < 1e-15);
        assert_eq!(lags_for(mu, 1e-5, 16), Some(6));
    }
}
