//! `stir cost SCENE`: the accuracy-versus-cost study of the library ([`stir::study`]) run and
//! printed: one line per run as it is measured, then the reference, the speed ratios at equal
//! error and the time step's bias; `cost.csv` and `cost.svg` (error against wall time,
//! log–log) in the output folder.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use stir::numfmt::sig;
use stir::output::{manifest, OutputSet};
use stir::scene;
use stir::study::{CostRow, Study, StudyConfig, StudyError};

use super::flags::{rename, ExecArgs, FlagError, FolderArgs};

/// `stir cost`. Every run uses 1 thread unless `--threads` says otherwise, so that wall times
/// compare methods, not thread counts. The folder defaults to out/<scene name>-cost.
#[derive(Args)]
pub struct CostArgs {
    /// Scene file (TOML, schema v1) with a [measure.msd] table.
    scene: PathBuf,
    /// Wall time per method (s): each method's budget doubles while the next run is expected
    /// to fit (at least two budgets unless the first run alone takes longer).
    #[arg(long, default_value_t = 20.0, allow_hyphen_values = true)]
    seconds: f64,
    /// Time step for time stepping when the scene's [measure.msd.timestep] gives none
    /// (time; default a/(10 V)).
    #[arg(long, allow_hyphen_values = true)]
    dt: Option<f64>,
    #[command(flatten)]
    exec: ExecArgs,
    #[command(flatten)]
    folder: FolderArgs,
}

/// `stir cost`.
pub fn cmd_cost(a: CostArgs) -> Result<()> {
    let label = a.scene.display().to_string();
    let mut scene = scene::load(&a.scene)?;
    let threads = a.exec.threads.unwrap_or(1);
    scene.settings =
        scene::validate::override_run(scene.settings, a.exec.seed, Some(threads), "command line")
            .map_err(rename)?;
    if !(a.seconds.is_finite() && a.seconds > 0.0) {
        return Err(FlagError::Value {
            flag: "--seconds",
            value: a.seconds.to_string(),
            rule: "must be a number of seconds > 0",
        }
        .into());
    }
    let cfg = StudyConfig {
        seconds: a.seconds,
        dt: a.dt,
        force: a.exec.force,
        quiet: a.exec.quiet,
        label,
    };
    let study = Study::new(&scene, cfg).map_err(|e| match e {
        StudyError::TimeStep { dt, .. } => FlagError::Value {
            flag: "--dt",
            value: dt.to_string(),
            rule: "must be a time step in (0, duration]",
        }
        .into(),
        e => anyhow::Error::from(e),
    })?;
    let out_dir = a
        .folder
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{}-cost", scene.name)));
    let mut out = OutputSet::open_with(&out_dir, a.folder.overwrite)?;
    // SIGINT/SIGTERM end the study with exit code 3 and nothing written (the output set is
    // dropped: its staging folder and lock go), as an interrupted estimate.
    super::run::catch_signals();
    let stdout = std::io::stdout();
    let mut failed: Option<std::io::Error> = None;
    let mut say = |r: &CostRow| {
        let line = writeln!(
            stdout.lock(),
            "{:<9} budget {:>9}  D = {} ± {}  wall {} s",
            r.method,
            r.budget,
            sig(r.estimate, 6),
            sig(r.stderr, 3),
            sig(r.wall_s, 3)
        );
        if let Err(e) = line {
            failed.get_or_insert(e);
        }
    };
    let result = study.run(&mut say)?;
    if let Some(e) = failed {
        return Err(e.into());
    }
    for n in &result.notes {
        writeln!(stdout.lock(), "{n}")?;
    }
    out.write("cost.csv", &stir::output::csv_of(&result.rows)?)?;
    let svg = stir::study::plot(&scene, &result, scene.settings.threads)?;
    out.write("cost.svg", svg.as_bytes())?;
    let toml = scene::to_toml(&scene, env!("CARGO_PKG_VERSION"));
    out.commit(&manifest(&scene.name, scene.settings.seed, &toml))?;
    writeln!(stdout.lock(), "outputs in {}", out_dir.display())?;
    Ok(())
}
