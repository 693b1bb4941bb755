//! `stir pdf --near-radius R` (`stir::estimate::pdf_near`): the time-free prediction with the
//! near field, trapped rides sampled on purpose, against independent paths.
//!
//! - the event engine with `effects.near_field` in a small periodic box with many rides: the
//!   exceedances agree within 4σ at 20 or more thresholds, at and above λ/2 among them;
//! - the exact ±β symmetry (time reversal) of the tail and of the rides' rates;
//! - the capture component is unbiased: weight 0 (natural rate) against the default;
//! - determinism on 1 and 2 threads; bad near radii exit with code 2.
//!
//! Settings and tolerances: `tests/data/pdf_near.toml`.

use std::sync::OnceLock;

use stir::domain::Domain;
use stir::driver::Exec;
use stir::engine::run_msd;
use stir::estimate::pdf::{predict, PdfNear, PdfPredictConfig, PdfPredictParams, PdfPrediction};
use stir::measure::pdf_options;
use stir::measure::pdf_stats::PdfResult;
use stir::model::Model;
use stir::scene::parse_str;
use stir::stats::Estimate;
use stir::swimmer::{RunLaw, SwimmerParams, TumbleLaw};

#[path = "support/data.rs"]
mod support_data;

fn data() -> &'static support_data::Data {
    static D: OnceLock<support_data::Data> = OnceLock::new();
    D.get_or_init(|| {
        support_data::Data::parse(
            include_str!("data/pdf_near.toml"),
            "tests/data/pdf_near.toml",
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

/// A near-field prediction: β, fixed runs `lambda`, uniform tumbles, the domain, density,
/// near radius (also the exclusion), times, thresholds; the default capture weight.
fn config(
    beta: f64,
    lambda: f64,
    domain: Domain,
    density: f64,
    radius: f64,
    times: Vec<f64>,
    xs: Vec<f64>,
) -> PdfPredictConfig {
    let swimmer = SwimmerParams {
        radius: 1.0,
        speed: 1.0,
        beta,
    };
    let run_law = RunLaw::Fixed(lambda);
    let horizon = times.iter().copied().fold(0.0, f64::max);
    PdfPredictConfig {
        params: PdfPredictParams {
            times,
            horizon,
            near: Some(PdfNear {
                radius,
                tolerance: stir::kernel::near_field::DEFAULT_TOLERANCE,
                capture: PdfNear::default_capture(&swimmer, &run_law),
                lift_body_starts: false,
            }),
            samples: 20_000,
            thresholds: Some(xs),
        },
        model: Model {
            swimmer,
            run_law,
            tumble: TumbleLaw::Uniform,
            domain,
            density,
            exclusion: radius,
        },
        exec: Exec {
            seed: 1,
            threads: 0,
        },
    }
}

/// `(a − b)/σ` with the errors combined.
fn z(a: &Estimate, b: &Estimate) -> f64 {
    (a.value - b.value) / (a.stderr * a.stderr + b.stderr * b.stderr).sqrt()
}

fn report(p: &PdfPrediction) {
    for tp in &p.times {
        let n = &tp.near;
        eprintln!(
            "t = {}: {} samples, {} near runs, {} rides, capture draws {} ({} void), {:.2} s, {:.3e} samples/s",
            tp.t,
            tp.samples,
            n.near_runs,
            n.rides,
            n.drawn,
            n.void,
            p.wall_s,
            p.samples_per_s()
        );
    }
}

#[test]
fn prediction_agrees_with_the_engine_in_a_box_with_many_rides() {
    let t = floats("engine", "times");
    let (side, lambda) = (num("engine", "side"), num("engine", "run_length"));
    let radius = num("engine", "near_radius");
    let scene = parse_str(
        &format!(
            "version = 1\nname = \"pdf-near\"\n[swimmer]\nradius = 1.0\nspeed = 1.0\nbeta = {:?}\n\
             tumble = {{ law = \"uniform\" }}\nrun = {{ law = \"fixed\", length = {lambda:?} }}\n\
             [domain]\nbc = \"periodic\"\nbox = {side:?}\n[suspension]\nswimmers = {}\n\
             [tracers]\ncount = {}\n[effects]\nfar_field = {{}}\n\
             near_field = {{ radius = {radius:?} }}\n\
             [measure.msd]\nduration = {:?}\nrealizations = {}\ntimes = {}\n\
             [measure.pdf]\ntimes = {}\nexceed = {}\n",
            num("engine", "beta"),
            num("engine", "swimmers"),
            num("engine", "tracers"),
            t[t.len() - 1],
            num("engine", "realizations"),
            list(&t),
            list(&t),
            list(&floats("engine", "exceed")),
        ),
        "tests/pdf_near.rs",
    )
    .expect("scene");
    let r = run_msd(&scene, num("engine", "seed") as u64, 0, true).expect("engine runs");
    let res = PdfResult::assemble(&r.per_realization, &pdf_options(&scene)).expect("pdf sums");
    let n_eng = 3.0 * (r.meta.tracers * r.realizations) as f64;
    // The engine's thresholds (moved onto its histogram's bin edges) are the prediction's.
    let mut xs: Vec<f64> = res
        .exceed
        .iter()
        .filter(|e| e.t == t[0])
        .map(|e| e.x)
        .collect();
    xs.dedup();
    let mut cfg = config(
        num("engine", "beta"),
        lambda,
        scene.domain,
        scene.suspension.density,
        radius,
        t.clone(),
        xs,
    );
    cfg.params.samples = num("engine", "samples") as u64;
    cfg.exec.seed = num("engine", "predict_seed") as u64;
    // The engine's tracers start uniform in the box, inside bodies too (then lifted off them).
    if let Some(n) = cfg.params.near.as_mut() {
        n.lift_body_starts = true;
    }
    let p = predict(&cfg).expect("prediction");
    eprintln!(
        "engine {:.2} s ({} realizations × {} tracers)",
        r.meta.wall_s, r.realizations, r.meta.tracers
    );
    report(&p);
    let (min_count, k) = (num("engine", "min_count"), num("engine", "sigmas"));
    let (mut compared, mut above_half, mut worst) = (0, 0, 0.0f64);
    for (m, &tm) in t.iter().enumerate() {
        let tp = &p.times[m];
        assert_eq!(tp.t, tm);
        assert!(tp.near.rides > 0 && tp.near.drawn > 0);
        for e in res.exceed.iter().filter(|e| e.t == tm) {
            let (Some(pe), Some(se)) = (e.p_x, e.p_x_stderr) else {
                panic!("t = {tm}, x = {}: missing engine exceedance", e.x)
            };
            let row = tp.rows.iter().find(|r| r.x == e.x).expect("a row");
            let Some(pp) = row.exceed_resolved() else {
                continue;
            };
            if pe.min(1.0 - pe) * n_eng < min_count {
                continue;
            }
            let eng = Estimate {
                value: pe,
                stderr: se,
            };
            let zz = z(&eng, &pp);
            eprintln!(
                "t = {tm} x = {:.3e}: engine {pe:.4e} ± {se:.1e}, predicted {:.4e} ± {:.1e} ({zz:+.2}σ); rides' rate {:.3e}",
                e.x,
                pp.value,
                pp.stderr,
                row.rates.expect("rates")[2].value
            );
            assert!(zz.abs() < k, "t = {tm}, x = {:.4e}: {zz:.2} σ", e.x);
            worst = worst.max(zz.abs());
            compared += 1;
            above_half += usize::from(e.x >= 0.5 * lambda);
        }
    }
    eprintln!(
        "{compared} exceedances compared ({above_half} at x ≥ λ/2), largest |z| = {worst:.2}"
    );
    assert!(compared >= num("engine", "min_compared") as usize);
    assert!(above_half >= num("engine", "min_above_half") as usize);
}

#[test]
fn the_tail_is_the_same_at_beta_and_minus_beta() {
    let s = "symmetry";
    let seeds = floats(s, "seeds");
    let k = num(s, "sigmas");
    for beta in floats(s, "betas") {
        let run = |b: f64, seed: f64| {
            let mut c = config(
                b,
                num(s, "lambda"),
                Domain::unbounded(),
                num(s, "density"),
                num(s, "near_radius"),
                vec![num(s, "t")],
                floats(s, "x"),
            );
            c.params.samples = num(s, "samples") as u64;
            c.exec.seed = seed as u64;
            let p = predict(&c).expect("prediction");
            report(&p);
            p
        };
        let (plus, minus) = (run(beta, seeds[0]), run(-beta, seeds[1]));
        let mut worst = 0.0f64;
        for (a, b) in plus.times[0].rows.iter().zip(&minus.times[0].rows) {
            let ra = a.rates.expect("rates");
            let rb = b.rates.expect("rates");
            let mut line = format!("β = ±{beta} x = {}:", a.x);
            if let (Some(pa), Some(pb)) = (a.exceed_resolved(), b.exceed_resolved()) {
                let zz = z(&pa, &pb);
                line += &format!(" P {:.4e} / {:.4e} ({zz:+.2}σ)", pa.value, pb.value);
                assert!(zz.abs() < k, "{line}");
                worst = worst.max(zz.abs());
            }
            let zr = z(&ra[2], &rb[2]);
            line += &format!(
                " rides {:.4e} / {:.4e} ({zr:+.2}σ)",
                ra[2].value, rb[2].value
            );
            eprintln!("{line}");
            assert!(zr.abs() < k, "{line}");
            worst = worst.max(zr.abs());
            // Rides are there, and resolved: a sign slip in the capture component (its region
            // is in front of a pusher, behind a puller) would show here.
            assert!(
                ra[2].value > 0.0 && ra[2].stderr < 0.2 * ra[2].value,
                "{line}"
            );
        }
        eprintln!("β = ±{beta}: largest |z| = {worst:.2}");
    }
}

#[test]
fn the_capture_component_changes_the_variance_not_the_mean() {
    let s = "unbiased";
    let seeds = floats(s, "seeds");
    let run = |capture: Option<f64>, seed: f64| {
        let mut c = config(
            2.0,
            num(s, "lambda"),
            Domain::periodic(num(s, "side")),
            num(s, "density"),
            num(s, "near_radius"),
            vec![num(s, "t")],
            floats(s, "x"),
        );
        if let (Some(w), Some(n)) = (capture, c.params.near.as_mut()) {
            n.capture = w;
        }
        c.params.samples = num(s, "samples") as u64;
        c.exec.seed = seed as u64;
        let p = predict(&c).expect("prediction");
        report(&p);
        p
    };
    let (natural, drawn) = (run(Some(0.0), seeds[0]), run(None, seeds[1]));
    assert_eq!(natural.times[0].near.drawn, 0);
    assert!(drawn.times[0].near.drawn > 0);
    let k = num(s, "sigmas");
    for (a, b) in natural.times[0].rows.iter().zip(&drawn.times[0].rows) {
        let (pa, pb) = (
            a.exceed_resolved().expect("P"),
            b.exceed_resolved().expect("P"),
        );
        let zz = z(&pa, &pb);
        let (ra, rb) = (a.rates.expect("rates"), b.rates.expect("rates"));
        eprintln!(
            "x = {}: P {:.4e} ± {:.1e} (natural) / {:.4e} ± {:.1e} (capture) ({zz:+.2}σ); rides {:.3e} ± {:.1e} / {:.3e} ± {:.1e}",
            a.x, pa.value, pa.stderr, pb.value, pb.stderr, ra[2].value, ra[2].stderr, rb[2].value, rb[2].stderr
        );
        assert!(zz.abs() < k, "x = {}: {zz:.2} σ", a.x);
        for c in 0..3 {
            let zc = z(&ra[c], &rb[c]);
            assert!(
                zc.abs() < k || (ra[c].stderr == 0.0 && rb[c].stderr == 0.0),
                "x = {}, class {c}: {zc:.2} σ",
                a.x
            );
        }
    }
}

#[test]
fn near_prediction_is_identical_on_one_and_two_threads() {
    let mk = |threads| {
        let mut c = config(
            2.0,
            20.0,
            Domain::periodic(20.0),
            1e-3,
            3.0,
            vec![50.0, 100.0],
            vec![0.5, 5.0, 12.0],
        );
        c.params.samples = 6000;
        c.exec.threads = threads;
        let p = predict(&c).expect("prediction");
        p.times
    };
    assert_eq!(mk(1), mk(2));
}

#[test]
fn bad_near_radii_exit_with_code_two() {
    let bin = env!("CARGO_BIN_EXE_stir");
    for (args, says) in [
        (
            vec!["pdf", "--t", "10", "--near-radius", "1"],
            "--near-radius",
        ),
        (
            vec!["pdf", "--t", "10", "--near-radius", "0.5"],
            "--near-radius",
        ),
        (
            vec!["pdf", "--t", "10", "--near-radius", "-3"],
            "--near-radius",
        ),
        (
            vec!["pdf", "--t", "10", "--near-radius", "nan"],
            "--near-radius",
        ),
        (
            vec!["pdf", "--t", "10", "--near-radius", "3", "--exclusion", "1"],
            "--exclusion",
        ),
    ] {
        let out = std::process::Command::new(bin)
            .args(&args)
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(says) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}
