//! Tracer positions near a squirmer drawn with exactly known densities, for estimators that
//! sample the near field's rare events on purpose: a tracer in the region of closed
//! streamlines rides along for the whole run (a jump of `V T`), and one just outside its
//! separatrix lingers at the stagnation points and is carried part of the way.
//!
//! - [`ClosedRegion`]: uniform in the closed region `C = {ψ > 0}` (in front of a pusher,
//!   behind a puller), density `1_C / V_c`, `V_c` in closed form;
//! - [`SeparatrixShell`]: uniform in a band `S` around the separatrix, density `1_S / V_S`,
//!   `V_S` in closed form;
//! - [`start_for_end`]: where a tracer starts a run so as to end it at a given point (the
//!   run's map inverted by time reversal), so that the *end* of a run can be placed in `C` or
//!   `S`; [`end_for_start`], the forward map in the same terms;
//! - [`Reach`]: an exact, cheap test that a start cannot end a run within a given distance of
//!   the swimmer (the stream function is conserved).
//!
//! # Coordinates
//! `r` is the tracer relative to the swimmer centre (length), `k` the unit swimming direction.
//! With `x = |r|/a`, `c = r·k/|r|`, the side `σ = +1` for pushers (`B2 < 0`), `−1` for pullers,
//! and `q = |B2|/V`, the flow's own classification ([`Flow::in_closed_region`], the sign of
//! `ψ`) is `r ∈ C ⇔ x > 1 and q σc > F(x)`, `F(x) = x² + x/(x + 1)` (increasing from
//! `F(1) = 3/2`). `C` is empty for `q ≤ 3/2` (`|β| ≤ 3/4`).
//!
//! # Volumes
//! `d³r = 2π a³ x² dx dc` (after the azimuth). `C` is `σc ∈ (F(x)/q, 1]` for `1 < x < x_s`,
//! `F(x_s) = q` (the stagnation point), so
//!
//! `V_c = 2π a³ ∫₁^{x_s} x² (1 − F(x)/q) dx = 2π a³ [(x_s³ − 1)/3 − (G(x_s) − G(1))/q]`,
//! `G(x) = ∫ x² F dx = x⁵/5 + x³/3 − x²/2 + x − ln(1 + x)`.
//!
//! The shell of half-width `h ∈ (0, 1)` is `S = {x > 1 : |q σc − F(x)| < q h}`: the band
//! `σc ∈ (F/q − h, F/q + h)` along the separatrix, which near the axis becomes a cone around
//! the incoming axis streamline and ends beyond the stagnation point at `F(x_out) = q(1 + h)`.
//! It holds both stagnation points (on the axis and at the slip reversal on the surface). With
//! `F(x₁) = q(1 − h)` (`x₁ = 1` when `q(1 − h) ≤ 3/2`) the band is whole below `x₁` and cut by
//! `σc ≤ 1` above it:
//!
//! `V_S = 2π a³ [2h (x₁³ − 1)/3 + (1 + h)(x_out³ − x₁³)/3 − (G(x_out) − G(x₁))/q]`
//!
//! (its lower edge `(F − qh)/q > −1` for `h < 1`). Both volumes are exact to rounding; the
//! tests compare them with quadrature and with Monte Carlo counts of the membership tests.
//!
//! # Sampling
//! By rejection from the shell `1 < x < x_b`, `c_b < σc ≤ 1` that contains the set, drawn
//! uniformly in volume (`x³` uniform, `c` uniform, azimuth uniform), accepted by the same
//! membership test that gives the density, so the draw is exactly uniform on the set the
//! density function describes (acceptance 45% for `C` at `β = 2`).

use nalgebra::Vector3;
use rand::{Rng, RngExt};

use super::flow::{f_inverse, f_of, Flow, B1};
use super::run::{moving_tracer_displacement, NearRun};
use crate::kernel::squirmer::Squirmer;
use crate::swimmer::{orthonormal_pair, unit_circle};

/// `G(x) = ∫ x² F(x) dx` (module docs).
fn g_of(x: f64) -> f64 {
    let x2 = x * x;
    x2 * x2 * x / 5.0 + x2 * x / 3.0 - 0.5 * x2 + x - x.ln_1p()
}

