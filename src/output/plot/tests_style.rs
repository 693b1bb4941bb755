//! Tests of the shared plot style: tick positions and labels, fonts equal across plot kinds,
//! and each series' own marker on the chart and in the legend (issue 23 F).

use super::ticks::{linear_ticks, log_ticks, Ticks, MAX_MAJOR};
use super::*;

/// The checks every axis's ticks pass: 2 to [`MAX_MAJOR`] labelled ticks, ascending, inside
/// `[lo, hi]`, labels all different and never in `1e-3` form; minor ticks inside, none on a
/// labelled one, and no two grid lines closer than 1/70 of the axis (in its own scale).
fn check(t: &Ticks, lo: f64, hi: f64, log: bool) {
    let what = format!("[{lo:e}, {hi:e}] {t:?}");
    assert!(
        (2..=MAX_MAJOR).contains(&t.major.len()),
        "{} labelled ticks: {what}",
        t.major.len()
    );
    assert_eq!(t.labels.len(), t.major.len(), "{what}");
    let tol = (hi - lo).abs() * 1e-12;
    for w in t.major.windows(2) {
        assert!(w[0] < w[1], "not ascending: {what}");
    }
    for v in t.major.iter().chain(&t.minor) {
        assert!(*v >= lo - tol && *v <= hi + tol, "{v:e} outside: {what}");
        assert!(v.is_finite(), "{what}");
    }
    let mut labels = t.labels.clone();
    labels.sort();
    labels.dedup();
    assert_eq!(labels.len(), t.labels.len(), "a label repeats: {what}");
    for l in &t.labels {
        assert!(!l.is_empty() && !l.contains('e'), "label {l:?}: {what}");
    }
    for m in &t.minor {
        assert!(!t.major.contains(m), "minor on a major tick: {what}");
    }
    let scale = |v: f64| if log { v.log10() } else { v };
    let mut grid: Vec<f64> = t.major.iter().chain(&t.minor).map(|v| scale(*v)).collect();
    grid.sort_by(f64::total_cmp);
    let span = scale(hi) - scale(lo);
    for w in grid.windows(2) {
        assert!(
            w[1] - w[0] >= span / 70.0,
            "grid lines {:e} and {:e} closer than 1/70 of the axis: {what}",
            w[0],
            w[1]
        );
    }
}

#[test]
fn log_tick_labels_are_unique_and_minor_lines_sparse_for_many_ranges() {
    let mut n = 0;
    // From a tenth of a decade to 600 decades, starting anywhere from the subnormals up.
    let spans = [
        0.03, 0.1, 0.2, 0.35, 0.5, 0.7, 0.9, 1.0, 1.2, 1.5, 1.9, 2.0, 2.5, 3.0, 3.2, 4.5, 7.9, 8.1,
        12.0, 25.0, 40.0, 41.0, 45.0, 60.0, 61.0, 100.0, 300.0, 600.0,
    ];
    for i in 0..=310 {
        let e_lo = -320.0 + 2.0 * i as f64 + 0.37 * (i % 3) as f64;
        for &span in &spans {
            let e_hi = e_lo + span;
            if e_hi > 307.5 {
                continue;
            }
            let (lo, hi) = (10f64.powf(e_lo), 10f64.powf(e_hi));
            check(&log_ticks(lo, hi), lo, hi, true);
            n += 1;
        }
    }
    assert!(n > 5000, "{n} ranges");
    // The range of cost.svg's error axis, where plotters' ticks drew `10⁻⁵` twice (its
    // light points reach 10 × 10⁻⁶ and then 10⁻⁵ itself) over a band of 100 light lines.
    let t = log_ticks(1.0e-6, 1.585e-5);
    check(&t, 1.0e-6, 1.585e-5, true);
    assert_eq!(t.labels.iter().filter(|l| *l == "10⁻⁵").count(), 1, "{t:?}");
    // Powers of ten in the 10⁻³ form outside [0.01, 10⁴), plain numbers inside.
    assert_eq!(log_ticks(2e-4, 30.0).labels[0], "10⁻³");
    assert_eq!(log_ticks(0.5, 2000.0).labels, ["1", "10", "100", "1000"]);
    assert_eq!(
        log_ticks(1.5e-6, 3.2e-5).labels,
        ["2×10⁻⁶", "5×10⁻⁶", "10⁻⁵", "2×10⁻⁵"]
    );
}

