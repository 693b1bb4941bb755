//! The commands of the `stir` binary, and how their errors reach the user.

pub mod cost;
pub mod drr;
pub mod flags;
pub mod merge;
pub mod pass;
pub mod pdf;
pub mod run;
pub mod selfcheck;
pub mod split;

use std::process::ExitCode;

use stir::engine::EngineError;
use stir::estimate::drr::DrrError;
use stir::estimate::pdf::PdfPredictError;
use stir::output::OutputError;
use stir::scene::SceneError;

/// `stir --version`: the version and the vector path this CPU runs.
pub fn version() -> &'static str {
    static V: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    V.get_or_init(|| {
        format!(
            "{} (vector path: {})",
            env!("CARGO_PKG_VERSION"),
            stir::simd::SimdPath::detect().name()
        )
    })
}

/// Estimated wall time (s, reference machine) from which a command says, before it starts,
/// how much work it expects.
pub const ANNOUNCE_SECONDS: f64 = 10.0;

/// Check `estimate` against the cost limits unless `force`. `file` names the scene (or
/// `command line`).
pub fn gate(estimate: &stir::cost::WorkEstimate, force: bool, file: &str) -> anyhow::Result<()> {
    // Boxed by anyhow: the error carries the whole estimate.
    Ok(stir::cost::check(estimate, force, file)?)
}

/// For long work and unless `quiet`, say on standard error what is coming (once the output
/// folder is secured, just before the work starts): the estimate, which is for the reference
/// machine's 2 cores, and the worker threads this run uses (`threads`, 0 = all cores).
pub fn announce(estimate: &stir::cost::WorkEstimate, threads: usize, quiet: bool) {
    if !quiet && estimate.seconds() >= ANNOUNCE_SECONDS {
        eprintln!("stir: {}", announcement(estimate, threads));
    }
}

/// The text of [`announce`].
fn announcement(estimate: &stir::cost::WorkEstimate, threads: usize) -> String {
    let used = match threads {
        0 => std::thread::available_parallelism().map_or(1, |p| p.get()),
        n => n,
    };
    format!(
        "estimated work ≈ {} on the reference machine's 2 cores; this run uses {used} thread{} \
         ({})",
        stir::numfmt::duration(estimate.seconds()),
        if used == 1 { "" } else { "s" },
        estimate.describe()
    )
}

/// The exit code of an error: 2 for bad input, 1 for a failure while running, 3
/// ([`stir::interrupt::EXIT_INTERRUPTED`]) for an interrupted run.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    use stir::ops::journal::JournalError;
    for cause in e.chain() {
        if cause.is::<run::Interrupted>() {
            return stir::interrupt::EXIT_INTERRUPTED;
        }
        // Another run's journal, a damaged one, shards that do not fit together: input. (The
        // wrapping errors are transparent: their sources skip the wrapped error, so they are
        // looked into here.)
        let journal = |e: &JournalError| match e {
            JournalError::Io { .. } => 1,
            _ => 2,
        };
        let engine = |e: &EngineError| match e {
            EngineError::ThreadPool { .. } => 1,
            _ => 2,
        };
        if let Some(e) = cause.downcast_ref::<JournalError>() {
            return journal(e);
        }
        let drr = |e: &DrrError| match e {
            DrrError::ThreadPool(_) => 1,
            _ => 2,
        };
        let pdf = |e: &PdfPredictError| match e {
            PdfPredictError::ThreadPool(_) => 1,
            PdfPredictError::Antipodal => 2,
            PdfPredictError::Interrupted => stir::interrupt::EXIT_INTERRUPTED,
        };
        if let Some(e) = cause.downcast_ref::<stir::ops::OpsError>() {
            return match e {
                stir::ops::OpsError::Journal(j) => journal(j),
                stir::ops::OpsError::Engine(g) => engine(g),
                stir::ops::OpsError::Drr(d) => drr(d),
                stir::ops::OpsError::Pdf(p) => pdf(p),
                stir::ops::OpsError::Pool(_) => 1,
                stir::ops::OpsError::TooManyShards { .. }
                | stir::ops::OpsError::ShardRelError(_) => 2,
            };
        }
        if let Some(e) = cause.downcast_ref::<stir::ops::MergeError>() {
            return match e {
                stir::ops::MergeError::Journal(j) => journal(j),
                stir::ops::MergeError::Engine(g) => engine(g),
                stir::ops::MergeError::Drr(d) => drr(d),
                stir::ops::MergeError::Pool(_) => 1,
                _ => 2,
            };
        }
        if cause.is::<stir::driver::PoolError>() {
            return 1;
        }
        if cause.is::<SceneError>()
            || cause.is::<flags::FlagError>()
            || cause.is::<stir::cost::CostError>()
            || cause.is::<pass::PassError>()
            || cause.is::<merge::OutIsAShard>()
        {
            return 2;
        }
        if let Some(e) = cause.downcast_ref::<EngineError>() {
            return match e {
                EngineError::ThreadPool { .. } => 1,
                _ => 2,
            };
        }
        if let Some(e) = cause.downcast_ref::<PdfPredictError>() {
            return pdf(e);
        }
        if let Some(e) = cause.downcast_ref::<DrrError>() {
            return drr(e);
        }
        if let Some(e) = cause.downcast_ref::<OutputError>() {
            // `--out /` or the home folder is a bad flag; the rest fail at run time.
            return match e {
                OutputError::Forbidden { .. } => 2,
                _ => 1,
            };
        }
    }
    1
}

/// Print `error: …` with the cause chain on one line and return the exit code. A closed pipe
/// (`stir drr --csv | head`) is not an error.
pub fn report(e: &anyhow::Error) -> ExitCode {
    if let Some(io) = e.downcast_ref::<std::io::Error>() {
        if io.kind() == std::io::ErrorKind::BrokenPipe {
            return ExitCode::SUCCESS;
        }
    }
    eprintln!("error: {e:#}");
    ExitCode::from(exit_code(e))
}
