//! `stir run [SCENE]`: every measure of a scene, into one output set.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use stir::cost;
use stir::estimate::drr::DrrConfig;
use stir::estimate::scan::{run_sweep_with, DrrRow};
use stir::ops::{JournalOptions, Shard};
use stir::output::{manifest, OutputSet};
use stir::progress::Progress;
use stir::scene::{self, Scene};

use super::drr::{drr_summary, print_sweep, stage_scan};
use super::flags::{self, parse_count, rename};

/// The scene `stir run` uses when no file is given (also `scenarios/quickstart.toml`).
const QUICKSTART: &str = include_str!("../../scenarios/quickstart.toml");

/// `stir run`.
#[derive(Args)]
pub struct RunArgs {
    /// Scene file (TOML, schema v1). Without it, the embedded quickstart scene runs.
    scene: Option<PathBuf>,
    /// Output directory (default: out/<scene name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override the scene's seed.
    #[arg(long, value_parser = parse_count, allow_hyphen_values = true)]
    seed: Option<i64>,
    /// Override the scene's thread count (0 = all cores).
    #[arg(long, value_parser = parse_count, allow_hyphen_values = true)]
    threads: Option<i64>,
    /// No progress report and no work estimate on standard error.
    #[arg(long)]
    quiet: bool,
    /// Start even when the estimated work or memory is beyond the limits (see `stir::cost`).
    #[arg(long)]
    force: bool,
    /// Continue the run journaled in --out: skip the realizations already done (a journal of
    /// another scene, seed, version or shard is refused). Without a journal, start afresh.
    #[arg(long)]
    resume: bool,
    /// Run only shard I of N (1 ≤ I ≤ N): the I-th of N contiguous ranges of realizations;
    /// combine the shards' folders with `stir merge`.
    #[arg(long, value_parser = parse_shard)]
    shard: Option<Shard>,
}

/// `--shard I/N`.
pub fn parse_shard(text: &str) -> Result<Shard, String> {
    Shard::parse(text).ok_or_else(|| format!("{text:?}: must be I/N with integers 1 ≤ I ≤ N"))
}

/// An interrupted run (SIGINT or SIGTERM; exit code 3).
#[derive(Debug, thiserror::Error)]
#[error("interrupted {0}")]
pub struct Interrupted(pub String);

/// The `--resume` command that continues the run `a` into `dir`.
fn resume_command(a: &RunArgs, dir: &std::path::Path) -> String {
    let scene = a
        .scene
        .as_ref()
        .map_or(String::new(), |p| format!("{} ", p.display()));
    let shard = a.shard.map_or(String::new(), |s| format!(" --shard {s}"));
    format!("stir run {scene}--resume --out {}{shard}", dir.display())
}

/// After the estimates that are not journaled: an interruption abandons the run before
/// anything is written (dropping the output set keeps the previous one).
fn check_interrupted(what: &str) -> Result<()> {
    if stir::interrupt::requested() {
        return Err(Interrupted(format!(
            "during {what}: nothing written (only the event engine's realizations are journaled)"
        ))
        .into());
    }
    Ok(())
}

/// What error messages call the scene: its path as given, or the embedded quickstart.
fn label(a: &RunArgs) -> String {
    match &a.scene {
        Some(p) => p.display().to_string(),
        None => EMBEDDED.to_string(),
    }
}

/// The label of the embedded quickstart scene.
const EMBEDDED: &str = "scenarios/quickstart.toml (embedded)";

/// Load the scene (or the embedded quickstart) and apply `--seed` and `--threads`, checked by
/// the scene's own rules.
fn load(a: &RunArgs) -> Result<Scene> {
    let mut scene = match &a.scene {
        Some(p) => scene::load(p)?,
        None => scene::parse_str(QUICKSTART, EMBEDDED)?,
    };
    scene.settings =
        scene::validate::override_run(scene.settings, a.seed, a.threads, "command line")
            .map_err(rename)?;
    Ok(scene)
}

