//! Tests of the physics kernels (`stir::kernel`) against independent paths: a double-double
//! evaluation of the naive far-field difference, adaptive quadrature of the velocity fields,
//! the squirmer's boundary conditions, its stresslet limit, incompressibility, the
//! pusher/puller signs and the exact bulk integral `∫|Δ|² d³r = 8π (κ/V)² λ`.
//! Sample sizes, seeds and tolerances: `tests/data/kernels/reference.toml`.
//!
//! Run with `--nocapture` to see the measured error tables.

use nalgebra::Vector3;
use rand::RngExt;
use serde::Deserialize;
use stir::kernel::far_field::{a_k, run_displacement, stresslet_velocity};
use stir::kernel::quadrature::{integrate, integrate_vec, QuadOptions};
use stir::kernel::squirmer::Squirmer;
use stir::rng::{stream, Purpose, Stream};
use stir::swimmer::{orthonormal_pair, unit_vector, SwimmerParams};

// ---------------------------------------------------------------------------------------------
// Reference data
// ---------------------------------------------------------------------------------------------

#[derive(Deserialize)]
struct Reference {
    far_field_dd: FarFieldDd,
    closed_vs_quadrature: ClosedVsQuad,
    surface: Surface,
    stresslet_limit: StressletLimit,
    divergence: Divergence,
    bulk_integral: BulkIntegral,
    hard_case: Vec<HardCase>,
}

#[derive(Deserialize)]
struct FarFieldDd {
    seed: u64,
    decade_lo: i32,
    decade_hi: i32,
    per_decade: usize,
    rel_tol: f64,
    cone_margin: f64,
    first_order_tol: f64,
}

#[derive(Deserialize)]
struct ClosedVsQuad {
    seed: u64,
    samples: usize,
    rel_tol: f64,
    quad_rel_tol: f64,
    decade_lo: f64,
    decade_hi: f64,
    min_clearance: f64,
    far_min_clearance: f64,
}

#[derive(Deserialize)]
struct Surface {
    seed: u64,
    samples: usize,
    radial_offset: f64,
    tol: f64,
}

#[derive(Deserialize)]
struct StressletLimit {
    radii: Vec<f64>,
    slack: f64,
}

#[derive(Deserialize)]
struct Divergence {
    seed: u64,
    samples: usize,
    step: f64,
    tol: f64,
    perturbation: f64,
}

#[derive(Deserialize)]
struct BulkIntegral {
    exact_over_pi: f64,
    lambda: f64,
    inner_rel_tol: f64,
    outer_rel_tol: f64,
    sigma_factor: f64,
    max_reported_rel_error: f64,
}

#[derive(Deserialize)]
struct HardCase {
    label: String,
    p: [f64; 3],
    k: [f64; 3],
    s: f64,
}

fn reference() -> Reference {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/kernels/reference.toml"
    );
    let text = std::fs::read_to_string(path).expect("tests/data/kernels/reference.toml");
    toml::from_str(&text).expect("valid kernel reference file")
}

fn rng(seed: u64, index: u64) -> Stream {
    stream(seed, Purpose::SelfCheck, index)
}

fn squirmer(radius: f64, speed: f64, beta: f64) -> Squirmer {
    Squirmer::new(&SwimmerParams {
        radius,
        speed,
        beta,
    })
}

fn finite(v: &Vector3<f64>) -> bool {
    v.iter().all(|x| x.is_finite())
}

// ---------------------------------------------------------------------------------------------
// Double-double arithmetic (≈ 32 significant digits), the high-precision reference
// ---------------------------------------------------------------------------------------------

mod dd {
    use std::ops::{Add, Div, Mul, Sub};

    /// An unevaluated sum `hi + lo` with `|lo| ≤ ulp(hi)/2`.
    #[derive(Debug, Clone, Copy)]
    pub struct Dd {
        pub hi: f64,
        pub lo: f64,
    }

    fn two_sum(a: f64, b: f64) -> (f64, f64) {
        let s = a + b;
        let bb = s - a;
        (s, (a - (s - bb)) + (b - bb))
    }

    fn quick_two_sum(a: f64, b: f64) -> (f64, f64) {
        let s = a + b;
        (s, b - (s - a))
    }

    fn two_prod(a: f64, b: f64) -> (f64, f64) {
        let p = a * b;
        (p, a.mul_add(b, -p))
    }

    impl Dd {
        pub fn new(x: f64) -> Self {
            Dd { hi: x, lo: 0.0 }
        }
        pub fn to_f64(self) -> f64 {
            self.hi + self.lo
        }
        pub fn sqrt(self) -> Self {
            if self.hi <= 0.0 {
                return Dd::new(0.0);
            }
            let q = Dd::new(self.hi.sqrt());
            let r = self - q * q;
            q + Dd::new(r.hi / (2.0 * q.hi))
        }
    }

