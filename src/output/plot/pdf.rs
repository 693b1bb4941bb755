//! `pdf.svg` and `pdf_rescaled.svg`: densities of `|Δx|` on log–log axes, one series per
//! output time, each with the Gaussian of the same variance (dashed, same colour), and a `x⁻⁴`
//! reference line. Drawn by the shared renderer in the shared style (fonts, ticks, markers of
//! `msd.svg`); what the dashed lines are is said once, in the legend.
//!
//! Points that cannot be drawn (zero, negative or non-finite) are skipped, and an empty plot
//! is still a valid SVG with a "no data" note.

use std::io;
use std::ops::Range;

use super::*;

/// One time's density.
#[derive(Debug, Clone, PartialEq)]
pub struct PdfCurve {
    /// Legend label (e.g. `t = 10`).
    pub label: String,
    /// `(x, density, stderr)` points (length, 1/length).
    pub points: Vec<(f64, f64, f64)>,
    /// `σ` of the Gaussian drawn with it (length); 0: none.
    pub sigma: f64,
}

/// The whole figure.
#[derive(Debug, Clone, PartialEq)]
pub struct PdfPlot {
    /// Title.
    pub title: String,
    /// x-axis label; its first word (e.g. `|Δx|`, `u`) names the variable of the `x⁻⁴` line.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// The curves, one per time (at most [`Marker::ALL`]`.len()` = 6 keep distinct colour and
    /// marker pairs).
    pub curves: Vec<PdfCurve>,
    /// `(x, y)` through which the `x⁻⁴` line is drawn; `None`: no line.
    pub power_anchor: Option<(f64, f64)>,
    /// Lines under the legend.
    pub caption: Vec<String>,
}

/// The density of `|x|` for a centred Gaussian of standard deviation `s`.
fn half_gauss(x: f64, s: f64) -> f64 {
    (2.0 / std::f64::consts::PI).sqrt() / s * (-0.5 * (x / s) * (x / s)).exp()
}

/// Points `(x, y)` that a log–log chart can show.
fn ok(x: f64, y: f64) -> bool {
    x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0
}

/// The curve's points that a log–log chart can show.
fn good(c: &PdfCurve) -> Vec<Point> {
    c.points.iter().copied().filter(|p| ok(p.0, p.1)).collect()
}

/// The curve's σ, when it has a Gaussian.
fn sigma(c: &PdfCurve) -> Option<f64> {
    (c.sigma.is_finite() && c.sigma > 0.0).then_some(c.sigma)
}

/// One series per curve, markers only (the dashed line of each time is its Gaussian), without
/// the points left of `x_cut` (three decades below the widest Gaussian: the tails are the
/// subject); with the number of points left out and `x_cut`.
fn pdf_series(plot: &PdfPlot) -> (Vec<Series>, usize, Option<f64>) {
    let s_max = plot.curves.iter().filter_map(sigma).fold(0.0, f64::max);
    let x_max = plot
        .curves
        .iter()
        .flat_map(good)
        .map(|p| p.0)
        .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))));
    let x_cut = x_max
        .filter(|_| s_max > 0.0)
        .map(|xm| (1e-3 * s_max).min(xm / 10.0));
    let gaussians = plot.curves.iter().filter(|c| sigma(c).is_some()).count();
    let mut left_out = 0;
    let series = plot
        .curves
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let all = good(c);
            let points: Vec<Point> = all
                .iter()
                .copied()
                .filter(|p| x_cut.is_none_or(|a| p.0 >= a))
                .collect();
            left_out += all.len() - points.len();
            let label = match sigma(c) {
                // Each time's σ in its entry only when each time has its own Gaussian.
                Some(s) if gaussians > 1 => format!("{}: σ_x = {}", c.label, fmt_num(s)),
                _ => c.label.clone(),
            };
            Series {
                label,
                points,
                style: Style {
                    dash: Dash::None,
                    ..Style::auto(i)
                },
            }
        })
        .collect();
    (series, left_out, x_cut)
}

