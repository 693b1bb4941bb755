//! Numbers as text: full precision for files, a few significant digits for people.
//!
//! Rust's `{}` writes an `f64` positionally, so `1e-300` becomes a 302-character decimal.
//! Both forms here switch to exponent form far from 1:
//! - [`csv`] (files): the shortest text that reads back to the same `f64`, positional for
//!   `1e-5 ≤ |x| < 1e16` and in exponent form (`6.6e-6`, `1e300`) outside. These are the
//!   thresholds of the `ryu` formatter that the `csv` crate uses for serialized rows
//!   (`drr.csv`, `scan.csv`), so every CSV stir writes looks alike, and every value of the
//!   golden files (`tests/golden/expected/`) keeps its text.
//! - [`sig`] (terminal summaries): `digits` significant digits, trailing zeros dropped,
//!   positional for `1e-4 ≤ |x| < 1e6` and in exponent form outside.

/// Smallest magnitude [`csv`] writes positionally.
pub const CSV_MIN_POSITIONAL: f64 = 1e-5;
/// Magnitude from which [`csv`] writes exponent form.
pub const CSV_MAX_POSITIONAL: f64 = 1e16;

/// `x` for a file: the shortest round-trip text, positional in
/// `[CSV_MIN_POSITIONAL, CSV_MAX_POSITIONAL)` (and for 0), exponent form outside. Integral
/// values in range keep Rust's form (`1`, `300`, not `1.0`). Non-finite values give an empty
/// string: stir never writes NaN or infinity.
pub fn csv(x: f64) -> String {
    if !x.is_finite() {
        return String::new();
    }
    let m = x.abs();
    if m == 0.0 || (CSV_MIN_POSITIONAL..CSV_MAX_POSITIONAL).contains(&m) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// `x` for people: `digits` significant digits (1 to 17), trailing zeros dropped, positional
/// for `1e-4 ≤ |x| < 1e6` and exponent form outside (`1.5e-300`, `2.5e7`); `nan`, `inf`,
/// `-inf` as TOML writes them.
pub fn sig(x: f64, digits: usize) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf" } else { "-inf" }.into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let digits = digits.clamp(1, 17);
    // The exponent after rounding to `digits` digits (999999.7 rounds to 1.00000e6).
    let e_form = format!("{:.*e}", digits - 1, x);
    let (mantissa, exp) = e_form.split_once('e').unwrap_or((&e_form, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    if (-4..6).contains(&exp) {
        let decimals = (digits as i32 - 1 - exp).max(0) as usize;
        trim_zeros(&format!("{x:.decimals$}"))
    } else {
        format!("{}e{exp}", trim_zeros(mantissa))
    }
}

/// `s` without trailing fractional zeros (and without a trailing `.`).
fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// A duration in seconds for people: `0.42 s`, `45 s`, `17 min`, `2.5 h`, `3.1 days`,
/// `2.4e12 years`.
pub fn duration(seconds: f64) -> String {
    if !seconds.is_finite() {
        return "forever".into();
    }
    let s = seconds.max(0.0);
    if s < 120.0 {
        format!("{} s", sig(s, 2))
    } else if s < 7200.0 {
        format!("{} min", sig(s / 60.0, 2))
    } else if s < 2.0 * 86400.0 {
        format!("{} h", sig(s / 3600.0, 2))
    } else if s < 2.0 * 365.25 * 86400.0 {
        format!("{} days", sig(s / 86400.0, 2))
    } else {
        format!("{} years", sig(s / (365.25 * 86400.0), 2))
    }
}

/// A number as TOML would write it: `nan`, `inf`, `-inf`; integers without a fraction
/// (`-5`, `2`); magnitudes from 1e6 up or below 1e-4 in exponent form (`1e-7`, `2.5e6`).
pub fn short(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.into()
    } else if x == 0.0 || (1e-4..1e6).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_is_shortest_round_trip_and_never_long() {
        for (x, text) in [
            (0.0, "0"),
            (1.0, "1"),
            (300.0, "300"),
            (0.5, "0.5"),
            (1e-5, "0.00001"),
            (9.9e-6, "9.9e-6"),
            (1e-300, "1e-300"),
            (-2.5e-301, "-2.5e-301"),
            (1e15, "1000000000000000"),
            (1e16, "1e16"),
            (1.5e300, "1.5e300"),
            (0.0013446791801785317, "0.0013446791801785317"),
        ] {
            assert_eq!(csv(x), text, "{x:e}");
        }
        assert_eq!(csv(f64::NAN), "");
        assert_eq!(csv(f64::INFINITY), "");
        for x in [
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            -f64::MAX,
            1.234567890123e-6,
        ] {
            let t = csv(x);
            assert!(t.len() <= 24, "{t}");
            assert_eq!(t.parse::<f64>().unwrap(), x);
        }
    }

    #[test]
    fn csv_matches_the_serde_writer_of_drr_rows() {
        // The csv crate writes serialized f64 with ryu; files must look alike on both paths,
        // which they do wherever the positional forms agree (ryu writes `1.0`, Rust `1`).
        for x in [1e-5, 9.99e-6, 1e-300, 1e16, 9.9e15, 0.25, 1.5e20] {
            let mut w = csv::Writer::from_writer(Vec::new());
            w.serialize([x]).unwrap();
            let ryu = String::from_utf8(w.into_inner().unwrap()).unwrap();
            let ryu = ryu.trim_end();
            let positional = !ryu.contains('e');
            assert_eq!(
                positional,
                !csv(x).contains('e'),
                "{x:e}: {ryu} vs {}",
                csv(x)
            );
            assert_eq!(ryu.parse::<f64>().unwrap(), csv(x).parse::<f64>().unwrap());
        }
    }

    #[test]
    fn sig_rounds_to_significant_digits() {
        for (x, d, text) in [
            (40.0, 6, "40"),
            (178.61931247262712, 6, "178.619"),
            (0.30000000000000004, 6, "0.3"),
            (1e-300, 6, "1e-300"),
            (1.23456789e-300, 4, "1.235e-300"),
            (999999.7, 6, "1e6"),
            (123456.0, 6, "123456"),
            (2.5e7, 6, "2.5e7"),
            (-0.000123456, 3, "-0.000123"),
            (0.0, 6, "0"),
            (f64::NAN, 6, "nan"),
            (f64::NEG_INFINITY, 6, "-inf"),
            (1e308, 6, "1e308"),
        ] {
            assert_eq!(sig(x, d), text, "{x:e} to {d} digits");
        }
    }

    #[test]
    fn durations_read_naturally() {
        assert_eq!(duration(0.42), "0.42 s");
        assert_eq!(duration(45.7), "46 s");
        assert_eq!(duration(1000.0), "17 min");
        assert_eq!(duration(9000.0), "2.5 h");
        assert_eq!(duration(3.0 * 86400.0), "3 days");
        assert_eq!(duration(1e300), "3.2e292 years");
        assert_eq!(duration(f64::INFINITY), "forever");
    }
}
