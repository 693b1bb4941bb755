//! What the engine measures at output times: observers fed by the time loops, the
//! per-realization sums they leave, which serialize and merge exactly, and the outputs each
//! observer stages.
//!
//! - [`observer`]: the [`Observer`] and [`ObserverSpec`] interfaces, the [`ObserverSet`] of a
//!   run, the [`Snapshot`] the loops show observers, and [`RealizationSums`], one
//!   realization's sums of every observer (by name) and its work counters.
//! - [`msd`]: the MSD observer (total, per axis, per effect and the cross terms between
//!   effects), MSD(t) with standard errors, the long-time diffusivity, and their files
//!   ([`msd_out`]).
//! - [`pdf`]: the displacement-histogram observer (`[measure.pdf]`), [`pdf_stats`] its
//!   densities, exceedances and tail statistics with errors between realizations, and their
//!   files ([`pdf_out`]).
//! - [`drr_out`], [`split_out`]: what the estimators' measures (`[measure.drr]`,
//!   `[measure.scan]`, `[measure.split]`) print and write.
//!
//! Observers keep sums, not means: a realization's sums are a function of its index and the
//! scene alone, so runs split over realization ranges and merged give the same result as one
//! run, bit for bit ([`msd::MsdResult::assemble`] reduces them in index order).
//!
//! [`Observer`]: observer::Observer
//! [`ObserverSpec`]: observer::ObserverSpec
//! [`ObserverSet`]: observer::ObserverSet
//! [`Snapshot`]: observer::Snapshot
//! [`RealizationSums`]: observer::RealizationSums

pub mod drr_out;
pub mod msd;
mod msd_csv;
pub mod msd_out;
mod msd_units;
pub mod observer;
pub mod pdf;
pub mod pdf_out;
pub mod pdf_stats;
pub mod split_out;

use std::path::Path;

pub use observer::{
    Counters, Observer, ObserverSet, ObserverSpec, ObserverSums, RealizationSums, Recording,
    Snapshot, Sums,
};
pub use pdf_out::pdf_options;

use crate::output::{OutputError, OutputSet};
use crate::scene::{MsdMeasure, Scene};

/// The output times of `[measure.msd]`: its finite, non-negative times, ascending, each once.
pub fn output_times(msd: &MsdMeasure) -> Vec<f64> {
    let mut times: Vec<f64> = msd
        .times
        .iter()
        .copied()
        .filter(|t| t.is_finite() && *t >= 0.0)
        .collect();
    times.sort_by(f64::total_cmp);
    times.dedup();
    times
}

/// Stage the outputs of the run `result` of `scene` into `out`: `scene.toml` (the resolved
/// scene with the seed and thread count used and the stir version), then every observer's
/// files ([`ObserverSet::from_scene`]). Returns the observers' summaries, in order.
pub fn stage_outputs(
    scene: &Scene,
    result: &msd::MsdResult,
    out: &mut OutputSet,
) -> Result<Vec<String>, OutputError> {
    stage_outputs_with(scene, &ObserverSet::from_scene(scene), result, out)
}

/// [`stage_outputs`] with the observers `observers`.
pub fn stage_outputs_with(
    scene: &Scene,
    observers: &ObserverSet,
    result: &msd::MsdResult,
    out: &mut OutputSet,
) -> Result<Vec<String>, OutputError> {
    let mut resolved = scene.clone();
    resolved.settings.seed = result.meta.seed;
    resolved.settings.threads = result.meta.threads;
    let toml = crate::scene::to_toml(&resolved, env!("CARGO_PKG_VERSION"));
    out.write("scene.toml", toml.as_bytes())?;
    observers.stage(scene, result, out)
}

/// Write the outputs of [`stage_outputs`] into `out_dir` as one set (see [`OutputSet`]), with
/// a manifest.
pub fn write_outputs(
    scene: &Scene,
    result: &msd::MsdResult,
    out_dir: &Path,
) -> Result<(), OutputError> {
    let mut set = OutputSet::open(out_dir)?;
    stage_outputs(scene, result, &mut set)?;
    set.commit(&crate::output::manifest(
        &scene.name,
        result.meta.seed,
        &crate::scene::to_toml(scene, env!("CARGO_PKG_VERSION")),
    ))
}
