//! SVG plots: MSD(t) of the event engine and cost curves ([`msd_svg`]), `D/D_bulk` sweeps
//! ([`ratio_svg`]), stacked ratio panels ([`panels_svg`]) and densities of displacements
//! ([`pdf_svg`]). Each returns the SVG text; callers stage it into an output set
//! ([`super::OutputSet`]). All share one renderer and one style ([`style`]: fonts, colours,
//! markers, line widths, number formats) and one tick generator ([`ticks`]).
//!
//! plotters' SVG backend emits text as `<text>` elements, so no system font library is needed;
//! the viewer picks the font, so text widths here are estimates with a margin.
//!
//! Layout, top to bottom: the title, the chart (axes labelled with symbol and units), the
//! legend (below the chart, so it never hides a point), then the caption lines. Each series has
//! its own [`Style`] (colour, marker shape, filled or open, dash) so that series that coincide
//! stay visible: an open marker drawn over a filled one shows both.
//!
//! Points that cannot be drawn are skipped, never drawn wrong: NaN or infinite coordinates
//! anywhere, and zero or negative values on a logarithmic axis. An empty plot still produces a
//! valid SVG with its axes and a "no data" note.

use std::io;
use std::ops::Range;

/// A point of a series: `(x, y, σ_y)`, with `σ_y` the standard error drawn as a `±σ_y` bar
/// (0 or non-finite: no bar).
pub type Point = (f64, f64, f64);

/// One plotted series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Its points `(x, y, σ_y)`, in any order (drawn sorted by `x`).
    pub points: Vec<Point>,
    /// How it is drawn.
    pub style: Style,
}

/// A reference line `MSD(t) = 6 D t` for a named diffusivity, labelled
/// `6 {symbol} t ({symbol} = {d} {unit})`: the label names exactly the value drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct DiffusionLine {
    /// The diffusivity's symbol, e.g. `D_bulk` or `D_rr`.
    pub symbol: String,
    /// Its value `D` (length²/time); a line with `D ≤ 0` or non-finite is not drawn.
    pub d: f64,
}

/// The long-time fit `MSD(t) = c + 6 D t` over the window `[t_min, t_max]`: the window is
/// shaded and the fitted line is drawn over it, labelled with `D ± σ_D`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MsdFit {
    /// Fitted diffusivity `D` (length²/time).
    pub d: f64,
    /// Its standard error `σ_D`; `None` when it cannot be estimated (one realization).
    pub d_stderr: Option<f64>,
    /// Intercept `c` (length²).
    pub intercept: f64,
    /// First output time of the window (time).
    pub t_min: f64,
    /// Last output time of the window (time).
    pub t_max: f64,
}

/// A log–log plot of `MSD(t)` against `t`.
#[derive(Debug, Clone, PartialEq)]
pub struct MsdPlot {
    /// Title above the chart.
    pub title: String,
    /// x axis label with symbol and units, e.g. `t (time, a/V)`.
    pub x_label: String,
    /// y axis label with symbol and units, e.g. `MSD(t) = ⟨|Δ|²⟩ (length², a²)`.
    pub y_label: String,
    /// Units of `D` in the legend, e.g. `length²/time`.
    pub d_unit: String,
    /// The measured curves.
    pub series: Vec<Series>,
    /// Reference lines `6 D t`, drawn black dashed, then grey dotted, ….
    pub references: Vec<DiffusionLine>,
    /// The fit, if there is one.
    pub fit: Option<MsdFit>,
    /// Caption lines below the legend (wrapped to the width of the figure).
    pub caption: Vec<String>,
}

/// A horizontal reference line `y = value`, labelled on the chart and in the legend.
#[derive(Debug, Clone, PartialEq)]
pub struct HLine {
    /// Its height `y`.
    pub y: f64,
    /// Its label, e.g. `D = D_bulk`.
    pub label: String,
}

impl HLine {
    /// `y = 1` on a `D/D_bulk` axis, labelled `D = D_bulk`.
    pub fn d_bulk() -> HLine {
        HLine {
            y: 1.0,
            label: "D = D_bulk".to_string(),
        }
    }
}

/// A plot of a ratio (e.g. `D/D_bulk`) against `x` (e.g. `λ/L`), on a linear y axis that
/// always shows 0 and 1 (the ratio's two limits).
#[derive(Debug, Clone, PartialEq)]
pub struct RatioPlot {
    /// Title above the chart.
    pub title: String,
    /// x axis label with symbol (and units, when it has any), e.g. `λ/L`.
    pub x_label: String,
    /// y axis label, e.g. `D/D_bulk`.
    pub y_label: String,
    /// Logarithmic x axis (points with `x ≤ 0` are then skipped).
    pub log_x: bool,
    /// The measured curves.
    pub series: Vec<Series>,
    /// Horizontal reference lines, e.g. [`HLine::d_bulk`].
    pub hlines: Vec<HLine>,
    /// Caption lines below the legend (wrapped to the width of the figure).
    pub caption: Vec<String>,
}

