//! The squirmer's flow in the swimmer's meridional plane: lab- and swimmer-frame velocity,
//! the Stokes stream function `ψ`, the off-body stagnation point and the region of closed
//! streamlines.
//!
//! # Coordinates and units
//! `z` is the axial coordinate along the swimming direction `k` and `ρ ≥ 0` the distance from
//! the axis, both of the field point relative to the swimmer centre (`r = x − x_swimmer`,
//! [`Squirmer::velocity`]'s convention). The public functions take and return dimensional
//! quantities (lengths, length/time, length³/time). Internally `Flow` works in units
//! `a = V = 1` (lengths in `a`, times in `a/V`), where the force-free squirmer has
//! `B1/V = 3/2` and the only parameter is `b2 = B2/V = −2β`.
//!
//! The formulas below also accept `ρ < 0`: they are then the Cartesian `(x, z)` components of
//! the field in the whole meridional plane (the field is odd in `ρ` in its `ρ` component and
//! even in its `z` component), so a path that crosses the axis needs no special case.
//!
//! # Stream function
//! With `θ` measured from `k`, `u_r = (1/(r² sinθ)) ∂ψ/∂θ`, `u_θ = −(1/(r sinθ)) ∂ψ/∂r`
//! (equivalently `u_z = (1/ρ) ∂ψ/∂ρ`, `u_ρ = −(1/ρ) ∂ψ/∂z`), the swimmer-frame stream function
//! is
//!
//! `ψ(r, θ) = sin²θ [ (B1/3) a³/r − (V/2) r² + (B2/2)(a⁴/r² − a²) cosθ ]`,
//!
//! i.e. `ψ = ρ² [ (B1/3) a³/r³ − V/2 + (B2/2)(a⁴/r² − a²) z/r³ ]`: source dipole, the uniform
//! stream `−V k` and the `B2` mode. It vanishes on the axis and, for `V = 2B1/3`, on the body
//! `r = a`. Every term is checked against [`Squirmer::velocity`] minus `V k` by finite
//! differences in `tests/near_field.rs`.
//!
//! # Closed streamlines
//! Writing `ψ = (ρ²/r³)·f`, `f = −(V/2)(r³ − a³) − (B2/2) a² (r² − a²) z/r²`, the sign of `ψ` off
//! the axis is that of `f`; with `c = cosθ`, `x = r/a > 1`,
//!
//! `ψ > 0  ⇔  −B2 c / V > F(x),  F(x) = x (x² + x + 1)/(x + 1)`,
//!
//! and `F` increases from `F(1) = 3/2` to `∞`. So `{ψ > 0}` is a bounded region attached to the
//! body between the axis and the polar angle where the slip `B1 sinθ + B2 sinθ cosθ` reverses
//! (`c = −B1/B2`), non-empty iff `|B2| > B1` (`|β| > 3/4`): in front of the body for pushers
//! (`B2 < 0`), behind it for pullers. Its level sets are the closed streamlines; its boundary
//! `ψ = 0` is the body, the axis segment from the pole to the stagnation point at
//! `F(x_s) = |B2|/V`, and the separatrix.

use crate::kernel::squirmer::Squirmer;

/// `|z|` or `|ρ|` beyond which (in units of `a`) the lab velocity is returned as zero: the
/// largest term there is `|B2| (a/r)² ≲ 10⁻²⁰⁰ V`, and squaring such coordinates would
/// overflow.
const FAR_COORD: f64 = 1e100;

/// Inside this radius (units of `a`) the analytic field is evaluated at `r = R_EVAL_MIN` on the
/// same ray: only trial stages of steps that the integrator rejects land this deep inside the
/// body, and the field must stay finite there (it is singular at `r = 0`).
const R_EVAL_MIN: f64 = 0.5;

/// The force-free squirmer in units `a = V = 1`: `B1 = 3/2`, `B2 = b2` (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Flow {
    /// `B2/V = −2β` (dimensionless).
    pub b2: f64,
}

/// `B1/V` of a force-free squirmer (`V = 2B1/3`).
pub(crate) const B1: f64 = 1.5;

impl Flow {
    /// The dimensionless flow of `sq` (`b2 = B2/V`; `B1/V = 3/2` by force balance, as
    /// [`Squirmer::new`] sets it).
    pub fn new(sq: &Squirmer) -> Self {
        Self {
            b2: sq.b2 / sq.speed,
        }
    }

