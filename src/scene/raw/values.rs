//! The values of a scene that are not tables: quantities that may carry a unit
//! ([`RawQuantity`]), lists and log grids of them ([`RawTimes`]) and chain lengths
//! ([`RawChain`]), with their TOML forms (hand-written serde, since each accepts more than one
//! TOML type).

use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};
use std::fmt;

/// `measure.drr.chain`: `"auto"` or an integer.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum RawChain {
    /// The string `"auto"` (the default).
    #[default]
    Auto,
    /// An integer (range-checked in validation).
    Lags(i64),
}

/// `measure.msd.times` and the other grids: a log spec or a list, whose values may carry units
/// (`{ log = ["1 s", "10 min", 30] }`).
#[derive(Debug, Clone, PartialEq)]
pub enum RawTimes {
    /// `{ log = [from, to, points] }`: `points` log-spaced times from `from` to `to`.
    Log {
        /// First time (> 0).
        from: RawQuantity,
        /// Last time.
        to: RawQuantity,
        /// Number of points (≥ 1).
        points: i64,
    },
    /// `[t1, t2, ...]`.
    List(Vec<RawQuantity>),
}

impl RawTimes {
    /// A list of plain numbers.
    pub fn list(v: &[f64]) -> RawTimes {
        RawTimes::List(v.iter().map(|&x| RawQuantity::Num(x)).collect())
    }

    /// A log spec of plain numbers.
    pub fn log(from: f64, to: f64, points: i64) -> RawTimes {
        RawTimes::Log {
            from: RawQuantity::Num(from),
            to: RawQuantity::Num(to),
            points,
        }
    }
}

/// A value that may carry its unit: a plain number, in the scene's own units (swimmer units
/// `a`, `a/V` when the swimmer's radius and speed carry units), or a string with a unit,
/// `"20 um/s"` (see `crate::units`).
#[derive(Debug, Clone, PartialEq)]
pub enum RawQuantity {
    /// A TOML number.
    Num(f64),
    /// A TOML string: a number and its unit.
    Text(String),
}

impl From<f64> for RawQuantity {
    fn from(x: f64) -> Self {
        RawQuantity::Num(x)
    }
}

impl RawQuantity {
    /// The value read from a command-line flag: a plain number if it is one, else a number
    /// with its unit (`20um/s`), checked in validation.
    pub fn from_flag(s: &str) -> RawQuantity {
        match s.trim().parse::<f64>() {
            Ok(x) => RawQuantity::Num(x),
            Err(_) => RawQuantity::Text(s.trim().to_string()),
        }
    }

    /// The plain number, if it is one.
    pub fn num(&self) -> Option<f64> {
        match self {
            RawQuantity::Num(x) => Some(*x),
            RawQuantity::Text(_) => None,
        }
    }
}

impl fmt::Display for RawQuantity {
    /// A number as TOML writes it (`nan`, `1e-7`); a string quoted.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RawQuantity::Num(x) => f.write_str(&crate::scene::error::fmt_num(*x)),
            RawQuantity::Text(t) => write!(f, "{t:?}"),
        }
    }
}

impl<'de> Deserialize<'de> for RawQuantity {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawQuantity;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number, or a string of a number and its unit")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<RawQuantity, E> {
                Ok(RawQuantity::Num(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawQuantity, E> {
                Ok(RawQuantity::Num(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<RawQuantity, E> {
                Ok(RawQuantity::Num(v as f64))
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<RawQuantity, E> {
                Ok(RawQuantity::Text(s.to_string()))
            }
        }
        d.deserialize_any(V)
    }
}

impl Serialize for RawQuantity {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            RawQuantity::Num(x) => s.serialize_f64(*x),
            RawQuantity::Text(t) => s.serialize_str(t),
        }
    }
}

impl<'de> Deserialize<'de> for RawChain {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawChain;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("\"auto\" or an integer number of lags")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<RawChain, E> {
                if s == "auto" {
                    Ok(RawChain::Auto)
                } else {
                    Err(E::invalid_value(de::Unexpected::Str(s), &self))
                }
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawChain, E> {
                Ok(RawChain::Lags(v))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<RawChain, E> {
                Ok(RawChain::Lags(i64::try_from(v).unwrap_or(i64::MAX)))
            }
        }
        d.deserialize_any(V)
    }
}

impl<'de> Deserialize<'de> for RawTimes {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawTimes;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a list of times [t1, t2, ...] or { log = [from, to, points] }")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<RawTimes, A::Error> {
                let mut v = Vec::new();
                while let Some(t) = seq.next_element::<RawQuantity>()? {
                    v.push(t);
                }
                Ok(RawTimes::List(v))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<RawTimes, A::Error> {
                let mut out = None;
                while let Some(key) = map.next_key::<String>()? {
                    if key != "log" {
                        return Err(de::Error::unknown_field(&key, &["log"]));
                    }
                    let (from, to, points) = map.next_value::<(RawQuantity, RawQuantity, i64)>()?;
                    out = Some(RawTimes::Log { from, to, points });
                }
                out.ok_or_else(|| de::Error::missing_field("log"))
            }
        }
        d.deserialize_any(V)
    }
}

impl Serialize for RawChain {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            RawChain::Auto => s.serialize_str("auto"),
            RawChain::Lags(k) => s.serialize_i64(*k),
        }
    }
}

impl Serialize for RawTimes {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            RawTimes::Log { from, to, points } => {
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry("log", &(from, to, points))?;
                m.end()
            }
            RawTimes::List(v) => v.serialize(s),
        }
    }
}