    impl Add for Dd {
        type Output = Dd;
        fn add(self, y: Dd) -> Dd {
            let (s, e) = two_sum(self.hi, y.hi);
            let (t, f) = two_sum(self.lo, y.lo);
            let (s, e) = quick_two_sum(s, e + t);
            let (hi, lo) = quick_two_sum(s, e + f);
            Dd { hi, lo }
        }
    }

    impl Sub for Dd {
        type Output = Dd;
        fn sub(self, y: Dd) -> Dd {
            self + Dd {
                hi: -y.hi,
                lo: -y.lo,
            }
        }
    }

    impl Mul for Dd {
        type Output = Dd;
        fn mul(self, y: Dd) -> Dd {
            let (p, e) = two_prod(self.hi, y.hi);
            let (hi, lo) = quick_two_sum(p, e + (self.hi * y.lo + self.lo * y.hi));
            Dd { hi, lo }
        }
    }

    impl Div for Dd {
        type Output = Dd;
        fn div(self, y: Dd) -> Dd {
            let q1 = self.hi / y.hi;
            let r = self - y * Dd::new(q1);
            let q2 = r.hi / y.hi;
            let r = r - y * Dd::new(q2);
            let q3 = r.hi / y.hi;
            let (hi, lo) = quick_two_sum(q1, q2);
            Dd { hi, lo } + Dd::new(q3)
        }
    }

    pub type V3 = [Dd; 3];

    /// `A_k(p) = (k + p (k·p)/|p|²)/|p|` in double-double.
    pub fn a_k(p: &V3, k: &V3) -> V3 {
        let r2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
        let kp = k[0] * p[0] + k[1] * p[1] + k[2] * p[2];
        let r = r2.sqrt();
        let f = kp / r2;
        [0, 1, 2].map(|i| (k[i] + p[i] * f) / r)
    }

    /// The naive `A_k(p + s k) − A_k(p)` from f64 inputs, every step in double-double
    /// (`p + s k` is formed exactly to ~1e-32).
    pub fn run_displacement(p: [f64; 3], k: [f64; 3], s: f64) -> [f64; 3] {
        let pd = p.map(Dd::new);
        let kd = k.map(Dd::new);
        let sd = Dd::new(s);
        let pf = [0, 1, 2].map(|i| pd[i] + sd * kd[i]);
        let af = a_k(&pf, &kd);
        let ai = a_k(&pd, &kd);
        [0, 1, 2].map(|i| (af[i] - ai[i]).to_f64())
    }
}

#[test]
fn double_double_is_accurate() {
    // (1 + 2⁻³⁰)² − 1 = 2⁻²⁹ + 2⁻⁶⁰: the 2⁻⁶⁰ is lost in f64, exact in double-double.
    let x = dd::Dd::new(1.0 + 2f64.powi(-30));
    let y = x * x - dd::Dd::new(1.0);
    assert_eq!(y.to_f64(), 2f64.powi(-29) + 2f64.powi(-60));
    assert_eq!((1.0 + 2f64.powi(-30)).powi(2) - 1.0, 2f64.powi(-29));
    // sqrt(2)² and 1/3·3 to ~1e-31
    let r = dd::Dd::new(2.0).sqrt();
    assert!((r * r - dd::Dd::new(2.0)).to_f64().abs() < 1e-31);
    let t = dd::Dd::new(1.0) / dd::Dd::new(3.0);
    assert!((t * dd::Dd::new(3.0) - dd::Dd::new(1.0)).to_f64().abs() < 1e-31);
}

// ---------------------------------------------------------------------------------------------
// 1. Far-field closed form vs double-double
// ---------------------------------------------------------------------------------------------

/// A unit vector whose angle θ to `k` has `3cos²θ − 1 = t`, random azimuth.
fn at_cone_distance(k: &Vector3<f64>, t: f64, sign: f64, r: &mut Stream) -> Vector3<f64> {
    let c = sign * ((1.0 + t) / 3.0).sqrt();
    let (e1, e2) = orthonormal_pair(k);
    let phi = std::f64::consts::TAU * r.random::<f64>();
    let v = k * c + (e1 * phi.cos() + e2 * phi.sin()) * (1.0 - c * c).sqrt();
    v.normalize()
}

