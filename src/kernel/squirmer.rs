//! Two-mode squirmer: lab-frame velocity field and the closed-form displacement of a fixed
//! tracer by one straight run.
//!
//! # Model and parameter mapping
//! A sphere of radius `a` with tangential slip `u_θ = B1 sinθ + B2 sinθ cosθ` swims at
//! `V = 2B1/3`. From [`SwimmerParams`] `(a, V, β)`:
//! `B1 = 3V/2`, `B2 = −2βV`, so the far-field dipole strength is `κ = −B2 a²/2 = β V a²`.
//! The squirmer literature's ratio "β" `= B2/B1` is a different number: it equals `−4β/3` here
//! (pushers, `β > 0`, have `B2 < 0`).
//!
//! # Conventions
//! - [`Squirmer::velocity`] takes `r = x_field − x_swimmer` (the field point relative to the
//!   swimmer centre), i.e. `r = −p` in the far-field kernel's convention.
//! - [`Squirmer::fixed_tracer_displacement`] takes `p = x_swimmer − x_tracer`, the same as
//!   [`far_field::run_displacement`]; the run moves `p → p + s e`, i.e. `r → r − s e`.
//!
//! # Closed form
//! Each term of the field is a derivative along `e` of a simple field, so the tracer
//! displacement over a run of length `s` (at speed `V`, tracer held fixed) is, with
//! `[F]ᵢᶠ = F(r_f) − F(r_i)`:
//!
//! `Δ = (κ/V)[A_e]ᵢᶠ + (a³/2)[r/r³]ᵢᶠ − (B2 a⁴/6V)[(e − 3(e·r̂) r̂)/r³]ᵢᶠ`
//!
//! using `u_src = (B1 a³/3)(3c r̂ − e)/r³ = −(B1a³/3)(e·∇)(r/r³)` and
//! `u_4 = (B2 a⁴/r⁴)((5c²−1)/2 r̂ − c e) = (B2 a⁴/6)(e·∇)((e − 3c r̂)/r³)`. Every sign is checked
//! against adaptive quadrature of [`Squirmer::velocity`] in `tests/kernels.rs`.
//! The first term is [`far_field::run_displacement`]; the near-field differences are written
//! with the factor `s` taken out analytically (as in the far-field kernel), so short runs keep
//! their relative accuracy.

use super::far_field;
use crate::swimmer::SwimmerParams;
use nalgebra::Vector3;

/// A two-mode squirmer. Lengths and speeds in the units of [`SwimmerParams`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Squirmer {
    /// Radius `a` (length), > 0.
    pub radius: f64,
    /// Swimming speed `V = 2B1/3` (length/time), > 0.
    pub speed: f64,
    /// First slip mode `B1 = 3V/2` (length/time).
    pub b1: f64,
    /// Second slip mode `B2 = −2βV` (length/time); `B2 < 0` pusher.
    pub b2: f64,
}

impl Squirmer {
    /// The squirmer with radius `a`, speed `V` and dipole strength `β` of `params`
    /// (`B1 = 3V/2`, `B2 = −2βV`).
    pub fn new(params: &SwimmerParams) -> Self {
        Self {
            radius: params.radius,
            speed: params.speed,
            b1: params.b1(),
            b2: params.b2(),
        }
    }

    /// Dipole strength `κ = −B2 a²/2` (length³/time).
    pub fn kappa(&self) -> f64 {
        -0.5 * self.b2 * self.radius * self.radius
    }

    /// Lab-frame fluid velocity (length/time) at `r = x_field − x_swimmer` for a swimmer moving
    /// along the unit vector `e`:
    ///
    /// `u = −(1/3)(a/r)³ B1 e + B1 (a/r)³ c r̂ + ((a/r)⁴ − (a/r)²) B2 P2 r̂ + (a/r)⁴ B2 c (c r̂ − e)`,
    /// `c = e·r̂`, `P2 = (3c² − 1)/2`.
    ///
    /// Inside the body (`|r| < a`, including `r = 0`) the fluid field is not defined; this
    /// returns the rigid-body velocity `V e`. On and outside the surface it is the formula
    /// above (so the field jumps by the slip velocity across `r = a`). Finite for every
    /// finite input.
    pub fn velocity(&self, r: &Vector3<f64>, e: &Vector3<f64>) -> Vector3<f64> {
        let (rn, rhat) = norm_and_unit(r);
        if rn.is_nan() || rn < self.radius {
            // rn < a, or NaN input: the body's own velocity.
            return e * self.speed;
        }
        let x = self.radius / rn; // a/r ∈ (0, 1]
        let x2 = x * x;
        let x3 = x2 * x;
        let x4 = x2 * x2;
        let c = e.dot(&rhat);
        let p2 = 0.5 * (3.0 * c * c - 1.0);
        let radial = self.b1 * x3 * c + (x4 - x2) * self.b2 * p2 + x4 * self.b2 * c * c;
        let along = -self.b1 * x3 / 3.0 - x4 * self.b2 * c;
        rhat * radial + e * along
    }

