//! `stir pdf`: the time-free prediction of the displacement distribution
//! (`stir::estimate::pdf`), printed as a table or as CSV.

use std::io::Write;

use anyhow::Result;
use clap::Args;

use serde::Serialize;
use stir::scene::error::fmt_num;
use stir::scene::validate::{PDF_X_MAX, PDF_X_MIN};

use stir::driver::Exec;
use stir::estimate::pdf::{
    predict_with, PdfNear, PdfPredictConfig, PdfPredictParams, PdfPrediction,
};
use stir::model::Model;
use stir::output::OutputSet;
use stir::progress::Progress;
use stir::scene::options::ModelOptions;
use stir::scene::raw::{BcName, RawQuantity};
use stir::scene::{DrrStop, Scene};
use stir::units::Kind;

use super::flags::{self, ExecArgs, FlagError, FolderArgs, JournalArgs, SwimmerArgs};

/// Default samples per output time.
pub const DEFAULT_SAMPLES: i64 = 200_000;

/// `stir pdf`.
#[derive(Args)]
pub struct PdfArgs {
    #[command(flatten)]
    swimmer: SwimmerArgs,
    /// Mean run length λ (length); default 100, or the preset's.
    #[arg(long, allow_hyphen_values = true, value_parser = flags::parse_quantity)]
    lambda: Option<RawQuantity>,
    /// Number density n (1/length³, e.g. 1e9/ml).
    #[arg(long, default_value = "1e-6", allow_hyphen_values = true, value_parser = flags::parse_quantity)]
    density: RawQuantity,
    /// Output times, comma-separated (time, ≥ 0), e.g. `--t 100,1000` or `--t 1s,10s`.
    #[arg(
        long,
        value_delimiter = ',',
        required = true,
        allow_hyphen_values = true,
        value_parser = flags::parse_quantity
    )]
    t: Vec<RawQuantity>,
    /// Periodic box side L (length), as the event engine's boxes, with round(n L³) swimmers;
    /// default open space.
    #[arg(long = "box", allow_hyphen_values = true, value_parser = flags::parse_quantity)]
    side: Option<RawQuantity>,
    /// Near radius R (length, > the swimmer radius): runs that pass within R of the tracer
    /// move it in the full squirmer field, trapped rides included, as the engine's
    /// effects.near_field; R replaces the exclusion radius. Rides are sampled on purpose.
    #[arg(long, allow_hyphen_values = true, value_parser = flags::parse_quantity)]
    near_radius: Option<RawQuantity>,
    /// Exclusion horizon T (time, ≥ every --t): the run in progress at t is examined for the
    /// exclusion up to T, as the engine examines runs up to its last output time. Default:
    /// the last --t.
    #[arg(long, allow_hyphen_values = true, value_parser = flags::parse_quantity)]
    horizon: Option<RawQuantity>,
    /// Thresholds x (length), comma-separated; default 8 per decade around the core.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, value_parser = flags::parse_quantity)]
    x: Option<Vec<RawQuantity>>,
    /// Samples per output time (default 2e5).
    #[arg(long, allow_hyphen_values = true, value_parser = flags::parse_count)]
    samples: Option<i64>,
    /// Print the characteristic function `log φ_t(q)` instead of the exceedances.
    #[arg(long)]
    phi: bool,
    /// Print CSV (with header) instead of a table.
    #[arg(long)]
    csv: bool,
    #[command(flatten)]
    exec: ExecArgs,
    #[command(flatten)]
    folder: FolderArgs,
    #[command(flatten)]
    journal: JournalArgs,
}

/// One row of `stir pdf --csv`: a value below the inversion's floor
/// ([`stir::estimate::pdf::P_FLOOR`]) is an empty cell, and `note` says so.
#[derive(Debug, Clone, Serialize)]
pub struct PdfRow {
    pub t: f64,
    pub x: f64,
    pub p_x: Option<f64>,
    pub p_x_stderr: Option<f64>,
    pub density: Option<f64>,
    pub density_stderr: Option<f64>,
    pub note: String,
}

