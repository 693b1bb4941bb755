//! Physical units: scene values written with their unit (`"20 um/s"`, `"1e9 /ml"`), and the
//! swimmer units (`a = V = 1`) every engine runs in.
//!
//! # The representation
//! A scene whose swimmer radius and speed carry units (`radius = "1 um"`, `speed = "20 um/s"`,
//! or a `preset`) is converted at validation to swimmer units: lengths in units of the radius
//! `a`, times in units of `a/V`, densities in `1/a³`, diffusivities in `a V`. The validated
//! `Scene` then holds `a = V = 1` and the same numbers as the scene written in swimmer units
//! by hand, and keeps the physical size of its units as a [`Scale`] for the outputs. So:
//! - the estimators and engines run in the one regime every test, limit and tolerance of stir
//!   was calibrated in (positions, tolerances and floating-point ranges relative to `a`);
//! - a scene written with units and the same scene written in swimmer units give the same
//!   numbers, bit for bit where the conversion is exact (`"20 um"` with `a = 1 um`);
//! - a plain number keeps its meaning: in a scene without units it is in the scene's own units,
//!   as always; in a scene with units it is in swimmer units (so the resolved `scene.toml`,
//!   which writes the radius and speed with units and every other value in swimmer units,
//!   reads back to exactly the same scene).
//!
//! Keeping µm and s inside instead (`a = 1`, `V = 20`) would have made the engine's numbers
//! depend on the unit the user chose, and the swimmer-unit outputs (`D/(nVa⁴)`, `D/D_bulk`)
//! would no longer come straight from the engine.
//!
//! # Why a table and not a crate
//! Twenty unit names of five dimensions cover every key a scene has. `uom` checks dimensions of
//! quantities in Rust code at compile time; it does not read `"1e9 /ml"` from a file, and stir
//! computes nothing in physical units (only the conversion at the edges). A parser over
//! [`ATOMS`] is about a hundred lines, its errors name the key and the allowed units, and it
//! adds no dependency.
//!
//! # Grammar
//! `NUMBER [space] UNIT`, where `UNIT` is `%` or factors separated by `/` (divides the next
//! factor), `*`, `·` or spaces, each an atom with an optional power (`um^2`, `um²`, `s^-1`). A
//! leading `/` is allowed (`"1e9 /ml"`). Base units are µm and s.

pub mod columns;

use std::fmt;

/// What a scene key measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A length (µm): radius, run length, box, exclusion, near radius, thresholds.
    Length,
    /// A speed (µm/s).
    Speed,
    /// A time (s): durations, output times, fit windows, steps.
    Time,
    /// A number density (1/µm³): `"1e9 /ml"`, `"5e8 cells/ml"`.
    Density,
    /// A diffusivity (µm²/s).
    Diffusivity,
    /// A volume fraction, dimensionless: `"1 %"`.
    Fraction,
}

/// Powers of length and time of a unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Dim {
    length: i32,
    time: i32,
}

const fn dim(length: i32, time: i32) -> Dim {
    Dim { length, time }
}

impl Kind {
    const ALL: [Kind; 6] = [
        Kind::Length,
        Kind::Speed,
        Kind::Time,
        Kind::Density,
        Kind::Diffusivity,
        Kind::Fraction,
    ];

    fn dim(self) -> Dim {
        match self {
            Kind::Length => dim(1, 0),
            Kind::Speed => dim(1, -1),
            Kind::Time => dim(0, 1),
            Kind::Density => dim(-3, 0),
            Kind::Diffusivity => dim(2, -1),
            Kind::Fraction => dim(0, 0),
        }
    }

