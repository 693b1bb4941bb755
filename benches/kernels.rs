//! Kernel microbenchmarks: far-field run displacements and the squirmer closed form per second,
//! against a bare-arithmetic baseline over the same arrays.
//!
//! Every benchmark walks one batch of pre-generated `(p, k, s)` triples (fixed seed, geometry
//! as in the estimators: `|p|` log-uniform over three decades, `s/|p|` over six), and reports
//! throughput in elements (one element = one run).
//! `cargo bench --bench kernels -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Vector3;
use rand::RngExt;
use std::hint::black_box;
use stir::kernel::far_field::{a_k, run_displacement, run_displacement_batch_lengths};
use stir::kernel::squirmer::Squirmer;
use stir::rng::{stream, Purpose};
use stir::swimmer::{unit_vector, SwimmerParams};

const BATCH: usize = 4096;

struct Batch {
    p: Vec<Vector3<f64>>,
    k: Vec<Vector3<f64>>,
    s: Vec<f64>,
}

fn batch() -> Batch {
    let mut r = stream(2024, Purpose::SelfCheck, 99);
    let mut b = Batch {
        p: Vec::with_capacity(BATCH),
        k: Vec::with_capacity(BATCH),
        s: Vec::with_capacity(BATCH),
    };
    for _ in 0..BATCH {
        // |p| ∈ [2, 2000] (outside a unit squirmer), s/|p| ∈ [1e-3, 1e3]
        let pn = 2.0 * 10f64.powf(3.0 * r.random::<f64>());
        b.p.push(unit_vector(&mut r) * pn);
        b.k.push(unit_vector(&mut r));
        b.s.push(pn * 10f64.powf(6.0 * r.random::<f64>() - 3.0));
    }
    b
}

fn kernels(c: &mut Criterion) {
    let b = batch();
    let sq = Squirmer::new(&SwimmerParams {
        radius: 1.0,
        speed: 1.0,
        beta: 2.0,
    });
    let mut g = c.benchmark_group("kernels");
    g.throughput(Throughput::Elements(BATCH as u64));

    // Baseline: one fused pass of comparable memory traffic and a few flops per element
    // (p + s k and a dot product), no division or square root.
    g.bench_function("bare_arithmetic", |bench| {
        bench.iter(|| {
            let mut acc = Vector3::zeros();
            for i in 0..BATCH {
                let q = black_box(&b.p[i]) + black_box(&b.k[i]) * black_box(b.s[i]);
                acc += q * q.dot(&b.k[i]);
            }
            black_box(acc)
        })
    });

    g.bench_function("far_field_run_displacement", |bench| {
        bench.iter(|| {
            let mut acc = Vector3::zeros();
            for i in 0..BATCH {
                acc += run_displacement(black_box(&b.p[i]), black_box(&b.k[i]), black_box(b.s[i]));
            }
            black_box(acc)
        })
    });

    // The same runs through the vectorized batch kernel (per-lane lengths, one direction per
    // batch, so the batch's `k` is the first run's: the cost does not depend on `k`).
    let px: Vec<f64> = b.p.iter().map(|p| p.x).collect();
    let py: Vec<f64> = b.p.iter().map(|p| p.y).collect();
    let pz: Vec<f64> = b.p.iter().map(|p| p.z).collect();
    let (mut dx, mut dy, mut dz) = (vec![0.0; BATCH], vec![0.0; BATCH], vec![0.0; BATCH]);
    g.bench_function("far_field_run_displacement_batch", |bench| {
        bench.iter(|| {
            run_displacement_batch_lengths(
                black_box(&px),
                black_box(&py),
                black_box(&pz),
                black_box(&b.k[0]),
                black_box(&b.s),
                &mut dx,
                &mut dy,
                &mut dz,
            );
            black_box((&dx, &dy, &dz));
        })
    });

    // The naive (ill-conditioned for short runs) difference, for comparison of cost only.
    g.bench_function("far_field_naive_difference", |bench| {
        bench.iter(|| {
            let mut acc = Vector3::zeros();
            for i in 0..BATCH {
                let (p, k, s) = (black_box(&b.p[i]), black_box(&b.k[i]), black_box(b.s[i]));
                acc += a_k(&(p + k * s), k) - a_k(p, k);
            }
            black_box(acc)
        })
    });

    g.bench_function("squirmer_fixed_tracer_displacement", |bench| {
        bench.iter(|| {
            let mut acc = Vector3::zeros();
            for i in 0..BATCH {
                acc += sq.fixed_tracer_displacement(
                    black_box(&b.p[i]),
                    black_box(&b.k[i]),
                    black_box(b.s[i]),
                );
            }
            black_box(acc)
        })
    });

    g.bench_function("squirmer_velocity", |bench| {
        bench.iter(|| {
            let mut acc = Vector3::zeros();
            for i in 0..BATCH {
                acc += sq.velocity(black_box(&b.p[i]), black_box(&b.k[i]));
            }
            black_box(acc)
        })
    });
    g.finish();
}

criterion_group!(benches, kernels);
criterion_main!(benches);
