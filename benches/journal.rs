//! The journal's cost against the work it records, on the quickstart scene
//! (`scenarios/quickstart.toml`: 200 swimmers, 100 tracers, 30 output times, one effect):
//!
//! - `journal/append_quickstart_record`: one realization's `RealizationSums` appended to a
//!   journal (JSON serialization, frame, check, one `write`), as the engine does after each
//!   realization;
//! - `journal/read_quickstart_16`: reading back a journal of the scene's 16 realizations;
//! - `journal/quickstart_realization`: one realization of the scene (what a record costs
//!   against), on one thread.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use stir::engine::{plan_from_scene, EventLoop, RealizationSums};
use stir::measure::ObserverSet;
use stir::ops::journal::{self, Entry, JournalWriter, JOURNAL_FILE};
use stir::ops::{header, JournalOptions};
use stir::world::TimeLoop;

fn quickstart() -> stir::scene::Scene {
    let text = include_str!("../scenarios/quickstart.toml");
    stir::scene::parse_str(text, "quickstart").unwrap()
}

fn bench(c: &mut Criterion) {
    let scene = quickstart();
    let plan = plan_from_scene(&scene, 1).unwrap();
    let observers = ObserverSet::from_scene(&scene);
    let sums = EventLoop.simulate(&plan, 0, &observers);
    let opts = JournalOptions {
        seed: 1,
        ..Default::default()
    };
    let head = header(&scene, &opts).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join(JOURNAL_FILE);
    let mut g = c.benchmark_group("journal");
    {
        let mut w = JournalWriter::create(&path, &head).unwrap();
        g.bench_function("append_quickstart_record", |b| {
            b.iter(|| {
                w.append(black_box(&Entry {
                    index: 0,
                    seconds: 0.05,
                    sums: &sums,
                }))
                .unwrap()
            })
        });
    }
    let mut w = JournalWriter::create(&path, &head).unwrap();
    for r in 0..16 {
        let mut s = sums.clone();
        s.index = r;
        w.append(&Entry {
            index: r,
            seconds: 0.05,
            sums: &s,
        })
        .unwrap();
    }
    drop(w);
    g.bench_function("read_quickstart_16", |b| {
        b.iter(|| journal::read::<RealizationSums>(black_box(&path)).unwrap())
    });
    g.sample_size(10);
    g.bench_function("quickstart_realization", |b| {
        b.iter(|| EventLoop.simulate(black_box(&plan), 1, &observers))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
