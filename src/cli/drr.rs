//! `stir drr` and `stir scan`: the fast estimator from flags.

use std::io::Write;

use anyhow::{Context, Result};
use clap::Args;

use stir::cost;
use stir::estimate::drr::{estimate_drr_on, DrrConfig, DrrError};
use stir::estimate::scan::DrrRow;
use stir::output::OutputSet;
use stir::progress::Progress;
use stir::scene::error::fmt_num;
use stir::scene::raw::{BcName, RawQuantity, RawScan, RawTimes};
use stir::scene::validate::MAX_GRID_POINTS;
use stir::scene::SceneError;

use super::flags::{
    self, parse_count, BcArg, FlagError, FolderArgs, JournalArgs, ModelArgs, RunLawArg,
};

/// `stir drr`.
#[derive(Args)]
pub struct DrrArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Mean run length λ (length, e.g. 20um); default 100 (infinite runs have none), or the
    /// preset's.
    #[arg(long, allow_hyphen_values = true, value_parser = flags::parse_quantity)]
    lambda: Option<RawQuantity>,
    /// Domain.
    #[arg(long, value_enum, default_value_t = BcArg::Unbounded)]
    bc: BcArg,
    /// Box side L (length), for periodic and antipodal.
    #[arg(long = "box", allow_hyphen_values = true, value_parser = flags::parse_quantity)]
    box_side: Option<RawQuantity>,
    /// Print one CSV row (with header) instead of a summary.
    #[arg(long)]
    csv: bool,
    #[command(flatten)]
    folder: FolderArgs,
    #[command(flatten)]
    journal: JournalArgs,
}

/// `stir scan`.
#[derive(Args)]
pub struct ScanArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Box sides L, comma separated; omit for an open-space sweep over λ.
    #[arg(long = "box", value_delimiter = ',', allow_hyphen_values = true, value_parser = flags::parse_quantity)]
    boxes: Vec<RawQuantity>,
    /// Box conventions, comma separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "periodic,antipodal"
    )]
    bc: Vec<BcArg>,
    /// Smallest λ/L (boxes) or λ (open space).
    #[arg(long, default_value_t = 0.01, allow_hyphen_values = true)]
    from: f64,
    /// Largest λ/L (boxes) or λ (open space).
    #[arg(long, default_value_t = 10.0, allow_hyphen_values = true)]
    to: f64,
    /// Number of log-spaced points.
    #[arg(long, default_value_t = 13, value_parser = parse_count, allow_hyphen_values = true)]
    points: i64,
    #[command(flatten)]
    folder: FolderArgs,
    #[command(flatten)]
    journal: JournalArgs,
}

/// The folder of `stir scan` when `--out` is not given.
const SCAN_OUT: &str = "out/scan";

/// The estimator's configuration of a scene built from flags: straight swimmers are the
/// `--run-law` flag's fault.
fn config(scene: &stir::scene::Scene) -> Result<DrrConfig> {
    DrrConfig::from_scene(scene).map_err(|e| match e {
        DrrError::InfiniteRuns => FlagError::InfiniteRuns.into(),
        e => e.into(),
    })
}

/// `stir drr`.
pub fn cmd_drr(a: DrrArgs) -> Result<()> {
    let model = a.model.options()?;
    let dir = a.folder.optional(&a.journal)?;
    let raw = model.raw_scene(
        "drr",
        model.run_length(a.lambda.clone()),
        a.bc.raw(),
        a.box_side.clone(),
    );
    let scene = flags::validate(raw).map_err(|e| a.model.mark_defaults(e))?;
    let cfg = config(&scene)?;
    let estimate = cost::estimate_drr(&cfg);
    let quiet = a.model.exec.quiet;
    super::gate(&estimate, a.model.exec.force, "command line")?;
    if let Some(dir) = dir {
        return drr_journaled(&a, &scene, &cfg, &estimate, dir);
    }
    super::announce(&estimate, cfg.exec.threads, quiet);
    let progress = Progress::new("drr", "blocks", cost::drr_blocks(&cfg), quiet);
    let d = stir::driver::Driver::new(cfg.exec.threads)?.progress(&progress);
    d.expect(cost::drr_blocks(&cfg));
    let r = estimate_drr_on(&cfg, &d, 0);
    progress.finish();
    warn_csv(a.csv, &r);
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    match (a.csv, scene.units) {
        (true, None) => stir::output::write_csv_to(&mut out, &[DrrRow::new(&cfg, &r)])?,
        (true, Some(u)) => {
            let csv = stir::output::csv_of(&[DrrRow::new(&cfg, &r)])?;
            out.write_all(&u.drr_csv(&[&r], &csv)?)?;
        }
        (false, units) => {
            writeln!(out, "{}", stir::measure::drr_out::drr_summary(&cfg, &r))?;
            if let Some(u) = units {
                writeln!(out, "{}", u.drr_summary(&r))?;
            }
        }
    }
    Ok(())
}

