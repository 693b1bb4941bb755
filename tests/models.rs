//! One model per method, cross-checked (issue 22; the full-size table is `docs/models.md`).
//!
//! - **Fixed tracers**: the event engine with `[tracers] motion = "fixed"` against `stir pdf
//!   --box` (the characteristic function of the same box, sampled over one swimmer's path,
//!   inverted) at every output time: MSD(t) and `P(|Δx| > x)` at 20 or more thresholds; and its
//!   long-time D against `stir drr`. Within 4σ.
//! - **Moving tracers**: the engine with `motion = "advected"` (tracers held during a run,
//!   moved between runs) against time stepping at small dt: MSD(t) within 4σ at every output
//!   time. Paired realization by realization (the same seed draws the same tracers, swimmers
//!   and runs in both loops) the difference of the two models is resolved: it is positive and
//!   grows with β (time stepping also moves the tracer during the run).
//! - **Near field**: the engine's near field (a moving-tracer integration of each close pass)
//!   against time stepping in the full squirmer field, neutral squirmers in a dilute box,
//!   paired: MSD(t) within 4σ of a paired error of 0.2–0.5%. (In dense boxes, where close
//!   passes overlap, the engine is above time stepping: `docs/models.md`.)
//!
//! Scenes, sizes and tolerances: `tests/data/models.toml`.

use std::sync::OnceLock;

use stir::driver::Exec;
use stir::engine::{run_msd, MsdResult};
use stir::estimate::drr::{estimate_drr, DrrConfig};
use stir::estimate::pdf::{predict, PdfPredictConfig, PdfPredictParams};
use stir::measure::msd::BoxSums;
use stir::measure::pdf_options;
use stir::measure::pdf_stats::PdfResult;
use stir::model::Model;
use stir::scene::{parse_str, ChainLength, DrrStop, MsdMethod, Scene, TracerMotion};
use stir::stats::Tally;

fn data() -> &'static toml::Table {
    static D: OnceLock<toml::Table> = OnceLock::new();
    D.get_or_init(|| {
        toml::from_str(include_str!("data/models.toml")).expect("tests/data/models.toml")
    })
}

fn num(table: &str, key: &str) -> f64 {
    let v = &data()[table][key];
    v.as_float()
        .or_else(|| v.as_integer().map(|i| i as f64))
        .unwrap_or_else(|| panic!("{table}.{key} is a number"))
}

fn floats(table: &str, key: &str) -> Vec<f64> {
    data()[table][key]
        .as_array()
        .unwrap_or_else(|| panic!("{table}.{key} is a list"))
        .iter()
        .map(|v| {
            v.as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .unwrap()
        })
        .collect()
}

fn scene(table: &str) -> Scene {
    let text = data()[table]["scene"].as_str().expect("a scene");
    parse_str(text, "tests/data/models.toml").expect("the scene validates")
}

/// `z = (a − b)/√(σa² + σb²)`.
fn z(a: f64, sa: f64, b: f64, sb: f64) -> f64 {
    (a - b) / (sa * sa + sb * sb).sqrt()
}

