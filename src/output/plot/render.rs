//! Drawing a laid-out figure with plotters' SVG backend: the chart, the data with error bars
//! and markers, the labelled reference lines, the legend and the caption.

use plotters::coord::combinators::LogCoord;
use plotters::coord::ranged1d::{
    AsRangedCoord, DefaultFormatting, KeyPointHint, Ranged, ValueFormatter,
};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::io;

use super::ticks::{linear_ticks, log_ticks, Ticks};
use super::*;

/// Draw the whole figure; returns the SVG text.
pub(super) fn render(fig: &Figure) -> io::Result<String> {
    let all_series = || fig.panels.iter().flat_map(|p| p.series.iter());
    let has_bars = all_series().any(|s| s.bars.iter().any(|b| b.3 > b.2));
    let text_w = WIDTH as i32 - 2 * MARGIN;
    // The error-bar note is a caption line whose text depends on the drawn chart; its line is
    // reserved now, because the canvas height must be known before drawing.
    let mut caption: Vec<String> = fig
        .caption
        .iter()
        .flat_map(|c| wrap(&pretty_numbers(c), text_w, CAPTION_FONT))
        .collect();
    // Callers' numbers in the plots' own form (`10⁻⁶`, not `1e-6`).
    let entries: Vec<Entry> = fig
        .entries
        .iter()
        .map(|e| Entry {
            key: e.key.clone(),
            label: pretty_numbers(&e.label),
        })
        .collect();
    let cols = legend_columns(&entries);
    let rows = (entries.len() as i32 + cols - 1) / cols;
    let legend_h = if rows > 0 { rows * ROW_H + 8 } else { 0 };
    let note_lines = if has_bars {
        // The longest form of the note, so its wrapped height is reserved.
        wrap(&bar_note(1, 2), text_w, CAPTION_FONT).len() as i32
    } else {
        0
    };
    let chart_h = chart_height(fig.panels.len());
    let height = chart_h as i32 + legend_h + (caption.len() as i32 + note_lines) * LINE_H + 12;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, height as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (top, _) = root.split_vertically(chart_h);
        let title = TextStyle::from((FAMILY, TITLE_FONT).into_font())
            .pos(Pos::new(HPos::Center, VPos::Top));
        let title_text = pretty_numbers(fig.title);
        root.draw(&Text::new(
            title_text.as_str(),
            (WIDTH as i32 / 2, MARGIN + 5),
            title,
        ))
        .map_err(plot_err)?;
        let (_, charts) = top.split_vertically(TITLE_H);
        let areas = charts.split_evenly((fig.panels.len().max(1), 1));
        let xt = axis_ticks(&fig.xr, fig.log_x);
        let mut short = 0;
        for (i, (panel, area)) in fig.panels.iter().zip(&areas).enumerate() {
            let x_desc = if i + 1 == fig.panels.len() {
                fig.x_label
            } else {
                ""
            };
            let yt = axis_ticks(&panel.yr, panel.log_y);
            // What depends on the chart's pixel mapping; returns the number of short bars.
            let body = |frame: &Frame| -> io::Result<usize> {
                if panel.series.is_empty() {
                    let (x, y) = (
                        (frame.x_px.start + frame.x_px.end) / 2,
                        (frame.y_px.start + frame.y_px.end) / 2,
                    );
                    let style = TextStyle::from((FAMILY, NOTE_FONT).into_font())
                        .pos(Pos::new(HPos::Center, VPos::Center));
                    root.draw(&Text::new("no data to plot", (x, y), style))
                        .map_err(plot_err)?;
                    return Ok(0);
                }
                draw_data(&root, fig, panel, frame)
            };
            let axes = Axes {
                x_desc,
                y_desc: &panel.y_label,
                xt: &xt,
                yt: &yt,
            };
            let (xr, yr) = (fig.xr.clone(), panel.yr.clone());
            let xs = |c| Ticked::new(c, &xt);
            let ys = |c| Ticked::new(c, &yt);
            short += match (fig.log_x, panel.log_y) {
                (true, true) => draw_chart(area, &axes, xs(log(xr)), ys(log(yr)), body),
                (true, false) => draw_chart(area, &axes, xs(log(xr)), ys(lin(yr)), body),
                (false, true) => draw_chart(area, &axes, xs(lin(xr)), ys(log(yr)), body),
                (false, false) => draw_chart(area, &axes, xs(lin(xr)), ys(lin(yr)), body),
            }?;
        }
        if has_bars {
            let total = all_series()
                .map(|s| s.bars.iter().filter(|b| b.3 > b.2).count())
                .sum();
            caption.extend(wrap(&bar_note(short, total), text_w, CAPTION_FONT));
        }
        let mut y = chart_h as i32 + 4;
        draw_legend(&root, &entries, cols, y)?;
        y += legend_h;
        let style = TextStyle::from((FAMILY, CAPTION_FONT).into_font())
            .pos(Pos::new(HPos::Left, VPos::Top));
        for line in &caption {
            root.draw(&Text::new(line.as_str(), (MARGIN, y), style.clone()))
                .map_err(plot_err)?;
            y += LINE_H;
        }
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// The ticks of an axis over `r`.
pub(super) fn axis_ticks(r: &std::ops::Range<f64>, log: bool) -> Ticks {
    if log {
        log_ticks(r.start, r.end)
    } else {
        linear_ticks(r.start, r.end)
    }
}

/// A logarithmic axis over `r`.
fn log(r: std::ops::Range<f64>) -> Coord {
    Coord::Log(r.log_scale().into())
}

/// A linear axis over `r`.
fn lin(r: std::ops::Range<f64>) -> Coord {
    Coord::Linear(r.into())
}

/// plotters' mapping of an axis, linear or logarithmic.
pub(super) enum Coord {
    Linear(RangedCoordf64),
    Log(LogCoord<f64>),
}

/// An axis that maps values as its [`Coord`] does but whose key points are the [`Ticks`]: the
/// labelled ones for plotters' bold grid lines and labels, the minor ones for its light lines.
pub(super) struct Ticked {
    coord: Coord,
    major: Vec<f64>,
    minor: Vec<f64>,
}

impl Ticked {
    fn new(coord: Coord, t: &Ticks) -> Ticked {
        Ticked {
            coord,
            major: t.major.clone(),
            minor: t.minor.clone(),
        }
    }
}

impl Ranged for Ticked {
    // Labels come from the mesh's label formatter, which is always set ([`draw_chart`]).
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        match &self.coord {
            Coord::Linear(c) => c.map(v, limit),
            Coord::Log(c) => c.map(v, limit),
        }
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.clone()
        } else {
            self.major.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        match &self.coord {
            Coord::Linear(c) => c.range(),
            Coord::Log(c) => c.range(),
        }
    }
}

