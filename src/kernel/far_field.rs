//! Far-field (stresslet) kernel: the velocity of a force-dipole swimmer and the closed-form
//! displacement of a fixed tracer by one straight run.
//!
//! # Conventions
//! Every function here takes the **swimmer's position relative to the tracer**,
//! `p = x_swimmer − x_tracer`, and the unit swimming direction `k`. The paper (and
//! `shared/docs/physics.md`) write `r = x_tracer − x_swimmer = −p`; because `A_k` is even,
//! `A_k(r) = A_k(−r)`, so the displacement formula is the same in either variable. During a run
//! of length `s` the swimmer moves `p → p + s k`.
//!
//! Results are in units of `κ/V`: multiply by `κ/V` (length², > 0 for pushers) to get a length.
//!
//! # Formula
//! `Δ = (κ/V) [A_k(p_f) − A_k(p_i)]`, `A_k(p) = k·J(p) = (k + p̂ (k·p̂)) / |p|`.
//! The paper's eq. (5) carries a minus sign; with eq. (1) as the velocity the plus sign here is
//! the one that matches quadrature of the velocity field (pinned by a test).
//!
//! # Conditioning
//! The naive difference `A_k(p_f) − A_k(p_i)` loses `log10(|p|/s)` digits for short runs. We
//! split `p = b + z k` (impact vector `b ⊥ k`, axial coordinate `z`; `b` is the same at both
//! ends), so `A_k = k G(z) + b H(z)` with `G = 1/r + z²/r³`, `H = z/r³`, and write the
//! differences `G_f − G_i`, `H_f − H_i` with the factor `s` taken out analytically. The algebra
//! is anchored at the end nearer the tracer so that neither very long runs nor runs that end
//! close to the tracer cancel. The remaining cancellation is the physical zero of the dipole
//! field on its nodal cone `3 cos²θ = 1`, where the first-order displacement vanishes.

use nalgebra::Vector3;

/// Radii below this (relative to the run's length scale) are treated as the tracer itself:
/// `A_k(0) := 0`, so a run end exactly at the tracer never emits NaN or inf. Such a run is a
/// near pass that the caller excludes or integrates separately. (1e-150, not smaller: the
/// checks compare `|p|²` with `R_ZERO²`, which must not underflow to zero.)
const R_ZERO: f64 = 1e-150;

/// Inside `[SCALE_LO, SCALE_HI]` the closed form cannot overflow (it forms `r⁶`), so the
/// rescaling path is skipped.
const SCALE_LO: f64 = 1e-45;
const SCALE_HI: f64 = 1e45;

/// Stresslet velocity per unit dipole strength, `v/κ = (3 cos²θ − 1) r̂ / r²`, at the tracer, for
/// a swimmer at relative position `p = x_swimmer − x_tracer` swimming along unit `k`.
/// `r = −p` points from the swimmer to the tracer and `cos θ = k·r̂`. Units: 1/length².
/// Returns zero at `p = 0`.
#[inline]
pub fn stresslet_velocity(p: &Vector3<f64>, k: &Vector3<f64>) -> Vector3<f64> {
    let r2 = p.norm_squared();
    if r2 < R_ZERO * R_ZERO {
        return Vector3::zeros();
    }
    let r = r2.sqrt();
    let c = -k.dot(p) / r;
    // r̂ = −p/r; divide by r and r² separately so that r³ cannot underflow to zero.
    (p / r) * (-(3.0 * c * c - 1.0) / r2)
}

/// `A_k(p) = (k + p̂ (k·p̂)) / |p|`, the Oseen tensor contracted with `k`. Units: 1/length.
/// Even in `p`. Returns zero for `|p| < 1e-150` (see [`R_ZERO`]).
#[inline]
pub fn a_k(p: &Vector3<f64>, k: &Vector3<f64>) -> Vector3<f64> {
    let r2 = p.norm_squared();
    if !(r2 >= R_ZERO * R_ZERO) {
        return Vector3::zeros();
    }
    let r = r2.sqrt();
    let inv_r = 1.0 / r;
    (k + p * (k.dot(p) / r2)) * inv_r
}

/// Displacement of a fixed tracer, in units of `κ/V`, by a straight run of length `s ≥ 0`
/// (length) that starts at `p` (swimmer relative to tracer) along unit `k`:
/// `A_k(p + s k) − A_k(p)`.
///
/// Accurate to a few ulps of `|Δ|` for every ratio `s/|p|` (tested from 1e-12 to 1e6), away from
/// the dipole's nodal cone. Finite for every finite input.
#[inline]
pub fn run_displacement(p: &Vector3<f64>, k: &Vector3<f64>, s: f64) -> Vector3<f64> {
    let m = p.amax().max(s);
    if !(m > 0.0) || !m.is_finite() {
        return Vector3::zeros();
    }
    if (SCALE_LO..=SCALE_HI).contains(&m) {
        run_displacement_scaled(p, k, s)
    } else {
        // A_k is homogeneous of degree −1: Δ(p, s) = Δ(p/m, s/m) / m.
        let inv = 1.0 / m;
        let d = run_displacement_scaled(&(p * inv), k, s * inv) * inv;
        d.map(|x| if x.is_finite() { x } else { 0.0 })
    }
}

/// The closed form for moderately scaled inputs (`max(|p|∞, s)` in `[1e-45, 1e45]`).
#[inline]
fn run_displacement_scaled(p: &Vector3<f64>, k: &Vector3<f64>, s: f64) -> Vector3<f64> {
    let zi = k.dot(p);
    let zf = zi + s;
    let b = p - k * zi;
    let b2 = b.norm_squared();
    let ri2 = p.norm_squared();
    let rf2 = b2 + zf * zf;
    let ri = ri2.sqrt();
    let rf = rf2.sqrt();
    let rmin = ri.min(rf);
    let rmax = ri.max(rf);
    if rmin < 1e-20 * rmax || s == 0.0 {
        // A run end (relatively) at the tracer: the near end dominates by ≥ 1e20, so the direct
        // difference is exact to rounding; s = 0 gives exactly zero.
        if s == 0.0 {
            return Vector3::zeros();
        }
        return a_k(&(p + k * s), k) - a_k(p, k);
    }
    let sigma = zi + zf;
    let inv_sum = 1.0 / (ri + rf);
    let q = ri2 + ri * rf + rf2;
    // Anchor the algebra at the end nearer the tracer (see the module docs).
    let (ra, za) = if ri <= rf { (ri, zi) } else { (rf, zf) };
    let ra3 = ra * ra * ra;
    let w = 1.0 / (ri2 * ri * rf2 * rf);
    let dg = s * sigma * w * (ra3 - (za * za * q + ri2 * rf2) * inv_sum);
    let dh = s * w * (ra3 - za * sigma * q * inv_sum);
    k * dg + b * dh
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_run_is_zero_and_end_at_tracer_is_finite() {
        let k = Vector3::new(0.0, 0.0, 1.0);
        let p = Vector3::new(0.3, -0.2, 0.1);
        assert_eq!(run_displacement(&p, &k, 0.0), Vector3::zeros());
        // run ends exactly at the tracer
        let p = Vector3::new(0.0, 0.0, -2.0);
        let d = run_displacement(&p, &k, 2.0);
        assert!(d.iter().all(|x| x.is_finite()));
        // run starts at the tracer
        let d = run_displacement(&Vector3::zeros(), &k, 2.0);
        assert!(d.iter().all(|x| x.is_finite()));
    }
}
