//! `stir split`: the entrainment–reorientation split in open space.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;

use stir::estimate::split::{
    estimate_split_on, CaptureChoice, CaptureWeights, SplitConfig, SplitResult,
};
use stir::output::OutputSet;
use stir::progress::Progress;
use stir::scene::raw::{BcName, RawNearField, RawQuantity};

use super::flags::{self, FlagError, ModelArgs};

/// `stir split`.
#[derive(Args)]
pub struct SplitArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Mean run length λ (length, e.g. 20um); default 100, or the preset's.
    #[arg(long, allow_hyphen_values = true, value_parser = flags::parse_quantity)]
    lambda: Option<RawQuantity>,
    /// Near radius R_near (length): runs that pass closer are integrated in the full field.
    /// Default 5 a.
    #[arg(long, allow_hyphen_values = true, value_parser = flags::parse_quantity)]
    near_radius: Option<RawQuantity>,
    /// Near-field integrator tolerance (relative); default 1e-8.
    #[arg(long, allow_hyphen_values = true)]
    tolerance: Option<f64>,
    /// Weight of the capture components (chains whose tracer starts a run inside its closed
    /// streamlines), in [0, 0.9]; 0 with --shell 0 is the natural-rate estimator. Default: by
    /// |β| and λ (`CaptureWeights::default_for`).
    #[arg(long, allow_hyphen_values = true)]
    capture: Option<f64>,
    /// Weight of the separatrix-shell components, in [0, 0.9] (capture + shell ≤ 0.9).
    #[arg(long, allow_hyphen_values = true)]
    shell: Option<f64>,
    /// Half-width of the separatrix shell in cos θ, in (0, 1); default 0.1.
    #[arg(long, allow_hyphen_values = true)]
    shell_width: Option<f64>,
    /// Print one CSV row (with header) instead of a summary.
    #[arg(long)]
    csv: bool,
    /// No progress report and no work estimate on standard error.
    #[arg(long)]
    quiet: bool,
    /// Start even when the estimated work is beyond the limits (see `stir::cost`).
    #[arg(long)]
    force: bool,
    /// Output directory: split.csv, scene.toml and a journal of the blocks (for --resume,
    /// --shard and `stir merge`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write into the output folder even when it holds files that no stir run wrote there
    /// (outputs replace files of the same name; nothing else is touched).
    #[arg(long, requires = "out")]
    overwrite: bool,
    /// Continue the split journaled in --out (a journal of another split is refused).
    #[arg(long, requires = "out")]
    resume: bool,
    /// Run only shard I of N of the blocks (needs --samples: a --rel-error target cannot be
    /// split); combine the shards' folders with `stir merge`.
    #[arg(long, requires = "out", value_parser = super::run::parse_shard)]
    shard: Option<stir::ops::Shard>,
}

/// One row of `stir split --csv` and of `split.csv`.
#[derive(Debug, Clone, Serialize)]
pub struct SplitRow {
    pub beta: f64,
    pub lambda: f64,
    pub run_law: String,
    pub tumble: String,
    pub d_total: f64,
    pub d_total_stderr: f64,
    pub d_rr: f64,
    pub d_rr_stderr: f64,
    pub d_entr: f64,
    pub d_entr_stderr: f64,
    pub residual: f64,
    pub residual_stderr: f64,
    pub near_radius: f64,
    pub samples: u64,
    pub wall_s: f64,
    pub capture_weight: f64,
    pub shell_weight: f64,
    pub d_ride: f64,
    pub d_ride_stderr: f64,
    pub d_ride_lag: f64,
    pub d_ride_lag_stderr: f64,
}

impl SplitRow {
    /// The row of `cfg`'s result `r`.
    pub fn new(cfg: &SplitConfig, r: &SplitResult) -> SplitRow {
        let b = &cfg.model;
        SplitRow {
            beta: b.swimmer.beta,
            lambda: b.run_law.mean(),
            run_law: b.run_law.name().into(),
            tumble: b.tumble.label(),
            d_total: r.d_total.value,
            d_total_stderr: r.d_total.stderr,
            d_rr: r.d_rr.value,
            d_rr_stderr: r.d_rr.stderr,
            d_entr: r.d_entr.value,
            d_entr_stderr: r.d_entr.stderr,
            residual: r.residual.value,
            residual_stderr: r.residual.stderr,
            near_radius: cfg.near_radius,
            samples: r.samples,
            wall_s: r.wall_s,
            capture_weight: r.capture.capture,
            shell_weight: r.capture.shell,
            d_ride: r.d_ride.value,
            d_ride_stderr: r.d_ride.stderr,
            d_ride_lag: r.d_ride_lag.value,
            d_ride_lag_stderr: r.d_ride_lag.stderr,
        }
    }
}

