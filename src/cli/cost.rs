//! `stir cost SCENE`: every method the scene supports at increasing budgets, side by side:
//! the fast estimator (`drr`, samples), the event engine (`events`, realizations) and time
//! stepping (`timestep`, realizations at one step). Writes `cost.csv` and `cost.svg` (error
//! against wall time, log–log) and prints the speed ratios at equal error
//! (`stir::timestep::compare`).

use std::io::Write;
use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use stir::cost;
use stir::domain::Boundary;
use stir::engine::{run_msd, MsdResult};
use stir::estimate::drr::{estimate_drr, DrrConfig};
use stir::numfmt::sig;
use stir::output::{manifest, msd_svg, MsdPlot, OutputSet, Series, Style};
use stir::scene::{self, ChainLength, DrrMeasure, DrrStop, MsdMethod, Scene};
use stir::timestep::compare::{paired_difference, set_bias, speed_ratio, CostRow};

use super::flags::{parse_count, rename, FlagError};

/// `stir cost`.
#[derive(Args)]
pub struct CostArgs {
    /// Scene file (TOML, schema v1) with a [measure.msd] table.
    scene: PathBuf,
    /// Output directory for cost.csv and cost.svg (default: out/<scene name>-cost).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write into the output folder even when it holds files that no stir run wrote there
    /// (outputs replace files of the same name; nothing else is touched).
    #[arg(long)]
    overwrite: bool,
    /// Worker threads for every run (default 1, so that wall times compare methods, not
    /// thread counts; 0 = all cores).
    #[arg(long, default_value_t = 1, value_parser = parse_count, allow_hyphen_values = true)]
    threads: i64,
    /// Override the scene's seed.
    #[arg(long, value_parser = super::flags::parse_seed, allow_hyphen_values = true)]
    seed: Option<i64>,
    /// Wall time per method (s): each method's budget doubles while the next run is expected
    /// to fit (at least two budgets unless the first run alone takes longer).
    #[arg(long, default_value_t = 20.0, allow_hyphen_values = true)]
    seconds: f64,
    /// Time step for time stepping when the scene's [measure.msd.timestep] gives none
    /// (time; default a/(10 V)).
    #[arg(long, allow_hyphen_values = true)]
    dt: Option<f64>,
    /// No progress report.
    #[arg(long)]
    quiet: bool,
    /// Start runs whose estimated work is beyond the limits (see `stir::cost`).
    #[arg(long)]
    force: bool,
}

/// The fast estimator's first budget (samples).
const DRR_FIRST: u64 = 4096;
/// The engine's and time stepping's first budget (realizations).
const MSD_FIRST: u64 = 2;

