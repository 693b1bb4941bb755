//! The split's capture sampling (`stir::kernel::near_field::capture`,
//! `stir::estimate::split_capture`): draws, inverse runs and the cost per chain.
//!
//! `cargo bench --bench capture -- --warm-up-time 1 --measurement-time 5`
//!
//! - `draw/closed_region`, `draw/shell`: uniform draws in the closed region and the separatrix
//!   shell (`h = 0.1`) of a `β = 2` squirmer, random directions; throughput in draws.
//! - `inverse_run_100a`: `start_for_end` of runs of `100 a` ending at 256 points drawn in the
//!   closed region (rides, inverted by time reversal); throughput in runs.
//! - `split_chain/*`: whole chains of `stir split` (8 lags, 16 runs) at `β = 2`, `λ = 100 a`,
//!   `R_near = 5 a`, one thread, with capture weights 0 (the natural-rate estimator), 0.3 and
//!   0.7; throughput in chains. Each also computes `D_entr` once (`split_chain/d_entr`
//!   alone), so the cost per chain is `(t − t_entr)/2048`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use stir::domain::Domain;
use stir::driver::Exec;
use stir::estimate::split::{
    entrainment, estimate_split, CaptureChoice, CaptureWeights, EntrainmentSettings, SplitConfig,
};
use stir::kernel::near_field::{start_for_end, ClosedRegion, SeparatrixShell, DEFAULT_TOLERANCE};
use stir::kernel::squirmer::Squirmer;
use stir::model::Model;
use stir::rng::{stream, Purpose};
use stir::scene::{ChainLength, DrrStop};
use stir::swimmer::{unit_vector, RunLaw, SwimmerParams, TumbleLaw};

const DRAWS: usize = 1024;
const CHAINS: u64 = 2048;

fn params(beta: f64) -> SwimmerParams {
    SwimmerParams {
        radius: 1.0,
        speed: 1.0,
        beta,
    }
}

fn draws(c: &mut Criterion) {
    let sq = Squirmer::new(&params(2.0));
    let region = ClosedRegion::new(&sq).expect("β = 2 has a closed region");
    let shell = SeparatrixShell::new(&sq, 0.1).expect("a shell");
    let mut g = c.benchmark_group("capture");
    g.throughput(Throughput::Elements(DRAWS as u64));
    g.bench_function("draw/closed_region", |b| {
        let mut r = stream(1, Purpose::SelfCheck, 0);
        b.iter(|| {
            for _ in 0..DRAWS {
                let k = unit_vector(&mut r);
                black_box(region.sample(&k, &mut r));
            }
        })
    });
    g.bench_function("draw/shell", |b| {
        let mut r = stream(1, Purpose::SelfCheck, 1);
        b.iter(|| {
            for _ in 0..DRAWS {
                let k = unit_vector(&mut r);
                black_box(shell.sample(&k, &mut r));
            }
        })
    });
    let mut r = stream(1, Purpose::SelfCheck, 2);
    let ends: Vec<_> = (0..256)
        .map(|_| {
            let k = unit_vector(&mut r);
            (region.sample(&k, &mut r), k)
        })
        .collect();
    g.throughput(Throughput::Elements(ends.len() as u64));
    g.bench_function("inverse_run_100a", |b| {
        b.iter(|| {
            for (end, k) in &ends {
                black_box(start_for_end(&sq, end, k, 100.0, DEFAULT_TOLERANCE));
            }
        })
    });
    g.finish();
}

fn config(capture: f64) -> SplitConfig {
    SplitConfig {
        model: Model {
            swimmer: params(2.0),
            run_law: RunLaw::Fixed(100.0),
            tumble: TumbleLaw::Uniform,
            domain: Domain::unbounded(),
            density: 1e-6,
            exclusion: 0.0,
        },
        stop: DrrStop::Samples(CHAINS),
        chain: ChainLength::Auto,
        exec: Exec {
            seed: 3,
            threads: 1,
        },
        near_radius: 5.0,
        tolerance: DEFAULT_TOLERANCE,
        entrainment: EntrainmentSettings::default_for(1.0),
        capture: CaptureChoice::Weights(CaptureWeights {
            capture,
            shell: 0.0,
            shell_width: 0.1,
        }),
    }
}

fn split_chain(c: &mut Criterion) {
    let mut g = c.benchmark_group("capture/split_chain");
    g.sample_size(10);
    g.throughput(Throughput::Elements(CHAINS));
    for w in [0.0, 0.3, 0.7] {
        let cfg = config(w);
        g.bench_function(format!("w={w}"), |b| {
            b.iter(|| black_box(estimate_split(&cfg).expect("the split runs")))
        });
    }
    let sq = Squirmer::new(&params(2.0));
    let e = EntrainmentSettings::default_for(1.0);
    g.bench_function("d_entr", |b| {
        b.iter(|| black_box(entrainment(&sq, e, DEFAULT_TOLERANCE)))
    });
    g.finish();
}

criterion_group!(benches, draws, split_chain);
criterion_main!(benches);