/// The capture weights of the flags (the defaults for `cfg`'s point where not given).
fn capture_flags(a: &SplitArgs, cfg: &SplitConfig) -> Result<CaptureChoice, FlagError> {
    if a.capture.is_none() && a.shell.is_none() && a.shell_width.is_none() {
        return Ok(CaptureChoice::Auto);
    }
    let auto = stir::estimate::split::capture_weights(cfg);
    let w = CaptureWeights {
        capture: a.capture.unwrap_or(auto.capture),
        shell: a.shell.unwrap_or(auto.shell),
        shell_width: a.shell_width.unwrap_or(auto.shell_width),
    };
    let max = CaptureWeights::MAX_TOTAL;
    let bad = |flag, v: f64, rule| FlagError::Value {
        flag,
        value: v.to_string(),
        rule,
    };
    if !(0.0..=max).contains(&w.capture) {
        return Err(bad("--capture", w.capture, "must be a number in [0, 0.9]"));
    }
    if !(0.0..=max).contains(&w.shell) {
        return Err(bad("--shell", w.shell, "must be a number in [0, 0.9]"));
    }
    if w.capture + w.shell > max {
        return Err(bad(
            "--shell",
            w.shell,
            "must be at most 0.9 minus --capture (the radial components keep a tenth)",
        ));
    }
    if !(w.shell_width > 0.0 && w.shell_width < 1.0) {
        return Err(bad(
            "--shell-width",
            w.shell_width,
            "must be a number in (0, 1)",
        ));
    }
    Ok(CaptureChoice::Weights(w))
}

/// A readable summary: the four quantities in units of `nVa⁴` and as fractions of `D_total`.
pub fn summary(cfg: &SplitConfig, r: &SplitResult) -> String {
    let b = &cfg.model;
    let frac = |x: f64| {
        if r.d_total.value != 0.0 {
            format!("{:>8.4}", x / r.d_total.value)
        } else {
            "       —".into()
        }
    };
    let line = |name: &str, e: &stir::stats::Estimate| {
        format!(
            "  {name:<9} = {:>11.5} ± {:<9.3e} {}\n",
            e.value,
            e.stderr,
            frac(e.value)
        )
    };
    let mut s = format!(
        "split: β = {}, λ = {} ({} runs), tumble {}, a = {}, V = {}, R_near = {}, tolerance {:e}\n\
         \x20 (units of n V a⁴; last column: fraction of D_total)\n",
        b.swimmer.beta,
        b.run_law.mean(),
        b.run_law.name(),
        b.tumble.label(),
        b.swimmer.radius,
        b.swimmer.speed,
        cfg.near_radius,
        cfg.tolerance
    );
    s += &line("D_total", &r.d_total);
    s += &line("D_rr", &r.d_rr);
    s += &line("D_entr", &r.d_entr);
    s += &line("residual", &r.residual);
    s += &line("rides", &r.d_ride);
    s += &line("ride lags", &r.d_ride_lag);
    s += &format!(
        "  cost: {} chains ({} lags), {} runs integrated near ({} trapped, {} steps), {:.3} s wall\n",
        r.samples, r.chain, r.near_runs, r.trapped_runs, r.steps, r.wall_s
    );
    s += &format!(
        "  capture: weights {} (closed region), {} (separatrix shell, half-width {}); {} chains \
         drawn, {} runs integrated for them ({} steps)",
        r.capture.capture,
        r.capture.shell,
        r.capture.shell_width,
        r.capture_drawn,
        r.capture_runs,
        r.capture_steps
    );
    s
}

