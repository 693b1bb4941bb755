//! Event-engine throughput: tracer–run far-field evaluations per second.
//!
//! - `event_loop/periodic_λL=0.2`: one realization dominated by the per-event tracer loop
//!   (1024 tracers, 64 swimmers, λ/L = 0.2, ε = a, two output times), one thread.
//! - `realization/...`: a small whole realization with 16 output times, periodic and antipodal.
//! - `two_threads/periodic_λL=0.05`, `…=0.2`: the throughput scene of the README (16
//!   realizations of 128 swimmers × 256 tracers, L = 100) on a 2-thread pool (the issue's
//!   target: ≥ 2×10⁸ evaluations/s on 2 cores at λ/L ≤ 0.2).
//! - `periodic_kernel/…`: the engine's per-event far-field pass alone ([`KernelPass`]: kernel,
//!   periodic folds, exclusion) on one thread and on two, at λ/L = 0.05 and 0.2.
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
use stir::engine::{plan_from_scene, run_msd};
use stir::engine::{EventLoop, KernelPass};
use stir::measure::ObserverSet;
use stir::scene::{
    Effects, FarField, Measures, MsdMeasure, RunSettings, Scene, Suspension, SuspensionKey,
};
use stir::swimmer::{RunLaw, SwimmerParams, TumbleLaw};
use stir::world::TimeLoop;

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
        motion: stir::scene::TracerMotion::Advected,
        effects: Effects {
            far_field: Some(FarField { exclusion: 1.0 }),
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
                times: (1..=m).map(|i| duration * i as f64 / m as f64).collect(),
                fit: None,
                method: stir::scene::MsdMethod::Events,
            }),
        },
        settings: RunSettings {
            seed: 1,
            threads: 1,
        },
        units: None,
    }
}

fn bench_plan(c: &mut Criterion, group: &str, name: &str, scene: &Scene) {
    let plan = &plan_from_scene(scene, 1).unwrap();
    let observers = ObserverSet::from_scene(scene);
    let evals = EventLoop
        .simulate(plan, 0, &observers)
        .counters
        .get("pair_evaluations");
    let mut g = c.benchmark_group(group);
    g.sample_size(10);
    g.throughput(Throughput::Elements(evals));
    g.bench_function(name, |b| {
        b.iter(|| black_box(EventLoop.simulate(black_box(plan), 0, &observers)))
    });
    g.finish();
}

