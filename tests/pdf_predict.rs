//! `stir pdf`: the time-free prediction of the displacement distribution
//! (`stir::estimate::pdf`) against independent paths.
//!
//! - the event engine in a periodic box: the prediction in the same box agrees with the
//!   engine's exceedances within 4σ at two times;
//! - the Gaussian limit: in open space at long times the predicted variance grows as `2 D t`
//!   with `D` from the fast `D_rr` estimator;
//! - the sine integral against quadrature; determinism on 1 and 2 threads;
//! - hard cases: no swimmers and `t = 0` (`φ = 1`, `P = 0` exactly), bad flags exit 2.
//!
//! Reference values, sample sizes and tolerances are in `tests/data/pdf_predict.toml`.

use std::sync::OnceLock;

use stir::domain::Domain;
use stir::driver::Exec;
use stir::engine::run_msd;
use stir::estimate::drr::{estimate_drr, DrrConfig};
use stir::estimate::pdf::{predict, PdfPredictConfig, PdfPredictParams};
use stir::estimate::pdf_invert::si;
use stir::measure::pdf_options;
use stir::measure::pdf_stats::PdfResult;
use stir::model::Model;
use stir::scene::{parse_str, ChainLength, DrrStop};
use stir::swimmer::{RunLaw, SwimmerParams, TumbleLaw};

#[path = "support/data.rs"]
mod support_data;

fn data() -> &'static support_data::Data {
    static D: OnceLock<support_data::Data> = OnceLock::new();
    D.get_or_init(|| {
        support_data::Data::parse(
            include_str!("data/pdf_predict.toml"),
            "tests/data/pdf_predict.toml",
        )
    })
}

fn num(table: &str, key: &str) -> f64 {
    data().num(table, key)
}

fn floats(table: &str, key: &str) -> Vec<f64> {
    data().floats(table, key)
}

fn list(v: &[f64]) -> String {
    let s: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", s.join(", "))
}

fn swimmer() -> SwimmerParams {
    SwimmerParams {
        radius: 1.0,
        speed: 1.0,
        beta: 2.0,
    }
}

fn base(
    domain: Domain,
    run_law: RunLaw,
    density: f64,
    eps: f64,
    times: Vec<f64>,
) -> PdfPredictConfig {
    let horizon = times.iter().copied().fold(0.0, f64::max);
    PdfPredictConfig {
        model: Model {
            swimmer: swimmer(),
            run_law,
            tumble: TumbleLaw::Uniform,
            domain,
            density,
            exclusion: eps,
        },
        params: PdfPredictParams {
            times,
            horizon,
            near: None,
            samples: 20_000,
            thresholds: None,
        },
        exec: Exec {
            seed: 1,
            threads: 0,
        },
    }
}