    /// `"a length"`, for messages.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Length => "a length",
            Kind::Speed => "a speed",
            Kind::Time => "a time",
            Kind::Density => "a number density",
            Kind::Diffusivity => "a diffusivity",
            Kind::Fraction => "a volume fraction",
        }
    }

    /// The units a value of this kind may be written in, for messages.
    pub fn units(self) -> &'static str {
        match self {
            Kind::Length => "nm, um (µm), mm, cm, m",
            Kind::Speed => "um/s, mm/s, um/min, ... (a length over a time)",
            Kind::Time => "ms, s, min, h",
            Kind::Density => "/ml, /ul, /l, /um^3, cells/ml, ... (a count per volume)",
            Kind::Diffusivity => "um^2/s, mm^2/s, cm^2/s, ... (a length squared over a time)",
            Kind::Fraction => "%",
        }
    }

    /// An example value, for messages.
    pub fn example(self) -> &'static str {
        match self {
            Kind::Length => "\"20 um\"",
            Kind::Speed => "\"20 um/s\"",
            Kind::Time => "\"10 min\"",
            Kind::Density => "\"1e9 /ml\"",
            Kind::Diffusivity => "\"0.2 um^2/s\"",
            Kind::Fraction => "\"1 %\"",
        }
    }

    fn of(d: Dim) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.dim() == d)
    }
}

/// One unit name: its dimension and its size in base units (µm, s) as `mul / div`, each an
/// integer that `f64` holds exactly, so that a conversion is one correctly rounded operation.
struct Atom {
    names: &'static [&'static str],
    dim: Dim,
    mul: f64,
    div: f64,
}

/// The unit table.
#[rustfmt::skip]
const ATOMS: &[Atom] = &[
    Atom { names: &["nm"], dim: dim(1, 0), mul: 1.0, div: 1e3 },
    Atom { names: &["um", "µm", "μm", "micron", "microns"], dim: dim(1, 0), mul: 1.0, div: 1.0 },
    Atom { names: &["mm"], dim: dim(1, 0), mul: 1e3, div: 1.0 },
    Atom { names: &["cm"], dim: dim(1, 0), mul: 1e4, div: 1.0 },
    Atom { names: &["m"], dim: dim(1, 0), mul: 1e6, div: 1.0 },
    Atom { names: &["ms"], dim: dim(0, 1), mul: 1.0, div: 1e3 },
    Atom { names: &["s"], dim: dim(0, 1), mul: 1.0, div: 1.0 },
    Atom { names: &["min"], dim: dim(0, 1), mul: 60.0, div: 1.0 },
    Atom { names: &["h"], dim: dim(0, 1), mul: 3600.0, div: 1.0 },
    Atom { names: &["ul", "uL", "µl", "µL", "μl", "μL"], dim: dim(3, 0), mul: 1e9, div: 1.0 },
    Atom { names: &["ml", "mL"], dim: dim(3, 0), mul: 1e12, div: 1.0 },
    Atom { names: &["l", "L"], dim: dim(3, 0), mul: 1e15, div: 1.0 },
    Atom { names: &["cell", "cells"], dim: dim(0, 0), mul: 1.0, div: 1.0 },
];

/// Why a value with a unit could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UnitError {
    /// The text does not start with a finite number.
    #[error("not a number with a unit: expected a number, or {example} (units: {units})")]
    Number {
        /// An example of the expected kind.
        example: &'static str,
        /// The units of the expected kind.
        units: &'static str,
    },
    /// A number without a unit, in quotes.
    #[error("a quoted value needs a unit ({example}; units: {units}); write a plain number without quotes for the scene's own units")]
    NoUnit {
        /// An example of the expected kind.
        example: &'static str,
        /// The units of the expected kind.
        units: &'static str,
    },
    /// A unit name not in the table.
    #[error("unknown unit \"{name}\" (this key takes {kind}: {units})")]
    Unknown {
        /// The name.
        name: String,
        /// The expected kind.
        kind: &'static str,
        /// Its units.
        units: &'static str,
    },
    /// A unit of another kind than the key takes.
    #[error("{found}, and this key takes {kind} ({units}) or a plain number")]
    WrongKind {
        /// What the unit measures (`"is a time"`).
        found: String,
        /// The expected kind.
        kind: &'static str,
        /// Its units.
        units: &'static str,
    },
}

