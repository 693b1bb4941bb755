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

use serde::{Deserialize, Serialize};

mod values;

pub use values::{RawChain, RawQuantity, RawTimes};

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
