//! Validation: [`RawScene`] → [`Scene`], one function per table ([`swimmer`], [`space`],
//! [`effects`], [`measures`]). Every range is checked, defaults are filled in, the suspension is
//! resolved to a density and (in a box) a swimmer count, and the MSD output times are expanded
//! into a sorted list. Nothing runs before the whole scene is valid.
//!
//! Errors name keys by their scene path (`swimmer.run.length`). The command line, which fills
//! a [`RawScene`] from flags and passes the label `command line`, renames keys to flag names
//! with [`SceneError::rename_key`].
//!
//! [`unvalidate`] is the inverse: a `Scene` as a fully explicit `RawScene` (every default
//! written out), from which [`super::to_toml`] writes a file that validates back to the same
//! `Scene`. Each table's inverse sits beside its check, so a new key is one field of the raw
//! table, one check, and the line that writes it back, in one file.

mod derived;
mod effects;
mod measures;
mod pdf;
mod quantity;
mod space;
mod split;
mod swimmer;

pub use pdf::{PDF_X_MAX, PDF_X_MIN};

pub use derived::{
    MAX_D_BULK, MAX_LENGTH, MAX_LENGTH_RATIO, MAX_MSD_SCALE, MAX_TICKS, MIN_D_BULK, MIN_LENGTH,
};

use super::error::Num;
use super::raw::*;
use super::*;

/// Largest accepted `β` magnitude.
pub const MAX_ABS_BETA: f64 = 1e6;
/// Largest accepted swimmer count in a box (given, or `round(n L³)`).
pub const MAX_SWIMMERS: u64 = 1_000_000_000;
/// Largest accepted `[tracers] count`.
pub const MAX_TRACERS: u64 = 10_000_000;
/// Largest number of (swimmer, tracer) pairs per box of an event-engine run with the far or
/// near field: each pair stores its run-start position (24 bytes; 48 with the antipodal stamp),
/// and each worker thread holds one box. `crate::world::MAX_PAIRS` is this bound.
pub const MAX_PAIRS: u64 = 10_000_000;
/// Largest accepted `volume_fraction` (the far-field model is a dilute-suspension model).
pub const MAX_VOLUME_FRACTION: f64 = 0.1;
/// Largest accepted `measure.drr.chain` lag count.
pub const MAX_CHAIN_LAGS: i64 = 1000;
/// Default `measure.drr.samples`.
pub const DEFAULT_DRR_SAMPLES: u64 = 1_000_000;
/// Default `measure.drr.max_samples` (with `rel_error`).
pub const DEFAULT_DRR_MAX_SAMPLES: u64 = 1_000_000_000;
/// Largest accepted `measure.msd.realizations`.
pub const MAX_REALIZATIONS: i64 = 1_000_000;
/// Largest number of MSD output times (log points or list entries).
pub const MAX_TIMES: usize = 100_000;
/// Largest number of points of a `[measure.scan]` grid (log points or list entries).
pub const MAX_GRID_POINTS: i64 = 10_000;
/// Number of points of the default log-spaced MSD time grid.
pub const DEFAULT_LOG_POINTS: usize = 30;
/// Largest accepted `[run] threads`: far more than any machine stir runs on has cores; each
/// thread holds a realization's state, and more threads than cores or realizations gain
/// nothing.
pub const MAX_THREADS: i64 = 1024;
/// Longest scene `name` in bytes (UTF-8): the default output folders are `out/<name>` and
/// `stir cost`'s `out/<name>-cost`, and a file name is at most 255 bytes (`NAME_MAX` on Linux
/// and macOS); a longer name would pass and fail later with "File name too long".
pub const MAX_NAME_BYTES: usize = 250;
/// Largest `run.seed` and `--seed`: 2⁶³ − 1, the largest TOML integer, so that every seed a
/// run uses can be written into its `scene.toml` and read back.
pub const MAX_SEED: i64 = i64::MAX;

/// Number density `n = Φ / ((4π/3) a³)` (1/length³) of volume fraction `Φ` of spheres of
/// radius `a`. The one place this conversion is written, so that [`unvalidate`] can invert it.
pub fn density_from_volume_fraction(phi: f64, radius: f64) -> f64 {
    phi / (4.0 * std::f64::consts::PI / 3.0 * radius * radius * radius)
}

/// `version`: required, and this stir's [`SCHEMA_VERSION`].
fn check_version(c: &Ctx, version: Option<i64>) -> Result<(), SceneError> {
    match version {
        None => Err(c.rule(
            "version",
            format!("missing required key (this stir reads `version = {SCHEMA_VERSION}`)"),
        )),
        Some(v) if v != i64::from(SCHEMA_VERSION) => Err(c.value(
            "version",
            v.to_string(),
            format!("this stir reads scene version {SCHEMA_VERSION}"),
        )),
        Some(_) => Ok(()),
    }
}