/// The labels and ticks of a panel's two axes.
pub(super) struct Axes<'a> {
    /// x axis label; empty: none (an upper panel).
    pub(super) x_desc: &'a str,
    pub(super) y_desc: &'a str,
    pub(super) xt: &'a Ticks,
    pub(super) yt: &'a Ticks,
}

/// The caption note on error bars: `short` of `total` bars are shorter than their marker.
pub(super) fn bar_note(short: usize, total: usize) -> String {
    let base = "Error bars: ±1σ (standard error)";
    match short {
        0 => format!("{base}."),
        h if h == total => format!("{base}; all are shorter than their markers."),
        h => format!("{base}; {h} of {total} are shorter than their markers."),
    }
}

/// Axes, grid and axis labels of one panel, then `body` with the chart's pixel mapping (the
/// data are drawn in pixels, on the whole canvas, by [`draw_data`]).
pub(super) fn draw_chart<XS, YS, R>(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    axes: &Axes,
    xs: XS,
    ys: YS,
    body: impl FnOnce(&Frame) -> io::Result<R>,
) -> io::Result<R>
where
    XS: AsRangedCoord<Value = f64>,
    YS: AsRangedCoord<Value = f64>,
    XS::CoordDescType: ValueFormatter<f64>,
    YS::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .margin_right(2 * MARGIN)
        .x_label_area_size(55)
        .y_label_area_size(85)
        .build_cartesian_2d(xs, ys)
        .map_err(plot_err)?;
    let (xl, yl) = (|v: &f64| axes.xt.label(*v), |v: &f64| axes.yt.label(*v));
    let mut mesh = chart.configure_mesh();
    if !axes.x_desc.is_empty() {
        mesh.x_desc(axes.x_desc);
    }
    mesh.y_desc(axes.y_desc)
        .label_style((FAMILY, TICK_FONT))
        .axis_desc_style((FAMILY, DESC_FONT))
        .x_label_formatter(&xl)
        .y_label_formatter(&yl)
        .bold_line_style(GRID_BOLD)
        .light_line_style(GRID_LIGHT)
        .draw()
        .map_err(plot_err)?;
    let (x_px, y_px) = chart.plotting_area().get_pixel_range();
    let map = |x: f64, y: f64| chart.backend_coord(&(x, y));
    body(&Frame {
        map: &map,
        x_px,
        y_px,
    })
}

