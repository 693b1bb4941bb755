//! Tests of the fast D_rr estimator against exact values, an independent quadrature, known
//! limits and its own reported standard errors. Sizes and references: tests/data/drr.toml.

use nalgebra::Vector3;
use rand::RngExt;
use serde::Deserialize;
use stir::domain::Domain;
use stir::driver::Exec;
use stir::estimate::drr::{estimate_drr, DrrConfig, DrrResult};
use stir::kernel::quadrature::{integrate, QuadOptions};
use stir::model::Model;
use stir::rng::{stream, Purpose};
use stir::run::run_effect;
use stir::scene::{ChainLength, DrrStop};
use stir::stats::{student_t_quantile, Tally};
use stir::swimmer::{unit_vector, RunLaw, SwimmerParams, TumbleLaw};

#[derive(Deserialize)]
struct Reference {
    bulk_ratio: f64,
    z_max: f64,
    coverage_seeds: u64,
    coverage_samples: u64,
    coverage_lo: f64,
    coverage_hi: f64,
    exclusion_lambdas: Vec<f64>,
    tiny_lambda: f64,
    tiny_box: f64,
    tiny_seeds: u64,
    tiny_samples: u64,
}

fn reference() -> Reference {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/drr.toml"))
        .expect("tests/data/drr.toml");
    toml::from_str(&text).expect("valid reference file")
}

fn config(domain: Domain, lambda: f64, exclusion: f64, samples: u64, seed: u64) -> DrrConfig {
    let model = Model {
        swimmer: SwimmerParams {
            radius: 1.0,
            speed: 1.0,
            beta: 2.0,
        },
        run_law: RunLaw::Fixed(lambda),
        tumble: TumbleLaw::Uniform,
        domain,
        density: 1e-6,
        exclusion,
    };
    let exec = Exec { seed, threads: 0 };
    DrrConfig::new(model, DrrStop::Samples(samples), ChainLength::Lags(0), exec)
}

fn z(r: &DrrResult, exact: f64) -> f64 {
    (r.ratio.value - exact) / r.ratio.stderr
}

fn assert_finite(r: &DrrResult) {
    for x in [
        r.d.value,
        r.ratio.value,
        r.single_run_ratio.value,
        r.correlation_ratio.value,
        r.d_bulk,
        r.wall_s,
    ] {
        assert!(x.is_finite(), "non-finite output in {r:?}");
    }
}

#[test]
fn bulk_ratio_is_one_in_open_space_without_exclusion() {
    let re = reference();
    let r = estimate_drr(&config(Domain::unbounded(), 100.0, 0.0, 4_000_000, 11)).unwrap();
    assert!(z(&r, re.bulk_ratio).abs() < re.z_max, "{r:?}");
    // The error bar is small enough to mean something: ≤ 1e-3 at 4e6 samples.
    assert!(r.ratio.stderr < 1e-3, "{r:?}");
}

#[test]
fn exponential_runs_give_the_same_bulk_ratio() {
    let re = reference();
    let mut c = config(Domain::unbounded(), 50.0, 0.0, 4_000_000, 12);
    c.model.run_law = RunLaw::Exponential(50.0);
    let r = estimate_drr(&c).unwrap();
    assert!(z(&r, re.bulk_ratio).abs() < re.z_max, "{r:?}");
}

#[test]
fn error_bars_cover_the_exact_value_95_percent_of_the_time() {
    let re = reference();
    let t = student_t_quantile(0.05, (re.coverage_samples - 1) as f64);
    let mut covered = 0u64;
    for seed in 0..re.coverage_seeds {
        let mut c = config(
            Domain::unbounded(),
            30.0,
            0.0,
            re.coverage_samples,
            1000 + seed,
        );
        c.exec.threads = 1;
        let r = estimate_drr(&c).unwrap();
        if (r.ratio.value - re.bulk_ratio).abs() <= t * r.ratio.stderr {
            covered += 1;
        }
    }
    let frac = covered as f64 / re.coverage_seeds as f64;
    assert!(
        (re.coverage_lo..=re.coverage_hi).contains(&frac),
        "coverage {frac} over {} seeds",
        re.coverage_seeds
    );
}

