//! `[measure.pdf]`: the histogram observer and its statistics against independent paths.
//!
//! - far field alone: the density of `|Δx|` has exponent 4 within its bootstrap interval, in
//!   the window set out (and justified) in `tests/data/pdf.toml`;
//! - the exceedances of the same run agree with direct sampling of independent swimmers
//!   (`tests/support/pdf_direct.rs`, written from the model's definition) within 4σ at two
//!   times;
//! - thermal noise alone: exceedances against the exact Gaussian, kurtosis 0 and the 3σ mass,
//!   with displacements of order 1e6 a;
//! - the histograms are bitwise identical on 1 and 2 threads, and half-runs merge exactly;
//! - hard cases: no swimmers, `t = 0`, one tracer and one output time, values at and beyond the
//!   recordable range.
//!
//! Reference values, sample sizes and tolerances are in `tests/data/pdf.toml`.

#[path = "support/pdf_direct.rs"]
mod direct;

use std::sync::OnceLock;

use stir::engine::{run_msd, run_realizations, MsdResult, RunRange};
use stir::measure::pdf::{PdfObserver, PdfPlan, PdfSums, Quantization, HIGH_UNITS};
use stir::measure::pdf_options;
use stir::measure::pdf_stats::{x_groups, ExceedRow, PdfResult};
use stir::measure::{Observer, ObserverSums, RealizationSums, Snapshot, Sums};
use stir::scene::{parse_str, Scene};
use stir::tails::{fit_tail, TailConfig, Weighted};

fn data() -> &'static toml::Table {
    static D: OnceLock<toml::Table> = OnceLock::new();
    D.get_or_init(|| toml::from_str(include_str!("data/pdf.toml")).expect("tests/data/pdf.toml"))
}

fn num(table: &str, key: &str) -> f64 {
    let v = &data()[table][key];
    v.as_float()
        .or_else(|| v.as_integer().map(|i| i as f64))
        .unwrap_or_else(|| panic!("{table}.{key} is not a number"))
}

fn times(table: &str) -> Vec<f64> {
    data()[table]["times"]
        .as_array()
        .expect("times")
        .iter()
        .map(|v| v.as_float().expect("a time"))
        .collect()
}

fn scene(text: &str) -> Scene {
    parse_str(text, "tests/pdf.rs").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// A box scene: `body` holds the swimmer's run, the suspension, tracers, effects and measures.
fn box_scene(side: f64, body: &str) -> Scene {
    scene(&format!(
        "version = 1\nname = \"pdf-test\"\n[swimmer]\nradius = 1.0\nspeed = 1.0\nbeta = 2.0\n\
         tumble = {{ law = \"uniform\" }}\n[domain]\nbc = \"periodic\"\nbox = {side:?}\n{body}"
    ))
}

fn list(v: &[f64]) -> String {
    let s: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", s.join(", "))
}

/// The far-field scene of `[far_field]` and its run (shared by two tests).
fn far() -> &'static (Scene, MsdResult) {
    static RUN: OnceLock<(Scene, MsdResult)> = OnceLock::new();
    RUN.get_or_init(|| {
        let t = times("far_field");
        let s = box_scene(
            num("far_field", "side"),
            &format!(
                "[swimmer.run]\nlaw = \"fixed\"\nlength = {:?}\n[suspension]\nswimmers = {}\n\
                 [tracers]\ncount = {}\n[effects]\nfar_field = {{ exclusion = {:?} }}\n\
                 [measure.msd]\nduration = {:?}\nrealizations = {}\ntimes = {}\n\
                 [measure.pdf]\ntimes = {}\n",
                num("far_field", "run_length"),
                num("far_field", "swimmers"),
                num("far_field", "tracers"),
                num("far_field", "exclusion"),
                t[t.len() - 1],
                num("far_field", "realizations"),
                list(&t),
                list(&t),
            ),
        );
        let r = run_msd(&s, num("far_field", "seed") as u64, 0, true).expect("engine runs");
        eprintln!(
            "far-field run: {} realizations × {} tracers, {} pair evaluations, {:.2} s",
            r.realizations,
            r.meta.tracers,
            r.counters.get("pair_evaluations"),
            r.meta.wall_s
        );
        (s, r)
    })
}