impl crate::error::Classify for UnitError {
    fn class(&self) -> crate::error::ErrorClass {
        crate::error::ErrorClass::BadInput
    }
}

/// `text` (a number and its unit) read as a value of `kind`, in base units (µm, s).
pub fn parse_as(text: &str, kind: Kind) -> Result<f64, UnitError> {
    let t = text.trim();
    let (number, unit) = split_number(t).ok_or(UnitError::Number {
        example: kind.example(),
        units: kind.units(),
    })?;
    let unit = unit.trim();
    if unit.is_empty() {
        return Err(UnitError::NoUnit {
            example: kind.example(),
            units: kind.units(),
        });
    }
    let (d, mul, div) = if unit == "%" {
        (dim(0, 0), 1.0, 100.0)
    } else {
        parse_unit(unit).map_err(|name| UnitError::Unknown {
            name,
            kind: kind.name(),
            units: kind.units(),
        })?
    };
    // A fraction is the one kind a dimensionless unit other than "%" ("cells") must not give.
    let is_fraction = unit == "%";
    if d != kind.dim() || (kind == Kind::Fraction) != is_fraction {
        let found = match Kind::of(d) {
            Some(k) if k != Kind::Fraction => format!("\"{unit}\" is {}", k.name()),
            _ => format!("\"{unit}\" is not {}", kind.name()),
        };
        return Err(UnitError::WrongKind {
            found,
            kind: kind.name(),
            units: kind.units(),
        });
    }
    Ok(scaled(number, mul, div))
}

/// `x · mul / div`, with a single rounding when one of them is 1.
fn scaled(x: f64, mul: f64, div: f64) -> f64 {
    match (mul == 1.0, div == 1.0) {
        (true, true) => x,
        (false, true) => x * mul,
        (true, false) => x / div,
        (false, false) => x * mul / div,
    }
}

/// The leading finite number of `t` and the rest.
fn split_number(t: &str) -> Option<(f64, &str)> {
    let end = t
        .char_indices()
        .find(|(_, c)| !(c.is_ascii_digit() || matches!(c, '.' | '+' | '-' | 'e' | 'E')))
        .map_or(t.len(), |(i, _)| i);
    // The longest prefix that is a number ("1e9/ml" → "1e9"; "3em" would leave "em").
    (1..=end)
        .rev()
        .find_map(|k| t[..k].parse::<f64>().ok().map(|x| (x, &t[k..])))
        .filter(|(x, _)| x.is_finite())
}

/// A unit expression → its dimension and size `mul / div` (µm, s); the unknown name on error.
fn parse_unit(unit: &str) -> Result<(Dim, f64, f64), String> {
    let (mut d, mut mul, mut div) = (dim(0, 0), 1.0, 1.0);
    let mut divide = false;
    let mut any = false;
    for token in split_factors(unit) {
        if token == "/" {
            if divide {
                return Err("/".into());
            }
            divide = true;
            continue;
        }
        let (name, power) = power_of(token).ok_or_else(|| token.to_string())?;
        let atom = ATOMS
            .iter()
            .find(|a| a.names.contains(&name))
            .ok_or_else(|| name.to_string())?;
        let p = if divide { -power } else { power };
        d.length += p * atom.dim.length;
        d.time += p * atom.dim.time;
        let (m, v) = (atom.mul.powi(power), atom.div.powi(power));
        if divide {
            mul *= v;
            div *= m;
        } else {
            mul *= m;
            div *= v;
        }
        divide = false;
        any = true;
    }
    if divide || !any {
        return Err(unit.to_string());
    }
    Ok((d, mul, div))
}

