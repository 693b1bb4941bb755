//! Time stepping's pair loop against the event engine's kernel, per pair evaluation, on one
//! thread, over the same pairs (128 swimmers × 256 tracers uniform in a periodic box L = 100:
//! the pairs of the README's throughput realization, which stay in L2):
//!
//! - `pair_loop/timestep_stage`: one stage of time stepping ([`stresslet_stage`]): every
//!   swimmer's stresslet velocity at every tracer, minimum image included (one pair evaluation
//!   = one lane);
//! - `pair_loop/event_pass_λL=0.2`: the event engine's per-event far-field pass
//!   ([`KernelPass`], the function every run end calls: closed form, classification, periodic
//!   folds, exclusion), one run of length 20 per swimmer over the same tracers (as
//!   `engine/periodic_kernel/one_thread_λL=0.2`);
//! - `realization/timestep_dt=0.1`: a whole time-stepping realization (the far field, L = 100,
//!   128 swimmers, 256 tracers, λ = 20, duration 20, dt = 0.1), elements = its
//!   `pair_evaluations` counter, for the loop's overheads (steps, classification, updates).
//!
//! The target: the time-stepping pair loop within 2× of the event engine's kernel
//! throughput per pair evaluation.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Vector3;
use rand::RngExt;
use stir::domain::Domain;
use stir::effects::far_field::stresslet_stage;
use stir::engine::{plan_from_scene, KernelPass};
use stir::measure::ObserverSet;
use stir::timestep::Timestep;
use stir::world::{soa, TimeLoop};

const SWIMMERS: usize = 128;
const TRACERS: usize = 256;
const SIDE: f64 = 100.0;

fn pair_loop(c: &mut Criterion) {
    let mut rng = stir::rng::stream(1, stir::rng::Purpose::SelfCheck, 7);
    let mut point = || {
        Vector3::new(
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
        ) * SIDE
    };
    let xs: Vec<Vector3<f64>> = (0..SWIMMERS).map(|_| point()).collect();
    let ys: Vec<Vector3<f64>> = (0..TRACERS).map(|_| point()).collect();
    let mut rng = stir::rng::stream(1, stir::rng::Purpose::SelfCheck, 8);
    let ks: Vec<Vector3<f64>> = (0..SWIMMERS)
        .map(|_| stir::swimmer::unit_vector(&mut rng))
        .collect();
    let pos = [
        ys.iter().map(|y| y.x).collect::<Vec<_>>(),
        ys.iter().map(|y| y.y).collect(),
        ys.iter().map(|y| y.z).collect(),
    ];
    let mut out = soa(TRACERS);
    // The event engine's pairs: the minimum images of the same swimmer–tracer differences.
    let cube = stir::domain::Cube::new(SIDE);
    let mut rel = [Vec::new(), Vec::new(), Vec::new()];
    for x in &xs {
        for y in &ys {
            let p = cube.near3(&(x - y));
            for a in 0..3 {
                rel[a].push(p[a]);
            }
        }
    }
    let mut pass = KernelPass::new(Domain::periodic(SIDE), TRACERS, 1.0);

    let mut g = c.benchmark_group("pair_loop");
    g.sample_size(20);
    g.throughput(Throughput::Elements((SWIMMERS * TRACERS) as u64));
    g.bench_function("timestep_stage", |b| {
        b.iter(|| {
            black_box(stresslet_stage(
                SIDE,
                1.0,
                &xs,
                &ks,
                black_box(&pos),
                &mut out,
            ));
            black_box(out[0][0])
        })
    });
    g.bench_function("event_pass_λL=0.2", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for (j, k) in ks.iter().enumerate() {
                let r = j * TRACERS..(j + 1) * TRACERS;
                pass.apply(
                    black_box(&rel[0][r.clone()]),
                    &rel[1][r.clone()],
                    &rel[2][r],
                    k,
                    20.0,
                );
                acc += pass.displacements()[0][j % TRACERS];
            }
            black_box(acc)
        })
    });
    g.finish();

    let text = "version = 1\nname = \"bench\"\n[swimmer]\nbeta = 2.0\n\
        run = { law = \"fixed\", length = 20.0 }\n[domain]\nbc = \"periodic\"\nbox = 100.0\n\
        [suspension]\nswimmers = 128\n[tracers]\ncount = 256\n[effects]\n\
        far_field = { exclusion = 1.0 }\n[measure.msd]\nduration = 20.0\ntimes = [10.0, 20.0]\n";
    let scene = stir::scene::parse_str(text, "bench.toml").unwrap();
    let plan = plan_from_scene(&scene, 1).unwrap();
    let observers = ObserverSet::from_scene(&scene);
    let stepping = Timestep { dt: 0.1 };
    let evals = stepping
        .simulate(&plan, 0, &observers)
        .counters
        .get("pair_evaluations");
    let mut g = c.benchmark_group("realization");
    g.sample_size(10);
    g.throughput(Throughput::Elements(evals));
    g.bench_function("timestep_dt=0.1", |b| {
        b.iter(|| black_box(stepping.simulate(black_box(&plan), 0, &observers)))
    });
    g.finish();
}

criterion_group!(benches, pair_loop);
criterion_main!(benches);