/// The requirement is relative error ≤ 1e-12 off the nodal cone `3cos²θ = 1`. Two
/// facts shape the test:
/// - on the cone the first-order displacement `s (3cos²θ − 1)/|p|²` vanishes, so relative
///   accuracy is impossible for `s ≪ |p|` (rounding the f64 inputs alone moves `Δ` by
///   `~ε s/|p|²`); there we assert an absolute bound against the conditioning scale
///   `c = s/(|p|(|p| + s))` (`≈ s/|p|²` for short runs, `≈ 1/|p|` for long ones);
/// - for `s/|p| ~ 1e-2 … 1` the second-order term shifts the zero of `Δ` off the cone by
///   `O(s/|p|)`, so geometries with `|3cos²θ − 1| ≥ 1e-2` can still have `|Δ| ≪ c` (the
///   finite-run nodal surface). Those are held to the absolute bound too, and counted.
#[test]
fn far_field_matches_double_double_over_eighteen_decades() {
    let cfg = reference().far_field_dd;
    let mut r = rng(cfg.seed, 0);
    // Cone bins: [1e-2, ∞), [1e-3, 1e-2), …, [1e-9, 1e-8), [0, 1e-9)
    const NB: usize = 9;
    let mut bin_rel = [0.0_f64; NB];
    let mut bin_abs = [0.0_f64; NB];
    let mut bin_n = [0usize; NB];
    let mut worst_off = (0.0_f64, 0.0_f64, [0.0; 3], [0.0; 3]); // (rel, s/|p|, p, k)
    let mut worst_abs = (0.0_f64, 0.0_f64, [0.0; 3], [0.0; 3]); // (err/c, s/|p|, p, k)
    let (mut shifted_n, mut shifted_rel, mut shifted_abs) = (0usize, 0.0_f64, 0.0_f64);
    println!(
        "decade   worst rel err off the nodal set (|3cos²θ−1| ≥ {m}, |Δ| ≥ {m}·c)",
        m = cfg.cone_margin
    );
    for decade in cfg.decade_lo..=cfg.decade_hi {
        let mut worst_decade = 0.0_f64;
        for j in 0..cfg.per_decade {
            let k = unit_vector(&mut r);
            let pn = 10f64.powf(6.0 * r.random::<f64>() - 3.0);
            let dir = if j % 2 == 0 {
                unit_vector(&mut r)
            } else {
                // near the nodal cone: 3cos²θ − 1 = ±10^u, u ∈ [−10, −1]
                let t = 10f64.powf(-10.0 + 9.0 * r.random::<f64>());
                let t = if r.random::<bool>() { t } else { -t };
                let sign = if r.random::<bool>() { 1.0 } else { -1.0 };
                at_cone_distance(&k, t, sign, &mut r)
            };
            let p = dir * pn;
            let s = pn * 10f64.powf(decade as f64 + r.random::<f64>());
            let got = run_displacement(&p, &k, s);
            let want = Vector3::from(dd::run_displacement(p.into(), k.into(), s));
            assert!(finite(&got));
            let err = (got - want).norm();
            let rel = err / want.norm();
            let c = k.dot(&p) / p.norm();
            let cone = (3.0 * c * c - 1.0).abs();
            let scale = s / (pn * (pn + s));
            let abs = err / scale;
            let bin = if cone >= cfg.cone_margin {
                0
            } else {
                ((-cone.log10()).floor() as usize - 1).min(NB - 1)
            };
            bin_rel[bin] = bin_rel[bin].max(rel);
            bin_abs[bin] = bin_abs[bin].max(abs);
            bin_n[bin] += 1;
            if abs > worst_abs.0 {
                worst_abs = (abs, s / pn, p.into(), k.into());
            }
            if cone >= cfg.cone_margin {
                if want.norm() >= cfg.cone_margin * scale {
                    worst_decade = worst_decade.max(rel);
                    if rel > worst_off.0 {
                        worst_off = (rel, s / pn, p.into(), k.into());
                    }
                } else {
                    shifted_n += 1;
                    shifted_rel = shifted_rel.max(rel);
                    shifted_abs = shifted_abs.max(abs);
                }
            }
        }
        println!("1e{decade:<+4}   {worst_decade:.2e}");
    }
    println!("|3cos²θ−1| bin       n   worst rel err   worst err/c");
    for b in 0..NB {
        let label = if b == 0 {
            format!("≥ {:.0e}", cfg.cone_margin)
        } else if b == NB - 1 {
            format!("< 1e-{}", b + 1)
        } else {
            format!("[1e-{}, 1e-{})", b + 2, b + 1)
        };
        println!(
            "{label:<16} {:>6}   {:.2e}        {:.2e}",
            bin_n[b], bin_rel[b], bin_abs[b]
        );
    }
    println!(
        "off the cone but |Δ| < {}·c (finite-run nodal surface): n = {shifted_n}, \
         worst rel {shifted_rel:.2e}, worst err/c {shifted_abs:.2e}",
        cfg.cone_margin
    );
    let (rel, ratio, p, k) = worst_off;
    assert!(
        rel <= cfg.rel_tol,
        "relative error {rel:e} at s/|p| = {ratio:e}, p = {p:?}, k = {k:?}"
    );
    let (abs, ratio, p, k) = worst_abs;
    assert!(
        abs <= cfg.first_order_tol,
        "error {abs:e} of the conditioning scale at s/|p| = {ratio:e}, p = {p:?}, k = {k:?}"
    );
    // The sampling really reached the cone (otherwise the near-cone bound tested nothing).
    assert!(bin_n[NB - 1] > 100, "{bin_n:?}");
}