#[test]
fn linear_tick_labels_are_unique_for_many_ranges() {
    for i in 0..400 {
        let c = (i as f64 - 200.0) * 0.731;
        for e in [-12, -5, -2, 0, 1, 3, 5, 9, 15] {
            for w in [0.013, 0.4, 1.0, 2.2, 7.0, 30.0] {
                let width = w * 10f64.powi(e);
                let (lo, hi) = (c * 10f64.powi(e), c * 10f64.powi(e) + width);
                check(&linear_ticks(lo, hi), lo, hi, false);
            }
        }
    }
    // Ends as far apart as f64 allows: finite ticks, two labels.
    let r = axis_range([-1.7e308, 1.7e308].into_iter(), false);
    assert!(r.start.is_finite() && r.end.is_finite(), "{r:?}");
    let t = linear_ticks(r.start, r.end);
    assert!(
        t.major.iter().all(|v| v.is_finite()) && t.labels.len() >= 2,
        "{t:?}"
    );
    assert!(t
        .labels
        .iter()
        .all(|l| !l.contains("inf") && !l.contains("NaN")));
    assert_eq!(
        linear_ticks(-0.05, 1.05).labels,
        ["0", "0.2", "0.4", "0.6", "0.8", "1"]
    );
    assert_eq!(
        linear_ticks(0.0, 3e5).labels,
        ["0", "5×10⁴", "10⁵", "1.5×10⁵", "2×10⁵", "2.5×10⁵", "3×10⁵"]
    );
}

/// A `<text>` element of an SVG: its attributes and content.
#[derive(Debug)]
struct Text {
    x: f64,
    anchor: String,
    dy: String,
    size: f64,
    rotated: bool,
    content: String,
}

fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let v = tag.split(&format!(" {name}=\"")).nth(1)?;
    v.split('"').next()
}

fn texts(svg: &str) -> Vec<Text> {
    svg.split("<text")
        .skip(1)
        .map(|t| {
            let (tag, rest) = t.split_once('>').unwrap();
            let content = rest.split("</text>").next().unwrap().trim().to_string();
            let num = |n: &str| attr(tag, n).unwrap().parse::<f64>().unwrap();
            Text {
                x: num("x"),
                anchor: attr(tag, "text-anchor").unwrap().to_string(),
                dy: attr(tag, "dy").unwrap().to_string(),
                size: num("font-size"),
                rotated: tag.contains("rotate("),
                content,
            }
        })
        .collect()
}

/// Font sizes (px) of each role of text in `svg`: title, axis labels, tick labels, legend,
/// caption. Every role must be present and of one size.
fn font_sizes(svg: &str, title: &str, x_label: &str, y_label: &str) -> [f64; 5] {
    let t = texts(svg);
    let one = |role: &str, f: &dyn Fn(&Text) -> bool| -> f64 {
        let sizes: Vec<f64> = t.iter().filter(|x| f(x)).map(|x| x.size).collect();
        assert!(!sizes.is_empty(), "no {role} in {svg}");
        assert!(
            sizes.iter().all(|s| *s == sizes[0]),
            "{role} in sizes {sizes:?}"
        );
        sizes[0]
    };
    let tick = |x: &Text| {
        !x.rotated
            && x.content != title
            && ((x.anchor == "end" && x.dy == "0.5ex")
                || (x.anchor == "middle" && x.dy == "0.76em"))
    };
    let legend_x = t
        .iter()
        .filter(|x| x.anchor == "start" && x.dy == "0.5ex")
        .map(|x| x.x)
        .fold(f64::INFINITY, f64::min);
    [
        one("title", &|x| x.content == title),
        one("axis label", &|x| {
            x.content == x_label || x.content == y_label
        }),
        one("tick label", &tick),
        one("legend", &|x| x.anchor == "start" && x.x == legend_x),
        one("caption", &|x| x.anchor == "start" && x.dy == "0.76em"),
    ]
}

