//! Sweeps of the fast estimator: `D/D_bulk` against `λ/L` for several boxes and both box
//! conventions (the paper's collapse figure), or against `λ` in open space (the scaling
//! function `I(a/λ)`).

use serde::Serialize;

use crate::domain::Domain;
use crate::driver::{self, Driver};
use crate::estimate::drr::{
    drr_blocks, estimate_drr_on, first_expectation, BlockTally, DrrConfig, DrrError, DrrResult,
};

/// One CSV row of `stir drr --csv` and `stir scan`. Optional fields are written empty: `box`
/// in open space, a standard error that one sample cannot give.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct DrrRow {
    /// Mean run length λ̄ (length).
    pub lambda: f64,
    /// Box side L (length); empty when unbounded.
    #[serde(rename = "box")]
    pub box_side: Option<f64>,
    /// `unbounded`, `periodic` or `antipodal`.
    pub bc: String,
    /// `fixed` or `exponential`.
    pub run_law: String,
    /// Tumble law label.
    pub tumble: String,
    /// Exclusion radius ε (length).
    pub exclusion: f64,
    /// Correlation lags summed.
    pub chain: u32,
    /// Sampled chains.
    pub samples: u64,
    /// Long-time D (length²/time).
    pub d: f64,
    /// Its standard error.
    pub d_stderr: Option<f64>,
    /// Bulk value.
    pub d_bulk: f64,
    /// D / D_bulk.
    pub ratio: f64,
    /// Its standard error.
    pub ratio_stderr: Option<f64>,
    /// Single-run D₁ / D_bulk.
    pub single_run_ratio: f64,
    /// Its standard error.
    pub single_run_ratio_stderr: Option<f64>,
    /// Wall time (s).
    pub wall_s: f64,
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

impl DrrRow {
    /// The row for one configuration and its result.
    pub fn new(cfg: &DrrConfig, r: &DrrResult) -> DrrRow {
        DrrRow {
            lambda: cfg.model.run_law.mean(),
            box_side: cfg.model.domain.side(),
            bc: cfg.model.domain.boundary().name().to_string(),
            run_law: cfg.model.run_law.name().to_string(),
            tumble: cfg.model.tumble.label(),
            exclusion: cfg.model.exclusion,
            chain: r.chain,
            samples: r.samples,
            d: r.d.value,
            d_stderr: finite(r.d.stderr),
            d_bulk: r.d_bulk,
            ratio: r.ratio.value,
            ratio_stderr: finite(r.ratio.stderr),
            single_run_ratio: r.single_run_ratio.value,
            single_run_ratio_stderr: finite(r.single_run_ratio.stderr),
            wall_s: r.wall_s,
        }
    }
}

pub use crate::scene::Sweep;

/// The configuration of every point of the sweep: `base`'s swimmer, laws, density, exclusion
/// and stopping rule, with its domain and λ replaced, in the order [`run_sweep`] runs them
/// (conventions, then boxes, then `λ/L`).
pub fn sweep_configs(base: &DrrConfig, sweep: &Sweep) -> Vec<DrrConfig> {
    let mut configs = Vec::new();
    match sweep {
        Sweep::Boxes {
            lambda_over_box,
            boxes,
            bcs,
        } => {
            for bc in bcs {
                for &l in boxes {
                    for &x in lambda_over_box {
                        let mut c = base.clone();
                        c.model.domain = Domain::new(*bc, l);
                        c.model = c.model.with_run_length(x * l);
                        configs.push(c);
                    }
                }
            }
        }
        Sweep::Unbounded { lambdas } => {
            for &lam in lambdas {
                let mut c = base.clone();
                c.model.domain = Domain::unbounded();
                c.model = c.model.with_run_length(lam);
                configs.push(c);
            }
        }
    }
    configs
}

/// Run every point of the sweep ([`sweep_configs`]). Each point uses the base seed: points
/// are independent estimates, reproducible one by one.
///
/// # Errors
/// As [`crate::estimate::drr::estimate_drr`].
pub fn run_sweep(base: &DrrConfig, sweep: &Sweep) -> Result<Vec<(DrrConfig, DrrResult)>, DrrError> {
    run_sweep_with(base, sweep, &driver::Silent)
}

/// [`run_sweep`], reporting to `progress` (blocks of every point; its context names the point).
///
/// # Errors
/// As [`crate::estimate::drr::estimate_drr`].
pub fn run_sweep_with(
    base: &DrrConfig,
    sweep: &Sweep,
    progress: &dyn driver::Progress,
) -> Result<Vec<(DrrConfig, DrrResult)>, DrrError> {
    let d = Driver::new(base.exec.threads)?.progress(progress);
    let points = sweep_configs(base, sweep).len() as u64;
    d.expect(points * first_expectation(&base.stop));
    Ok(run_sweep_on(base, sweep, &d))
}

/// Units of each point of a sweep on a driver: the blocks of `base`'s stopping rule, every
/// point's ([`drr_blocks`]); point `p`'s block `b` is unit `p·B + b`.
pub fn point_units(base: &DrrConfig) -> u64 {
    drr_blocks(&base.stop)
}

/// The sweep on `driver` (units as [`point_units`]), point after point.
pub fn run_sweep_on(
    base: &DrrConfig,
    sweep: &Sweep,
    driver: &Driver<BlockTally>,
) -> Vec<(DrrConfig, DrrResult)> {
    let configs = sweep_configs(base, sweep);
    let (n, b) = (configs.len(), point_units(base));
    configs
        .into_iter()
        .enumerate()
        .map(|(i, c)| {
            driver.context(format!("point {}/{n}", i + 1));
            let r = estimate_drr_on(&c, driver, i as u64 * b);
            (c, r)
        })
        .collect()
}