/// `∫|Δ|² d³r` over tracer positions farther than `a` from the run (0,0,0)→(0,0,λ), by nested
/// adaptive quadrature in cylindrical coordinates, with the naive closed form `A(p_f) − A(p_i)`
/// evaluated directly (independent of the estimator's sampling and of the stable kernel).
fn capsule_integral(lambda: f64, a: f64) -> f64 {
    let k = Vector3::new(0.0, 0.0, 1.0);
    let a_k = |p: Vector3<f64>| {
        let r = p.norm();
        (k + p * (k.dot(&p) / (r * r))) / r
    };
    let d2 = |rho: f64, zt: f64| {
        // tracer at (ρ, 0, z): swimmer start relative to tracer p = (−ρ, 0, −z)
        let p = Vector3::new(-rho, 0.0, -zt);
        (a_k(p + k * lambda) - a_k(p)).norm_squared()
    };
    let opts = QuadOptions {
        abs_tol: 0.0,
        rel_tol: 1e-10,
        max_depth: 50,
        max_evals: 20_000,
    };
    let inner = |zt: f64| {
        let dz = if zt < 0.0 {
            -zt
        } else if zt > lambda {
            zt - lambda
        } else {
            0.0
        };
        let rho_min = (a * a - dz * dz).max(0.0).sqrt();
        // ρ = ρ_min + u/(1−u)·s maps [0,1) onto [ρ_min, ∞)
        let s = lambda.max(a);
        integrate(
            |u: f64| {
                if u >= 1.0 {
                    return 0.0;
                }
                let rho = rho_min + s * u / (1.0 - u);
                let jac = s / ((1.0 - u) * (1.0 - u));
                2.0 * std::f64::consts::PI * rho * d2(rho, zt) * jac
            },
            0.0,
            1.0,
            &opts,
        )
        .value
    };
    let outer = QuadOptions {
        max_evals: 4_000,
        ..opts
    };
    let s = lambda.max(a);
    let tail = |sign: f64, z0: f64| {
        integrate(
            |v: f64| {
                if v >= 1.0 {
                    return 0.0;
                }
                let zt = z0 + sign * s * v / (1.0 - v);
                inner(zt) * s / ((1.0 - v) * (1.0 - v))
            },
            0.0,
            1.0,
            &outer,
        )
        .value
    };
    let mid = |lo: f64, hi: f64| integrate(&inner, lo, hi, &outer).value;
    tail(-1.0, -a)
        + mid(-a, 0.0)
        + mid(0.0, lambda)
        + mid(lambda, lambda + a)
        + tail(1.0, lambda + a)
}

#[test]
fn exclusion_matches_quadrature_of_the_capsule_integral() {
    let re = reference();
    for &lambda in &re.exclusion_lambdas {
        let exact = capsule_integral(lambda, 1.0) / (8.0 * std::f64::consts::PI * lambda);
        let r = estimate_drr(&config(Domain::unbounded(), lambda, 1.0, 2_000_000, 21)).unwrap();
        assert!(
            z(&r, exact).abs() < re.z_max,
            "λ = {lambda}: estimate {} ± {}, quadrature {exact}",
            r.ratio.value,
            r.ratio.stderr
        );
        assert!(exact < 1.0);
    }
}

