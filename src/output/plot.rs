//! SVG plots (plotters' SVG backend: text is emitted as `<text>` elements, so no system font
//! library is needed). Each plot is drawn into a `String` and written with
//! [`super::atomic_write`].
//!
//! Points that cannot be drawn are skipped, never drawn wrong: NaN or infinite coordinates
//! anywhere, and zero or negative values on a logarithmic axis. An empty plot still produces a
//! valid SVG with its axes and a "no data" note.

use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::io;
use std::ops::Range;
use std::path::Path;

use super::atomic_write;

/// One plotted series' points `(x, y, y_err)`.
pub type Points = Vec<(f64, f64, f64)>;

/// A drawable point `(x, y, bar_low, bar_high)`.
type Bar = (f64, f64, f64, f64);

const SIZE: (u32, u32) = (800, 600);
const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

fn plot_err<E: std::fmt::Display>(e: E) -> io::Error {
    io::Error::other(format!("plotting: {e}"))
}

/// A point `(x, y, y_err)` with its error bar `[lo, hi]`, or `None` when it cannot be drawn.
/// On a log y axis the bar's lower end is cut at `y/10` rather than reaching ≤ 0.
fn drawable((x, y, e): (f64, f64, f64), log_x: bool, log_y: bool) -> Option<Bar> {
    if !(x.is_finite() && y.is_finite()) || (log_x && x <= 0.0) || (log_y && y <= 0.0) {
        return None;
    }
    let e = if e.is_finite() { e.abs() } else { 0.0 };
    let lo = if log_y && y - e <= 0.0 {
        y / 10.0
    } else {
        y - e
    };
    Some((x, y, lo, y + e))
}

/// Axis range covering `vals`, padded; a fallback when there are none.
fn axis_range(vals: impl Iterator<Item = f64>, log: bool) -> Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return if log { 1.0..10.0 } else { 0.0..1.0 };
    }
    if log {
        if hi <= lo {
            return lo / 2.0..hi * 2.0;
        }
        let f = (hi / lo).powf(0.05);
        lo / f..hi * f
    } else {
        let pad = if hi > lo {
            0.05 * (hi - lo)
        } else {
            0.5 * lo.abs().max(1.0)
        };
        lo - pad..hi + pad
    }
}

fn fmt_tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-3..1e4).contains(&a) {
        format!("{}", (v * 1e6).round() / 1e6)
    } else {
        format!("{v:.0e}")
    }
}

/// Log–log plot of MSD(t): one line with markers and error bars per series
/// `(label, [(t, msd, stderr)])`, and optionally a reference line `(label, slope)` drawn as
/// `MSD = slope · t` (e.g. `6 D t`). Written atomically as SVG to `path`.
pub fn plot_msd_loglog<S: AsRef<str>, L: AsRef<str>>(
    path: &Path,
    title: &str,
    series: &[(S, Points)],
    line: Option<(L, f64)>,
) -> io::Result<()> {
    let pts: Vec<(String, Vec<Bar>)> = series
        .iter()
        .map(|(l, v)| {
            let d = v.iter().filter_map(|&p| drawable(p, true, true)).collect();
            (l.as_ref().to_string(), d)
        })
        .collect();
    let xr = axis_range(pts.iter().flat_map(|(_, v)| v.iter().map(|p| p.0)), true);
    let line = line
        .map(|(l, s)| (l.as_ref().to_string(), s))
        .filter(|(_, s)| s.is_finite() && *s > 0.0);
    let mut ys: Vec<f64> = pts
        .iter()
        .flat_map(|(_, v)| v.iter().flat_map(|p| [p.2, p.3]))
        .collect();
    if let Some((_, s)) = &line {
        if pts.iter().any(|(_, v)| !v.is_empty()) {
            ys.extend([s * xr.start, s * xr.end]);
        }
    }
    let yr = axis_range(ys.into_iter(), true);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(75)
            .build_cartesian_2d(xr.clone().log_scale(), yr.clone().log_scale())
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("t")
            .y_desc("MSD")
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .x_label_formatter(&|v| fmt_tick(*v))
            .y_label_formatter(&|v| fmt_tick(*v))
            .draw()
            .map_err(plot_err)?;
        let any = draw_bars(&mut chart, &pts)?;
        if let (Some((label, s)), true) = (&line, any) {
            let s = *s;
            let n = 50;
            let ln = (xr.end / xr.start).ln();
            let xs = (0..=n).map(|i| xr.start * (ln * i as f64 / n as f64).exp());
            chart
                .draw_series(DashedLineSeries::new(
                    xs.map(|x| (x, s * x))
                        .filter(|&(_, y)| y >= yr.start && y <= yr.end),
                    8,
                    5,
                    BLACK.stroke_width(1),
                ))
                .map_err(plot_err)?
                .label(label.as_str())
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        }
        finish(&root, &mut chart, any)?;
    }
    atomic_write(path, svg.as_bytes())
}

