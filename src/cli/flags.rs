//! The model flags of `stir drr` and `stir scan`, written into a [`RawScene`] and validated
//! like a scene file, so that a flag error is the scene validator's error under the flag's
//! name (`error: command line: --lambda = -3: must be a finite number > 0`).

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};

use stir::ops::Shard;
use stir::scene::options::{front_name, parse_tumble, ModelOptions, TumbleSyntax};
use stir::scene::raw::{BcName, RawChain, RawQuantity, RawScene, RunLawName};
use stir::scene::{self, Scene, SceneError};

/// The swimmer flags of every command that takes its model from flags (`drr`, `scan`,
/// `split`, `pdf`); defaults are the paper's (a = V = 1, β = 2). Lengths and speeds may carry a
/// unit (`--radius 1um --speed 20um/s`); the radius and speed then set the swimmer units every
/// plain number is in.
#[derive(Args, Clone, Debug)]
pub struct SwimmerArgs {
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
    /// Exclusion radius ε (length): runs passing within ε of the tracer are left out.
    /// Default: the radius. 0 gives the pure point-dipole model.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_quantity)]
    pub exclusion: Option<RawQuantity>,
}

/// The model and sampling flags of `drr`, `scan` and `split`: the swimmer, the suspension and
/// the estimator's budget.
#[derive(Args, Clone, Debug)]
pub struct ModelArgs {
    #[command(flatten)]
    pub swimmer: SwimmerArgs,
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
    #[command(flatten)]
    pub exec: ExecArgs,
}

/// The execution flags of every command that computes (`run`, `drr`, `scan`, `split`, `pdf`,
/// `cost`): none of them changes the model.
#[derive(Args, Clone, Debug)]
pub struct ExecArgs {
    /// Master seed (overrides a scene's run.seed).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_count)]
    pub seed: Option<i64>,
    /// Worker threads, 0 = all cores (overrides a scene's run.threads).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_count)]
    pub threads: Option<i64>,
    /// No progress report and no work estimate on standard error.
    #[arg(long)]
    pub quiet: bool,
    /// Start even when the estimated work, memory or journal is beyond the limits (see
    /// `stir::cost`).
    #[arg(long)]
    pub force: bool,
}

/// The output-folder flags of every command that writes one. What the folder holds, and its
/// default, are in each command's help.
#[derive(Args, Clone, Debug)]
pub struct FolderArgs {
    /// Output directory: the command's outputs and the scene.toml they came from.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write into the output folder even when it holds files that no stir run wrote there
    /// (outputs replace files of the same name; nothing else is touched).
    #[arg(long)]
    pub overwrite: bool,
}

/// The journal flags of every command whose work is journaled in its output folder.
#[derive(Args, Clone, Debug)]
pub struct JournalArgs {
    /// Continue the work journaled in --out: skip the blocks (or realizations) already done;
    /// a journal of other work (scene, seed, version or shard) is refused. Without a journal,
    /// start afresh.
    #[arg(long)]
    pub resume: bool,
    /// Run only shard I of N (1 ≤ I ≤ N): the I-th of N contiguous ranges of the blocks or
    /// realizations (needs a fixed budget: a relative-error target cannot be split); combine
    /// the shards' folders with `stir merge`.
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<Shard>,
}

impl FolderArgs {
    /// The folder, refusing `--overwrite` (and `journal`'s flags) without `--out`, for the
    /// commands whose folder is optional (without one they only print).
    pub fn optional(&self, journal: &JournalArgs) -> Result<Option<&Path>, FlagError> {
        if self.out.is_none() {
            let given = [
                ("--overwrite", self.overwrite),
                ("--resume", journal.resume),
                ("--shard", journal.shard.is_some()),
            ];
            if let Some((flag, _)) = given.iter().find(|(_, on)| *on) {
                return Err(FlagError::NeedsOut(flag));
            }
        }
        Ok(self.out.as_deref())
    }
}

/// `--shard I/N`.
pub fn parse_shard(text: &str) -> Result<Shard, String> {
    Shard::parse(text).ok_or_else(|| format!("{text:?}: must be I/N with integers 1 ≤ I ≤ N"))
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
    #[error("command line: --tumble {0}")]
    Tumble(#[from] TumbleSyntax),
    /// A folder flag without `--out` on a command whose folder is optional.
    #[error("command line: {0} needs --out (the folder to write, resume or shard in)")]
    NeedsOut(&'static str),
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

/// Validate `raw` like a scene file labelled `command line`, with keys renamed to the flags
/// that set them.
pub fn validate(raw: RawScene) -> Result<Scene, SceneError> {
    scene::validate::validate(raw, "command line").map_err(rename)
}

/// A validator error with its key renamed to the flag that set it.
pub fn rename(e: SceneError) -> SceneError {
    e.rename_key(|k| front_name(k, true).map(str::to_string))
}

impl SwimmerArgs {
    /// The run law `--run-law` asks for, if given.
    pub fn run_law_name(&self) -> Option<RunLawName> {
        self.run_law.map(|l| match l {
            RunLawArg::Fixed => RunLawName::Fixed,
            RunLawArg::Exponential => RunLawName::Exponential,
            RunLawArg::Infinite => RunLawName::Infinite,
        })
    }

    /// The library's model options of these flags and `exec`'s, with no suspension and no
    /// sampling option.
    pub fn options(&self, exec: &ExecArgs) -> Result<ModelOptions, FlagError> {
        Ok(ModelOptions {
            preset: self.preset.clone(),
            beta: self.beta,
            radius: self.radius.clone(),
            speed: self.speed.clone(),
            run_law: self.run_law_name(),
            tumble: self.tumble.as_deref().map(parse_tumble).transpose()?,
            exclusion: self.exclusion.clone(),
            seed: exec.seed,
            threads: exec.threads,
            ..ModelOptions::default()
        })
    }
}

impl ModelArgs {
    /// The library's model options of these flags.
    pub fn options(&self) -> Result<ModelOptions, FlagError> {
        Ok(ModelOptions {
            density: self.density.clone(),
            volume_fraction: self.volume_fraction.clone(),
            swimmers: self.swimmers,
            samples: self.samples,
            rel_error: self.rel_error,
            max_samples: self.max_samples,
            chain: self.chain.clone(),
            ..self.swimmer.options(&self.exec)?
        })
    }

    /// The scene these flags describe, with run length `lambda` (`None`: the law's default, or
    /// the preset's; an infinite run has none) in the domain `bc` with side `side`
    /// ([`ModelOptions::raw_scene`]).
    pub fn raw_scene(
        &self,
        name: &str,
        lambda: Option<RawQuantity>,
        bc: BcName,
        side: Option<RawQuantity>,
    ) -> Result<RawScene, FlagError> {
        Ok(self.options()?.raw_scene(name, lambda, bc, side))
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