    /// Lab-frame velocity `(u_ρ, u_z)` (units of `V`) at `(ρ, z)` (units of `a`): the same
    /// formula as [`Squirmer::velocity`], written in the meridional plane. Evaluated on the
    /// analytic field for `r ≥ a/2` (also inside the body, so that trial stages see a smooth
    /// field), at `r = a/2` on the same ray below that.
    #[inline]
    pub fn lab_velocity(&self, rho: f64, z: f64) -> [f64; 2] {
        if rho.abs() > FAR_COORD || z.abs() > FAR_COORD {
            return [0.0, 0.0];
        }
        let r = rho.hypot_fast(z);
        let (c, s, x) = if r >= R_EVAL_MIN {
            (z / r, rho / r, 1.0 / r)
        } else if r > 0.0 {
            (z / r, rho / r, 1.0 / R_EVAL_MIN)
        } else {
            (1.0, 0.0, 1.0 / R_EVAL_MIN)
        };
        let x2 = x * x;
        let x3 = x2 * x;
        let x4 = x2 * x2;
        let p2 = 0.5 * (3.0 * c * c - 1.0);
        // Squirmer::velocity: u = radial r̂ + along k.
        let radial = B1 * x3 * c + (x4 - x2) * self.b2 * p2 + x4 * self.b2 * c * c;
        let along = -B1 * x3 / 3.0 - x4 * self.b2 * c;
        [radial * s, radial * c + along]
    }

    /// Swimmer-frame velocity `(w_ρ, w_z) = (u_ρ, u_z − 1)` (units of `V`).
    #[inline]
    pub fn swimmer_velocity(&self, rho: f64, z: f64) -> [f64; 2] {
        let [ur, uz] = self.lab_velocity(rho, z);
        [ur, uz - 1.0]
    }

    /// Stream function `ψ` (units `V a²`) at `(ρ, z)` (units of `a`), written so that it
    /// vanishes to rounding on the body: `ψ = −(ρ²/r³)[(r³ − 1)/2 + (b2/2)(r² − 1) z/r²]`.
    pub fn psi(&self, rho: f64, z: f64) -> f64 {
        if rho == 0.0 {
            return 0.0;
        }
        if rho.abs() > FAR_COORD || z.abs() > FAR_COORD {
            // ψ → −ρ²/2 (the uniform stream); finite as long as ρ² is.
            return -0.5 * rho * rho;
        }
        let r2m1 = rho.mul_add(rho, z.mul_add(z, -1.0)); // r² − 1, one rounding
        let r = (1.0 + r2m1).max(0.0).sqrt();
        if r == 0.0 {
            return 0.0;
        }
        let rm1 = r2m1 / (r + 1.0); // r − 1
        let r3m1 = rm1 * (r * r + r + 1.0); // r³ − 1
        let f = 0.5 * r3m1 + 0.5 * self.b2 * r2m1 * z / (r * r);
        -(rho * rho / (r * r * r)) * f
    }

    /// Whether `|B2| > B1`, i.e. an off-body stagnation point and closed streamlines exist.
    pub fn has_closed_region(&self) -> bool {
        self.b2.abs() > B1
    }

    /// The signed axial position `z_s` (units of `a`, `|z_s| > 1`) of the off-body stagnation
    /// point: the root of `F(x) = |b2|`, in front (`z_s > 0`) for pushers, behind for pullers.
    /// `None` for `|b2| ≤ 3/2`.
    pub fn stagnation_point(&self) -> Option<f64> {
        if !self.has_closed_region() || !self.b2.is_finite() {
            return None;
        }
        let x = f_inverse(self.b2.abs());
        Some(if self.b2 < 0.0 { x } else { -x })
    }

    /// Whether `(ρ, z)` lies in the region of closed streamlines (`ψ > 0`) or on the axis
    /// segment between the body and the stagnation point (the part of its boundary that is
    /// carried along with the swimmer for ever). Uses the form `−b2 c > F(r)`, which is free of
    /// the cancellation in `ψ` next to the body.
    pub fn in_closed_region(&self, rho: f64, z: f64) -> bool {
        if !self.has_closed_region() {
            return false;
        }
        let r = rho.hypot(z);
        if r.is_nan() || r <= 1.0 || r.is_infinite() {
            return false;
        }
        -self.b2 * (z / r) > f_of(r)
    }

    /// The polar angle's cosine `c = −B1/B2` where the slip reverses, the surface end of the
    /// separatrix; `None` without closed streamlines.
    pub fn separatrix_foot(&self) -> Option<f64> {
        self.has_closed_region().then(|| -B1 / self.b2)
    }