/// `name`: required, a folder name (no control characters, separators or leading dot) of at
/// most [`MAX_NAME_BYTES`].
fn check_name(c: &Ctx, name: Option<String>) -> Result<String, SceneError> {
    match name {
        None => Err(c.rule("name", "missing required key (a string)")),
        Some(n) => {
            if n.trim().is_empty()
                || n.chars()
                    .any(|ch| ch.is_control() || ch == '/' || ch == '\\')
            {
                return Err(c.value(
                    "name",
                    format!("{n:?}"),
                    "must be a non-empty string without control characters or path separators",
                ));
            }
            // The default output folder is out/<name>: "." would be out/ itself, ".." the
            // folder above it, and any other leading dot a hidden folder (and the output
            // set's own `.staging-*` names).
            if n.starts_with('.') {
                return Err(c.value(
                    "name",
                    format!("{n:?}"),
                    "must not start with '.' (the outputs go to out/<name>: \".\" is out/ itself, \"..\" \
                     the folder above it, and other leading dots hide the folder)",
                ));
            }
            if n.len() > MAX_NAME_BYTES {
                let shown: String = n.chars().take(20).collect();
                return Err(c.value(
                    "name",
                    format!(
                        "\"{shown}…\" ({} characters, {} bytes)",
                        n.chars().count(),
                        n.len()
                    ),
                    format!(
                        "must be at most {MAX_NAME_BYTES} bytes in UTF-8: it names the output \
                         folders out/<name> and out/<name>-cost, and a file name is at most \
                         255 bytes"
                    ),
                ));
            }
            Ok(n)
        }
    }
}

/// Check every value of `raw`, fill in defaults and resolve derived quantities.
/// `file_label` is what error messages name as the source (a path, or `command line`).
/// Returns the first error found, in file order (version first).
pub fn validate(raw: RawScene, file_label: &str) -> Result<Scene, SceneError> {
    let c = Ctx {
        file: file_label,
        scale: None,
    };
    check_version(&c, raw.version)?;
    let name = check_name(&c, raw.name)?;

    let (swimmer, run_law, tumble, units) = swimmer::check(&c, raw.swimmer)?;
    // Every other value with a unit is converted to the swimmer units the radius and speed set.
    let c = c.with_scale(units);
    let radius = swimmer.radius;
    let (domain, side) = space::domain(&c, raw.domain, radius)?;
    let suspension = space::suspension(&c, raw.suspension, radius, side)?;
    let tracers = space::tracers(&c, raw.tracers.count)?;
    let effects = effects::check(&c, raw.effects, radius)?;
    let explicit_times = raw.measure.msd.as_ref().is_some_and(|m| m.times.is_some());
    let drr = measures::drr(&c, raw.measure.drr, &effects)?;
    let msd = measures::msd(&c, raw.measure.msd, side, domain.boundary())?;
    let timestep = msd
        .as_ref()
        .is_some_and(|m| matches!(m.method, MsdMethod::Timestep { .. }));
    let motion = space::motion(&c, raw.tracers.motion.as_deref(), timestep)?;
    let scan = match raw.measure.scan {
        None => None,
        Some(m) => Some(c.scan(m, drr.is_some(), radius)?),
    };
    let split = match raw.measure.split {
        None => None,
        Some(m) => Some(split::split(&c, m, &effects, side, swimmer.beta, run_law)?),
    };
    let pdf = match raw.measure.pdf {
        None => None,
        Some(m) => Some(pdf::pdf(&c, m, msd.as_ref(), radius)?),
    };
    let settings = run(&c, &raw.run)?;
    let scene = Scene {
        name,
        swimmer,
        run_law,
        tumble,
        domain,
        suspension,
        tracers,
        motion,
        effects,
        measures: Measures {
            drr,
            msd,
            scan,
            split,
            pdf,
        },
        settings,
        units,
    };
    // Quantities of several keys, and the floating-point range (derived.rs).
    derived::check(&c, &scene, explicit_times)?;
    Ok(scene)
}

/// `[run] seed, threads`.
fn run(c: &Ctx, r: &RawRun) -> Result<RunSettings, SceneError> {
    let seed = c.int("run.seed", r.seed.unwrap_or(1), 0, MAX_SEED)? as u64;
    let threads = c.int("run.threads", r.threads.unwrap_or(0), 0, MAX_THREADS)? as usize;
    Ok(RunSettings { seed, threads })
}