/// One row of `stir pdf --near-radius R --csv`: a [`PdfRow`] and the single-jump rates of the
/// three contributions (`stir::estimate::pdf::PredRow::rates`).
#[derive(Debug, Clone, Serialize)]
pub struct PdfNearRow {
    pub t: f64,
    pub x: f64,
    pub p_x: Option<f64>,
    pub p_x_stderr: Option<f64>,
    pub density: Option<f64>,
    pub density_stderr: Option<f64>,
    pub rate_far: f64,
    pub rate_far_stderr: f64,
    pub rate_close: f64,
    pub rate_close_stderr: f64,
    pub rate_rides: f64,
    pub rate_rides_stderr: f64,
    pub note: String,
}

/// The rows of a near-field prediction.
pub fn near_rows(p: &PdfPrediction) -> Vec<PdfNearRow> {
    p.times
        .iter()
        .flat_map(|tp| {
            tp.rows.iter().map(move |r| {
                let (pe, d) = (r.exceed_resolved(), r.density_resolved());
                let z = stir::stats::Estimate {
                    value: 0.0,
                    stderr: 0.0,
                };
                let [f, c, ride] = r.rates.unwrap_or([z; 3]);
                PdfNearRow {
                    t: tp.t,
                    x: r.x,
                    p_x: pe.map(|e| e.value),
                    p_x_stderr: pe.map(|e| e.stderr),
                    density: d.map(|e| e.value),
                    density_stderr: d.map(|e| e.stderr),
                    rate_far: f.value,
                    rate_far_stderr: f.stderr,
                    rate_close: c.value,
                    rate_close_stderr: c.stderr,
                    rate_rides: ride.value,
                    rate_rides_stderr: ride.stderr,
                    note: floor_note(r),
                }
            })
        })
        .collect()
}

/// The CSV of a prediction's rows: [`PdfNearRow`]s with the near field, else [`PdfRow`]s.
pub fn prediction_csv(p: &PdfPrediction, near: bool) -> Result<Vec<u8>> {
    Ok(if near {
        stir::output::csv_of(&near_rows(p))?
    } else {
        stir::output::csv_of(&rows(p))?
    })
}

/// What `note` (and the console) says of a row's values below the floor; empty when both are
/// resolved.
fn floor_note(r: &stir::estimate::pdf::PredRow) -> String {
    let f = fmt_num(r.floor);
    match (r.exceed_resolved(), r.density_resolved()) {
        (Some(_), Some(_)) => String::new(),
        (None, _) => format!("p_x and x·density below the floor {f}"),
        (Some(_), None) => format!("x·density below the floor {f}"),
    }
}

/// One row of `stir pdf --phi --csv`.
#[derive(Debug, Clone, Serialize)]
pub struct PhiRow {
    pub t: f64,
    pub q: f64,
    pub log_phi: f64,
    pub log_phi_stderr: f64,
}

fn value_error(flag: &'static str, value: String, rule: &'static str) -> anyhow::Error {
    FlagError::Value { flag, value, rule }.into()
}

