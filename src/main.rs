//! `stir`: the command-line front end. Glue only: parse flags, load and validate scenes through
//! the library, call the estimators and engines, print and write what they return.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};

use stir::estimate::drr::{estimate_drr, DrrConfig, DrrResult};
use stir::estimate::scan::{log_space, run_sweep, DrrRow, Sweep};
use stir::scene::raw::toml_f;
use stir::scene::{self, Scene};

/// The scene `stir run` uses when no file is given (also `scenarios/quickstart.toml`).
const QUICKSTART: &str = include_str!("../scenarios/quickstart.toml");

#[derive(Parser)]
#[command(
    name = "stir",
    version,
    about = "Tracer stirring by run-and-tumble dipole swimmers: fast D_rr estimates and event-driven runs"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run every measure of a scene (default: the embedded quickstart scene).
    Run(RunArgs),
    /// Fast estimate of D_rr (single-run and long-time) for one configuration.
    Drr(DrrArgs),
    /// Sweep D/D_bulk against λ/L (boxes) or λ (open space); writes CSV and SVG.
    Scan(ScanArgs),
    /// Check the closed-form kernels against quadrature of their velocity fields.
    Selfcheck,
}

#[derive(Args)]
struct RunArgs {
    /// Scene file (TOML, schema v1). Without it, the embedded quickstart scene runs.
    scene: Option<PathBuf>,
    /// Output directory (default: out/<scene name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override the scene's seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Override the scene's thread count (0 = all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// Flags shared by `drr` and `scan`; defaults are the paper's (a = V = 1, β = 2).
#[derive(Args, Clone)]
struct ModelArgs {
    /// Dimensionless dipole strength β = κ/(V a²); > 0 pusher, < 0 puller.
    #[arg(long, default_value_t = 2.0, allow_hyphen_values = true)]
    beta: f64,
    /// Swimmer radius a (length).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    radius: f64,
    /// Swimming speed V (length/time).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    speed: f64,
    /// Run-length law: fixed or exponential.
    #[arg(long, default_value = "fixed")]
    run_law: String,
    /// Tumble law: uniform, angle:DEG (fixed turning angle) or cos:G (mean cosine G).
    #[arg(long, default_value = "uniform")]
    tumble: String,
    /// Number density n (1/length³); default 1e-6 unless --volume-fraction or --swimmers.
    #[arg(long, allow_hyphen_values = true)]
    density: Option<f64>,
    /// Volume fraction Φ = (4π/3) a³ n.
    #[arg(long, allow_hyphen_values = true)]
    volume_fraction: Option<f64>,
    /// Swimmer count in the box (n = N / L³).
    #[arg(long, allow_hyphen_values = true)]
    swimmers: Option<i64>,
    /// Exclusion radius ε (length): runs passing within ε of the tracer are left out.
    /// Default: the radius. 0 gives the pure point-dipole model.
    #[arg(long, allow_hyphen_values = true)]
    exclusion: Option<f64>,
    /// Number of sampled chains (default 1e6 unless --rel-error).
    #[arg(long, allow_hyphen_values = true)]
    samples: Option<i64>,
    /// Sample until the relative standard error of D is reached.
    #[arg(long, allow_hyphen_values = true)]
    rel_error: Option<f64>,
    /// Correlation lags in the long-time value: auto or a number.
    #[arg(long, default_value = "auto")]
    chain: String,
    /// Master seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

#[derive(Args)]
struct DrrArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Mean run length λ (length).
    #[arg(long, default_value_t = 100.0, allow_hyphen_values = true)]
    lambda: f64,
    /// Domain: unbounded, periodic or antipodal.
    #[arg(long, default_value = "unbounded")]
    bc: String,
    /// Box side L (length), for periodic and antipodal.
    #[arg(long = "box", allow_hyphen_values = true)]
    box_side: Option<f64>,
    /// Print one CSV row (with header) instead of a summary.
    #[arg(long)]
    csv: bool,
}

#[derive(Args)]
struct ScanArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Box sides L, comma separated; omit for an open-space sweep over λ.
    #[arg(long = "box", value_delimiter = ',', allow_hyphen_values = true)]
    boxes: Vec<f64>,
    /// Box conventions, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "periodic,antipodal")]
    bc: Vec<String>,
    /// Smallest λ/L (boxes) or λ (open space).
    #[arg(long, default_value_t = 0.01, allow_hyphen_values = true)]
    from: f64,
    /// Largest λ/L (boxes) or λ (open space).
    #[arg(long, default_value_t = 10.0, allow_hyphen_values = true)]
    to: f64,
    /// Number of log-spaced points.
    #[arg(long, default_value_t = 13)]
    points: usize,
    /// Output directory for scan.csv and scan.svg.
    #[arg(long, default_value = "out/scan")]
    out: PathBuf,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // A closed pipe (e.g. `stir drr --csv | head`) is not an error.
            if let Some(io) = e.downcast_ref::<std::io::Error>() {
                if io.kind() == std::io::ErrorKind::BrokenPipe {
                    return ExitCode::SUCCESS;
                }
            }
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn dispatch(cli: Cli) -> Result<()> {
    match cli.cmd {
        Cmd::Run(a) => cmd_run(a),
        Cmd::Drr(a) => cmd_drr(a),
        Cmd::Scan(a) => cmd_scan(a),
        Cmd::Selfcheck => cmd_selfcheck(),
    }
}

fn cmd_run(a: RunArgs) -> Result<()> {
    let mut scene = match &a.scene {
        Some(p) => scene::load(p).map_err(anyhow::Error::msg)?,
        None => scene::parse_str(QUICKSTART, "scenarios/quickstart.toml (embedded)")
            .map_err(anyhow::Error::msg)?,
    };
    if let Some(s) = a.seed {
        scene.settings.seed = s;
    }
    if let Some(t) = a.threads {
        scene.settings.threads = t;
    }
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scene.name));
    let mut did = false;
    let stdout = std::io::stdout();
    if let Some(sweep) = &scene.measures.scan {
        // [measure.drr] supplies the stopping rule and chain of every point of the sweep.
        did = true;
        let base = DrrConfig::from_scene(&scene).map_err(anyhow::Error::msg)?;
        let results = run_sweep(&base, sweep);
        print_sweep(&results);
        write_scan(&out, sweep, &results)?;
    } else if scene.measures.drr.is_some() {
        did = true;
        let cfg = DrrConfig::from_scene(&scene).map_err(anyhow::Error::msg)?;
        let r = estimate_drr(&cfg);
        writeln!(stdout.lock(), "{}", drr_summary(&cfg, &r))?;
        std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
        stir::output::write_csv(&out.join("drr.csv"), &[DrrRow::new(&cfg, &r)])
            .with_context(|| format!("writing {}", out.join("drr.csv").display()))?;
    }
    if scene.measures.msd.is_some() {
        did = true;
        run_msd(&scene, &out, a.quiet)?;
    }
    if !did {
        writeln!(
            stdout.lock(),
            "scene {:?} is valid but asks for no measure ([measure.drr] or [measure.msd])",
            scene.name
        )?;
    } else {
        writeln!(stdout.lock(), "outputs in {}", out.display())?;
    }
    Ok(())
}