/// `stir drr --out DIR`: the estimate with a journal of its blocks (`stir::ops::blocks`),
/// written as an output set (drr.csv, scene.toml), resumable, and sharded with --shard.
fn drr_journaled(
    a: &DrrArgs,
    scene: &stir::scene::Scene,
    cfg: &DrrConfig,
    estimate: &cost::WorkEstimate,
    dir: &std::path::Path,
) -> Result<()> {
    let quiet = a.model.exec.quiet;
    let opts = super::run::journal_options(scene, quiet, &a.journal);
    stir::ops::block_header(scene, cfg, &opts)?;
    let mut out = OutputSet::open_with(dir, a.folder.overwrite)?;
    super::announce(estimate, cfg.exec.threads, quiet);
    super::run::catch_signals();
    let label = super::run::shard_label("drr", a.journal.shard);
    let progress = Progress::new(&label, "blocks", cost::drr_blocks(cfg), quiet);
    let file = stir::ops::journal::JOURNAL_FILE;
    let run = stir::ops::run_blocks_journaled(scene, cfg, (out.dir(), file), &opts, &progress)?;
    progress.finish();
    super::run::report_journal(&run, "blocks", quiet);
    if run.interrupted {
        // The estimate of the blocks done so far is not a result: nothing is written but the
        // journal (dropping `out` keeps the previous set).
        return Err(super::run::Interrupted(format!(
            "after {} blocks: the journal is in {}; continue with the same command and --resume",
            progress_done(&run),
            dir.display()
        ))
        .into());
    }
    let r = &run.result;
    warn_csv(a.csv, r);
    let mut csv = stir::output::csv_of(&[DrrRow::new(cfg, r)])?;
    if let Some(u) = scene.units {
        csv = u.drr_csv(&[r], &csv)?;
    }
    out.write("drr.csv", &csv)?;
    let toml = stir::scene::to_toml(scene, env!("CARGO_PKG_VERSION"));
    out.write("scene.toml", toml.as_bytes())?;
    out.commit(&stir::output::manifest(&scene.name, cfg.exec.seed, &toml))?;
    let stdout = std::io::stdout();
    let mut o = stdout.lock();
    if a.csv {
        o.write_all(&csv)?;
    } else {
        writeln!(o, "{}", stir::measure::drr_out::drr_summary(cfg, r))?;
        if let Some(u) = scene.units {
            writeln!(o, "{}", u.drr_summary(r))?;
        }
        if let Some(s) = a.journal.shard {
            writeln!(o, "  shard {s}: merge the shards with `stir merge`")?;
        }
        writeln!(o, "outputs in {}", dir.display())?;
    }
    Ok(())
}

/// With `--csv` the summary, which carries the estimate's warnings, is not printed: say them
/// on standard error.
fn warn_csv(csv: bool, r: &stir::estimate::drr::DrrResult) {
    if csv {
        for w in &r.warnings {
            eprintln!("stir: warning: {w}");
        }
    }
}

/// Blocks in the (incomplete) result of an interrupted estimate.
fn progress_done(run: &stir::ops::BlockRun) -> u64 {
    run.result.samples.div_ceil(stir::estimate::drr::BLOCK)
}

