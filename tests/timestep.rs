//! Time stepping (`[measure.msd] method = "timestep"`) against independent paths: the
//! stresslet lane against the point velocity and, integrated along a run, against the event
//! engine's closed form; the order of the scheme from a step-halving sequence; the event
//! engine within errors where the fixed-tracer approximation should hold (far field, small β)
//! and where it is tested for real (β = 2, near field on); free diffusion; determinism over
//! threads and vector paths.

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};

use stir::engine::{plan_from_scene, run_msd, run_realizations, MsdResult, RunRange};
use stir::kernel::far_field::{run_displacement, stresslet_velocity, stresslet_velocity_lane};
use stir::kernel::quadrature::{integrate_vec, QuadOptions};
use stir::measure::msd::MsdSums;
use stir::measure::{Observer, ObserverSet, ObserverSpec, ObserverSums, Snapshot};
use stir::scene::{parse_str, Scene};
use stir::simd::SimdPath;
use stir::timestep::Timestep;
use stir::world::TimeLoop;

/// A periodic box of side 40 with 20 swimmers (runs λ = 10) and 50 tracers; `effects` and
/// `method` lines are spliced in.
fn scene(beta: f64, effects: &str, method: &str, realizations: u64, duration: f64) -> Scene {
    let text = format!(
        "version = 1\nname = \"ts\"\n[swimmer]\nradius = 1.0\nspeed = 1.0\nbeta = {beta}\n\
         run = {{ law = \"fixed\", length = 10.0 }}\ntumble = {{ law = \"uniform\" }}\n\
         [domain]\nbc = \"periodic\"\nbox = 40.0\n[suspension]\nswimmers = 20\n\
         [tracers]\ncount = 50\n[effects]\n{effects}\n[measure.msd]\nduration = {duration}\n\
         realizations = {realizations}\ntimes = {{ log = [1.0, {duration}, 20] }}\n\
         fit = [{}, {duration}]\n{method}\n[run]\nseed = 1\n",
        duration / 4.0
    );
    parse_str(&text, "ts.toml").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn timestep(dt: f64) -> String {
    format!("method = \"timestep\"\ntimestep = {{ dt = {dt} }}")
}

fn run(s: &Scene) -> MsdResult {
    run_msd(s, s.settings.seed, 0, true).expect("runs")
}

/// `|a − b| < 4 sqrt(σa² + σb²)` for the long-time D of two results (the same seed: their
/// swimmers are the same, so the combined error is an upper bound), each error below
/// [`RESOLVE`] of its D.
fn assert_d_agree(a: &MsdResult, b: &MsdResult, what: &str) {
    let (fa, fb) = (a.fit.unwrap(), b.fit.unwrap());
    let sigma = fa.d_stderr.unwrap().hypot(fb.d_stderr.unwrap());
    eprintln!("{what}: D = {:e} vs {:e}, σ = {sigma:e}", fa.d, fb.d);
    for f in [fa, fb] {
        let se = f.d_stderr.unwrap();
        assert!(
            se < RESOLVE * f.d.abs(),
            "{what}: σ_D = {se:e} is too wide for D = {:e} to compare",
            f.d
        );
    }
    assert!(
        (fa.d - fb.d).abs() < 4.0 * sigma,
        "{what}: D = {:e} vs {:e}, σ = {sigma:e}",
        fa.d,
        fb.d
    );
}

/// The error bars must be informative for a comparison to mean anything: each standard error
/// below this fraction of its value (as the engine's comparison with the fast estimator asks,
/// `tests/engine.rs`).
const RESOLVE: f64 = 0.1;

/// The same at every output time from 10 on (earlier times hold few run ends), each error
/// below [`RESOLVE`] of its MSD.
fn assert_msd_agree(a: &MsdResult, b: &MsdResult, what: &str) {
    for (p, q) in a.points.iter().zip(&b.points) {
        assert_eq!(p.t, q.t);
        if p.t < 10.0 {
            continue;
        }
        let sigma = p.msd_stderr.unwrap().hypot(q.msd_stderr.unwrap());
        for x in [p, q] {
            let se = x.msd_stderr.unwrap();
            assert!(
                se < RESOLVE * x.msd,
                "{what}: MSD({}) = {:e} with σ = {se:e}: too wide to compare",
                x.t,
                x.msd
            );
        }
        assert!(
            (p.msd - q.msd).abs() < 4.0 * sigma,
            "{what}: MSD({}) = {:e} vs {:e}, σ = {sigma:e}",
            p.t,
            p.msd,
            q.msd
        );
    }
}

#[test]
fn stresslet_lane_is_the_point_velocity_and_integrates_to_the_closed_form() {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
    let opts = QuadOptions {
        rel_tol: 1e-12,
        ..QuadOptions::default()
    };
    let mut checked = 0;
    for _ in 0..200 {
        let p = Vector3::new(
            rng.random::<f64>() * 20.0 - 10.0,
            rng.random::<f64>() * 20.0 - 10.0,
            rng.random::<f64>() * 20.0 - 10.0,
        );
        let k = stir::swimmer::unit_vector(&mut rng);
        let lane = |q: &Vector3<f64>| {
            let (x, y, z) = stresslet_velocity_lane(q.x, q.y, q.z, (k.x, k.y, k.z), 0.0);
            Vector3::new(x, y, z)
        };
        let v = stresslet_velocity(&p, &k);
        // To rounding of the terms (each of size 1/|p|²; they cancel on the nodal cone).
        assert!(
            (lane(&p) - v).norm() <= 1e-14 / p.norm_squared(),
            "{p:?} {k:?}"
        );
        // Along a run p → p + s k, the point velocity's time integral is the closed form
        // (both per unit κ/V, the run at unit speed).
        let s = rng.random::<f64>() * 30.0;
        let q = integrate_vec(|t| lane(&(p + k * t)), 0.0, s, &opts);
        let d = run_displacement(&p, &k, s);
        // Runs passing within 0.5 of the tracer are left to the kernel tests (the
        // quadrature needs many more points there); they are counted, not skipped silently.
        let closest = stir::domain::segment_min_dist_sq(&p, &k, s).sqrt();
        if closest > 0.5 {
            assert!(q.converged, "{p:?} {k:?} {s}");
            assert!(
                (q.value - d).norm() <= 1e-9 * d.norm().max(1e-6),
                "{:?} vs {d:?}",
                q.value
            );
            checked += 1;
        }
    }
    assert!(checked >= 150, "only {checked} of 200 runs checked");
    // The cut-off and the origin give zero, never NaN.
    assert_eq!(
        stresslet_velocity_lane(0.0, 0.0, 0.0, (0.0, 0.0, 1.0), 0.0),
        (0.0, 0.0, 0.0)
    );
    assert_eq!(
        stresslet_velocity_lane(0.5, 0.0, 0.0, (0.0, 0.0, 1.0), 1.0),
        (0.0, 0.0, 0.0)
    );
}

type Kept = std::sync::Arc<std::sync::Mutex<Vec<Vector3<f64>>>>;

/// An observer defined here and added to the run's set: keeps every tracer's displacement at
/// the last output time.
struct LastDisplacements(Kept);

impl ObserverSpec for LastDisplacements {
    fn name(&self) -> &'static str {
        "last_displacements"
    }
    fn start(&self, _channels: &[&'static str]) -> Box<dyn Observer> {
        Box::new(LastDisplacements(self.0.clone()))
    }
}

impl Observer for LastDisplacements {
    fn observe(&mut self, snap: &Snapshot) {
        let [x, y, z] = snap.total;
        let mut v = self.0.lock().unwrap();
        v.clear();
        v.extend((0..x.len()).map(|i| Vector3::new(x[i], y[i], z[i])));
    }
    fn finish(self: Box<Self>) -> ObserverSums {
        ObserverSums::empty()
    }
}

/// Heun's method is second order: halving the step divides the change of every tracer's
/// displacement by 4. One realization, no thermal noise; the near field alone (the full
/// squirmer field on the pairs within `R_near`, smooth outside the bodies, none of which is
/// touched: checked), so that no pair's field jumps inside a step. (The far field's
/// minimum image jumps by `O(κ/(L/2)²)` when a pair crosses the half box, an `O(dt)` error
/// of zero mean per crossing: its convergence is measured on D in docs/timestep.md.)
#[test]
fn the_scheme_is_second_order_in_dt() {
    let base = parse_str(
        "version = 1\nname = \"order\"\n[swimmer]\nbeta = 0.5\n\
         run = { law = \"fixed\", length = 10.0 }\n[domain]\nbc = \"periodic\"\nbox = 100.0\n\
         [suspension]\nswimmers = 40\n[tracers]\ncount = 200\n[effects]\n\
         near_field = { radius = 5.0 }\n[measure.msd]\nduration = 40.0\ntimes = [10.0, 40.0]\n",
        "order.toml",
    )
    .unwrap();
    let plan = plan_from_scene(&base, 3).unwrap();
    let runs: Vec<Vec<Vector3<f64>>> = [0.05, 0.025, 0.0125, 0.00625]
        .iter()
        .map(|&dt| {
            let keep = Kept::default();
            let observers = ObserverSet::from_scene(&base)
                .with(std::sync::Arc::new(LastDisplacements(keep.clone())));
            let r = Timestep { dt }.simulate(&plan, 0, &observers);
            assert!(r.sums.contains_key("last_displacements"), "dt = {dt}");
            assert_eq!(r.counters.get("body_contacts"), 0, "dt = {dt}");
            assert!(r.counters.get("near_pairs") > 10, "dt = {dt}");
            let v = keep.lock().unwrap().clone();
            v
        })
        .collect();
    let change = |a: &[Vector3<f64>], b: &[Vector3<f64>]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).norm_squared())
            .sum::<f64>()
            .sqrt()
    };
    for w in runs.windows(3) {
        let (e1, e2) = (change(&w[0], &w[1]), change(&w[1], &w[2]));
        let order = (e1 / e2).log2();
        assert!(
            (1.8..2.2).contains(&order),
            "observed order {order} (changes {e1:e} and {e2:e})"
        );
    }
}