    /// The widest point of the closed region: `max ρ` over the separatrix (units of `a`),
    /// with its `z`. `None` without closed streamlines.
    pub fn closed_region_width(&self) -> Option<(f64, f64)> {
        let c0 = self.separatrix_foot()?.abs();
        let q = self.b2.abs();
        // On the separatrix r(c) = F⁻¹(q|c|), ρ = r √(1 − c²); unimodal in |c| ∈ [c0, 1]
        // (zero width at the axis, √(1 − c0²) at the foot, one maximum in between).
        let width = |c: f64| f_inverse(q * c) * (1.0 - c * c).max(0.0).sqrt();
        let c = golden_max(width, c0, 1.0, 80);
        let r = f_inverse(q * c);
        let z = if self.b2 < 0.0 { r * c } else { -r * c };
        Some((width(c), z))
    }
}

impl Flow {
    /// The centre of the closed-streamline region (the vortex ring's core, where `ψ` is
    /// largest and the swimmer-frame velocity vanishes), `(ρ, z)` in units of `a`; `None`
    /// without closed streamlines. Nested golden-section searches in `(|cosθ|, r)`, about
    /// 3000 evaluations of `ψ`.
    pub fn vortex_centre(&self) -> Option<[f64; 2]> {
        let c0 = self.separatrix_foot()?.abs();
        let q = self.b2.abs();
        let side = if self.b2 < 0.0 { 1.0 } else { -1.0 };
        let psi_at = |r: f64, c: f64| {
            let s = (1.0 - c * c).max(0.0).sqrt();
            self.psi(r * s, side * r * c)
        };
        let best_r = |c: f64| golden_max(|r| psi_at(r, c), 1.0, f_inverse(q * c), 40);
        let c = golden_max(|c| psi_at(best_r(c), c), c0, 1.0, 40);
        let r = best_r(c);
        Some([r * (1.0 - c * c).max(0.0).sqrt(), side * r * c])
    }
}