/// The prediction's scene (its model) and configuration from the flags, validated (exit
/// code 2 on bad input).
pub fn config(a: &PdfArgs) -> Result<(Scene, PdfPredictConfig)> {
    let model = ModelOptions {
        density: Some(a.density.clone()),
        samples: Some(a.samples.unwrap_or(DEFAULT_SAMPLES)),
        ..a.swimmer.options(&a.exec)?
    };
    let (bc, side) = match &a.side {
        Some(l) => (BcName::Periodic, Some(l.clone())),
        None => (BcName::Unbounded, None),
    };
    let mut raw = model.raw_scene("pdf", model.run_length(a.lambda.clone()), bc, side);
    if let Some(r) = &a.near_radius {
        // As a scene's effects.near_field: the same checks (R > a), and R becomes the far
        // field's exclusion radius (with --exclusion refused).
        raw.effects.near_field = Some(stir::scene::raw::RawNearField {
            radius: Some(r.clone()),
            tolerance: None,
        });
    }
    let scene = flags::validate(raw)?;
    let t_flag = flags::flag_values(&scene, "--t", &a.t, Kind::Time)?;
    let x_flag = match &a.x {
        Some(x) => Some(flags::flag_values(&scene, "--x", x, Kind::Length)?),
        None => None,
    };
    let horizon_flag = match &a.horizon {
        Some(h) => {
            Some(flags::flag_values(&scene, "--horizon", std::slice::from_ref(h), Kind::Time)?[0])
        }
        None => None,
    };
    for &t in &t_flag {
        if !(t.is_finite() && (0.0..=1e12).contains(&t)) {
            return Err(value_error(
                "--t",
                fmt_num(t),
                "each time must be a finite number in [0, 1e12]",
            ));
        }
    }
    let mut times = t_flag;
    times.sort_by(f64::total_cmp);
    times.dedup();
    let t_last = *times.last().expect("clap requires --t");
    let horizon = horizon_flag.unwrap_or(t_last);
    if !(horizon.is_finite() && horizon >= t_last && horizon <= 1e12) {
        return Err(value_error(
            "--horizon",
            fmt_num(horizon),
            "must be a finite number ≥ the last --t (and ≤ 1e12)",
        ));
    }
    if let Some(xs) = &x_flag {
        // The bounds of the scene's `measure.pdf.exceed`, in radii.
        let radius = scene.swimmer.radius;
        let (lo, hi) = (PDF_X_MIN * radius, PDF_X_MAX * radius);
        if let Some(x) = xs
            .iter()
            .find(|x| !(x.is_finite() && **x >= lo && **x <= hi))
        {
            return Err(value_error(
                "--x",
                fmt_num(*x),
                "each threshold must be a length in [1e-9·radius, 1e6·radius], as \
                 measure.pdf.exceed",
            ));
        }
    }
    let samples = match scene.measures.drr.map(|d| d.stop) {
        Some(DrrStop::Samples(n)) => n,
        _ => DEFAULT_SAMPLES as u64,
    };
    let near = scene.effects.near_field.map(|n| PdfNear {
        radius: n.radius,
        tolerance: n.tolerance,
        lift_body_starts: false,
        capture: PdfNear::default_capture(&scene.swimmer, &scene.run_law),
    });
    let cfg = PdfPredictConfig {
        model: Model::from_scene(&scene),
        params: PdfPredictParams {
            times,
            horizon,
            near,
            samples,
            thresholds: x_flag,
        },
        exec: Exec::from_scene(&scene),
    };
    Ok((scene, cfg))
}

/// The characteristic-function rows of a prediction.
pub fn phi_rows(p: &PdfPrediction) -> Vec<PhiRow> {
    p.times
        .iter()
        .flat_map(|tp| {
            tp.q.iter().zip(&tp.log_phi).map(move |(&q, l)| PhiRow {
                t: tp.t,
                q,
                log_phi: l.value,
                log_phi_stderr: l.stderr,
            })
        })
        .collect()
}

/// Stage a prediction's `prediction.csv` (exceedances and densities, the rows of
/// `stir pdf --csv`) and `log_phi.csv` (those of `stir pdf --phi --csv`) in `out`.
pub fn stage_prediction(out: &mut OutputSet, p: &PdfPrediction, near: bool) -> Result<()> {
    out.write("prediction.csv", &prediction_csv(p, near)?)?;
    out.write("log_phi.csv", &stir::output::csv_of(&phi_rows(p))?)?;
    Ok(())
}

