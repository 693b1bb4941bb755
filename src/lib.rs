//! # stir
//!
//! Tracer stirring by dilute suspensions of run-and-tumble dipole swimmers (spherical
//! squirmers), in open space and in confined boxes, after Pushkin & Yeomans, *Stirring by
//! swimmers in confined microenvironments*.
//!
//! Layers, bottom to top: a module uses only modules listed before it (`tests/layers.rs`
//! checks it).
//! - [`numfmt`]: numbers as text for files and people; [`rng`], [`stats`]: index-seeded random
//!   streams; tallies and estimates; [`interrupt`]: the SIGINT/SIGTERM flag; [`error`]: the
//!   class of every error (bad input, runtime, interrupted) and the exit code it sets.
//! - [`swimmer`]: parameters `(a, V, β)`, run-length laws and tumble laws.
//! - [`simd`]: the vector paths; [`kernel`]: far-field (stresslet) and squirmer velocity fields
//!   and their closed-form run displacements, and quadrature used to check them.
//! - [`domain`]: unbounded / periodic / antipodal cubes and run folding.
//! - [`run`]: one run's effect on one tracer in a domain (fold + kernel + closest approach),
//!   shared by every estimator and engine.
//! - [`grid`]: log-spaced grids; [`units`]: values with physical units and the swimmer units
//!   scenes are converted to.
//! - [`scene`]: TOML → validated [`scene::Scene`].
//! - [`model`]: the model every method shares, built from a scene.
//! - [`output`]: atomic CSV/SVG/TOML writers, output sets and plots.
//! - [`driver`]: units of work indexed by `u64` on a pool, with progress callbacks,
//!   interrupts, resumed units, shards, a journal of units and relative-error rounds;
//!   [`progress`]: its progress reports on standard error.
//! - [`tails`]: tail fits of displacement distributions.
//! - [`estimate`]: the time-free estimators (`D_rr`, sweeps, the split, the displacement
//!   distribution), on the driver.
//! - [`work`]: the work ledger: kinds of work, their weights, the shape of an engine run.
//! - [`measure`]: the engine's observers, their per-realization sums, statistics and files.
//! - [`world`]: what both time loops simulate: the plan, swimmers, tracers and pairs, and the
//!   interfaces of effects and time loops.
//! - [`effects`]: far field, near field, thermal noise, and their registry.
//! - [`timestep`]: the time-stepping loop; [`engine`]: the event loop, and the runs of
//!   realizations under either loop (on the driver).
//! - [`cost`]: the work a command will do, estimated before it starts, and its limits.
//! - [`ops`]: long runs: the journaled runs of every measure, `--resume`, shards and
//!   `stir merge`.
//! - [`study`]: the accuracy-versus-cost study of `stir cost` (every method at doubling
//!   budgets, the speed ratios at equal error).

pub mod cost;
pub mod domain;
pub mod driver;
pub mod effects;
pub mod engine;
pub mod error;
pub mod estimate;
pub mod grid;
pub mod interrupt;
pub mod kernel;
pub mod measure;
pub mod model;
pub mod numfmt;
pub mod ops;
pub mod output;
pub mod progress;
pub mod rng;
pub mod run;
pub mod scene;
pub mod simd;
pub mod stats;
pub mod study;
pub mod swimmer;
pub mod tails;
pub mod timestep;
pub mod units;
pub mod work;
pub mod world;

pub use error::{Classify, ErrorClass};

