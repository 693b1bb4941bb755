//! Where the ticks of an axis go, and their labels: a bounded number of labelled (major) ticks,
//! each label different, and sparse unlabelled (minor) grid lines.
//!
//! plotters' own logarithmic key points are not used: over a range narrower than a decade or
//! two they give one labelled tick (or none) and a dense band of light lines, and their values
//! (`1.1×10⁻⁵`, `1.2×10⁻⁵`, …) rounded to one digit repeat a label. Here every tick is an exact
//! `n × 10^k` with one `k` per axis, so its label ([`tick_label`]) is exact and unique.

use super::style::tick_label;

/// Most labelled ticks of an axis.
pub(super) const MAX_MAJOR: usize = 9;
/// Log axes of at most this many decades get the minor ticks 2, 3, …, 9 (×10ⁿ); up to
/// [`MINOR_25_DECADES`] only 2 and 5: so grid lines stay at least about 1/65 of the axis apart.
pub(super) const MINOR_ALL_DECADES: f64 = 3.0;
/// See [`MINOR_ALL_DECADES`].
pub(super) const MINOR_25_DECADES: f64 = 8.0;
/// Log axes whose labelled powers of ten skip some get the skipped ones as minor ticks, up to
/// this many decades.
pub(super) const MINOR_POWERS_DECADES: i32 = 60;

/// The ticks of one axis: labelled values (ascending) with their labels, and minor values.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Ticks {
    /// Labelled tick values, ascending, within the axis range.
    pub(super) major: Vec<f64>,
    /// The label of each of [`Ticks::major`].
    pub(super) labels: Vec<String>,
    /// Unlabelled grid-line values within the axis range, none equal to a major one.
    pub(super) minor: Vec<f64>,
}

impl Ticks {
    /// The label of the major tick at `v` (the values plotters hands back are the ones given
    /// it, so equality is exact).
    pub(super) fn label(&self, v: f64) -> String {
        self.major
            .iter()
            .position(|m| *m == v)
            .map(|i| self.labels[i].clone())
            .unwrap_or_default()
    }

    /// Ticks `n × 10^k` for the integers `ns` (one `k`), labelled plainly when every nonzero
    /// value lies in `[0.01, 10⁴)`, else as powers of ten.
    fn of(ns: &[i64], k: i32, minor: Vec<f64>) -> Ticks {
        let major: Vec<f64> = ns.iter().map(|&n| value(n, k)).collect();
        let plain = major
            .iter()
            .all(|v| *v == 0.0 || (1e-2..1e4).contains(&v.abs()));
        Ticks {
            labels: ns.iter().map(|&n| tick_label(n, k, plain)).collect(),
            major,
            minor,
        }
    }
}

/// `n × 10^k`, correctly rounded.
fn value(n: i64, k: i32) -> f64 {
    format!("{n}e{k}").parse().unwrap_or(f64::NAN)
}

/// The ticks of a logarithmic axis over `[lo, hi]` (`0 < lo < hi`, finite; any width: the
/// number of ticks is bounded).
/// - At least three powers of ten inside: powers of ten, every `s`-th (`s` ∈ 1, 2, 5, 10, 20,
///   …) so at most [`MAX_MAJOR`]; minor ticks at 2…9 or 2, 5 (×10ⁿ) or at the skipped powers.
/// - Else (narrower than about three decades): `m × 10ⁿ` for `m` ∈ {1, 2, 5}, else `m` ∈ 1…9,
///   whichever first gives three ticks (and at most [`MAX_MAJOR`]); else the two powers of ten
///   inside, or the ticks of a linear axis over the range.
pub(super) fn log_ticks(lo: f64, hi: f64) -> Ticks {
    let (e_lo, e_hi) = (ceil_exp(lo), floor_exp(hi));
    let powers = e_hi - e_lo + 1;
    if powers >= 3 {
        return power_ticks(lo, hi, e_lo, e_hi);
    }
    if let Some(t) = mantissa_ticks(lo, hi, e_lo, e_hi) {
        return t;
    }
    if powers == 2 {
        return power_ticks(lo, hi, e_lo, e_hi);
    }
    linear_ticks(lo, hi)
}

/// Powers of ten `10^e`, `e_lo ≤ e ≤ e_hi`, every `s`-th, and their minor ticks.
fn power_ticks(lo: f64, hi: f64, e_lo: i32, e_hi: i32) -> Ticks {
    let decades = (hi / lo).log10();
    let powers = e_hi - e_lo + 1;
    let stride = nice_steps()
        .find(|&s| multiples(e_lo, e_hi, s).count() <= MAX_MAJOR)
        .unwrap_or(1);
    let majors: Vec<i32> = multiples(e_lo, e_hi, stride).collect();
    let mut minor = Vec::new();
    if stride == 1 {
        let ms: &[i64] = if decades <= MINOR_ALL_DECADES {
            &[2, 3, 4, 5, 6, 7, 8, 9]
        } else if decades <= MINOR_25_DECADES {
            &[2, 5]
        } else {
            &[]
        };
        for e in e_lo - 1..=e_hi {
            minor.extend(
                ms.iter()
                    .map(|&m| value(m, e))
                    .filter(|v| *v >= lo && *v <= hi),
            );
        }
    } else if powers <= MINOR_POWERS_DECADES {
        minor.extend(
            (e_lo..=e_hi)
                .filter(|e| !majors.contains(e))
                .map(|e| value(1, e)),
        );
    }
    let labels: Vec<String> = majors.iter().map(|&e| tick_label(1, e, false)).collect();
    let major: Vec<f64> = majors.iter().map(|&e| value(1, e)).collect();
    let plain = major.iter().all(|v| (1e-2..1e4).contains(v));
    Ticks {
        labels: if plain {
            majors.iter().map(|&e| tick_label(1, e, true)).collect()
        } else {
            labels
        },
        major,
        minor,
    }
}

