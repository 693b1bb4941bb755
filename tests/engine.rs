//! Event engine (`[measure.msd]`): agreement with the fast estimator, the phases of MSD(t),
//! thermal noise, reproducibility across thread counts, and hard cases.
//!
//! Every statistical assertion uses the standard errors the code reports (3 combined σ for
//! comparisons of two estimates), with fixed seeds.

use stir::domain::Domain;
use stir::driver::Exec;
use stir::engine::{run_msd, EngineError, MsdResult};
use stir::estimate::drr::{estimate_drr, DrrConfig};
use stir::measure::write_outputs;
use stir::model::Model;
use stir::scene::{
    ChainLength, DrrStop, Effects, FarField, Measures, MsdMeasure, RunSettings, Scene, Suspension,
    SuspensionKey, Thermal,
};
use stir::swimmer::{RunLaw, SwimmerParams, TumbleLaw};

/// A box scene with `n` swimmers (a = V = 1, β = 2), `t` tracers, far field with exclusion
/// `eps`, `m` output times evenly spaced on `(0, duration]`, `r` realizations.
#[allow(clippy::too_many_arguments)]
fn scene(
    domain: Domain,
    n: u64,
    t: u64,
    run_law: RunLaw,
    eps: Option<f64>,
    duration: f64,
    m: usize,
    r: u64,
) -> Scene {
    let side = domain.side().expect("box");
    let times = (1..=m).map(|i| duration * i as f64 / m as f64).collect();
    Scene {
        name: "engine-test".into(),
        swimmer: SwimmerParams {
            radius: 1.0,
            speed: 1.0,
            beta: 2.0,
        },
        run_law,
        tumble: TumbleLaw::Uniform,
        domain,
        suspension: Suspension {
            density: n as f64 / (side * side * side),
            swimmers: Some(n),
            given: SuspensionKey::Swimmers,
        },
        tracers: t,
        motion: stir::scene::TracerMotion::Advected,
        effects: Effects {
            far_field: eps.map(|exclusion| FarField { exclusion }),
            thermal: None,
            near_field: None,
        },
        measures: Measures {
            drr: None,
            pdf: None,
            scan: None,
            split: None,
            msd: Some(MsdMeasure {
                duration,
                realizations: r,
                times,
                fit: None,
                method: stir::scene::MsdMethod::Events,
            }),
        },
        settings: RunSettings {
            seed: 1,
            threads: 0,
        },
        units: None,
    }
}

fn with_times(mut s: Scene, times: Vec<f64>) -> Scene {
    s.measures.msd.as_mut().unwrap().times = times;
    s
}

fn ratio(r: &MsdResult) -> (f64, f64) {
    (
        r.ratio().expect("ratio"),
        r.ratio_stderr().expect("ratio stderr"),
    )
}

/// The fast estimator's long-time `D/D_bulk` for the same swimmers, box and exclusion.
fn fast_ratio(s: &Scene, samples: u64) -> (f64, f64) {
    let exec = Exec {
        seed: 11,
        threads: 0,
    };
    let stop = DrrStop::Samples(samples);
    let cfg = DrrConfig::new(Model::from_scene(s), stop, ChainLength::Auto, exec);
    let d = estimate_drr(&cfg).unwrap();
    (d.ratio.value, d.ratio.stderr)
}

/// Engine and estimator agree on `D/D_bulk` within 3 combined σ. Both are run at `β = 0.02`:
/// the ratio is `β`-independent to first order in `κ` (the fast estimator's model: the tracer
/// never moves), while the engine moves each tracer at every event, which at `β = 2` shifts the
/// next run's start by up to `κ/(V ρ)` for run ends at distance `ρ` (measured: `D/D_bulk`
/// 0.236 ± 0.003 against 0.251 ± 0.001 at `λ/L = 0.8`, `L = 10`, `ε = a`; the same run at
/// `β = 0.02` gives 0.249 ± 0.005). This second-order effect is physics the estimator leaves
/// out, not an engine error, so it is kept out of the comparison.
fn assert_agrees(s: &Scene, seed: u64) {
    let mut s = s.clone();
    s.swimmer.beta = 0.02;
    let s = &s;
    let eng = run_msd(s, seed, 0, true).expect("engine runs");
    let (re, se) = ratio(&eng);
    let (rf, sf) = fast_ratio(s, 1 << 20);
    let sigma = (se * se + sf * sf).sqrt();
    eprintln!(
        "{:?} λ = {}: engine {re:.4} ± {se:.4} ({} pair evaluations, {:.2} s), fast {rf:.4} ± {sf:.4}",
        s.domain.boundary(),
        s.run_law.mean(),
        eng.counters.get("pair_evaluations"),
        eng.meta.wall_s
    );
    assert!(
        (re - rf).abs() < 3.0 * sigma,
        "engine {re} ± {se} vs fast estimator {rf} ± {sf}"
    );
    // The error bars must be informative for the comparison to mean anything.
    assert!(se < 0.1 * rf, "engine error bar too wide: {se} vs {rf}");
}

