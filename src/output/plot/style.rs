//! The one style of every plot stir draws (`msd.svg`, `scan.svg`, `split.svg`, `pdf.svg`,
//! `pdf_rescaled.svg`, `cost.svg`): font sizes, colours, markers, line widths and the number
//! formats of labels. Every figure goes through [`super::render`], which takes its sizes and
//! colours from here; tick positions and their labels come from [`super::ticks`], whose labels
//! are written `10⁻³`, `2×10⁻⁵` (never `1e-3`).
//!
//! Font sizes are plotters sizes; the SVG `font-size` is `size / 1.24` px (so
//! [`DESC_FONT`] = 19 is 15.3 px).

use plotters::prelude::RGBColor;

/// Font family of every text (the SVG viewer picks the font).
pub(super) const FAMILY: &str = "sans-serif";
/// The title above the chart.
pub(super) const TITLE_FONT: f64 = 24.0;
/// Axis labels (symbol and units).
pub(super) const DESC_FONT: f64 = 19.0;
/// Tick labels.
pub(super) const TICK_FONT: f64 = 17.0;
/// Legend entries and the labels of reference lines on the chart.
pub(super) const LEGEND_FONT: f64 = 17.0;
/// Caption lines below the legend.
pub(super) const CAPTION_FONT: f64 = 16.0;
/// The "no data" note in an empty chart.
pub(super) const NOTE_FONT: f64 = 22.0;

/// Width (px) of a series' connecting line and of its legend key.
pub(super) const SERIES_W: u32 = 2;
/// Width (px) of error bars and their caps.
pub(super) const BAR_W: u32 = 1;
/// Width (px) of a fitted line drawn over the data.
pub(super) const FIT_W: u32 = 3;
/// Width (px) of a reference line (`6 D t`, a power law).
pub(super) const REF_W: u32 = 2;
/// Width (px) of a model curve drawn with each series (the Gaussian of a density).
pub(super) const MODEL_W: u32 = 1;
/// Width (px) of horizontal reference lines (`y = 1`).
pub(super) const HLINE_W: u32 = 1;
/// Width (px) of open markers' outlines and of crosses.
pub(super) const MARKER_W: u32 = 2;

/// The fitted line's colour.
pub(super) const FIT_COLOR: RGBColor = RGBColor(230, 120, 0);
/// The fit window's shade.
pub(super) const BAND_COLOR: RGBColor = RGBColor(255, 200, 120);
/// Grid lines at labelled ticks.
pub(super) const GRID_BOLD: RGBColor = RGBColor(205, 205, 205);
/// Grid lines at unlabelled (minor) ticks.
pub(super) const GRID_LIGHT: RGBColor = RGBColor(238, 238, 238);
/// Reference lines, in order: black, then grey.
pub(super) const REF_COLORS: [RGBColor; 2] = [RGBColor(0, 0, 0), RGBColor(110, 110, 110)];

/// A marker shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Marker {
    /// ●/○
    Circle,
    /// ■/□
    Square,
    /// ▲/△
    Triangle,
    /// ◆/◇
    Diamond,
    /// ▼/▽
    InvertedTriangle,
    /// ×
    Cross,
}

impl Marker {
    /// Every shape, in the order [`Style::auto`] and [`Style::grouped`] use them.
    pub const ALL: [Marker; 6] = [
        Marker::Circle,
        Marker::Square,
        Marker::Triangle,
        Marker::Diamond,
        Marker::InvertedTriangle,
        Marker::Cross,
    ];
}

/// How a series' connecting line (or a reference line) is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Dash {
    /// Continuous.
    Solid,
    /// 12 px dashes, 6 px gaps (long dashes: the SVG backend rounds each dash's ends to whole
    /// pixels, and on a sloped line short dashes then look jagged).
    Dashed,
    /// 2 px dots, 4 px gaps.
    Dotted,
    /// No line: markers only (points that a line would not join meaningfully, e.g. a density
    /// drawn beside its model curve).
    None,
}

impl Dash {
    /// Every dash pattern that draws a line.
    pub const ALL: [Dash; 3] = [Dash::Solid, Dash::Dashed, Dash::Dotted];
}

/// Colour-blind-safe-ish palette (matplotlib's tab10 start), as `(r, g, b)`.
pub const PALETTE: [(u8, u8, u8); 6] = [
    (31, 119, 180),
    (214, 39, 40),
    (44, 160, 44),
    (148, 103, 189),
    (255, 127, 14),
    (23, 190, 207),
];