/// The share of the open-space integral `∫ E_k|Δ|²` outside the exclusion sphere of radius `eps`
/// that lies outside the cube of half-side `h`, for runs far shorter than `eps`: there
/// `E_k|Δ|² ∝ ρ⁻⁴` (a point stresslet, isotropic once averaged over `k`), so the share is
/// `∫_{outside cube} ρ⁻⁴ / ∫_{ρ > eps} ρ⁻⁴ = (eps/h)(1 − J/4π)`, with
/// `J = ∫_{[-1,1]³ ∖ ball} ρ⁻⁴ d³x = ∫ dΩ (1 − max_i |u_i|)` by a midpoint rule on the sphere.
fn outside_cube_share(eps: f64, h: f64) -> f64 {
    let n = 600;
    let mut j = 0.0;
    for a in 0..n {
        let mu = -1.0 + (a as f64 + 0.5) * 2.0 / n as f64;
        let st = (1.0 - mu * mu).sqrt();
        for b in 0..n {
            let phi = (b as f64 + 0.5) * 2.0 * std::f64::consts::PI / n as f64;
            let m = (st * phi.cos())
                .abs()
                .max((st * phi.sin()).abs())
                .max(mu.abs());
            j += 1.0 - m;
        }
    }
    j *= (2.0 / n as f64) * (2.0 * std::f64::consts::PI / n as f64);
    (eps / h) * (1.0 - j / (4.0 * std::f64::consts::PI))
}

/// Runs far shorter than the exclusion radius in a large box (issue: at λ = 1e-6, L = 250 the
/// seeds gave 2.5e-12 ± 0.6e-12 to 1.6e-11 ± 1.0e-11, every run excluded but a rare few): every
/// seed agrees with the open-space quadrature restricted to the cube. For a swimmer in the
/// tracer's cube the minimum image is the swimmer itself, so the box integrand is the open-space
/// one there; what the box leaves out is the far tail outside the cube, `(ε/h)(1 − J/4π)` of
/// the whole (0.66% at L = 250), which the error bars resolve.
#[test]
fn runs_much_shorter_than_the_exclusion_are_estimated_with_honest_errors_in_a_box() {
    let re = reference();
    let (lambda, side) = (re.tiny_lambda, re.tiny_box);
    let open = capsule_integral(lambda, 1.0) / (8.0 * std::f64::consts::PI * lambda);
    let exact = open * (1.0 - outside_cube_share(1.0, 0.5 * side));
    for seed in 1..=re.tiny_seeds {
        let cfg = config(Domain::periodic(side), lambda, 1.0, re.tiny_samples, seed);
        let r = estimate_drr(&cfg).unwrap();
        assert!(
            z(&r, exact).abs() < re.z_max && r.ratio.stderr < 0.05 * exact,
            "seed {seed}: estimate {} ± {}, quadrature {exact}",
            r.ratio.value,
            r.ratio.stderr
        );
    }
}

#[test]
fn with_exclusion_the_ratio_tends_to_one_for_long_runs() {
    // I(a/λ) → I(0): the deficit 1 − ratio shrinks as λ/a grows.
    let deficits: Vec<f64> = [10.0, 100.0, 1e4]
        .iter()
        .map(|&l| {
            1.0 - estimate_drr(&config(Domain::unbounded(), l, 1.0, 1_000_000, 31))
                .unwrap()
                .ratio
                .value
        })
        .collect();
    assert!(
        deficits[0] > deficits[1] && deficits[1] > deficits[2].abs(),
        "{deficits:?}"
    );
    let r = estimate_drr(&config(Domain::unbounded(), 1e4, 1.0, 1_000_000, 32)).unwrap();
    let exact = capsule_integral(1e4, 1.0) / (8.0 * std::f64::consts::PI * 1e4);
    assert!(
        (exact - 1.0).abs() < 1e-2 && z(&r, exact).abs() < 4.0,
        "{r:?} vs {exact}"
    );
}

#[test]
fn uniform_tumbles_are_uncorrelated_in_open_space() {
    let mut c = config(Domain::unbounded(), 20.0, 0.0, 1_000_000, 41);
    c.chain = ChainLength::Lags(4);
    let r = estimate_drr(&c).unwrap();
    let zc = r.correlation_ratio.value / r.correlation_ratio.stderr;
    assert!(zc.abs() < 4.0, "correlation {:?}", r.correlation_ratio);
    assert!(z(&r, r.single_run_ratio.value).abs() < 4.0);
}