/// Overrides of `[run]` (the command line's `--seed`, `--threads`) checked by the same rules,
/// under `file_label`; a key that is `None` keeps `settings`' value.
pub fn override_run(
    settings: RunSettings,
    seed: Option<i64>,
    threads: Option<i64>,
    file_label: &str,
) -> Result<RunSettings, SceneError> {
    let c = Ctx {
        file: file_label,
        scale: None,
    };
    let s = run(&c, &RawRun { seed, threads })?;
    Ok(RunSettings {
        seed: if seed.is_some() {
            s.seed
        } else {
            settings.seed
        },
        threads: if threads.is_some() {
            s.threads
        } else {
            settings.threads
        },
    })
}

/// `q` (under `key` of `file_label`) as a value of `kind` in the swimmer units of a scene of
/// physical scale `units`, for values read outside a scene (command-line flags such as
/// `stir pdf --t`); checked like a scene value with a unit.
pub fn quantity_in(
    units: Option<crate::units::Scale>,
    q: &RawQuantity,
    kind: crate::units::Kind,
    file_label: &str,
    key: &str,
) -> Result<f64, SceneError> {
    Ctx {
        file: file_label,
        scale: units,
    }
    .qty(key, q, kind)
}

/// The inverse of [`validate()`]: `scene` as a fully explicit [`RawScene`] (every default
/// written out) that validates back to an equal `Scene`.
pub fn unvalidate(scene: &Scene) -> RawScene {
    RawScene {
        version: Some(i64::from(SCHEMA_VERSION)),
        name: Some(scene.name.clone()),
        swimmer: swimmer::raw(&scene.swimmer, scene.run_law, scene.tumble, scene.units),
        domain: space::raw_domain(&scene.domain),
        suspension: space::raw_suspension(&scene.suspension, scene.swimmer.radius),
        tracers: RawTracers {
            count: Some(scene.tracers as i64),
            motion: Some(scene.motion.name().to_string()),
        },
        effects: effects::raw(&scene.effects),
        measure: measures::raw(&scene.measures),
        run: RawRun {
            seed: Some(scene.settings.seed as i64),
            threads: Some(scene.settings.threads as i64),
        },
    }
}

/// The default MSD output grid: [`DEFAULT_LOG_POINTS`] log-spaced times from `min(1, T)` to
/// `T` (and exactly `T`); `[0]` when `T = 0`.
pub fn default_times(duration: f64) -> Vec<f64> {
    if duration == 0.0 {
        return vec![0.0];
    }
    log_grid(duration.min(1.0), duration, DEFAULT_LOG_POINTS)
}

pub(crate) use crate::grid::log_grid;

/// Error builders bound to one file label, and the scene's physical scale (for values with
/// units; `None` until `[swimmer]` has set it, and in scenes without units).
pub(super) struct Ctx<'a> {
    file: &'a str,
    scale: Option<crate::units::Scale>,
}

impl Ctx<'_> {
    pub(super) fn value(&self, key: &str, value: String, rule: impl Into<String>) -> SceneError {
        SceneError::Value {
            file: self.file.to_string(),
            key: key.to_string(),
            value,
            rule: rule.into(),
        }
    }

    pub(super) fn rule(&self, key: &str, message: impl Into<String>) -> SceneError {
        SceneError::Rule {
            file: self.file.to_string(),
            key: key.to_string(),
            message: message.into(),
        }
    }

    /// A finite number > 0.
    pub(super) fn positive(&self, key: &str, x: f64) -> Result<f64, SceneError> {
        if x.is_finite() && x > 0.0 {
            Ok(x)
        } else {
            Err(self.value(key, Num(x).to_string(), "must be a finite number > 0"))
        }
    }

    /// A finite number ≥ 0.
    pub(super) fn non_negative(&self, key: &str, x: f64) -> Result<f64, SceneError> {
        if x.is_finite() && x >= 0.0 {
            Ok(x)
        } else {
            Err(self.value(key, Num(x).to_string(), "must be a finite number ≥ 0"))
        }
    }

    /// An integer in `[lo, hi]`.
    pub(super) fn int(&self, key: &str, v: i64, lo: i64, hi: i64) -> Result<i64, SceneError> {
        if (lo..=hi).contains(&v) {
            Ok(v)
        } else if hi == i64::MAX {
            Err(self.value(key, v.to_string(), format!("must be an integer ≥ {lo}")))
        } else {
            Err(self.value(
                key,
                v.to_string(),
                format!("must be an integer in [{lo}, {hi}]"),
            ))
        }
    }
}

/// An `x` near `guess` with `f(x) == target` exactly, searching outwards up to 64 ulps;
/// `guess` itself when none is found.
pub(super) fn preimage(guess: f64, target: f64, f: impl Fn(f64) -> f64) -> f64 {
    let (mut up, mut down) = (guess, guess);
    for _ in 0..=64 {
        if f(up) == target {
            return up;
        }
        if f(down) == target {
            return down;
        }
        up = up.next_up();
        down = down.next_down();
    }
    guess
}
