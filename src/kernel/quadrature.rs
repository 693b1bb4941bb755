//! Adaptive Gauss–Kronrod quadrature (G7–K15) on a finite interval, for scalar and
//! `Vector3<f64>` integrands.
//!
//! This is the *independent path* against which the closed-form run displacements are checked:
//! it only ever evaluates a velocity field, never the closed forms.
//!
//! # Algorithm
//! Globally adaptive, as QUADPACK's QAG: the interval list is kept in a priority queue ordered
//! by error estimate; the worst interval is bisected until the summed error estimate meets
//! `max(abs_tol, rel_tol · |I|)` (with `|I|` the Euclidean norm for vectors), the evaluation
//! budget is spent, or every remaining interval has reached `max_depth` bisections. Each
//! interval's error estimate is `|K15 − G7|` (the norm of the difference for vectors), which is
//! conservative for smooth integrands: K15 is exact to degree 22, G7 only to degree 13, so the
//! actual error of the returned K15 value is usually far smaller than the estimate.
//! The final value is re-summed over all intervals with Neumaier compensation, so thousands of
//! intervals do not add summation error.

use nalgebra::Vector3;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Kronrod 15-point abscissae on [−1, 1] (non-negative half, descending); the odd-indexed ones
/// (1, 3, 5, 7) are the 7-point Gauss abscissae. Values from QUADPACK `qk15`.
const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];

/// Kronrod 15-point weights matching [`XGK`].
const WGK: [f64; 8] = [
    0.022_935_322_010_529_225,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_18,
    0.140_653_259_715_525_92,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_83,
];

/// Gauss 7-point weights for the abscissae `XGK[1], XGK[3], XGK[5], XGK[7]`.
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// Stopping rules for [`integrate`] and [`integrate_vec`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadOptions {
    /// Absolute tolerance on the summed error estimate (units of the integral).
    pub abs_tol: f64,
    /// Relative tolerance on the summed error estimate, relative to `|I|`.
    pub rel_tol: f64,
    /// Maximum number of bisections of any interval: an interval narrower than
    /// `(b − a)/2^max_depth` is never split again (guards integrable singularities).
    pub max_depth: u32,
    /// Maximum number of integrand evaluations (15 per interval).
    pub max_evals: usize,
}

impl Default for QuadOptions {
    /// `abs_tol = 0`, `rel_tol = 1e-13`, `max_depth = 60`, `max_evals = 200 000`.
    fn default() -> Self {
        Self {
            abs_tol: 0.0,
            rel_tol: 1e-13,
            max_depth: 60,
            max_evals: 200_000,
        }
    }
}

/// Result of an adaptive integration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quadrature<T> {
    /// The integral estimate (sum of the K15 rules over the final intervals).
    pub value: T,
    /// Summed error estimate `Σ |K15 − G7|` over the final intervals (units of the integral).
    pub error: f64,
    /// Number of integrand evaluations.
    pub evaluations: usize,
    /// `true` if the tolerance was met; `false` if the budget or the depth guard stopped the
    /// refinement first, or the integrand returned a non-finite value.
    pub converged: bool,
}

/// Values that can be integrated: a vector space with a norm. Implemented for `f64` and
/// `Vector3<f64>`.
pub trait QuadValue: Copy {
    /// The additive identity.
    fn zero() -> Self;
    /// `self + w · x`.
    fn add_scaled(self, w: f64, x: Self) -> Self;
    /// A norm (absolute value, Euclidean norm).
    fn norm(&self) -> f64;
    /// Compensated sum of `items` (Neumaier), componentwise.
    fn sum_compensated(items: impl Iterator<Item = Self>) -> Self;
}

impl QuadValue for f64 {
    fn zero() -> Self {
        0.0
    }
    fn add_scaled(self, w: f64, x: Self) -> Self {
        self + w * x
    }
    fn norm(&self) -> f64 {
        self.abs()
    }
    fn sum_compensated(items: impl Iterator<Item = Self>) -> Self {
        let (mut s, mut c) = (0.0_f64, 0.0_f64);
        for x in items {
            let t = s + x;
            c += if s.abs() >= x.abs() {
                (s - t) + x
            } else {
                (x - t) + s
            };
            s = t;
        }
        s + c
    }
}

impl QuadValue for Vector3<f64> {
    fn zero() -> Self {
        Vector3::zeros()
    }
    fn add_scaled(self, w: f64, x: Self) -> Self {
        self + x * w
    }
    fn norm(&self) -> f64 {
        nalgebra::Matrix::norm(self)
    }
    fn sum_compensated(items: impl Iterator<Item = Self>) -> Self {
        let v: Vec<Self> = items.collect();
        Vector3::from_fn(|i, _| f64::sum_compensated(v.iter().map(|x| x[i])))
    }
}

/// One interval of the adaptive partition.
#[derive(Debug, Clone, Copy)]
struct Piece<T> {
    a: f64,
    b: f64,
    depth: u32,
    value: T,
    error: f64,
}

/// Heap order: largest error first (NaN errors sort first so they are seen).
struct ByError<T>(Piece<T>);

impl<T> PartialEq for ByError<T> {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl<T> Eq for ByError<T> {}
impl<T> PartialOrd for ByError<T> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl<T> Ord for ByError<T> {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.error.total_cmp(&other.0.error)
    }
}