// ---------------------------------------------------------------------------------------------
// 2. Closed forms vs adaptive quadrature of the velocity fields
// ---------------------------------------------------------------------------------------------

/// Distance of the closest point of the segment `p + σk`, `σ ∈ [0, s]`, to the origin.
fn clearance(p: &Vector3<f64>, k: &Vector3<f64>, s: f64) -> f64 {
    let sigma = (-k.dot(p)).clamp(0.0, s);
    (p + k * sigma).norm()
}

/// `∫_0^s f(σ) dσ` by the globally adaptive rule (which finds the closest-approach peak by
/// itself; a split there would make the pieces' relative tolerances miss cancellation between
/// them). Returns (value, error estimate, evaluations, converged).
fn path_integral<F: FnMut(f64) -> Vector3<f64>>(
    f: F,
    s: f64,
    opts: &QuadOptions,
) -> (Vector3<f64>, f64, usize, bool) {
    let q = integrate_vec(f, 0.0, s, opts);
    (q.value, q.error, q.evaluations, q.converged)
}

fn far_field_quadrature(p: &Vector3<f64>, k: &Vector3<f64>, s: f64, tol: f64) -> Vector3<f64> {
    let opts = QuadOptions {
        rel_tol: tol,
        ..QuadOptions::default()
    };
    let (v, err, _, ok) = path_integral(|t| stresslet_velocity(&(p + k * t), k), s, &opts);
    assert!(
        ok && err <= tol * v.norm(),
        "quadrature did not converge: p = {p:?}, k = {k:?}, s = {s}, |v| = {:e}, err = {err:e}",
        v.norm()
    );
    v
}

fn squirmer_quadrature(
    sq: &Squirmer,
    p: &Vector3<f64>,
    k: &Vector3<f64>,
    s: f64,
    tol: f64,
) -> Vector3<f64> {
    let opts = QuadOptions {
        rel_tol: tol,
        ..QuadOptions::default()
    };
    // dt = dσ/V; the tracer relative to the swimmer is −(p + σk).
    let (v, err, _, ok) = path_integral(|t| sq.velocity(&(-(p + k * t)), k) / sq.speed, s, &opts);
    assert!(
        ok && err <= tol * v.norm(),
        "quadrature did not converge: p = {p:?}, k = {k:?}, s = {s}, |v| = {:e}, err = {err:e}",
        v.norm()
    );
    v
}