/// Band, reference lines, series (bars, lines, markers), fit line; returns how many error
/// bars are shorter than their marker (so at most their caps show).
pub(super) fn draw_data(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    fig: &Figure,
    panel: &Panel,
    f: &Frame,
) -> io::Result<usize> {
    let px = |x: f64, y: f64| (f.map)(x, y);
    if let Some(b) = &panel.band {
        let (x0, _) = px(b.start, panel.yr.start);
        let (x1, _) = px(b.end, panel.yr.start);
        root.draw(&Rectangle::new(
            [(x0, f.y_px.start), (x1, f.y_px.end)],
            BAND_COLOR.mix(0.25).filled(),
        ))
        .map_err(plot_err)?;
    }
    for h in &panel.hlines {
        let (_, y) = px(fig.xr.start, h.y);
        let line = [(f.x_px.start, y), (f.x_px.end, y)];
        stroke(root, &line, REF_COLORS[0], Dash::Dotted, HLINE_W)?;
    }
    let (fits, refs): (Vec<&Curve>, Vec<&Curve>) = panel.curves.iter().partition(|c| c.on_top);
    for c in refs {
        let pts: Vec<(i32, i32)> = c.pts.iter().map(|p| px(p.0, p.1)).collect();
        stroke(root, &clip(&pts, f), c.color, c.dash, c.width)?;
    }
    let mut short = 0;
    for s in &panel.series {
        let c = s.style.rgb();
        let r = s.style.radius();
        for b in s.bars.iter().filter(|b| b.3 > b.2) {
            let (x, lo) = px(b.0, b.2);
            let (_, hi) = px(b.0, b.3);
            if (lo - hi).abs() <= 2 * r {
                short += 1;
            }
            let st = c.stroke_width(BAR_W);
            for seg in [
                vec![(x, lo), (x, hi)],
                vec![(x - 4, lo), (x + 4, lo)],
                vec![(x - 4, hi), (x + 4, hi)],
            ] {
                root.draw(&PathElement::new(seg, st)).map_err(plot_err)?;
            }
        }
        let pts: Vec<(i32, i32)> = s.bars.iter().map(|b| px(b.0, b.1)).collect();
        stroke(root, &pts, c, s.style.dash, SERIES_W)?;
    }
    // The fit line over the data lines, under the markers.
    for c in fits {
        let pts: Vec<(i32, i32)> = c.pts.iter().map(|p| px(p.0, p.1)).collect();
        stroke(
            root,
            &clip(&pts, f),
            c.color.mix(0.85).to_rgba(),
            c.dash,
            c.width,
        )?;
    }
    for s in &panel.series {
        for b in &s.bars {
            marker(root, px(b.0, b.1), &s.style)?;
        }
    }
    for h in &panel.hlines {
        hline_label(root, fig, panel, f, h)?;
    }
    Ok(short)
}

/// Points of `pts` inside the plotting rectangle (the curves are computed within the axis
/// ranges; this guards against rounding at the edges).
pub(super) fn clip(pts: &[(i32, i32)], f: &Frame) -> Vec<(i32, i32)> {
    pts.iter()
        .copied()
        .filter(|p| {
            (f.x_px.start - 1..=f.x_px.end + 1).contains(&p.0)
                && (f.y_px.start - 1..=f.y_px.end + 1).contains(&p.1)
        })
        .collect()
}

/// The label of `h` just above its line, at the end of the chart farther from the data.
pub(super) fn hline_label(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    fig: &Figure,
    panel: &Panel,
    f: &Frame,
    h: &HLine,
) -> io::Result<()> {
    let (_, y) = (f.map)(fig.xr.start, h.y);
    let label_w = text_width(&h.label, LEGEND_FONT) + 12;
    // Vertical distance (px) from the line to the nearest point under each end's label.
    let clearance = |left: bool| {
        panel
            .series
            .iter()
            .flat_map(|s| s.bars.iter())
            .map(|b| (f.map)(b.0, b.1))
            .filter(|p| {
                if left {
                    p.0 <= f.x_px.start + label_w
                } else {
                    p.0 >= f.x_px.end - label_w
                }
            })
            .map(|p| (p.1 - y).abs())
            .min()
            .unwrap_or(i32::MAX)
    };
    let left = clearance(true) > clearance(false);
    let (x, anchor) = if left {
        (f.x_px.start + 6, HPos::Left)
    } else {
        (f.x_px.end - 6, HPos::Right)
    };
    let style =
        TextStyle::from((FAMILY, LEGEND_FONT).into_font()).pos(Pos::new(anchor, VPos::Bottom));
    root.draw(&Text::new(h.label.as_str(), (x, y - 4), style))
        .map_err(plot_err)
}

