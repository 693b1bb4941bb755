//! What `[measure.pdf]` adds to the event engine: one realization with 30 output times, with
//! the histogram observer at all 30 times and without it, on one thread.
//!
//! - `pdf_observer/dense_*`: 128 swimmers × 256 tracers in a periodic box L = 100, λ = 5
//!   (the engine bench's `realization` scene, 30 times instead of 16);
//! - `pdf_observer/dilute_*`: the far-field tail scene of `tests/pdf.rs` scaled down
//!   (27 swimmers × 10 000 tracers, L = 2000, λ = 1000, ε = 0.1), where tracers far outnumber
//!   swimmers and the per-tracer observer cost weighs most.
//!
//! The target: the observer adds at most 10 % to the engine's wall time. On a shared
//! machine the criterion intervals of the two variants overlap, so the bench also prints an
//! interleaved comparison: the two plans run alternately `ROUNDS` times and the fastest run
//! of each is kept (the minimum is the run least disturbed by other load).

use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use stir::engine::{plan_from_scene, EventLoop, Plan};
use stir::measure::ObserverSet;
use stir::scene::{parse_str, Scene};
use stir::world::TimeLoop;

fn scene(body: &str, pdf: bool) -> Scene {
    let times = "{ log = [1.0, 100.0, 30] }";
    let pdf = if pdf {
        format!("[measure.pdf]\ntimes = {times}\n")
    } else {
        String::new()
    };
    let text = format!(
        "version = 1\nname = \"bench\"\n[swimmer]\nradius = 1.0\nspeed = 1.0\nbeta = 2.0\n\
         tumble = {{ law = \"uniform\" }}\n{body}\n[measure.msd]\nduration = 100.0\n\
         realizations = 1\ntimes = {times}\n{pdf}[run]\nthreads = 1\n"
    );
    parse_str(&text, "benches/pdf.rs").expect("bench scene")
}

/// The plan and observers of `s`.
fn setup(s: &Scene) -> (Plan, ObserverSet) {
    (
        plan_from_scene(s, 1).expect("plan"),
        ObserverSet::from_scene(s),
    )
}

/// Alternating runs of the two plans.
const ROUNDS: usize = 15;

/// The fastest of [`ROUNDS`] alternating runs of `without` and `with` (s).
fn interleaved(without: &(Plan, ObserverSet), with: &(Plan, ObserverSet)) -> (f64, f64) {
    let (mut a, mut b) = (f64::MAX, f64::MAX);
    for _ in 0..ROUNDS {
        let t = Instant::now();
        black_box(EventLoop.simulate(black_box(&without.0), 0, &without.1));
        a = a.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        black_box(EventLoop.simulate(black_box(&with.0), 0, &with.1));
        b = b.min(t.elapsed().as_secs_f64());
    }
    (a, b)
}

fn bench(c: &mut Criterion) {
    let dense =
        "run = { law = \"fixed\", length = 5.0 }\n[domain]\nbc = \"periodic\"\nbox = 100.0\n\
                 [suspension]\nswimmers = 128\n[tracers]\ncount = 256\n[effects]\nfar_field = {}\n";
    let dilute = "run = { law = \"fixed\", length = 1000.0 }\n[domain]\nbc = \"periodic\"\n\
                  box = 2000.0\n[suspension]\nswimmers = 27\n[tracers]\ncount = 10000\n\
                  [effects]\nfar_field = { exclusion = 0.1 }\n";
    for (name, body) in [("dense", dense), ("dilute", dilute)] {
        let without = setup(&scene(body, false));
        let with = setup(&scene(body, true));
        let (a, b) = interleaved(&without, &with);
        println!(
            "pdf_observer/{name}: fastest of {ROUNDS} interleaved runs: without {:.2} ms, with {:.2} ms, observer +{:.1} %",
            a * 1e3,
            b * 1e3,
            100.0 * (b / a - 1.0)
        );
    }
    let mut g = c.benchmark_group("pdf_observer");
    g.sample_size(10);
    for (name, body) in [("dense", dense), ("dilute", dilute)] {
        for (label, pdf) in [("without", false), ("with", true)] {
            let (plan, observers) = setup(&scene(body, pdf));
            assert_eq!(observers.names().contains(&"pdf"), pdf);
            g.bench_function(format!("{name}_{label}"), |b| {
                b.iter(|| black_box(EventLoop.simulate(black_box(&plan), 0, &observers)))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
