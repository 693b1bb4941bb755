//! Raw scene structs: exactly what the user wrote, before any range check.
//!
//! Stage one of scene loading. TOML text deserializes into [`RawScene`] with
//! `#[serde(deny_unknown_fields)]` everywhere (inline tables included), so a misspelt key is an
//! error rather than a silently ignored line. Values are kept wide (`f64`, `i64`, `Option`) so
//! that [`super::validate::validate`] can report an out-of-range value together with the value
//! itself (`suspension.swimmers = -1: must be an integer ≥ 0`) instead of a bare type error.
//!
//! The command line builds the same structs from flags (every field is `pub`, every table has
//! a `Default`), so flag values are checked by the same code and read the same. The structs
//! also serialize (keys that are `None` are left out), which is how a resolved scene is
//! written back as TOML (`scene::to_toml`).

use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};
use std::fmt;

/// A whole scene file, schema v1.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawScene {
    /// `version`: schema version, must be [`super::SCHEMA_VERSION`]. Required.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub version: Option<i64>,
    /// `name`: scene name, used in output file names and plot titles. Required.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// `[swimmer]`.
    #[serde(default)]
    pub swimmer: RawSwimmer,
    /// `[domain]`; absent means unbounded space.
    #[serde(default)]
    pub domain: RawDomain,
    /// `[suspension]`: exactly one of its keys is required.
    #[serde(default)]
    pub suspension: RawSuspension,
    /// `[tracers]`.
    #[serde(default)]
    pub tracers: RawTracers,
    /// `[effects]`: only the listed effects are built.
    #[serde(default)]
    pub effects: RawEffects,
    /// `[measure.*]`.
    #[serde(default)]
    pub measure: RawMeasures,
    /// `[run]`.
    #[serde(default)]
    pub run: RawRun,
}

/// `[swimmer]`: size, speed, dipole strength and the run/tumble laws.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawSwimmer {
    /// `preset`: an organism whose radius, speed, `β`, run law and tumble law fill every key
    /// not given (`"e_coli"`, `"c_reinhardtii"`, `"janus_colloid"`; see `scene::presets`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// `radius`: `a` (length), default 1; with a unit (`"1 um"`) it fixes the scene's
    /// physical length scale.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<RawQuantity>,
    /// `speed`: `V` (length/time), default 1; with a unit (`"20 um/s"`) it fixes, with the
    /// radius, the time scale.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed: Option<RawQuantity>,
    /// `beta`: `β = κ/(V a²)`, dimensionless, default 2.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub beta: Option<f64>,
    /// `run = { law, length }`. Required.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub run: Option<RawRunLaw>,
    /// `tumble = { law, ... }`, default uniform.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tumble: Option<RawTumble>,
}

/// `swimmer.run`: the run-length law.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawRunLaw {
    /// `law`: `"fixed"`, `"exponential"` or `"infinite"`.
    pub law: RunLawName,
    /// `length`: run length `λ` (fixed) or mean run length (exponential), length units.
    /// Required for both; an error with `infinite`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub length: Option<RawQuantity>,
}

/// Names accepted by `swimmer.run.law`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RunLawName {
    /// Every run has the same length.
    Fixed,
    /// Exponentially distributed run lengths.
    Exponential,
    /// Never tumbles.
    Infinite,
}

/// `swimmer.tumble`: the tumble law.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawTumble {
    /// `law`: `"uniform"`, `"fixed_angle"` or `"mean_cosine"`.
    pub law: TumbleLawName,
    /// `angle_deg`: the turning angle in degrees, in `[0, 180]` (`fixed_angle` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub angle_deg: Option<f64>,
    /// `mean_cosine`: `⟨k_new·k_old⟩` in `(−1, 1)` (`mean_cosine` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_cosine: Option<f64>,
}

