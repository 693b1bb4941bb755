//! The model options of the front ends that take a model as options rather than as a scene
//! file: the binary's `stir drr | scan | split | pdf` flags and the Python package's keywords.
//! Both write a [`RawScene`] through [`ModelOptions::raw_scene`], which the scene validator then
//! checks like a file, so that both front ends mean the same model by the same options and
//! report a bad value under the option's own name ([`FRONT_KEYS`]).

use super::presets;
use super::raw::{
    BcName, RawChain, RawDrr, RawFarField, RawQuantity, RawRunLaw, RawScene, RawSuspension,
    RawTumble, RunLawName, TumbleLawName,
};

/// The density (1/length³, swimmer units) a front end uses when no suspension option is given.
pub const DEFAULT_DENSITY: f64 = 1e-6;

/// The mean run length (length, swimmer units) a front end uses when none is given.
pub const DEFAULT_RUN_LENGTH: f64 = 100.0;

/// The model and sampling options of a front end, before validation. `None` is "not given":
/// the scene's default, or the preset's.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ModelOptions {
    /// An organism preset (`presets::find`).
    pub preset: Option<String>,
    /// β = κ/(V a²).
    pub beta: Option<f64>,
    /// Swimmer radius a (length).
    pub radius: Option<RawQuantity>,
    /// Swimming speed V (length/time).
    pub speed: Option<RawQuantity>,
    /// Run-length law.
    pub run_law: Option<RunLawName>,
    /// Tumble law ([`parse_tumble`] reads the `uniform | angle:DEG | cos:G` forms).
    pub tumble: Option<RawTumble>,
    /// Number density n (1/length³).
    pub density: Option<RawQuantity>,
    /// Volume fraction Φ.
    pub volume_fraction: Option<RawQuantity>,
    /// Swimmer count in the box.
    pub swimmers: Option<i64>,
    /// Exclusion radius ε (length).
    pub exclusion: Option<RawQuantity>,
    /// Chains (`measure.drr.samples`).
    pub samples: Option<i64>,
    /// Relative-error target.
    pub rel_error: Option<f64>,
    /// Most chains under a relative-error target.
    pub max_samples: Option<i64>,
    /// Correlation lags.
    pub chain: RawChain,
    /// Master seed.
    pub seed: Option<i64>,
    /// Worker threads (0 = all cores).
    pub threads: Option<i64>,
}

impl Default for RawChain {
    fn default() -> RawChain {
        RawChain::Auto
    }
}

impl ModelOptions {
    /// The run law asked for: `run_law`, else fixed; `None` when a preset gives it and no
    /// `run_law` is set.
    pub fn run_law_name(&self) -> Option<RunLawName> {
        match self.run_law {
            Some(l) => Some(l),
            None if self.preset.is_some() => None,
            None => Some(RunLawName::Fixed),
        }
    }

    /// The scene named `name` these options describe, with run length `lambda` (`None`: the
    /// law's default, or the preset's; an infinite run has none), in the domain `bc` of side
    /// `side`, with a `[measure.drr]` table of the sampling options.
    pub fn raw_scene(
        &self,
        name: &str,
        lambda: Option<RawQuantity>,
        bc: BcName,
        side: Option<RawQuantity>,
    ) -> RawScene {
        let mut raw = RawScene {
            version: Some(i64::from(super::SCHEMA_VERSION)),
            name: Some(name.to_string()),
            ..Default::default()
        };
        let preset = self.preset.as_deref().and_then(presets::find);
        raw.swimmer.preset = self.preset.clone();
        raw.swimmer.radius = self.radius.clone();
        raw.swimmer.speed = self.speed.clone();
        raw.swimmer.beta = self.beta;
        // A preset's run law stays unless an option changes it; a length alone keeps its law,
        // a law alone its length.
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
            (Some(t), _) => Some(t.clone()),
            (None, Some(_)) => None,
            (None, None) => Some(RawTumble::uniform()),
        };
        raw.domain.bc = Some(bc);
        raw.domain.side = side;
        raw.suspension = match (&self.density, &self.volume_fraction, self.swimmers) {
            (None, None, None) => RawSuspension {
                density: Some(DEFAULT_DENSITY.into()),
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
        raw
    }

    /// The run length to ask for: `lambda` when given, else [`DEFAULT_RUN_LENGTH`] for the
    /// laws that have one (with a preset: the preset's, so `None`). Infinite runs have none
    /// unless one is given, which the validator then refuses.
    pub fn run_length(&self, lambda: Option<RawQuantity>) -> Option<RawQuantity> {
        match (self.run_law, lambda) {
            (Some(RunLawName::Infinite), l) => l,
            (_, Some(l)) => Some(l),
            (_, None) if self.preset.is_some() => None,
            (_, None) => Some(DEFAULT_RUN_LENGTH.into()),
        }
    }

    /// Whether a suspension option (density, volume fraction or swimmer count) was given; when
    /// none was, a suspension error is about [`DEFAULT_DENSITY`] and must say so.
    pub fn has_suspension(&self) -> bool {
        self.density.is_some() || self.volume_fraction.is_some() || self.swimmers.is_some()
    }
}

impl RawTumble {
    /// Uniform tumbles.
    pub fn uniform() -> RawTumble {
        RawTumble {
            law: TumbleLawName::Uniform,
            angle_deg: None,
            mean_cosine: None,
        }
    }
}

/// A tumble option that is none of the forms `uniform`, `angle:DEG`, `cos:G`. The values'
/// ranges are the scene validator's.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TumbleSyntax {
    /// Not one of the forms.
    #[error("{0:?}: unknown tumble law; use uniform, angle:DEG or cos:G")]
    Unknown(String),
    /// The number of `angle:DEG` or `cos:G` is not a number.
    #[error("{form} = {value:?}: not a number")]
    Number {
        /// `angle:DEG` or `cos:G`.
        form: &'static str,
        /// What was given.
        value: String,
    },
}