fn rel(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

#[test]
fn far_field_closed_form_matches_quadrature() {
    let cfg = reference().closed_vs_quadrature;
    let mut r = rng(cfg.seed, 1);
    let mut worst = 0.0_f64;
    let mut n = 0;
    while n < cfg.samples {
        let k = unit_vector(&mut r);
        let pn = 10f64.powf(4.0 * r.random::<f64>() - 2.0);
        let p = unit_vector(&mut r) * pn;
        let span = cfg.decade_hi - cfg.decade_lo;
        let s = pn * 10f64.powf(cfg.decade_lo + span * r.random::<f64>());
        if clearance(&p, &k, s) < cfg.far_min_clearance * pn {
            continue;
        }
        n += 1;
        let closed = run_displacement(&p, &k, s);
        let quad = far_field_quadrature(&p, &k, s, cfg.quad_rel_tol);
        let e = rel(&closed, &quad);
        assert!(
            e <= cfg.rel_tol,
            "rel {e:e} at p = {p:?}, k = {k:?}, s = {s}"
        );
        worst = worst.max(e);
    }
    println!("far field vs quadrature: worst rel diff {worst:.2e} over {n} runs");
}

#[test]
fn squirmer_closed_form_matches_quadrature() {
    let cfg = reference().closed_vs_quadrature;
    let mut r = rng(cfg.seed, 2);
    let axes = [
        Vector3::x(),
        Vector3::y(),
        Vector3::z(),
        -Vector3::x(),
        -Vector3::y(),
        -Vector3::z(),
    ];
    let mut worst = [0.0_f64; 3];
    let mut n = 0;
    while n < cfg.samples {
        let radius = 10f64.powf(r.random::<f64>() - 0.5);
        let speed = 0.5 + 1.5 * r.random::<f64>();
        let beta = 6.0 * r.random::<f64>() - 3.0;
        let sq = squirmer(radius, speed, beta);
        let span = cfg.decade_hi - cfg.decade_lo;
        let ratio = 10f64.powf(cfg.decade_lo + span * r.random::<f64>());
        let pn = radius * (1.1 + 30.0 * r.random::<f64>());
        // kind 0: random; 1: tracer on the run axis (ahead or behind); 2: k along an axis
        let kind = n % 3;
        let (p, k, s) = match kind {
            0 => (unit_vector(&mut r) * pn, unit_vector(&mut r), ratio * pn),
            1 => {
                let k = unit_vector(&mut r);
                let ahead = r.random::<bool>();
                let p = if ahead { -k * pn } else { k * pn };
                // ahead: stop before reaching the body's clearance; behind: any length
                let s = if ahead {
                    (pn - cfg.min_clearance * radius) * r.random::<f64>().max(1e-8)
                } else {
                    ratio * pn
                };
                (p, k, s)
            }
            _ => {
                let k = axes[(r.random::<f64>() * 6.0) as usize % 6];
                (unit_vector(&mut r) * pn, k, ratio * pn)
            }
        };
        if clearance(&p, &k, s) < cfg.min_clearance * radius {
            continue;
        }
        n += 1;
        let closed = sq.fixed_tracer_displacement(&p, &k, s);
        let quad = squirmer_quadrature(&sq, &p, &k, s, cfg.quad_rel_tol);
        let e = rel(&closed, &quad);
        assert!(
            e <= cfg.rel_tol,
            "rel {e:e}: a = {radius}, V = {speed}, β = {beta}, p = {p:?}, k = {k:?}, s = {s}"
        );
        worst[kind] = worst[kind].max(e);
    }
    println!("squirmer vs quadrature: worst rel diff (random, on-axis, axis-aligned k) {:.2e} {:.2e} {:.2e}", worst[0], worst[1], worst[2]);
}

/// The sign of the far-field closed form: `+[A_k]ᵢᶠ` equals `∫ v dt` of the stresslet; the
/// paper's eq. (5) minus sign would give the opposite vector.
#[test]
fn closed_form_sign_is_plus() {
    let p = Vector3::new(0.4, -1.1, -2.0);
    let k = Vector3::new(0.0, 0.6, 0.8);
    let s = 3.0;
    let closed = run_displacement(&p, &k, s);
    let quad = far_field_quadrature(&p, &k, s, 1e-13);
    assert!(rel(&closed, &quad) < 1e-11);
    assert!((closed + quad).norm() > 1.9 * quad.norm());
}

// ---------------------------------------------------------------------------------------------
// 3. Squirmer surface conditions, far-field limit, incompressibility
// ---------------------------------------------------------------------------------------------

#[test]
fn squirmer_surface_slip() {
    let cfg = reference().surface;
    let mut r = rng(cfg.seed, 3);
    for _ in 0..cfg.samples {
        let radius = 10f64.powf(r.random::<f64>() - 0.5);
        let beta = 8.0 * r.random::<f64>() - 4.0;
        let sq = squirmer(radius, 1.0 + r.random::<f64>(), beta);
        let e = unit_vector(&mut r);
        let rhat = unit_vector(&mut r);
        let x = rhat * (radius * (1.0 + cfg.radial_offset));
        let u_rel = sq.velocity(&x, &e) - e * sq.speed;
        let c = e.dot(&rhat);
        let sin = (1.0 - c * c).sqrt();
        // e_θ: unit vector of increasing polar angle θ (measured from e): (c r̂ − e)/sinθ
        let e_theta = (rhat * c - e) / sin;
        let e_phi = rhat.cross(&e_theta);
        let scale = sq.b1.abs() + sq.b2.abs();
        let slip = sq.b1 * sin + sq.b2 * sin * c;
        assert!(
            u_rel.dot(&rhat).abs() <= cfg.tol * scale,
            "normal {u_rel:?}"
        );
        assert!(
            (u_rel.dot(&e_theta) - slip).abs() <= cfg.tol * scale,
            "tangential {} vs {slip}",
            u_rel.dot(&e_theta)
        );
        assert!(u_rel.dot(&e_phi).abs() <= cfg.tol * scale);
    }
    // Inside the body the field is the body's velocity.
    let sq = squirmer(1.0, 2.0, 1.0);
    let e = Vector3::new(0.0, 0.6, 0.8);
    assert_eq!(sq.velocity(&Vector3::new(0.1, 0.2, 0.3), &e), e * 2.0);
    assert_eq!(sq.velocity(&Vector3::zeros(), &e), e * 2.0);
}

#[test]
fn squirmer_far_field_tends_to_stresslet_as_one_over_r() {
    let cfg = reference().stresslet_limit;
    let dirs = [
        (Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.0, 0.0, 1.0)),
        (Vector3::new(0.0, 0.6, 0.8), Vector3::new(1.0, 0.0, 0.0)),
        (Vector3::new(0.48, 0.6, 0.64), Vector3::new(0.0, -0.8, 0.6)),
        (Vector3::new(1.0, 0.0, 0.0), Vector3::new(-0.8, 0.6, 0.0)),
    ];
    for beta in [2.0, -1.5, 0.3] {
        let sq = squirmer(1.3, 0.7, beta);
        let a = sq.radius;
        for (e, rhat) in dirs {
            let c: f64 = e.dot(&rhat);
            assert!((3.0 * c * c - 1.0).abs() > 0.1, "keep off the nodal cone");
            // leading correction: the source dipole B1 a³ (c r̂ − e/3)/r³
            let coef = (rhat * c - e / 3.0).norm() * sq.b1
                / (sq.kappa().abs() / (a * a))
                / (3.0 * c * c - 1.0).abs();
            for &x in &cfg.radii {
                let rv = rhat * (x * a);
                let u = sq.velocity(&rv, &e);
                let stresslet = stresslet_velocity(&(-rv), &e) * sq.kappa();
                let relerr = (u - stresslet).norm() / stresslet.norm();
                let scaled = relerr * x / coef;
                assert!(
                    (scaled - 1.0).abs() <= cfg.slack / x,
                    "β = {beta}, r/a = {x}: rel {relerr:e}, rel·r/(aC) = {scaled}"
                );
            }
        }
    }
}

