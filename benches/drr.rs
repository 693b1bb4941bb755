//! Throughput of the fast D_rr estimator: sampled runs per second (all cores), for open space
//! and for periodic and antipodal boxes at λ/L ≤ 1.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use stir::domain::Domain;
use stir::driver::Exec;
use stir::estimate::drr::{estimate_drr, DrrConfig};
use stir::model::Model;
use stir::scene::{ChainLength, DrrStop};
use stir::swimmer::{RunLaw, SwimmerParams, TumbleLaw};

fn config(domain: Domain, lambda: f64, lags: u32) -> DrrConfig {
    let model = Model {
        swimmer: SwimmerParams {
            radius: 1.0,
            speed: 1.0,
            beta: 2.0,
        },
        run_law: RunLaw::Fixed(lambda),
        tumble: TumbleLaw::Uniform,
        domain,
        density: 1e-6,
        exclusion: 1.0,
    };
    let exec = Exec {
        seed: 1,
        threads: 0,
    };
    DrrConfig::new(
        model,
        DrrStop::Samples(1 << 20),
        ChainLength::Lags(lags),
        exec,
    )
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("drr_runs");
    g.sample_size(10);
    let cases = [
        (
            "unbounded_l100_chain0",
            config(Domain::unbounded(), 100.0, 0),
        ),
        (
            "periodic_L500_x0.1_chain4",
            config(Domain::periodic(500.0), 50.0, 4),
        ),
        (
            "periodic_L500_x1_chain4",
            config(Domain::periodic(500.0), 500.0, 4),
        ),
        (
            "antipodal_L500_x1_chain4",
            config(Domain::antipodal(500.0), 500.0, 4),
        ),
        (
            "periodic_L500_x1_chain16",
            config(Domain::periodic(500.0), 500.0, 16),
        ),
        (
            "antipodal_L500_x1_chain16",
            config(Domain::antipodal(500.0), 500.0, 16),
        ),
    ];
    for (name, cfg) in cases {
        let runs = (1u64 << 20) * stir::estimate::drr::chain_runs(cfg.lags()) as u64;
        g.throughput(Throughput::Elements(runs));
        g.bench_function(name, |b| {
            b.iter(|| black_box(estimate_drr(black_box(&cfg)).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