#[test]
fn correlated_tumbles_change_the_long_time_value() {
    for tumble in [
        TumbleLaw::MeanCosine(0.33),
        TumbleLaw::FixedAngle(60f64.to_radians()),
    ] {
        let mut c = config(Domain::unbounded(), 20.0, 1.0, 200_000, 42);
        c.model.tumble = tumble;
        c.chain = ChainLength::Auto;
        let r = estimate_drr(&c).unwrap();
        let zc = r.correlation_ratio.value / r.correlation_ratio.stderr;
        assert!(
            zc.abs() > 6.0,
            "{tumble:?}: correlation {:?}",
            r.correlation_ratio
        );
        eprintln!(
            "{tumble:?}: single {:.4} ± {:.4}, long {:.4} ± {:.4}, lags {}",
            r.single_run_ratio.value,
            r.single_run_ratio.stderr,
            r.ratio.value,
            r.ratio.stderr,
            r.chain
        );
    }
}

#[test]
fn box_limits_for_both_conventions() {
    for domain in [Domain::periodic(1000.0), Domain::antipodal(1000.0)] {
        // λ/L → 0: the bulk value (ε = 0, so λ/L is the only scale).
        let mut c = config(domain, 1.0, 0.0, 200_000, 51);
        c.chain = ChainLength::Auto;
        let small = estimate_drr(&c).unwrap();
        assert!(
            (small.ratio.value - 1.0).abs() < 0.01,
            "{domain:?} λ/L=1e-3: {small:?}"
        );
    }
    // λ/L → ∞, antipodal: crossings telescope, so a run's displacement stays bounded and
    // D ∝ L/λ → 0: x·g(x) is constant from x = 10 to x = 1000.
    let g = |x: f64, n: u64| {
        estimate_drr(&config(Domain::antipodal(100.0), x * 100.0, 0.0, n, 52))
            .unwrap()
            .ratio
    };
    let (g10, g1000) = (g(10.0, 200_000), g(1000.0, 20_000));
    assert!(g1000.value < 1e-3, "antipodal λ/L=1000: {g1000:?}");
    let (a, b) = (10.0 * g10.value, 1000.0 * g1000.value);
    let se = ((10.0 * g10.stderr).powi(2) + (1000.0 * g1000.stderr).powi(2)).sqrt();
    assert!(
        (a - b).abs() < 4.0 * se,
        "x·g(x): {a} at 10, {b} at 1000 (σ {se})"
    );
    // λ/L → ∞, periodic, point dipoles (ε = 0): g falls from λ/L = 1 to 100 but far more
    // slowly than 1/x, towards a plateau near 0.05 (README, "The collapse figure"): the
    // minimum-image field jumps at the cube faces, each crossing kicks the tracer, and
    // near-lattice directions drift (tests/domain.rs shows the drift of a lattice run).
    // Assert the decrease we can resolve within the test budget.
    let p = |x: f64, n: u64| {
        estimate_drr(&config(Domain::periodic(100.0), x * 100.0, 0.0, n, 53))
            .unwrap()
            .ratio
    };
    let (p1, p10, p100) = (p(1.0, 200_000), p(10.0, 100_000), p(100.0, 20_000));
    assert!(p1.value > p10.value + 4.0 * p10.stderr, "{p1:?} {p10:?}");
    assert!(
        p10.value > p100.value + 4.0 * p100.stderr,
        "{p10:?} {p100:?}"
    );
    assert!(p100.value < 0.1, "{p100:?}");
    // λ/L → ∞, periodic, with the exclusion ε = a: g → 0 after all. A run sweeps a tube of
    // volume π a² λ; once that is many box volumes it passes within a of the tracer and is
    // excluded, except near-lattice directions whose measure vanishes. That happens at
    // λ ≳ L³/(π a²), so it is not a function of λ/L alone: in a box L = 4a it is complete by
    // λ/L = 1e4, while at L = 100a the plateau holds beyond λ/L = 1e3.
    let q =
        |x: f64, n: u64| estimate_drr(&config(Domain::periodic(4.0), x * 4.0, 1.0, n, 54)).unwrap();
    let (q1, q10, q_inf) = (q(1.0, 40_000), q(10.0, 40_000), q(1e4, 1_024));
    assert!(
        q1.ratio.value > q10.ratio.value + 4.0 * q10.ratio.stderr,
        "{q1:?} {q10:?}"
    );
    assert!(
        q_inf.ratio.value <= 4.0 * q_inf.ratio.stderr && q_inf.ratio.value < 1e-3,
        "{q_inf:?}"
    );
    assert!(
        q_inf.excluded_runs as f64 > 0.999 * q_inf.runs as f64,
        "{q_inf:?}"
    );
}

