//! Run-folding microbenchmarks: `run_effect` (fold + far-field kernel + closest approach) per
//! run, for each domain and a few ratios `λ/L`, and the O(1) end-position query.
//!
//! Each benchmark walks one batch of pre-generated `(p, k, s)` (fixed seed): `p` uniform in
//! the cube, `k` uniform on the sphere, `s` exponential with mean `λ`. Throughput is in runs.
//! `cargo bench --bench domain -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Vector3;
use rand::RngExt;
use std::hint::black_box;
use stir::domain::Domain;
use stir::kernel::far_field::run_displacement;
use stir::rng::{stream, Purpose};
use stir::run::run_effect;
use stir::swimmer::unit_vector;

const BATCH: usize = 4096;
const L: f64 = 1.0;

type Run = (Vector3<f64>, Vector3<f64>, f64);

fn batch(lambda: f64) -> Vec<Run> {
    let mut r = stream(7, Purpose::SelfCheck, 1234);
    (0..BATCH)
        .map(|_| {
            let p = Vector3::new(r.random::<f64>(), r.random::<f64>(), r.random::<f64>())
                .map(|u| (u - 0.5) * L);
            let k = unit_vector(&mut r);
            let s = -lambda * (1.0 - r.random::<f64>()).ln();
            (p, k, s)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("run_effect");
    g.throughput(Throughput::Elements(BATCH as u64));
    for lambda in [0.01, 1.0, 10.0] {
        let runs = batch(lambda * L);
        // Baseline: the far-field kernel alone, no domain logic or closest approach.
        g.bench_function(format!("kernel_only/lambda_{lambda}L"), |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for (p, k, s) in &runs {
                    acc += run_displacement(black_box(p), k, *s).x;
                }
                acc
            })
        });
        for dom in [
            Domain::unbounded(),
            Domain::periodic(L),
            Domain::antipodal(L),
        ] {
            let name = format!("{}/lambda_{lambda}L", dom.boundary().name());
            g.bench_function(name, |b| {
                b.iter(|| {
                    let mut acc = 0.0;
                    for (p, k, s) in &runs {
                        let e = run_effect(&dom, black_box(p), k, *s);
                        acc += e.delta.x + e.min_dist_sq;
                    }
                    acc
                })
            });
        }
    }
    g.finish();
    let mut g = c.benchmark_group("run_end");
    g.throughput(Throughput::Elements(BATCH as u64));
    let runs = batch(10.0 * L);
    for dom in [Domain::periodic(L), Domain::antipodal(L)] {
        // The fold alone (periodic: one pass, closest approach per piece; antipodal: O(1)).
        g.bench_function(
            format!("{}/min_dist/lambda_10L", dom.boundary().name()),
            |b| {
                b.iter(|| {
                    let mut acc = 0.0;
                    for (p, k, s) in &runs {
                        acc += dom.run_min_dist_sq(black_box(p), k, *s);
                    }
                    acc
                })
            },
        );
        g.bench_function(format!("{}/lambda_10L", dom.boundary().name()), |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for (p, k, s) in &runs {
                    acc += dom.run_end(black_box(p), k, *s).x;
                }
                acc
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
