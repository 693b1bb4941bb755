//! Progress of long work, on standard error only (scripts parse standard output, e.g.
//! `stir drr --csv`).
//!
//! - On a terminal: an indicatif bar (`done/total unit`, elapsed time, time left).
//! - Otherwise (a log file, a pipe, a batch job): one line every [`LINE_INTERVAL`] with the
//!   units done and their total, the rate and the estimated time left, and a last line when
//!   the work ends if any line was written. Short work writes nothing.
//! - With `quiet`: nothing.
//!
//! The interval of the lines can be set with the environment variable [`INTERVAL_ENV`]
//! (seconds), for logs that want them more often and for tests.
//!
//! A [`Progress`] is the binary's implementation of the driver's callbacks
//! ([`crate::driver::Progress`]); the library itself reports only through those.

use std::io::{self, IsTerminal, Write};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::numfmt::{duration, sig};

/// Interval between progress lines when standard error is not a terminal.
pub const LINE_INTERVAL: Duration = Duration::from_secs(60);
/// Environment variable overriding [`LINE_INTERVAL`] (seconds, a number > 0).
pub const INTERVAL_ENV: &str = "STIR_PROGRESS_INTERVAL";

/// State shared with the line writer.
struct Shared {
    label: String,
    unit: &'static str,
    done: AtomicU64,
    total: AtomicU64,
    start: Instant,
    /// `(context, message)`: what is being done (a sweep's point) and how it goes (the
    /// estimator's current error).
    text: Mutex<(String, String)>,
    lines: AtomicU64,
}

impl Shared {
    fn line(&self, last: bool) -> String {
        let done = self.done.load(Ordering::Relaxed);
        let total = self.total.load(Ordering::Relaxed).max(done);
        let elapsed = self.start.elapsed().as_secs_f64();
        let mut s = format!("stir: {}: {done}/{total} {}", self.label, self.unit);
        if last {
            s += &format!(" in {}", duration(elapsed));
        } else {
            s += &format!(" after {}", duration(elapsed));
            if done > 0 && elapsed > 0.0 {
                let rate = done as f64 / elapsed;
                s += &format!(", {}/s", sig(rate, 3));
                if done < total {
                    s += &format!(", about {} left", duration((total - done) as f64 / rate));
                }
            }
        }
        if let Ok(t) = self.text.lock() {
            for part in [&t.0, &t.1] {
                if !part.is_empty() {
                    s += "; ";
                    s += part;
                }
            }
        }
        s
    }
}

/// A progress report for `total` units of work (see the module docs). Cheap to update from
/// many threads (`inc` is one atomic add and the bar's own).
pub struct Progress {
    bar: ProgressBar,
    shared: Arc<Shared>,
    ticker: Option<(mpsc::Sender<()>, JoinHandle<()>)>,
}

impl Progress {
    /// Progress of `label` over `total` units named `unit` (`realizations`, `blocks`): a bar
    /// on a terminal, lines otherwise, nothing when `quiet`.
    pub fn new(label: &str, unit: &'static str, total: u64, quiet: bool) -> Progress {
        let terminal = io::stderr().is_terminal();
        let interval = if quiet || terminal {
            None
        } else {
            Some(interval())
        };
        Progress::with(label, unit, total, !quiet && terminal, interval)
    }

    /// No output at all (library calls that report nothing).
    pub fn hidden() -> Progress {
        Progress::with("", "", 0, false, None)
    }

