//! `stir split`: the entrainment–reorientation split in open space.

use std::io::Write;

use anyhow::{Context, Result};
use clap::Args;

use stir::estimate::split::{estimate_split_on, CaptureChoice, CaptureWeights, SplitConfig};
use stir::output::OutputSet;
use stir::progress::Progress;
use stir::scene::raw::{BcName, RawNearField, RawQuantity};

use stir::measure::split_out::{split_csv, split_summary, SplitRow};

use super::flags::{self, FlagError, FolderArgs, JournalArgs, ModelArgs};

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
    #[command(flatten)]
    folder: FolderArgs,
    #[command(flatten)]
    journal: JournalArgs,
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

/// The model flags `stir split` takes but does not use are refused rather than ignored: its
/// results are in units of `n V a⁴` (no density) and its near field replaces the exclusion.
fn unused_flags(m: &ModelArgs) -> Result<(), FlagError> {
    let show = |q: &Option<RawQuantity>| q.as_ref().map(|q| q.to_string());
    let unused = [
        (
            "--exclusion",
            show(&m.swimmer.exclusion),
            "stir split does not use it: the near field \
          (--near-radius) replaces the exclusion",
        ),
        (
            "--density",
            show(&m.density),
            "stir split does not use it: its results are in units \
          of n V a⁴",
        ),
        (
            "--volume-fraction",
            show(&m.volume_fraction),
            "stir split does not use it: its \
          results are in units of n V a⁴",
        ),
        (
            "--swimmers",
            m.swimmers.map(|n| n.to_string()),
            "stir split does not use it: the \
          split is in open space, in units of n V a⁴",
        ),
    ];
    match unused.into_iter().find(|u| u.1.is_some()) {
        Some((flag, Some(value), rule)) => Err(FlagError::Value { flag, value, rule }),
        _ => Ok(()),
    }
}

/// `stir split`.
pub fn cmd_split(a: SplitArgs) -> Result<()> {
    unused_flags(&a.model)?;
    let model = a.model.options()?;
    let dir = a.folder.optional(&a.journal)?;
    let (quiet, shard) = (a.model.exec.quiet, a.journal.shard);
    let lambda = model.run_length(a.lambda.clone());
    let mut raw = model.raw_scene("split", lambda, BcName::Unbounded, None);
    raw.effects.far_field = Some(Default::default());
    raw.effects.near_field = Some(RawNearField {
        radius: a.near_radius.clone(),
        tolerance: a.tolerance,
    });
    let scene = flags::validate(raw)?;
    let mut cfg = SplitConfig::from_scene(&scene);
    cfg.capture = capture_flags(&a, &cfg)?;
    let work = stir::cost::estimate_split(&cfg, 1);
    super::gate(&work, a.model.exec.force, "command line")?;
    let progress = |label: &str| {
        let blocks = stir::cost::stop_blocks(&cfg.stop);
        Progress::new(label, "blocks", blocks, quiet)
    };
    let r = match dir {
        Some(dir) => {
            let opts = super::run::journal_options(&scene, quiet, &a.journal);
            let configs = [cfg.clone()];
            stir::ops::split_header(&scene, &configs, &opts)?;
            let mut out = OutputSet::open_with(dir, a.folder.overwrite)?;
            super::announce(&work, cfg.exec.threads, quiet);
            super::run::catch_signals();
            let p = progress(&super::run::shard_label("split", shard));
            let file = (out.dir(), stir::ops::journal::JOURNAL_FILE);
            let run = stir::ops::run_split_journaled(&scene, &configs, file, &opts, &p)?;
            p.finish();
            super::run::report_journal(&run, "blocks", quiet);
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
            super::announce(&work, cfg.exec.threads, quiet);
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
            writeln!(out, "{}", split_summary(&cfg, &r))?;
            if let Some(u) = units {
                writeln!(out, "{}", u.split_summary(total.0, total.1))?;
            }
        }
    }
    if let Some(dir) = dir {
        if let Some(s) = shard {
            writeln!(out, "shard {s}: merge the shards with `stir merge`")?;
        }
        if !a.csv {
            writeln!(out, "outputs in {}", dir.display())?;
        }
    }
    Ok(())
}