#[test]
fn fixed_tracers_agree_with_stir_pdf_and_stir_drr() {
    let s = scene("dense");
    assert_eq!(s.motion, TracerMotion::Fixed);
    let k = num("dense", "sigmas");
    let r = run_msd(&s, s.settings.seed, 0, true).expect("engine runs");
    let times: Vec<f64> = r.points.iter().map(|p| p.t).collect();
    let cfg = PdfPredictConfig {
        model: Model::from_scene(&s),
        params: PdfPredictParams {
            times: times.clone(),
            horizon: times[times.len() - 1],
            samples: num("dense", "pdf_samples") as u64,
            thresholds: s.measures.pdf.as_ref().and_then(|p| p.exceed.clone()),
            near: None,
        },
        exec: Exec {
            seed: num("dense", "pdf_seed") as u64,
            threads: 0,
        },
    };
    let p = predict(&cfg).expect("prediction");
    eprintln!(
        "engine {:.2} s ({} realizations × {} tracers), stir pdf {:.2} s",
        r.meta.wall_s, r.realizations, r.meta.tracers, p.wall_s
    );
    // MSD(t) = 3 σ_x²(t) at every output time.
    for (pt, tp) in r.points.iter().zip(&p.times) {
        assert_eq!(pt.t, tp.t);
        let (m, sm) = (pt.msd, pt.msd_stderr.expect("an MSD error"));
        let (v, sv) = (3.0 * tp.var_x.value, 3.0 * tp.var_x.stderr);
        let zz = z(m, sm, v, sv);
        eprintln!(
            "t = {}: MSD engine {m:.5} ± {sm:.1e}, stir pdf {v:.5} ± {sv:.1e} ({zz:+.2}σ)",
            pt.t
        );
        assert!(zz.abs() < k, "t = {}: MSD {zz:.2}σ apart", pt.t);
    }
    // P(|Δx| > x) at the requested thresholds, counted exactly by the engine.
    let res = PdfResult::assemble(&r.per_realization, &pdf_options(&s)).expect("pdf sums");
    let want = s.measures.pdf.as_ref().unwrap().exceed.clone().unwrap();
    let n = 3.0 * (r.meta.tracers * r.realizations) as f64;
    let (min_count, gap, min_p) = (
        num("dense", "min_count"),
        num("dense", "max_p_gap"),
        num("dense", "min_p"),
    );
    for tm in &s.measures.pdf.as_ref().unwrap().times {
        let rows: Vec<_> = res.exceed.iter().filter(|e| e.t == *tm).collect();
        let xs: Vec<f64> = rows.iter().map(|e| e.x).collect();
        assert_eq!(
            xs, want,
            "exceedance.csv holds the requested thresholds exactly"
        );
        let tp = p
            .times
            .iter()
            .find(|q| q.t == *tm)
            .expect("a predicted time");
        let (mut compared, mut worst) = (0, 0.0f64);
        for e in rows {
            let (pe, se) = (e.p_x.unwrap(), e.p_x_stderr.unwrap());
            let row = tp.rows.iter().find(|q| q.x == e.x).expect("a row");
            let (pp, sp) = (row.exceed.value, row.exceed.stderr);
            if pe.min(1.0 - pe) * n < min_count || pe >= 1.0 - gap || pp < min_p {
                continue;
            }
            let zz = z(pe, se, pp, sp);
            eprintln!(
                "t = {tm} x = {:.4}: engine {pe:.4e} ± {se:.1e}, stir pdf {pp:.4e} ± {sp:.1e} ({zz:+.2}σ)",
                e.x
            );
            worst = worst.max(zz.abs());
            assert!(zz.abs() < k, "t = {tm}, x = {}: {zz:.2}σ", e.x);
            compared += 1;
        }
        eprintln!("t = {tm}: {compared} thresholds compared, largest |z| {worst:.2}");
        assert!(compared >= num("dense", "min_compared") as usize);
    }
    // The long-time D against the fast estimator's.
    let fit = r.fit.expect("a fit");
    let (d, sd) = (fit.d, fit.d_stderr.expect("a D error"));
    let drr = estimate_drr(&DrrConfig::new(
        Model::from_scene(&s),
        DrrStop::Samples(num("dense", "drr_samples") as u64),
        ChainLength::Auto,
        Exec {
            seed: num("dense", "drr_seed") as u64,
            threads: 0,
        },
    ))
    .expect("stir drr");
    let zz = z(d, sd, drr.d.value, drr.d.stderr);
    eprintln!(
        "D: engine {d:.5e} ± {sd:.1e}, stir drr {:.5e} ± {:.1e} ({zz:+.2}σ)",
        drr.d.value, drr.d.stderr
    );
    assert!(zz.abs() < k, "D {zz:.2}σ apart");
}

/// Per realization, the MSD at every output time.
fn per_box(r: &MsdResult) -> Vec<Vec<f64>> {
    BoxSums::of(&r.per_realization)
        .iter()
        .map(|b| (0..r.points.len()).map(|m| b.mean(m)[0]).collect())
        .collect()
}

/// The mean over realizations of `a − b` at each output time, and its standard error:
/// `(mean difference, stderr, mean of b)`.
fn paired(a: &MsdResult, b: &MsdResult) -> Vec<(f64, f64, f64)> {
    let (pa, pb) = (per_box(a), per_box(b));
    (0..a.points.len())
        .map(|m| {
            let mut t = Tally::default();
            for (x, y) in pa.iter().zip(&pb) {
                t.push(x[m] - y[m]);
            }
            (t.mean(), t.stderr(), b.points[m].msd)
        })
        .collect()
}

fn with_method(s: &Scene, method: MsdMethod) -> Scene {
    let mut s = s.clone();
    s.measures.msd.as_mut().unwrap().method = method;
    s
}

