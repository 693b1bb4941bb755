//! The model flags of `stir drr` and `stir scan`, written into a [`RawScene`] and validated
//! like a scene file, so that a flag error is the scene validator's error under the flag's
//! name (`error: command line: --lambda = -3: must be a finite number > 0`).

use clap::{Args, ValueEnum};

use stir::scene::raw::{
    BcName, RawChain, RawDrr, RawFarField, RawQuantity, RawRunLaw, RawScene, RawSuspension,
    RawTumble, RunLawName, TumbleLawName,
};
use stir::scene::{self, Scene, SceneError};

/// Flags shared by `drr` and `scan`; defaults are the paper's (a = V = 1, β = 2). Lengths,
/// speeds and densities may carry a unit (`--radius 1um --speed 20um/s --density 1e9/ml`);
/// the radius and speed then set the swimmer units every plain number is in.
#[derive(Args, Clone, Debug)]
pub struct ModelArgs {
    /// An organism (e_coli, c_reinhardtii, janus_colloid): radius, speed, β, run and tumble
    /// laws in physical units; the other flags override it.
    #[arg(long)]
    pub preset: Option<String>,
    /// Dimensionless dipole strength β = κ/(V a²); > 0 pusher, < 0 puller.
    #[arg(long, allow_hyphen_values = true)]
    pub beta: Option<f64>,
    /// Swimmer radius a (length, e.g. 1um).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_quantity)]
    pub radius: Option<RawQuantity>,
    /// Swimming speed V (length/time, e.g. 20um/s).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_quantity)]
    pub speed: Option<RawQuantity>,
    /// Run-length law (default fixed, or the preset's).
    #[arg(long, value_enum)]
    pub run_law: Option<RunLawArg>,
    /// Tumble law: uniform, angle:DEG (fixed turning angle) or cos:G (mean cosine G); default
    /// uniform, or the preset's.
    #[arg(long)]
    pub tumble: Option<String>,
    /// Number density n (1/length³, e.g. 1e9/ml); default 1e-6 unless --volume-fraction or
    /// --swimmers.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_quantity)]
    pub density: Option<RawQuantity>,
    /// Volume fraction Φ = (4π/3) a³ n (e.g. 0.01 or 1%).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_quantity)]
    pub volume_fraction: Option<RawQuantity>,
    /// Swimmer count in the box (n = N / L³); integer forms such as 2e3 are accepted.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_count)]
    pub swimmers: Option<i64>,
    /// Exclusion radius ε (length): runs passing within ε of the tracer are left out.
    /// Default: the radius. 0 gives the pure point-dipole model.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_quantity)]
    pub exclusion: Option<RawQuantity>,
    /// Number of sampled chains (default 1e6 unless --rel-error); 1e6 and 1000000 both work.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_count)]
    pub samples: Option<i64>,
    /// Sample until the relative standard error of D is reached.
    #[arg(long, allow_hyphen_values = true)]
    pub rel_error: Option<f64>,
    /// Most samples with --rel-error (default 1e9).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_count)]
    pub max_samples: Option<i64>,
    /// Correlation lags in the long-time value: auto or a number.
    #[arg(long, default_value = "auto", value_parser = parse_chain, allow_hyphen_values = true)]
    pub chain: RawChain,
    /// Master seed (an integer in [0, 2⁶³ − 1]).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_seed)]
    pub seed: Option<i64>,
    /// Worker threads (0 = all cores).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_count)]
    pub threads: Option<i64>,
}

/// `--run-law`.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunLawArg {
    /// Every run has the same length.
    Fixed,
    /// Exponentially distributed run lengths.
    Exponential,
    /// Straight swimmers that never tumble.
    Infinite,
}

/// `--bc`.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum BcArg {
    /// All space.
    Unbounded,
    /// Periodic cube.
    Periodic,
    /// Antipodal re-injection cube.
    Antipodal,
}

