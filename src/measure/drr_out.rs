//! What the fast estimator's measures print and write: the summary of one `D_rr` estimate
//! (`stir drr`, `[measure.drr]`) and its `drr.csv`, and the lines, `scan.csv` and `scan.svg`
//! of a sweep (`stir scan`, `[measure.scan]`).

use std::path::Path;

use crate::estimate::drr::{DrrConfig, DrrResult};
use crate::estimate::scan::{DrrRow, Sweep};
use crate::numfmt::sig;
use crate::output::{csv_of, OutputError, OutputSet};
use crate::scene::Scene;

/// An [`OutputError::Io`] for `what` in the folder `dir`.
pub(crate) fn io_error(
    what: &'static str,
    dir: &Path,
) -> impl FnOnce(std::io::Error) -> OutputError {
    let path = dir.display().to_string();
    move |source| OutputError::Io { path, what, source }
}

/// Stage `drr.csv` for the estimate `r` of `cfg` (with the physical columns when `scene` has
/// units) and return the summary lines to print.
pub fn stage_drr(
    scene: &Scene,
    cfg: &DrrConfig,
    r: &DrrResult,
    out: &mut OutputSet,
) -> Result<Vec<String>, OutputError> {
    let mut lines = vec![drr_summary(cfg, r)];
    let mut csv = csv_of(&[DrrRow::new(cfg, r)]).map_err(io_error("format drr.csv", out.dir()))?;
    if let Some(u) = scene.units {
        lines.push(u.drr_summary(r));
        csv = u
            .drr_csv(&[r], &csv)
            .map_err(io_error("format drr.csv", out.dir()))?;
    }
    out.write("drr.csv", &csv)?;
    Ok(lines)
}

