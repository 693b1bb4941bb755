//! Scenes: TOML text → raw serde structs ([`raw`]) → validated, typed [`Scene`] ([`validate()`]).
//!
//! Nothing runs until the whole scene has been validated. Every error names the file, the key,
//! the value and the allowed range ([`SceneError`]).

pub mod error;
pub mod options;
pub mod parse;
pub mod presets;
pub mod raw;
pub mod validate;

pub use error::SceneError;

use crate::domain::Domain;
use crate::swimmer::{RunLaw, SwimmerParams, TumbleLaw};

/// The current scene schema version.
pub const SCHEMA_VERSION: u32 = 1;

/// A validated scene: every value is in range and every unit resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// `name`.
    pub name: String,
    /// `[swimmer] radius, speed, beta`.
    pub swimmer: SwimmerParams,
    /// `[swimmer] run`.
    pub run_law: RunLaw,
    /// `[swimmer] tumble`.
    pub tumble: TumbleLaw,
    /// `[domain] bc, box`.
    pub domain: Domain,
    /// Resolved suspension.
    pub suspension: Suspension,
    /// `[tracers] count` (default 1).
    pub tracers: u64,
    /// `[effects]`: only these are built and run.
    pub effects: Effects,
    /// `[measure.<name>]` tables.
    pub measures: Measures,
    /// `[run] seed, threads`.
    pub settings: RunSettings,
    /// The physical size of the swimmer units, when the swimmer's radius and speed were given
    /// with units (or by a preset). Every length and time above is then in swimmer units
    /// (`a = V = 1`); `None`: the scene's numbers are in its own units, as written.
    pub units: Option<crate::units::Scale>,
}

/// The swimmer suspension, resolved from exactly one of `swimmers`, `density`,
/// `volume_fraction`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Suspension {
    /// Number density `n` (1/length³). With `swimmers = N` in a box, `n = N / L³`.
    pub density: f64,
    /// Swimmer count in the box: as given, or `round(n L³)` when a density or volume fraction
    /// is given in a box. `None` in unbounded space.
    pub swimmers: Option<u64>,
    /// Which key the user gave.
    pub given: SuspensionKey,
}

/// Which suspension key a scene used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SuspensionKey {
    /// `swimmers = N`.
    Swimmers,
    /// `density = n`.
    Density,
    /// `volume_fraction = Φ`, `n = Φ / ((4π/3) a³)`.
    VolumeFraction,
}

/// The effects a scene asks for. `None` means off: nothing is built for it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Effects {
    /// `far_field = { exclusion = ε }`: stresslet displacement by every run; runs whose
    /// folded path passes within `ε` (length, default `a`) of a tracer contribute nothing.
    pub far_field: Option<FarField>,
    /// `thermal = { diffusivity = D_T }`: independent Brownian increments of each tracer.
    pub thermal: Option<Thermal>,
    /// `near_field = { radius = R_near, tolerance = TOL }`: runs that pass within `R_near` of a
    /// tracer move it by integrating the tracer's motion in the full squirmer field.
    pub near_field: Option<NearField>,
}

/// Near-field effect settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NearField {
    /// Near radius `R_near` (length, > 0): a (run, tracer) pair whose folded path passes within
    /// it is integrated in the full squirmer field. Default [`NearField::DEFAULT_RADIUS`] × a.
    pub radius: f64,
    /// Integrator tolerance (relative, in `[1e-14, 1e-2]`); default `1e-8`.
    pub tolerance: f64,
}

impl NearField {
    /// Default `R_near` in units of the swimmer radius (see the README's table of D against
    /// `R_near`).
    pub const DEFAULT_RADIUS: f64 = 5.0;
    /// Default integrator tolerance.
    pub const DEFAULT_TOLERANCE: f64 = crate::kernel::near_field::DEFAULT_TOLERANCE;
}

/// Far-field effect settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FarField {
    /// Exclusion radius `ε` (length, ≥ 0). Default: the swimmer radius.
    pub exclusion: f64,
}

/// Thermal-noise effect settings.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Thermal {
    /// Tracer thermal diffusivity `D_T` (length²/time, ≥ 0).
    pub diffusivity: f64,
    /// Step `h` of the thermal clock (time, > 0); `None`: the mean run time `λ̄/V` (or `L/V`
    /// for infinite runs). See `effects::thermal`.
    pub step: Option<f64>,
}

/// The quantities to estimate.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Measures {
    /// `[measure.drr]`: the fast, time-free `D_rr` estimator.
    pub drr: Option<DrrMeasure>,
    /// `[measure.msd]`: event-driven MSD(t) and long-time D.
    pub msd: Option<MsdMeasure>,
    /// `[measure.scan]`: a sweep of the `[measure.drr]` estimate.
    pub scan: Option<Sweep>,
    /// `[measure.split]`: the entrainment–reorientation split.
    pub split: Option<SplitMeasure>,
    /// `[measure.pdf]`: displacement histograms and tails on the `[measure.msd]` run.
    pub pdf: Option<PdfMeasure>,
}

/// `[measure.pdf]`.
#[derive(Debug, Clone, PartialEq)]
pub struct PdfMeasure {
    /// Output times (time): sorted, unique, each one of `[measure.msd]`'s times exactly.
    pub times: Vec<f64>,
    /// Thresholds of `exceedance.csv` (length), sorted, unique, in `[1e-9 a, 1e6 a]`;
    /// `None`: a log grid over the recorded range (see `measure::pdf`).
    pub exceed: Option<Vec<f64>>,
}

/// `[measure.split]`.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitMeasure {
    /// Dipole strengths `β` of the sweep.
    pub betas: Vec<f64>,
    /// (Mean) run lengths `λ` of the sweep (length).
    pub lambdas: Vec<f64>,
    /// Stopping rule of each point.
    pub stop: DrrStop,
    /// Correlation lags.
    pub chain: ChainLength,
}

