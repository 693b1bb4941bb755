//! The entrainment–reorientation split (`stir::estimate::split`) against exact values, an
//! independent computation of `D_entr`, its `λ → ∞` limit, the event engine, and hard cases.
//!
//! Every statistical check is `|a − b| < 4σ` with `σ` the errors the code reports.

use std::f64::consts::PI;

use stir::domain::Domain;
use stir::driver::Exec;
use stir::estimate::split::{
    entrainment, entrainment_by_sampling, estimate_split, CaptureChoice, CaptureWeights,
    EntrainmentSettings, SplitConfig, SplitResult,
};
use stir::kernel::squirmer::Squirmer;
use stir::model::Model;
use stir::scene::{ChainLength, DrrStop};
use stir::stats::Estimate;
use stir::swimmer::{RunLaw, SwimmerParams, TumbleLaw};

/// A split of `β` with `run_law`, `samples` chains, `R_near = near` (radius 1, speed 1), the
/// default capture weights.
fn config(beta: f64, run_law: RunLaw, samples: u64, near: f64, seed: u64) -> SplitConfig {
    SplitConfig {
        model: Model {
            swimmer: SwimmerParams {
                radius: 1.0,
                speed: 1.0,
                beta,
            },
            run_law,
            tumble: TumbleLaw::Uniform,
            domain: Domain::unbounded(),
            density: 1e-6,
            exclusion: 0.0,
        },
        stop: DrrStop::Samples(samples),
        chain: ChainLength::Auto,
        near_radius: near,
        tolerance: 1e-8,
        entrainment: EntrainmentSettings::default_for(1.0),
        exec: Exec { seed, threads: 0 },
        capture: CaptureChoice::Auto,
    }
}

fn split(cfg: &SplitConfig) -> SplitResult {
    let r = estimate_split(cfg).expect("the split runs");
    for (name, e) in [
        ("d_total", r.d_total),
        ("d_rr", r.d_rr),
        ("d_entr", r.d_entr),
        ("residual", r.residual),
    ] {
        assert!(
            e.value.is_finite() && e.stderr.is_finite() && e.stderr >= 0.0,
            "{name} = {} ± {} for {cfg:?}",
            e.value,
            e.stderr
        );
    }
    r
}

/// `D_rr = (4π/3) β²` in units of `n V a⁴` for point dipoles with uniform tumbles, whatever the
/// run law and λ (the paper's exact result).
#[test]
fn d_rr_is_four_pi_over_three_beta_squared() {
    for (law, seed) in [(RunLaw::Fixed(10.0), 1), (RunLaw::Exponential(10.0), 2)] {
        let r = split(&config(2.0, law, 40_000, 5.0, seed));
        let exact = 4.0 * PI / 3.0 * 4.0;
        assert!(
            (r.d_rr.value - exact).abs() < 4.0 * r.d_rr.stderr,
            "{law:?}: D_rr = {} ± {}, exact {exact}",
            r.d_rr.value,
            r.d_rr.stderr
        );
        assert!(r.d_rr.stderr < 0.05 * exact, "the test has resolving power");
        assert_eq!(r.samples, 40_000);
    }
}

/// `D_entr` for β = 0 two independent ways: the adaptive ρ quadrature of straight passes and
/// the Monte Carlo average over impact parameters drawn `∝ 1/(ρ + a)`.
#[test]
fn d_entr_by_quadrature_and_by_sampling_agree() {
    let sq = Squirmer::new(&SwimmerParams {
        radius: 1.0,
        speed: 1.0,
        beta: 0.0,
    });
    let e = EntrainmentSettings::default_for(1.0);
    let quad = entrainment(&sq, e, 1e-8);
    let mc = entrainment_by_sampling(&sq, e, 1e-8, 20_000, 7);
    let sigma = quad.stderr.hypot(mc.stderr);
    assert!(
        (quad.value - mc.value).abs() < 4.0 * sigma,
        "quadrature {} ± {}, sampling {} ± {}",
        quad.value,
        quad.stderr,
        mc.value,
        mc.stderr
    );
    assert!(
        mc.stderr < 0.03 * quad.value,
        "the test has resolving power"
    );
}