/// Far field only at small β: the fixed-tracer approximation holds, and the two engines give
/// the same D and MSD(t) within errors.
#[test]
fn far_field_at_small_beta_agrees_with_the_event_engine() {
    let ff = "far_field = { exclusion = 1.0 }";
    let ev = run(&scene(0.1, ff, "", 32, 400.0));
    let ts = run(&scene(0.1, ff, &timestep(0.1), 32, 400.0));
    assert_d_agree(&ev, &ts, "far field β = 0.1");
    assert_msd_agree(&ev, &ts, "far field β = 0.1");
    // The swimmers are the same (same streams): the same run ends.
    assert_eq!(ev.counters.get("events"), ts.counters.get("events"));
    assert!(ts.counters.get("time_steps") > 32 * 4000);
}

/// β = 2 with the near field on (`R_near = 5 a`): close passes in the full squirmer field in
/// both engines, the other pairs moving (time stepping) or held (events).
#[test]
fn near_field_at_beta_2_agrees_with_the_event_engine() {
    let fx = "far_field = {}\nnear_field = { radius = 5.0 }";
    let ev = run(&scene(2.0, fx, "", 128, 200.0));
    let ts = run(&scene(2.0, fx, &timestep(0.1), 128, 200.0));
    assert_d_agree(&ev, &ts, "near field β = 2");
    assert_msd_agree(&ev, &ts, "near field β = 2");
    assert!(ts.counters.get("near_pairs") > 0);
    assert!(ts.counters.get("integrator_steps") > 0);
}