/// `stir run`.
pub fn cmd_run(a: RunArgs) -> Result<()> {
    let scene = load(&a)?;
    let out_dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scene.name));
    let m = &scene.measures;
    if m.scan.is_none() && m.drr.is_none() && m.msd.is_none() && m.split.is_none() {
        writeln!(
            std::io::stdout().lock(),
            "scene {:?} is valid but asks for no measure ([measure.drr], [measure.msd], [measure.scan] or [measure.split])",
            scene.name
        )?;
        return Ok(());
    }
    let label = label(&a);
    if a.shard.is_some()
        && (m.msd.is_none() || m.scan.is_some() || m.drr.is_some() || m.split.is_some())
    {
        return Err(flags::FlagError::ShardMeasures(label).into());
    }
    // [measure.drr] supplies the stopping rule and chain of every point of a sweep. Its
    // configuration (which refuses straight swimmers) and the cost are settled before the
    // output folder is touched.
    let drr = if m.scan.is_some() || m.drr.is_some() {
        Some(DrrConfig::from_scene(&scene).with_context(|| label.clone())?)
    } else {
        None
    };
    // A shard does its share of the work.
    let estimate = match (a.shard, &scene.measures.msd) {
        (Some(shard), Some(msd)) => {
            let mut part = scene.clone();
            if let Some(pm) = part.measures.msd.as_mut() {
                let r = shard.range(msd.realizations);
                pm.realizations = (r.end - r.start).max(1);
            }
            cost::estimate_scene(&part)
        }
        _ => cost::estimate_scene(&scene),
    };
    let estimate = match &m.split {
        // The split's configuration lives with its command; its cost joins the scene's.
        Some(sp) => {
            let cfg = super::split::config_from(&scene).with_context(|| label.clone())?;
            estimate.plus(cost::estimate_split(
                &cfg,
                sp.betas.len() * sp.lambdas.len(),
            ))
        }
        None => estimate,
    };
    super::gate(&estimate, a.force, &label)?;
    let opts = JournalOptions {
        seed: scene.settings.seed,
        threads: scene.settings.threads,
        quiet: a.quiet,
        resume: a.resume,
        shard: a.shard,
    };
    if m.msd.is_some() {
        // A shard count beyond the realizations is refused before the folder is touched.
        stir::ops::header(&scene, &opts)?;
    } else if a.resume && !a.quiet {
        eprintln!(
            "stir: --resume: the scene has no [measure.msd], whose realizations are the only \
             work `stir run` journals; its estimates run whole"
        );
    }
    // Checked, created and locked before any work.
    let mut out = OutputSet::open(&out_dir)?;
    super::announce(&estimate, a.quiet);
    let stdout = std::io::stdout();
    if let (Some(sweep), Some(base)) = (&m.scan, &drr) {
        let total = cost::sweep_blocks(base, sweep);
        let progress = Progress::new(&scene.name, "blocks", total, a.quiet);
        let results = run_sweep_with(base, sweep, &progress)?;
        progress.finish();
        check_interrupted("[measure.scan]")?;
        print_sweep(&results);
        stage_scan(&mut out, sweep, &results)?;
    } else if let Some(cfg) = &drr {
        // The blocks are journaled (journal-drr.stir), so --resume continues them too.
        let progress = Progress::new(&scene.name, "blocks", cost::drr_blocks(cfg), a.quiet);
        let dir = (out.dir(), stir::ops::DRR_JOURNAL_FILE);
        let run = stir::ops::run_blocks_journaled(&scene, cfg, dir, &opts, &progress)?;
        progress.finish();
        if let Some(why) = &run.dropped {
            eprintln!("stir: the drr journal's last record was dropped and is redone: {why}");
        }
        if run.resumed > 0 && !a.quiet {
            eprintln!(
                "stir: resuming: {} [measure.drr] blocks from the journal",
                run.resumed
            );
        }
        if run.interrupted {
            return Err(Interrupted(format!(
                "during [measure.drr]: nothing written but its journal of blocks; continue \
                 with `{}`",
                resume_command(&a, &out_dir)
            ))
            .into());
        }
        let r = run.result;
        writeln!(stdout.lock(), "{}", drr_summary(cfg, &r))?;
        let csv = stir::output::csv_of(&[DrrRow::new(cfg, &r)])?;
        out.write("drr.csv", &csv)?;
    }
    if let Some(sp) = &m.split {
        super::split::run_scene(&scene, sp, &mut out)?;
        check_interrupted("[measure.split]")?;
    }
    let mut interrupted = None;
    if m.msd.is_some() {
        let run = stir::ops::run_journaled(&scene, out.dir(), &opts)?;
        if let Some(why) = &run.dropped {
            eprintln!("stir: the journal's last record was dropped and is redone: {why}");
        }
        if run.resumed > 0 && !a.quiet {
            eprintln!(
                "stir: resuming: {} realizations from {}",
                run.resumed,
                out.dir().join(stir::ops::journal::JOURNAL_FILE).display()
            );
        }
        let r = &run.result;
        for summary in stir::measure::stage_outputs(&scene, r, &mut out)? {
            writeln!(stdout.lock(), "{summary}")?;
        }
        if run.interrupted {
            interrupted = Some(Interrupted(format!(
                "after {} of {} realizations: partial outputs and the journal are in {}; \
                 continue with `{}`",
                r.realizations,
                r.meta.planned,
                out_dir.display(),
                resume_command(&a, &out_dir)
            )));
        }
    } else {
        let toml = scene::to_toml(&scene, env!("CARGO_PKG_VERSION"));
        out.write("scene.toml", toml.as_bytes())?;
    }
    let toml = scene::to_toml(&scene, env!("CARGO_PKG_VERSION"));
    out.commit(&manifest(&scene.name, scene.settings.seed, &toml))?;
    if let Some(i) = interrupted {
        return Err(i.into());
    }
    writeln!(stdout.lock(), "outputs in {}", out_dir.display())?;
    Ok(())
}
