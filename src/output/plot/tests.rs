//! Tests of the SVG plots.

use super::*;

fn valid(s: &str) -> &str {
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

/// Markers drawn in `color`: circles, polygons (filled shapes) and closed outlines.
fn shapes_in(s: &str, (r, g, b): (u8, u8, u8)) -> (usize, usize) {
    let hex = format!("#{r:02X}{g:02X}{b:02X}");
    let circles = s
        .lines()
        .filter(|l| l.starts_with("<circle") && l.contains(&hex))
        .count();
    let polys = s
        .lines()
        .filter(|l| l.starts_with("<polygon") && l.contains(&hex))
        .count();
    (circles, polys)
}

fn msd_plot(series: Vec<Series>) -> MsdPlot {
    MsdPlot {
        title: "MSD test".into(),
        x_label: "t (time, a/V)".into(),
        y_label: "MSD(t) = ⟨|Δ|²⟩ (length², a²)".into(),
        d_unit: "length²/time".into(),
        series,
        references: vec![DiffusionLine {
            symbol: "D_bulk".into(),
            d: 0.1,
        }],
        fit: Some(MsdFit {
            d: 0.098,
            d_stderr: Some(0.0031),
            intercept: 0.5,
            t_min: 20.0,
            t_max: 400.0,
        }),
        caption: vec!["a caption line".into()],
    }
}

fn good_msd() -> Vec<Point> {
    (1..=20)
        .map(|i| {
            let t = 1.5f64.powi(i);
            (t, 6.0 * 0.1 * t, 0.05 * t)
        })
        .collect()
}

#[test]
fn msd_plot_labels_axes_reference_and_fit_and_skips_bad_points() {
    let mut bad = good_msd();
    bad.extend([
        (0.0, 1.0, 0.1),
        (-1.0, 1.0, 0.1),
        (5.0, 0.0, 0.1),
        (5.0, -2.0, 0.1),
        (f64::NAN, 1.0, 0.0),
        (3.0, f64::INFINITY, 0.0),
        (f64::NEG_INFINITY, 3.0, 0.0),
        (2.0, 1.0, f64::NAN),
    ]);
    let style = Style::auto(0);
    let plot = msd_plot(vec![
        Series {
            label: "engine".into(),
            points: bad,
            style,
        },
        Series {
            label: "empty".into(),
            points: vec![(f64::NAN, 1.0, 0.0)],
            style: Style::auto(1),
        },
    ]);
    let s = msd_svg(&plot).unwrap();
    let s = valid(&s);
    for text in [
        "MSD test",
        "t (time, a/V)",
        "MSD(t) = ⟨|Δ|²⟩ (length², a²)",
        "6 D_bulk t (D_bulk = 0.1 length²/time)",
        "fit c + 6 D t: D = 0.0980 ± 0.0031 length²/time",
        "fit window t ∈ [20, 400]",
        "a caption line",
        "Error bars: ±1σ",
        "engine",
    ] {
        assert!(s.contains(text), "missing {text:?}");
    }
    // A series with nothing drawable has no legend entry.
    assert!(!s.contains("empty"));
    // Only drawable points get markers: 20 good ones and the one with a NaN error bar,
    // plus the legend's marker.
    assert_eq!(shapes_in(s, style.color), (22, 0), "{s}");
    // The shaded window is one filled rectangle in the band colour (and the legend's), and
    // the fitted line runs across it, from edge to edge, on the chart.
    assert_eq!(s.matches("fill=\"#FFC878\"").count(), 2, "{s}");
    let band = s
        .lines()
        .find(|l| l.starts_with("<rect") && l.contains("fill=\"#FFC878\""))
        .unwrap();
    let attr = |name: &str| -> i32 {
        let v = band.split(&format!(" {name}=\"")).nth(1).unwrap();
        v.split('"').next().unwrap().parse().unwrap()
    };
    let (x0, x1) = (attr("x"), attr("x") + attr("width"));
    let fit = polylines(s, (230, 120, 0), 3);
    assert_eq!(fit.len(), 2, "chart and legend: {fit:?}");
    let xs: Vec<i32> = fit[0].iter().map(|p| p.0).collect();
    assert!(
        (xs[0] - x0).abs() <= 1 && (xs[xs.len() - 1] - x1).abs() <= 1,
        "{xs:?}"
    );
    // Where t = 20 and 400 fall on the padded log axis over t = 1.5..1.5²⁰, whose plotting
    // area runs from x = 100 px (margin and y label area) to 770 px (right margin).
    let (lo, hi) = (1.5f64, 1.5f64.powi(20));
    let f = (hi / lo).powf(0.05);
    let at = |t: f64| 100.0 + 670.0 * (t * f / lo).ln() / (hi * f * f / lo).ln();
    assert!((x0 as f64 - at(20.0)).abs() <= 4.0, "{x0} vs {}", at(20.0));
    assert!(
        (x1 as f64 - at(400.0)).abs() <= 4.0,
        "{x1} vs {}",
        at(400.0)
    );
}

#[test]
fn a_reference_named_d_rr_is_labelled_d_rr() {
    let mut plot = msd_plot(vec![Series {
        label: "engine".into(),
        points: good_msd(),
        style: Style::auto(0),
    }]);
    plot.references = vec![DiffusionLine {
        symbol: "D_rr".into(),
        d: 0.08,
    }];
    plot.fit = Some(MsdFit {
        d_stderr: None,
        ..plot.fit.unwrap()
    });
    let s = msd_svg(&plot).unwrap();
    assert!(s.contains("6 D_rr t (D_rr = 0.08 length²/time)"));
    assert!(!s.contains("D_bulk"));
    assert!(s.contains("D = 0.098 (σ unknown: one realization)"));
}

#[test]
fn empty_and_degenerate_plots_are_still_valid_svg() {
    let s = msd_svg(&msd_plot(vec![])).unwrap();
    assert!(valid(&s).contains("no data") && s.contains("MSD test"));
    // Nothing to draw, so no reference, fit or legend, but the axes are labelled.
    assert!(!s.contains("6 D_bulk t") && s.contains("t (time, a/V)"));
    let zeros = msd_plot(vec![Series {
        label: "z".into(),
        points: vec![(0.0, 0.0, 0.0), (1.0, 0.0, 1.0)],
        style: Style::auto(0),
    }]);
    assert!(valid(&msd_svg(&zeros).unwrap()).contains("no data"));
    let one = RatioPlot {
        title: "one point".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        log_x: true,
        series: vec![Series {
            label: "a".into(),
            points: vec![(2.0, 0.5, 0.0)],
            style: Style::auto(0),
        }],
        hlines: vec![HLine::d_bulk()],
        caption: vec![],
    };
    let s = ratio_svg(&one).unwrap();
    // The point and the legend's marker; no error bar, so no note.
    assert_eq!(valid(&s).matches("<circle").count(), 2);
    assert!(!s.contains("Error bars"));
    let nothing = RatioPlot {
        series: vec![],
        log_x: false,
        ..one
    };
    let s = ratio_svg(&nothing).unwrap();
    assert!(valid(&s).contains("no data") && !s.contains("D = D_bulk"));
}

fn ratio_plot(log_x: bool) -> RatioPlot {
    let a = vec![
        (0.1, 0.95, 0.02),
        (1.0, 0.5, 0.1),
        (10.0, 0.05, 0.0001),
        (0.0, 1.0, 0.0),
    ];
    let b = vec![
        (0.2, 0.9, 0.03),
        (-3.0, 0.5, 0.0),
        (2.0, 0.3, f64::INFINITY),
    ];
    RatioPlot {
        title: "D/D_bulk against λ/L".into(),
        x_label: "λ/L".into(),
        y_label: "D/D_bulk".into(),
        log_x,
        series: vec![
            Series {
                label: "periodic L = 100".into(),
                points: a,
                style: Style::grouped(0, 0),
            },
            Series {
                label: "periodic L = 200".into(),
                points: b,
                style: Style::grouped(0, 1),
            },
        ],
        hlines: vec![HLine::d_bulk()],
        caption: vec!["the caption".into()],
    }
}

#[test]
fn ratio_plot_has_labels_error_bars_and_log_axis_skips_nonpositive_x() {
    let s = ratio_svg(&ratio_plot(true)).unwrap();
    let s = valid(&s);
    for text in [
        "D/D_bulk against λ/L",
        "λ/L",
        "periodic L = 100",
        "periodic L = 200",
        "the caption",
    ] {
        assert!(s.contains(text), "missing {text:?}");
    }
    // The y = 1 label twice: on the chart and in the legend.
    assert_eq!(s.matches("D = D_bulk").count(), 2, "{s}");
    // Filled circles: 3 drawable points of `a` and the legend; `b` has open squares.
    assert_eq!(shapes_in(s, Style::grouped(0, 0).color), (4, 0));
    assert_eq!(s.matches("<circle").count(), 4);
    // Error bars: 3 of `a` (the σ = 10⁻⁴ one too short to see), 1 of `b`; the infinite σ
    // draws none.
    assert!(s.contains("1 of 4 are shorter than their markers"), "{s}");
    // Each bar is drawn (1 px, the series' colour, shared by `a` and `b`) with two caps.
    let bars = polylines(s, Style::grouped(0, 0).color, 1);
    assert_eq!(bars.len(), 4 * 3, "{bars:?}");
    assert!(bars.iter().all(|p| p.len() == 2));
    // A linear x axis keeps x = 0.
    let s = ratio_svg(&ratio_plot(false)).unwrap();
    assert_eq!(valid(&s).matches("<circle").count(), 5);
}

#[test]
fn series_styles_are_distinct_and_drawn_as_styled() {
    let autos: std::collections::HashSet<_> = (0..6)
        .map(|i| {
            let s = Style::auto(i);
            (s.color, s.marker)
        })
        .collect();
    assert_eq!(autos.len(), 6);
    let dashed: std::collections::HashSet<_> = (0..18)
        .map(|i| (Style::auto(i).color, Style::auto(i).dash))
        .collect();
    assert_eq!(dashed.len(), 18);
    // Within a group: different shape, fill and dash; across groups: different colour and
    // shape.
    let (a, b, c) = (
        Style::grouped(0, 0),
        Style::grouped(0, 1),
        Style::grouped(1, 0),
    );
    assert!(a.marker != b.marker && a.filled != b.filled && a.dash != b.dash);
    assert!(a.color == b.color && a.color != c.color && a.marker != c.marker);

    // Drawn: the open square member shows as closed outlines, the dashed line as many
    // short segments, the filled triangle as polygons.
    let mut p = ratio_plot(true);
    p.series.push(Series {
        label: "antipodal L = 100".into(),
        points: vec![(0.1, 0.9, 0.0), (1.0, 0.4, 0.0), (10.0, 0.02, 0.0)],
        style: c,
    });
    let s = ratio_svg(&p).unwrap();
    assert_eq!(shapes_in(&s, c.color), (0, 4), "{s}");
    // The open squares of `b` (same colour as `a`) are closed 5-vertex outlines: its two
    // drawable points and the legend key; its dashed line is many short 2-vertex pieces.
    let lines = polylines(&s, b.color, 2);
    let closed = lines
        .iter()
        .filter(|p| p.len() == 5 && p[0] == p[4])
        .count();
    assert_eq!(closed, 3, "{lines:?}");
    let dashes = lines
        .iter()
        .filter(|p| p.len() == 2 && (p[0].0 - p[1].0).abs().max((p[0].1 - p[1].1).abs()) <= 13)
        .count();
    assert!(dashes >= 20, "{dashes}: {lines:?}");
    // `a` is solid: one polyline through its 3 points, and one in the legend.
    let solid = lines.iter().filter(|p| p.len() == 3).count();
    assert_eq!(solid, 1, "{lines:?}");
}

/// The vertices of every `<polyline>` in `color` with stroke width `w`.
fn polylines(s: &str, (r, g, b): (u8, u8, u8), w: u32) -> Vec<Vec<(i32, i32)>> {
    let stroke = format!("stroke=\"#{r:02X}{g:02X}{b:02X}\" stroke-width=\"{w}\"");
    s.lines()
        .filter(|l| l.starts_with("<polyline") && l.contains(&stroke))
        .map(|l| {
            let pts = l
                .split("points=\"")
                .nth(1)
                .unwrap()
                .split('"')
                .next()
                .unwrap();
            pts.split_whitespace()
                .map(|p| {
                    let (x, y) = p.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect()
        })
        .collect()
}

#[test]
fn number_formats() {
    assert_eq!(fmt_num(0.1), "0.1");
    assert_eq!(tick_label(1, 5, false), "10⁵");
    assert_eq!(tick_label(2, -5, false), "2×10⁻⁵");
    assert_eq!(tick_label(25, -6, false), "2.5×10⁻⁵");
    assert_eq!(tick_label(-1, -3, false), "-10⁻³");
    assert_eq!(tick_label(5, -1, true), "0.5");
    assert_eq!(tick_label(15, 2, true), "1500");
    assert_eq!(tick_label(125, -4, true), "0.0125");
    assert_eq!(tick_label(-30, -1, true), "-3");
    assert_eq!(tick_label(0, -7, false), "0");
    assert_eq!(fmt_num(0.012346), "0.01235");
    assert_eq!(fmt_num(1234.4), "1234");
    assert_eq!(fmt_num(2.5e-7), "2.500×10⁻⁷");
    assert_eq!(fmt_num(-3.0e12), "-3.000×10¹²");
    assert_eq!(fmt_pm(0.7891, 0.0251), "0.789 ± 0.025");
    assert_eq!(fmt_pm(123.4, 5.6), "123.4 ± 5.6");
    assert_eq!(fmt_pm(1.234e-6, 4.5e-8), "(1.234 ± 0.045)×10⁻⁶");
    assert_eq!(fmt_pm(3.31e-4, 1.0e-5), "(3.31 ± 0.10)×10⁻⁴");
    assert_eq!(
        wrap("aaa bbb ccc", text_width("aaa bbb", 16.0), 16.0),
        ["aaa bbb", "ccc"]
    );
    // Never broken next to `=` or `±`.
    let w = text_width("x D = 0.79", 16.0);
    assert_eq!(
        wrap("x D = 0.79 ± 0.03", w, 16.0),
        ["x", "D\u{a0}=\u{a0}0.79\u{a0}±\u{a0}0.03"]
    );
}