    fn with(
        label: &str,
        unit: &'static str,
        total: u64,
        bar: bool,
        lines: Option<Duration>,
    ) -> Progress {
        let shared = Arc::new(Shared {
            label: label.to_string(),
            unit,
            done: AtomicU64::new(0),
            total: AtomicU64::new(total),
            start: Instant::now(),
            text: Mutex::new((String::new(), String::new())),
            lines: AtomicU64::new(0),
        });
        let bar = if bar {
            let b = ProgressBar::new(total);
            let template = format!(
                "{{prefix}} [{{elapsed_precise}}] {{wide_bar}} {{pos}}/{{len}} {unit} (eta {{eta}}) {{msg}}"
            );
            if let Ok(style) = ProgressStyle::with_template(&template) {
                b.set_style(style);
            }
            b.set_prefix(label.to_string());
            b
        } else {
            ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden())
        };
        let ticker = lines.map(|every| {
            let (tx, rx) = mpsc::channel::<()>();
            let s = Arc::clone(&shared);
            let handle = std::thread::spawn(move || {
                // Wakes every `every`; a message or a closed channel ends it.
                while let Err(mpsc::RecvTimeoutError::Timeout) = rx.recv_timeout(every) {
                    let _ = writeln!(io::stderr().lock(), "{}", s.line(false));
                    s.lines.fetch_add(1, Ordering::Relaxed);
                }
            });
            (tx, handle)
        });
        Progress {
            bar,
            shared,
            ticker,
        }
    }

    /// `n` more units done.
    pub fn inc(&self, n: u64) {
        self.shared.done.fetch_add(n, Ordering::Relaxed);
        self.bar.inc(n);
    }

    /// A new total (an estimate that turned out short or long).
    pub fn set_total(&self, total: u64) {
        self.shared.total.store(total, Ordering::Relaxed);
        self.bar.set_length(total);
    }

    /// The current total.
    pub fn total(&self) -> u64 {
        self.shared.total.load(Ordering::Relaxed)
    }

    /// The units done so far.
    pub fn done(&self) -> u64 {
        self.shared.done.load(Ordering::Relaxed)
    }

    /// What is being done (e.g. `point 3/52`).
    pub fn set_context(&self, context: String) {
        if let Ok(mut t) = self.shared.text.lock() {
            t.0 = context;
            self.bar.set_message(join(&t.0, &t.1));
        }
    }

    /// How it goes (e.g. the estimator's relative error against its target).
    pub fn set_message(&self, message: String) {
        if let Ok(mut t) = self.shared.text.lock() {
            t.1 = message;
            self.bar.set_message(join(&t.0, &t.1));
        }
    }

    /// End the report: clear the bar, stop the lines (with a last one if any was written).
    pub fn finish(mut self) {
        self.stop(true);
    }

    fn stop(&mut self, finished: bool) {
        if let Some((tx, handle)) = self.ticker.take() {
            drop(tx);
            let _ = handle.join();
            if finished && self.shared.lines.load(Ordering::Relaxed) > 0 {
                let _ = writeln!(io::stderr().lock(), "{}", self.shared.line(true));
            }
        }
        self.bar.finish_and_clear();
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.stop(false);
    }
}

/// The driver's callbacks, drawn as this report.
impl crate::driver::Progress for Progress {
    fn advance(&self, units: u64) {
        self.inc(units);
    }
    fn expect(&self, total: u64) {
        self.set_total(total);
    }
    fn note(&self, message: String) {
        self.set_message(message);
    }
    fn context(&self, context: String) {
        self.set_context(context);
    }
}

fn join(a: &str, b: &str) -> String {
    match (a.is_empty(), b.is_empty()) {
        (false, false) => format!("{a}; {b}"),
        (false, true) => a.to_string(),
        _ => b.to_string(),
    }
}

/// [`LINE_INTERVAL`], or [`INTERVAL_ENV`] when it holds a number of seconds > 0.
fn interval() -> Duration {
    std::env::var(INTERVAL_ENV)
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s > 0.0 && *s < 1e9)
        .map_or(LINE_INTERVAL, Duration::from_secs_f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_report_done_total_rate_and_time_left() {
        let p = Progress::with("scene", "realizations", 16, false, None);
        p.inc(4);
        p.set_context("point 2/3".into());
        p.set_message("rel. error 4e-3 (target 2e-3)".into());
        std::thread::sleep(Duration::from_millis(20));
        let l = p.shared.line(false);
        assert!(
            l.starts_with("stir: scene: 4/16 realizations after "),
            "{l}"
        );
        assert!(l.contains("/s, about ") && l.contains(" left"), "{l}");
        assert!(
            l.ends_with("; point 2/3; rel. error 4e-3 (target 2e-3)"),
            "{l}"
        );
        p.inc(20);
        let l = p.shared.line(true);
        assert!(l.starts_with("stir: scene: 24/24 realizations in "), "{l}");
        assert_eq!(p.done(), 24);
        p.finish();
    }

    #[test]
    fn the_line_writer_stops_when_dropped() {
        let p = Progress::with("x", "blocks", 2, false, Some(Duration::from_millis(5)));
        std::thread::sleep(Duration::from_millis(30));
        assert!(p.shared.lines.load(Ordering::Relaxed) >= 1);
        drop(p);
    }
}