/// Plot of a ratio (e.g. `D/D_bulk`) against `x` (e.g. `λ/L`): markers joined by lines with
/// `±yerr` bars, one colour per series `(label, [(x, y, yerr)])`, a dotted reference at
/// `y = 1`, and a logarithmic x axis when `log_x`. Written atomically as SVG to `path`.
pub fn plot_ratio_vs_x<S: AsRef<str>>(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(S, Points)],
    log_x: bool,
) -> io::Result<()> {
    let pts: Vec<(String, Vec<Bar>)> = series
        .iter()
        .map(|(l, v)| {
            let mut d: Vec<_> = v
                .iter()
                .filter_map(|&p| drawable(p, log_x, false))
                .collect();
            d.sort_by(|a, b| a.0.total_cmp(&b.0));
            (l.as_ref().to_string(), d)
        })
        .collect();
    let xr = axis_range(pts.iter().flat_map(|(_, v)| v.iter().map(|p| p.0)), log_x);
    // Keep 0 and 1 in view: the ratio's two limits.
    let yr = axis_range(
        pts.iter()
            .flat_map(|(_, v)| v.iter().flat_map(|p| [p.2, p.3]))
            .chain([0.0, 1.0]),
        false,
    );
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        if log_x {
            let chart = ChartBuilder::on(&root)
                .caption(title, ("sans-serif", 22))
                .margin(15)
                .x_label_area_size(45)
                .y_label_area_size(65)
                .build_cartesian_2d(xr.clone().log_scale(), yr.clone())
                .map_err(plot_err)?;
            ratio_body(&root, chart, &pts, &xr, x_label, y_label)?;
        } else {
            let chart = ChartBuilder::on(&root)
                .caption(title, ("sans-serif", 22))
                .margin(15)
                .x_label_area_size(45)
                .y_label_area_size(65)
                .build_cartesian_2d(xr.clone(), yr.clone())
                .map_err(plot_err)?;
            ratio_body(&root, chart, &pts, &xr, x_label, y_label)?;
        }
    }
    atomic_write(path, svg.as_bytes())
}

type Chart<'a, 'b, X> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<X, RangedCoordf64>>;

fn ratio_body<'a, 'b: 'a, X>(
    root: &DrawingArea<SVGBackend<'b>, Shift>,
    mut chart: Chart<'a, 'b, X>,
    pts: &[(String, Vec<Bar>)],
    xr: &Range<f64>,
    x_label: &str,
    y_label: &str,
) -> io::Result<()>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .x_label_formatter(&|v| fmt_tick(*v))
        .y_label_formatter(&|v| fmt_tick(*v))
        .draw()
        .map_err(plot_err)?;
    chart
        .draw_series(DashedLineSeries::new(
            [(xr.start, 1.0), (xr.end, 1.0)],
            3,
            4,
            BLACK.stroke_width(1),
        ))
        .map_err(plot_err)?;
    let any = draw_bars(&mut chart, pts)?;
    finish(root, &mut chart, any)
}

/// Each non-empty series as a line, its points and its error bars, in the palette's colours;
/// returns whether anything was drawn. Shared by both plots.
fn draw_bars<'a, 'b: 'a, X, Y>(
    chart: &mut ChartContext<'a, SVGBackend<'b>, Cartesian2d<X, Y>>,
    pts: &[(String, Vec<Bar>)],
) -> io::Result<bool>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let mut any = false;
    for (i, (label, v)) in pts.iter().enumerate() {
        if v.is_empty() {
            continue;
        }
        any = true;
        let c = COLORS[i % COLORS.len()];
        chart
            .draw_series(LineSeries::new(
                v.iter().map(|p| (p.0, p.1)),
                c.stroke_width(2),
            ))
            .map_err(plot_err)?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        chart
            .draw_series(v.iter().map(|p| Circle::new((p.0, p.1), 3, c.filled())))
            .map_err(plot_err)?;
        chart
            .draw_series(
                v.iter()
                    .filter(|p| p.3 > p.2)
                    .map(|p| PathElement::new(vec![(p.0, p.2), (p.0, p.3)], c)),
            )
            .map_err(plot_err)?;
    }
    Ok(any)
}