#[test]
fn far_field_density_tail_exponent_is_four_within_its_interval() {
    let (s, r) = far();
    let kappa = s.swimmer.kappa_over_v();
    let m = times("far_field").len() - 1;
    let p = &r.points[m];
    let sigma = ((p.msd_x + p.msd_y + p.msd_z) / 3.0).sqrt();
    let x_lo = (num("far_field", "core_sigmas") * sigma)
        .max(num("far_field", "run_factor") * kappa / num("far_field", "run_length"));
    let x_hi = num("far_field", "cutoff_factor") * kappa / num("far_field", "exclusion");
    let groups: Vec<Vec<Weighted>> = x_groups(&r.per_realization, m)
        .into_iter()
        .map(|g| g.into_iter().filter(|w| w.x >= x_lo).collect())
        .collect();
    let cfg = TailConfig {
        x_max: Some(x_hi),
        seed: 9,
        ..TailConfig::default()
    };
    let fit = fit_tail(&groups, &cfg).expect("a tail in the window");
    eprintln!(
        "t = {}: σ_x = {sigma:.4}, window [{x_lo:.4}, {x_hi}], α = {:.3} [{:.3}, {:.3}] \
         (x_min = {:.4}, {} values, verdict {:?}, Fisher σ {:.3})",
        p.t,
        fit.alpha,
        fit.ci_low,
        fit.ci_high,
        fit.x_min,
        fit.n_tail,
        fit.verdict,
        fit.stderr_fixed
    );
    assert!(
        fit.n_tail >= num("far_field", "min_tail") as u64,
        "only {} values in the tail",
        fit.n_tail
    );
    assert!(
        fit.ci_high - fit.ci_low <= num("far_field", "max_ci_width"),
        "interval [{}, {}] too wide to test anything",
        fit.ci_low,
        fit.ci_high
    );
    let alpha = num("far_field", "alpha");
    assert!(
        fit.ci_low <= alpha && alpha <= fit.ci_high,
        "α = {} [{}, {}] excludes {alpha}",
        fit.alpha,
        fit.ci_low,
        fit.ci_high
    );
}

/// Direct sampling: `(p, stderr)` of `P(|Δx| > x)` (axes pooled within each sample) and of
/// `P(|Δ| > x)` at each time, from independent samples.
fn direct_exceedance(samples: &[Vec<[f64; 4]>], m: usize, x: f64) -> [(f64, f64); 2] {
    let n = samples[m].len() as f64;
    let mut out = [(0.0, 0.0); 2];
    for (c, o) in out.iter_mut().enumerate() {
        let (mut s, mut s2) = (0.0, 0.0);
        for v in &samples[m] {
            let f = if c == 0 {
                v[..3].iter().filter(|&&a| a > x).count() as f64 / 3.0
            } else {
                f64::from(u8::from(v[3] > x))
            };
            s += f;
            s2 += f * f;
        }
        let mean = s / n;
        let var = (s2 / n - mean * mean).max(0.0) * n / (n - 1.0);
        *o = (mean, (var / n).sqrt());
    }
    out
}