/// `D/D_bulk` by plain Monte Carlo: chains of `2m` runs of length `λ` with uniform tumbles,
/// placed uniformly in the box, evaluated forwards with `run_effect`; no importance sampling.
/// With `ε > 0` the integrand is bounded, so the variance is finite. Ratio:
/// `V_box E[C] / (8πλ)`, `C = (1/M) Σ|Δ_j|² + 2 Σ_l (1/(M−l)) Σ_j Δ_j·Δ_{j+l}` (κ/V = 1).
fn plain_uniform_ratio(domain: Domain, lambda: f64, eps: f64, m: usize, n: u64) -> (f64, f64) {
    let l = domain.side().unwrap();
    let h = 0.5 * l;
    let runs = 2 * m;
    let mut t = Tally::default();
    let mut rng = stream(77, Purpose::SelfCheck, 9);
    let mut d = vec![Vector3::zeros(); runs];
    for _ in 0..n {
        let mut x = Vector3::new(
            h * (2.0 * rng.random::<f64>() - 1.0),
            h * (2.0 * rng.random::<f64>() - 1.0),
            h * (2.0 * rng.random::<f64>() - 1.0),
        );
        for dj in d.iter_mut() {
            let e = run_effect(&domain, &x, &unit_vector(&mut rng), lambda);
            *dj = if e.min_dist_sq < eps * eps {
                Vector3::zeros()
            } else {
                e.delta
            };
            x = e.end;
        }
        let mut c = d.iter().map(|v| v.norm_squared()).sum::<f64>() / runs as f64;
        for lag in 1..=m {
            let sum: f64 = (0..runs - lag).map(|j| d[j].dot(&d[j + lag])).sum();
            c += 2.0 * sum / (runs - lag) as f64;
        }
        t.push(c * l * l * l / (8.0 * std::f64::consts::PI * lambda));
    }
    (t.mean(), t.stderr())
}

#[test]
fn importance_sampling_matches_plain_sampling_for_long_antipodal_chains() {
    // Antipodal runs of 10 L wrap about 10 times, and the end of such a run moves by ~10 δ
    // when its start moves by δ: along a chain of 32 runs, rounding grows to the box size.
    // The estimator must therefore never assume that two evaluations of a chain (say, folded
    // back from the placed vertex and then forwards again) pass through the same points; an
    // earlier version did, and was 11% off here. Plain uniform sampling, which evaluates each
    // chain once, forwards, is the independent reference.
    let domain = Domain::antipodal(10.0);
    let (plain, plain_se) = plain_uniform_ratio(domain, 100.0, 1.0, 16, 20_000);
    let mut c = config(domain, 100.0, 1.0, 20_000, 58);
    c.chain = ChainLength::Lags(16);
    let r = estimate_drr(&c).unwrap();
    let se = (plain_se.powi(2) + r.ratio.stderr.powi(2)).sqrt();
    assert!(
        (r.ratio.value - plain).abs() < 4.0 * se,
        "importance-sampled {:?} vs plain {plain} ± {plain_se}",
        r.ratio
    );
}

