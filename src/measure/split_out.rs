//! What the split's measure prints and writes (`stir split`, `[measure.split]`): the
//! summary of one point, the lines of a sweep, `split.csv` and the sweep's `split.svg`.

use std::io;

use serde::Serialize;

use super::drr_out::io_error;
use crate::estimate::split::{SplitConfig, SplitResult};
use crate::output::OutputError;

/// One row of `stir split --csv` and of `split.csv`.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SplitRow {
    /// The dipole strength β.
    pub beta: f64,
    /// The mean run length λ (length).
    pub lambda: f64,
    /// The run-length law.
    pub run_law: String,
    /// The tumble law.
    pub tumble: String,
    /// `D_total` (units of `nVa⁴`).
    pub d_total: f64,
    /// Its standard error.
    pub d_total_stderr: f64,
    /// `D_rr`, the far-field reorientation part.
    pub d_rr: f64,
    /// Its standard error.
    pub d_rr_stderr: f64,
    /// `D_entr`, the entrainment part.
    pub d_entr: f64,
    /// Its standard error.
    pub d_entr_stderr: f64,
    /// `D_total − D_rr − D_entr`.
    pub residual: f64,
    /// Its standard error.
    pub residual_stderr: f64,
    /// The near-field radius `R_near` (length).
    pub near_radius: f64,
    /// Chains.
    pub samples: u64,
    /// Wall time (s).
    pub wall_s: f64,
    /// The capture component's weight in the proposal.
    pub capture_weight: f64,
    /// The separatrix-shell component's weight.
    pub shell_weight: f64,
    /// The rides' term `V_c⟨s²⟩/6⟨s⟩`.
    pub d_ride: f64,
    /// Its standard error.
    pub d_ride_stderr: f64,
    /// The rides' lag terms (rides continued across tumbles).
    pub d_ride_lag: f64,
    /// Its standard error.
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

/// A readable summary: the four quantities in units of `nVa⁴` and as fractions of `D_total`.
pub fn split_summary(cfg: &SplitConfig, r: &SplitResult) -> String {
    let b = &cfg.model;
    let frac = |x: f64| {
        if r.d_total.value != 0.0 {
            format!("{:>8.4}", x / r.d_total.value)
        } else {
            "       —".into()
        }
    };
    let line = |name: &str, e: &crate::stats::Estimate| {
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

/// `split.svg` of a sweep's `rows` over `betas`: two panels on one `λ/a` axis (`radius` =
/// `a`), `D_entr/D_total` above and `residual/D_total` below, one series per β in each, styled
/// by [`Style::signed`](crate::output::Style::signed) (β and −β share a shape; pullers open and
/// dashed), so the legend has one entry per β.
pub fn split_plot(
    rows: &[SplitRow],
    betas: &[f64],
    radius: f64,
    near_radius: f64,
) -> crate::output::PanelPlot {
    use crate::output::{PanelPlot, RatioPanel, Series, Style};
    // Legend order, two columns: pullers left, pushers right, one |β| a row, β = 0 last.
    let mut order: Vec<f64> = betas.to_vec();
    order.sort_by(|a, b| {
        ((*a == 0.0), a.abs(), *a)
            .partial_cmp(&((*b == 0.0), b.abs(), *b))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let panel = |y_label: &str, part: &dyn Fn(&SplitRow) -> (f64, f64)| RatioPanel {
        y_label: y_label.to_string(),
        series: order
            .iter()
            .map(|&beta| Series {
                label: format!("β = {beta}"),
                points: rows
                    .iter()
                    .filter(|r| r.beta == beta && r.d_total != 0.0)
                    .map(|r| {
                        let (v, e) = part(r);
                        (r.lambda / radius, v / r.d_total, e / r.d_total.abs())
                    })
                    .collect(),
                style: Style::signed(beta, betas),
            })
            .collect(),
        hlines: Vec::new(),
    };
    PanelPlot {
        title: "Entrainment and the rest, as fractions of D_total (open space)".into(),
        x_label: "λ/a (run length / swimmer radius)".into(),
        log_x: true,
        panels: vec![
            panel("D_entr / D_total", &|r| (r.d_entr, r.d_entr_stderr)),
            panel("residual / D_total", &|r| (r.residual, r.residual_stderr)),
        ],
        caption: vec![format!(
            "D_total = D_rr + D_entr + residual; R_near = {} a. Pushers (β > 0) filled \
                 markers and solid lines, pullers (β < 0) open markers and dashed lines, the \
                 same shape for β and −β; the fraction's error is that of the numerator.",
            near_radius / radius
        )],
    }
}

/// One line per point of a `[measure.split]` sweep (what `stir run` prints).
pub fn sweep_lines(
    configs: &[SplitConfig],
    results: &[SplitResult],
    units: Option<crate::units::Scale>,
) -> Vec<String> {
    let mut lines = Vec::new();
    for (cfg, r) in configs.iter().zip(results) {
        let row = SplitRow::new(cfg, r);
        lines.push(format!(
            "β = {:>5}  λ = {:>7}  D_total = {:>10.4} ± {:<8.2e}  D_rr = {:>8.4}  D_entr = {:>8.4}  residual = {:>10.4} ± {:<8.2e}  {:.2} s",
            row.beta, row.lambda, row.d_total, row.d_total_stderr, row.d_rr, row.d_entr,
            row.residual, row.residual_stderr, row.wall_s
        ));
        if let Some(u) = units {
            lines.push(u.split_summary(row.d_total, row.d_total_stderr));
        }
    }
    lines
}

/// `split.csv`'s bytes for `rows`, with the physical columns when the scene has `units`.
pub fn split_csv(rows: &[SplitRow], units: Option<crate::units::Scale>) -> io::Result<Vec<u8>> {
    let csv = crate::output::csv_of(rows)?;
    match units {
        None => Ok(csv),
        Some(u) => {
            let totals: Vec<(f64, f64)> =
                rows.iter().map(|r| (r.d_total, r.d_total_stderr)).collect();
            u.split_csv(&totals, &csv)
        }
    }
}

/// Stage the splits of `scene` (`configs` and their `results`) in `out`: `split.csv`, and for
/// a `[measure.split]` sweep `split.svg`.
pub fn stage_splits(
    scene: &crate::scene::Scene,
    configs: &[SplitConfig],
    results: &[SplitResult],
    out: &mut crate::output::OutputSet,
) -> Result<(), OutputError> {
    let rows: Vec<SplitRow> = configs
        .iter()
        .zip(results)
        .map(|(c, r)| SplitRow::new(c, r))
        .collect();
    let csv = split_csv(&rows, scene.units).map_err(io_error("format split.csv", out.dir()))?;
    out.write("split.csv", &csv)?;
    let Some(m) = &scene.measures.split else {
        return Ok(());
    };
    let near_radius = SplitConfig::from_scene(scene).near_radius;
    let plot = split_plot(&rows, &m.betas, scene.swimmer.radius, near_radius);
    let svg = crate::output::panels_svg(&plot).map_err(io_error("draw split.svg", out.dir()))?;
    out.write("split.svg", svg.as_bytes())?;
    Ok(())
}