/// `[measure.scan]`: what `stir scan` and scenes sweep.
#[derive(Debug, Clone, PartialEq)]
pub enum Sweep {
    /// Box sweep: `λ = x L` for each `x` in `lambda_over_box`, each box side, each convention.
    Boxes {
        /// Values of `λ/L` (> 0).
        lambda_over_box: Vec<f64>,
        /// Box sides L (length, > 2a).
        boxes: Vec<f64>,
        /// Conventions (periodic and/or antipodal).
        bcs: Vec<crate::domain::Boundary>,
    },
    /// Open-space sweep over run lengths λ (length, > 0).
    Unbounded {
        /// Values of λ.
        lambdas: Vec<f64>,
    },
}

/// `[measure.drr]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrrMeasure {
    /// Stopping rule.
    pub stop: DrrStop,
    /// Number of run–run correlation lags summed for the long-time value.
    pub chain: ChainLength,
}

/// When the `D_rr` estimator stops sampling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DrrStop {
    /// `samples = N`: exactly N sampled chains.
    Samples(u64),
    /// `rel_error = r`: sample until the relative standard error of `D` is ≤ r (with a cap of
    /// `max_samples`).
    RelError {
        /// Target relative standard error, in (0, 1).
        target: f64,
        /// Hard cap on samples.
        max_samples: u64,
    },
}

/// How many lags of run–run correlations the long-time estimate includes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChainLength {
    /// Chosen from the tumble law and the domain (see `estimate::drr`).
    Auto,
    /// Exactly this many lags (0 = single-run estimate only).
    Lags(u32),
}

/// `[measure.msd]`.
#[derive(Debug, Clone, PartialEq)]
pub struct MsdMeasure {
    /// Simulated time per realization (time, ≥ 0).
    pub duration: f64,
    /// Number of independent boxes R (≥ 1).
    pub realizations: u64,
    /// Output times, sorted, unique, in `[0, duration]`.
    pub times: Vec<f64>,
    /// Fit window `[t_min, t_max]` for the long-time slope, if given.
    pub fit: Option<(f64, f64)>,
    /// How the realizations are simulated (`method`, default events).
    pub method: MsdMethod,
}

/// `[measure.msd] method`: which time loop simulates the realizations. Both produce the same
/// per-realization sums, so every output and observer is shared.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum MsdMethod {
    /// `"events"`: the event-driven engine (`crate::engine::event_loop`), tracers held at their
    /// run-start positions during each run.
    #[default]
    Events,
    /// `"timestep"`: fixed-step time stepping of moving tracers in the superposed swimmer
    /// fields (`crate::timestep`), `[measure.msd.timestep] dt` (time, > 0).
    Timestep {
        /// The step (time).
        dt: f64,
    },
}

/// `[run]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunSettings {
    /// Master seed (default 1).
    pub seed: u64,
    /// Worker threads; 0 = all cores (default 0).
    pub threads: usize,
}

pub use validate::validate;

/// Largest scene file read (bytes): a scene is a few hundred bytes, a long explicit time list a
/// few hundred kilobytes; anything larger is refused before it is parsed.
pub const MAX_SCENE_BYTES: u64 = 1 << 20;

/// Read and validate the scene file at `path`. Errors name the path as given. Files larger
/// than [`MAX_SCENE_BYTES`] and anything that is not a regular file (a directory, a device such
/// as `/dev/zero`, a pipe) are refused before reading.
pub fn load(path: impl AsRef<std::path::Path>) -> Result<Scene, SceneError> {
    let path = path.as_ref();
    let label = path.display().to_string();
    parse_str(&read_bounded(path, &label)?, &label)
}

/// The text of the scene file at `path`, refused when it is not a regular file or is larger
/// than [`MAX_SCENE_BYTES`].
fn read_bounded(path: &std::path::Path, label: &str) -> Result<String, SceneError> {
    use std::io::Read;
    let io = |e: std::io::Error| SceneError::Io {
        file: label.to_string(),
        os_error: e,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(SceneError::NotAFile {
            file: label.to_string(),
        });
    }
    if meta.len() > MAX_SCENE_BYTES {
        return Err(SceneError::TooLarge {
            file: label.to_string(),
            bytes: meta.len(),
            max: MAX_SCENE_BYTES,
        });
    }
    let mut bytes = Vec::new();
    // Read at most one byte more than the limit: a file that grew since `metadata` is caught.
    std::fs::File::open(path)
        .map_err(io)?
        .take(MAX_SCENE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > MAX_SCENE_BYTES {
        return Err(SceneError::TooLarge {
            file: label.to_string(),
            bytes: bytes.len() as u64,
            max: MAX_SCENE_BYTES,
        });
    }
    String::from_utf8(bytes).map_err(|_| SceneError::NotText {
        file: label.to_string(),
    })
}

/// Parse and validate scene text; `file_label` names the source in error messages.
pub fn parse_str(text: &str, file_label: &str) -> Result<Scene, SceneError> {
    validate::validate(parse::parse_raw(text, file_label)?, file_label)
}

/// The resolved `scene` as schema-v1 TOML, every default written out (seed included), under a
/// comment header naming `stir_version`. It parses back to an equal `Scene`.
pub fn to_toml(scene: &Scene, stir_version: &str) -> String {
    let body = toml::to_string(&validate::unvalidate(scene))
        .unwrap_or_else(|e| format!("# the scene could not be written: {e}\n"));
    format!(
        "# Resolved scene written by stir {stir_version} (all defaults filled in).\n\
         # Re-run it with: stir run <this file>\n\n{body}"
    )
}
