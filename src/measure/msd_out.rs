//! `[measure.msd]` outputs: `msd.csv`, `summary.csv` and `msd.svg`.

use std::path::Path;

use super::msd::MsdResult;
use crate::output::{OutputError, OutputSet};
use crate::scene::{MsdMethod, Scene};

/// Write `msd.csv`, `summary.csv` and `msd.svg` (MSD(t) on log–log axes with the `6 D_bulk t`
/// line, the fit window and the fitted line `c + 6 D t`) into the output set `out`.
pub fn stage(scene: &Scene, result: &MsdResult, out: &mut OutputSet) -> Result<(), OutputError> {
    let io = |what: &'static str, path: &Path| {
        let path = path.display().to_string();
        move |source| OutputError::Io { path, what, source }
    };
    let mut msd = result.msd_csv().map_err(io("format msd.csv", out.dir()))?;
    let mut summary = result
        .summary_csv()
        .map_err(io("format summary.csv", out.dir()))?;
    // A scene with units gains columns in µm and s after the swimmer-unit ones.
    if let Some(u) = scene.units {
        msd = u
            .msd_csv(result, &msd)
            .map_err(io("format msd.csv", out.dir()))?;
        summary = u
            .summary_csv(result, &summary)
            .map_err(io("format summary.csv", out.dir()))?;
    }
    out.write("msd.csv", &msd)?;
    out.write("summary.csv", &summary)?;
    // The engine knows D_bulk, not the estimator's D_rr: its reference line is 6 D_bulk t.
    let m = &result.meta;
    // Scene lengths and times are in units of a and a/V exactly when a = V = 1 (the defaults).
    let unit = scene.swimmer.radius == 1.0 && scene.swimmer.speed == 1.0;
    let (t_unit, msd_unit) = if unit {
        ("time, a/V", "length², a²")
    } else {
        ("time", "length²")
    };
    let ratio = match (result.ratio(), result.ratio_stderr()) {
        (Some(r), Some(s)) => format!("; D/D_bulk = {r:.3} ± {s:.3}"),
        (Some(r), None) => format!("; D/D_bulk = {r:.3}"),
        _ => String::new(),
    };
    let engine = match scene.measures.msd.as_ref().map(|m| m.method) {
        Some(MsdMethod::Timestep { dt }) => format!("time stepping, dt = {dt}"),
        _ => "event engine".to_string(),
    };
    let plot = crate::output::MsdPlot {
        title: format!("MSD(t): {}", m.name),
        x_label: format!("t ({t_unit})"),
        y_label: format!("MSD(t) = ⟨|Δ|²⟩ ({msd_unit})"),
        d_unit: "length²/time".to_string(),
        series: vec![crate::output::Series {
            label: format!("{} ({engine})", m.name),
            points: result.plot_series(),
            style: crate::output::Style::auto(0),
        }],
        references: vec![crate::output::DiffusionLine {
            symbol: "D_bulk".to_string(),
            d: m.d_bulk,
        }],
        fit: result.fit.map(|f| crate::output::MsdFit {
            d: f.d,
            d_stderr: f.d_stderr,
            intercept: f.intercept,
            t_min: f.t_min,
            t_max: f.t_max,
        }),
        caption: vec![format!(
            "{}: {} box L = {}, {} swimmers, {} tracers, {} realizations{ratio}.",
            capitalized(&engine),
            m.boundary.name(),
            m.side,
            m.swimmers,
            m.tracers,
            result.realizations,
        )],
    };
    let plot = match scene.units {
        Some(u) => u.msd_plot(plot),
        None => plot,
    };
    let svg = crate::output::msd_svg(&plot).map_err(io("draw msd.svg", out.dir()))?;
    out.write("msd.svg", svg.as_bytes())
}

/// `s` with its first letter in upper case.
fn capitalized(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().chain(c).collect())
        .unwrap_or_default()
}