/// The tick labels of `svg` (both axes), in order.
fn tick_labels(svg: &str, title: &str) -> Vec<String> {
    texts(svg)
        .into_iter()
        .filter(|x| {
            !x.rotated
                && x.content != title
                && ((x.anchor == "end" && x.dy == "0.5ex")
                    || (x.anchor == "middle" && x.dy == "0.76em"))
        })
        .map(|x| x.content)
        .collect()
}

fn series(label: &str, pts: Vec<Point>, i: usize) -> Series {
    Series {
        label: label.into(),
        points: pts,
        style: Style::auto(i),
    }
}

fn pdf_plot(curves: usize) -> PdfPlot {
    PdfPlot {
        title: "Density of |Δx|: test".into(),
        x_label: "|Δx| (length, a)".into(),
        y_label: "density of |Δx| (1/a)".into(),
        curves: (0..curves)
            .map(|i| {
                let s = 0.001 * 3f64.powi(i as i32);
                PdfCurve {
                    label: format!("t = {}", 10 * (i + 1)),
                    points: [0.3, 1.0, 3.0]
                        .iter()
                        .map(|u| (u * s, 0.5 / s / (1.0 + u * u), 0.02 / s))
                        .collect(),
                    sigma: s,
                }
            })
            .collect(),
        power_anchor: Some((0.3, 0.1)),
        caption: vec!["a caption".into()],
    }
}

#[test]
fn fonts_are_the_same_in_every_plot_kind() {
    let msd = {
        let p = MsdPlot {
            title: "MSD".into(),
            x_label: "t (time, a/V)".into(),
            y_label: "MSD(t) (length², a²)".into(),
            d_unit: "length²/time".into(),
            series: vec![series(
                "engine",
                (1..30).map(|i| (i as f64, 0.6 * i as f64, 0.01)).collect(),
                0,
            )],
            references: vec![],
            fit: None,
            caption: vec!["a caption".into()],
        };
        font_sizes(&msd_svg(&p).unwrap(), &p.title, &p.x_label, &p.y_label)
    };
    let ratio = {
        let p = RatioPlot {
            title: "D/D_bulk against λ/L".into(),
            x_label: "λ/L".into(),
            y_label: "D/D_bulk".into(),
            log_x: true,
            series: vec![series(
                "periodic",
                vec![(0.1, 0.9, 0.01), (1.0, 0.4, 0.01)],
                0,
            )],
            hlines: vec![HLine::d_bulk()],
            caption: vec!["a caption".into()],
        };
        font_sizes(&ratio_svg(&p).unwrap(), &p.title, &p.x_label, &p.y_label)
    };
    let panels = {
        let panel = |y: &str| RatioPanel {
            y_label: y.into(),
            series: vec![
                series("β = 1", vec![(3.0, 0.2, 0.01), (30.0, 0.5, 0.02)], 0),
                series("β = 2", vec![(3.0, -0.4, 0.01), (30.0, 0.7, 0.02)], 1),
            ],
            hlines: vec![],
        };
        let p = PanelPlot {
            title: "split".into(),
            x_label: "λ/a".into(),
            log_x: true,
            panels: vec![panel("D_entr / D_total"), panel("residual / D_total")],
            caption: vec!["a caption".into()],
        };
        let s = panels_svg(&p).unwrap();
        // One legend entry per β, not per panel.
        assert_eq!(s.matches(">\nβ = 1\n").count(), 1, "{s}");
        font_sizes(&s, &p.title, &p.x_label, "D_entr / D_total")
    };
    let pdf = {
        let p = pdf_plot(6);
        font_sizes(&pdf_svg(&p).unwrap(), &p.title, &p.x_label, &p.y_label)
    };
    assert_eq!(msd, ratio);
    assert_eq!(msd, panels);
    assert_eq!(
        msd, pdf,
        "pdf.svg against msd.svg: title, axes, ticks, legend, caption"
    );
    // The sizes of the style module (plotters sizes / 1.24 px).
    let px = |s: f64| s / 1.24;
    assert_eq!(
        msd,
        [TITLE_FONT, DESC_FONT, TICK_FONT, LEGEND_FONT, CAPTION_FONT].map(px)
    );
}