/// Thermal noise alone: MSD(t) = 6 D_T t, and the step does not matter.
#[test]
fn free_diffusion_has_the_thermal_diffusivity() {
    let s = scene(
        2.0,
        "thermal = { diffusivity = 0.5 }",
        &timestep(7.0),
        16,
        400.0,
    );
    let r = run(&s);
    let f = r.fit.unwrap();
    assert!(
        (f.d - 0.5).abs() < 4.0 * f.d_stderr.unwrap(),
        "D = {} ± {:?}",
        f.d,
        f.d_stderr
    );
    assert_eq!(
        r.counters.get("pair_evaluations"),
        0,
        "no swimmer field is evaluated"
    );
}

/// Same scene and seed: the same sums on 1 or 2 threads and on every vector path.
#[test]
fn time_stepping_is_deterministic_over_threads_and_vector_paths() {
    let s = scene(
        2.0,
        "far_field = {}\nnear_field = { radius = 5.0 }\nthermal = { diffusivity = 0.01 }",
        &timestep(0.2),
        4,
        40.0,
    );
    let spec = |threads| RunRange {
        seed: 5,
        threads,
        quiet: true,
        range: 0..4,
    };
    let (_, one) = run_realizations(&s, &spec(1)).unwrap();
    let (_, two) = run_realizations(&s, &spec(2)).unwrap();
    assert_eq!(one, two);
    let mut plan = plan_from_scene(&s, 5).unwrap();
    for path in [SimdPath::Portable, SimdPath::Avx2, SimdPath::Avx512] {
        if !path.available() {
            continue;
        }
        plan.simd = path;
        let r = Timestep { dt: 0.2 }.simulate(&plan, 2, &ObserverSet::from_scene(&s));
        assert_eq!(r, one[2], "{path:?}");
    }
    // Every effect's channel is reported, and the channels add up to the total:
    // Σ|u|² = Σ_e Σ_f u_e·u_f over the channel pairs (off-diagonal pairs twice).
    let r0 = &one[0].get::<MsdSums>().unwrap();
    assert_eq!(r0.channels, vec!["far_field", "near_field", "thermal"]);
    let n = r0.channels.len();
    for (m, sq) in r0.sq.iter().enumerate() {
        let mut sum = 0.0;
        for e in 0..n {
            for f in e..n {
                let w = if e == f { 1.0 } else { 2.0 };
                sum += w * r0.cross[m][stir::measure::msd::pair_index(e, f, n)];
            }
        }
        assert!(
            (sum - sq[0]).abs() <= 1e-9 * sq[0].abs(),
            "t index {m}: {sum} vs {}",
            sq[0]
        );
    }
}