/// How one series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Style {
    /// Colour `(r, g, b)` of the line, markers and error bars.
    pub color: (u8, u8, u8),
    /// Marker shape at each point.
    pub marker: Marker,
    /// Filled marker; an open one is larger (enclosing the filled shapes), so an open marker
    /// drawn over a filled one at the same point shows both. [`Marker::Cross`] is never filled.
    pub filled: bool,
    /// Stroke of the line joining the points.
    pub dash: Dash,
}

impl Style {
    /// Style of series `i` of an ungrouped list: palette colour `i`, marker `i`, filled for
    /// even `i`. Distinct in colour and marker for `i < 6`, and in (colour, dash) for `i < 18`.
    pub fn auto(i: usize) -> Style {
        Style {
            color: PALETTE[i % PALETTE.len()],
            marker: Marker::ALL[i % Marker::ALL.len()],
            filled: i.is_multiple_of(2),
            dash: Dash::ALL[(i + i / PALETTE.len()) % Dash::ALL.len()],
        }
    }

    /// Style of member `member` of group `group` (e.g. box side `L` within a box convention):
    /// the colour is the group's; the members of a group alternate filled and open markers of
    /// different shapes and different dashes, so members whose points coincide stay visible.
    /// Different groups use different shapes too (group 0: ● □ ▲ …, group 1: ▲ ◇ ▼ …).
    pub fn grouped(group: usize, member: usize) -> Style {
        Style {
            color: PALETTE[group % PALETTE.len()],
            marker: Marker::ALL[(2 * group + member) % Marker::ALL.len()],
            filled: member.is_multiple_of(2),
            dash: Dash::ALL[member % Dash::ALL.len()],
        }
    }

    /// Style of the series of a signed parameter `value` among `values` (e.g. `β` of pushers
    /// and pullers): negative values in blues, positive in reds, darker for larger `|value|`,
    /// zero black. The shape follows `|value|` (a value and its opposite share it); negative
    /// values have open markers and dashed lines, the others filled markers and solid lines,
    /// so a value and its opposite stay visible where their curves coincide.
    pub fn signed(value: f64, values: &[f64]) -> Style {
        let same_sign: Vec<f64> = values
            .iter()
            .copied()
            .filter(|b| b.signum() == value.signum() && *b != 0.0)
            .collect();
        let rank = same_sign.iter().filter(|b| b.abs() < value.abs()).count();
        let levels = same_sign.len().max(1) as f64;
        // From light (small |value|) to dark (large |value|).
        let t = (rank as f64 + 1.0) / levels;
        let mix = |light: f64, dark: f64| (light + (dark - light) * t).round() as u8;
        let color = if value == 0.0 {
            (0, 0, 0)
        } else if value < 0.0 {
            (mix(120.0, 10.0), mix(170.0, 40.0), mix(240.0, 140.0))
        } else {
            (mix(250.0, 130.0), mix(150.0, 0.0), mix(120.0, 10.0))
        };
        // Shape by |value|'s rank among all magnitudes, zero first.
        let mut mags: Vec<f64> = values.iter().map(|v| v.abs()).collect();
        mags.sort_by(f64::total_cmp);
        mags.dedup();
        let shape = mags.iter().filter(|m| **m < value.abs()).count();
        Style {
            color,
            marker: Marker::ALL[shape % Marker::ALL.len()],
            filled: value >= 0.0,
            dash: if value >= 0.0 {
                Dash::Solid
            } else {
                Dash::Dashed
            },
        }
    }

    pub(super) fn rgb(&self) -> RGBColor {
        RGBColor(self.color.0, self.color.1, self.color.2)
    }

    /// Marker radius (px).
    pub(super) fn radius(&self) -> i32 {
        // Radii giving filled shapes about the same area as a circle of radius 4 (a triangle
        // of circumradius r covers 1.3 r², a diamond 2 r²); open ones enclose the filled ones.
        match (self.marker, self.filled) {
            (Marker::Cross, _) => 5,
            (Marker::Circle | Marker::Square, true) => 4,
            (Marker::Diamond, true) => 5,
            (Marker::Triangle | Marker::InvertedTriangle, true) => 6,
            (Marker::Circle | Marker::Square, false) => 6,
            (Marker::Diamond, false) => 7,
            (Marker::Triangle | Marker::InvertedTriangle, false) => 8,
        }
    }
}

/// `v` with 4 significant digits (`m×10ⁿ` outside `[10⁻³, 10⁵)`): numbers in legends and
/// captions.
pub(super) fn fmt_num(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        return "0".to_string();
    }
    if (1e-3..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{v:.3e}");
        match s.split_once('e') {
            Some((m, e)) => format!("{m}×10{}", superscript(e)),
            None => s,
        }
    }
}

/// An exponent such as `-4` in superscript digits (`⁻⁴`).
pub(super) fn superscript(e: &str) -> String {
    e.chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            '9' => '⁹',
            other => other,
        })
        .collect()
}