#[test]
fn exceedances_agree_with_direct_sampling_at_two_times() {
    let (s, r) = far();
    let t = times("far_field");
    let model = direct::Model {
        kappa: s.swimmer.kappa_over_v(),
        lambda: num("far_field", "run_length"),
        fixed: true,
        side: num("far_field", "side"),
        eps: num("far_field", "exclusion"),
    };
    let n_sw = num("far_field", "swimmers") as usize;
    let total = num("exceedance", "samples") as usize;
    let seed = num("exceedance", "sampler_seed") as u64;
    // Two chunks on two threads, each from its own seed: the same samples on any machine.
    let chunks: Vec<Vec<Vec<[f64; 4]>>> = std::thread::scope(|sc| {
        let hs: Vec<_> = (0..2u64)
            .map(|c| {
                let (model, t) = (&model, &t);
                sc.spawn(move || direct::sample(model, n_sw, t, total / 2, seed + c))
            })
            .collect();
        hs.into_iter().map(|h| h.join().expect("sampler")).collect()
    });
    let samples: Vec<Vec<[f64; 4]>> = (0..t.len())
        .map(|m| chunks.iter().flat_map(|c| c[m].iter().copied()).collect())
        .collect();
    let res = PdfResult::assemble(&r.per_realization, &pdf_options(s)).expect("pdf sums");
    let n_eng = [3.0, 1.0].map(|k| k * (r.meta.tracers * r.realizations) as f64);
    let n_dir = [3.0, 1.0].map(|k| k * total as f64);
    let (min_count, gap, k) = (
        num("exceedance", "min_count"),
        num("exceedance", "max_p_gap"),
        num("exceedance", "sigmas"),
    );
    for (m, &tm) in t.iter().enumerate() {
        let rows: Vec<&ExceedRow> = res.exceed.iter().filter(|e| e.t == tm).collect();
        let mut compared = 0;
        let mut worst: f64 = 0.0;
        for e in rows {
            let d = direct_exceedance(&samples, m, e.x);
            let eng = [(e.p_x, e.p_x_stderr), (e.p_r, e.p_r_stderr)];
            for c in 0..2 {
                let (Some(pe), Some(se)) = eng[c] else {
                    panic!("t = {tm}, x = {}: missing engine exceedance", e.x)
                };
                let (pd, sd) = d[c];
                let enough = pe.min(1.0 - pe) * n_eng[c] >= min_count
                    && pd.min(1.0 - pd) * n_dir[c] >= min_count
                    && pe < 1.0 - gap;
                if !enough {
                    continue;
                }
                let z = (pe - pd) / (se * se + sd * sd).sqrt();
                worst = worst.max(z.abs());
                assert!(
                    z.abs() < k,
                    "t = {tm}, x = {:.4e}, {}: engine {pe:.5e} ± {se:.2e}, direct {pd:.5e} ± {sd:.2e} ({z:.2} σ)",
                    e.x,
                    ["p_x", "p_r"][c]
                );
                compared += 1;
            }
        }
        eprintln!("t = {tm}: {compared} exceedances compared, largest |z| = {worst:.2}");
        assert!(
            compared >= 20,
            "t = {tm}: only {compared} thresholds compared"
        );
    }
}

#[test]
fn thermal_noise_alone_gives_the_gaussian_at_a_million_radii() {
    let d = num("thermal", "diffusivity");
    let s = box_scene(
        1000.0,
        &format!(
            "[swimmer.run]\nlaw = \"fixed\"\nlength = 10.0\n[suspension]\nswimmers = 0\n\
             [tracers]\ncount = {}\n[effects]\nthermal = {{ diffusivity = {d:e}, step = 0.25 }}\n\
             [measure.msd]\nduration = 1.0\nrealizations = {}\ntimes = [0.5, 1.0]\n\
             [measure.pdf]\ntimes = [1.0]\nexceed = [3e4, 1e5, 3e5, 6e5, 8e5, 1e6]\n",
            num("thermal", "tracers"),
            num("thermal", "realizations"),
        ),
    );
    let r = run_msd(&s, num("thermal", "seed") as u64, 0, true).expect("engine runs");
    let res = PdfResult::assemble(&r.per_realization, &pdf_options(&s)).expect("pdf sums");
    let sigma = (2.0 * d * 1.0_f64).sqrt();
    for e in &res.exceed {
        let exact = statrs::function::erf::erfc(e.x / (sigma * std::f64::consts::SQRT_2));
        let (p, se) = (e.p_x.unwrap(), e.p_x_stderr.unwrap());
        eprintln!(
            "x = {:.4e}: P(|Δx| > x) = {p:.5} ± {se:.5}, exact {exact:.5}",
            e.x
        );
        assert!(
            (p - exact).abs() < 4.0 * se,
            "x = {}: {p} ± {se} vs {exact}",
            e.x
        );
    }
    let row = &res.tails[0];
    let (k, ks) = (row.kurtosis.unwrap(), row.kurtosis_stderr.unwrap());
    let (m3, m3s) = (
        row.mass_beyond_3sigma.unwrap(),
        row.mass_beyond_3sigma_stderr.unwrap(),
    );
    eprintln!(
        "kurtosis {k:.4} ± {ks:.4}, P(>3σ) = {m3:.5} ± {m3s:.5}; {}",
        row.note
    );
    assert!(k.abs() < 4.0 * ks, "kurtosis {k} ± {ks}");
    assert!((m3 - row.gaussian_mass_beyond_3sigma).abs() < 4.0 * m3s);
    assert!(
        (row.sigma_x / sigma - 1.0).abs() < 0.05,
        "σ_x = {}",
        row.sigma_x
    );
    // Nothing beyond the recordable range here, so every value is binned.
    let above: u64 = r
        .per_realization
        .iter()
        .map(|x| x.get::<PdfSums>().unwrap().x[0].above)
        .sum();
    assert_eq!(above, 0);
}