/// Fourth-order central-difference divergence and the largest Jacobian entry.
fn fd_divergence<F: Fn(&Vector3<f64>) -> Vector3<f64>>(
    u: F,
    x: &Vector3<f64>,
    h: f64,
) -> (f64, f64) {
    let mut div = 0.0;
    let mut scale = 0.0_f64;
    for j in 0..3 {
        let mut d = Vector3::zeros();
        d[j] = h;
        let du = (-u(&(x + d * 2.0)) + u(&(x + d)) * 8.0 - u(&(x - d)) * 8.0 + u(&(x - d * 2.0)))
            / (12.0 * h);
        div += du[j];
        scale = scale.max(du.amax());
    }
    (div, scale)
}

#[test]
fn both_fields_are_divergence_free() {
    let cfg = reference().divergence;
    let mut r = rng(cfg.seed, 4);
    let mut worst = [0.0_f64; 2];
    for _ in 0..cfg.samples {
        let sq = squirmer(1.0, 1.0, 6.0 * r.random::<f64>() - 3.0);
        let e = unit_vector(&mut r);
        // stencil reaches 2h = 2e-3 r: stays outside the body for r ≥ 1.2 a
        let x = unit_vector(&mut r) * (1.2 + 20.0 * r.random::<f64>());
        let h = cfg.step * x.norm();
        let (div, scale) = fd_divergence(|y| sq.velocity(y, &e), &x, h);
        assert!(
            div.abs() <= cfg.tol * scale,
            "squirmer div {div:e}, scale {scale:e}"
        );
        worst[0] = worst[0].max(div.abs() / scale);
        // the test can fail: a source-like perturbation δ (a/r)³ r̂ has ∇·u = −δ a³/r⁴
        let d = cfg.perturbation;
        let (div_p, _) = fd_divergence(|y| sq.velocity(y, &e) + y * (d / y.norm().powi(4)), &x, h);
        let expect = -d / x.norm().powi(4);
        assert!((div_p - expect).abs() <= cfg.tol * scale);
        assert!(div_p.abs() > 10.0 * cfg.tol * scale);

        let (div, scale) = fd_divergence(|y| stresslet_velocity(y, &e), &x, h);
        assert!(
            div.abs() <= cfg.tol * scale,
            "stresslet div {div:e}, scale {scale:e}"
        );
        worst[1] = worst[1].max(div.abs() / scale);
    }
    println!(
        "worst |div|/|∇u|: squirmer {:.2e}, stresslet {:.2e}",
        worst[0], worst[1]
    );
}