/// `unit` cut into factor names and `/` tokens; `*`, `·` and spaces separate factors.
fn split_factors(unit: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, c) in unit.char_indices() {
        if matches!(c, '/' | '*' | '·' | ' ') {
            if start < i {
                out.push(&unit[start..i]);
            }
            if c == '/' {
                out.push("/");
            }
            start = i + c.len_utf8();
        }
    }
    if start < unit.len() {
        out.push(&unit[start..]);
    }
    out
}

/// `"um^2"` → `("um", 2)`; `"um²"` → `("um", 2)`; `"s"` → `("s", 1)`.
fn power_of(token: &str) -> Option<(&str, i32)> {
    if let Some((name, p)) = token.split_once('^') {
        let p: i32 = p.parse().ok()?;
        return (p != 0 && p.abs() <= 4).then_some((name, p));
    }
    for (sup, p) in [('²', 2), ('³', 3)] {
        if let Some(name) = token.strip_suffix(sup) {
            return Some((name, p));
        }
    }
    Some((token, 1))
}

/// The physical size of a scene's swimmer units: the swimmer radius `a` (µm) and speed `V`
/// (µm/s). Lengths of the validated scene are in `a`, times in `a/V`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scale {
    /// `a`, µm.
    pub radius_um: f64,
    /// `V`, µm/s.
    pub speed_um_s: f64,
}

impl Scale {
    /// A value of `kind` in base units (µm, s) → swimmer units.
    pub fn to_swimmer(&self, kind: Kind, base: f64) -> f64 {
        let (a, v) = (self.radius_um, self.speed_um_s);
        match kind {
            Kind::Length => base / a,
            Kind::Speed => base / v,
            Kind::Time => base * v / a,
            Kind::Density => base * (a * a * a),
            Kind::Diffusivity => base / (a * v),
            Kind::Fraction => base,
        }
    }

    /// A value of `kind` in swimmer units → base units (µm, s).
    pub fn to_base(&self, kind: Kind, x: f64) -> f64 {
        let (a, v) = (self.radius_um, self.speed_um_s);
        match kind {
            Kind::Length => x * a,
            Kind::Speed => x * v,
            Kind::Time => x * a / v,
            Kind::Density => x / (a * a * a),
            Kind::Diffusivity => x * (a * v),
            Kind::Fraction => x,
        }
    }

    /// The time unit `a/V`, s.
    pub fn time_unit_s(&self) -> f64 {
        self.radius_um / self.speed_um_s
    }

    /// An area (an MSD) in swimmer units `a²` → µm².
    pub fn area_um2(&self, x: f64) -> f64 {
        x * (self.radius_um * self.radius_um)
    }
}

impl fmt::Display for Scale {
    /// `a = 1 µm, V = 20 µm/s, a/V = 0.05 s`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use crate::numfmt::sig;
        write!(
            f,
            "a = {} µm, V = {} µm/s, a/V = {} s",
            sig(self.radius_um, 6),
            sig(self.speed_um_s, 6),
            sig(self.time_unit_s(), 6)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn powers_and_separators_are_read() {
        assert_eq!(parse_as("2 um^2/s", Kind::Diffusivity), Ok(2.0));
        assert_eq!(parse_as("2 um²/s", Kind::Diffusivity), Ok(2.0));
        assert_eq!(parse_as("2 um^2 s^-1", Kind::Diffusivity), Ok(2.0));
        assert_eq!(parse_as("3 /um^3", Kind::Density), Ok(3.0));
        assert_eq!(parse_as("3um", Kind::Length), Ok(3.0));
    }

    #[test]
    fn malformed_units_are_refused_without_panicking() {
        for t in [
            "", " ", "um", "1 /", "1 um//s", "1 um^", "1 um^0", "1 um^99", "1 ^2", "nan um",
            "inf um", "1e999 um", "1 um/", "1 %%",
        ] {
            assert!(parse_as(t, Kind::Length).is_err(), "{t:?}");
        }
    }
}