/// A polyline through `pts` (px) in `color` with `dash`.
pub(super) fn stroke<C: Color>(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    pts: &[(i32, i32)],
    color: C,
    dash: Dash,
    width: u32,
) -> io::Result<()> {
    if pts.len() < 2 {
        return Ok(());
    }
    let st = color.stroke_width(width);
    let pts = pts.to_vec();
    match dash {
        Dash::Solid => root.draw(&PathElement::new(pts, st)),
        Dash::Dashed => root.draw(&DashedPathElement::new(pts, 12, 6, st)),
        Dash::Dotted => root.draw(&DashedPathElement::new(pts, 2, 4, st)),
        Dash::None => return Ok(()),
    }
    .map_err(plot_err)
}

/// The marker of `style` centred at `(x, y)` (px). Open markers have no fill, so what is
/// under them (a coinciding series' marker) shows through.
pub(super) fn marker(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    (x, y): (i32, i32),
    style: &Style,
) -> io::Result<()> {
    let c = style.rgb();
    let r = style.radius();
    let st = if style.filled {
        c.filled()
    } else {
        c.stroke_width(MARKER_W)
    };
    // Vertices of the polygonal shapes, clockwise from the top.
    let tri = |s: i32| {
        let h = (r as f64 * 0.87).round() as i32;
        vec![
            (x, y - s * r),
            (x + h, y + s * r / 2),
            (x - h, y + s * r / 2),
        ]
    };
    let poly = match style.marker {
        Marker::Circle => {
            return root.draw(&Circle::new((x, y), r, st)).map_err(plot_err);
        }
        Marker::Cross => {
            let d = r - 1;
            for seg in [
                vec![(x - d, y - d), (x + d, y + d)],
                vec![(x - d, y + d), (x + d, y - d)],
            ] {
                root.draw(&PathElement::new(seg, c.stroke_width(MARKER_W)))
                    .map_err(plot_err)?;
            }
            return Ok(());
        }
        Marker::Square => {
            let d = (r as f64 * 0.85).round() as i32;
            vec![
                (x - d, y - d),
                (x + d, y - d),
                (x + d, y + d),
                (x - d, y + d),
            ]
        }
        Marker::Diamond => vec![(x, y - r), (x + r, y), (x, y + r), (x - r, y)],
        Marker::Triangle => tri(1),
        Marker::InvertedTriangle => tri(-1),
    };
    if style.filled {
        root.draw(&Polygon::new(poly, st)).map_err(plot_err)
    } else {
        let mut closed = poly.clone();
        closed.push(poly[0]);
        root.draw(&PathElement::new(closed, st)).map_err(plot_err)
    }
}

/// The legend: `cols` columns of entries, row by row, from `y0` (px) down.
pub(super) fn draw_legend(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    entries: &[Entry],
    cols: i32,
    y0: i32,
) -> io::Result<()> {
    let col_w = (WIDTH as i32 - 2 * MARGIN) / cols;
    let text =
        TextStyle::from((FAMILY, LEGEND_FONT).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    for (i, e) in entries.iter().enumerate() {
        let (row, col) = (i as i32 / cols, i as i32 % cols);
        let x = MARGIN + 8 + col * col_w;
        let y = y0 + row * ROW_H + ROW_H / 2;
        let line = [(x, y), (x + KEY_W, y)];
        match &e.key {
            Key::Series(s) => {
                stroke(root, &line, s.rgb(), s.dash, SERIES_W)?;
                marker(root, (x + KEY_W / 2, y), s)?;
            }
            Key::Line { color, dash, width } => stroke(root, &line, *color, *dash, *width)?,
            Key::Patch => {
                root.draw(&Rectangle::new(
                    [(x + 4, y - 7), (x + KEY_W - 4, y + 7)],
                    BAND_COLOR.mix(0.25).filled(),
                ))
                .map_err(plot_err)?;
                root.draw(&Rectangle::new(
                    [(x + 4, y - 7), (x + KEY_W - 4, y + 7)],
                    BAND_COLOR.stroke_width(1),
                ))
                .map_err(plot_err)?;
            }
        }
        root.draw(&Text::new(
            e.label.as_str(),
            (x + KEY_W + 10, y),
            text.clone(),
        ))
        .map_err(plot_err)?;
    }
    Ok(())
}