/// `stir split`.
pub fn cmd_split(a: SplitArgs) -> Result<()> {
    let lambda = match (&a.lambda, &a.model.preset) {
        (Some(l), _) => Some(l.clone()),
        (None, Some(_)) => None,
        (None, None) => Some(100.0.into()),
    };
    let mut raw = a
        .model
        .raw_scene("split", lambda, BcName::Unbounded, None)?;
    raw.effects.far_field = Some(Default::default());
    raw.effects.near_field = Some(RawNearField {
        radius: a.near_radius.clone(),
        tolerance: a.tolerance,
    });
    let scene = flags::validate(raw)?;
    let mut cfg = SplitConfig::from_scene(&scene);
    cfg.capture = capture_flags(&a, &cfg)?;
    let work = stir::cost::estimate_split(&cfg, 1);
    super::gate(&work, a.force, "command line")?;
    let progress = |label: &str| {
        let blocks = stir::cost::stop_blocks(&cfg.stop);
        Progress::new(label, "blocks", blocks, a.quiet)
    };
    let r = match &a.out {
        Some(dir) => {
            let opts = super::run::journal_options(&scene, a.quiet, a.resume, a.shard);
            let configs = [cfg.clone()];
            stir::ops::split_header(&scene, &configs, &opts)?;
            let mut out = OutputSet::open_with(dir, a.overwrite)?;
            super::announce(&work, cfg.exec.threads, a.quiet);
            super::run::catch_signals();
            let p = progress(&super::run::shard_label("split", a.shard));
            let file = (out.dir(), stir::ops::journal::JOURNAL_FILE);
            let run = stir::ops::run_split_journaled(&scene, &configs, file, &opts, &p)?;
            p.finish();
            super::run::report_journal(&run, "blocks", a.quiet);
            if run.interrupted {
                return Err(super::run::interrupted_estimate(dir).into());
            }
            let r = run
                .result
                .into_iter()
                .next()
                .context("the split gave no result")?;
            out.write(
                "split.csv",
                &split_csv(&[SplitRow::new(&cfg, &r)], scene.units)?,
            )?;
            super::run::commit_with_scene(out, &scene)?;
            r
        }
        None => {
            super::announce(&work, cfg.exec.threads, a.quiet);
            let p = progress("split");
            let d = stir::driver::Driver::new(cfg.exec.threads)?.progress(&p);
            d.expect(stir::cost::stop_blocks(&cfg.stop));
            let r = estimate_split_on(&cfg, &d, 0);
            p.finish();
            r
        }
    };
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let total = (r.d_total.value, r.d_total.stderr);
    match (a.csv, scene.units) {
        (true, None) => stir::output::write_csv_to(&mut out, &[SplitRow::new(&cfg, &r)])?,
        (true, Some(u)) => {
            let csv = stir::output::csv_of(&[SplitRow::new(&cfg, &r)])?;
            out.write_all(&u.split_csv(&[total], &csv)?)?;
        }
        (false, units) => {
            writeln!(out, "{}", summary(&cfg, &r))?;
            if let Some(u) = units {
                writeln!(out, "{}", u.split_summary(total.0, total.1))?;
            }
        }
    }
    if let Some(dir) = &a.out {
        if let Some(s) = a.shard {
            writeln!(out, "shard {s}: merge the shards with `stir merge`")?;
        }
        if !a.csv {
            writeln!(out, "outputs in {}", dir.display())?;
        }
    }
    Ok(())
}

/// The style of `β`'s curves: pullers in blues, pushers in reds, darker
/// for larger `|β|`, `β = 0` black, so nine β stay apart; `D_entr` solid with filled markers,
/// the residual dashed with open ones.
fn beta_style(beta: f64, betas: &[f64], entr: bool) -> stir::output::Style {
    use stir::output::{Dash, Marker, Style};
    let same_sign: Vec<f64> = betas
        .iter()
        .copied()
        .filter(|b| b.signum() == beta.signum() && *b != 0.0)
        .collect();
    let rank = same_sign.iter().filter(|b| b.abs() < beta.abs()).count();
    let levels = same_sign.len().max(1) as f64;
    // From light (small |β|) to dark (large |β|).
    let t = (rank as f64 + 1.0) / levels;
    let mix = |light: f64, dark: f64| (light + (dark - light) * t).round() as u8;
    let color = if beta == 0.0 {
        (0, 0, 0)
    } else if beta < 0.0 {
        (mix(120.0, 10.0), mix(170.0, 40.0), mix(240.0, 140.0))
    } else {
        (mix(250.0, 130.0), mix(150.0, 0.0), mix(120.0, 10.0))
    };
    Style {
        color,
        marker: Marker::ALL[rank % Marker::ALL.len()],
        filled: entr,
        dash: if entr { Dash::Solid } else { Dash::Dashed },
    }
}