/// `m × 10ⁿ` over `[lo, hi]` for `m` ∈ {1, 2, 5}, else `m` ∈ 1…9: the first set that gives
/// 3 to [`MAX_MAJOR`] ticks, if one does.
fn mantissa_ticks(lo: f64, hi: f64, e_lo: i32, e_hi: i32) -> Option<Ticks> {
    let in_range = |ms: &[i64]| -> Vec<(i64, i32)> {
        (e_lo - 1..=e_hi)
            .flat_map(|e| ms.iter().map(move |&m| (m, e)))
            .filter(|&(m, e)| (lo..=hi).contains(&value(m, e)))
            .collect()
    };
    for (set, minor_set) in [
        (&[1, 2, 5][..], &[3, 4, 6, 7, 8, 9][..]),
        (&[1, 2, 3, 4, 5, 6, 7, 8, 9][..], &[][..]),
    ] {
        let ticks = in_range(set);
        if (3..=MAX_MAJOR).contains(&ticks.len()) {
            // One k for the axis: the lowest decade's, so every n is an integer.
            let k = ticks.iter().map(|t| t.1).min().unwrap_or(0);
            let ns: Vec<i64> = ticks
                .iter()
                .map(|&(m, e)| m * 10i64.pow((e - k) as u32))
                .collect();
            let minor = in_range(minor_set)
                .into_iter()
                .map(|(m, e)| value(m, e))
                .collect();
            return Some(Ticks::of(&ns, k, minor));
        }
    }
    None
}

/// The ticks of a linear axis over `[lo, hi]` (`lo < hi`, finite): multiples of the smallest
/// step `m × 10^k` (`m` ∈ 1, 2, 5) giving at most [`MAX_MAJOR`] ticks; minor ticks halfway.
pub(super) fn linear_ticks(lo: f64, hi: f64) -> Ticks {
    let width = hi - lo;
    if !(width.is_finite() && width > 0.0) {
        // Ends beyond ±f64::MAX / 2 apart: no step between them is a finite number.
        return two_ticks(lo, hi);
    }
    let k0 = (width / MAX_MAJOR as f64).log10().floor() as i32 - 1;
    for k in k0..k0 + 4 {
        for m in [1i64, 2, 5] {
            let step = value(m, k);
            let (first, last) = ((lo / step).ceil(), (hi / step).floor());
            if !(first.abs() < 1e15 && last.abs() < 1e15) {
                // A range too narrow for its values to carry exact tick labels.
                return two_ticks(lo, hi);
            }
            let count = last - first + 1.0;
            if count <= MAX_MAJOR as f64 && count >= 2.0 {
                let ns: Vec<i64> = (first as i64..=last as i64).map(|i| i * m).collect();
                let minor = (first as i64 - 1..=last as i64)
                    .map(|i| (i as f64 + 0.5) * step)
                    .filter(|v| *v >= lo && *v <= hi)
                    .collect();
                return Ticks::of(&ns, k, minor);
            }
        }
    }
    two_ticks(lo, hi)
}

/// The two ends, with as many digits as tell them apart.
fn two_ticks(lo: f64, hi: f64) -> Ticks {
    let labels = (1..=17)
        .map(|d| (format!("{lo:.d$e}"), format!("{hi:.d$e}")))
        .find(|(a, b)| a != b)
        .map(|(a, b)| vec![sci(&a), sci(&b)])
        .unwrap_or_else(|| vec![format!("{lo:e}"), format!("{hi:e}")]);
    Ticks {
        major: vec![lo, hi],
        labels,
        minor: Vec::new(),
    }
}

/// `1.25e-5` written `1.25×10⁻⁵`.
fn sci(s: &str) -> String {
    match s.split_once('e') {
        Some((m, e)) => format!("{m}×10{}", super::style::superscript(e)),
        None => s.to_string(),
    }
}

/// 1, 2, 5, 10, 20, 50, … (strides between labelled powers of ten).
fn nice_steps() -> impl Iterator<Item = i32> {
    (0..10).flat_map(|k| [1, 2, 5].map(|m| m * 10i32.pow(k)))
}

/// The multiples of `s` in `[a, b]`.
fn multiples(a: i32, b: i32, s: i32) -> impl Iterator<Item = i32> {
    (a.div_euclid(s)..=b.div_euclid(s))
        .map(move |i| i * s)
        .filter(move |e| (a..=b).contains(e))
}

/// The smallest `e` with `10^e ≥ v` (`v > 0`).
fn ceil_exp(v: f64) -> i32 {
    let mut e = (v.log10().ceil() as i32).clamp(-330, 310);
    while value(1, e - 1) >= v {
        e -= 1;
    }
    while value(1, e) < v {
        e += 1;
    }
    e
}

/// The largest `e` with `10^e ≤ v` (`v > 0`).
fn floor_exp(v: f64) -> i32 {
    let mut e = (v.log10().floor() as i32).clamp(-330, 310);
    while value(1, e + 1) <= v {
        e += 1;
    }
    while value(1, e) > v {
        e -= 1;
    }
    e
}