impl BcArg {
    /// The scene's name.
    pub fn raw(self) -> BcName {
        match self {
            BcArg::Unbounded => BcName::Unbounded,
            BcArg::Periodic => BcName::Periodic,
            BcArg::Antipodal => BcName::Antipodal,
        }
    }
}

/// An integer count written as an integer or in exponent form with an integral value (`1e6`,
/// `2.5e3`), as the README writes them.
pub fn parse_count(s: &str) -> Result<i64, String> {
    let t = s.trim();
    if let Ok(v) = t.parse::<i64>() {
        return Ok(v);
    }
    match t.parse::<f64>() {
        Ok(x) if x.is_finite() && x.fract() == 0.0 && x.abs() < 9.2e18 => Ok(x as i64),
        Ok(x) if x.is_finite() && x.abs() >= 9.2e18 => {
            Err(format!("{t} is too large for an integer count"))
        }
        _ => Err(format!("{t:?} is not an integer (forms: 1000000, 1e6)")),
    }
}

/// A seed (`--seed`): an integer as [`parse_count`] reads it, refused above
/// [`stir::scene::validate::MAX_SEED`] (2⁶³ − 1, the largest `run.seed` a scene can hold) with
/// the seeds' range; a negative one goes on to the scene's rule (`≥ 0`), as `run.seed`'s.
pub fn parse_seed(s: &str) -> Result<i64, String> {
    let max = stir::scene::validate::MAX_SEED;
    parse_count(s).map_err(|e| {
        let t = s.trim();
        match t.parse::<f64>() {
            // Beyond parse_count's integers (a 300-digit one printed short).
            Ok(x) if x >= 9.2e18 => format!(
                "{} is too large: a seed is an integer in [0, {max}] (2⁶³ − 1, the largest \
                 run.seed a scene can hold)",
                if t.len() <= 24 {
                    t.to_string()
                } else {
                    stir::numfmt::short(x)
                }
            ),
            _ => e,
        }
    })
}

/// A number that may carry its unit (`20um/s`); the unit is checked in validation, under the
/// flag's name.
pub fn parse_quantity(s: &str) -> Result<RawQuantity, String> {
    Ok(RawQuantity::from_flag(s))
}

/// `--chain`: `auto` or a number of lags.
pub fn parse_chain(s: &str) -> Result<RawChain, String> {
    if s.trim() == "auto" {
        return Ok(RawChain::Auto);
    }
    parse_count(s)
        .map(RawChain::Lags)
        .map_err(|_| format!("{s:?}: use auto or a number of lags (0 to 1000)"))
}

/// The flag errors of `--tumble`'s own syntax (the values' ranges are the validator's).
#[derive(Debug, thiserror::Error)]
pub enum FlagError {
    /// `--tumble` is not one of its forms.
    #[error("command line: --tumble = {0:?}: unknown tumble law; use uniform, angle:DEG or cos:G")]
    TumbleLaw(String),
    /// A number of `--tumble` is not a number.
    #[error("command line: --tumble {form} = {value:?}: not a number")]
    TumbleNumber {
        /// `angle:DEG` or `cos:G`.
        form: &'static str,
        /// What was given.
        value: String,
    },
    /// `--from` is not a finite number > 0.
    #[error("command line: --from = {0}: must be a finite number > 0")]
    From(String),
    /// `--to` is not a finite number ≥ `--from`.
    #[error("command line: --to = {to}: must be a finite number ≥ --from = {from}")]
    To {
        /// `--to`.
        to: String,
        /// `--from`.
        from: String,
    },
    /// `--points` out of range.
    #[error(
        "command line: --points = {n}: must be an integer in [{min}, {max}] (a grid has both \
         its ends; one point only when they are equal)",
        max = stir::scene::validate::MAX_GRID_POINTS
    )]
    Points {
        /// As given.
        n: i64,
        /// 2, or 1 when `--from = --to`.
        min: i64,
    },
    /// A flag's value outside its range.
    #[error("command line: {flag} = {value}: {rule}")]
    Value {
        /// The flag.
        flag: &'static str,
        /// What was given.
        value: String,
        /// The allowed range.
        rule: &'static str,
    },
    /// `--run-law infinite` with the fast estimator.
    #[error(
        "command line: --run-law = infinite: straight swimmers never reorient, so D_rr is not \
         defined; use --run-law fixed or exponential (or `stir run` with a [measure.msd] scene)"
    )]
    InfiniteRuns,
}