/// The class of `e` when it is one of the library's errors (`None` for any other error, such
/// as a bare `std::io::Error`). A caller holding a chain of causes (`anyhow::Error::chain`)
/// takes the class of the first cause that has one.
pub fn class_of(e: &(dyn std::error::Error + 'static)) -> Option<ErrorClass> {
    fn as_class<T: Classify + std::error::Error + 'static>(
        e: &(dyn std::error::Error + 'static),
    ) -> Option<ErrorClass> {
        e.downcast_ref::<T>().map(Classify::class)
    }
    let classes = [
        as_class::<error::Interrupted>,
        as_class::<scene::SceneError>,
        as_class::<units::UnitError>,
        as_class::<cost::CostError>,
        as_class::<output::OutputError>,
        as_class::<driver::PoolError>,
        as_class::<driver::journal::JournalError>,
        as_class::<estimate::drr::DrrError>,
        as_class::<estimate::pdf::PdfPredictError>,
        as_class::<tails::TailError>,
        as_class::<measure::pdf::MergeMismatch>,
        as_class::<engine::EngineError>,
        as_class::<ops::OpsError>,
        as_class::<ops::MergeError>,
        as_class::<study::StudyError>,
    ];
    classes.iter().find_map(|f| f(e))
}

#[cfg(test)]
mod tests {
    use super::{class_of, ErrorClass};
    use std::error::Error;
    use ErrorClass::{BadInput, Interrupted, Runtime};

    fn io() -> std::io::Error {
        std::io::Error::other("disk")
    }

    fn pool() -> driver::PoolError {
        let source = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .spawn_handler(|_| Err(io()))
            .build()
            .expect_err("a spawn handler that fails");
        driver::PoolError { threads: 1, source }
    }

    use super::*;

    fn journal_io() -> driver::journal::JournalError {
        driver::journal::JournalError::Io {
            path: "j".into(),
            what: "read",
            source: io(),
        }
    }

    fn journal_other() -> driver::journal::JournalError {
        driver::journal::JournalError::Mismatch {
            path: "j".into(),
            found: "a".into(),
            wanted: "b".into(),
        }
    }

    /// One error of each class of every library error type, and the class it reports.
    fn samples() -> Vec<(Box<dyn Error + 'static>, ErrorClass)> {
        use estimate::drr::DrrError;
        use estimate::pdf::PdfPredictError;
        vec![
            (Box::new(error::Interrupted("x".into())), Interrupted),
            (
                Box::new(scene::SceneError::Value {
                    file: "f".into(),
                    key: "k".into(),
                    value: "v".into(),
                    rule: "r".into(),
                }),
                BadInput,
            ),
            (
                Box::new(units::UnitError::Number {
                    example: "1um",
                    units: "um",
                }),
                BadInput,
            ),
            (
                Box::new(output::OutputError::Forbidden {
                    path: "/".into(),
                    what: "root",
                }),
                BadInput,
            ),
            (
                Box::new(output::OutputError::WouldReplace { path: "p".into() }),
                Runtime,
            ),
            (
                Box::new(cost::CostError::TooMuchWork {
                    file: "f".into(),
                    estimate: Box::default(),
                }),
                BadInput,
            ),
            (Box::new(pool()), Runtime),
            (Box::new(journal_io()), Runtime),
            (Box::new(journal_other()), BadInput),
            (Box::new(DrrError::InfiniteRuns), BadInput),
            (Box::new(DrrError::ThreadPool(pool())), Runtime),
            (Box::new(PdfPredictError::Antipodal), BadInput),
            (Box::new(PdfPredictError::ThreadPool(pool())), Runtime),
            (Box::new(PdfPredictError::Interrupted), Interrupted),
            (Box::new(tails::TailError::Empty), Runtime),
            (Box::new(measure::pdf::MergeMismatch), Runtime),
            (Box::new(engine::EngineError::Unbounded), BadInput),
            (
                Box::new(engine::EngineError::ThreadPool {
                    threads: 1,
                    source: pool().source,
                }),
                Runtime,
            ),
            (Box::new(ops::OpsError::Journal(journal_io())), Runtime),
            (Box::new(ops::OpsError::Journal(journal_other())), BadInput),
            (Box::new(ops::OpsError::Pool(pool())), Runtime),
            (
                Box::new(ops::OpsError::Pdf(PdfPredictError::Interrupted)),
                Interrupted,
            ),
            (
                Box::new(ops::OpsError::ShardRelError(driver::Shard { i: 1, n: 2 })),
                BadInput,
            ),
            (Box::new(ops::MergeError::Nothing), BadInput),
            (Box::new(ops::MergeError::Journal(journal_io())), Runtime),
            (Box::new(ops::MergeError::Pool(pool())), Runtime),
            (
                Box::new(study::StudyError::TimeStep {
                    dt: 0.0,
                    duration: 1.0,
                }),
                BadInput,
            ),
            (Box::new(study::StudyError::NoFit("f".into())), Runtime),
            (
                Box::new(study::StudyError::Engine(engine::EngineError::Unbounded)),
                BadInput,
            ),
            (
                Box::new(study::StudyError::Interrupted(error::Interrupted(
                    "i".into(),
                ))),
                Interrupted,
            ),
        ]
    }

    #[test]
    fn every_library_error_reports_its_class() {
        for (e, want) in samples() {
            assert_eq!(class_of(e.as_ref()), Some(want), "{e}");
        }
        assert_eq!(class_of(&io()), None);
        assert_eq!(BadInput.exit_code(), 2);
        assert_eq!(Runtime.exit_code(), 1);
        assert_eq!(Interrupted.exit_code(), interrupt::EXIT_INTERRUPTED);
    }
}
