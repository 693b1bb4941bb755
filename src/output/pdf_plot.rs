//! `pdf.svg`: densities of `|Δ_x|` on log–log axes, one series per output time, each with the
//! Gaussian of the same variance (dashed, same colour), and a `x⁻⁴` reference line.
//!
//! Uses the plot module's public styles ([`Style::auto`], [`PALETTE`]); points that cannot be
//! drawn (zero, negative or non-finite) are skipped, and an empty plot is still a valid SVG
//! with a "no data" note.

use std::io;

use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::{Marker, Style};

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
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// The curves, one per time.
    pub curves: Vec<PdfCurve>,
    /// `(x, y)` through which the `x⁻⁴` line is drawn; `None`: no line.
    pub power_anchor: Option<(f64, f64)>,
    /// Lines under the legend.
    pub caption: Vec<String>,
}

const WIDTH: u32 = 860;
const CHART_HEIGHT: u32 = 560;
const LINE: u32 = 18;

fn rgb(s: &Style) -> RGBColor {
    RGBColor(s.color.0, s.color.1, s.color.2)
}

/// The density of `|x|` for a centred Gaussian of standard deviation `s`.
fn half_gauss(x: f64, s: f64) -> f64 {
    (2.0 / std::f64::consts::PI).sqrt() / s * (-0.5 * (x / s) * (x / s)).exp()
}