impl stir::Classify for FlagError {
    fn class(&self) -> stir::ErrorClass {
        stir::ErrorClass::BadInput
    }
}

/// `--tumble` as the scene's tumble table.
fn tumble(arg: &str) -> Result<RawTumble, FlagError> {
    let number = |form: &'static str, v: &str| -> Result<f64, FlagError> {
        v.trim()
            .parse::<f64>()
            .map_err(|_| FlagError::TumbleNumber {
                form,
                value: v.to_string(),
            })
    };
    let (law, angle_deg, mean_cosine) = match arg.split_once(':') {
        None if arg.trim() == "uniform" => (TumbleLawName::Uniform, None, None),
        Some(("angle", v)) => (
            TumbleLawName::FixedAngle,
            Some(number("angle:DEG", v)?),
            None,
        ),
        Some(("cos", v)) => (TumbleLawName::MeanCosine, None, Some(number("cos:G", v)?)),
        _ => return Err(FlagError::TumbleLaw(arg.to_string())),
    };
    Ok(RawTumble {
        law,
        angle_deg,
        mean_cosine,
    })
}

/// The scene keys the flags write, so that flag errors are the scene validator's errors,
/// reported under the flag's name. `scan` adds its grid's flags.
const FLAG_KEYS: &[(&str, &str)] = &[
    ("swimmer.preset", "--preset"),
    ("swimmer.run.length", "--lambda"),
    ("swimmer.run.law", "--run-law"),
    ("swimmer.run", "--run-law"),
    ("swimmer.radius", "--radius"),
    ("swimmer.speed", "--speed"),
    ("swimmer.beta", "--beta"),
    ("swimmer.tumble.angle_deg", "--tumble angle:DEG"),
    ("swimmer.tumble.mean_cosine", "--tumble cos:G"),
    ("swimmer.tumble.law", "--tumble"),
    ("domain.bc", "--bc"),
    ("domain.box", "--box"),
    ("suspension.swimmers", "--swimmers"),
    ("suspension.density", "--density"),
    ("suspension.volume_fraction", "--volume-fraction"),
    ("suspension", "--density/--volume-fraction/--swimmers"),
    ("effects.far_field.exclusion", "--exclusion"),
    ("effects.near_field.radius", "--near-radius"),
    ("effects.near_field.tolerance", "--tolerance"),
    ("measure.drr.samples", "--samples"),
    ("measure.drr.rel_error", "--rel-error"),
    ("measure.drr.max_samples", "--max-samples"),
    ("measure.drr", "--samples/--rel-error"),
    ("measure.drr.chain", "--chain"),
    ("measure.scan.lambda_over_box", "--from/--to/--points"),
    ("measure.scan.lambda", "--from/--to/--points"),
    ("measure.scan.boxes", "--box"),
    ("measure.scan.bcs", "--bc"),
    ("run.seed", "--seed"),
    ("run.threads", "--threads"),
];

/// Validate `raw` like a scene file labelled `command line`, with keys renamed to the flags
/// that set them.
pub fn validate(raw: RawScene) -> Result<Scene, SceneError> {
    scene::validate::validate(raw, "command line").map_err(rename)
}

/// A validator error with its key renamed to the flag that set it.
pub fn rename(e: SceneError) -> SceneError {
    e.rename_key(|k| {
        FLAG_KEYS
            .iter()
            .find(|(key, _)| *key == k)
            .map(|(_, flag)| flag.to_string())
    })
}