/// `stir cost` on a small scene: every method it supports, `cost.csv` with the issue's
/// columns and each method's rows, `cost.svg`, the ratios printed; bad flags exit with 2.
#[test]
fn stir_cost_writes_every_method_side_by_side() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("small.toml");
    std::fs::write(
        &scene,
        "version = 1\nname = \"small\"\n[swimmer]\nbeta = 1.0\n\
         run = { law = \"fixed\", length = 10.0 }\n[domain]\nbc = \"periodic\"\nbox = 40.0\n\
         [suspension]\nswimmers = 10\n[tracers]\ncount = 20\n[effects]\nfar_field = {}\n\
         [measure.msd]\nduration = 100.0\ntimes = { log = [1.0, 100.0, 12] }\nfit = [25.0, 100.0]\n\
         method = \"timestep\"\ntimestep = { dt = 0.5 }\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_stir"))
        .args([
            "cost",
            scene.to_str().unwrap(),
            "--seconds",
            "1",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        stdout.contains("speed ratio at equal error, events against timestep"),
        "{stdout}"
    );
    assert!(stdout.contains("time-step bias: D(dt = 0.5)"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("cost.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("method,budget,estimate,stderr,bias,wall_s")
    );
    let methods: Vec<&str> = lines.map(|l| l.split(',').next().unwrap()).collect();
    for m in ["drr", "events", "timestep"] {
        assert!(
            methods.iter().filter(|x| **x == m).count() >= 2,
            "{m}: {csv}"
        );
    }
    let svg = std::fs::read_to_string(out.join("cost.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("time stepping"));

    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_stir"))
        .args(["cost", scene.to_str().unwrap(), "--seconds", "-1"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("--seconds = -1"), "{err}");
    // Without a fit window there is no D to compare: bad input, named.
    let text = std::fs::read_to_string(&scene).unwrap();
    std::fs::write(&scene, text.replace("fit = [25.0, 100.0]\n", "")).unwrap();
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_stir"))
        .args(["cost", scene.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("small.toml: measure.msd.fit"), "{err}");
}