/// A small scene with far field and thermal noise, for determinism and merging; `duration`
/// is the last of `msd_times` (a realization is simulated up to it).
fn small_scene(
    tracers: u64,
    msd_times: &str,
    pdf_times: &str,
    swimmers: u64,
    duration: f64,
) -> Scene {
    box_scene(
        40.0,
        &format!(
            "[swimmer.run]\nlaw = \"exponential\"\nlength = 10.0\n[suspension]\nswimmers = {swimmers}\n\
             [tracers]\ncount = {tracers}\n[effects]\nfar_field = {{ exclusion = 1.0 }}\n\
             thermal = {{ diffusivity = 0.01 }}\n[measure.msd]\nduration = {duration:?}\nrealizations = 6\n\
             times = {msd_times}\n[measure.pdf]\ntimes = {pdf_times}\n"
        ),
    )
}

fn pdf_of(r: &RealizationSums) -> std::borrow::Cow<'_, PdfSums> {
    r.get::<PdfSums>().expect("pdf sums")
}

#[test]
fn histograms_are_identical_on_one_and_two_threads_and_half_runs_merge_exactly() {
    let s = small_scene(
        100,
        "{ log = [1.0, 50.0, 30] }",
        "{ log = [1.0, 50.0, 30] }",
        30,
        50.0,
    );
    let one = run_msd(&s, 4, 1, true).unwrap();
    let two = run_msd(&s, 4, 2, true).unwrap();
    assert_eq!(one.per_realization, two.per_realization);
    assert_eq!(pdf_of(&one.per_realization[0]).times.len(), 30);
    let half = |range| {
        run_realizations(
            &s,
            &RunRange {
                seed: 4,
                threads: 2,
                quiet: true,
                range,
            },
        )
        .unwrap()
        .1
    };
    let mut halves = half(0..3);
    halves.extend(half(3..6));
    assert_eq!(halves, one.per_realization);
    // Serialized (as a journal would) and read back: the same sums.
    let json = serde_json::to_string(&halves).unwrap();
    let back: Vec<RealizationSums> = serde_json::from_str(&json).unwrap();
    assert_eq!(back, one.per_realization);
    // Merged totals do not depend on the order of merging.
    let merge = |order: &mut dyn Iterator<Item = usize>| {
        let mut it = order.map(|i| pdf_of(&one.per_realization[i]).into_owned());
        let mut acc = it.next().unwrap();
        for p in it {
            acc.merge(&p).unwrap();
        }
        acc
    };
    let a = merge(&mut (0..6));
    let b = merge(&mut (0..6).rev());
    assert_eq!(a, b);
    for m in 0..30 {
        assert_eq!(a.x[m].total(), 3 * 100 * 6);
        assert_eq!(a.r[m].total(), 100 * 6);
    }
    let opts = pdf_options(&s);
    assert_eq!(
        PdfResult::assemble(&halves, &opts),
        PdfResult::assemble(&two.per_realization, &opts)
    );
}