/// `stir cost`.
pub fn cmd_cost(a: CostArgs) -> Result<()> {
    let label = a.scene.display().to_string();
    let mut scene = scene::load(&a.scene)?;
    scene.settings =
        scene::validate::override_run(scene.settings, a.seed, Some(a.threads), "command line")
            .map_err(rename)?;
    if !(a.seconds.is_finite() && a.seconds > 0.0) {
        return Err(FlagError::Value {
            flag: "--seconds",
            value: a.seconds.to_string(),
            rule: "must be a number of seconds > 0",
        }
        .into());
    }
    let Some(msd) = scene.measures.msd.clone() else {
        anyhow::bail!(stir::engine::EngineError::NoMsdMeasure);
    };
    if msd.fit.is_none() {
        return Err(stir::scene::SceneError::Rule {
            file: label.clone(),
            key: "measure.msd.fit".into(),
            message: "stir cost compares the long-time D: give fit = [t_min, t_max]".into(),
        }
        .into());
    }
    let scene_dt = match msd.method {
        MsdMethod::Timestep { dt } => Some(dt),
        MsdMethod::Events => None,
    };
    let dt = match a.dt.or(scene_dt) {
        Some(dt) if dt.is_finite() && dt > 0.0 && dt <= msd.duration => dt,
        Some(dt) => {
            return Err(FlagError::Value {
                flag: "--dt",
                value: dt.to_string(),
                rule: "must be a time step in (0, duration]",
            }
            .into())
        }
        None => 0.1 * scene.swimmer.radius / scene.swimmer.speed,
    };
    let ctx = Ctx {
        label: &label,
        force: a.force,
        quiet: a.quiet,
        seconds: a.seconds,
    };
    let methods: Vec<(&str, MsdMethod)> = {
        let mut m = vec![("events", MsdMethod::Events)];
        if scene.domain.boundary() == Boundary::Periodic {
            m.push(("timestep", MsdMethod::Timestep { dt }));
        }
        m
    };
    // The fast estimator: the far-field model of the event engine without other effects.
    let fx = scene.effects;
    let drr_base = if fx.far_field.is_some() && fx.near_field.is_none() && fx.thermal.is_none() {
        drr_config(&scene, 1).ok()
    } else {
        None
    };
    // Every method's first budget (and the time step's check at dt/2) is gated before any
    // work: a study that would be refused half-way is refused at once.
    if let Some(base) = &drr_base {
        let mut cfg = base.clone();
        cfg.stop = DrrStop::Samples(DRR_FIRST);
        cost::check(&cost::estimate_drr(&cfg), ctx.force, ctx.label)?;
    }
    for (_, method) in &methods {
        ctx.gate(&scene, *method, MSD_FIRST)?;
    }
    if methods.len() > 1 {
        ctx.gate(&scene, MsdMethod::Timestep { dt: 0.5 * dt }, 4)?;
    }
    let out_dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{}-cost", scene.name)));
    let mut out = OutputSet::open_with(&out_dir, a.overwrite)?;
    // SIGINT/SIGTERM end the study with exit code 3 and nothing written (the output set is
    // dropped: its staging folder and lock go), as an interrupted estimate.
    super::run::catch_signals();
    let stdout = std::io::stdout();
    let mut rows: Vec<CostRow> = Vec::new();
    let say = |r: &CostRow| -> std::io::Result<()> {
        writeln!(
            stdout.lock(),
            "{:<9} budget {:>9}  D = {} ± {}  wall {} s",
            r.method,
            r.budget,
            sig(r.estimate, 6),
            sig(r.stderr, 3),
            sig(r.wall_s, 3)
        )
    };
    if let Some(base) = drr_base {
        {
            ctx.ladder(DRR_FIRST, |n| {
                let mut cfg = base.clone();
                cfg.stop = DrrStop::Samples(n);
                let w = cost::estimate_drr(&cfg);
                cost::check(&w, ctx.force, ctx.label)?;
                let r = estimate_drr(&cfg)?;
                let row = CostRow {
                    method: "drr".into(),
                    budget: n,
                    estimate: r.d.value,
                    stderr: r.d.stderr,
                    bias: 0.0,
                    wall_s: r.wall_s,
                };
                say(&row)?;
                rows.push(row.clone());
                Ok(row.wall_s)
            })?;
        }
    }
    let mut at4: Option<MsdResult> = None;
    for (name, method) in methods {
        ctx.ladder(MSD_FIRST, |r| {
            let res = ctx.msd(&scene, method, r)?;
            let Some(f) = res.fit else {
                anyhow::bail!(
                    "{label}: [measure.msd] gives no long-time fit (set fit = [t_min, t_max] \
                     with at least two output times inside)"
                );
            };
            let row = CostRow {
                method: name.into(),
                budget: r,
                estimate: f.d,
                stderr: f.d_stderr.unwrap_or(f64::NAN),
                bias: 0.0,
                wall_s: res.meta.wall_s,
            };
            say(&row)?;
            rows.push(row.clone());
            if name == "timestep" && r == 4 {
                at4 = Some(res);
            }
            Ok(row.wall_s)
        })?;
    }
    rows.retain(|r| r.stderr.is_finite() && r.estimate.is_finite() && r.wall_s.is_finite());
    let reference = set_bias(&mut rows);
    let mut notes = Vec::new();
    if let Some(i) = reference {
        let r = &rows[i];
        notes.push(format!(
            "reference D = {} ± {} ({} at budget {}); bias = estimate − reference",
            sig(r.estimate, 6),
            sig(r.stderr, 2),
            r.method,
            r.budget
        ));
    }
    for (fast, slow) in [
        ("events", "timestep"),
        ("drr", "timestep"),
        ("drr", "events"),
    ] {
        if let Some(x) = speed_ratio(&rows, fast, slow) {
            notes.push(format!(
                "speed ratio at equal error, {fast} against {slow}: {}×",
                sig(x, 3)
            ));
        }
    }
    // The step's own bias: the same four realizations at dt and dt/2 (paired).
    if let Some(coarse) = &at4 {
        let fine = ctx.msd(&scene, MsdMethod::Timestep { dt: 0.5 * dt }, 4)?;
        interrupted()?;
        if let Some(d) = paired_difference(coarse, &fine) {
            let d_ref = fine.fit.map_or(f64::NAN, |f| f.d);
            notes.push(format!(
                "time-step bias: D(dt = {}) − D(dt/2) = {} ± {} (paired, 4 realizations; \
                 {} of D; a second-order scheme's bias at dt is ≈ 4/3 of it)",
                sig(dt, 3),
                sig(d.value, 3),
                sig(d.stderr, 2),
                pct(d.value / d_ref)
            ));
        }
    }
    for n in &notes {
        writeln!(stdout.lock(), "{n}")?;
    }
    out.write("cost.csv", &stir::output::csv_of(&rows)?)?;
    out.write(
        "cost.svg",
        plot(&scene, &rows, &notes, a.threads)?.as_bytes(),
    )?;
    let toml = scene::to_toml(&scene, env!("CARGO_PKG_VERSION"));
    out.commit(&manifest(&scene.name, scene.settings.seed, &toml))?;
    writeln!(stdout.lock(), "outputs in {}", out_dir.display())?;
    Ok(())
}