#[test]
fn agrees_with_fast_estimator_periodic_small_lambda() {
    // λ/L = 0.05; duration = 40 run times, fit over the last half.
    let s = scene(
        Domain::periodic(40.0),
        150,
        64,
        RunLaw::Fixed(2.0),
        Some(1.0),
        80.0,
        16,
        48,
    );
    assert_agrees(&s, 3);
}

#[test]
fn agrees_with_fast_estimator_periodic_lambda_08_l() {
    let s = scene(
        Domain::periodic(10.0),
        12,
        64,
        RunLaw::Fixed(8.0),
        Some(1.0),
        240.0,
        16,
        160,
    );
    assert_agrees(&s, 4);
}

#[test]
fn agrees_with_fast_estimator_antipodal_lambda_08_l() {
    let s = scene(
        Domain::antipodal(10.0),
        12,
        64,
        RunLaw::Fixed(8.0),
        Some(1.0),
        240.0,
        16,
        160,
    );
    assert_agrees(&s, 5);
}

#[test]
fn agrees_with_fast_estimator_for_correlated_tumbles() {
    // Tumbles with mean cosine 0.33 (E. coli-like) correlate consecutive runs: the fast
    // estimator's long-time value (Green–Kubo sum over the chain) differs from its single-run
    // value by ~14% here. The event engine measures the true long-time slope, so it must agree
    // with the long-time value and not with the single-run one.
    let mut s = scene(
        Domain::periodic(60.0),
        150,
        64,
        RunLaw::Fixed(6.0),
        Some(1.0),
        180.0,
        12,
        96,
    );
    s.tumble = TumbleLaw::MeanCosine(0.33);
    assert_agrees(&s, 6);
    let mut c = s.clone();
    c.swimmer.beta = 0.02;
    let eng = run_msd(&c, 6, 0, true).expect("engine runs");
    let (re, se) = ratio(&eng);
    let model = Model {
        exclusion: 1.0,
        ..Model::from_scene(&c)
    };
    let exec = Exec {
        seed: 12,
        threads: 0,
    };
    let cfg = DrrConfig::new(model, DrrStop::Samples(1 << 18), ChainLength::Auto, exec);
    let single = estimate_drr(&cfg).unwrap().single_run_ratio;
    eprintln!(
        "correlated tumbles: engine {re:.4} ± {se:.4}, single-run {:.4} ± {:.4}",
        single.value, single.stderr
    );
    assert!(
        (re - single.value).abs() > 3.0 * (se * se + single.stderr * single.stderr).sqrt(),
        "the engine cannot tell the long-time value from the single-run one at this size"
    );
}

/// Log-slope of MSD between output indices `a` and `b`.
fn log_slope(r: &MsdResult, a: usize, b: usize) -> f64 {
    let (pa, pb) = (&r.points[a], &r.points[b]);
    (pb.msd / pa.msd).ln() / (pb.t / pa.t).ln()
}