// ---------------------------------------------------------------------------------------------
// 4. Pusher / puller signs
// ---------------------------------------------------------------------------------------------

#[test]
fn pushers_push_ahead_and_pull_sideways_pullers_the_opposite() {
    let k = Vector3::new(0.0, 0.6, 0.8);
    let (n, _) = orthonormal_pair(&k);
    for beta in [2.0, 0.5, -0.5, -2.0] {
        let params = SwimmerParams {
            radius: 1.0,
            speed: 1.0,
            beta,
        };
        let kv = params.kappa_over_v();
        // tracer 10 ahead on the axis (swimmer behind it), run of 4: pushed along +k for β > 0
        let ahead = run_displacement(&(-k * 10.0), &k, 4.0) * kv;
        assert!(ahead.dot(&k) * beta.signum() > 0.0, "β = {beta}: {ahead:?}");
        assert!((ahead - k * ahead.dot(&k)).norm() < 1e-15 * ahead.norm());
        // tracer to the side at distance 3 of the path, run passing symmetrically: pulled in
        // toward the path (+n, since p = x_swimmer − x_tracer has impact +3n) for β > 0
        let side = run_displacement(&(n * 3.0 - k * 2.0), &k, 4.0) * kv;
        assert!(side.dot(&n) * beta.signum() > 0.0, "β = {beta}: {side:?}");
        // and the same signs from the velocity (stresslet) directly
        let v_ahead = stresslet_velocity(&(-k * 10.0), &k) * kv;
        assert!(v_ahead.dot(&k) * beta.signum() > 0.0);
        let v_side = stresslet_velocity(&(n * 3.0), &k) * kv;
        assert!(v_side.dot(&n) * beta.signum() > 0.0);
        // far from the body the squirmer agrees in sign with its stresslet
        let sq = Squirmer::new(&params);
        let d = sq.fixed_tracer_displacement(&(-k * 1000.0), &k, 400.0);
        assert!(d.dot(&k) * beta.signum() > 0.0, "β = {beta}: {d:?}");
    }
    // β = 0 is a neutral squirmer (potential flow): it still pushes a tracer ahead of it.
    let sq = squirmer(1.0, 1.0, 0.0);
    let d = sq.fixed_tracer_displacement(&(-k * 10.0), &k, 4.0);
    assert!(d.dot(&k) > 0.0);
}

// ---------------------------------------------------------------------------------------------
// 5. ∫|Δ|² d³r = 8π (κ/V)² λ
// ---------------------------------------------------------------------------------------------

/// Map `u ∈ [0, 1)` to `[x0, ∞)` (`dir = 1`) or `(−∞, x0]` (`dir = −1`), `x = x0 ± u/(1−u)`;
/// returns `(x, dx/du)`.
fn to_infinite(u: f64, x0: f64, dir: f64) -> (f64, f64) {
    let w = 1.0 - u;
    (x0 + dir * u / w, 1.0 / (w * w))
}

