//! `stir drr` and `stir scan`: the fast estimator from flags.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use stir::cost;
use stir::estimate::drr::{estimate_drr_on, DrrConfig, DrrError, DrrResult};
use stir::estimate::scan::{DrrRow, Sweep};
use stir::numfmt::sig;
use stir::output::OutputSet;
use stir::progress::Progress;
use stir::scene::error::fmt_num;
use stir::scene::raw::{BcName, RawQuantity, RawScan, RawTimes};
use stir::scene::validate::MAX_GRID_POINTS;
use stir::scene::SceneError;

use super::flags::{self, parse_count, BcArg, FlagError, ModelArgs, RunLawArg};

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
    /// No progress report and no work estimate on standard error.
    #[arg(long)]
    quiet: bool,
    /// Start even when the estimated work is beyond the limit (see `stir::cost`).
    #[arg(long)]
    force: bool,
    /// Output directory: drr.csv, scene.toml and a journal of the estimator's blocks (for
    /// --resume, --shard and `stir merge`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write into the output folder even when it holds files that no stir run wrote there
    /// (outputs replace files of the same name; nothing else is touched).
    #[arg(long, requires = "out")]
    overwrite: bool,
    /// Continue the estimate journaled in --out (a journal of another estimate is refused).
    #[arg(long, requires = "out")]
    resume: bool,
    /// Run only shard I of N of the blocks (needs --samples: a --rel-error target cannot be
    /// split); combine the shards' folders with `stir merge`.
    #[arg(long, requires = "out", value_parser = super::run::parse_shard)]
    shard: Option<stir::ops::Shard>,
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
    /// Output directory for scan.csv, scan.svg and a journal of the blocks (for --resume,
    /// --shard and `stir merge`).
    #[arg(long, default_value = "out/scan")]
    out: PathBuf,
    /// Write into the output folder even when it holds files that no stir run wrote there
    /// (outputs replace files of the same name; nothing else is touched).
    #[arg(long)]
    overwrite: bool,
    /// No progress report and no work estimate on standard error.
    #[arg(long)]
    quiet: bool,
    /// Start even when the estimated work is beyond the limit (see `stir::cost`).
    #[arg(long)]
    force: bool,
    /// Continue the scan journaled in --out (a journal of another scan is refused).
    #[arg(long)]
    resume: bool,
    /// Run only shard I of N of the blocks of all points (needs --samples: a --rel-error
    /// target cannot be split); combine the shards' folders with `stir merge`.
    #[arg(long, value_parser = super::run::parse_shard)]
    shard: Option<stir::ops::Shard>,
}

/// The estimator's configuration of a scene built from flags: straight swimmers are the
/// `--run-law` flag's fault.
fn config(scene: &stir::scene::Scene) -> Result<DrrConfig> {
    DrrConfig::from_scene(scene).map_err(|e| match e {
        DrrError::InfiniteRuns => FlagError::InfiniteRuns.into(),
        e => e.into(),
    })
}

/// The run length a `drr` invocation asks for: the flag, or 100 for the laws that have one
/// (with a preset: the preset's).
fn lambda_of(m: &ModelArgs, lambda: Option<RawQuantity>) -> Option<RawQuantity> {
    match (m.run_law, lambda) {
        (Some(RunLawArg::Infinite), l) => l,
        (_, Some(l)) => Some(l),
        (_, None) if m.preset.is_some() => None,
        (_, None) => Some(100.0.into()),
    }
}

