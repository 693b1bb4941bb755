//! `stir run [SCENE]`: every measure of a scene, into one output set.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use stir::cost;
use stir::estimate::drr::DrrConfig;
use stir::estimate::scan::DrrRow;
use stir::estimate::split::{self, SplitConfig};
use stir::ops::{JournalOptions, Shard};
use stir::output::{manifest, OutputSet};
use stir::progress::Progress;
use stir::scene::{self, Scene};

use super::drr::{drr_summary, print_sweep, stage_scan};
use super::flags::{parse_count, rename};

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
    /// Write into the output folder even when it holds files that no stir run wrote there
    /// (outputs replace files of the same name; nothing else is touched).
    #[arg(long)]
    overwrite: bool,
    /// Continue the run journaled in --out: skip the realizations and blocks already done (a
    /// journal of another scene, seed, version or shard is refused). Without a journal, start
    /// afresh.
    #[arg(long)]
    resume: bool,
    /// Run only shard I of N (1 ≤ I ≤ N): the I-th of N contiguous ranges of each measure's
    /// realizations or blocks (a relative-error target cannot be split); combine the shards'
    /// folders with `stir merge`.
    #[arg(long, value_parser = parse_shard)]
    shard: Option<Shard>,
}

/// `--shard I/N`.
pub fn parse_shard(text: &str) -> Result<Shard, String> {
    Shard::parse(text).ok_or_else(|| format!("{text:?}: must be I/N with integers 1 ≤ I ≤ N"))
}

pub use stir::error::Interrupted;