/// β = 0 has no stresslet (κ = 0): `D_rr = 0`, and as λ → ∞ the runs become the infinite
/// passes of `D_entr`, so `D_total → D_entr` and the residual → 0.
#[test]
fn d_total_tends_to_d_entr_for_long_runs_at_beta_zero() {
    let r = split(&config(0.0, RunLaw::Fixed(1e4), 60_000, 5.0, 3));
    assert_eq!(r.d_rr.value, 0.0);
    let sigma = r.d_total.stderr.hypot(r.d_entr.stderr);
    assert!(
        (r.d_total.value - r.d_entr.value).abs() < 4.0 * sigma,
        "D_total = {} ± {}, D_entr = {} ± {}",
        r.d_total.value,
        r.d_total.stderr,
        r.d_entr.value,
        r.d_entr.stderr
    );
    assert!(r.d_total.stderr < 0.05 * r.d_entr.value);
    assert!(r.near_runs > 0);
    assert_eq!(r.trapped_runs, 0, "β = 0 has no closed streamlines");
}

/// The residual's error comes from the joint samples: it is the error of `D_total − D_rr`
/// combined with the quadrature's, never the sum of two unrelated variances, so it is below
/// `hypot(σ_total, σ_rr)` when the two share their samples.
#[test]
fn the_residual_error_uses_the_shared_samples() {
    let r = split(&config(1.0, RunLaw::Fixed(10.0), 40_000, 5.0, 4));
    let unrelated = r.d_total.stderr.hypot(r.d_rr.stderr);
    assert!(
        r.residual.stderr < unrelated,
        "residual ± {} vs hypot {unrelated}",
        r.residual.stderr
    );
    let diff = r.d_total.value - r.d_rr.value - r.d_entr.value;
    assert!((r.residual.value - diff).abs() <= 1e-9 * diff.abs().max(1.0));
}

/// Hard cases: runs shorter than the body, runs of 10⁶ a, `R_near` below the radius (every run
/// that reaches the body still counts as near) and above λ. Each uses every sample and gives
/// finite values and errors for all five quantities, with `D_rr` exactly 0 at β = 0 (no
/// stresslet) and positive otherwise.
#[test]
fn hard_cases_give_finite_output() {
    for (beta, law, near) in [
        (0.0, RunLaw::Fixed(0.5), 5.0),
        (2.0, RunLaw::Fixed(0.5), 5.0),
        (2.0, RunLaw::Fixed(1e6), 5.0),
        (-1.0, RunLaw::Exponential(1e6), 5.0),
        (2.0, RunLaw::Fixed(10.0), 0.5),
        (2.0, RunLaw::Fixed(10.0), 50.0),
        (-3.0, RunLaw::Fixed(3.0), 20.0),
    ] {
        let case = format!("β = {beta}, {law:?}, R_near = {near}");
        let r = estimate_split(&config(beta, law, 4_000, near, 5)).expect("the split runs");
        assert_eq!(r.samples, 4_000, "{case}");
        for (name, e) in [
            ("d_total", r.d_total),
            ("d_rr", r.d_rr),
            ("d_entr", r.d_entr),
            ("residual", r.residual),
            ("near_part", r.near_part),
        ] {
            assert!(
                e.value.is_finite() && e.stderr.is_finite() && e.stderr >= 0.0,
                "{case}: {name} = {} ± {}",
                e.value,
                e.stderr
            );
        }
        if beta == 0.0 {
            assert_eq!(r.d_rr.value, 0.0, "{case}");
        } else {
            assert!(r.d_rr.value > 0.0, "{case}: D_rr = {}", r.d_rr.value);
        }
    }
}