#[test]
fn no_swimmers_and_t_zero_give_zero_displacements_everywhere() {
    for (swimmers, msd_times, pdf_times) in [
        (0, "[0.0, 10.0]", "[0.0, 10.0]"),
        (30, "[0.0, 10.0]", "[0.0]"),
    ] {
        let mut s = small_scene(50, msd_times, pdf_times, swimmers, 10.0);
        s.effects.thermal = None;
        let r = run_msd(&s, 2, 0, true).unwrap();
        let res = PdfResult::assemble(&r.per_realization, &pdf_options(&s)).unwrap();
        for (m, _) in res.times.iter().enumerate() {
            for rz in &r.per_realization {
                let p = pdf_of(rz);
                assert_eq!(p.x[m].bins, vec![[0, 150]], "swimmers {swimmers}");
                assert_eq!(p.r[m].bins, vec![[0, 50]]);
            }
        }
        for e in &res.exceed {
            assert_eq!((e.p_x, e.p_x_stderr), (Some(0.0), Some(0.0)));
            assert_eq!((e.p_r, e.p_r_stderr), (Some(0.0), Some(0.0)));
        }
        for t in &res.tails {
            assert!(t.alpha.is_none() && t.kurtosis.is_none());
            assert!(t.note.contains("no tail fit"), "{}", t.note);
        }
        // Every density row is finite (or empty) and the zero bin holds everything.
        for row in res.pdf.iter().filter(|row| row.lo == 0.0) {
            assert_eq!(row.count, if row.component == "x" { 900 } else { 300 });
        }
        let csv = stir::output::csv_of(&res.pdf).unwrap();
        assert!(!csv.is_empty());
        stir::output::csv_of(&res.exceed).unwrap();
        stir::output::csv_of(&res.tails).unwrap();
    }
}

#[test]
fn one_tracer_and_one_output_time() {
    let s = small_scene(1, "[20.0]", "[20.0]", 30, 20.0);
    let r = run_msd(&s, 6, 0, true).unwrap();
    let res = PdfResult::assemble(&r.per_realization, &pdf_options(&s)).unwrap();
    assert_eq!(res.times, vec![20.0]);
    let total: u64 = res
        .pdf
        .iter()
        .filter(|p| p.component == "x")
        .map(|p| p.count)
        .sum();
    assert_eq!(total, 3 * 6);
    assert!(res.exceed.iter().all(|e| e.p_x_stderr.is_some()));
    assert_eq!(res.tails[0].samples, 18);
    stir::output::csv_of(&res.pdf).unwrap();
    stir::output::csv_of(&res.exceed).unwrap();
    stir::output::csv_of(&res.tails).unwrap();
    let svg = stir::output::pdf_svg(&stir::output::PdfPlot {
        title: "t".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        curves: vec![],
        power_anchor: None,
        caption: vec![],
    })
    .unwrap();
    assert!(svg.contains("no data"));
}

/// The stored sums of one observation at t = 1 of tracers displaced by `xs` along x (0 along
/// y and z), by an observer of `plan`.
fn observe_x(plan: &PdfPlan, xs: &[f64]) -> ObserverSums {
    let zeros = vec![0.0; xs.len()];
    let mut obs = Box::new(PdfObserver::new(plan));
    obs.observe(&Snapshot {
        m: 0,
        t: 1.0,
        total: [xs, &zeros, &zeros],
        channels: &[],
    });
    obs.finish()
}