/// `stir scan`: the sweep is the scene's `[measure.scan]` table, so its grid is checked by the
/// scene's rules under the flags' names.
pub fn cmd_scan(a: ScanArgs) -> Result<()> {
    grid_flags(&a)?;
    let grid = RawTimes::log(a.from, a.to, a.points);
    let boxed = !a.boxes.is_empty();
    // The run length is a placeholder that every point of the sweep replaces (as in
    // scenarios/scaling_function.toml); infinite runs have none.
    let lambda = (a.model.swimmer.run_law != Some(RunLawArg::Infinite)).then_some(1.0.into());
    let (bc, side) = if boxed {
        (
            a.bc.first().copied().unwrap_or(BcArg::Periodic).raw(),
            Some(a.boxes[0].clone()),
        )
    } else {
        (BcName::Unbounded, None)
    };
    let mut raw = a.model.raw_scene("scan", lambda, bc, side)?;
    raw.measure.scan = Some(if boxed {
        RawScan {
            lambda_over_box: Some(grid),
            boxes: Some(a.boxes.clone()),
            bcs: Some(a.bc.iter().map(|b| b.raw()).collect()),
            lambda: None,
        }
    } else {
        RawScan {
            lambda: Some(grid),
            ..Default::default()
        }
    });
    let scene =
        flags::validate(raw).map_err(|e| a.model.mark_defaults(grid_end(e, a.from, a.to)))?;
    let sweep = scene
        .measures
        .scan
        .as_ref()
        .context("the sweep is missing after validation")?;
    let base = config(&scene)?;
    let estimate = cost::estimate_sweep(&base, sweep);
    let (quiet, shard) = (a.model.exec.quiet, a.journal.shard);
    let dir = a.folder.out.clone().unwrap_or_else(|| SCAN_OUT.into());
    super::gate(&estimate, a.model.exec.force, "command line")?;
    let opts = super::run::journal_options(&scene, quiet, &a.journal);
    stir::ops::scan_header(&scene, &base, sweep, &opts)?;
    let mut out = OutputSet::open_with(&dir, a.folder.overwrite)?;
    super::announce(&estimate, base.exec.threads, quiet);
    super::run::catch_signals();
    let label = super::run::shard_label("scan", shard);
    let progress = Progress::new(&label, "blocks", cost::sweep_blocks(&base, sweep), quiet);
    let file = (out.dir(), stir::ops::journal::JOURNAL_FILE);
    let run = stir::ops::run_scan_journaled(&scene, (&base, sweep), file, &opts, &progress)?;
    progress.finish();
    super::run::report_journal(&run, "blocks", quiet);
    if run.interrupted {
        return Err(super::run::interrupted_estimate(&dir).into());
    }
    if let Some(s) = shard {
        super::run::commit_with_scene(out, &scene)?;
        println!(
            "shard {s} of the scan in {}: merge the shards' folders with `stir merge`",
            dir.display()
        );
        return Ok(());
    }
    stir::measure::drr_out::stage_scan(&mut out, sweep, &run.result)?;
    super::run::commit_with_scene(out, &scene)?;
    for line in stir::measure::drr_out::sweep_lines(&run.result) {
        println!("{line}");
    }
    println!(
        "wrote {}/scan.csv and {}/scan.svg",
        dir.display(),
        dir.display()
    );
    Ok(())
}

/// `--from`, `--to` and `--points` each in range, blamed one by one.
fn grid_flags(a: &ScanArgs) -> Result<(), FlagError> {
    if !(a.from.is_finite() && a.from > 0.0) {
        return Err(FlagError::From(fmt_num(a.from)));
    }
    if !(a.to.is_finite() && a.to >= a.from) {
        return Err(FlagError::To {
            to: fmt_num(a.to),
            from: fmt_num(a.from),
        });
    }
    let min = if a.to == a.from { 1 } else { 2 };
    if !(min..=MAX_GRID_POINTS).contains(&a.points) {
        return Err(FlagError::Points { n: a.points, min });
    }
    Ok(())
}

/// A validator error about one point of the `--from/--to/--points` grid: the grid's ends are
/// exactly `from` and `to`, and a limit broken inside the grid is broken at one of its ends
/// (the limits are monotone in λ), so the error names the end's flag.
fn grid_end(e: SceneError, from: f64, to: f64) -> SceneError {
    match e {
        SceneError::Value {
            file,
            key,
            value,
            rule,
        } if key == "--from/--to/--points" => {
            let key = if value == fmt_num(to) {
                "--to".to_string()
            } else if value == fmt_num(from) {
                "--from".to_string()
            } else {
                key
            };
            SceneError::Value {
                file,
                key,
                value,
                rule,
            }
        }
        e => e,
    }
}