/// The engine cross-check at test size: a periodic box with `λ/L = 0.05`, far and near field
/// on, dilute (`n = 2.5e-4 a⁻³`, Φ = 1e-3), gives the long-time `D/(nV)` of `stir split`'s
/// `D_total` within 4σ (combined). (At four times the density the engine's near-field `D/(nV)`
/// is some 20% higher at λ ≤ 10 a: the swimmers are no longer independent; see the README.)
#[test]
fn the_engine_agrees_with_d_total() {
    let beta = 0.5;
    let text = format!(
        "version = 1\nname = \"split-engine\"\n[swimmer]\nbeta = {beta}\nrun = {{ law = \"fixed\", length = 10.0 }}\n\
        [domain]\nbc = \"periodic\"\nbox = 200.0\n[suspension]\nswimmers = 2000\n[tracers]\ncount = 128\n\
        [effects]\nfar_field = {{}}\nnear_field = {{ radius = 5.0 }}\n\
        [measure.msd]\nduration = 800.0\nrealizations = 16\ntimes = [100.0, 200.0, 400.0, 600.0, 800.0]\n\
        fit = [200.0, 800.0]\n[run]\nseed = 11\n"
    );
    let s = stir::scene::parse_str(&text, "split-engine.toml").expect("valid scene");
    let r = stir::engine::run_msd(&s, 11, 0, true).unwrap();
    let f = r.fit.unwrap();
    let nv = s.suspension.density * s.swimmer.speed;
    let (d, se) = (f.d / nv, f.d_stderr.unwrap() / nv);
    let sp = split(&config(beta, RunLaw::Fixed(10.0), 100_000, 5.0, 12));
    let sigma = se.hypot(sp.d_total.stderr);
    assert!(
        (d - sp.d_total.value).abs() < 4.0 * sigma,
        "engine D/(nV) = {d} ± {se}, split D_total = {} ± {}",
        sp.d_total.value,
        sp.d_total.stderr
    );
    assert!(
        se < 0.1 * sp.d_total.value,
        "the test has resolving power: engine {d} ± {se}, split {}",
        sp.d_total.value
    );
    assert!(r.counters.get("near_pairs") > 0);
}

/// A split with capture weights `w` (`None`: the default for the point).
fn with_capture(mut cfg: SplitConfig, w: Option<CaptureWeights>) -> SplitConfig {
    cfg.capture = w.map_or(CaptureChoice::Auto, CaptureChoice::Weights);
    cfg
}

fn weights(capture: f64, shell: f64) -> Option<CaptureWeights> {
    Some(CaptureWeights {
        capture,
        shell,
        shell_width: 0.1,
    })
}

/// `|a − b| < k σ_combined` for two estimates.
fn agree(a: &Estimate, b: &Estimate, k: f64) -> bool {
    (a.value - b.value).abs() < k * a.stderr.hypot(b.stderr)
}

