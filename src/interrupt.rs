//! Interruption by SIGINT or SIGTERM (Ctrl-C, a batch scheduler at its time limit).
//!
//! [`install`] (called by the binary) makes the first signal set a process-wide flag. The
//! engine checks [`requested`] before each realization and between events: realizations in
//! flight are abandoned (their work is redone on `--resume`), none is started, and the run
//! returns what is done, which the binary writes as a partial set before exiting with
//! [`EXIT_INTERRUPTED`]. The journal stays valid either way: records are appended whole or
//! dropped on reading (`crate::ops::journal`).
//!
//! Later signals ([`on_signal`]):
//! - **SIGTERM never ends the shutdown.** It comes from schedulers and `kill`, often more than
//!   once: SLURM signals every process of a job and the job's script passes its own signal on,
//!   a user runs `scancel` twice, a preemption follows a requeue. A scheduler that will not
//!   wait escalates with SIGKILL after its grace period; a second TERM that threw away the
//!   partial set would lose the work done for nothing, and leave the lock and staging folder.
//! - **SIGINT after [`DUPLICATE_WINDOW`] ends the process at once** (code 3, no outputs; the
//!   journal is valid): the second Ctrl-C of a person at a terminal who will not wait. One
//!   within the window is the same request again (a terminal's process group, a script
//!   passing it on).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Exit code of an interrupted run (the journal is valid; `--resume` continues it). 1 and 2 are
/// run-time failures and bad input.
pub const EXIT_INTERRUPTED: u8 = 3;

/// A SIGINT this soon after the first signal repeats it (see the module docs); a later one ends
/// the process at once. A later SIGTERM never does.
pub const DUPLICATE_WINDOW: Duration = Duration::from_secs(1);

/// The signals [`on_signal`] tells apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// SIGINT (Ctrl-C).
    Int,
    /// SIGTERM (a scheduler, `kill`).
    Term,
}

/// The process's interruption state.
static STATE: State = State::new();
/// The reference of [`State::first`], set by [`install`] before any handler runs.
static EPOCH: OnceLock<Instant> = OnceLock::new();

/// Whether an interruption was requested, and when the first signal came.
struct State {
    requested: AtomicBool,
    /// Nanoseconds after [`EPOCH`] plus one (0: no signal yet).
    first: AtomicU64,
}

impl State {
    const fn new() -> State {
        State {
            requested: AtomicBool::new(false),
            first: AtomicU64::new(0),
        }
    }
}

/// What the handler does with signal `sig` that comes `now_ns` after [`EPOCH`] (plus one): the
/// first of either sets the flag; a later SIGTERM is ignored, and so is a SIGINT within
/// [`DUPLICATE_WINDOW`] of the first; a SIGINT after it asks for the exit (returns `true`).
fn on_signal(state: &State, sig: Signal, now_ns: u64) -> bool {
    match state
        .first
        .compare_exchange(0, now_ns, Ordering::SeqCst, Ordering::SeqCst)
    {
        Ok(_) => {
            state.requested.store(true, Ordering::SeqCst);
            false
        }
        Err(_) if sig == Signal::Term => false,
        Err(first) => {
            let window = u64::try_from(DUPLICATE_WINDOW.as_nanos()).unwrap_or(u64::MAX);
            now_ns.saturating_sub(first) >= window
        }
    }
}

/// Whether an interruption was requested (one relaxed load: cheap enough for the event loop).
#[inline]
pub fn requested() -> bool {
    STATE.requested.load(Ordering::Relaxed)
}

/// Route SIGINT and SIGTERM to the flag (the first), to nothing (any later SIGTERM, a SIGINT
/// within [`DUPLICATE_WINDOW`]) and to an immediate exit with [`EXIT_INTERRUPTED`] (a SIGINT
/// after it). Unix only; elsewhere a no-op.
pub fn install() -> std::io::Result<()> {
    let epoch = *EPOCH.get_or_init(Instant::now);
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGINT, SIGTERM};
        for (sig, which) in [(SIGINT, Signal::Int), (SIGTERM, Signal::Term)] {
            // SAFETY: the handler reads the monotonic clock (`clock_gettime`), does atomic
            // operations and may call `_exit` (through `low_level::exit`): all async-signal-safe.
            unsafe {
                signal_hook::low_level::register(sig, move || {
                    let ns = u64::try_from(epoch.elapsed().as_nanos()).unwrap_or(u64::MAX - 1);
                    if on_signal(&STATE, which, ns.saturating_add(1)) {
                        signal_hook::low_level::exit(i32::from(EXIT_INTERRUPTED));
                    }
                })?;
            }
        }
    }
    #[cfg(not(unix))]
    let _ = epoch;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_repeat_within_the_window_is_ignored_and_a_later_sigint_exits() {
        // A state of its own: the process's flag stays down for the other tests.
        let s = State::new();
        let w = u64::try_from(DUPLICATE_WINDOW.as_nanos()).unwrap();
        assert!(
            !on_signal(&s, Signal::Int, 5),
            "the first signal sets the flag"
        );
        assert!(s.requested.load(Ordering::SeqCst));
        assert!(
            !on_signal(&s, Signal::Int, 6),
            "a repeat a nanosecond later"
        );
        assert!(
            !on_signal(&s, Signal::Int, 5 + w - 1),
            "a repeat just inside the window"
        );
        assert!(
            on_signal(&s, Signal::Int, 5 + w),
            "a SIGINT once the window has passed"
        );
        assert!(!requested());
    }

    #[test]
    fn a_later_sigterm_never_ends_the_shutdown() {
        let w = u64::try_from(DUPLICATE_WINDOW.as_nanos()).unwrap();
        for first in [Signal::Term, Signal::Int] {
            let s = State::new();
            assert!(!on_signal(&s, first, 5));
            assert!(s.requested.load(Ordering::SeqCst));
            for later in [6, 5 + w, 5 + 100 * w, u64::MAX] {
                assert!(
                    !on_signal(&s, Signal::Term, later),
                    "{first:?} then TERM at {later}"
                );
            }
        }
        // A SIGINT after a SIGTERM, past the window: the person at the terminal.
        let s = State::new();
        assert!(!on_signal(&s, Signal::Term, 5));
        assert!(on_signal(&s, Signal::Int, 5 + w));
    }
}