/// The `--resume` command that continues the run `a` into `dir`.
fn resume_command(a: &RunArgs, dir: &std::path::Path) -> String {
    let scene = a
        .scene
        .as_ref()
        .map_or(String::new(), |p| format!("{} ", p.display()));
    let shard = a.shard.map_or(String::new(), |s| format!(" --shard {s}"));
    format!("stir run {scene}--resume --out {}{shard}", dir.display())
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

/// How a journaled run of `scene` (seed and threads resolved) runs.
pub fn journal_options(
    scene: &Scene,
    quiet: bool,
    resume: bool,
    shard: Option<Shard>,
) -> JournalOptions {
    JournalOptions {
        seed: scene.settings.seed,
        threads: scene.settings.threads,
        quiet,
        resume,
        shard,
    }
}

/// Route SIGINT and SIGTERM to the interruption flag (`stir::interrupt`), or warn.
pub fn catch_signals() {
    if let Err(e) = stir::interrupt::install() {
        eprintln!("stir: warning: cannot catch SIGINT/SIGTERM: {e}");
    }
}

/// A progress label with the shard.
pub fn shard_label(label: &str, shard: Option<Shard>) -> String {
    match shard {
        Some(s) => format!("{label} [shard {s}]"),
        None => label.to_string(),
    }
}

/// Say on standard error what a journaled estimate found in its journal.
pub fn report_journal<R>(run: &stir::ops::Journaled<R>, units: &str, quiet: bool) {
    if let Some(why) = &run.dropped {
        eprintln!("stir: the journal's last record was dropped and is redone: {why}");
    }
    if run.resumed > 0 && !quiet {
        eprintln!("stir: resuming: {} {units} from the journal", run.resumed);
    }
}

/// The error of an estimate journaled in `dir` and interrupted: nothing is written but the
/// journal (dropping the output set keeps the previous one).
pub fn interrupted_estimate(dir: &std::path::Path) -> Interrupted {
    Interrupted(format!(
        "the journal is in {}; continue with the same command and --resume",
        dir.display()
    ))
}

/// Write `scene.toml` (the resolved scene) into `out` and commit it with its manifest.
pub fn commit_with_scene(mut out: OutputSet, scene: &Scene) -> Result<()> {
    let toml = scene::to_toml(scene, env!("CARGO_PKG_VERSION"));
    out.write("scene.toml", toml.as_bytes())?;
    out.commit(&manifest(&scene.name, scene.settings.seed, &toml))?;
    Ok(())
}

/// The estimates of a scene, resolved and checked before the output folder is touched.
struct Estimates {
    /// `[measure.scan]` (its stopping rule and chain from `[measure.drr]`).
    scan: Option<(DrrConfig, stir::scene::Sweep)>,
    /// `[measure.drr]` alone.
    drr: Option<DrrConfig>,
    /// `[measure.split]`'s points.
    split: Option<Vec<SplitConfig>>,
}

impl Estimates {
    /// The scene's estimates, with their journal headers checked for `opts` (a shard of a
    /// relative-error target, more shards than blocks).
    fn of(scene: &Scene, label: &str, opts: &JournalOptions) -> Result<Estimates> {
        let m = &scene.measures;
        let context = || label.to_string();
        // [measure.drr] supplies the stopping rule and chain of every point of a sweep. Its
        // configuration refuses straight swimmers.
        let drr = if m.scan.is_some() || m.drr.is_some() {
            Some(DrrConfig::from_scene(scene).with_context(context)?)
        } else {
            None
        };
        let (scan, drr) = match (&m.scan, drr) {
            (Some(sweep), Some(base)) => {
                stir::ops::scan_header(scene, &base, sweep, opts).with_context(context)?;
                (Some((base, sweep.clone())), None)
            }
            (_, Some(cfg)) => {
                stir::ops::block_header(scene, &cfg, opts).with_context(context)?;
                (None, Some(cfg))
            }
            _ => (None, None),
        };
        let split = match &m.split {
            Some(_) => {
                let configs = split::configs_of_scene(scene);
                stir::ops::split_header(scene, &configs, opts).with_context(context)?;
                Some(configs)
            }
            None => None,
        };
        Ok(Estimates { scan, drr, split })
    }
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
    let opts = journal_options(&scene, a.quiet, a.resume, a.shard);
    let est = Estimates::of(&scene, &label, &opts)?;
    if m.msd.is_some() {
        // A shard count beyond the realizations is refused before the folder is touched.
        stir::ops::header(&scene, &opts)?;
    }
    let work = estimate(&scene, &est, a.shard);
    super::gate(&work, a.force, &label)?;
    // Checked, created and locked before any work.
    let mut out = OutputSet::open_with(&out_dir, a.overwrite)?;
    super::announce(&work, scene.settings.threads, a.quiet);
    let resume = resume_command(&a, &out_dir);
    run_estimates(&scene, &est, &opts, &mut out, &resume)?;
    let stdout = std::io::stdout();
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
                 continue with `{resume}`",
                r.realizations,
                r.meta.planned,
                out_dir.display(),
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

/// The work of `scene`'s measures: a shard does its share of the realizations (the
/// estimates are counted whole).
fn estimate(scene: &Scene, est: &Estimates, shard: Option<Shard>) -> cost::WorkEstimate {
    let w = match (shard, &scene.measures.msd) {
        (Some(shard), Some(msd)) => {
            let mut part = scene.clone();
            if let Some(pm) = part.measures.msd.as_mut() {
                let r = shard.range(msd.realizations);
                pm.realizations = (r.end - r.start).max(1);
            }
            cost::estimate_scene(&part)
        }
        _ => cost::estimate_scene(scene),
    };
    match est.split.as_deref() {
        Some(configs @ [first, ..]) => w.plus(cost::estimate_split(first, configs.len())),
        _ => w,
    }
}

/// Run the scene's estimates, each with its journal in the output folder, staging their
/// outputs in `out` (a shard stages only the partial `[measure.drr]`: the points of a sweep
/// need every shard). An interruption stops the run with nothing written but the journals.
fn run_estimates(
    scene: &Scene,
    est: &Estimates,
    opts: &JournalOptions,
    out: &mut OutputSet,
    resume: &str,
) -> Result<()> {
    let quiet = opts.quiet;
    let label = shard_label(&scene.name, opts.shard);
    let interrupted = |what: &str| {
        Interrupted(format!(
            "during {what}: nothing written but its journal of blocks; continue with `{resume}`"
        ))
    };
    let shard_note = |what: &str| {
        if let Some(s) = opts.shard {
            println!("shard {s} of {what}: merge the shards' folders with `stir merge`");
        }
    };
    if let Some((base, sweep)) = &est.scan {
        let progress = Progress::new(&label, "blocks", cost::sweep_blocks(base, sweep), quiet);
        let dir = (out.dir(), stir::ops::SCAN_JOURNAL_FILE);
        let run = stir::ops::run_scan_journaled(scene, (base, sweep), dir, opts, &progress)?;
        progress.finish();
        report_journal(&run, "[measure.scan] blocks", quiet);
        if run.interrupted {
            return Err(interrupted("[measure.scan]").into());
        }
        if opts.shard.is_some() {
            shard_note("[measure.scan]");
        } else {
            print_sweep(&run.result);
            stage_scan(out, sweep, &run.result)?;
        }
    }
    if let Some(cfg) = &est.drr {
        let progress = Progress::new(&label, "blocks", cost::drr_blocks(cfg), quiet);
        let dir = (out.dir(), stir::ops::DRR_JOURNAL_FILE);
        let run = stir::ops::run_blocks_journaled(scene, cfg, dir, opts, &progress)?;
        progress.finish();
        report_journal(&run, "[measure.drr] blocks", quiet);
        if run.interrupted {
            return Err(interrupted("[measure.drr]").into());
        }
        shard_note("[measure.drr] (drr.csv holds the shard's blocks)");
        let r = &run.result;
        let stdout = std::io::stdout();
        writeln!(stdout.lock(), "{}", drr_summary(cfg, r))?;
        let mut csv = stir::output::csv_of(&[DrrRow::new(cfg, r)])?;
        if let Some(u) = scene.units {
            writeln!(stdout.lock(), "{}", u.drr_summary(r))?;
            csv = u.drr_csv(&[r], &csv)?;
        }
        out.write("drr.csv", &csv)?;
    }
    if let Some(configs) = &est.split {
        let per = configs.first().map_or(0, |c| cost::stop_blocks(&c.stop));
        let progress = Progress::new(&label, "blocks", per * configs.len() as u64, quiet);
        let dir = (out.dir(), stir::ops::SPLIT_JOURNAL_FILE);
        let run = stir::ops::run_split_journaled(scene, configs, dir, opts, &progress)?;
        progress.finish();
        report_journal(&run, "[measure.split] blocks", quiet);
        if run.interrupted {
            return Err(interrupted("[measure.split]").into());
        }
        if opts.shard.is_some() {
            shard_note("[measure.split]");
        } else {
            super::split::print_sweep(configs, &run.result, scene.units);
            super::split::stage_splits(scene, configs, &run.result, out)?;
        }
    }
    Ok(())
}
