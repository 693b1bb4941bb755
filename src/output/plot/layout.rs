//! Layout of a figure: canvas sizes, the drawable points, axis ranges and text wrapping
//! (estimates of text width: the viewer picks the font). Fonts and colours: [`super::style`].

use plotters::prelude::*;
use std::io;
use std::ops::Range;

use super::*;

pub(super) const WIDTH: u32 = 800;
/// Title and chart of a one-panel figure.
pub(super) const CHART_H: u32 = 560;
/// Height of the title band above the panels.
pub(super) const TITLE_H: u32 = 45;
/// Height of each panel of a figure of several.
pub(super) const PANEL_H: u32 = 360;
pub(super) const MARGIN: i32 = 15;
/// Legend row height and key width (px).
pub(super) const ROW_H: i32 = 22;
pub(super) const KEY_W: i32 = 54;
/// Caption line height (px).
pub(super) const LINE_H: i32 = 19;

/// Height of the title and the chart (px) of a figure of `panels` panels.
pub(super) fn chart_height(panels: usize) -> u32 {
    if panels <= 1 {
        CHART_H
    } else {
        TITLE_H + panels as u32 * PANEL_H
    }
}

/// A drawable point `(x, y, bar_low, bar_high)`.
pub(super) type Bar = (f64, f64, f64, f64);

/// A series reduced to what can be drawn, sorted by `x`.
pub(super) struct Drawn {
    pub(super) label: String,
    pub(super) style: Style,
    pub(super) bars: Vec<Bar>,
}

/// A line in data coordinates (fit, reference).
pub(super) struct Curve {
    pub(super) pts: Vec<(f64, f64)>,
    pub(super) color: RGBColor,
    pub(super) dash: Dash,
    pub(super) width: u32,
    /// Drawn over the data lines (the fit), else under the data (references).
    pub(super) on_top: bool,
    pub(super) label: String,
}

/// What a legend entry shows left of its text.
#[derive(Clone, PartialEq)]
pub(super) enum Key {
    /// A series' line and marker.
    Series(Style),
    /// A plain line.
    Line {
        color: RGBColor,
        dash: Dash,
        width: u32,
    },
    /// The shaded fit window.
    Patch,
}

pub(super) struct Entry {
    pub(super) key: Key,
    pub(super) label: String,
}

impl Entry {
    /// A series' entry: its own line and marker.
    pub(super) fn of_series(s: &Drawn) -> Entry {
        Entry {
            key: Key::Series(s.style),
            label: s.label.clone(),
        }
    }

    /// A curve's entry: its line.
    pub(super) fn of_curve(c: &Curve) -> Entry {
        Entry {
            key: Key::Line {
                color: c.color,
                dash: c.dash,
                width: c.width,
            },
            label: c.label.clone(),
        }
    }

    /// The same key and label (one legend entry for both).
    pub(super) fn same(&self, other: &Entry) -> bool {
        self.key == other.key && self.label == other.label
    }
}

/// One chart of a figure: its y axis and what is drawn on it, in data coordinates.
pub(super) struct Panel {
    pub(super) y_label: String,
    pub(super) log_y: bool,
    pub(super) yr: Range<f64>,
    pub(super) series: Vec<Drawn>,
    pub(super) band: Option<Range<f64>>,
    pub(super) curves: Vec<Curve>,
    pub(super) hlines: Vec<HLine>,
}

/// Everything [`render`] draws: a title, one or more panels stacked on one x axis, one
/// legend and the caption.
pub(super) struct Figure<'a> {
    pub(super) title: &'a str,
    pub(super) x_label: &'a str,
    pub(super) log_x: bool,
    pub(super) xr: Range<f64>,
    pub(super) panels: Vec<Panel>,
    pub(super) entries: Vec<Entry>,
    pub(super) caption: &'a [String],
}

pub(super) fn plot_err<E: std::fmt::Display>(e: E) -> io::Error {
    io::Error::other(format!("plotting: {e}"))
}

/// The drawable part of each series (see [`drawable`]), sorted by `x` so lines join
/// neighbours; series left empty are kept (their legend entry is not).
pub(super) fn prepare(series: &[Series], log_x: bool, log_y: bool) -> Vec<Drawn> {
    series
        .iter()
        .map(|s| {
            let mut bars: Vec<Bar> = s
                .points
                .iter()
                .filter_map(|&p| drawable(p, log_x, log_y))
                .collect();
            bars.sort_by(|a, b| a.0.total_cmp(&b.0));
            Drawn {
                label: s.label.clone(),
                style: s.style,
                bars,
            }
        })
        .filter(|d| !d.bars.is_empty())
        .collect()
}