#[test]
fn tick_labels_in_the_svg_are_unique_and_written_as_powers_of_ten() {
    // cost.svg-like axes: errors over less than two decades, times over three.
    for (lo, hi) in [
        (1.0e-6f64, 1.585e-5f64),
        (3.0e-7, 2.6e-5),
        (1.3e-5, 3.1e-5),
        (2e-8, 9e-8),
    ] {
        let pts: Vec<Point> = (0..8)
            .map(|i| {
                let f = i as f64 / 7.0;
                (0.02 * 500f64.powf(f), lo * (hi / lo).powf(f), 0.0)
            })
            .collect();
        let p = MsdPlot {
            title: "cost".into(),
            x_label: "wall time (s)".into(),
            y_label: "error".into(),
            d_unit: "length²/time".into(),
            series: vec![series("drr", pts, 0)],
            references: vec![],
            fit: None,
            caption: vec![],
        };
        let labels = tick_labels(&msd_svg(&p).unwrap(), &p.title);
        let mut u = labels.clone();
        u.sort();
        u.dedup();
        assert_eq!(u.len(), labels.len(), "[{lo:e}, {hi:e}]: {labels:?}");
        assert!(labels.len() >= 2 + 2, "[{lo:e}, {hi:e}]: {labels:?}");
        assert!(labels.iter().all(|l| !l.contains('e')), "{labels:?}");
        assert!(labels
            .iter()
            .any(|l| l.contains("×10⁻") || l.starts_with("10⁻")));
    }
    let p = pdf_plot(3);
    let labels = tick_labels(&pdf_svg(&p).unwrap(), &p.title);
    assert!(labels.contains(&"10⁻³".to_string()), "{labels:?}");
    assert!(labels.iter().all(|l| !l.contains('e')), "{labels:?}");
}