/// The study's error once SIGINT or SIGTERM has come (a run it was in stopped early, so its
/// row would be wrong).
fn interrupted() -> Result<()> {
    if stir::interrupt::requested() {
        return Err(super::run::Interrupted(
            "stir cost: nothing written (a study has no journal; run it again)".into(),
        )
        .into());
    }
    Ok(())
}

/// A ratio as a signed percentage.
fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{}%", sig(100.0 * x, 2))
    } else {
        "n/a".into()
    }
}

/// What every run of one `stir cost` shares.
struct Ctx<'a> {
    label: &'a str,
    force: bool,
    quiet: bool,
    seconds: f64,
}

impl Ctx<'_> {
    /// Run `f` at budgets `b0, 2 b0, 4 b0, …` while the next run (about twice the last) is
    /// expected to fit in the time left of `seconds`; at least two budgets unless the first
    /// alone takes longer. `f` returns its wall time.
    fn ladder(&self, b0: u64, mut f: impl FnMut(u64) -> Result<f64>) -> Result<()> {
        let (mut b, mut used, mut runs) = (b0, 0.0, 0);
        loop {
            let wall = f(b)?;
            interrupted()?;
            used += wall;
            runs += 1;
            let fits = used + 2.0 * wall <= self.seconds;
            if !(fits || (runs < 2 && wall < self.seconds)) || b > u64::MAX / 4 {
                return Ok(());
            }
            b *= 2;
        }
    }

    /// `scene`'s `[measure.msd]` alone, with `method` and `r` realizations.
    fn msd_scene(scene: &Scene, method: MsdMethod, r: u64) -> Scene {
        let mut s = scene.clone();
        if let Some(m) = s.measures.msd.as_mut() {
            m.method = method;
            m.realizations = r;
        }
        s.measures.drr = None;
        s.measures.scan = None;
        s.measures.split = None;
        s
    }

    /// Refuse (unless forced) when `method` with `r` realizations is beyond the limits.
    fn gate(&self, scene: &Scene, method: MsdMethod, r: u64) -> Result<()> {
        let s = Self::msd_scene(scene, method, r);
        Ok(cost::check(
            &cost::estimate_msd(&s),
            self.force,
            self.label,
        )?)
    }

    /// `scene`'s `[measure.msd]` with `method` and `r` realizations, gated by its cost.
    fn msd(&self, scene: &Scene, method: MsdMethod, r: u64) -> Result<MsdResult> {
        self.gate(scene, method, r)?;
        let s = Self::msd_scene(scene, method, r);
        Ok(run_msd(
            &s,
            s.settings.seed,
            s.settings.threads,
            self.quiet,
        )?)
    }
}

/// The fast estimator of `scene` (its `[measure.drr]` chain, or the automatic one), `n`
/// samples.
fn drr_config(scene: &Scene, n: u64) -> Result<DrrConfig> {
    let mut s = scene.clone();
    let chain = s.measures.drr.map_or(ChainLength::Auto, |d| d.chain);
    s.measures.drr = Some(DrrMeasure {
        stop: DrrStop::Samples(n),
        chain,
    });
    Ok(DrrConfig::from_scene(&s)?)
}

/// `cost.svg`: error against wall time, one line per method.
fn plot(scene: &Scene, rows: &[CostRow], notes: &[String], threads: i64) -> Result<String> {
    let series: Vec<Series> = ["drr", "events", "timestep"]
        .iter()
        .enumerate()
        .filter_map(|(i, m)| {
            let pts: Vec<(f64, f64, f64)> = rows
                .iter()
                .filter(|r| r.method == *m && r.wall_s > 0.0 && r.error() > 0.0)
                .map(|r| (r.wall_s, r.error(), 0.0))
                .collect();
            (!pts.is_empty()).then(|| Series {
                label: match *m {
                    "drr" => "fast estimator (drr), budget = samples".to_string(),
                    "events" => "event engine, budget = realizations".to_string(),
                    _ => "time stepping, budget = realizations".to_string(),
                },
                points: pts,
                style: Style::auto(i),
            })
        })
        .collect();
    let threads = match threads {
        0 => "all cores".to_string(),
        1 => "1 thread".to_string(),
        n => format!("{n} threads"),
    };
    let p = MsdPlot {
        title: format!("Error of D against wall time: {}", scene.name),
        x_label: format!("wall time (s, {threads})"),
        y_label: "error √(σ² + bias²) of D (length²/time)".to_string(),
        d_unit: "length²/time".to_string(),
        series,
        references: Vec::new(),
        fit: None,
        caption: notes.to_vec(),
    };
    Ok(msd_svg(&p)?)
}