#[test]
fn msd_is_ballistic_then_linear_and_no_tumbling_stays_below() {
    // Antipodal, as in the paper's figure: a straight swimmer's displacement telescopes to
    // A_k(end) − A_k(start), bounded, so without tumbling the MSD saturates.
    let lambda = 5.0;
    let times = vec![0.01, 0.02, 25.0, 50.0, 100.0, 200.0];
    let base = |law| {
        with_times(
            scene(
                Domain::antipodal(50.0),
                200,
                64,
                law,
                Some(1.0),
                200.0,
                1,
                16,
            ),
            times.clone(),
        )
    };
    let tumbling = run_msd(&base(RunLaw::Fixed(lambda)), 9, 0, true).unwrap();
    let straight = run_msd(&base(RunLaw::Infinite), 9, 0, true).unwrap();
    for (a, b) in tumbling.points.iter().zip(&straight.points) {
        eprintln!(
            "t = {}: tumbling {} ± {:?}, straight {} ± {:?}",
            a.t, a.msd, a.msd_stderr, b.msd, b.msd_stderr
        );
    }
    // Ballistic: for t ≪ a/V every tracer moves with the velocity of its nearby swimmers,
    // Δ ∝ t, so the slope is 2 up to O(V t / a) = 1%.
    for r in [&tumbling, &straight] {
        let s = log_slope(r, 0, 1);
        assert!((s - 2.0).abs() < 0.05, "short-time log-slope {s}");
    }
    // Linear at long times (20–40 run times): MSD = c + 6 D t, slope → 1.
    let s = log_slope(&tumbling, 4, 5);
    assert!((s - 1.0).abs() < 0.15, "long-time log-slope {s}");
    // Straight swimmers stir less than tumbling ones once runs have ended.
    for m in 3..times.len() {
        let (a, b) = (&tumbling.points[m], &straight.points[m]);
        let sig = (a.msd_stderr.unwrap().powi(2) + b.msd_stderr.unwrap().powi(2)).sqrt();
        assert!(
            b.msd + 3.0 * sig < a.msd,
            "t = {}: no tumbling {} ± {:?}, tumbling {} ± {:?}",
            a.t,
            b.msd,
            b.msd_stderr,
            a.msd,
            a.msd_stderr
        );
    }
}

#[test]
fn thermal_noise_adds_its_diffusivity() {
    let mut s = scene(
        Domain::periodic(40.0),
        150,
        64,
        RunLaw::Fixed(2.0),
        Some(1.0),
        80.0,
        16,
        24,
    );
    let without = run_msd(&s, 21, 0, true).unwrap();
    let d_t = 2.0 * without.meta.d_bulk;
    s.effects.thermal = Some(Thermal {
        diffusivity: d_t,
        step: None,
    });
    let with = run_msd(&s, 21, 0, true).unwrap();
    let (f0, f1) = (without.fit.unwrap(), with.fit.unwrap());
    let sig = (f0.d_stderr.unwrap().powi(2) + f1.d_stderr.unwrap().powi(2)).sqrt();
    assert!(
        (f1.d - f0.d - d_t).abs() < 3.0 * sig,
        "D rose by {} (σ {sig}), thermal D_T = {d_t}",
        f1.d - f0.d
    );
    // The thermal clock steps every mean run time (λ/V = 2), so each of the 64 tracers takes
    // 80/2 = 40 steps per realization, whatever the output grid (16 times here).
    assert_eq!(with.counters.get("thermal_increments"), 24 * 64 * 40);
    assert_eq!(without.counters.get("thermal_increments"), 0);

    // Thermal alone: D = D_T, and the far field that is off costs nothing.
    s.effects.far_field = None;
    let alone = run_msd(&s, 22, 0, true).unwrap();
    let f = alone.fit.unwrap();
    assert!(
        (f.d - d_t).abs() < 3.0 * f.d_stderr.unwrap(),
        "thermal only: D = {} ± {:?}, D_T = {d_t}",
        f.d,
        f.d_stderr
    );
    assert_eq!(alone.counters.get("pair_evaluations"), 0);
    assert_eq!(alone.counters.get("events"), 0);
    assert_eq!(alone.counters.get("splits"), 0);
}