/// The maximizer of a unimodal `f` on `[lo, hi]` by `n` golden-section steps.
fn golden_max(f: impl Fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> f64 {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut lo, mut hi) = (lo, hi);
    let (mut m1, mut m2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (f(m1), f(m2));
    for _ in 0..n {
        if f1 >= f2 {
            hi = m2;
            m2 = m1;
            f2 = f1;
            m1 = hi - g * (hi - lo);
            f1 = f(m1);
        } else {
            lo = m1;
            m1 = m2;
            f1 = f2;
            m2 = lo + g * (hi - lo);
            f2 = f(m2);
        }
    }
    0.5 * (lo + hi)
}

/// `F(x) = x (x² + x + 1)/(x + 1) = x² + x/(x + 1)`, increasing on `x ≥ 1` from `3/2`.
#[inline]
pub(crate) fn f_of(x: f64) -> f64 {
    x * x + x / (x + 1.0)
}

/// The root `x ≥ 1` of `F(x) = q` for `q > 3/2` (1 otherwise): Newton kept inside a bisection
/// bracket. `F(x) ≥ x²`, so the root lies in `[1, √q]`.
pub(crate) fn f_inverse(q: f64) -> f64 {
    if q.is_nan() || q <= B1 || q.is_infinite() {
        return 1.0;
    }
    let (mut lo, mut hi) = (1.0_f64, q.sqrt().max(1.0));
    let mut x = 0.5 * (lo + hi);
    for _ in 0..200 {
        let fx = f_of(x) - q;
        if fx == 0.0 {
            return x;
        }
        if fx > 0.0 {
            hi = x;
        } else {
            lo = x;
        }
        // F'(x) = 2x + 1/(x + 1)²
        let d = 2.0 * x + 1.0 / ((x + 1.0) * (x + 1.0));
        let xn = x - fx / d;
        let next = if xn > lo && xn < hi {
            xn
        } else {
            0.5 * (lo + hi)
        };
        let converged = (next - x).abs() <= 2.0 * f64::EPSILON * x || hi - lo <= f64::EPSILON * hi;
        x = next;
        if converged {
            break;
        }
    }
    x
}

/// `hypot` for coordinates known to be below [`FAR_COORD`] (no overflow), without the libm
/// call.
trait HypotFast {
    fn hypot_fast(self, other: f64) -> f64;
}

impl HypotFast for f64 {
    #[inline(always)]
    fn hypot_fast(self, other: f64) -> f64 {
        self.mul_add(self, other * other).sqrt()
    }
}

/// Swimmer-frame velocity `(w_ρ, w_z)` (length/time) at the meridional point `(ρ, z)`
/// (length, relative to the swimmer centre, `z` along the swimming direction): the lab field
/// of [`Squirmer::velocity`] minus `V k`. Inside the body the analytic continuation of the
/// exterior field (see the module docs).
pub fn swimmer_frame_velocity(sq: &Squirmer, rho: f64, z: f64) -> [f64; 2] {
    let w = Flow::new(sq).swimmer_velocity(rho / sq.radius, z / sq.radius);
    [w[0] * sq.speed, w[1] * sq.speed]
}

/// Lab-frame fluid velocity `(u_ρ, u_z)` (length/time) at `(ρ, z)` (length), as
/// [`swimmer_frame_velocity`] plus `V k`.
pub fn lab_frame_velocity(sq: &Squirmer, rho: f64, z: f64) -> [f64; 2] {
    let u = Flow::new(sq).lab_velocity(rho / sq.radius, z / sq.radius);
    [u[0] * sq.speed, u[1] * sq.speed]
}

/// The swimmer-frame Stokes stream function `ψ(ρ, z)` (length³/time), see the module docs.
/// Zero on the axis and on the body; `−V ρ²/2` far away; positive exactly in the region of
/// closed streamlines.
pub fn stream_function(sq: &Squirmer, rho: f64, z: f64) -> f64 {
    let a = sq.radius;
    Flow::new(sq).psi(rho / a, z / a) * sq.speed * a * a
}

/// The off-body stagnation point on the axis: its signed axial coordinate relative to the
/// swimmer centre (length), positive in front (pushers, `β > 3/4`), negative behind (pullers,
/// `β < −3/4`); its distance from the centre is the absolute value. `None` for `|β| ≤ 3/4`,
/// where the only stagnation points are the two poles of the surface.
pub fn stagnation_point(sq: &Squirmer) -> Option<f64> {
    Flow::new(sq).stagnation_point().map(|z| z * sq.radius)
}

/// Whether a tracer at `(ρ, z)` (length, relative to the swimmer centre) lies in the region of
/// closed streamlines, or on the axis between the body and the stagnation point: a tracer
/// there is carried along with the swimmer for the whole run. Always `false` for
/// `|β| ≤ 3/4` and on or inside the body.
pub fn in_closed_region(sq: &Squirmer, rho: f64, z: f64) -> bool {
    Flow::new(sq).in_closed_region(rho / sq.radius, z / sq.radius)
}

/// The widest point `(ρ_max, z)` (length) of the region of closed streamlines (on its
/// separatrix), or `None` for `|β| ≤ 3/4`. Straight passes with `ρ` below `ρ_max` go round it.
pub fn closed_region_width(sq: &Squirmer) -> Option<(f64, f64)> {
    Flow::new(sq)
        .closed_region_width()
        .map(|(r, z)| (r * sq.radius, z * sq.radius))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::swimmer::SwimmerParams;

    fn flow(beta: f64) -> Flow {
        Flow::new(&Squirmer::new(&SwimmerParams {
            radius: 1.0,
            speed: 1.0,
            beta,
        }))
    }

    #[test]
    fn stagnation_point_for_beta_two_is_the_root_of_the_axial_velocity() {
        // w_z on the axis ahead: 1/r³ + 4/r² − 4/r⁴ − 1 for β = 2 (a = V = 1).
        let f = flow(2.0);
        let zs = f.stagnation_point().unwrap();
        let w = 1.0 / zs.powi(3) + 4.0 / zs.powi(2) - 4.0 / zs.powi(4) - 1.0;
        assert!(w.abs() < 1e-14 && (zs - 1.8312).abs() < 1e-3, "{zs} {w}");
        assert!(f.swimmer_velocity(0.0, zs)[1].abs() < 1e-14);
        assert!(flow(-2.0).stagnation_point().unwrap() == -zs);
        assert!(flow(0.75).stagnation_point().is_none());
        assert!(flow(-0.75).stagnation_point().is_none());
    }

    #[test]
    fn closed_region_predicate_matches_the_sign_of_psi() {
        let f = flow(2.0);
        for i in 1..40 {
            for j in -40..40 {
                let (rho, z) = (0.07 * i as f64, 0.07 * j as f64);
                if rho.hypot(z) < 1.0 + 1e-6 {
                    continue;
                }
                let psi = f.psi(rho, z);
                if psi.abs() > 1e-12 {
                    assert_eq!(f.in_closed_region(rho, z), psi > 0.0, "{rho} {z} {psi}");
                }
            }
        }
    }
}