/// Names accepted by `swimmer.tumble.law`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TumbleLawName {
    /// Uniform on the sphere.
    Uniform,
    /// A fixed turning angle.
    FixedAngle,
    /// Von Mises–Fisher with a given mean cosine.
    MeanCosine,
}

/// `[domain]`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawDomain {
    /// `bc`: `"unbounded"`, `"periodic"` or `"antipodal"` (default unbounded when `[domain]`
    /// is absent; required when it is given).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bc: Option<BcName>,
    /// `box`: side `L` of the cube (length); required for periodic/antipodal.
    #[serde(rename = "box")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub side: Option<RawQuantity>,
}

/// Names accepted by `domain.bc`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BcName {
    /// All space.
    Unbounded,
    /// Periodic cube.
    Periodic,
    /// Antipodal re-injection cube.
    Antipodal,
}

/// `[suspension]`: exactly one key.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawSuspension {
    /// `swimmers = N`, an integer ≥ 0; needs a box.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub swimmers: Option<i64>,
    /// `density = n` (1/length³, or `"1e9 /ml"`), ≥ 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub density: Option<RawQuantity>,
    /// `volume_fraction = Φ` (or `"1 %"`), in `[0, 0.1]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub volume_fraction: Option<RawQuantity>,
}

/// `[tracers]`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawTracers {
    /// `count`: number of tracers, default 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub count: Option<i64>,
    /// `motion`: `"advected"` (default) or `"fixed"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motion: Option<String>,
}

/// `[effects]`: each key present switches one effect on.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawEffects {
    /// `far_field = { exclusion = ε }`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub far_field: Option<RawFarField>,
    /// `thermal = { diffusivity = D_T }`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thermal: Option<RawThermal>,
    /// `near_field = { radius = R_near, tolerance = TOL }`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub near_field: Option<RawNearField>,
}

/// `effects.near_field`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawNearField {
    /// `radius`: `R_near` (length), default 5 swimmer radii.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<RawQuantity>,
    /// `tolerance`: the integrator's relative tolerance, default 1e-8.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
}

/// `effects.far_field`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawFarField {
    /// `exclusion`: `ε` (length), default the swimmer radius.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exclusion: Option<RawQuantity>,
}

/// `effects.thermal`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawThermal {
    /// `diffusivity`: `D_T` (length²/time, or `"0.2 um^2/s"`). Required.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diffusivity: Option<RawQuantity>,
    /// `step`: the thermal clock's step `h` (time, > 0); default the mean run time.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step: Option<RawQuantity>,
}

/// `[measure.*]`: the known measures.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawMeasures {
    /// `[measure.drr]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub drr: Option<RawDrr>,
    /// `[measure.msd]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub msd: Option<RawMsd>,
    /// `[measure.scan]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scan: Option<RawScan>,
    /// `[measure.split]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub split: Option<RawSplit>,
    /// `[measure.pdf]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pdf: Option<RawPdf>,
}

/// `[measure.pdf]`: displacement histograms on the `[measure.msd]` run (see `measure::pdf`).
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawPdf {
    /// `times`: output times, `{ log = [t1, t2, points] }` or a list; each must be one of
    /// `measure.msd.times` (relative tolerance 1e-9). Required.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub times: Option<RawTimes>,
    /// `exceed`: thresholds `x` (length) of `P(|Δ| > x)`; default a log grid over the data.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exceed: Option<Vec<RawQuantity>>,
}

/// `[measure.split]`: the entrainment–reorientation split in open space (needs
/// `effects.near_field`), at the scene's `β` and run length or over lists of them.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawSplit {
    /// `betas`: dipole strengths to sweep (default: the swimmer's `beta`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub betas: Option<Vec<f64>>,
    /// `lambdas`: (mean) run lengths to sweep (length), a list or `{ log = [...] }` (default:
    /// the swimmer's run length).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambdas: Option<RawTimes>,
    /// `samples`: sampled chains per point (default 10⁶ unless `rel_error`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub samples: Option<i64>,
    /// `rel_error`: sample each point until the relative standard error of `D_total` is met.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rel_error: Option<f64>,
    /// `max_samples`: cap with `rel_error` (default 10⁹).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_samples: Option<i64>,
    /// `chain`: `"auto"` or a number of lags, as for `[measure.drr]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chain: Option<RawChain>,
}