/// Honest error bars for the engine's `D`: with thermal noise alone the exact answer is
/// `D = D_T` (free diffusion, MSD = 6 D_T t), so the nominal 95% interval
/// `d ± t(0.975, R − 1) · d_stderr` (jackknife over R realizations) must cover `D_T` in about 95%
/// of independent seeds. 1000 seeds: binomial σ = 0.7%, so [93%, 97%] is ±2.9σ.
#[test]
fn engine_error_bars_cover_the_exact_thermal_diffusivity() {
    let mut s = scene(
        Domain::periodic(40.0),
        0,
        20,
        RunLaw::Fixed(2.0),
        None,
        10.0,
        8,
        16,
    );
    let d_t = 0.37;
    s.effects.thermal = Some(Thermal {
        diffusivity: d_t,
        step: None,
    });
    let seeds = 1000;
    let q = stir::stats::student_t_quantile(0.05, 15.0);
    let mut covered = 0;
    for seed in 0..seeds {
        let r = run_msd(&s, 1000 + seed, 1, true).unwrap();
        let f = r.fit.expect("fit");
        let se = f.d_stderr.expect("stderr");
        assert!(se.is_finite() && se > 0.0, "seed {seed}: {f:?}");
        if (f.d - d_t).abs() <= q * se {
            covered += 1;
        }
    }
    let c = f64::from(covered) / seeds as f64;
    eprintln!("engine 95% interval coverage over {seeds} seeds: {c:.3}");
    assert!((0.93..=0.97).contains(&c), "coverage {c}");
}

#[test]
fn identical_output_on_one_and_two_threads() {
    for domain in [Domain::periodic(12.0), Domain::antipodal(12.0)] {
        let mut s = scene(
            domain,
            20,
            16,
            RunLaw::Exponential(6.0),
            Some(1.0),
            60.0,
            8,
            6,
        );
        s.effects.thermal = Some(Thermal {
            diffusivity: 1e-3,
            step: None,
        });
        let a = run_msd(&s, 5, 1, true).unwrap();
        let b = run_msd(&s, 5, 2, true).unwrap();
        assert_eq!(a.msd_csv().unwrap(), b.msd_csv().unwrap());
        assert_eq!(a.per_realization, b.per_realization);
        assert_eq!(a.fit, b.fit);
        assert_eq!(a.counters, b.counters);
    }
}

/// Every number in a CSV cell parses as a finite float (empty cells allowed; the `simd`
/// column names the vector path, `status` and `shard` what was run, and are text by design).
fn assert_finite_csv(bytes: &[u8]) {
    let text = std::str::from_utf8(bytes).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap_or("").split(',').collect();
    for line in text.lines().skip(1) {
        for (j, cell) in line.split(',').enumerate() {
            if header.get(j) == Some(&"simd") {
                assert!(
                    stir::simd::SimdPath::from_name(cell).is_some(),
                    "simd cell {cell:?}"
                );
                continue;
            }
            // The run's status and shard (`stir run --shard I/N`) are text too.
            if header.get(j) == Some(&"status") {
                assert!(matches!(cell, "complete" | "partial"), "status {cell:?}");
                continue;
            }
            // The tracers' model (`[tracers] motion`, or time stepping's moving tracers).
            if header.get(j) == Some(&"motion") {
                assert!(
                    matches!(cell, "advected" | "fixed" | "moving"),
                    "motion {cell:?}"
                );
                continue;
            }
            if header.get(j) == Some(&"shard") {
                assert!(
                    cell.is_empty() || stir::ops::Shard::parse(cell).is_some(),
                    "{cell:?}"
                );
                continue;
            }
            if !cell.is_empty() {
                let v: f64 = cell.parse().unwrap_or_else(|_| panic!("cell {cell:?}"));
                assert!(v.is_finite(), "non-finite cell {cell:?} in {text}");
            }
        }
    }
}