/// The prediction journaled in `dir` (`--out`): `None` for a shard, whose folder then holds
/// its journal and scene only.
fn predict_journaled(
    a: &PdfArgs,
    scene: &Scene,
    cfg: &PdfPredictConfig,
    work: &stir::cost::WorkEstimate,
    dir: &std::path::Path,
) -> Result<Option<PdfPrediction>> {
    let quiet = a.exec.quiet;
    let opts = super::run::journal_options(scene, quiet, &a.journal);
    stir::ops::pdf_header(scene, cfg, &opts)?;
    let mut out = OutputSet::open_with(dir, a.folder.overwrite)?;
    super::announce(work, cfg.exec.threads, quiet || a.csv);
    super::run::catch_signals();
    let label = super::run::shard_label("pdf", a.journal.shard);
    let units = stir::estimate::pdf::units(cfg);
    let progress = Progress::new(&label, "groups", units, quiet);
    let file = (out.dir(), stir::ops::journal::JOURNAL_FILE);
    let run = stir::ops::run_pdf_journaled(scene, cfg, file, &opts, &progress)?;
    progress.finish();
    super::run::report_journal(&run, "groups", quiet);
    if run.interrupted {
        return Err(super::run::interrupted_estimate(dir).into());
    }
    let Some(p) = run.result else {
        super::run::commit_with_scene(out, scene)?;
        if let Some(s) = a.journal.shard {
            println!(
                "shard {s} of the prediction in {}: merge the shards' folders with `stir merge`",
                dir.display()
            );
        }
        return Ok(None);
    };
    stage_prediction(&mut out, &p, cfg.params.near.is_some())?;
    super::run::commit_with_scene(out, scene)?;
    Ok(Some(p))
}

/// The exceedance rows of a prediction.
pub fn rows(p: &PdfPrediction) -> Vec<PdfRow> {
    p.times
        .iter()
        .flat_map(|tp| {
            tp.rows.iter().map(move |r| {
                let (p, d) = (r.exceed_resolved(), r.density_resolved());
                PdfRow {
                    t: tp.t,
                    x: r.x,
                    p_x: p.map(|e| e.value),
                    p_x_stderr: p.map(|e| e.stderr),
                    density: d.map(|e| e.value),
                    density_stderr: d.map(|e| e.stderr),
                    note: floor_note(r),
                }
            })
        })
        .collect()
}

/// `stir pdf`.
pub fn cmd_pdf(a: PdfArgs) -> Result<()> {
    let (scene, cfg) = config(&a)?;
    let work = stir::cost::estimate_pdf_predict(&cfg);
    super::gate(&work, a.exec.force, "command line")?;
    let p = match a.folder.optional(&a.journal)? {
        Some(dir) => match predict_journaled(&a, &scene, &cfg, &work, dir)? {
            Some(p) => p,
            None => return Ok(()),
        },
        None => {
            super::announce(&work, cfg.exec.threads, a.exec.quiet || a.csv);
            let groups = stir::estimate::pdf::units(&cfg);
            let progress = Progress::new("pdf", "groups", groups, a.exec.quiet);
            let p = predict_with(&cfg, &progress)?;
            progress.finish();
            p
        }
    };
    print_prediction(&a, &cfg, &p, scene.units)
}

/// The prediction on standard output: a table or CSV, of the exceedances or of `log φ`;
/// `units`, the scene's physical scale, is named in the table's header.
fn print_prediction(
    a: &PdfArgs,
    cfg: &PdfPredictConfig,
    p: &PdfPrediction,
    units: Option<stir::units::Scale>,
) -> Result<()> {
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if a.phi {
        return print_phi(&mut out, p, a.csv);
    }
    if a.csv {
        out.write_all(&prediction_csv(p, cfg.params.near.is_some())?)?;
        return Ok(());
    }
    print_header(&mut out, cfg, units)?;
    for tp in &p.times {
        print_time(&mut out, cfg, tp)?;
    }
    writeln!(
        out,
        "cost: {:.3} s wall, {:.3e} samples/s",
        p.wall_s,
        p.samples_per_s()
    )?;
    Ok(())
}

/// `stir pdf --phi`: `log φ_t(q)` as a table, or as CSV.
fn print_phi(out: &mut impl Write, p: &PdfPrediction, csv: bool) -> Result<()> {
    let rows = phi_rows(p);
    if csv {
        stir::output::write_csv_to(out, &rows)?;
        return Ok(());
    }
    writeln!(
        out,
        "{:>10} {:>12} {:>13} {:>10}",
        "t", "q", "log φ", "stderr"
    )?;
    for r in &rows {
        writeln!(
            out,
            "{:>10} {:>12.4e} {:>13.5e} {:>10.2e}",
            r.t, r.q, r.log_phi, r.log_phi_stderr
        )?;
    }
    Ok(())
}