#[test]
fn bulk_integral_of_squared_displacement_is_eight_pi_lambda() {
    let cfg = reference().bulk_integral;
    let lambda = cfg.lambda;
    let k = Vector3::z();
    let inner_opts = QuadOptions {
        rel_tol: cfg.inner_rel_tol,
        max_evals: 1_000_000,
        ..QuadOptions::default()
    };
    let outer_opts = QuadOptions {
        rel_tol: cfg.outer_rel_tol,
        max_evals: 1_000_000,
        ..QuadOptions::default()
    };
    let mut inner_evals = 0usize;
    // Tracer at (ρ, 0, z); the run goes from the origin to λ ẑ, so p = x_swimmer − x_tracer
    // = (−ρ, 0, −z). Returns (∫ 2πρ |Δ|² dρ, its error estimate) over ρ ∈ [0, ∞).
    let mut radial = |z: f64| -> (f64, f64) {
        let f = |rho: f64| {
            let d = run_displacement(&Vector3::new(-rho, 0.0, -z), &k, lambda);
            std::f64::consts::TAU * rho * d.norm_squared()
        };
        // [0, 1] directly; [1, ∞) via ρ = 1/u (integrand ~ 2π λ² u du there)
        let q1 = integrate(f, 0.0, 1.0, &inner_opts);
        let q2 = integrate(
            |u: f64| if u > 0.0 { f(1.0 / u) / (u * u) } else { 0.0 },
            0.0,
            1.0,
            &inner_opts,
        );
        inner_evals += q1.evaluations + q2.evaluations;
        assert!(q1.converged && q2.converged, "inner quadrature at z = {z}");
        (q1.value + q2.value, q1.error + q2.error)
    };
    // Outer over z with breakpoints at the run ends (log singularities of the inner integral);
    // the tails z < −1 and z > λ + 1 mapped to [0, 1). The inner error rides along as the
    // second component and is integrated the same way.
    let mut total = 0.0;
    let mut err = 0.0;
    let mut outer_evals = 0usize;
    let finite_pieces = [(-1.0, 0.0), (0.0, lambda), (lambda, lambda + 1.0)];
    for (lo, hi) in finite_pieces {
        let q = integrate_vec(
            |z| {
                let (v, e) = radial(z);
                Vector3::new(v, e, 0.0)
            },
            lo,
            hi,
            &outer_opts,
        );
        assert!(q.converged);
        total += q.value.x;
        err += q.error + q.value.y.abs();
        outer_evals += q.evaluations;
    }
    for (x0, dir) in [(-1.0, -1.0), (lambda + 1.0, 1.0)] {
        let q = integrate_vec(
            |u| {
                let (z, jac) = to_infinite(u, x0, dir);
                let (v, e) = radial(z);
                Vector3::new(v * jac, e * jac, 0.0)
            },
            0.0,
            1.0,
            &outer_opts,
        );
        assert!(q.converged);
        total += q.value.x;
        err += q.error + q.value.y.abs();
        outer_evals += q.evaluations;
    }
    let exact = cfg.exact_over_pi * std::f64::consts::PI * lambda;
    println!(
        "∫|Δ|² d³r = {total:.15} (8πλ = {exact:.15}), diff {:.2e}, reported error {err:.2e}, \
         outer evals {outer_evals}, inner evals {inner_evals}",
        total - exact
    );
    assert!(
        err <= cfg.max_reported_rel_error * exact,
        "reported error {err:e}"
    );
    assert!(
        (total - exact).abs() <= cfg.sigma_factor * err + 1e-12 * exact,
        "{total} vs {exact} (reported error {err:e})"
    );
}

// ---------------------------------------------------------------------------------------------
// 6. Hard cases: finite everywhere, scale covariance
// ---------------------------------------------------------------------------------------------

#[test]
fn hard_cases_are_finite_and_scale_covariant() {
    let cases = reference().hard_case;
    assert!(cases.len() >= 6);
    let scales: Vec<f64> = (-20..=20).map(|j| 10f64.powi(10 * j)).collect();
    for c in &cases {
        let p = Vector3::from(c.p);
        let k = Vector3::from(c.k).normalize();
        let base = run_displacement(&p, &k, c.s);
        assert!(finite(&base), "{}", c.label);
        if c.s == 0.0 {
            assert_eq!(base, Vector3::zeros(), "{}", c.label);
        }
        for &m in &scales {
            // far field: A_k has degree −1
            let d = run_displacement(&(p * m), &k, c.s * m);
            assert!(finite(&d), "{} at scale {m:e}", c.label);
            assert!(
                (d * m - base).norm() <= 1e-13 * base.norm(),
                "{} at scale {m:e}: {:?} vs {:?}",
                c.label,
                d * m,
                base
            );
            assert!(finite(&a_k(&(p * m), &k)), "{}", c.label);
            assert!(finite(&stresslet_velocity(&(p * m), &k)), "{}", c.label);
            for beta in [0.0, 2.0, -2.0, 1e6, -1e6] {
                // squirmer with a = 1 at every scale: finite (inside the body too)
                let sq = squirmer(1.0, 1.0, beta);
                let d = sq.fixed_tracer_displacement(&(p * m), &k, c.s * m);
                assert!(finite(&d), "{} at scale {m:e}, β = {beta}", c.label);
                assert!(finite(&sq.velocity(&(p * m), &k)), "{}", c.label);
                // all lengths scaled together (a = 0.5 m): Δ has degree +1, u degree 0
                let sq1 = squirmer(0.5, 1.0, beta);
                let sqm = squirmer(0.5 * m, 1.0, beta);
                let d1 = sq1.fixed_tracer_displacement(&p, &k, c.s);
                let dm = sqm.fixed_tracer_displacement(&(p * m), &k, c.s * m);
                assert!(finite(&d1) && finite(&dm));
                assert!(
                    (dm / m - d1).norm() <= 1e-13 * d1.norm(),
                    "{} at scale {m:e}, β = {beta}: {:?} vs {d1:?}",
                    c.label,
                    dm / m
                );
                let u1 = sq1.velocity(&p, &k);
                let um = sqm.velocity(&(p * m), &k);
                assert!((um - u1).norm() <= 1e-13 * u1.norm(), "{}", c.label);
            }
        }
    }
}