/// `stir drr`.
pub fn cmd_drr(a: DrrArgs) -> Result<()> {
    let raw = a.model.raw_scene(
        "drr",
        lambda_of(&a.model, a.lambda.clone()),
        a.bc.raw(),
        a.box_side.clone(),
    )?;
    let scene = flags::validate(raw).map_err(|e| a.model.mark_defaults(e))?;
    let cfg = config(&scene)?;
    let estimate = cost::estimate_drr(&cfg);
    super::gate(&estimate, a.force, "command line")?;
    if let Some(dir) = a.out.clone() {
        return drr_journaled(&a, &scene, &cfg, &estimate, &dir);
    }
    super::announce(&estimate, cfg.exec.threads, a.quiet);
    let progress = Progress::new("drr", "blocks", cost::drr_blocks(&cfg), a.quiet);
    let d = stir::driver::Driver::new(cfg.exec.threads)?.progress(&progress);
    d.expect(cost::drr_blocks(&cfg));
    let r = estimate_drr_on(&cfg, &d, 0);
    progress.finish();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    match (a.csv, scene.units) {
        (true, None) => stir::output::write_csv_to(&mut out, &[DrrRow::new(&cfg, &r)])?,
        (true, Some(u)) => {
            let csv = stir::output::csv_of(&[DrrRow::new(&cfg, &r)])?;
            out.write_all(&u.drr_csv(&[&r], &csv)?)?;
        }
        (false, units) => {
            writeln!(out, "{}", drr_summary(&cfg, &r))?;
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
    let opts = super::run::journal_options(scene, a.quiet, a.resume, a.shard);
    stir::ops::block_header(scene, cfg, &opts)?;
    let mut out = OutputSet::open_with(dir, a.overwrite)?;
    super::announce(estimate, cfg.exec.threads, a.quiet);
    super::run::catch_signals();
    let label = super::run::shard_label("drr", a.shard);
    let progress = Progress::new(&label, "blocks", cost::drr_blocks(cfg), a.quiet);
    let file = stir::ops::journal::JOURNAL_FILE;
    let run = stir::ops::run_blocks_journaled(scene, cfg, (out.dir(), file), &opts, &progress)?;
    progress.finish();
    super::run::report_journal(&run, "blocks", a.quiet);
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
        writeln!(o, "{}", drr_summary(cfg, r))?;
        if let Some(u) = scene.units {
            writeln!(o, "{}", u.drr_summary(r))?;
        }
        if let Some(s) = a.shard {
            writeln!(o, "  shard {s}: merge the shards with `stir merge`")?;
        }
        writeln!(o, "outputs in {}", dir.display())?;
    }
    Ok(())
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
    let lambda = (a.model.run_law != Some(RunLawArg::Infinite)).then_some(1.0.into());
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
    super::gate(&estimate, a.force, "command line")?;
    let opts = super::run::journal_options(&scene, a.quiet, a.resume, a.shard);
    stir::ops::scan_header(&scene, &base, sweep, &opts)?;
    let mut out = OutputSet::open_with(&a.out, a.overwrite)?;
    super::announce(&estimate, base.exec.threads, a.quiet);
    super::run::catch_signals();
    let label = super::run::shard_label("scan", a.shard);
    let progress = Progress::new(&label, "blocks", cost::sweep_blocks(&base, sweep), a.quiet);
    let file = (out.dir(), stir::ops::journal::JOURNAL_FILE);
    let run = stir::ops::run_scan_journaled(&scene, (&base, sweep), file, &opts, &progress)?;
    progress.finish();
    super::run::report_journal(&run, "blocks", a.quiet);
    if run.interrupted {
        return Err(super::run::interrupted_estimate(&a.out).into());
    }
    if let Some(s) = a.shard {
        super::run::commit_with_scene(out, &scene)?;
        println!(
            "shard {s} of the scan in {}: merge the shards' folders with `stir merge`",
            a.out.display()
        );
        return Ok(());
    }
    stage_scan(&mut out, sweep, &run.result)?;
    super::run::commit_with_scene(out, &scene)?;
    print_sweep(&run.result);
    println!(
        "wrote {}/scan.csv and {}/scan.svg",
        a.out.display(),
        a.out.display()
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
    if !(1..=MAX_GRID_POINTS).contains(&a.points) {
        return Err(FlagError::Points(a.points));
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

/// Human-readable summary of a D_rr estimate.
pub fn drr_summary(cfg: &DrrConfig, r: &DrrResult) -> String {
    let se = |x: f64| {
        if x.is_finite() {
            format!("{x:.3e}")
        } else {
            "undefined (needs ≥ 2 samples)".to_string()
        }
    };
    let mut s = String::new();
    let m = &cfg.model;
    let dom = match m.domain.side() {
        Some(l) => format!("{} box L = {}", m.domain.boundary().name(), sig(l, 6)),
        None => "unbounded".to_string(),
    };
    s += &format!(
        "D_rr: {dom}, λ = {} ({} runs), tumble {}, β = {}, a = {}, V = {}, n = {:.4e}, ε = {}\n",
        sig(m.run_law.mean(), 6),
        m.run_law.name(),
        m.tumble.label(),
        sig(m.swimmer.beta, 6),
        sig(m.swimmer.radius, 6),
        sig(m.swimmer.speed, 6),
        m.density,
        sig(m.exclusion, 6)
    );
    s += &format!(
        "  D/D_bulk (long-time)   = {:.6} ± {}\n",
        r.ratio.value,
        se(r.ratio.stderr)
    );
    s += &format!(
        "  D₁/D_bulk (single run) = {:.6} ± {}\n",
        r.single_run_ratio.value,
        se(r.single_run_ratio.stderr)
    );
    s += &format!(
        "  correlation correction = {:+.6} ± {}   ({} lags)\n",
        r.correlation_ratio.value,
        se(r.correlation_ratio.stderr),
        r.chain
    );
    if !r.lag_ratios.is_empty() {
        let lags: Vec<String> = r
            .lag_ratios
            .iter()
            .take(8)
            .map(|e| format!("{:+.2e}±{:.1e}", e.value, e.stderr))
            .collect();
        s += &format!(
            "  per-lag contributions  = {}{}\n",
            lags.join(", "),
            if r.lag_ratios.len() > 8 { ", …" } else { "" }
        );
    }
    s += &format!(
        "  D = {:.6e} ± {} (length²/time), D_bulk = {:.6e}\n",
        r.d.value,
        se(r.d.stderr),
        r.d_bulk
    );
    s += &format!(
        "  cost: {} chains, {} runs ({} excluded), {:.3} s wall, {:.3e} runs/s",
        r.samples,
        r.runs,
        r.excluded_runs,
        r.wall_s,
        r.runs_per_s()
    );
    s
}

/// One line per sweep point.
pub fn print_sweep(results: &[(DrrConfig, DrrResult)]) {
    for (c, r) in results {
        let m = &c.model;
        println!(
            "{:>9} L = {:>7}  λ = {:>10}  D/D_bulk = {:.5} ± {:.1e}  (single run {:.5})  {:.2} s",
            m.domain.boundary().name(),
            m.domain
                .side()
                .map(|l| sig(l, 6))
                .unwrap_or_else(|| "∞".into()),
            sig(m.run_law.mean(), 5),
            r.ratio.value,
            r.ratio.stderr,
            r.single_run_ratio.value,
            r.wall_s
        );
    }
}

/// Stage `scan.csv` and the `D/D_bulk` plot `scan.svg` in the output set `out`.
pub fn stage_scan(
    out: &mut OutputSet,
    sweep: &Sweep,
    results: &[(DrrConfig, DrrResult)],
) -> Result<()> {
    let rows: Vec<DrrRow> = results.iter().map(|(c, r)| DrrRow::new(c, r)).collect();
    out.write("scan.csv", &stir::output::csv_of(&rows)?)?;
    // One series per (convention, box side): colour by convention, marker and dash by box, so
    // the curves of different L stay visible where they coincide.
    let mut groups: Vec<(&'static str, Option<f64>, Vec<stir::output::Point>)> = Vec::new();
    for (c, r) in results {
        let m = &c.model;
        let key = (m.domain.boundary().name(), m.domain.side());
        let x = match (sweep, m.domain.side()) {
            (Sweep::Boxes { .. }, Some(l)) => m.run_law.mean() / l,
            _ => m.run_law.mean() / m.swimmer.radius,
        };
        let e = if r.ratio.stderr.is_finite() {
            r.ratio.stderr
        } else {
            0.0
        };
        match groups.iter_mut().find(|g| (g.0, g.1) == key) {
            Some(g) => g.2.push((x, r.ratio.value, e)),
            None => groups.push((key.0, key.1, vec![(x, r.ratio.value, e)])),
        }
    }
    let mut bcs: Vec<&str> = Vec::new();
    let mut sides: Vec<f64> = Vec::new();
    for (bc, side, _) in &groups {
        if !bcs.contains(bc) {
            bcs.push(bc);
        }
        if let Some(l) = side.filter(|l| !sides.contains(l)) {
            sides.push(l);
        }
    }
    // Two curves coincide when they share at least one λ/L and agree within 3σ at each.
    let coincide = |a: &[stir::output::Point], b: &[stir::output::Point]| {
        let mut shared = 0;
        for p in a {
            for q in b.iter().filter(|q| (q.0 - p.0).abs() <= 1e-9 * p.0.abs()) {
                shared += 1;
                if (p.1 - q.1).abs() > 3.0 * p.2.hypot(q.2) {
                    return false;
                }
            }
        }
        shared > 0
    };
    let several = sides.len() > 1;
    let collapse = several
        && groups.iter().all(|(bc, _, pts)| {
            groups
                .iter()
                .filter(|g| g.0 == *bc)
                .all(|g| coincide(pts, &g.2))
        });
    let fmt_sides = |ls: &[f64]| {
        let s: Vec<String> = ls.iter().map(|l| sig(*l, 6)).collect();
        match s.split_last() {
            Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
            _ => s.join(""),
        }
    };
    let series = groups
        .iter()
        .map(|(bc, side, pts)| {
            let g = bcs.iter().position(|b| b == bc).unwrap_or(0);
            let m = side
                .and_then(|l| sides.iter().position(|s| *s == l))
                .unwrap_or(0);
            let label = match side {
                Some(l) if collapse && m > 0 => {
                    format!("{bc}, L = {l} (coincides with L = {})", sides[0])
                }
                Some(l) => format!("{bc}, L = {l}"),
                None => "open space (unbounded)".to_string(),
            };
            stir::output::Series {
                label,
                points: pts.clone(),
                style: stir::output::Style::grouped(g, m),
            }
        })
        .collect();
    let mut caption = Vec::new();
    if let Some((c, _)) = results.first() {
        let m = &c.model;
        caption.push(format!(
            "Fast D_rr estimator: β = {}, a = {}, V = {}, n = {:e}, exclusion ε = {}; {} runs, {} tumbles.",
            m.swimmer.beta,
            m.swimmer.radius,
            m.swimmer.speed,
            m.density,
            m.exclusion,
            m.run_law.name(),
            m.tumble.label()
        ));
    }
    let exclusion = results
        .first()
        .is_some_and(|(c, _)| c.model.exclusion > 0.0);
    if collapse {
        caption.push(format!(
            "The curves of L = {} coincide within 3σ at every λ/L, for each convention: they \
             collapse onto one g(λ/L). Their markers (filled and open) are drawn over each other \
             and their lines lie on top of each other.",
            fmt_sides(&sides)
        ));
    } else if several {
        caption.push(format!(
            "The curves of L = {} differ by more than 3σ at some λ/L: they do not collapse onto \
             one g(λ/L){}.",
            fmt_sides(&sides),
            if exclusion {
                " (with ε > 0 the factor I(a/λ) depends on λ itself, not only on λ/L)"
            } else {
                ""
            }
        ));
    }
    let (title, x_label) = match sweep {
        Sweep::Boxes { .. } if collapse => (
            "D/D_bulk against λ/L (collapse)",
            "λ/L (run length / box side)",
        ),
        Sweep::Boxes { .. } => ("D/D_bulk against λ/L", "λ/L (run length / box side)"),
        Sweep::Unbounded { .. } => (
            "I(a/λ)/I(0) = D/D_bulk in open space",
            "λ/a (run length / swimmer radius)",
        ),
    };
    let plot = stir::output::RatioPlot {
        title: title.to_string(),
        x_label: x_label.to_string(),
        y_label: "D/D_bulk (tracer / bulk diffusivity)".to_string(),
        log_x: true,
        series,
        hlines: vec![stir::output::HLine::d_bulk()],
        caption,
    };
    let svg = stir::output::ratio_svg(&plot).context("drawing scan.svg")?;
    out.write("scan.svg", svg.as_bytes())?;
    Ok(())
}