/// Keep the points of `series` inside the axis ranges `xr`, `yr` (the plotting library draws
/// lines beyond its chart), with their error bars cut at the axis ends. Only a log axis of
/// more than [`MAX_DECADES`] decades leaves points out.
/// Returns the caption line that says how many were left out, if any.
pub(super) fn clip_to_axes(
    series: &mut [Drawn],
    xr: &Range<f64>,
    yr: &Range<f64>,
) -> Option<String> {
    let mut dropped = 0;
    for s in series.iter_mut() {
        let before = s.bars.len();
        s.bars.retain(|b| xr.contains(&b.0) && yr.contains(&b.1));
        dropped += before - s.bars.len();
        for b in s.bars.iter_mut() {
            b.2 = b.2.max(yr.start);
            b.3 = b.3.min(yr.end);
        }
    }
    (dropped > 0).then(|| {
        format!(
            "{dropped} point{} beyond the axes (a log axis spans at most {MAX_DECADES} decades) \
             not drawn; the csv files hold every point.",
            if dropped == 1 { "" } else { "s" }
        )
    })
}

/// A point `(x, y, σ_y)` with its error bar `[lo, hi]`, or `None` when it cannot be drawn.
/// On a log y axis the bar's lower end is cut at `y/10` rather than reaching ≤ 0.
pub(super) fn drawable((x, y, e): Point, log_x: bool, log_y: bool) -> Option<Bar> {
    if !(x.is_finite() && y.is_finite()) || (log_x && x <= 0.0) || (log_y && y <= 0.0) {
        return None;
    }
    let e = if e.is_finite() { e.abs() } else { 0.0 };
    let lo = if log_y && y - e <= 0.0 {
        y / 10.0
    } else {
        y - e
    };
    let hi = if (y + e).is_finite() { y + e } else { y };
    Some((x, y, lo, hi))
}

/// Most decades a log axis spans. Wider ranges (output times from 1e-307) would put the axis
/// ends among subnormal numbers, where the plotting library's tick search does not end; the
/// axis then keeps its top `MAX_DECADES` decades and points below it are not drawn (the csv
/// files hold them all).
pub const MAX_DECADES: f64 = 40.0;

/// Axis range covering `vals`, padded; a fallback when there are none. A log axis spans at
/// most [`MAX_DECADES`] decades.
pub(super) fn axis_range(vals: impl Iterator<Item = f64>, log: bool) -> Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        // Nothing to show: whole decades on a log axis, whose ticks do not crowd.
        return if log { 1.0..1000.0 } else { 0.0..1.0 };
    }
    if log {
        if hi <= lo {
            return lo / 2.0..hi * 2.0;
        }
        let lo = lo.max(hi / 10f64.powf(MAX_DECADES));
        let f = (hi / lo).powf(0.05);
        lo / f..hi * f
    } else {
        let pad = if hi > lo {
            0.05 * (hi - lo)
        } else {
            0.5 * lo.abs().max(1.0)
        };
        // Padding never takes an end past the largest finite number.
        (lo - pad).max(f64::MIN)..(hi + pad).min(f64::MAX)
    }
}

/// `n + 1` log-spaced values from `r.start` to `r.end` (both > 0).
pub(super) fn log_space(r: Range<f64>, n: usize) -> impl Iterator<Item = f64> {
    let ln = (r.end / r.start).ln();
    (0..=n).map(move |i| crate::grid::exp_step(r.start, ln, i, n))
}

/// Estimated rendered width (px) of `text` at plotters font `size`: 0.55 em a character,
/// a little over the average of common sans-serif fonts (DejaVu Sans: about 0.52 em).
pub(super) fn text_width(text: &str, size: f64) -> i32 {
    (text.chars().count() as f64 * size / 1.24 * 0.55).ceil() as i32
}

/// `text` broken at spaces into lines of at most `width` px at `size`, never next to `=` or
/// `±` (so `D = 0.79 ± 0.03` stays on one line).
pub(super) fn wrap(text: &str, width: i32, size: f64) -> Vec<String> {
    let glued = text
        .replace(" = ", "\u{a0}=\u{a0}")
        .replace(" ± ", "\u{a0}±\u{a0}");
    let mut lines = Vec::new();
    let mut cur = String::new();
    for word in glued.split(' ').filter(|w| !w.is_empty()) {
        let cand = if cur.is_empty() {
            word.to_string()
        } else {
            format!("{cur} {word}")
        };
        if !cur.is_empty() && text_width(&cand, size) > width {
            lines.push(std::mem::replace(&mut cur, word.to_string()));
        } else {
            cur = cand;
        }
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}

/// Legend columns: two when every label fits in half the width, else one.
pub(super) fn legend_columns(entries: &[Entry]) -> i32 {
    let half = (WIDTH as i32 - 2 * MARGIN) / 2;
    let fits = entries
        .iter()
        .all(|e| KEY_W + 10 + text_width(&e.label, LEGEND_FONT) <= half - 12);
    if fits && entries.len() > 1 {
        2
    } else {
        1
    }
}

/// The chart's pixel mapping and plotting rectangle, from [`draw_chart`].
pub(super) struct Frame<'a> {
    pub(super) map: &'a dyn Fn(f64, f64) -> (i32, i32),
    pub(super) x_px: Range<i32>,
    pub(super) y_px: Range<i32>,
}