/// The table's header: the model, the units and the near field.
fn print_header(
    out: &mut impl Write,
    cfg: &PdfPredictConfig,
    units: Option<stir::units::Scale>,
) -> Result<()> {
    let m = &cfg.model;
    let domain = match m.domain.side() {
        Some(l) => format!("periodic box L = {l}"),
        None => "open space".into(),
    };
    writeln!(
        out,
        "pdf: β = {}, λ = {} ({} runs), tumble {}, n = {:e}, ε = {}, {domain}, exclusion horizon {}",
        m.swimmer.beta,
        m.run_law.mean(),
        m.run_law.name(),
        m.tumble.label(),
        m.density,
        m.exclusion,
        cfg.params.horizon
    )?;
    if let Some(u) = units {
        writeln!(
            out,
            "  (swimmer units: lengths, x and σ_x in a, times in a/V, n in 1/a³; {u})"
        )?;
    }
    if let Some(nf) = &cfg.params.near {
        writeln!(
            out,
            "  near field: runs within R = {} move the tracer in the full field (R replaces ε), \
             tolerance {:e}; capture weight {} (rides drawn on purpose). rate far / close / \
             rides: swimmers per tracer that alone move it by |Δx| > x, by what their path did \
             (far field only / close passes / a ride); no floor",
            nf.radius, nf.tolerance, nf.capture
        )?;
    }
    Ok(())
}

/// The table of one output time: its variance and counts, then one row per threshold, values
/// below the inversion's floor shown as such.
fn print_time(
    out: &mut impl Write,
    cfg: &PdfPredictConfig,
    tp: &stir::estimate::pdf::TimePrediction,
) -> Result<()> {
    writeln!(
        out,
        "t = {}: σ_x² = {:.5e} ± {:.2e} ({} samples, {} runs, {} excluded; {} q points, φ(q_max) = {:.1e})",
        tp.t,
        tp.var_x.value,
        tp.var_x.stderr,
        tp.samples,
        tp.runs,
        tp.excluded_runs,
        tp.q.len(),
        tp.phi_top
    )?;
    let near = tp.near_field();
    if near {
        let n = &tp.near;
        writeln!(
            out,
            "  near runs {}, rides {}, integrator steps {}; capture draws {} ({} void), their \
             extra integrations {}",
            n.near_runs, n.rides, n.steps, n.drawn, n.void, n.capture_runs
        )?;
    }
    write!(
        out,
        "  {:>12} {:>13} {:>10} {:>13} {:>10}",
        "x", "P(|Δx|>x)", "stderr", "density", "stderr"
    )?;
    if near {
        write!(out, " {:>19} {:>19} {:>19}", "rate far", "close", "rides")?;
    }
    writeln!(out)?;
    let mut below = false;
    for r in &tp.rows {
        let cell = |e: Option<stir::stats::Estimate>| match e {
            Some(e) => format!("{:>13.5e} {:>10.2e}", e.value, e.stderr),
            None => format!("{:>13} {:>10}", format!("<{}", fmt_num(r.floor)), ""),
        };
        let (p, d) = (r.exceed_resolved(), r.density_resolved());
        below |= p.is_none() || d.is_none();
        write!(out, "  {:>12.4e} {} {}", r.x, cell(p), cell(d))?;
        for e in r.rates.iter().flatten() {
            write!(out, " {:>19}", format!("{:.4e}±{:.1e}", e.value, e.stderr))?;
        }
        writeln!(out)?;
    }
    if below {
        writeln!(
            out,
            "  <{f}: below the inversion's floor (P < {f}, or x·density < {f} for the \
             density): not resolved{}",
            match (cfg.params.thresholds.is_none(), near) {
                (true, false) => "; the default grid stops at the first such threshold",
                (true, true) => {
                    "; the default grid reaches 2λ, then stops at the first such threshold"
                }
                (false, _) => "",
            },
            f = fmt_num(stir::estimate::pdf::P_FLOOR)
        )?;
    }
    Ok(())
}