/// One panel of a [`PanelPlot`]: a ratio on a linear y axis that always shows 0 and 1.
#[derive(Debug, Clone, PartialEq)]
pub struct RatioPanel {
    /// y axis label, e.g. `D_entr/D_total`.
    pub y_label: String,
    /// The measured curves.
    pub series: Vec<Series>,
    /// Horizontal reference lines.
    pub hlines: Vec<HLine>,
}

/// Ratio panels stacked on one x axis, with one legend below them: series of the same label
/// and style in several panels (one β in each) have one legend entry.
#[derive(Debug, Clone, PartialEq)]
pub struct PanelPlot {
    /// Title above the panels.
    pub title: String,
    /// x axis label with symbol (and units, when it has any).
    pub x_label: String,
    /// Logarithmic x axis (points with `x ≤ 0` are then skipped).
    pub log_x: bool,
    /// The panels, top to bottom.
    pub panels: Vec<RatioPanel>,
    /// Caption lines below the legend (wrapped to the width of the figure).
    pub caption: Vec<String>,
}

/// The SVG of `plot`: MSD(t) on log–log axes, each series with `±σ` bars, the reference lines
/// `6 D t`, and the fit (shaded window and the line `c + 6 D t` over it).
pub fn msd_svg(plot: &MsdPlot) -> io::Result<String> {
    let series = prepare(&plot.series, true, true);
    let any = series.iter().any(|s| !s.bars.is_empty());
    let xr = axis_range(series.iter().flat_map(|s| s.bars.iter().map(|b| b.0)), true);
    let mut ys: Vec<f64> = series
        .iter()
        .flat_map(|s| s.bars.iter().flat_map(|b| [b.2, b.3]))
        .collect();
    let mut curves = Vec::new();
    let mut band = None;
    let mut entries: Vec<Entry> = series.iter().map(Entry::of_series).collect();
    if any {
        let fit = plot.fit.filter(|f| {
            f.d.is_finite() && f.intercept.is_finite() && f.t_min.is_finite() && f.t_max.is_finite()
        });
        if let Some(f) = fit {
            band = fit_window(&f, &xr, &plot.d_unit, &mut entries, &mut curves, &mut ys);
        }
        curves.extend(reference_lines(plot, &xr, &mut ys));
    }
    // Legend order: data, fit window, fit line, references.
    entries.extend(curves.iter().map(Entry::of_curve));
    let yr = axis_range(ys.into_iter(), true);
    let mut series = series;
    let mut caption = plot.caption.clone();
    caption.extend(clip_to_axes(&mut series, &xr, &yr));
    render(&Figure {
        title: &plot.title,
        x_label: &plot.x_label,
        log_x: true,
        xr,
        panels: vec![Panel {
            y_label: plot.y_label.clone(),
            log_y: true,
            yr,
            series,
            band,
            curves,
            hlines: Vec::new(),
        }],
        entries,
        caption: &caption,
    })
}

/// The fit's window (cut to the x range `xr`: a log axis starts above 0) and its line
/// `c + 6 D t` over it: the window's legend entry into `entries`, the line into `curves`, its
/// values into `ys`; returns the window as drawn, if any of it is in range.
fn fit_window(
    f: &MsdFit,
    xr: &Range<f64>,
    d_unit: &str,
    entries: &mut Vec<Entry>,
    curves: &mut Vec<Curve>,
    ys: &mut Vec<f64>,
) -> Option<Range<f64>> {
    let (a, b) = (f.t_min.max(xr.start), f.t_max.min(xr.end));
    if a >= b {
        return None;
    }
    entries.push(Entry {
        key: Key::Patch,
        label: format!(
            "fit window t ∈ [{}, {}]",
            fmt_num(f.t_min),
            fmt_num(f.t_max)
        ),
    });
    let pts: Vec<(f64, f64)> = log_space(a..b, 40)
        .map(|t| (t, f.intercept + 6.0 * f.d * t))
        .filter(|&(_, y)| y.is_finite() && y > 0.0)
        .collect();
    if pts.len() >= 2 {
        ys.extend(pts.iter().map(|p| p.1));
        let d = match f.d_stderr {
            Some(s) if s.is_finite() => fmt_pm(f.d, s),
            _ => format!("{} (σ unknown: one realization)", fmt_num(f.d)),
        };
        let label = format!("fit c + 6 D t: D = {d} {d_unit}");
        curves.push(Curve {
            pts,
            color: FIT_COLOR,
            dash: Dash::Solid,
            width: FIT_W,
            on_top: true,
            label,
        });
    }
    Some(a..b)
}