#[test]
fn hard_cases_give_finite_output() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(&str, Scene)> = vec![
        (
            "no swimmers",
            scene(
                Domain::periodic(20.0),
                0,
                8,
                RunLaw::Fixed(5.0),
                Some(1.0),
                10.0,
                4,
                3,
            ),
        ),
        (
            "no tracers",
            scene(
                Domain::antipodal(20.0),
                10,
                0,
                RunLaw::Fixed(5.0),
                Some(1.0),
                10.0,
                4,
                3,
            ),
        ),
        (
            "duration 0",
            with_times(
                scene(
                    Domain::periodic(20.0),
                    10,
                    8,
                    RunLaw::Fixed(5.0),
                    Some(1.0),
                    0.0,
                    1,
                    3,
                ),
                vec![0.0],
            ),
        ),
        (
            "single output time",
            scene(
                Domain::periodic(20.0),
                10,
                8,
                RunLaw::Fixed(5.0),
                Some(1.0),
                10.0,
                1,
                3,
            ),
        ),
        (
            "single realization",
            scene(
                Domain::periodic(20.0),
                10,
                8,
                RunLaw::Fixed(5.0),
                Some(1.0),
                10.0,
                4,
                1,
            ),
        ),
        (
            "λ ≪ a",
            scene(
                Domain::periodic(20.0),
                10,
                8,
                RunLaw::Fixed(1e-3),
                Some(1.0),
                1.0,
                4,
                3,
            ),
        ),
        (
            "λ ≫ L",
            scene(
                Domain::antipodal(5.0),
                10,
                8,
                RunLaw::Fixed(5e4),
                Some(1.0),
                2e3,
                4,
                3,
            ),
        ),
        (
            "λ ≫ L periodic",
            scene(
                Domain::periodic(5.0),
                10,
                8,
                RunLaw::Exponential(5e4),
                Some(1.0),
                2e3,
                4,
                3,
            ),
        ),
        (
            "box barely larger than a swimmer",
            scene(
                Domain::antipodal(2.05),
                3,
                4,
                RunLaw::Fixed(1.0),
                Some(1.0),
                10.0,
                4,
                3,
            ),
        ),
        (
            "no exclusion, infinite runs",
            scene(
                Domain::periodic(8.0),
                10,
                8,
                RunLaw::Infinite,
                Some(0.0),
                50.0,
                4,
                3,
            ),
        ),
    ];
    for (label, s) in cases {
        let r = run_msd(&s, 1, 0, true).unwrap_or_else(|e| panic!("{label}: {e}"));
        assert_finite_csv(&r.msd_csv().unwrap());
        assert_finite_csv(&r.summary_csv().unwrap());
        let out = dir.path().join(label.replace(' ', "_"));
        write_outputs(&s, &r, &out).unwrap_or_else(|e| panic!("{label}: {e}"));
        for f in ["msd.csv", "summary.csv", "scene.toml", "msd.svg"] {
            assert!(out.join(f).is_file(), "{label}: {f} missing");
        }
        assert!(!r.summary_text().contains("NaN"), "{label}");
        // Nothing moves a tracer without swimmers, nor before any time has passed.
        if matches!(label, "no swimmers" | "duration 0") {
            assert!(r.points.iter().all(|p| p.samples > 0), "{label}");
            for p in &r.points {
                assert_eq!(p.msd, 0.0, "{label}: MSD({}) = {}", p.t, p.msd);
                assert_eq!([p.msd_x, p.msd_y, p.msd_z], [0.0; 3], "{label}");
            }
        }
        if s.tracers == 0 || s.measures.msd.as_ref().unwrap().times.len() < 2 {
            assert!(r.fit.is_none(), "{label}: no fit possible");
            assert!(!r.warnings.is_empty(), "{label}: a warning says why");
        }
        if s.measures.msd.as_ref().unwrap().realizations == 1 {
            assert!(r.fit.unwrap().d_stderr.is_none(), "{label}");
        }
    }
}

#[test]
fn msd_csv_has_the_documented_columns() {
    let s = scene(
        Domain::periodic(20.0),
        10,
        8,
        RunLaw::Fixed(5.0),
        Some(1.0),
        10.0,
        4,
        3,
    );
    let r = run_msd(&s, 1, 0, true).unwrap();
    let msd = String::from_utf8(r.msd_csv().unwrap()).unwrap();
    assert_eq!(
        msd.lines().next().unwrap(),
        "t,msd,msd_stderr,msd_x,msd_y,msd_z,samples"
    );
    assert_eq!(msd.lines().count(), 5);
    let sum = String::from_utf8(r.summary_csv().unwrap()).unwrap();
    assert!(sum.starts_with(
        "d,d_stderr,d_bulk,ratio,ratio_stderr,fit_t_min,fit_t_max,realizations,tracers,\
         swimmers,events,pair_evaluations,excluded_passes,thermal_increments,wall_s"
    ));
    // msd = msd_x + msd_y + msd_z at every time.
    for p in &r.points {
        assert!((p.msd - (p.msd_x + p.msd_y + p.msd_z)).abs() <= 1e-12 * p.msd.max(1e-300));
        assert_eq!(p.samples, 8 * 3);
    }
}

