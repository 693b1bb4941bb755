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

/// The exit code of an error: that of the class ([`stir::ErrorClass`]) of the first cause in
/// its chain that has one: 2 for bad input, 1 for a failure while running, 3
/// ([`stir::interrupt::EXIT_INTERRUPTED`]) for an interrupted run; 1 when no cause has a class.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    e.chain()
        .find_map(class_of)
        .map_or(1, stir::ErrorClass::exit_code)
}

/// The class of a library error or of one of the binary's own.
fn class_of(cause: &(dyn std::error::Error + 'static)) -> Option<stir::ErrorClass> {
    use stir::Classify;
    stir::class_of(cause)
        .or_else(|| {
            cause
                .downcast_ref::<flags::FlagError>()
                .map(Classify::class)
        })
        .or_else(|| cause.downcast_ref::<pass::PassError>().map(Classify::class))
        .or_else(|| {
            cause
                .downcast_ref::<merge::OutIsAShard>()
                .map(Classify::class)
        })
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
