//! `stir run [SCENE]`: every measure of a scene, into one output set.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use stir::ops::{JournalOptions, Shard};
use stir::output::{manifest, OutputSet};
use stir::progress::Progress;
use stir::scene::{self, Scene};

use super::flags::{rename, ExecArgs, FolderArgs, JournalArgs};

/// The scene `stir run` uses when no file is given (also `scenarios/quickstart.toml`).
const QUICKSTART: &str = include_str!("../../scenarios/quickstart.toml");

/// `stir run`.
#[derive(Args)]
pub struct RunArgs {
    /// Scene file (TOML, schema v1). Without it, the embedded quickstart scene runs.
    scene: Option<PathBuf>,
    #[command(flatten)]
    exec: ExecArgs,
    #[command(flatten)]
    folder: FolderArgs,
    #[command(flatten)]
    journal: JournalArgs,
}

pub use stir::error::Interrupted;

/// The `--resume` command that continues the run `a` into `dir`.
fn resume_command(a: &RunArgs, dir: &std::path::Path) -> String {
    let scene = a
        .scene
        .as_ref()
        .map_or(String::new(), |p| format!("{} ", p.display()));
    let shard = a
        .journal
        .shard
        .map_or(String::new(), |s| format!(" --shard {s}"));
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
        scene::validate::override_run(scene.settings, a.exec.seed, a.exec.threads, "command line")
            .map_err(rename)?;
    Ok(scene)
}

/// How a journaled run of `scene` (seed and threads resolved) runs.
pub fn journal_options(scene: &Scene, quiet: bool, journal: &JournalArgs) -> JournalOptions {
    JournalOptions {
        seed: scene.settings.seed,
        threads: scene.settings.threads,
        quiet,
        resume: journal.resume,
        shard: journal.shard,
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

/// `stir run`: a loop over the scene's measures ([`stir::ops::measures_of`]), each run with
/// its journal in the output folder and staged into one output set.
pub fn cmd_run(a: RunArgs) -> Result<()> {
    let scene = load(&a)?;
    let quiet = a.exec.quiet;
    let out_dir = a
        .folder
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scene.name));
    let label = label(&a);
    let opts = journal_options(&scene, quiet, &a.journal);
    let mut measures = stir::ops::measures_of(&scene, &opts).with_context(|| label.clone())?;
    if measures.is_empty() {
        writeln!(
            std::io::stdout().lock(),
            "scene {:?} is valid but asks for no measure ([measure.drr], [measure.msd], [measure.scan] or [measure.split])",
            scene.name
        )?;
        return Ok(());
    }
    let work = stir::ops::work_of(&scene, &measures, opts.shard);
    super::gate(&work, a.exec.force, &label)?;
    // Checked, created and locked before any work.
    let mut out = OutputSet::open_with(&out_dir, a.folder.overwrite)?;
    super::announce(&work, scene.settings.threads, quiet);
    let resume = resume_command(&a, &out_dir);
    let progress_label = shard_label(&scene.name, opts.shard);
    let stdout = std::io::stdout();
    let mut interrupted = None;
    for m in measures.iter_mut() {
        let (unit, total) = m.units();
        let progress = Progress::new(&progress_label, unit, total, quiet);
        let o = m.run(&scene, out.dir(), &opts, &progress)?;
        progress.finish();
        if let Some(why) = &o.dropped {
            eprintln!("stir: the journal's last record was dropped and is redone: {why}");
        }
        if o.resumed > 0 && !quiet {
            eprintln!(
                "stir: resuming: {} {} from the journal {}",
                o.resumed,
                // Blocks are named by their table (a scene may have several measures of
                // blocks); realizations are the engine's alone.
                match unit {
                    "realizations" => unit.to_string(),
                    _ => format!("{} {unit}", m.table()),
                },
                out.dir().join(m.journal_file()).display()
            );
        }
        if o.interrupted && !m.stages_partial() {
            return Err(Interrupted(format!(
                "during {}: nothing written but its journal of blocks; continue with `{resume}`",
                m.table()
            ))
            .into());
        }
        for line in m.stage(&scene, &opts, &mut out)? {
            writeln!(stdout.lock(), "{line}")?;
        }
        if let (true, Some((done, planned))) = (o.interrupted, o.kept) {
            interrupted = Some(Interrupted(format!(
                "after {done} of {planned} {unit}: partial outputs and the journal are in {}; \
                 continue with `{resume}`",
                out_dir.display(),
            )));
            // No measure starts after an interruption; the partial set is committed.
            break;
        }
    }
    if scene.measures.msd.is_none() {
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