/// Human-readable summary of a D_rr estimate.
pub fn drr_summary(cfg: &DrrConfig, r: &DrrResult) -> String {
    let se = |x: f64| {
        if x.is_finite() {
            format!("{x:.3e}")
        } else {
            "undefined (needs ≥ 2 samples)".to_string()
        }
    };
    let mut s = String::new();
    let m = &cfg.model;
    let dom = match m.domain.side() {
        Some(l) => format!("{} box L = {}", m.domain.boundary().name(), sig(l, 6)),
        None => "unbounded".to_string(),
    };
    s += &format!(
        "D_rr: {dom}, λ = {} ({} runs), tumble {}, β = {}, a = {}, V = {}, n = {:.4e}, ε = {}\n",
        sig(m.run_law.mean(), 6),
        m.run_law.name(),
        m.tumble.label(),
        sig(m.swimmer.beta, 6),
        sig(m.swimmer.radius, 6),
        sig(m.swimmer.speed, 6),
        m.density,
        sig(m.exclusion, 6)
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
    for w in &r.warnings {
        s += &format!("\n  warning: {w}");
    }
    s
}

/// One line per sweep point (what `stir scan` and `stir run` print).
pub fn sweep_lines(results: &[(DrrConfig, DrrResult)]) -> Vec<String> {
    results
        .iter()
        .map(|(c, r)| {
            let m = &c.model;
            format!(
            "{:>9} L = {:>7}  λ = {:>10}  D/D_bulk = {:.5} ± {:.1e}  (single run {:.5})  {:.2} s",
            m.domain.boundary().name(),
            m.domain
                .side()
                .map(|l| sig(l, 6))
                .unwrap_or_else(|| "∞".into()),
            sig(m.run_law.mean(), 5),
            r.ratio.value,
            r.ratio.stderr,
            r.single_run_ratio.value,
            r.wall_s
        )
        })
        .collect()
}

/// Stage `scan.csv` and the `D/D_bulk` plot `scan.svg` in the output set `out`.
pub fn stage_scan(
    out: &mut OutputSet,
    sweep: &Sweep,
    results: &[(DrrConfig, DrrResult)],
) -> Result<(), OutputError> {
    let rows: Vec<DrrRow> = results.iter().map(|(c, r)| DrrRow::new(c, r)).collect();
    let csv = csv_of(&rows).map_err(io_error("format scan.csv", out.dir()))?;
    out.write("scan.csv", &csv)?;
    let plot = scan_plot(sweep, results);
    let svg = crate::output::ratio_svg(&plot).map_err(io_error("draw scan.svg", out.dir()))?;
    out.write("scan.svg", svg.as_bytes())?;
    Ok(())
}

/// One curve of `scan.svg`: a convention, a box side (`None`: open space) and its points.
type ScanGroup = (&'static str, Option<f64>, Vec<crate::output::Point>);

/// The points of a sweep grouped by (convention, box side), in the order first met.
fn scan_groups(sweep: &Sweep, results: &[(DrrConfig, DrrResult)]) -> Vec<ScanGroup> {
    let mut groups: Vec<ScanGroup> = Vec::new();
    for (c, r) in results {
        let m = &c.model;
        let key = (m.domain.boundary().name(), m.domain.side());
        let x = match (sweep, m.domain.side()) {
            (Sweep::Boxes { .. }, Some(l)) => m.run_law.mean() / l,
            _ => m.run_law.mean() / m.swimmer.radius,
        };
        let e = if r.ratio.stderr.is_finite() {
            r.ratio.stderr
        } else {
            0.0
        };
        match groups.iter_mut().find(|g| (g.0, g.1) == key) {
            Some(g) => g.2.push((x, r.ratio.value, e)),
            None => groups.push((key.0, key.1, vec![(x, r.ratio.value, e)])),
        }
    }
    groups
}

/// Two curves coincide when they share at least one λ/L and agree within 3σ at each.
fn coincide(a: &[crate::output::Point], b: &[crate::output::Point]) -> bool {
    let mut shared = 0;
    for p in a {
        for q in b.iter().filter(|q| (q.0 - p.0).abs() <= 1e-9 * p.0.abs()) {
            shared += 1;
            if (p.1 - q.1).abs() > 3.0 * p.2.hypot(q.2) {
                return false;
            }
        }
    }
    shared > 0
}

/// `scan.svg`: one series per (convention, box side), coloured by convention, with marker and
/// dash by box so that the curves of different L stay visible where they coincide; the caption
/// says whether they collapse onto one g(λ/L).
fn scan_plot(sweep: &Sweep, results: &[(DrrConfig, DrrResult)]) -> crate::output::RatioPlot {
    let groups = scan_groups(sweep, results);
    let mut bcs: Vec<&str> = Vec::new();
    let mut sides: Vec<f64> = Vec::new();
    for (bc, side, _) in &groups {
        if !bcs.contains(bc) {
            bcs.push(bc);
        }
        if let Some(l) = side.filter(|l| !sides.contains(l)) {
            sides.push(l);
        }
    }
    let collapse = sides.len() > 1
        && groups.iter().all(|(bc, _, pts)| {
            groups
                .iter()
                .filter(|g| g.0 == *bc)
                .all(|g| coincide(pts, &g.2))
        });
    let series = groups
        .iter()
        .map(|(bc, side, pts)| {
            let g = bcs.iter().position(|b| b == bc).unwrap_or(0);
            let m = side
                .and_then(|l| sides.iter().position(|s| *s == l))
                .unwrap_or(0);
            let label = match side {
                Some(l) if collapse && m > 0 => {
                    format!("{bc}, L = {l} (coincides with L = {})", sides[0])
                }
                Some(l) => format!("{bc}, L = {l}"),
                None => "open space (unbounded)".to_string(),
            };
            crate::output::Series {
                label,
                points: pts.clone(),
                style: crate::output::Style::grouped(g, m),
            }
        })
        .collect();
    let (title, x_label) = match sweep {
        Sweep::Boxes { .. } if collapse => (
            "D/D_bulk against λ/L (collapse)",
            "λ/L (run length / box side)",
        ),
        Sweep::Boxes { .. } => ("D/D_bulk against λ/L", "λ/L (run length / box side)"),
        Sweep::Unbounded { .. } => (
            "I(a/λ)/I(0) = D/D_bulk in open space",
            "λ/a (run length / swimmer radius)",
        ),
    };
    crate::output::RatioPlot {
        title: title.to_string(),
        x_label: x_label.to_string(),
        y_label: "D/D_bulk (tracer / bulk diffusivity)".to_string(),
        log_x: true,
        series,
        hlines: vec![crate::output::HLine::d_bulk()],
        caption: scan_caption(results, &sides, collapse),
    }
}

/// The caption of `scan.svg`: the model, and whether the curves of the box sides `sides`
/// collapse.
fn scan_caption(results: &[(DrrConfig, DrrResult)], sides: &[f64], collapse: bool) -> Vec<String> {
    let mut caption = Vec::new();
    if let Some((c, _)) = results.first() {
        let m = &c.model;
        caption.push(format!(
            "Fast D_rr estimator: β = {}, a = {}, V = {}, n = {:e}, exclusion ε = {}; {} runs, {} tumbles.",
            m.swimmer.beta,
            m.swimmer.radius,
            m.swimmer.speed,
            m.density,
            m.exclusion,
            m.run_law.name(),
            m.tumble.label()
        ));
    }
    let fmt_sides = |ls: &[f64]| {
        let s: Vec<String> = ls.iter().map(|l| sig(*l, 6)).collect();
        match s.split_last() {
            Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
            _ => s.join(""),
        }
    };
    let exclusion = results
        .first()
        .is_some_and(|(c, _)| c.model.exclusion > 0.0);
    if collapse {
        caption.push(format!(
            "The curves of L = {} coincide within 3σ at every λ/L, for each convention: they \
             collapse onto one g(λ/L). Their markers (filled and open) are drawn over each other \
             and their lines lie on top of each other.",
            fmt_sides(sides)
        ));
    } else if sides.len() > 1 {
        caption.push(format!(
            "The curves of L = {} differ by more than 3σ at some λ/L: they do not collapse onto \
             one g(λ/L){}.",
            fmt_sides(sides),
            if exclusion {
                " (with ε > 0 the factor I(a/λ) depends on λ itself, not only on λ/L)"
            } else {
                ""
            }
        ));
    }
    caption
}
