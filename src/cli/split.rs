//! `stir split`: the entrainment–reorientation split in open space.

use std::io::Write;

use anyhow::Result;
use clap::Args;
use serde::Serialize;

use stir::estimate::drr::DrrConfig;
use stir::estimate::split::{
    estimate_split, CaptureChoice, CaptureWeights, EntrainmentSettings, SplitConfig, SplitResult,
};
use stir::scene::raw::{BcName, RawNearField};

use super::flags::{self, FlagError, ModelArgs};

/// `stir split`.
#[derive(Args)]
pub struct SplitArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Mean run length λ (length).
    #[arg(long, default_value_t = 100.0, allow_hyphen_values = true)]
    lambda: f64,
    /// Near radius R_near (length): runs that pass closer are integrated in the full field.
    /// Default 5 a.
    #[arg(long, allow_hyphen_values = true)]
    near_radius: Option<f64>,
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
    /// Start even when the estimated work is beyond the limits (see `stir::cost`).
    #[arg(long)]
    force: bool,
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
        let b = &cfg.base;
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

/// The split's configuration from a validated scene with a near field.
pub fn config_from(scene: &stir::scene::Scene) -> Result<SplitConfig> {
    // The stopping rule and the chain: `[measure.split]`'s, or `[measure.drr]`'s (which the
    // `stir split` flags fill).
    let (stop, chain) = match (&scene.measures.split, &scene.measures.drr) {
        (Some(m), _) => (m.stop, m.chain),
        (None, Some(d)) => (d.stop, d.chain),
        (None, None) => (
            stir::scene::DrrStop::Samples(stir::scene::validate::DEFAULT_DRR_SAMPLES),
            stir::scene::ChainLength::Auto,
        ),
    };
    let base = DrrConfig {
        swimmer: scene.swimmer,
        run_law: scene.run_law,
        tumble: scene.tumble,
        domain: stir::domain::Domain::unbounded(),
        density: scene.suspension.density,
        exclusion: 0.0,
        stop,
        chain,
        seed: scene.settings.seed,
        threads: scene.settings.threads,
    };
    let nf = scene.effects.near_field.unwrap_or(stir::scene::NearField {
        radius: stir::scene::NearField::DEFAULT_RADIUS * scene.swimmer.radius,
        tolerance: stir::scene::NearField::DEFAULT_TOLERANCE,
    });
    Ok(SplitConfig {
        near_radius: nf.radius,
        tolerance: nf.tolerance,
        entrainment: EntrainmentSettings::default_for(scene.swimmer.radius),
        capture: CaptureChoice::Auto,
        base,
    })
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
    let b = &cfg.base;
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
    let mut raw = a
        .model
        .raw_scene("split", Some(a.lambda), BcName::Unbounded, None)?;
    raw.effects.far_field = Some(Default::default());
    raw.effects.near_field = Some(RawNearField {
        radius: a.near_radius,
        tolerance: a.tolerance,
    });
    let scene = flags::validate(raw)?;
    let mut cfg = config_from(&scene)?;
    cfg.capture = capture_flags(&a, &cfg)?;
    super::gate(
        &stir::cost::estimate_split(&cfg, 1),
        a.force,
        "command line",
    )?;
    let r = estimate_split(&cfg)?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if a.csv {
        stir::output::write_csv_to(&mut out, &[SplitRow::new(&cfg, &r)])?;
    } else {
        writeln!(out, "{}", summary(&cfg, &r))?;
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

/// Run a scene's `[measure.split]` sweep: one line per point on stdout, and `split.csv` and
/// `split.svg` staged in `out`.
pub fn run_scene(
    scene: &stir::scene::Scene,
    m: &stir::scene::SplitMeasure,
    out: &mut stir::output::OutputSet,
) -> Result<()> {
    use anyhow::Context;
    use stir::output::{ratio_svg, RatioPlot, Series};
    let base = config_from(scene)?;
    let mut rows = Vec::new();
    for cfg in stir::estimate::split::sweep_configs(&base, m) {
        let r = estimate_split(&cfg)?;
        let row = SplitRow::new(&cfg, &r);
        println!(
            "β = {:>5}  λ = {:>7}  D_total = {:>10.4} ± {:<8.2e}  D_rr = {:>8.4}  D_entr = {:>8.4}  residual = {:>10.4} ± {:<8.2e}  {:.2} s",
            row.beta, row.lambda, row.d_total, row.d_total_stderr, row.d_rr, row.d_entr,
            row.residual, row.residual_stderr, row.wall_s
        );
        rows.push(row);
    }
    out.write("split.csv", &stir::output::csv_of(&rows)?)?;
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
            base.near_radius / scene.swimmer.radius
        )],
    };
    let svg = ratio_svg(&plot).context("drawing split.svg")?;
    out.write("split.svg", svg.as_bytes())?;
    Ok(())
}