#[test]
fn unbounded_and_missing_measure_are_clear_errors() {
    let mut s = scene(
        Domain::periodic(20.0),
        10,
        8,
        RunLaw::Fixed(5.0),
        Some(1.0),
        10.0,
        4,
        3,
    );
    s.domain = Domain::unbounded();
    assert!(matches!(
        run_msd(&s, 1, 0, true),
        Err(EngineError::Unbounded)
    ));
    let mut s = scene(
        Domain::periodic(20.0),
        10,
        8,
        RunLaw::Fixed(5.0),
        Some(1.0),
        10.0,
        4,
        3,
    );
    s.measures.msd = None;
    assert!(matches!(
        run_msd(&s, 1, 0, true),
        Err(EngineError::NoMsdMeasure)
    ));
}

#[test]
fn msd_scenarios_load_and_validate() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if !(name.starts_with("msd_") || name.starts_with("paper_msd")) {
            continue;
        }
        let s = stir::scene::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        let plan = stir::engine::plan_from_scene(&s, s.settings.seed)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(plan.side, 500.0, "{name}");
        assert_eq!(s.swimmer.beta, 2.0, "{name}");
        n += 1;
    }
    assert_eq!(n, 12, "six paper scenes and six small ones");
}

/// The engine's public per-event pass ([`KernelPass`], what the `periodic_kernel` bench
/// measures) gives, tracer by tracer, what `run_effect` gives: displacements bitwise, and the
/// exclusions by the same closest approach. Runs from 1e-3 L to 0.9 L, so most cross faces,
/// and some cross two or three; uniform pairs plus pairs on faces and at the tracer.
#[test]
fn kernel_pass_equals_run_effect_tracer_by_tracer() {
    use rand::RngExt;
    use stir::engine::KernelPass;
    use stir::run::run_effect;
    let side = 10.0;
    let eps = 0.5;
    let nt = 203;
    let mut rng = stir::rng::stream(7, stir::rng::Purpose::SelfCheck, 9);
    for domain in [Domain::periodic(side), Domain::antipodal(side)] {
        let mut pass = KernelPass::new(domain, nt, eps);
        let (mut folded, mut excluded) = (0usize, 0usize);
        for trial in 0..300 {
            let mut rel = [vec![0.0; nt], vec![0.0; nt], vec![0.0; nt]];
            for i in 0..nt {
                for (a, v) in rel.iter_mut().enumerate() {
                    v[i] = (rng.random::<f64>() - 0.5) * side;
                    // Some pairs on a face, one at the tracer itself.
                    if i % 17 == a {
                        v[i] = 0.5 * side * if rng.random::<bool>() { 1.0 } else { -1.0 };
                    }
                }
            }
            for v in rel.iter_mut() {
                v[nt - 1] = 0.0;
            }
            let k = stir::swimmer::unit_vector(&mut rng);
            let s = side * 10f64.powf(-3.0 + 3.0 * rng.random::<f64>()).min(0.9);
            pass.apply(&rel[0], &rel[1], &rel[2], &k, s);
            let [dx, dy, dz] = pass.displacements();
            let ex = pass.excluded();
            for i in 0..nt {
                let p = nalgebra::Vector3::new(rel[0][i], rel[1][i], rel[2][i]);
                let eff = run_effect(&domain, &p, &k, s);
                let is_ex = eff.min_dist_sq < eps * eps;
                assert_eq!(
                    ex.binary_search(&(i as u32)).is_ok(),
                    is_ex,
                    "trial {trial} i {i}"
                );
                let want = if is_ex {
                    nalgebra::Vector3::zeros()
                } else {
                    eff.delta
                };
                assert_eq!(
                    [dx[i], dy[i], dz[i]],
                    [want.x, want.y, want.z],
                    "trial {trial} i {i}"
                );
                folded += usize::from(eff.pieces > 1);
                excluded += usize::from(is_ex);
            }
        }
        // The cases the test is for did occur.
        assert!(
            folded > 3_000 && excluded > 100,
            "{folded} folded, {excluded} excluded"
        );
    }
}