/// The reference lines `6 D t` of `plot` across the x range `xr`, their values into `ys`.
fn reference_lines(plot: &MsdPlot, xr: &Range<f64>, ys: &mut Vec<f64>) -> Vec<Curve> {
    let ref_styles = [(REF_COLORS[0], Dash::Dashed), (REF_COLORS[1], Dash::Dotted)];
    let mut curves = Vec::new();
    for (i, r) in plot
        .references
        .iter()
        .filter(|r| r.d.is_finite() && r.d > 0.0)
        .enumerate()
    {
        let (color, dash) = ref_styles[i % ref_styles.len()];
        // A straight line on log–log axes: its two ends, so the dashes are not broken by
        // pixel rounding at intermediate vertices.
        let pts = vec![
            (xr.start, 6.0 * r.d * xr.start),
            (xr.end, 6.0 * r.d * xr.end),
        ];
        ys.extend([6.0 * r.d * xr.start, 6.0 * r.d * xr.end]);
        curves.push(Curve {
            pts,
            color,
            dash,
            width: REF_W,
            on_top: false,
            label: format!(
                "6 {s} t ({s} = {} {})",
                fmt_num(r.d),
                plot.d_unit,
                s = r.symbol
            ),
        });
    }
    curves
}

/// The SVG of `plot`: each series with `±σ` bars and its style, the horizontal reference
/// lines labelled on the chart and in the legend.
pub fn ratio_svg(plot: &RatioPlot) -> io::Result<String> {
    panels_svg(&PanelPlot {
        title: plot.title.clone(),
        x_label: plot.x_label.clone(),
        log_x: plot.log_x,
        panels: vec![RatioPanel {
            y_label: plot.y_label.clone(),
            series: plot.series.clone(),
            hlines: plot.hlines.clone(),
        }],
        caption: plot.caption.clone(),
    })
}

/// The SVG of `plot`: its panels stacked on one x axis (each series with `±σ` bars, the
/// horizontal reference lines labelled on the chart), one legend, the caption.
pub fn panels_svg(plot: &PanelPlot) -> io::Result<String> {
    let prepared: Vec<Vec<Drawn>> = plot
        .panels
        .iter()
        .map(|p| prepare(&p.series, plot.log_x, false))
        .collect();
    let xr = axis_range(
        prepared
            .iter()
            .flatten()
            .flat_map(|s| s.bars.iter().map(|b| b.0)),
        plot.log_x,
    );
    let mut caption = plot.caption.clone();
    let mut entries: Vec<Entry> = Vec::new();
    let mut hline_entries: Vec<Entry> = Vec::new();
    let mut panels = Vec::new();
    for (p, mut series) in plot.panels.iter().zip(prepared) {
        let any = series.iter().any(|s| !s.bars.is_empty());
        let hlines: Vec<HLine> = if any {
            p.hlines
                .iter()
                .filter(|h| h.y.is_finite())
                .cloned()
                .collect()
        } else {
            Vec::new()
        };
        let yr = axis_range(
            series
                .iter()
                .flat_map(|s| s.bars.iter().flat_map(|b| [b.2, b.3]))
                .chain([0.0, 1.0])
                .chain(hlines.iter().map(|h| h.y)),
            false,
        );
        caption.extend(clip_to_axes(&mut series, &xr, &yr));
        for e in series.iter().map(Entry::of_series) {
            if !entries.iter().any(|o| o.same(&e)) {
                entries.push(e);
            }
        }
        for h in &hlines {
            let e = Entry {
                key: Key::Line {
                    color: REF_COLORS[0],
                    dash: Dash::Dotted,
                    width: HLINE_W,
                },
                label: h.label.clone(),
            };
            if !hline_entries.iter().any(|o| o.same(&e)) {
                hline_entries.push(e);
            }
        }
        panels.push(Panel {
            y_label: p.y_label.clone(),
            log_y: false,
            yr,
            series,
            band: None,
            curves: Vec::new(),
            hlines,
        });
    }
    entries.extend(hline_entries);
    render(&Figure {
        title: &plot.title,
        x_label: &plot.x_label,
        log_x: plot.log_x,
        xr,
        panels,
        entries,
        caption: &caption,
    })
}

// ---------------------------------------------------------------------------------------------
// Layout (pixels of the SVG canvas), styles, ticks, drawing, and the density plot.

mod layout;
mod pdf;
pub use pdf::{pdf_svg, PdfCurve, PdfPlot};
mod render;
mod style;
pub use style::{Dash, Marker, Style, PALETTE};
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_style;
mod ticks;

use layout::*;
use render::*;
use style::*;