/// `v ± s` with two significant digits of `s` and `v` rounded to the same place.
pub(super) fn fmt_pm(v: f64, s: f64) -> String {
    if !(s.is_finite() && s > 0.0) {
        return format!("{} ± {}", fmt_num(v), fmt_num(s.abs()));
    }
    let es = s.log10().floor() as i32;
    let decimals = 1 - es;
    if (0..=8).contains(&decimals) && v.abs() < 1e5 && (v == 0.0 || v.abs() >= 1e-3 || es >= -3) {
        let d = decimals as usize;
        return format!("{v:.d$} ± {s:.d$}");
    }
    let ev = if v == 0.0 {
        es
    } else {
        v.abs().log10().floor() as i32
    };
    let scale = 10f64.powi(ev);
    let d = (ev - es + 1).clamp(0, 8) as usize;
    format!(
        "({:.d$} ± {:.d$})×10{}",
        v / scale,
        s / scale,
        superscript(&ev.to_string())
    )
}

/// The label of the tick `n × 10^k` (exact integers, so the label is too): plain decimals
/// (`0.05`, `1500`) when `plain`, else `10ᵉ` or `m×10ᵉ` (`10⁻³`, `2.5×10⁻⁵`). Two ticks of one
/// axis share `k`, so different `n` give different labels.
pub(super) fn tick_label(n: i64, k: i32, plain: bool) -> String {
    if n == 0 {
        return "0".to_string();
    }
    // Canonical form: no trailing zeros in n.
    let (mut n, mut k) = (n, k);
    while n % 10 == 0 {
        n /= 10;
        k += 1;
    }
    let sign = if n < 0 { "-" } else { "" };
    let digits = n.unsigned_abs().to_string();
    if plain {
        if k >= 0 {
            return format!("{sign}{digits}{}", "0".repeat(k as usize));
        }
        let point = -k as usize;
        let padded = format!("{:0>width$}", digits, width = point + 1);
        let (int, frac) = padded.split_at(padded.len() - point);
        return format!("{sign}{int}.{frac}");
    }
    let e = k + digits.len() as i32 - 1;
    let exp = superscript(&e.to_string());
    let (first, rest) = digits.split_at(1);
    if rest.is_empty() && first == "1" {
        format!("{sign}10{exp}")
    } else if rest.is_empty() {
        format!("{sign}{first}×10{exp}")
    } else {
        format!("{sign}{first}.{rest}×10{exp}")
    }
}

/// `text` with every number written in exponent form (`1e-6`, `1.5e-6`, `2.5e+07`, as
/// callers' captions and legends may hold) in the plots' form (`10⁻⁶`, `1.5×10⁻⁶`, `2.5×10⁷`).
/// A number is a whole word: `msd_1e3` and `v1.2e3x` stay as they are.
pub(super) fn pretty_numbers(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let word = |c: char| c.is_alphanumeric() || c == '_' || c == '.';
    let digits_from = |mut j: usize| {
        let start = j;
        while j < chars.len() && chars[j].is_ascii_digit() {
            j += 1;
        }
        (j > start).then_some(j)
    };
    let mut out = String::new();
    let mut i = 0;
    while i < chars.len() {
        let starts_word = i == 0 || !word(chars[i - 1]);
        if starts_word && chars[i].is_ascii_digit() {
            // mantissa: digits [. digits], then e [sign] digits, then a word end.
            let m = (|| {
                let mut j = digits_from(i)?;
                if j < chars.len() && chars[j] == '.' {
                    j = digits_from(j + 1)?;
                }
                let mant_end = j;
                if j >= chars.len() || !matches!(chars[j], 'e' | 'E') {
                    return None;
                }
                j += 1;
                let exp_start = j;
                if j < chars.len() && matches!(chars[j], '-' | '+') {
                    j += 1;
                }
                let end = digits_from(j)?;
                if end < chars.len() && (chars[end].is_alphanumeric() || chars[end] == '_') {
                    return None;
                }
                Some((mant_end, exp_start, end))
            })();
            if let Some((mant_end, exp_start, end)) = m {
                let mant: String = chars[i..mant_end].iter().collect();
                let exp: String = chars[exp_start..end].iter().collect();
                let e: i32 = exp.parse().unwrap_or(0);
                let sup = superscript(&e.to_string());
                if mant.parse::<f64>() == Ok(1.0) {
                    out.push_str(&format!("10{sup}"));
                } else {
                    out.push_str(&format!("{mant}×10{sup}"));
                }
                i = end;
                continue;
            }
        }
        out.push(chars[i]);
        i += 1;
    }
    out
}