fn engine(c: &mut Criterion) {
    // λ/L = 0.2, L = 100: runs of 20, 64 swimmers × 1024 tracers, 10 runs per swimmer.
    let loop_scene = scene(Domain::periodic(100.0), 64, 1024, 20.0, 200.0, 2, 4);
    bench_plan(c, "event_loop", "periodic_λL=0.2", &loop_scene);

    for (label, domain) in [
        ("periodic_λL=0.05", Domain::periodic(100.0)),
        ("antipodal_λL=0.05", Domain::antipodal(100.0)),
    ] {
        let s = scene(domain, 128, 256, 5.0, 100.0, 16, 1);
        bench_plan(c, "realization", label, &s);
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
        let evals = run_msd(&s, 1, 2, true)
            .unwrap()
            .counters
            .get("pair_evaluations");
        g.throughput(Throughput::Elements(evals));
        g.bench_function(label, |b| {
            b.iter(|| black_box(run_msd(black_box(&s), 1, 2, true).unwrap()))
        });
    }
    g.finish();

    periodic_kernel(c);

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

/// One thread's share of the periodic-kernel bench: `RUNS` runs (one per swimmer, random
/// directions) over `TRACERS` tracers, pairs uniform in the cube as the engine's minimum-image
/// pairs are, and the engine's own per-event pass ([`KernelPass`]) to apply them.
///
/// Aligned to 128 bytes so that two threads' blocks never share a cache line: the pass writes
/// its scratch vectors' lengths at every run, and a shared line would bounce between the cores
/// (it did, halving the 2-thread figure at λ/L = 0.2; the engine's blocks live on their own
/// threads' stacks).
#[repr(align(128))]
struct KernelBlock {
    pass: KernelPass,
    rel: [Vec<f64>; 3],
    k: Vec<Vector3<f64>>,
    s: f64,
}

/// Swimmers and tracers per block: the throughput scene's realization (its pairs, 786 KB,
/// stay in L2 as an engine thread's do).
const RUNS: usize = 128;
const TRACERS: usize = 256;
/// Passes over its block per thread and iteration of the 2-thread bench: 128, so that one
/// iteration is about 40 ms of work, as an engine thread spends its realization's time on one
/// thread. With 8 (2.6 ms) the fork and join of each iteration cost 5–20% on this VM (waking a
/// parked worker's vCPU is slow): the figure read 1.5–2.1e8/s where two free-running threads
/// made 2.2e8/s.
const REPS: usize = 128;

impl KernelBlock {
    fn new(side: f64, s: f64, seed: u64) -> KernelBlock {
        let mut rng = stir::rng::stream(seed, stir::rng::Purpose::SelfCheck, 1);
        let mut rel = [Vec::new(), Vec::new(), Vec::new()];
        for v in rel.iter_mut() {
            *v = (0..RUNS * TRACERS)
                .map(|_| (rng.random::<f64>() - 0.5) * side)
                .collect();
        }
        let k = (0..RUNS)
            .map(|_| stir::swimmer::unit_vector(&mut rng))
            .collect();
        KernelBlock {
            pass: KernelPass::new(Domain::periodic(side), TRACERS, 1.0),
            rel,
            k,
            s,
        }
    }

    /// Every run once; returns a checksum so nothing is optimized away.
    fn run(&mut self) -> f64 {
        let mut acc = 0.0;
        for (j, k) in self.k.iter().enumerate() {
            let r = j * TRACERS..(j + 1) * TRACERS;
            self.pass.apply(
                &self.rel[0][r.clone()],
                &self.rel[1][r.clone()],
                &self.rel[2][r],
                k,
                self.s,
            );
            acc += self.pass.displacements()[0][j % TRACERS];
        }
        acc
    }
}

/// `periodic_kernel/…`: the engine's far-field pass of an event ([`KernelPass`], the function
/// every event calls: batch kernel, classification, periodic folds, exclusion) on its own, in
/// a periodic box L = 100 with ε = a, at λ/L = 0.05 and 0.2, on one thread and on a 2-thread
/// pool (one block per thread, `rayon::join`, `REPS` passes each). Compare with `kernels/bare_arithmetic`.
fn periodic_kernel(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let mut g = c.benchmark_group("periodic_kernel");
    // 20 samples: a 2-thread iteration is about 40 ms.
    g.sample_size(20);
    for lambda in [5.0, 20.0] {
        let ratio = lambda / 100.0;
        let mut one = KernelBlock::new(100.0, lambda, 1);
        g.throughput(Throughput::Elements((RUNS * TRACERS) as u64));
        g.bench_function(format!("one_thread_λL={ratio}"), |b| {
            b.iter(|| black_box(one.run()))
        });
        let (mut a, mut bb) = (
            KernelBlock::new(100.0, lambda, 2),
            KernelBlock::new(100.0, lambda, 3),
        );
        // Each thread repeats its block, as an engine thread runs event after event on its
        // realization's pairs, so that the fork and join cost nothing in comparison (`REPS`).
        let reps = |blk: &mut KernelBlock| (0..REPS).map(|_| blk.run()).sum::<f64>();
        g.throughput(Throughput::Elements((2 * REPS * RUNS * TRACERS) as u64));
        g.bench_function(format!("two_threads_λL={ratio}"), |b| {
            b.iter(|| black_box(pool.install(|| rayon::join(|| reps(&mut a), || reps(&mut bb)))))
        });
    }
    g.finish();
}

criterion_group!(benches, engine);
criterion_main!(benches);