/// The capture components change the variance, never the estimate: the natural-rate estimator
/// (capture weights 0) and mixtures with closed-region and shell components agree within 4σ
/// (combined), for a pusher and a puller (their regions lie on opposite sides of the body) and
/// for fixed and exponential runs (whose run lengths vary from chain to chain). λ = 10 a keeps
/// the natural-rate estimator's error at a few percent at test size; the two mixtures of the
/// first case are also compared with each other.
#[test]
fn capture_components_leave_the_estimate_unchanged() {
    // (β, run law, seed, the mixtures' (w_c, w_s), their chains)
    type Case = (f64, RunLaw, u64, &'static [(f64, f64)], u64);
    let cases: [Case; 3] = [
        (
            2.0,
            RunLaw::Fixed(10.0),
            21,
            &[(0.1, 0.0), (0.6, 0.05)],
            16_384,
        ),
        (-2.0, RunLaw::Fixed(10.0), 22, &[(0.3, 0.1)], 16_384),
        (2.0, RunLaw::Exponential(10.0), 23, &[(0.3, 0.0)], 32_768),
    ];
    for (beta, law, seed, mixes, n) in cases {
        let natural = split(&with_capture(
            config(beta, law, 120_000, 5.0, seed),
            weights(0.0, 0.0),
        ));
        assert!(
            natural.d_total.stderr < 0.05 * natural.d_total.value,
            "resolving power"
        );
        let runs: Vec<SplitResult> = mixes
            .iter()
            .map(|&(c, sh)| {
                split(&with_capture(
                    config(beta, law, n, 5.0, seed + 100),
                    weights(c, sh),
                ))
            })
            .collect();
        for (m, w) in runs.iter().zip(mixes) {
            println!(
                "β {beta} {law:?}: natural {} ± {}, mixture {w:?}: {} ± {} (rides {} ± {}, {} drawn)",
                natural.d_total.value,
                natural.d_total.stderr,
                m.d_total.value,
                m.d_total.stderr,
                m.d_ride.value,
                m.d_ride.stderr,
                m.capture_drawn
            );
            assert!(
                agree(&natural.d_total, &m.d_total, 4.0),
                "β {beta}, mixture {w:?}"
            );
            assert!(
                agree(&natural.residual, &m.residual, 4.0),
                "β {beta}, mixture {w:?}"
            );
            assert!(m.capture_drawn > 0 && m.trapped_runs > natural.trapped_runs);
            assert!(m.d_total.stderr < 0.03 * m.d_total.value, "resolving power");
        }
        if let [a, b] = &runs[..] {
            assert!(
                agree(&a.d_total, &b.d_total, 4.0),
                "β {beta}: the two mixtures"
            );
        }
    }
}

/// Time reversal maps a pusher's run onto a puller's (B2 → −B2) along −k, traversed backwards;
/// uniform starts map onto uniform ends (the flow is incompressible) and uniform tumbles are
/// reversible, so `D_total` and the residual are the same at β and −β, exactly. The capture
/// regions lie on opposite sides of the body, so this catches a sign slip in the components.
#[test]
fn plus_and_minus_beta_give_the_same_split() {
    for (bi, beta) in [1.0, 2.0, 3.0].into_iter().enumerate() {
        for (li, lambda) in [30.0, 100.0, 300.0].into_iter().enumerate() {
            let seed = 40 + 10 * bi as u64 + li as u64;
            let run =
                |b: f64, seed: u64| split(&config(b, RunLaw::Fixed(lambda), 8_192, 5.0, seed));
            let (p, m) = (run(beta, seed), run(-beta, seed + 1000));
            let z = (p.d_total.value - m.d_total.value) / p.d_total.stderr.hypot(m.d_total.stderr);
            println!(
                "|β| {beta}, λ {lambda}: D_total {} ± {} (β > 0), {} ± {} (β < 0), z = {z:.2}",
                p.d_total.value, p.d_total.stderr, m.d_total.value, m.d_total.stderr
            );
            assert!(z.abs() < 4.0, "|β| {beta}, λ {lambda}: z = {z}");
            assert!(
                agree(&p.residual, &m.residual, 4.0),
                "|β| {beta}, λ {lambda}"
            );
            assert!(p.d_total.stderr < 0.03 * p.d_total.value, "resolving power");
        }
    }
}

/// The relative-error stop waits for the rides: at β = −1, λ = 300 a the natural-rate
/// estimator once stopped at 5.33 ± 0.02 (no ride seen) against 26 ± 8. With capture weights
/// 0 and a cap of 6 blocks it now runs to the cap rather than stop before
/// `SPLIT_MIN_RIDES` rides; with the default capture components it stops in its first round,
/// with thousands of rides, and agrees with a fixed budget.
#[test]
fn the_rel_error_stop_waits_for_the_rides() {
    use stir::estimate::drr::BLOCK;
    use stir::estimate::split::SPLIT_MIN_RIDES;
    let rel = |w, max_blocks: u64| {
        let mut cfg = with_capture(config(-1.0, RunLaw::Fixed(300.0), 1, 5.0, 31), w);
        cfg.stop = DrrStop::RelError {
            target: 0.02,
            max_samples: max_blocks * BLOCK,
        };
        split(&cfg)
    };
    let natural = rel(weights(0.0, 0.0), 6);
    println!(
        "natural: {} ± {} after {} chains, {} rides",
        natural.d_total.value, natural.d_total.stderr, natural.samples, natural.trapped_runs
    );
    assert!(natural.trapped_runs >= SPLIT_MIN_RIDES || natural.samples == 6 * BLOCK);
    let captured = rel(None, 1000);
    let fixed = split(&config(-1.0, RunLaw::Fixed(300.0), 65_536, 5.0, 32));
    println!(
        "capture: {} ± {} after {} chains, {} rides; fixed budget {} ± {}",
        captured.d_total.value,
        captured.d_total.stderr,
        captured.samples,
        captured.trapped_runs,
        fixed.d_total.value,
        fixed.d_total.stderr
    );
    assert!(captured.trapped_runs >= SPLIT_MIN_RIDES);
    assert!(captured.d_total.stderr <= 0.02 * captured.d_total.value);
    assert!(agree(&captured.d_total, &fixed.d_total, 4.0));
}

/// An exact value through the capture machinery: by stationarity (the tracer stays uniformly
/// distributed, the flow being incompressible) each run starts with the tracer in its closed
/// region for a volume `V_c` of starts, and a ride over `s` moves it by `s k + (r_end − r_start)`
/// with `r_start, r_end ∈ C` and `∫_C (r_end − r_start) = 0` (the ride maps C onto itself,
/// preserving volume). So the rides' term of `D_total` is `V_c ⟨s²⟩ (1 + ε) / (6 ⟨s⟩ a⁴)` with
/// `0 ≤ ε ≤ (2 x_s)²/⟨s²⟩` (`x_s` the region's outer radius). The far field of the earlier runs
/// is volume-preserving only to first order in `κ/V`; the test allows `1e-3` for that, a
/// twentieth of its `4σ`. Fixed runs (`⟨s²⟩/⟨s⟩ = λ`) and exponential ones (`2λ`), a pusher
/// and a puller; the exponential case needs more chains for the same resolving power.
#[test]
fn the_rides_term_is_v_c_times_the_run_length_over_six() {
    use stir::kernel::near_field::ClosedRegion;
    for (beta, law, ratio, samples, seed) in [
        (2.0, RunLaw::Fixed(100.0), 100.0, 16_384, 51),
        (-3.0, RunLaw::Exponential(30.0), 60.0, 32_768, 52),
    ] {
        let r = split(&config(beta, law, samples, 5.0, seed));
        let region = ClosedRegion::new(&Squirmer::new(&SwimmerParams {
            radius: 1.0,
            speed: 1.0,
            beta,
        }))
        .unwrap();
        let unit = region.volume() * ratio / 6.0;
        let (x, e) = (r.d_ride.value / unit, r.d_ride.stderr / unit);
        // ⟨s²⟩: λ² for fixed runs, 2λ² = (2λ)²/2 for exponential ones.
        let second = match law {
            RunLaw::Fixed(_) => ratio * ratio,
            _ => ratio * ratio / 2.0,
        };
        let eps = (2.0 * region.outer_radius()).powi(2) / second;
        println!("β {beta} {law:?}: rides / (V_c ⟨s²⟩/6⟨s⟩) = {x:.5} ± {e:.5} (ε ≤ {eps:.1e})");
        assert!(
            x - 1.0 > -4.0 * e - 1e-3 && x - 1.0 < 4.0 * e + eps + 1e-3,
            "{x} ± {e}"
        );
        assert!(e < 0.02, "resolving power");
    }
}