fn run_msd(scene: &Scene, out: &Path, quiet: bool) -> Result<()> {
    let r = stir::engine::run_msd(scene, scene.settings.seed, scene.settings.threads, quiet)
        .map_err(anyhow::Error::msg)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    stir::engine::write_msd_outputs(scene, &r, out)
        .with_context(|| format!("writing outputs into {}", out.display()))?;
    println!("{}", r.summary_text());
    Ok(())
}

/// Human-readable summary of a D_rr estimate.
fn drr_summary(cfg: &DrrConfig, r: &DrrResult) -> String {
    let se = |x: f64| {
        if x.is_finite() {
            format!("{x:.3e}")
        } else {
            "undefined (needs ≥ 2 samples)".to_string()
        }
    };
    let mut s = String::new();
    let dom = match cfg.domain.side() {
        Some(l) => format!("{} box L = {l}", cfg.domain.boundary().name()),
        None => "unbounded".to_string(),
    };
    s += &format!(
        "D_rr: {dom}, λ = {} ({} runs), tumble {}, β = {}, a = {}, V = {}, n = {:.4e}, ε = {}\n",
        cfg.run_law.mean(),
        cfg.run_law.name(),
        cfg.tumble.label(),
        cfg.swimmer.beta,
        cfg.swimmer.radius,
        cfg.swimmer.speed,
        cfg.density,
        cfg.exclusion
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

/// The scene keys the flags map to, so that flag errors are the scene validator's errors,
/// reported under the flag's name.
const FLAG_KEYS: &[(&str, &str)] = &[
    ("swimmer.run.length", "--lambda"),
    ("swimmer.run.law", "--run-law"),
    ("swimmer.run", "--run-law"),
    ("swimmer.radius", "--radius"),
    ("swimmer.speed", "--speed"),
    ("swimmer.beta", "--beta"),
    ("swimmer.tumble.angle_deg", "--tumble angle:DEG"),
    ("swimmer.tumble.mean_cosine", "--tumble cos:G"),
    ("swimmer.tumble.law", "--tumble"),
    ("domain.bc", "--bc"),
    ("domain.box", "--box"),
    ("suspension.swimmers", "--swimmers"),
    ("suspension.density", "--density"),
    ("suspension.volume_fraction", "--volume-fraction"),
    ("effects.far_field.exclusion", "--exclusion"),
    ("measure.drr.samples", "--samples"),
    ("measure.drr.rel_error", "--rel-error"),
    ("measure.drr.chain", "--chain"),
];

/// Build the scene text of a `drr` invocation and validate it like a scene file.
fn drr_scene_from_flags(
    m: &ModelArgs,
    lambda: f64,
    bc: &str,
    box_side: Option<f64>,
) -> Result<Scene> {
    let mut t = String::from("version = 1\nname = \"drr\"\n[swimmer]\n");
    t += &format!(
        "radius = {}\nspeed = {}\nbeta = {}\n",
        toml_f(m.radius),
        toml_f(m.speed),
        toml_f(m.beta)
    );
    t += &format!(
        "run = {{ law = {:?}, length = {} }}\n",
        m.run_law,
        toml_f(lambda)
    );
    // The flag's own syntax is checked here, so that its errors name the flag's forms (the
    // scene's law names and a TOML syntax error would not); the values' ranges are the scene
    // validator's.
    let number = |form: &str, v: &str| -> Result<String> {
        match v.trim().parse::<f64>() {
            Ok(x) => Ok(toml_f(x)),
            Err(_) => anyhow::bail!("command line: --tumble {form} = {v:?}: not a number"),
        }
    };
    t += &match m.tumble.split_once(':') {
        None if m.tumble == "uniform" => "tumble = { law = \"uniform\" }\n".to_string(),
        Some(("angle", v)) => format!(
            "tumble = {{ law = \"fixed_angle\", angle_deg = {} }}\n",
            number("angle:DEG", v)?
        ),
        Some(("cos", v)) => format!(
            "tumble = {{ law = \"mean_cosine\", mean_cosine = {} }}\n",
            number("cos:G", v)?
        ),
        _ => anyhow::bail!(
            "command line: --tumble = {:?}: unknown tumble law; use uniform, angle:DEG or cos:G",
            m.tumble
        ),
    };
    t += &format!("[domain]\nbc = {bc:?}\n");
    if let Some(l) = box_side {
        t += &format!("box = {}\n", toml_f(l));
    }
    t += "[suspension]\n";
    match (m.density, m.volume_fraction, m.swimmers) {
        (None, None, None) => t += "density = 1e-6\n",
        (d, v, s) => {
            if let Some(d) = d {
                t += &format!("density = {}\n", toml_f(d));
            }
            if let Some(v) = v {
                t += &format!("volume_fraction = {}\n", toml_f(v));
            }
            if let Some(s) = s {
                t += &format!("swimmers = {s}\n");
            }
        }
    }
    t += "[effects]\n";
    match m.exclusion {
        Some(e) => t += &format!("far_field = {{ exclusion = {} }}\n", toml_f(e)),
        None => t += "far_field = {}\n",
    }
    t += "[measure.drr]\n";
    if let Some(s) = m.samples {
        t += &format!("samples = {s}\n");
    }
    if let Some(r) = m.rel_error {
        t += &format!("rel_error = {}\n", toml_f(r));
    }
    t += &match m.chain.parse::<i64>() {
        Ok(n) => format!("chain = {n}\n"),
        Err(_) => format!("chain = {:?}\n", m.chain),
    };
    t += &format!("[run]\nseed = {}\nthreads = {}\n", m.seed, m.threads);
    scene::parse_str(&t, "command line").map_err(|e| {
        let e = e.rename_key(|k| {
            FLAG_KEYS
                .iter()
                .find(|(key, _)| *key == k)
                .map(|(_, flag)| flag.to_string())
        });
        anyhow::Error::msg(e.to_string())
    })
}

fn cmd_drr(a: DrrArgs) -> Result<()> {
    let scene = drr_scene_from_flags(&a.model, a.lambda, &a.bc, a.box_side)?;
    let cfg = DrrConfig::from_scene(&scene).map_err(anyhow::Error::msg)?;
    let r = estimate_drr(&cfg);
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if a.csv {
        stir::output::write_csv_to(&mut out, &[DrrRow::new(&cfg, &r)])?;
    } else {
        writeln!(out, "{}", drr_summary(&cfg, &r))?;
    }
    Ok(())
}

fn cmd_scan(a: ScanArgs) -> Result<()> {
    let (scene, sweep) = if a.boxes.is_empty() {
        let s = drr_scene_from_flags(&a.model, a.from, "unbounded", None)?;
        (
            s,
            Sweep::Unbounded {
                lambdas: log_space(a.from, a.to, a.points),
            },
        )
    } else {
        let first_bc = a.bc.first().map(String::as_str).unwrap_or("periodic");
        let s = drr_scene_from_flags(&a.model, a.from * a.boxes[0], first_bc, Some(a.boxes[0]))?;
        let mut bcs = Vec::new();
        for name in &a.bc {
            let bc = match name.as_str() {
                "periodic" => stir::domain::Boundary::Periodic,
                "antipodal" => stir::domain::Boundary::Antipodal,
                other => anyhow::bail!(
                    "command line: --bc = {other:?}: a box scan takes periodic and/or antipodal"
                ),
            };
            bcs.push(bc);
        }
        for &l in &a.boxes {
            // Validate every box like a scene's domain.box.
            drr_scene_from_flags(&a.model, a.from * l, first_bc, Some(l))?;
        }
        (
            s,
            Sweep::Boxes {
                lambda_over_box: log_space(a.from, a.to, a.points),
                boxes: a.boxes.clone(),
                bcs,
            },
        )
    };
    if !(a.from > 0.0 && a.to >= a.from && a.to.is_finite()) || a.points == 0 {
        anyhow::bail!(
            "command line: --from = {}, --to = {}, --points = {}: need 0 < from ≤ to < ∞ and points ≥ 1",
            a.from,
            a.to,
            a.points
        );
    }
    let base = DrrConfig::from_scene(&scene).map_err(anyhow::Error::msg)?;
    let results = run_sweep(&base, &sweep);
    write_scan(&a.out, &sweep, &results)?;
    print_sweep(&results);
    println!(
        "wrote {}/scan.csv and {}/scan.svg",
        a.out.display(),
        a.out.display()
    );
    Ok(())
}

/// One line per sweep point.
fn print_sweep(results: &[(DrrConfig, DrrResult)]) {
    for (c, r) in results {
        println!(
            "{:>9} L = {:>7}  λ = {:>10.4}  D/D_bulk = {:.5} ± {:.1e}  (single run {:.5})  {:.2} s",
            c.domain.boundary().name(),
            c.domain
                .side()
                .map(|l| l.to_string())
                .unwrap_or_else(|| "∞".into()),
            c.run_law.mean(),
            r.ratio.value,
            r.ratio.stderr,
            r.single_run_ratio.value,
            r.wall_s
        );
    }
}

/// Write `scan.csv` and the `D/D_bulk` plot `scan.svg` into `out`.
fn write_scan(
    out: &Path,
    sweep: &Sweep,
    results: &[(DrrConfig, stir::estimate::drr::DrrResult)],
) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let rows: Vec<DrrRow> = results.iter().map(|(c, r)| DrrRow::new(c, r)).collect();
    stir::output::write_csv(&out.join("scan.csv"), &rows)
        .with_context(|| format!("writing {}", out.join("scan.csv").display()))?;
    let mut series: Vec<(String, stir::output::Points)> = Vec::new();
    for (c, r) in results {
        let label = match c.domain.side() {
            Some(l) => format!("{} L={l}", c.domain.boundary().name()),
            None => "unbounded".to_string(),
        };
        let x = match (sweep, c.domain.side()) {
            (Sweep::Boxes { .. }, Some(l)) => c.run_law.mean() / l,
            _ => c.run_law.mean() / c.swimmer.radius,
        };
        let e = if r.ratio.stderr.is_finite() {
            r.ratio.stderr
        } else {
            0.0
        };
        match series.iter_mut().find(|(l, _)| *l == label) {
            Some((_, pts)) => pts.push((x, r.ratio.value, e)),
            None => series.push((label, vec![(x, r.ratio.value, e)])),
        }
    }
    let (title, xl) = match sweep {
        Sweep::Boxes { .. } => ("D/D_bulk against λ/L (collapse)", "λ/L"),
        Sweep::Unbounded { .. } => ("I(a/λ)/I(0) = D/D_bulk in open space", "λ/a"),
    };
    stir::output::plot_ratio_vs_x(&out.join("scan.svg"), title, xl, "D/D_bulk", &series, true)
        .with_context(|| format!("writing {}", out.join("scan.svg").display()))?;
    Ok(())
}

fn cmd_selfcheck() -> Result<()> {
    let rows = stir::kernel::selfcheck::kernel_selfcheck(1);
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    writeln!(
        out,
        "{:<34} {:<10} {:>12} {:>12} {:>12} {:>7}  ok",
        "case", "kernel", "|closed|", "rel diff", "quad err", "evals"
    )?;
    let mut all_ok = true;
    for r in &rows {
        all_ok &= r.ok();
        writeln!(
            out,
            "{:<34} {:<10} {:>12.5e} {:>12.2e} {:>12.2e} {:>7}  {}",
            r.case,
            r.kernel,
            r.closed_norm,
            r.rel_diff,
            r.quad_rel_error,
            r.evaluations,
            if r.ok() { "yes" } else { "NO" }
        )?;
    }
    if !all_ok {
        anyhow::bail!("kernel self-check failed: a closed form disagrees with quadrature");
    }
    Ok(())
}