/// The G7–K15 pair on `[a, b]`: (K15 value, |K15 − G7|).
fn gk15<T: QuadValue, F: FnMut(f64) -> T>(f: &mut F, a: f64, b: f64) -> (T, f64) {
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let fc = f(c);
    let mut k = T::zero().add_scaled(WGK[7], fc);
    let mut g = T::zero().add_scaled(WG[3], fc);
    for (j, (&x, &w)) in XGK[..7].iter().zip(&WGK[..7]).enumerate() {
        let f1 = f(c - h * x);
        let f2 = f(c + h * x);
        let pair = f1.add_scaled(1.0, f2);
        k = k.add_scaled(w, pair);
        if j % 2 == 1 {
            g = g.add_scaled(WG[j / 2], pair);
        }
    }
    let kv = T::zero().add_scaled(h, k);
    let err = kv.add_scaled(-h, g).norm();
    (kv, err)
}

/// Adaptive integral of a generic [`QuadValue`] integrand over `[a, b]` (see the module docs).
///
/// `a > b` is allowed (the integral changes sign); `a == b` gives zero with no evaluations.
/// Non-finite limits give a zero value with `converged = false`.
pub fn integrate_generic<T: QuadValue, F: FnMut(f64) -> T>(
    mut f: F,
    a: f64,
    b: f64,
    opts: &QuadOptions,
) -> Quadrature<T> {
    if !(a.is_finite() && b.is_finite()) {
        return Quadrature {
            value: T::zero(),
            error: f64::INFINITY,
            evaluations: 0,
            converged: false,
        };
    }
    if a == b {
        return Quadrature {
            value: T::zero(),
            error: 0.0,
            evaluations: 0,
            converged: true,
        };
    }
    let (v0, e0) = gk15(&mut f, a, b);
    let mut evaluations = 15;
    let mut heap = BinaryHeap::new();
    let mut done: Vec<Piece<T>> = Vec::new();
    heap.push(ByError(Piece {
        a,
        b,
        depth: 0,
        value: v0,
        error: e0,
    }));
    // Running totals; recomputed exactly at the end.
    let mut total = v0;
    let mut total_err = e0;
    let mut converged = false;
    loop {
        let tol = opts.abs_tol.max(opts.rel_tol * total.norm());
        if total_err <= tol {
            converged = true;
            break;
        }
        if !total_err.is_finite() || evaluations + 30 > opts.max_evals {
            break;
        }
        let Some(ByError(worst)) = heap.pop() else {
            break;
        };
        if worst.depth >= opts.max_depth {
            // Cannot refine this one further; keep its contribution and error as they are.
            done.push(worst);
            continue;
        }
        let m = 0.5 * (worst.a + worst.b);
        let (vl, el) = gk15(&mut f, worst.a, m);
        let (vr, er) = gk15(&mut f, m, worst.b);
        evaluations += 30;
        total = total
            .add_scaled(-1.0, worst.value)
            .add_scaled(1.0, vl)
            .add_scaled(1.0, vr);
        total_err += el + er - worst.error;
        for (lo, hi, value, error) in [(worst.a, m, vl, el), (m, worst.b, vr, er)] {
            heap.push(ByError(Piece {
                a: lo,
                b: hi,
                depth: worst.depth + 1,
                value,
                error,
            }));
        }
    }
    let pieces: Vec<Piece<T>> = done
        .into_iter()
        .chain(heap.into_iter().map(|p| p.0))
        .collect();
    let value = T::sum_compensated(pieces.iter().map(|p| p.value));
    let error = f64::sum_compensated(pieces.iter().map(|p| p.error));
    let finite = value.norm().is_finite() && error.is_finite();
    Quadrature {
        value,
        error,
        evaluations,
        converged: converged && finite,
    }
}

/// Adaptive integral `∫_a^b f(t) dt` of a scalar integrand (see the module docs).
pub fn integrate<F: FnMut(f64) -> f64>(
    f: F,
    a: f64,
    b: f64,
    opts: &QuadOptions,
) -> Quadrature<f64> {
    integrate_generic(f, a, b, opts)
}

/// Adaptive integral `∫_a^b f(t) dt` of a `Vector3<f64>` integrand; the tolerance applies to
/// the Euclidean norm of the error (see the module docs).
pub fn integrate_vec<F: FnMut(f64) -> Vector3<f64>>(
    f: F,
    a: f64,
    b: f64,
    opts: &QuadOptions,
) -> Quadrature<Vector3<f64>> {
    integrate_generic(f, a, b, opts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polynomials_are_exact_and_singular_integrand_converges() {
        let o = QuadOptions::default();
        // K15 integrates degree ≤ 22 exactly: one interval, converged.
        let q = integrate(|x| x.powi(12), -1.0, 2.0, &o);
        let exact = (2f64.powi(13) + 1.0) / 13.0;
        assert!((q.value - exact).abs() < 1e-13 * exact, "{q:?}");
        // ∫_0^1 x^{-1/2} dx = 2: endpoint singularity, needs bisection.
        let q = integrate(|x| 1.0 / x.sqrt(), 0.0, 1.0, &o);
        assert!((q.value - 2.0).abs() < 1e-9, "{q:?}");
        // reversed limits flip the sign
        let q = integrate_vec(|t| Vector3::new(t.cos(), t.sin(), 1.0), 1.0, 0.0, &o);
        let ex = Vector3::new(-1f64.sin(), 1f64.cos() - 1.0, -1.0);
        assert!((q.value - ex).norm() < 1e-14 && q.converged, "{q:?}");
    }
}