/// `(z, ρ)` of `r` along and across the unit `k`, as the near-field kernel computes them.
#[inline]
fn axial(r: &Vector3<f64>, k: &Vector3<f64>) -> (f64, f64) {
    let z = r.dot(k);
    (z, (r - k * z).norm())
}

/// The geometry both sets share: the flow, the side and the bounding shell of the rejection.
#[derive(Debug, Clone, Copy)]
struct Near {
    flow: Flow,
    /// Radius `a` (length).
    a: f64,
    /// `q = |B2|/V`.
    q: f64,
    /// `+1` in front (pushers), `−1` behind (pullers).
    side: f64,
    /// Bounding shell: `1 < x < x_b`, `c_b < σc ≤ 1`.
    x_b: f64,
    c_b: f64,
}

impl Near {
    fn new(sq: &Squirmer) -> Option<Near> {
        let flow = Flow::new(sq);
        let ok = sq.radius > 0.0 && sq.radius.is_finite() && flow.b2.is_finite();
        (ok && flow.has_closed_region()).then(|| Near {
            flow,
            a: sq.radius,
            q: flow.b2.abs(),
            side: if flow.b2 < 0.0 { 1.0 } else { -1.0 },
            x_b: 1.0,
            c_b: 1.0,
        })
    }

    /// `(x, σc)` of `r` (module docs); `x = 0` for `r = 0`.
    #[inline]
    fn polar(&self, r: &Vector3<f64>, k: &Vector3<f64>) -> (f64, f64) {
        let n = r.norm();
        if n > 0.0 {
            (n / self.a, self.side * r.dot(k) / n)
        } else {
            (0.0, 0.0)
        }
    }

    /// A point drawn uniformly in the bounding shell (module docs).
    fn draw<R: Rng + ?Sized>(&self, k: &Vector3<f64>, rng: &mut R) -> Vector3<f64> {
        let x3 = 1.0 + rng.random::<f64>() * (self.x_b * self.x_b * self.x_b - 1.0);
        let c = self.c_b + rng.random::<f64>() * (1.0 - self.c_b);
        let (co, si) = unit_circle(rng);
        let (e1, e2) = orthonormal_pair(k);
        let s = (1.0 - c * c).max(0.0).sqrt();
        (k * (self.side * c) + (e1 * co + e2 * si) * s) * (x3.cbrt() * self.a)
    }
}

/// The region of closed streamlines `C` of one squirmer (module docs): membership, volume,
/// uniform draws. `None` from [`ClosedRegion::new`] for `|β| ≤ 3/4`, where it is empty.
#[derive(Debug, Clone, Copy)]
pub struct ClosedRegion {
    near: Near,
    /// `x_s = F⁻¹(q)`, the stagnation point's distance in units of `a`.
    x_s: f64,
    /// `V_c` (length³).
    volume: f64,
}

impl ClosedRegion {
    /// The closed region of `sq`, or `None` when it has none (`|B2| ≤ B1`).
    pub fn new(sq: &Squirmer) -> Option<ClosedRegion> {
        let mut near = Near::new(sq)?;
        let q = near.q;
        let x_s = f_inverse(q);
        let v = (x_s * x_s * x_s - 1.0) / 3.0 - (g_of(x_s) - g_of(1.0)) / q;
        // The bounding shell: C lies in x < x_s and σc > F(1)/q (with a margin for the
        // rounding of x_s).
        near.x_b = x_s * (1.0 + 1e-12);
        near.c_b = B1 / q;
        let volume = 2.0 * std::f64::consts::PI * v.max(0.0) * near.a.powi(3);
        Some(ClosedRegion { near, x_s, volume })
    }

    /// `V_c` (length³).
    pub fn volume(&self) -> f64 {
        self.volume
    }

    /// The largest distance of a point of `C` from the swimmer centre (length): the
    /// stagnation point's.
    pub fn outer_radius(&self) -> f64 {
        self.x_s * self.near.a
    }

    /// Whether the tracer at `r` (relative to the swimmer centre, length) lies in `C` of a
    /// swimmer moving along the unit `k`: the flow's own test, as the near-field kernel applies
    /// it to mark a run `trapped`.
    #[inline]
    pub fn contains(&self, r: &Vector3<f64>, k: &Vector3<f64>) -> bool {
        let (z, rho) = axial(r, k);
        let a = self.near.a;
        self.near.flow.in_closed_region(rho / a, z / a)
    }