/// A tumble law written `uniform`, `angle:DEG` (a fixed turning angle in degrees) or `cos:G`
/// (mean cosine G), as the table `[swimmer.tumble]` it stands for.
pub fn parse_tumble(arg: &str) -> Result<RawTumble, TumbleSyntax> {
    let number = |form: &'static str, v: &str| -> Result<f64, TumbleSyntax> {
        v.trim().parse::<f64>().map_err(|_| TumbleSyntax::Number {
            form,
            value: v.to_string(),
        })
    };
    match arg.split_once(':') {
        None if arg.trim() == "uniform" => Ok(RawTumble::uniform()),
        Some(("angle", v)) => Ok(RawTumble {
            law: TumbleLawName::FixedAngle,
            angle_deg: Some(number("angle:DEG", v)?),
            mean_cosine: None,
        }),
        Some(("cos", v)) => Ok(RawTumble {
            law: TumbleLawName::MeanCosine,
            angle_deg: None,
            mean_cosine: Some(number("cos:G", v)?),
        }),
        _ => Err(TumbleSyntax::Unknown(arg.to_string())),
    }
}

/// The scene keys the front ends' options write, with the binary's flag and the Python
/// keyword that set each: `(key, flag, keyword)`. A validator error under one of these keys is
/// reported under the option's name instead.
pub const FRONT_KEYS: &[(&str, &str, &str)] = &[
    ("swimmer.preset", "--preset", "preset"),
    ("swimmer.run.length", "--lambda", "lam"),
    ("swimmer.run.law", "--run-law", "run_law"),
    ("swimmer.run", "--run-law", "run_law"),
    ("swimmer.radius", "--radius", "radius"),
    ("swimmer.speed", "--speed", "speed"),
    ("swimmer.beta", "--beta", "beta"),
    (
        "swimmer.tumble.angle_deg",
        "--tumble angle:DEG",
        "tumble (angle:DEG)",
    ),
    (
        "swimmer.tumble.mean_cosine",
        "--tumble cos:G",
        "tumble (cos:G)",
    ),
    ("swimmer.tumble.law", "--tumble", "tumble"),
    ("domain.bc", "--bc", "bc"),
    ("domain.box", "--box", "box"),
    ("suspension.swimmers", "--swimmers", "swimmers"),
    ("suspension.density", "--density", "density"),
    (
        "suspension.volume_fraction",
        "--volume-fraction",
        "volume_fraction",
    ),
    (
        "suspension",
        "--density/--volume-fraction/--swimmers",
        "density/volume_fraction/swimmers",
    ),
    ("effects.far_field.exclusion", "--exclusion", "exclusion"),
    ("effects.near_field.radius", "--near-radius", "near_radius"),
    ("effects.near_field.tolerance", "--tolerance", "tolerance"),
    ("measure.drr.samples", "--samples", "samples"),
    ("measure.drr.rel_error", "--rel-error", "rel_error"),
    ("measure.drr.max_samples", "--max-samples", "max_samples"),
    ("measure.drr", "--samples/--rel-error", "samples/rel_error"),
    ("measure.drr.chain", "--chain", "chain"),
    (
        "measure.scan.lambda_over_box",
        "--from/--to/--points",
        "values/x_from/x_to/points",
    ),
    (
        "measure.scan.lambda",
        "--from/--to/--points",
        "values/x_from/x_to/points",
    ),
    ("measure.scan.boxes", "--box", "box"),
    ("measure.scan.bcs", "--bc", "bc"),
    ("run.seed", "--seed", "seed"),
    ("run.threads", "--threads", "threads"),
];

/// The binary's flag (`flag = true`) or the Python keyword that sets scene key `key`.
pub fn front_name(key: &str, flag: bool) -> Option<&'static str> {
    FRONT_KEYS
        .iter()
        .find(|(k, _, _)| *k == key)
        .map(|&(_, f, kw)| if flag { f } else { kw })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tumble_forms() {
        assert_eq!(parse_tumble("uniform"), Ok(RawTumble::uniform()));
        let t = parse_tumble("angle:60").unwrap();
        assert_eq!(
            (t.law, t.angle_deg),
            (TumbleLawName::FixedAngle, Some(60.0))
        );
        let t = parse_tumble("cos:-0.5").unwrap();
        assert_eq!(
            (t.law, t.mean_cosine),
            (TumbleLawName::MeanCosine, Some(-0.5))
        );
        assert!(matches!(
            parse_tumble("cos:x"),
            Err(TumbleSyntax::Number { .. })
        ));
        assert!(matches!(
            parse_tumble("gauss"),
            Err(TumbleSyntax::Unknown(_))
        ));
    }

    #[test]
    fn every_key_has_both_names_once() {
        for (i, (k, f, kw)) in FRONT_KEYS.iter().enumerate() {
            assert!(f.starts_with("--") && !kw.is_empty(), "{k}");
            assert!(
                FRONT_KEYS[..i].iter().all(|(k2, _, _)| k2 != k),
                "{k} twice"
            );
        }
        assert_eq!(front_name("swimmer.beta", true), Some("--beta"));
        assert_eq!(front_name("swimmer.beta", false), Some("beta"));
        assert_eq!(front_name("no.such", true), None);
    }

    #[test]
    fn no_suspension_option_is_the_default_density() {
        let raw = ModelOptions::default().raw_scene("x", None, BcName::Unbounded, None);
        assert_eq!(raw.suspension.density, Some(DEFAULT_DENSITY.into()));
        assert_eq!(raw.swimmer.tumble, Some(RawTumble::uniform()));
    }
}