#[test]
fn prediction_agrees_with_the_engine_in_its_box_at_two_times() {
    let t = floats("engine", "times");
    let side = num("engine", "side");
    let scene = parse_str(
        &format!(
            "version = 1\nname = \"pdf-predict\"\n[swimmer]\nradius = 1.0\nspeed = 1.0\nbeta = 2.0\n\
             tumble = {{ law = \"uniform\" }}\nrun = {{ law = \"fixed\", length = {:?} }}\n\
             [domain]\nbc = \"periodic\"\nbox = {side:?}\n[suspension]\nswimmers = {}\n\
             [tracers]\ncount = {}\n[effects]\nfar_field = {{ exclusion = {:?} }}\n\
             [measure.msd]\nduration = {:?}\nrealizations = {}\ntimes = {}\n\
             [measure.pdf]\ntimes = {}\n",
            num("engine", "run_length"),
            num("engine", "swimmers"),
            num("engine", "tracers"),
            num("engine", "exclusion"),
            t[t.len() - 1],
            num("engine", "realizations"),
            list(&t),
            list(&t),
        ),
        "tests/pdf_predict.rs",
    )
    .expect("scene");
    let r = run_msd(&scene, num("engine", "seed") as u64, 0, true).expect("engine runs");
    let res = PdfResult::assemble(&r.per_realization, &pdf_options(&scene)).expect("pdf sums");
    let n_eng = 3.0 * (r.meta.tracers * r.realizations) as f64;
    let xs: Vec<f64> = {
        let mut v: Vec<f64> = res
            .exceed
            .iter()
            .filter(|e| e.t == t[0])
            .map(|e| e.x)
            .collect();
        v.dedup();
        v
    };
    let mut cfg = base(
        scene.domain,
        scene.run_law,
        scene.suspension.density,
        num("engine", "exclusion"),
        t.clone(),
    );
    cfg.params.samples = num("engine", "samples") as u64;
    cfg.exec.seed = num("engine", "predict_seed") as u64;
    cfg.params.thresholds = Some(xs.clone());
    let p = predict(&cfg).expect("prediction");
    eprintln!(
        "engine {:.2} s ({} realizations × {} tracers); prediction {:.2} s, {:.3e} samples/s",
        r.meta.wall_s,
        r.realizations,
        r.meta.tracers,
        p.wall_s,
        p.samples_per_s()
    );
    let (min_count, gap, min_p, k) = (
        num("engine", "min_count"),
        num("engine", "max_p_gap"),
        num("engine", "min_p"),
        num("engine", "sigmas"),
    );
    for (m, &tm) in t.iter().enumerate() {
        let tp = &p.times[m];
        assert_eq!(tp.t, tm);
        let (mut compared, mut worst) = (0, 0.0f64);
        for e in res.exceed.iter().filter(|e| e.t == tm) {
            let (Some(pe), Some(se)) = (e.p_x, e.p_x_stderr) else {
                panic!("t = {tm}, x = {}: missing engine exceedance", e.x)
            };
            let row = tp
                .rows
                .iter()
                .find(|r| r.x == e.x)
                .expect("a predicted row");
            let (pp, sp) = (row.exceed.value, row.exceed.stderr);
            if pe.min(1.0 - pe) * n_eng < min_count || pe >= 1.0 - gap || pp < min_p {
                continue;
            }
            let z = (pe - pp) / (se * se + sp * sp).sqrt();
            eprintln!("t = {tm} x = {:.3e}: engine {pe:.5e} ± {se:.1e}, predicted {pp:.5e} ± {sp:.1e} ({z:+.2}σ)", e.x);
            worst = worst.max(z.abs());
            assert!(z.abs() < k, "t = {tm}, x = {:.4e}: {z:.2} σ", e.x);
            compared += 1;
        }
        eprintln!("t = {tm}: {compared} exceedances compared, largest |z| = {worst:.2}");
        assert!(compared >= num("engine", "min_compared") as usize);
    }
}

#[test]
fn variance_grows_as_two_d_t_with_the_fast_estimators_d() {
    let lambda = num("gaussian", "run_length");
    let density = num("gaussian", "density");
    let (t1, t2) = (num("gaussian", "t1"), num("gaussian", "t2"));
    let mut cfg = base(
        Domain::unbounded(),
        RunLaw::Exponential(lambda),
        density,
        0.0,
        vec![t1, t2],
    );
    cfg.params.samples = num("gaussian", "samples") as u64;
    cfg.params.thresholds = Some(vec![1.0]);
    let p = predict(&cfg).expect("prediction");
    let (v1, v2) = (p.times[0].var_x, p.times[1].var_x);
    let slope = (v2.value - v1.value) / (2.0 * (t2 - t1));
    let slope_se = (v1.stderr.powi(2) + v2.stderr.powi(2)).sqrt() / (2.0 * (t2 - t1));
    let stop = DrrStop::Samples(num("gaussian", "drr_samples") as u64);
    let exec = Exec {
        seed: 2,
        threads: 0,
    };
    let d = estimate_drr(&DrrConfig::new(cfg.model, stop, ChainLength::Auto, exec))
        .expect("drr")
        .d;
    let z = (slope - d.value) / (slope_se.powi(2) + d.stderr.powi(2)).sqrt();
    eprintln!(
        "σ_x²: {:.5e} ± {:.1e} at t = {t1}, {:.5e} ± {:.1e} at t = {t2}; slope/2 = {slope:.5e} ± {slope_se:.1e}, D = {:.5e} ± {:.1e} ({z:+.2}σ); {:.2} s",
        v1.value, v1.stderr, v2.value, v2.stderr, d.value, d.stderr, p.wall_s
    );
    assert!(z.abs() < num("gaussian", "sigmas"));
    // And the core is Gaussian at small q: −2 log φ / q² → σ_x² (within its error).
    let tp = &p.times[1];
    let (q, l) = (tp.q[0], tp.log_phi[0]);
    let s2 = -2.0 * l.value / (q * q);
    assert!((s2 - v2.value).abs() < 4.0 * (2.0 * l.stderr / (q * q)).hypot(v2.stderr));
}