/// One line per point of a `[measure.split]` sweep on standard output.
pub fn print_sweep(
    configs: &[SplitConfig],
    results: &[SplitResult],
    units: Option<stir::units::Scale>,
) {
    for (cfg, r) in configs.iter().zip(results) {
        let row = SplitRow::new(cfg, r);
        println!(
            "β = {:>5}  λ = {:>7}  D_total = {:>10.4} ± {:<8.2e}  D_rr = {:>8.4}  D_entr = {:>8.4}  residual = {:>10.4} ± {:<8.2e}  {:.2} s",
            row.beta, row.lambda, row.d_total, row.d_total_stderr, row.d_rr, row.d_entr,
            row.residual, row.residual_stderr, row.wall_s
        );
        if let Some(u) = units {
            println!("{}", u.split_summary(row.d_total, row.d_total_stderr));
        }
    }
}

/// `split.csv`'s bytes for `rows`, with the physical columns when the scene has `units`.
fn split_csv(rows: &[SplitRow], units: Option<stir::units::Scale>) -> Result<Vec<u8>> {
    let csv = stir::output::csv_of(rows)?;
    match units {
        None => Ok(csv),
        Some(u) => {
            let totals: Vec<(f64, f64)> =
                rows.iter().map(|r| (r.d_total, r.d_total_stderr)).collect();
            Ok(u.split_csv(&totals, &csv)?)
        }
    }
}

/// Stage the splits of `scene` (`configs` and their `results`) in `out`: `split.csv`, and for
/// a `[measure.split]` sweep `split.svg`.
pub fn stage_splits(
    scene: &stir::scene::Scene,
    configs: &[SplitConfig],
    results: &[SplitResult],
    out: &mut stir::output::OutputSet,
) -> Result<()> {
    use stir::output::{ratio_svg, RatioPlot, Series};
    let rows: Vec<SplitRow> = configs
        .iter()
        .zip(results)
        .map(|(c, r)| SplitRow::new(c, r))
        .collect();
    out.write("split.csv", &split_csv(&rows, scene.units)?)?;
    let Some(m) = &scene.measures.split else {
        return Ok(());
    };
    let near_radius = SplitConfig::from_scene(scene).near_radius;
    let mut series = Vec::new();
    for &beta in &m.betas {
        let pts = |f: &dyn Fn(&SplitRow) -> (f64, f64)| -> Vec<(f64, f64, f64)> {
            rows.iter()
                .filter(|r| r.beta == beta && r.d_total != 0.0)
                .map(|r| {
                    let (v, e) = f(r);
                    (
                        r.lambda / scene.swimmer.radius,
                        v / r.d_total,
                        e / r.d_total.abs(),
                    )
                })
                .collect()
        };
        series.push(Series {
            label: format!("β = {beta}: D_entr/D_total"),
            points: pts(&|r| (r.d_entr, r.d_entr_stderr)),
            style: beta_style(beta, &m.betas, true),
        });
        series.push(Series {
            label: format!("β = {beta}: residual/D_total"),
            points: pts(&|r| (r.residual, r.residual_stderr)),
            style: beta_style(beta, &m.betas, false),
        });
    }
    let plot = RatioPlot {
        title: "Entrainment and the rest, as fractions of D_total (open space)".into(),
        x_label: "λ/a".into(),
        y_label: "fraction of D_total".into(),
        log_x: true,
        series,
        hlines: Vec::new(),
        caption: vec![format!(
            "D_total = D_rr + D_entr + residual; R_near = {} a; error bars: one standard error \
             (the fraction's error is that of the numerator).",
            near_radius / scene.swimmer.radius
        )],
    };
    let svg = ratio_svg(&plot).context("drawing split.svg")?;
    out.write("split.svg", svg.as_bytes())?;
    Ok(())
}
