//! `stir`: the command-line front end. Glue only: parse flags, load and validate scenes through
//! the library, call the estimators and engines, print and write what they return.
//!
//! Exit codes: 0 success; 2 bad input (a scene, a flag, a name); 1 a run-time failure (an
//! output folder that cannot be created, written or is locked by another run, a thread pool
//! that cannot start); 3 an interrupted run (SIGINT or SIGTERM: the journal is valid and the
//! outputs written are partial; `--resume` continues); never 101 (a panic).

mod cli;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use cli::cost::CostArgs;
use cli::drr::{DrrArgs, ScanArgs};
use cli::merge::MergeArgs;
use cli::pass::PassArgs;
use cli::pdf::PdfArgs;
use cli::run::RunArgs;
use cli::split::SplitArgs;

#[derive(Parser)]
#[command(
    name = "stir",
    version = cli::version(),
    about = "Tracer stirring by run-and-tumble dipole swimmers: fast D_rr estimates and event-driven runs"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run every measure of a scene (default: the embedded quickstart scene).
    ///
    /// Writes every measure's outputs, summary.csv, scene.toml and the journals (for --resume,
    /// --shard and `stir merge`) into --out, by default out/<scene name>.
    Run(RunArgs),
    /// Fast estimate of D_rr (single-run and long-time) for one configuration.
    ///
    /// Prints a summary (or one CSV row). With --out DIR, also writes drr.csv, scene.toml and a
    /// journal of the estimator's blocks (for --resume, --shard and `stir merge`).
    Drr(DrrArgs),
    /// Sweep D/D_bulk against λ/L (boxes) or λ (open space); writes CSV and SVG.
    ///
    /// Writes scan.csv, scan.svg, scene.toml and a journal of the blocks (for --resume, --shard
    /// and `stir merge`) into --out, by default out/scan.
    Scan(ScanArgs),
    /// Straight passes of a squirmer past a tracer, integrated with the tracer moving.
    Pass(PassArgs),
    /// The entrainment–reorientation split D_total = D_rr + D_entr + residual (open space).
    ///
    /// Prints a summary (or one CSV row). With --out DIR, also writes split.csv, scene.toml and a
    /// journal of the blocks (for --resume, --shard and `stir merge`).
    Split(SplitArgs),
    /// Time-free prediction of the displacement distribution P(|Δx| > x) at times t
    /// (characteristic function by importance sampling, inverted).
    ///
    /// Prints a table (or CSV). With --out DIR, also writes prediction.csv, log_phi.csv,
    /// scene.toml and a journal of the groups of blocks (for --resume, --shard and `stir
    /// merge`).
    Pdf(PdfArgs),
    /// Error against wall time of every method the scene supports (fast estimator, event
    /// engine, time stepping); writes cost.csv and cost.svg.
    ///
    /// Every run uses 1 thread unless --threads says otherwise, so that wall times compare
    /// methods, not thread counts. Writes cost.csv and cost.svg into --out, by default
    /// out/<scene name>-cost.
    Cost(CostArgs),
    /// Merge the shards of one run (`stir run --shard I/N`) into the outputs of the whole run.
    Merge(MergeArgs),
    /// Check the closed-form kernels against quadrature of their velocity fields.
    Selfcheck,
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // clap prints help and version itself (exit 0), and usage errors with code 2.
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    let result = match cli.cmd {
        Cmd::Run(a) => {
            // SIGINT/SIGTERM: finish with what is done (stir::interrupt); should the handler
            // fail, a signal ends the run as before, losing the run but not the journal.
            if let Err(e) = stir::interrupt::install() {
                eprintln!("stir: warning: cannot catch SIGINT/SIGTERM: {e}");
            }
            cli::run::cmd_run(a)
        }
        Cmd::Merge(a) => cli::merge::cmd_merge(a),
        Cmd::Drr(a) => cli::drr::cmd_drr(a),
        Cmd::Scan(a) => cli::drr::cmd_scan(a),
        Cmd::Pass(a) => cli::pass::cmd_pass(a),
        Cmd::Split(a) => cli::split::cmd_split(a),
        Cmd::Pdf(a) => cli::pdf::cmd_pdf(a),
        Cmd::Cost(a) => cli::cost::cmd_cost(a),
        Cmd::Selfcheck => cli::selfcheck::cmd_selfcheck(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => cli::report(&e),
    }
}