#[test]
fn sine_integral_matches_quadrature() {
    for z in floats("si", "z") {
        let n = (20_000.0 * z).ceil() as usize * 2;
        let h = z / n as f64;
        let f = |t: f64| if t == 0.0 { 1.0 } else { t.sin() / t };
        let mut s = f(0.0) + f(z);
        for i in 1..n {
            s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i as f64 * h);
        }
        let quad = s * h / 3.0;
        assert!(
            (si(z) - quad).abs() < num("si", "tolerance"),
            "Si({z}) = {} vs {quad}",
            si(z)
        );
        assert_eq!(si(-z), -si(z));
    }
}

#[test]
fn prediction_is_identical_on_one_and_two_threads() {
    let mk = |threads| {
        let mut c = base(
            Domain::unbounded(),
            RunLaw::Fixed(50.0),
            1e-6,
            0.1,
            vec![10.0, 100.0],
        );
        c.exec.threads = threads;
        predict(&c).expect("prediction").times
    };
    assert_eq!(mk(1), mk(2));
}

#[test]
fn no_swimmers_and_t_zero_give_no_displacement() {
    for (density, times) in [(0.0, vec![0.0, 50.0]), (1e-6, vec![0.0])] {
        let c = base(
            Domain::unbounded(),
            RunLaw::Fixed(50.0),
            density,
            0.1,
            times,
        );
        for tp in predict(&c).expect("prediction").times {
            assert!(!tp.rows.is_empty());
            for r in &tp.rows {
                assert_eq!((r.exceed.value, r.exceed.stderr), (0.0, 0.0));
                assert_eq!((r.density.value, r.density.stderr), (0.0, 0.0));
            }
            assert_eq!(tp.var_x.value, 0.0);
        }
    }
}

#[test]
fn bad_flags_exit_with_code_two() {
    let bin = env!("CARGO_BIN_EXE_stir");
    for args in [
        vec!["pdf", "--t", "-1"],
        vec!["pdf", "--t", "10", "--density", "-1"],
        vec!["pdf", "--t", "10", "--lambda", "0"],
        vec!["pdf", "--t", "10,20", "--horizon", "15"],
        vec!["pdf", "--t", "10", "--x", "0"],
        vec!["pdf", "--t", "10", "--x", "1e-320"],
        vec!["pdf", "--t", "10", "--x", "1e-10"],
        vec!["pdf", "--t", "10", "--x", "2e6"],
        vec!["pdf", "--t", "nan"],
        vec!["pdf", "--t", "10", "--samples", "0"],
        vec!["pdf"],
    ] {
        let out = std::process::Command::new(bin)
            .args(&args)
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    // And a good one, with --csv.
    let out = std::process::Command::new(bin)
        .args([
            "pdf",
            "--t",
            "0,10",
            "--samples",
            "5000",
            "--csv",
            "--threads",
            "1",
        ])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.starts_with("t,x,p_x,p_x_stderr,density,density_stderr"));
    assert!(!text.contains("NaN") && !text.contains("inf"));
}