    /// The density (1/length³) of [`ClosedRegion::sample`] at `r`: `1_C(r)/V_c`.
    #[inline]
    pub fn density(&self, r: &Vector3<f64>, k: &Vector3<f64>) -> f64 {
        if self.contains(r, k) {
            1.0 / self.volume
        } else {
            0.0
        }
    }

    /// A point uniform in `C` (relative to the swimmer centre, length) for the unit `k`.
    pub fn sample<R: Rng + ?Sized>(&self, k: &Vector3<f64>, rng: &mut R) -> Vector3<f64> {
        loop {
            let r = self.near.draw(k, rng);
            if self.contains(&r, k) {
                return r;
            }
        }
    }
}

/// The band `S` of half-width `h` around the separatrix (module docs): membership, volume,
/// uniform draws. `None` from [`SeparatrixShell::new`] for `|β| ≤ 3/4` (no separatrix) or `h`
/// outside `(0, 1)`.
#[derive(Debug, Clone, Copy)]
pub struct SeparatrixShell {
    near: Near,
    /// Half-width `h` in `σc`.
    h: f64,
    /// `x_out = F⁻¹(q(1 + h))`.
    x_out: f64,
    /// `V_S` (length³).
    volume: f64,
}

impl SeparatrixShell {
    /// The shell of half-width `h` (in `cos θ`) of `sq`'s separatrix.
    pub fn new(sq: &Squirmer, h: f64) -> Option<SeparatrixShell> {
        let mut near = Near::new(sq)?;
        if !(h > 0.0 && h < 1.0) {
            return None;
        }
        let q = near.q;
        let x_out = f_inverse(q * (1.0 + h));
        let x1 = if q * (1.0 - h) > B1 {
            f_inverse(q * (1.0 - h))
        } else {
            1.0
        };
        let cube = |x: f64| x * x * x;
        let v = 2.0 * h * (cube(x1) - 1.0) / 3.0 + (1.0 + h) * (cube(x_out) - cube(x1)) / 3.0
            - (g_of(x_out) - g_of(x1)) / q;
        near.x_b = x_out * (1.0 + 1e-12);
        near.c_b = ((B1 - q * h) / q).max(-1.0);
        let volume = 2.0 * std::f64::consts::PI * v.max(0.0) * near.a.powi(3);
        Some(SeparatrixShell {
            near,
            h,
            x_out,
            volume,
        })
    }

    /// `V_S` (length³).
    pub fn volume(&self) -> f64 {
        self.volume
    }

    /// Half-width `h` (in `cos θ`).
    pub fn half_width(&self) -> f64 {
        self.h
    }

    /// The largest distance of a point of `S` from the swimmer centre (length).
    pub fn outer_radius(&self) -> f64 {
        self.x_out * self.near.a
    }

    /// Whether `r` (relative to the swimmer centre, length) lies in `S` for the unit `k`.
    #[inline]
    pub fn contains(&self, r: &Vector3<f64>, k: &Vector3<f64>) -> bool {
        let (x, c) = self.near.polar(r, k);
        let q = self.near.q;
        x > 1.0 && x.is_finite() && (q * c - f_of(x)).abs() < q * self.h
    }

    /// The density (1/length³) of [`SeparatrixShell::sample`] at `r`: `1_S(r)/V_S`.
    #[inline]
    pub fn density(&self, r: &Vector3<f64>, k: &Vector3<f64>) -> f64 {
        if self.contains(r, k) {
            1.0 / self.volume
        } else {
            0.0
        }
    }

    /// A point uniform in `S` (relative to the swimmer centre, length) for the unit `k`.
    pub fn sample<R: Rng + ?Sized>(&self, k: &Vector3<f64>, rng: &mut R) -> Vector3<f64> {
        loop {
            let r = self.near.draw(k, rng);
            if self.contains(&r, k) {
                return r;
            }
        }
    }
}