    /// Displacement (length) of a tracer held fixed while the swimmer makes a straight run of
    /// length `s ≥ 0` (length) along unit `e`, starting at `p = x_swimmer − x_tracer`
    /// (the far-field convention; the run moves `p → p + s e`). See the module docs for the
    /// formula. The path is assumed to stay outside the body (`|p + σe| ≥ a` for
    /// `σ ∈ [0, s]`); otherwise the value is the formula's, with no physical meaning.
    ///
    /// A run end exactly at the tracer contributes zero (as in the far-field kernel); the
    /// result is finite for every finite input (components that would overflow are set to 0).
    pub fn fixed_tracer_displacement(
        &self,
        p: &Vector3<f64>,
        e: &Vector3<f64>,
        s: f64,
    ) -> Vector3<f64> {
        // κ/V = −B2 a²/(2V), applied one factor of a at a time: a² alone underflows for
        // a ≲ 1e-154 although the product with the kernel (∝ 1/length) is representable.
        let far = far_field::run_displacement(p, e, s)
            * self.radius
            * self.radius
            * (-0.5 * self.b2 / self.speed);
        let near = self.near_displacement(&(-p), e, s);
        let d = far + near;
        d.map(|x| if x.is_finite() { x } else { 0.0 })
    }

    /// `(a³/2)[r/r³]ᵢᶠ − (B2 a⁴/6V)[(e − 3c r̂)/r³]ᵢᶠ` with `r_f = r_i − s e`.
    fn near_displacement(&self, ri: &Vector3<f64>, e: &Vector3<f64>, s: f64) -> Vector3<f64> {
        let m = ri.amax().max(s);
        if !m.is_finite() || m <= 0.0 || s == 0.0 {
            return Vector3::zeros();
        }
        // Scale lengths by a power of two near m (exact), so that r¹⁰ products cannot
        // overflow; [r/r³] is homogeneous of degree −2 and [Q] of degree −3.
        let scale = pow2_near(m);
        let inv = 1.0 / scale;
        let (g2, g3) = near_differences(&(ri * inv), e, s * inv);
        let t = self.radius * inv; // a in scaled units
        let c3 = 0.5 * t * t * t;
        let c4 = -self.b2 / (6.0 * self.speed) * t * t * t * t;
        (g2 * c3 + g3 * c4) * scale
    }
}

/// `(|r|, r̂)` without overflow or underflow in `|r|²`; `r̂ = 0` for `r = 0`.
fn norm_and_unit(r: &Vector3<f64>) -> (f64, Vector3<f64>) {
    let m = r.amax();
    if !m.is_finite() || m <= 0.0 {
        return (if m.is_nan() { f64::NAN } else { m }, Vector3::zeros());
    }
    if (1e-150..=1e150).contains(&m) {
        let n = r.norm();
        (n, r / n)
    } else {
        let q = r / m;
        let n = q.norm();
        (n * m, q / n)
    }
}

/// The largest power of two `≤ m` for finite `m > 0` (`2⁻¹⁰²²` for subnormal `m`): the
/// exponent bits of `m` with a zero mantissa, so scaling by it is exact.
fn pow2_near(m: f64) -> f64 {
    if m < f64::MIN_POSITIVE {
        return f64::MIN_POSITIVE;
    }
    f64::from_bits(m.to_bits() & 0x7FF0_0000_0000_0000)
}

