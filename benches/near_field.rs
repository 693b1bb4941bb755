//! Near-field passes per second (`stir::kernel::near_field`).
//!
//! `cargo bench --bench near_field -- --warm-up-time 1 --measurement-time 3`
//!
//! - `straight_pass_mix_*`: the realistic mix of the event engine's near passes, `β = 2`,
//!   straight passes of `100 a` with `ρ` uniform in `[0, 5a]` (256 starts, fixed seed), at the
//!   default tolerance `1e-8` and at `1e-12`; throughput in passes.
//! - `run_1e6a_*`: single runs of `10⁶ a`, one passing the body at `2a`, one starting inside
//!   the closed-streamline region (one orbit measured, the rest extrapolated).
//!
//! - `proximity/*_T=…`: finding a run's near tracers (within `R_near = 5a` of a run of `20a`
//!   in a periodic box `L = 100a`) among `T = 10²…10⁶` tracers: the vectorized pass over every
//!   pair (`pass`, the near field's search when the far field is off), the k-d tree (`tree`,
//!   built once; queries only), and the far field's own pass (`far_field_pass`, the cost that
//!   gives the candidates for free when the far field is on). Throughput in runs.
//! - `engine/*`: whole realizations of a periodic `β = 2` scene (`L = 100`, `λ = 40`, 100
//!   swimmers, 64 tracers) with the far field alone and with both effects: the near field's
//!   share of the event time.
//!
//! # Integrator choice (measured)
//! The hand-written DOP853 was compared with `ode_solvers` 0.6.2 (`Dop853`) on 256 passes
//! (`β = 2`, `S = 100 a`, `ρ ∈ [0.5a, 5a]`, `rtol = atol = tol`) by the version of this bench
//! in commit `e77cbb3`: 30.0 k vs 24.6 k passes/s at `tol = 1e-8`, 20.7 k vs 17.1 k at `1e-12`
//! (the crate driven with time as a state component), equal accuracy that way; driven
//! non-autonomously, as here, the crate's `c₁₂ = 0` gave errors of `1.3e-3` at `tol = 1e-10`
//! with `9·10⁴` steps per pass, and its stiffness test aborted passes. See
//! `docs/near_field.md`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Vector3;
use rand::RngExt;
use std::hint::black_box;
use stir::engine::EventLoop;
use stir::kernel::near_field::{moving_tracer_displacement, straight_pass, DEFAULT_TOLERANCE};
use stir::kernel::squirmer::Squirmer;
use stir::rng::{stream, Purpose};
use stir::swimmer::SwimmerParams;
use stir::world::TimeLoop;

const PASSES: usize = 256;
const LENGTH: f64 = 100.0;

fn squirmer() -> Squirmer {
    Squirmer::new(&SwimmerParams {
        radius: 1.0,
        speed: 1.0,
        beta: 2.0,
    })
}

/// `PASSES` start distances uniform in `[lo, hi]` (fixed seed).
fn rhos(lo: f64, hi: f64, seed: u64) -> Vec<f64> {
    let mut r = stream(seed, Purpose::SelfCheck, 7);
    (0..PASSES)
        .map(|_| lo + (hi - lo) * r.random::<f64>())
        .collect()
}

fn near_field(c: &mut Criterion) {
    let sq = squirmer();
    let mix = rhos(0.0, 5.0, 2026);
    let mut g = c.benchmark_group("near_field");
    g.throughput(Throughput::Elements(PASSES as u64));
    for (name, tol) in [("tol1e-8", DEFAULT_TOLERANCE), ("tol1e-12", 1e-12)] {
        g.bench_function(format!("straight_pass_mix_rho0-5_S100_{name}"), |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for &rho in &mix {
                    let p = straight_pass(&sq, black_box(rho), LENGTH, tol);
                    acc += p.dz + p.drho;
                }
                black_box(acc)
            })
        });
    }
    g.throughput(Throughput::Elements(1));
    let k = Vector3::z();
    // Swimmer 5a behind a tracer 2a off its path; and a tracer just ahead of the body, at
    // r = 1.3a, 20° off the axis, inside the closed region.
    let past = Vector3::new(-2.0, 0.0, -5.0);
    let th = 20f64.to_radians();
    let trapped = -Vector3::new(1.3 * th.sin(), 0.0, 1.3 * th.cos());
    for (name, p) in [("run_1e6a_past", past), ("run_1e6a_trapped", trapped)] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let r = moving_tracer_displacement(&sq, black_box(&p), &k, 1e6, DEFAULT_TOLERANCE);
                black_box(r.delta)
            })
        });
    }
    g.finish();
}

/// `T` tracers uniform in the periodic cube of side `side`, and `RUNS` runs (lab starts,
/// directions) with each tracer's pairs.
struct SearchCase {
    lab: [Vec<f64>; 3],
    starts: Vec<Vector3<f64>>,
    dirs: Vec<Vector3<f64>>,
    rel: Vec<[Vec<f64>; 3]>,
}