/// Legend, or a "no data" note when nothing could be drawn; then flush the backend.
fn finish<'a, 'b: 'a, X, Y>(
    root: &DrawingArea<SVGBackend<'b>, Shift>,
    chart: &mut ChartContext<'a, SVGBackend<'b>, Cartesian2d<X, Y>>,
    any: bool,
) -> io::Result<()>
where
    X: Ranged,
    Y: Ranged,
{
    if any {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(plot_err)?;
    } else {
        let (w, h) = root.dim_in_pixel();
        root.draw(&Text::new(
            "no data to plot",
            (w as i32 / 2 - 60, h as i32 / 2),
            ("sans-serif", 20),
        ))
        .map_err(plot_err)?;
    }
    root.present().map_err(plot_err)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn svg(path: &Path) -> String {
        let s = std::fs::read_to_string(path).unwrap();
        assert!(
            s.starts_with("<svg") && s.trim_end().ends_with("</svg>"),
            "{s}"
        );
        assert!(
            !s.contains("NaN") && !s.contains("inf"),
            "non-finite coordinate in SVG"
        );
        s
    }

    #[test]
    fn msd_plot_draws_text_and_skips_bad_points() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("msd.svg");
        let good: Vec<(f64, f64, f64)> = (1..=20)
            .map(|i| {
                let t = 1.5f64.powi(i);
                (t, 6.0 * 0.1 * t, 0.05 * t)
            })
            .collect();
        let mut bad = good.clone();
        bad.extend([
            (0.0, 1.0, 0.1),
            (-1.0, 1.0, 0.1),
            (5.0, 0.0, 0.1),
            (f64::NAN, 1.0, 0.0),
            (3.0, f64::INFINITY, 0.0),
            (2.0, 1.0, f64::NAN),
        ]);
        plot_msd_loglog(
            &p,
            "MSD test",
            &[("engine", bad), ("empty", vec![])],
            Some(("6 D t", 0.6)),
        )
        .unwrap();
        let s = svg(&p);
        assert!(s.contains("<text") && s.contains("MSD test") && s.contains("6 D t"));
        assert!(s.contains("engine"));
        // Only drawable points get markers: 20 good ones and the one with a NaN error bar.
        assert_eq!(s.matches("<circle").count(), 21, "{s}");
    }

    #[test]
    fn empty_and_degenerate_plots_are_still_valid_svg() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("e.svg");
        let none: &[(&str, Points)] = &[];
        plot_msd_loglog(&p, "empty", none, Some(("line", 1.0))).unwrap();
        assert!(svg(&p).contains("no data"));
        plot_msd_loglog(
            &p,
            "zeros",
            &[("z", vec![(0.0, 0.0, 0.0)])],
            None::<(&str, f64)>,
        )
        .unwrap();
        assert!(svg(&p).contains("no data"));
        plot_ratio_vs_x(
            &p,
            "one point",
            "x",
            "y",
            &[("a", vec![(2.0, 0.5, 0.0)])],
            true,
        )
        .unwrap();
        assert_eq!(svg(&p).matches("<circle").count(), 1);
        plot_ratio_vs_x(&p, "nothing", "x", "y", none, false).unwrap();
        assert!(svg(&p).contains("no data"));
    }

    #[test]
    fn ratio_plot_has_error_bars_and_log_axis_skips_nonpositive_x() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.svg");
        let a = vec![
            (0.1, 0.95, 0.02),
            (1.0, 0.5, 0.03),
            (10.0, 0.05, 0.01),
            (0.0, 1.0, 0.0),
        ];
        let b = vec![(0.2, 0.9, 0.02), (-3.0, 0.5, 0.0), (2.0, 0.3, 0.0)];
        plot_ratio_vs_x(
            &p,
            "D/D_bulk",
            "λ/L",
            "D/D_bulk",
            &[("L=100", a.clone()), ("L=200", b)],
            true,
        )
        .unwrap();
        let s = svg(&p);
        assert!(s.contains("L=100") && s.contains("L=200") && s.contains("λ/L"));
        assert_eq!(s.matches("<circle").count(), 5);
        // A linear x axis keeps x = 0 (and owned labels in a Vec work as the CLI passes them).
        let owned: Vec<(String, Points)> = vec![("a".to_string(), a)];
        plot_ratio_vs_x(&p, "lin", "x", "y", &owned, false).unwrap();
        assert_eq!(svg(&p).matches("<circle").count(), 4);
    }
}