/// The SVG text of `plot`.
pub fn pdf_svg(plot: &PdfPlot) -> io::Result<String> {
    let ok = |x: f64, y: f64| x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0;
    let pts: Vec<(f64, f64)> = plot
        .curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| (p.0, p.1)))
        .filter(|&(x, y)| ok(x, y))
        .collect();
    let s_max = plot.curves.iter().map(|c| c.sigma).fold(0.0, f64::max);
    // Points left of the drawn range do not set the y range either.
    let pts: Vec<(f64, f64)> = match pts
        .iter()
        .map(|p| p.0)
        .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))))
    {
        Some(x_max) if s_max > 0.0 => pts
            .into_iter()
            .filter(|p| p.0 >= (1e-3 * s_max).min(x_max / 10.0))
            .collect(),
        _ => pts,
    };
    let legend_rows = plot.curves.len() + 2;
    let height = CHART_HEIGHT + LINE * (legend_rows as u32 + plot.caption.len() as u32) + 40;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(io::Error::other)?;
        let (chart_area, below) = root.split_vertically(CHART_HEIGHT);
        let (x0, x1, y0, y1) = if pts.is_empty() {
            (1e-3, 1.0, 1e-3, 1.0)
        } else {
            let (mut a, mut b, mut c, mut d) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for &(x, y) in &pts {
                a = a.min(x);
                b = b.max(x);
                c = c.min(y);
                d = d.max(y);
            }
            // The tails are the subject: start three decades below the widest Gaussian.
            let s_max = plot.curves.iter().map(|c| c.sigma).fold(0.0, f64::max);
            let a = if s_max > 0.0 { a.max(1e-3 * s_max) } else { a };
            let a = a.min(b / 10.0);
            // As every log axis (`plot::MAX_DECADES`): no ends among subnormal numbers.
            let decades = 10f64.powf(super::plot::MAX_DECADES);
            let (a, c) = (a.max(b / decades), c.max(d / decades));
            (a / 1.5, b * 1.5, c / 3.0, d * 3.0)
        };
        let mut chart = ChartBuilder::on(&chart_area)
            .caption(&plot.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(io::Error::other)?;
        chart
            .configure_mesh()
            .x_desc(&plot.x_label)
            .y_desc(&plot.y_label)
            .x_label_formatter(&|v| format!("{v:.0e}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(io::Error::other)?;
        if pts.is_empty() {
            chart
                .draw_series(std::iter::once(Text::new(
                    "no data (every displacement zero, or no tracers)",
                    ((x0 * x1).sqrt(), (y0 * y1).sqrt()),
                    ("sans-serif", 16),
                )))
                .map_err(io::Error::other)?;
        }
        let log_pts = |a: f64, b: f64, n: usize| -> Vec<f64> {
            (0..n)
                .map(|i| crate::grid::pow_step(a, b, i, n - 1))
                .collect()
        };
        for (i, c) in plot.curves.iter().enumerate() {
            let st = Style::auto(i);
            let col = rgb(&st);
            let good: Vec<(f64, f64, f64)> = c
                .points
                .iter()
                .copied()
                .filter(|p| ok(p.0, p.1) && p.0 >= x0 && p.0 <= x1)
                .collect();
            for &(x, y, s) in &good {
                if s.is_finite() && s > 0.0 && y - s > y0 {
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            vec![(x, y - s), (x, (y + s).min(y1))],
                            col.stroke_width(1),
                        )))
                        .map_err(io::Error::other)?;
                }
            }
            let style = if st.filled {
                col.filled()
            } else {
                col.stroke_width(1)
            };
            let at = |x: f64, y: f64| EmptyElement::at((x, y));
            let drawn = match st.marker {
                Marker::Square => chart
                    .draw_series(
                        good.iter()
                            .map(|&(x, y, _)| at(x, y) + Rectangle::new([(-3, -3), (3, 3)], style)),
                    )
                    .map(|_| ()),
                Marker::Triangle | Marker::InvertedTriangle => chart
                    .draw_series(
                        good.iter()
                            .map(|&(x, y, _)| at(x, y) + TriangleMarker::new((0, 0), 5, style)),
                    )
                    .map(|_| ()),
                Marker::Cross => chart
                    .draw_series(
                        good.iter()
                            .map(|&(x, y, _)| at(x, y) + Cross::new((0, 0), 4, style)),
                    )
                    .map(|_| ()),
                _ => chart
                    .draw_series(
                        good.iter()
                            .map(|&(x, y, _)| at(x, y) + Circle::new((0, 0), 3, style)),
                    )
                    .map(|_| ()),
            };
            drawn.map_err(io::Error::other)?;
            if c.sigma > 0.0 && c.sigma.is_finite() {
                let g: Vec<(f64, f64)> = log_pts(x0, x1, 200)
                    .into_iter()
                    .map(|x| (x, half_gauss(x, c.sigma)))
                    .filter(|&(x, y)| ok(x, y) && y >= y0 && y <= y1)
                    .collect();
                chart
                    .draw_series(std::iter::once(DashedPathElement::new(
                        g,
                        6,
                        4,
                        col.stroke_width(1),
                    )))
                    .map_err(io::Error::other)?;
            }
        }
        if let Some((ax, ay)) = plot.power_anchor.filter(|&(x, y)| ok(x, y)) {
            let line: Vec<(f64, f64)> = log_pts(x0, x1, 50)
                .into_iter()
                .map(|x| (x, ay * (x / ax).powi(-4)))
                .filter(|&(x, y)| ok(x, y) && y >= y0 && y <= y1)
                .collect();
            chart
                .draw_series(std::iter::once(PathElement::new(
                    line,
                    BLACK.stroke_width(2),
                )))
                .map_err(io::Error::other)?;
        }
        // Legend and caption below the chart, so they never hide a point.
        let text = |s: &str, y: i32, c: RGBColor| {
            below.draw(&Text::new(
                s.to_string(),
                (70, y),
                ("sans-serif", 14).into_font().color(&c),
            ))
        };
        let mut y = 12;
        for (i, c) in plot.curves.iter().enumerate() {
            let st = Style::auto(i);
            let sig = if c.sigma > 0.0 {
                format!(
                    "; dashed: Gaussian of σ = {:.3e} (σ_x of that time; 1 when rescaled)",
                    c.sigma
                )
            } else {
                String::new()
            };
            text(&format!("● {}{sig}", c.label), y, rgb(&st)).map_err(io::Error::other)?;
            y += LINE as i32;
        }
        if plot.power_anchor.is_some() {
            text("black line: ∝ x⁻⁴", y, BLACK).map_err(io::Error::other)?;
            y += LINE as i32;
        }
        for line in &plot.caption {
            text(line, y, RGBColor(60, 60, 60)).map_err(io::Error::other)?;
            y += LINE as i32;
        }
        root.present().map_err(io::Error::other)?;
    }
    Ok(svg)
}
