//! Event-engine throughput: tracer–run far-field evaluations per second.
//!
//! - `event_loop/periodic_λL=0.2`: one realization dominated by the per-event tracer loop
//!   (1024 tracers, 64 swimmers, λ/L = 0.2, ε = a, two output times), one thread.
//! - `realization/...`: a small whole realization with 16 output times, periodic and antipodal.
//! - `two_threads/periodic_λL=0.05`, `…=0.2`: the throughput scene of the README (16
//!   realizations of 128 swimmers × 256 tracers, L = 100) on a 2-thread pool (the issue's
//!   target: ≥ 2×10⁸ evaluations/s on 2 cores at λ/L ≤ 0.2).
//! - `kernel_alone`: `far_field::run_displacement` (scalar) and `run_displacement_batch` (SoA,
//!   vectorized) over the same 4096 stored positions, one run `(k, s = 20)`, for scale.
//!
//! `Throughput::Elements` is the engine's own `pair_evaluations` counter, so the reported
//! elements/s are evaluations/s.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Vector3;
use rand::RngExt;
use stir::domain::Domain;
use stir::engine::state::{simulate, Plan};
use stir::engine::{plan_from_scene, run_msd};
use stir::scene::{
    Effects, FarField, Measures, MsdMeasure, RunSettings, Scene, Suspension, SuspensionKey,
};
use stir::swimmer::{RunLaw, SwimmerParams, TumbleLaw};

fn scene(domain: Domain, n: u64, t: u64, lambda: f64, duration: f64, m: usize, r: u64) -> Scene {
    let side = domain.side().unwrap();
    Scene {
        name: "bench".into(),
        swimmer: SwimmerParams {
            radius: 1.0,
            speed: 1.0,
            beta: 2.0,
        },
        run_law: RunLaw::Fixed(lambda),
        tumble: TumbleLaw::Uniform,
        domain,
        suspension: Suspension {
            density: n as f64 / side.powi(3),
            swimmers: Some(n),
            given: SuspensionKey::Swimmers,
        },
        tracers: t,
        effects: Effects {
            far_field: Some(FarField { exclusion: 1.0 }),
            thermal: None,
        },
        measures: Measures {
            drr: None,
            scan: None,
            msd: Some(MsdMeasure {
                duration,
                realizations: r,
                times: (1..=m).map(|i| duration * i as f64 / m as f64).collect(),
                fit: None,
            }),
        },
        settings: RunSettings {
            seed: 1,
            threads: 1,
        },
    }
}

fn bench_plan(c: &mut Criterion, group: &str, name: &str, plan: &Plan) {
    let evals = simulate(plan, 0).counters.pair_evaluations;
    let mut g = c.benchmark_group(group);
    g.sample_size(10);
    g.throughput(Throughput::Elements(evals));
    g.bench_function(name, |b| b.iter(|| black_box(simulate(black_box(plan), 0))));
    g.finish();
}

fn engine(c: &mut Criterion) {
    // λ/L = 0.2, L = 100: runs of 20, 64 swimmers × 1024 tracers, 10 runs per swimmer.
    let loop_scene = scene(Domain::periodic(100.0), 64, 1024, 20.0, 200.0, 2, 4);
    let plan = plan_from_scene(&loop_scene, 1).unwrap();
    bench_plan(c, "event_loop", "periodic_λL=0.2", &plan);

    for (label, domain) in [
        ("periodic_λL=0.05", Domain::periodic(100.0)),
        ("antipodal_λL=0.05", Domain::antipodal(100.0)),
    ] {
        let s = scene(domain, 128, 256, 5.0, 100.0, 16, 1);
        let plan = plan_from_scene(&s, 1).unwrap();
        bench_plan(c, "realization", label, &plan);
    }

    // The README's throughput scene (`scenarios/throughput_periodic.toml`): 16 realizations of
    // 128 swimmers × 256 tracers (the pairs of one realization fit in L2), two output times,
    // at λ/L = 0.05 and 0.2, on a 2-thread pool.
    let mut g = c.benchmark_group("two_threads");
    g.sample_size(10);
    for (label, s) in [
        (
            "periodic_λL=0.05",
            scene(Domain::periodic(100.0), 128, 256, 5.0, 2000.0, 2, 16),
        ),
        (
            "periodic_λL=0.2",
            scene(Domain::periodic(100.0), 128, 256, 20.0, 2000.0, 2, 16),
        ),
    ] {
        let evals = run_msd(&s, 1, 2, true).unwrap().counters.pair_evaluations;
        g.throughput(Throughput::Elements(evals));
        g.bench_function(label, |b| {
            b.iter(|| black_box(run_msd(black_box(&s), 1, 2, true).unwrap()))
        });
    }
    g.finish();

    let mut rng = stir::rng::stream(1, stir::rng::Purpose::SelfCheck, 0);
    let ps: Vec<Vector3<f64>> = (0..4096)
        .map(|_| Vector3::new(rng.random(), rng.random(), rng.random()) * 100.0)
        .map(|p: Vector3<f64>| p.add_scalar(-50.0))
        .collect();
    let k = stir::swimmer::unit_vector(&mut rng);
    let mut g = c.benchmark_group("kernel_alone");
    g.throughput(Throughput::Elements(ps.len() as u64));
    g.bench_function("run_displacement_s=20", |b| {
        b.iter(|| {
            let mut acc = Vector3::zeros();
            for p in &ps {
                acc += stir::kernel::far_field::run_displacement(black_box(p), &k, 20.0);
            }
            acc
        })
    });
    let (px, py, pz): (Vec<f64>, Vec<f64>, Vec<f64>) = (
        ps.iter().map(|p| p.x).collect(),
        ps.iter().map(|p| p.y).collect(),
        ps.iter().map(|p| p.z).collect(),
    );
    let (mut dx, mut dy, mut dz) = (
        vec![0.0; ps.len()],
        vec![0.0; ps.len()],
        vec![0.0; ps.len()],
    );
    g.bench_function("run_displacement_batch_s=20", |b| {
        b.iter(|| {
            stir::kernel::far_field::run_displacement_batch(
                black_box(&px),
                black_box(&py),
                black_box(&pz),
                &k,
                20.0,
                &mut dx,
                &mut dy,
                &mut dz,
            );
            black_box((&dx, &dy, &dz));
        })
    });
    g.finish();
}

criterion_group!(benches, engine);
criterion_main!(benches);