impl ModelArgs {
    /// The run law these flags ask for (`--run-law`, else fixed); `None` when a preset gives
    /// it and `--run-law` is absent.
    pub fn run_law_name(&self) -> Option<RunLawName> {
        match self.run_law {
            Some(RunLawArg::Fixed) => Some(RunLawName::Fixed),
            Some(RunLawArg::Exponential) => Some(RunLawName::Exponential),
            Some(RunLawArg::Infinite) => Some(RunLawName::Infinite),
            None if self.preset.is_some() => None,
            None => Some(RunLawName::Fixed),
        }
    }

    /// The scene these flags describe, with run length `lambda` (`None`: the law's default, or
    /// the preset's; an infinite run has none) in the domain `bc` with side `side`.
    pub fn raw_scene(
        &self,
        name: &str,
        lambda: Option<RawQuantity>,
        bc: BcName,
        side: Option<RawQuantity>,
    ) -> Result<RawScene, FlagError> {
        let mut raw = RawScene {
            version: Some(i64::from(scene::SCHEMA_VERSION)),
            name: Some(name.to_string()),
            ..Default::default()
        };
        let preset = self.preset.as_deref().and_then(scene::presets::find);
        raw.swimmer.preset = self.preset.clone();
        raw.swimmer.radius = self.radius.clone();
        raw.swimmer.speed = self.speed.clone();
        raw.swimmer.beta = self.beta;
        // A preset's run law stays unless a flag changes it; `--lambda` alone keeps its law,
        // `--run-law` alone its length.
        raw.swimmer.run = match (preset, self.run_law_name(), lambda) {
            (Some(_), None, None) => None,
            (Some(p), law, length) => {
                let law = law.unwrap_or(p.run_law);
                let length = length.or_else(|| {
                    (law != RunLawName::Infinite)
                        .then(|| RawQuantity::Text(p.run_length.to_string()))
                });
                Some(RawRunLaw { law, length })
            }
            (None, law, length) => Some(RawRunLaw {
                law: law.unwrap_or(RunLawName::Fixed),
                length,
            }),
        };
        raw.swimmer.tumble = match (&self.tumble, preset) {
            (Some(t), _) => Some(tumble(t)?),
            (None, Some(_)) => None,
            (None, None) => Some(tumble("uniform")?),
        };
        raw.domain.bc = Some(bc);
        raw.domain.side = side;
        raw.suspension = match (&self.density, &self.volume_fraction, self.swimmers) {
            (None, None, None) => RawSuspension {
                density: Some(1e-6.into()),
                ..Default::default()
            },
            (density, volume_fraction, swimmers) => RawSuspension {
                swimmers,
                density: density.clone(),
                volume_fraction: volume_fraction.clone(),
            },
        };
        raw.effects.far_field = Some(RawFarField {
            exclusion: self.exclusion.clone(),
        });
        raw.measure.drr = Some(RawDrr {
            samples: self.samples,
            rel_error: self.rel_error,
            max_samples: self.max_samples,
            chain: Some(self.chain.clone()),
        });
        raw.run.seed = self.seed;
        raw.run.threads = self.threads;
        Ok(raw)
    }

    /// `e` with `--density` marked as the default when the user gave no suspension flag (the
    /// default density with a large `--box` gives too many swimmers, and the message must not
    /// read as if `--density` had been typed).
    pub fn mark_defaults(&self, e: SceneError) -> SceneError {
        if self.density.is_some() || self.volume_fraction.is_some() || self.swimmers.is_some() {
            return e;
        }
        e.rename_key(|k| (k == "--density").then(|| "--density (default)".to_string()))
    }
}

/// Values of a flag outside the scene (`stir pdf --t`, `--x`) of `kind`, converted to the
/// scene's swimmer units when they carry a unit; an error names the flag.
pub fn flag_values(
    scene: &Scene,
    flag: &'static str,
    values: &[RawQuantity],
    kind: stir::units::Kind,
) -> Result<Vec<f64>, SceneError> {
    values
        .iter()
        .map(|q| scene::validate::quantity_in(scene.units, q, kind, "command line", flag))
        .collect()
}