/// Each curve's Gaussian of its σ, dashed in its series' colour within the axes `xr`, `yr`,
/// and their one legend entry (none without a Gaussian).
fn gaussians(
    plot: &PdfPlot,
    series: &[Series],
    xr: &Range<f64>,
    yr: &Range<f64>,
) -> (Vec<Curve>, Option<Entry>) {
    let mut curves = Vec::new();
    for (c, s) in plot.curves.iter().zip(series) {
        let Some(sd) = sigma(c) else { continue };
        let pts: Vec<(f64, f64)> = log_space(xr.clone(), 200)
            .map(|x| (x, half_gauss(x, sd)))
            .filter(|&(x, y)| ok(x, y) && yr.contains(&y))
            .collect();
        curves.push(Curve {
            pts,
            color: s.style.rgb(),
            dash: Dash::Dashed,
            width: MODEL_W,
            on_top: false,
            label: String::new(),
        });
    }
    let count = plot.curves.iter().filter(|c| sigma(c).is_some()).count();
    if count == 0 {
        return (curves, None);
    }
    // One Gaussian: its own colour and σ; several: grey, "each in its time's colour".
    let first = plot
        .curves
        .iter()
        .zip(series)
        .find(|c| sigma(c.0).is_some());
    let (label, color) = match first {
        Some((c, s)) if count == 1 => (
            format!("Gaussian of σ = {}", fmt_num(c.sigma)),
            s.style.rgb(),
        ),
        _ => (
            "Gaussian of the same σ_x (its colour)".to_string(),
            REF_COLORS[1],
        ),
    };
    let entry = Entry {
        key: Key::Line {
            color,
            dash: Dash::Dashed,
            width: MODEL_W,
        },
        label,
    };
    (curves, Some(entry))
}

/// The SVG text of `plot`.
pub fn pdf_svg(plot: &PdfPlot) -> io::Result<String> {
    let (series, left_out, x_cut) = pdf_series(plot);
    let mut drawn = prepare(&series, true, true);
    let xr = axis_range(drawn.iter().flat_map(|s| s.bars.iter().map(|b| b.0)), true);
    // The range of the points and their upper bars: a bar reaching 0 is cut at the axis.
    let yr = axis_range(
        drawn
            .iter()
            .flat_map(|s| s.bars.iter().flat_map(|b| [b.1, b.3])),
        true,
    );
    let mut caption = plot.caption.clone();
    if left_out > 0 {
        caption.push(format!(
            "{left_out} point{} left of {} (10⁻³ of the largest σ_x) not drawn; the csv files \
             hold every point.",
            if left_out == 1 { "" } else { "s" },
            fmt_num(x_cut.unwrap_or(0.0))
        ));
    }
    caption.extend(clip_to_axes(&mut drawn, &xr, &yr));
    let mut curves = Vec::new();
    let mut entries: Vec<Entry> = drawn.iter().map(Entry::of_series).collect();
    if !drawn.is_empty() {
        let (gauss, entry) = gaussians(plot, &series, &xr, &yr);
        curves = gauss;
        entries.extend(entry);
        if let Some(line) = plot.power_anchor.and_then(|a| power_line(a, &xr, &yr)) {
            let var = plot.x_label.split_whitespace().next().unwrap_or("x");
            let c = Curve {
                pts: line,
                color: REF_COLORS[0],
                dash: Dash::Solid,
                width: REF_W,
                on_top: false,
                label: format!("∝ {var}⁻⁴"),
            };
            entries.push(Entry::of_curve(&c));
            curves.push(c);
        }
    }
    render(&Figure {
        title: &plot.title,
        x_label: &plot.x_label,
        log_x: true,
        xr,
        panels: vec![Panel {
            y_label: plot.y_label.clone(),
            log_y: true,
            yr,
            series: drawn,
            band: None,
            curves,
            hlines: Vec::new(),
        }],
        entries,
        caption: &caption,
    })
}

/// The two ends, within the axes, of the line `y = ay (x/ax)⁻⁴` through `(ax, ay)`, if it
/// crosses the chart.
fn power_line((ax, ay): (f64, f64), xr: &Range<f64>, yr: &Range<f64>) -> Option<Vec<(f64, f64)>> {
    if !ok(ax, ay) {
        return None;
    }
    let x_at = |y: f64| ax * (y / ay).powf(-0.25);
    let (a, b) = (xr.start.max(x_at(yr.end)), xr.end.min(x_at(yr.start)));
    let y = |x: f64| ay * (x / ax).powi(-4);
    (a < b && ok(a, y(a)) && ok(b, y(b))).then(|| vec![(a, y(a)), (b, y(b))])
}