#[test]
fn chain_length_is_converged() {
    // At λ/L = 0.8, where box correlations are largest, doubling the automatic chain length
    // changes the long-time value by less than the combined error.
    for domain in [Domain::periodic(100.0), Domain::antipodal(100.0)] {
        let mut auto = config(domain, 80.0, 1.0, 40_000, 55);
        auto.chain = ChainLength::Auto;
        let mut long = auto.clone();
        long.chain = ChainLength::Lags(2 * auto.lags());
        let (ra, rl) = (estimate_drr(&auto).unwrap(), estimate_drr(&long).unwrap());
        let se = (ra.ratio.stderr.powi(2) + rl.ratio.stderr.powi(2)).sqrt();
        assert!(
            (ra.ratio.value - rl.ratio.value).abs() < 3.0 * se,
            "{ra:?} vs {rl:?}"
        );
        // and the correlation correction itself is resolved (a few percent, many σ)
        assert!(
            ra.correlation_ratio.value.abs() > 5.0 * ra.correlation_ratio.stderr,
            "{ra:?}"
        );
    }
}

#[test]
fn hard_cases_are_finite() {
    let l = 100.0;
    for domain in [Domain::periodic(l), Domain::antipodal(l)] {
        for x in [1e-4, 1e-2, 1.0, 1e2, 1e3] {
            let n = if x > 10.0 { 200 } else { 5_000 };
            let mut c = config(domain, x * l, 1.0, n, 61);
            c.chain = ChainLength::Auto;
            assert_finite(&estimate_drr(&c).unwrap());
        }
    }
    // λ smaller than the exclusion; exclusion 0; a box barely larger than 2a (both conventions).
    let cases = [
        (Domain::unbounded(), 0.3, 1.0, 62),
        (Domain::periodic(50.0), 0.3, 0.0, 63),
        (Domain::periodic(2.0 + 1e-9), 1.0, 1.0, 64),
        (Domain::antipodal(2.0 + 1e-9), 5.0, 1.0, 65),
    ];
    for (domain, lambda, exclusion, seed) in cases {
        assert_finite(&estimate_drr(&config(domain, lambda, exclusion, 20_000, seed)).unwrap());
    }
    // One sample.
    let one = estimate_drr(&config(Domain::periodic(100.0), 10.0, 1.0, 1, 66)).unwrap();
    assert_finite(&one);
    assert_eq!(one.samples, 1);
    // β = 0: no dipole, D = 0 exactly.
    let mut c = config(Domain::unbounded(), 10.0, 1.0, 10_000, 67);
    c.model.swimmer.beta = 0.0;
    let r = estimate_drr(&c).unwrap();
    assert_finite(&r);
    assert_eq!(r.d.value, 0.0);
}

#[test]
fn same_output_on_one_and_two_threads() {
    let mut a = config(Domain::periodic(100.0), 80.0, 1.0, 100_000, 71);
    a.chain = ChainLength::Lags(3);
    let mut b = a.clone();
    a.exec.threads = 1;
    b.exec.threads = 2;
    let (ra, rb) = (estimate_drr(&a).unwrap(), estimate_drr(&b).unwrap());
    assert_eq!(ra.d, rb.d);
    assert_eq!(ra.single_run_ratio, rb.single_run_ratio);
    assert_eq!(ra.lag_ratios, rb.lag_ratios);
}

#[test]
fn relative_error_per_sample_is_flat_across_lambda_over_box() {
    // Same sample count; the per-sample relative spread σ√N/|mean| must not blow up at small
    // λ/L (uniform sampling would make it grow without bound).
    let l = 1000.0;
    let mut spreads = Vec::new();
    for x in [0.01, 0.1, 1.0, 10.0] {
        let r = estimate_drr(&config(Domain::periodic(l), x * l, 1.0, 400_000, 81)).unwrap();
        spreads.push(r.ratio.stderr / r.ratio.value * (r.samples as f64).sqrt());
    }
    let max = spreads.iter().cloned().fold(0.0, f64::max);
    let min = spreads.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(max / min < 4.0, "per-sample relative spreads {spreads:?}");
}