/// Which starts can end a run within a distance `R` of the swimmer centre: the stream
/// function `ψ` is conserved along the tracer's path, and within `R` of the centre
/// `ψ ≥ −Ψ(R)`, `Ψ(R) = V (R²/2 + |B2|a²/(2V))` (from `ψ = −(ρ²/r³)[(r³ − a³)V/2 +
/// (B2/2) a²(r² − a²) z/r²]` with `ρ, |z| ≤ r`). A start with `ψ < −Ψ(R)` (roughly, farther than
/// `√(R² + |B2|a²/V)` from the run's axis) cannot end within `R`.
#[derive(Debug, Clone, Copy)]
pub struct Reach {
    flow: Flow,
    a: f64,
    /// `−Ψ(R)` in units of `V a²`, less a margin for the integration's drift of `ψ`.
    psi_floor: f64,
}

impl Reach {
    /// The test for ends within `radius` (length) of `sq`'s centre.
    pub fn new(sq: &Squirmer, radius: f64) -> Reach {
        let flow = Flow::new(sq);
        let x = radius / sq.radius;
        let psi = 0.5 * x * x + 0.5 * flow.b2.abs();
        Reach {
            flow,
            a: sq.radius,
            psi_floor: -(psi * (1.0 + 1e-9) + 1e-6),
        }
    }

    /// A distance from the run's axis (length) beyond which no start passes
    /// [`Reach::may_end_within`]: with `|z| ≤ r`, `−ψ ≥ (ρ²/2)(1 − a³/r³ − |B2|a²/(V r²))`, which
    /// is `≥ ρ²/4` for `r ≥ R_b` (`a³/R_b³ + |B2|a²/(V R_b²) = 1/2`), so `ψ ≥ −Ψ` needs
    /// `ρ ≤ max(R_b, 2√Ψ)`.
    pub fn axis_distance_bound(&self) -> f64 {
        let q = self.flow.b2.abs();
        let excess = |r: f64| 1.0 / (r * r * r) + q / (r * r) - 0.5;
        let (mut lo, mut hi) = (1.0_f64, 10.0 * (1.0 + q.sqrt()));
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if excess(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        hi.max(2.0 * (-self.psi_floor).sqrt()) * (1.0 + 1e-9) * self.a
    }

    /// `false` when a tracer at `r` (relative to the swimmer centre at the start of a run
    /// along the unit `k`, length) cannot end the run within the radius; `true` otherwise.
    #[inline]
    pub fn may_end_within(&self, r: &Vector3<f64>, k: &Vector3<f64>) -> bool {
        let (z, rho) = axial(r, k);
        let psi = self.flow.psi(rho / self.a, z / self.a);
        psi.is_nan() || psi >= self.psi_floor
    }
}

/// Where the tracer ends a run (relative to the swimmer centre at the end, length) that it
/// starts at `r_start` (relative to the swimmer centre at the start): a run of length `s` along
/// the unit `k`, the tracer moving in the full field ([`moving_tracer_displacement`]), and the
/// kernel's report.
pub fn end_for_start(
    sq: &Squirmer,
    r_start: &Vector3<f64>,
    k: &Vector3<f64>,
    s: f64,
    tol: f64,
) -> (Vector3<f64>, NearRun) {
    let run = moving_tracer_displacement(sq, &(-r_start), k, s, tol);
    (r_start - k * s + run.delta, run)
}

/// Where the tracer must start a run (relative to the swimmer centre at the start, length) to
/// end it at `r_end` (relative to the swimmer centre at the end): the inverse of
/// [`end_for_start`], by time reversal. Reversing time and mirroring `z → −z` along `k` maps
/// the swimmer-frame flow of `B2` onto that of `−B2` (`docs/near_field.md`, section 6): if a
/// run of `sq` takes `r_i` to `r_f`, one of the mirrored squirmer takes `M r_f` to `M r_i`,
/// `M v = v − 2(v·k)k`. So `r_i = M(end of the mirrored run from M r_f)`. Returns the start and
/// the mirrored run's report (its `steps`, `trapped`); exact up to the integrator's tolerance.
pub fn start_for_end(
    sq: &Squirmer,
    r_end: &Vector3<f64>,
    k: &Vector3<f64>,
    s: f64,
    tol: f64,
) -> (Vector3<f64>, NearRun) {
    let mirror = |v: &Vector3<f64>| v - k * (2.0 * v.dot(k));
    let reversed = Squirmer { b2: -sq.b2, ..*sq };
    let (end, run) = end_for_start(&reversed, &mirror(r_end), k, s, tol);
    (mirror(&end), run)
}