#[test]
fn advected_tracers_against_time_stepping_paired() {
    let mut s = scene("dense");
    s.motion = TracerMotion::Advected;
    s.measures.pdf = None;
    {
        let m = s.measures.msd.as_mut().unwrap();
        m.realizations = num("moving", "realizations") as u64;
        m.duration = num("moving", "duration");
        m.times = floats("moving", "times");
        m.fit = None;
    }
    let k = num("moving", "sigmas");
    let seed = num("moving", "seed") as u64;
    let dt = num("moving", "dt");
    let mut last = Vec::new();
    for beta in floats("moving", "betas") {
        s.swimmer.beta = beta;
        let ev = run_msd(&s, seed, 0, true).expect("events");
        let ts = run_msd(&with_method(&s, MsdMethod::Timestep { dt }), seed, 0, true)
            .expect("time stepping");
        let mut fixed = s.clone();
        fixed.motion = TracerMotion::Fixed;
        let fx = run_msd(&fixed, seed, 0, true).expect("fixed");
        eprintln!(
            "β = {beta}: events {:.2} s, time stepping (dt = {dt}) {:.2} s",
            ev.meta.wall_s, ts.meta.wall_s
        );
        for (m, (&(d, sd, msd), &(df, sdf, _))) in
            paired(&ev, &ts).iter().zip(&paired(&fx, &ev)).enumerate()
        {
            let (pe, pt) = (&ev.points[m], &ts.points[m]);
            let zz = z(
                pe.msd,
                pe.msd_stderr.unwrap(),
                pt.msd,
                pt.msd_stderr.unwrap(),
            );
            eprintln!(
                "β = {beta}, t = {}: MSD advected {:.4e}, time stepping {:.4e} ({zz:+.2}σ); paired: \
                 advected − time stepping {:+.3}% ± {:.3}%, fixed − advected {:+.3}% ± {:.3}%",
                pe.t,
                pe.msd,
                pt.msd,
                100.0 * d / msd,
                100.0 * sd / msd,
                100.0 * df / msd,
                100.0 * sdf / msd
            );
            assert!(zz.abs() < k, "β = {beta}, t = {}: {zz:.2}σ", pe.t);
            if m + 1 == ev.points.len() {
                last.push((beta, d / msd, sd / msd));
            }
        }
    }
    // Paired, the two models differ by a relative amount that grows with β (a tracer moving
    // during the run partly follows the swimmer that displaces it, and less so the weaker
    // the swimmer). The difference at the largest β must be resolved, positive, and larger
    // than at the smallest.
    let (&(b0, d0, s0), &(b1, d1, s1)) = (last.first().unwrap(), last.last().unwrap());
    assert!(b1 > b0);
    assert!(
        d1 > k * s1,
        "β = {b1}: advected − time stepping {d1:.4} ± {s1:.4}"
    );
    assert!(
        d1 - d0 > k * (s0 * s0 + s1 * s1).sqrt(),
        "relative difference {d0:.4} ± {s0:.4} at β = {b0}, {d1:.4} ± {s1:.4} at β = {b1}"
    );
}

#[test]
fn near_field_engine_against_time_stepping_paired() {
    let s = scene("near");
    let k = num("near", "sigmas");
    let dt = num("near", "dt");
    let ev = run_msd(&s, s.settings.seed, 0, true).expect("events");
    let ts = run_msd(
        &with_method(&s, MsdMethod::Timestep { dt }),
        s.settings.seed,
        0,
        true,
    )
    .expect("time stepping");
    eprintln!(
        "near field: events {:.2} s, time stepping (dt = {dt}) {:.2} s, near pairs {}",
        ev.meta.wall_s,
        ts.meta.wall_s,
        ev.counters.get("near_pairs")
    );
    for (m, &(d, sd, msd)) in paired(&ev, &ts).iter().enumerate() {
        let t = ev.points[m].t;
        eprintln!(
            "t = {t}: events − time stepping {:+.3}% ± {:.3}% of MSD {msd:.4e}",
            100.0 * d / msd,
            100.0 * sd / msd
        );
        assert!((d / sd).abs() < k, "t = {t}: {:.2}σ", d / sd);
    }
}

#[test]
fn fixed_tracers_agree_with_stir_drr_in_the_antipodal_convention() {
    let s = scene("antipodal");
    assert_eq!(s.motion, TracerMotion::Fixed);
    let fixed = run_msd(&s, s.settings.seed, 0, true).expect("engine runs");
    let mut adv = s.clone();
    adv.motion = TracerMotion::Advected;
    let advected = run_msd(&adv, s.settings.seed, 0, true).expect("engine runs");
    let drr = estimate_drr(&DrrConfig::new(
        Model::from_scene(&s),
        DrrStop::Samples(num("antipodal", "drr_samples") as u64),
        ChainLength::Auto,
        Exec {
            seed: num("antipodal", "drr_seed") as u64,
            threads: 0,
        },
    ))
    .expect("stir drr");
    let (rf, sf) = (drr.ratio.value, drr.ratio.stderr);
    let (re, se) = (fixed.ratio().unwrap(), fixed.ratio_stderr().unwrap());
    let (ra, sa) = (advected.ratio().unwrap(), advected.ratio_stderr().unwrap());
    let zz = z(re, se, rf, sf);
    eprintln!(
        "antipodal: D/D_bulk engine fixed {re:.4} ± {se:.4}, advected {ra:.4} ± {sa:.4}, \
         stir drr {rf:.4} ± {sf:.4} (fixed {zz:+.2}σ, advected {:+.2}σ)",
        z(ra, sa, rf, sf)
    );
    assert!(zz.abs() < num("antipodal", "sigmas"), "{zz:.2}σ");
    assert!(se < 0.1 * rf, "an informative error bar");
    // The fixed model is the fixed model, not a copy of the advected one.
    assert_ne!(fixed.points, advected.points);
}

#[test]
fn fixed_tracers_give_the_same_bits_on_one_and_two_threads() {
    for table in ["dense", "antipodal"] {
        let mut s = scene(table);
        s.measures.msd.as_mut().unwrap().realizations = 6;
        let one = run_msd(&s, 3, 1, true).expect("one thread");
        let two = run_msd(&s, 3, 2, true).expect("two threads");
        assert_eq!(one.per_realization, two.per_realization, "{table}");
        assert_eq!(one.points, two.points, "{table}");
    }
}