/// `([r/r³]ᵢᶠ, [(e − 3c r̂)/r³]ᵢᶠ)` for `r_f = r_i − s e`, inputs scaled to `max ≈ 1`.
///
/// With `r = b + z e` (impact `b ⊥ e`, the same at both ends, `z_f = z_i − s`):
/// `r/r³ = b r⁻³ + e z r⁻³` and `(e − 3c r̂)/r³ = e (r⁻³ − 3z² r⁻⁵) − 3 b z r⁻⁵`, so only the
/// differences `[zᵐ r⁻ⁿ]ᵢᶠ` are needed. They are written with the factor `s` taken out:
/// `r_f⁻ⁿ − r_i⁻ⁿ = (r_i − r_f) Σⱼ r_iʲ r_fⁿ⁻¹⁻ʲ / (r_iⁿ r_fⁿ)`, `r_i − r_f = s (z_i + z_f)/(r_i + r_f)`,
/// `z_f − z_i = −s`, `z_f² − z_i² = −s (z_i + z_f)`, and
/// `[zᵐ r⁻ⁿ] = z_nearᵐ [r⁻ⁿ] + [zᵐ] r_far⁻ⁿ`, anchored at the end nearer the tracer (its
/// `zᵐ` multiplies `[r⁻ⁿ]`, the far end's `r⁻ⁿ` multiplies `[zᵐ]`) so that neither short runs
/// nor runs ending near the tracer cancel.
fn near_differences(ri: &Vector3<f64>, e: &Vector3<f64>, s: f64) -> (Vector3<f64>, Vector3<f64>) {
    let rf_vec = ri - e * s;
    let r_i = ri.norm();
    let r_f = rf_vec.norm();
    let (rmin, rmax) = (r_i.min(r_f), r_i.max(r_f));
    if rmin < 1e-20 * rmax {
        // An end (relatively) at the tracer dominates by ≥ 1e20: the direct difference is exact
        // to rounding. An end exactly at the tracer contributes zero, as in the far field.
        return (
            dipole_src(&rf_vec) - dipole_src(ri),
            dipole_q(&rf_vec, e) - dipole_q(ri, e),
        );
    }
    let zi = e.dot(ri);
    let zf = zi - s;
    let b = ri - e * zi;
    let sigma = zi + zf;
    let dr = s * sigma / (r_i + r_f); // r_i − r_f
    let (ri2, rf2) = (r_i * r_i, r_f * r_f);
    let (ri3, rf3) = (ri2 * r_i, rf2 * r_f);
    let (ri5, rf5) = (ri3 * ri2, rf3 * rf2);
    // [r⁻³], [r⁻⁵]
    let d3 = dr * (ri2 + r_i * r_f + rf2) / (ri3 * rf3);
    let d5 = dr * (ri2 * ri2 + ri3 * r_f + ri2 * rf2 + r_i * rf3 + rf2 * rf2) / (ri5 * rf5);
    let (z_near, far3, far5) = if r_i <= r_f {
        (zi, 1.0 / rf3, 1.0 / rf5)
    } else {
        (zf, 1.0 / ri3, 1.0 / ri5)
    };
    let z1_r3 = z_near * d3 - s * far3; // [z r⁻³]
    let z1_r5 = z_near * d5 - s * far5; // [z r⁻⁵]
    let z2_r5 = z_near * z_near * d5 - s * sigma * far5; // [z² r⁻⁵]
    let g2 = b * d3 + e * z1_r3;
    let g3 = e * (d3 - 3.0 * z2_r5) - b * (3.0 * z1_r5);
    (g2, g3)
}

/// `r/r³` (zero at `r = 0`).
fn dipole_src(r: &Vector3<f64>) -> Vector3<f64> {
    let r2 = r.norm_squared();
    if r2 < 1e-300 {
        return Vector3::zeros();
    }
    r / (r2 * r2.sqrt())
}

/// `(e − 3(e·r̂) r̂)/r³` (zero at `r = 0`).
fn dipole_q(r: &Vector3<f64>, e: &Vector3<f64>) -> Vector3<f64> {
    let r2 = r.norm_squared();
    if r2 < 1e-300 {
        return Vector3::zeros();
    }
    let r3 = r2 * r2.sqrt();
    (e - r * (3.0 * e.dot(r) / r2)) / r3
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameter_mapping() {
        let sq = Squirmer::new(&SwimmerParams {
            radius: 2.0,
            speed: 3.0,
            beta: 0.5,
        });
        assert_eq!(sq.b1, 4.5);
        assert_eq!(sq.b2, -3.0);
        // κ = β V a² = 6
        assert!((sq.kappa() - 6.0).abs() < 1e-15);
        let v = sq.velocity(&Vector3::zeros(), &Vector3::z());
        assert_eq!(v, Vector3::new(0.0, 0.0, 3.0));
    }
}