/// The marker shapes drawn in `color` (`#RRGGBB`): `circle`/`open circle`, `triangle`,
/// `inverted triangle`, `square`, `diamond` (filled or `open …`) and `cross` (its two strokes
/// count once).
fn shapes(svg: &str, color: &str) -> Vec<String> {
    let pts = |tag: &str| -> Vec<(i32, i32)> {
        attr(tag, "points")
            .unwrap()
            .split_whitespace()
            .map(|p| {
                let (x, y) = p.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect()
    };
    let polygon = |p: &[(i32, i32)]| -> &str {
        match p.len() {
            3 if p[0].1 < p[1].1 => "triangle",
            3 => "inverted triangle",
            4 if p[0].0 == p[3].0 || p[0].1 == p[1].1 => "square",
            4 => "diamond",
            _ => "polygon",
        }
    };
    let mut out = Vec::new();
    let mut crosses = 0;
    for line in svg.lines() {
        if line.starts_with("<circle") && line.contains(&format!("fill=\"{color}\"")) {
            out.push("circle".to_string());
        } else if line.starts_with("<circle") && line.contains(&format!("stroke=\"{color}\"")) {
            out.push("open circle".to_string());
        } else if line.starts_with("<polygon") && line.contains(&format!("fill=\"{color}\"")) {
            out.push(polygon(&pts(line)).to_string());
        } else if line.starts_with("<polyline")
            && line.contains(&format!("stroke=\"{color}\" stroke-width=\"{MARKER_W}\""))
        {
            let p = pts(line);
            if p.len() > 3 && p[0] == p[p.len() - 1] {
                out.push(format!("open {}", polygon(&p[..p.len() - 1])));
            } else if p.len() == 2 && (p[1].0 - p[0].0).abs() == (p[1].1 - p[0].1).abs() {
                crosses += 1;
            }
        }
    }
    out.extend((0..crosses / 2).map(|_| "cross".to_string()));
    out
}

#[test]
fn each_density_keeps_its_own_marker_on_the_chart_and_in_the_legend() {
    let p = pdf_plot(6);
    let s = pdf_svg(&p).unwrap();
    let mut kinds = Vec::new();
    for i in 0..6 {
        let (r, g, b) = Style::auto(i).color;
        let got = shapes(&s, &format!("#{r:02X}{g:02X}{b:02X}"));
        // 3 points and the legend key, all of one shape.
        assert_eq!(got.len(), 4, "series {i}: {got:?}");
        assert!(got.iter().all(|k| *k == got[0]), "series {i}: {got:?}");
        kinds.push((Style::auto(i).color, got[0].clone()));
    }
    let shapes: std::collections::HashSet<&String> = kinds.iter().map(|k| &k.1).collect();
    assert_eq!(shapes.len(), 6, "two series share a shape: {kinds:?}");
    // The Gaussians' meaning is said once (one legend entry), not on every line.
    assert_eq!(s.matches("Gaussian").count(), 1, "{s}");
    // σ_x of each time in its own entry, the x⁻⁴ line named after the x variable.
    assert!(s.contains(">\nt = 10: σ_x = 0.001\n"), "{s}");
    assert!(s.contains("∝ |Δx|⁻⁴"));
}

#[test]
fn split_style_pairs_each_beta_with_its_opposite_and_keeps_them_distinct() {
    let betas = [-3.0, -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 3.0];
    let styles: Vec<Style> = betas.iter().map(|b| Style::signed(*b, &betas)).collect();
    let pairs: std::collections::HashSet<_> = styles
        .iter()
        .map(|s| (s.color, s.marker, s.filled))
        .collect();
    assert_eq!(pairs.len(), betas.len());
    for (i, b) in betas.iter().enumerate() {
        let j = betas.iter().position(|o| *o == -b).unwrap();
        assert_eq!(styles[i].marker, styles[j].marker, "β = {b}");
        if *b != 0.0 {
            assert_ne!(styles[i].color, styles[j].color, "β = {b}");
            assert_ne!(styles[i].filled, styles[j].filled, "β = {b}");
        }
    }
}

#[test]
fn callers_numbers_in_exponent_form_are_written_as_powers_of_ten() {
    for (text, want) in [
        ("n = 1e-6, ε = 1", "n = 10⁻⁶, ε = 1"),
        (
            "D = 0.00033462 ± 1.5e-6 (drr",
            "D = 0.00033462 ± 1.5×10⁻⁶ (drr",
        ),
        ("quantum 1e-12 a", "quantum 10⁻¹² a"),
        ("2.5e+07 and 3E5.", "2.5×10⁷ and 3×10⁵."),
        ("-4e-3", "-4×10⁻³"),
        (
            "msd_1e3 v1.2e3 1e3x 1.e3 e5 1e",
            "msd_1e3 v1.2e3 1e3x 1.e3 e5 1e",
        ),
    ] {
        assert_eq!(pretty_numbers(text), want, "{text}");
    }
    // Through a plot: the caption and the legend.
    let p = RatioPlot {
        title: "scan".into(),
        x_label: "λ/L".into(),
        y_label: "D/D_bulk".into(),
        log_x: false,
        series: vec![series(
            "n = 2e-5",
            vec![(0.1, 0.9, 0.01), (1.0, 0.4, 0.01)],
            0,
        )],
        hlines: vec![],
        caption: vec!["n = 1e-6".into()],
    };
    let s = ratio_svg(&p).unwrap();
    // (A caption is never broken next to `=`: its spaces there are no-break spaces.)
    assert!(
        s.contains("n\u{a0}=\u{a0}10⁻⁶") && s.contains("n = 2×10⁻⁵"),
        "{s}"
    );
    assert!(!s.contains("1e-6") && !s.contains("2e-5"));
}