const RUNS: usize = 16;
const SIDE: f64 = 100.0;
const R_NEAR: f64 = 5.0;
const RUN_LENGTH: f64 = 20.0;

impl SearchCase {
    fn new(t: usize) -> SearchCase {
        let mut rng = stream(5, Purpose::SelfCheck, t as u64);
        let mut coord = || (rng.random::<f64>() - 0.5) * SIDE;
        let lab: [Vec<f64>; 3] = std::array::from_fn(|_| (0..t).map(|_| coord()).collect());
        let mut rng = stream(6, Purpose::SelfCheck, t as u64);
        let starts: Vec<Vector3<f64>> = (0..RUNS)
            .map(|_| {
                Vector3::new(
                    (rng.random::<f64>() - 0.5) * SIDE,
                    (rng.random::<f64>() - 0.5) * SIDE,
                    (rng.random::<f64>() - 0.5) * SIDE,
                )
            })
            .collect();
        let dirs = (0..RUNS)
            .map(|_| stir::swimmer::unit_vector(&mut rng))
            .collect();
        let cube = stir::domain::Cube::new(SIDE);
        let rel = starts
            .iter()
            .map(|x: &Vector3<f64>| {
                std::array::from_fn(|c| (0..t).map(|i| cube.near(x[c] - lab[c][i])).collect())
            })
            .collect();
        SearchCase {
            lab,
            starts,
            dirs,
            rel,
        }
    }
}

fn proximity(c: &mut Criterion) {
    use stir::domain::Domain;
    use stir::effects::far_field::KernelPass;
    use stir::effects::proximity::{Proximity, TracerTree};
    let domain = Domain::periodic(SIDE);
    let path = stir::simd::SimdPath::detect();
    let mut g = c.benchmark_group("proximity");
    g.sample_size(10);
    for t in [100usize, 1_000, 10_000, 100_000, 1_000_000] {
        let case = SearchCase::new(t);
        g.throughput(Throughput::Elements(RUNS as u64));
        let mut pass = Proximity::new(domain, SIDE, t, path);
        g.bench_function(format!("pass_T={t}"), |b| {
            b.iter(|| {
                let mut n = 0;
                for (r, k) in case.rel.iter().zip(&case.dirs) {
                    let rel = [&r[0][..], &r[1][..], &r[2][..]];
                    n += pass.within(rel, k, RUN_LENGTH, R_NEAR * R_NEAR).len();
                }
                black_box(n)
            })
        });
        let mut tree = TracerTree::new(&case.lab[0], &case.lab[1], &case.lab[2], SIDE);
        let mut out = Vec::new();
        g.bench_function(format!("tree_T={t}"), |b| {
            b.iter(|| {
                let mut n = 0;
                for (x0, k) in case.starts.iter().zip(&case.dirs) {
                    tree.near_path(&domain, x0, k, RUN_LENGTH, R_NEAR, &mut out);
                    n += out.len();
                }
                black_box(n)
            })
        });
        if t <= 100_000 {
            let mut far = KernelPass::new(domain, t, R_NEAR);
            g.bench_function(format!("far_field_pass_T={t}"), |b| {
                b.iter(|| {
                    let mut n = 0;
                    for (r, k) in case.rel.iter().zip(&case.dirs) {
                        far.apply(&r[0], &r[1], &r[2], k, RUN_LENGTH);
                        n += far.excluded().len();
                    }
                    black_box(n)
                })
            });
        }
    }
    g.finish();
}

fn engine(c: &mut Criterion) {
    let mut g = c.benchmark_group("engine");
    g.sample_size(10);
    for (name, effects) in [
        ("far_field_only", "far_field = { exclusion = 5.0 }"),
        (
            "far_and_near_field",
            "far_field = {}\nnear_field = { radius = 5.0 }",
        ),
    ] {
        let text = format!(
            "version = 1\nname = \"bench\"\n[swimmer]\nbeta = 2.0\nrun = {{ law = \"fixed\", length = 40.0 }}\n\
             [domain]\nbc = \"periodic\"\nbox = 100.0\n[suspension]\nswimmers = 100\n[tracers]\ncount = 64\n\
             [effects]\n{effects}\n[measure.msd]\nduration = 1000.0\nrealizations = 1\ntimes = [500.0, 1000.0]\n"
        );
        let scene = stir::scene::parse_str(&text, "bench").unwrap();
        let plan = stir::engine::plan_from_scene(&scene, 1).unwrap();
        let observers = stir::measure::ObserverSet::from_scene(&scene);
        let events = EventLoop
            .simulate(&plan, 0, &observers)
            .counters
            .get("events");
        g.throughput(Throughput::Elements(events));
        g.bench_function(name, |b| {
            b.iter(|| black_box(EventLoop.simulate(&plan, 0, &observers)))
        });
    }
    g.finish();
}

criterion_group!(benches, near_field, proximity, engine);
criterion_main!(benches);