/// `[measure.scan]`: a sweep of the `[measure.drr]` estimate (which supplies the stopping rule
/// and the chain length). Exactly one of `lambda_over_box` (box sweep) and `lambda`
/// (open-space sweep).
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawScan {
    /// `lambda_over_box`: values of `λ/L`, `{ log = [from, to, points] }` or a list.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_over_box: Option<RawTimes>,
    /// `boxes`: box sides `L` (length) for a box sweep.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub boxes: Option<Vec<RawQuantity>>,
    /// `bcs`: conventions for a box sweep (default both).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bcs: Option<Vec<BcName>>,
    /// `lambda`: run lengths `λ` for an open-space sweep, `{ log = [...] }` or a list.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda: Option<RawTimes>,
}

/// `[measure.drr]`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawDrr {
    /// `samples`: fixed number of samples (≥ 1); default 10⁶ when `rel_error` is absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub samples: Option<i64>,
    /// `rel_error`: target relative standard error in `(0, 1)`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rel_error: Option<f64>,
    /// `max_samples`: cap with `rel_error` (default 10⁹).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_samples: Option<i64>,
    /// `chain`: `"auto"` or a number of lags in `[0, 1000]`; default auto.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chain: Option<RawChain>,
}

/// `measure.drr.chain`: `"auto"` or an integer.
#[derive(Debug, Clone, PartialEq)]
pub enum RawChain {
    /// The string `"auto"`.
    Auto,
    /// An integer (range-checked in validation).
    Lags(i64),
}

/// `[measure.msd]`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawMsd {
    /// `duration` (time), ≥ 0. Required.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration: Option<RawQuantity>,
    /// `realizations`: independent boxes, ≥ 1, default 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub realizations: Option<i64>,
    /// `times`: output times, `{ log = [t1, t2, points] }` or a list.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub times: Option<RawTimes>,
    /// `fit = [t_min, t_max]` (times).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit: Option<[RawQuantity; 2]>,
    /// `method`: `"events"` (the event engine, default) or `"timestep"` (time stepping,
    /// `crate::timestep`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub method: Option<String>,
    /// `[measure.msd.timestep]`: the time-stepping settings (only with `method = "timestep"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timestep: Option<RawTimestep>,
}

/// `[measure.msd.timestep]`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawTimestep {
    /// `dt`: the fixed step (time, > 0). Required.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt: Option<RawQuantity>,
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
            RawQuantity::Num(x) => f.write_str(&super::error::fmt_num(*x)),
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

/// `[run]`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawRun {
    /// `seed`: master seed, integer ≥ 0, default 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<i64>,
    /// `threads`: worker threads, 0 = all cores (default).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub threads: Option<i64>,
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

impl RunLawName {
    /// The name as written in a scene.
    pub fn as_str(self) -> &'static str {
        match self {
            RunLawName::Fixed => "fixed",
            RunLawName::Exponential => "exponential",
            RunLawName::Infinite => "infinite",
        }
    }
}

impl TumbleLawName {
    /// The name as written in a scene.
    pub fn as_str(self) -> &'static str {
        match self {
            TumbleLawName::Uniform => "uniform",
            TumbleLawName::FixedAngle => "fixed_angle",
            TumbleLawName::MeanCosine => "mean_cosine",
        }
    }
}

impl BcName {
    /// The name as written in a scene.
    pub fn as_str(self) -> &'static str {
        match self {
            BcName::Unbounded => "unbounded",
            BcName::Periodic => "periodic",
            BcName::Antipodal => "antipodal",
        }
    }
}
