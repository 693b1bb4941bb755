//! The model flags of `stir drr` and `stir scan`, written into a [`RawScene`] and validated
//! like a scene file, so that a flag error is the scene validator's error under the flag's
//! name (`error: command line: --lambda = -3: must be a finite number > 0`).

use clap::{Args, ValueEnum};

use stir::scene::raw::{
    BcName, RawChain, RawDrr, RawFarField, RawRunLaw, RawScene, RawSuspension, RawTumble,
    RunLawName, TumbleLawName,
};
use stir::scene::{self, Scene, SceneError};

/// Flags shared by `drr` and `scan`; defaults are the paper's (a = V = 1, β = 2).
#[derive(Args, Clone, Debug)]
pub struct ModelArgs {
    /// Dimensionless dipole strength β = κ/(V a²); > 0 pusher, < 0 puller.
    #[arg(long, allow_hyphen_values = true)]
    pub beta: Option<f64>,
    /// Swimmer radius a (length).
    #[arg(long, allow_hyphen_values = true)]
    pub radius: Option<f64>,
    /// Swimming speed V (length/time).
    #[arg(long, allow_hyphen_values = true)]
    pub speed: Option<f64>,
    /// Run-length law.
    #[arg(long, value_enum, default_value_t = RunLawArg::Fixed)]
    pub run_law: RunLawArg,
    /// Tumble law: uniform, angle:DEG (fixed turning angle) or cos:G (mean cosine G).
    #[arg(long, default_value = "uniform")]
    pub tumble: String,
    /// Number density n (1/length³); default 1e-6 unless --volume-fraction or --swimmers.
    #[arg(long, allow_hyphen_values = true)]
    pub density: Option<f64>,
    /// Volume fraction Φ = (4π/3) a³ n.
    #[arg(long, allow_hyphen_values = true)]
    pub volume_fraction: Option<f64>,
    /// Swimmer count in the box (n = N / L³); integer forms such as 2e3 are accepted.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_count)]
    pub swimmers: Option<i64>,
    /// Exclusion radius ε (length): runs passing within ε of the tracer are left out.
    /// Default: the radius. 0 gives the pure point-dipole model.
    #[arg(long, allow_hyphen_values = true)]
    pub exclusion: Option<f64>,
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
    #[arg(long, default_value = "auto", value_parser = parse_chain)]
    pub chain: RawChain,
    /// Master seed.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_count)]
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
    #[error("command line: --points = {0}: must be an integer in [1, {max}]", max = stir::scene::validate::MAX_GRID_POINTS)]
    Points(i64),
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
    /// The scene these flags describe, with run length `lambda` (`None`: the law's default; an
    /// infinite run has none) in the domain `bc` with side `side`.
    pub fn raw_scene(
        &self,
        name: &str,
        lambda: Option<f64>,
        bc: BcName,
        side: Option<f64>,
    ) -> Result<RawScene, FlagError> {
        let mut raw = RawScene {
            version: Some(i64::from(scene::SCHEMA_VERSION)),
            name: Some(name.to_string()),
            ..Default::default()
        };
        let law = match self.run_law {
            RunLawArg::Fixed => RunLawName::Fixed,
            RunLawArg::Exponential => RunLawName::Exponential,
            RunLawArg::Infinite => RunLawName::Infinite,
        };
        raw.swimmer.radius = self.radius;
        raw.swimmer.speed = self.speed;
        raw.swimmer.beta = self.beta;
        raw.swimmer.run = Some(RawRunLaw {
            law,
            length: lambda,
        });
        raw.swimmer.tumble = Some(tumble(&self.tumble)?);
        raw.domain.bc = Some(bc);
        raw.domain.side = side;
        raw.suspension = match (self.density, self.volume_fraction, self.swimmers) {
            (None, None, None) => RawSuspension {
                density: Some(1e-6),
                ..Default::default()
            },
            (density, volume_fraction, swimmers) => RawSuspension {
                swimmers,
                density,
                volume_fraction,
            },
        };
        raw.effects.far_field = Some(RawFarField {
            exclusion: self.exclusion,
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
        if (self.density, self.volume_fraction, self.swimmers) != (None, None, None) {
            return e;
        }
        e.rename_key(|k| (k == "--density").then(|| "--density (default)".to_string()))
    }
}