#[test]
fn the_range_is_1e_minus_9_to_1e6_radii_and_nothing_is_dropped() {
    let q = Quantization::for_radius(2.0);
    let h = q.histogram();
    assert!(h.high() >= HIGH_UNITS, "bounds as documented");
    let plan = PdfPlan {
        indices: vec![0],
        times: vec![1.0],
        quantization: q,
        exceed: Vec::new(),
    };
    let a = 2.0;
    // x: one value per case; y and z: zeros; the magnitude follows x.
    let xs = [
        0.0,
        0.5e-12 * a,
        1e-9 * a,
        -3.7 * a,
        1e6 * a,
        HIGH_UNITS as f64 * q.quantum * 1.01,
        f64::NAN,
        f64::INFINITY,
    ];
    let stored = observe_x(&plan, &xs);
    let p = PdfSums::decode(&stored).expect("pdf sums");
    let bx = &p.x[0];
    assert_eq!(bx.total(), 3 * xs.len() as u64, "every value counted");
    assert_eq!(
        bx.above, 3,
        "beyond the range and non-finite values are counted above"
    );
    // The zero bin holds the 2 · 8 zeros of y and z, 0 and 0.5e-12 a.
    assert_eq!(bx.bins[0], [0, 2 * 8 + 2]);
    for d in [1e-9 * a, 3.7 * a, 1e6 * a] {
        let u = (d / q.quantum).floor() as u64;
        let lo = h.lowest_equivalent(u);
        let hi = h.highest_equivalent(u) + 1;
        assert!(
            bx.bins.iter().any(|b| b[0] == lo && b[1] == 1),
            "{d} binned"
        );
        assert!((lo as f64) * q.quantum <= d && d < hi as f64 * q.quantum);
        let rel = (hi - lo) as f64 / lo as f64;
        assert!(rel <= 1.0 / 128.0 + 1e-12, "relative width {rel} at {d}");
    }
    // A value of 1e6 a counts in the exceedance just below it.
    let edge = h.lowest_equivalent((1e6 * a / q.quantum) as u64);
    assert_eq!(bx.count_at_least(edge), 1 + 3);
    assert_eq!(p.r[0].above, 3);
}

#[test]
fn the_observer_bins_are_hdrhistogram_bins() {
    use rand::prelude::*;
    let q = Quantization::for_radius(1.0);
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
    for n in [0usize, 1, 10, 3000] {
        let mut v: Vec<f64> = (0..n)
            .map(|_| 10f64.powf(rng.random_range(-14.0..8.0)))
            .collect();
        v.extend([0.0, 1.0, 1.0, f64::NAN, 1e9]);
        let (sorted, dense) = stir::measure::pdf::bins_reference(&q, &v);
        assert_eq!(sorted, dense, "n = {n}");
        assert_eq!(sorted.total(), v.len() as u64);
    }
}

#[test]
fn pdf_keys_round_trip_through_the_resolved_scene() {
    let mut s = small_scene(
        10,
        "{ log = [1.0, 50.0, 5] }",
        "{ log = [1.0, 50.0, 5] }",
        3,
        50.0,
    );
    s.measures.pdf.as_mut().unwrap().exceed = Some(vec![1e-3, 0.1, 2.0]);
    let text = stir::scene::to_toml(&s, "test");
    let back = parse_str(&text, "round trip").expect("the resolved scene validates");
    assert_eq!(back, s);
    let p = back.measures.pdf.unwrap();
    assert_eq!(p.times, s.measures.msd.as_ref().unwrap().times);
}

#[test]
fn exact_exceedances_count_strictly_above_the_requested_thresholds() {
    // Thresholds 1 and 2 (unsorted, duplicated: the plan sorts and dedups); values on, just
    // above and just below them, where a bin edge (relative width up to 0.78 %) cannot tell.
    let q = Quantization::for_radius(1.0);
    let plan = PdfPlan::new(&[1.0], &[1.0], 1.0, &[2.0, 1.0, 2.0]);
    assert_eq!(plan.exceed, vec![1.0, 2.0]);
    let xs = [1.0, 1.0 + 1e-9, 1.0 - 1e-9, -2.0, 2.001, f64::INFINITY];
    let stored = observe_x(&plan, &xs);
    let p = PdfSums::decode(&stored).expect("pdf sums").into_owned();
    assert_eq!(p.quantization, q);
    assert_eq!(p.thresholds, vec![1.0, 2.0]);
    // |Δx| > 1: 1 + 1e-9, 2, 2.001, inf; > 2: 2.001, inf. |Δ| is |x| here (y = z = 0).
    assert_eq!(p.exact, vec![vec![[4, 4], [2, 2]]]);
    // Two realizations merge by adding, and sums of other thresholds are refused.
    let mut two = p.clone();
    two.merge(&p).expect("the same plan");
    assert_eq!(two.exact, vec![vec![[8, 8], [4, 4]]]);
    let mut other = p.clone();
    other.thresholds = vec![1.0, 3.0];
    assert!(two.merge(&other).is_err());
}
