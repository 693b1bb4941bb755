//! `[measure.split]`: the entrainment–reorientation split's sweep over β and λ, with the
//! stopping rule and chain of `[measure.drr]`.

use super::measures::drr;
use super::Ctx;
use crate::scene::error::{Num, SceneError};
use crate::scene::raw::{RawDrr, RawSplit};
use crate::scene::{Effects, SplitMeasure};
use crate::swimmer::RunLaw;
use crate::units::Kind;

/// `[measure.split]` (it needs `effects.near_field` and open space).
pub(super) fn split(
    c: &Ctx,
    m: RawSplit,
    effects: &Effects,
    side: Option<f64>,
    beta: f64,
    run_law: RunLaw,
) -> Result<SplitMeasure, SceneError> {
    if effects.near_field.is_none() {
        return Err(c.rule(
            "measure.split",
            "needs effects.near_field (add `near_field = {}` under [effects])",
        ));
    }
    if side.is_some() {
        return Err(c.rule(
            "measure.split",
            "the split is defined in open space (remove [domain] or use bc = \"unbounded\")",
        ));
    }
    if matches!(run_law, RunLaw::Infinite) {
        return Err(c.rule(
            "measure.split",
            "needs finite runs (swimmer.run.law = \"fixed\" or \"exponential\")",
        ));
    }
    // The stopping rule and the chain are `[measure.drr]`'s keys, checked by its rules.
    let raw_drr = RawDrr {
        samples: m.samples,
        rel_error: m.rel_error,
        max_samples: m.max_samples,
        chain: m.chain,
    };
    let with_far = Effects {
        far_field: Some(crate::scene::FarField { exclusion: 0.0 }),
        ..*effects
    };
    let d = drr(c, Some(raw_drr), &with_far)
        .map_err(|e| {
            e.rename_key(|k| {
                k.strip_prefix("measure.drr")
                    .map(|r| format!("measure.split{r}"))
            })
        })?
        .expect("a [measure.drr] table was given");
    let betas = m.betas.unwrap_or_else(|| vec![beta]);
    if betas.is_empty() {
        return Err(c.value(
            "measure.split.betas",
            "[]".into(),
            "must list at least one β",
        ));
    }
    for &b in &betas {
        if !(b.is_finite() && b.abs() <= super::MAX_ABS_BETA) {
            return Err(c.value(
                "measure.split.betas",
                Num(b).to_string(),
                format!(
                    "must be finite numbers with |beta| ≤ {}",
                    Num(super::MAX_ABS_BETA)
                ),
            ));
        }
    }
    let lambdas = match m.lambdas {
        Some(l) => c.grid("measure.split.lambdas", l, Some(Kind::Length))?,
        None => vec![run_law.mean()],
    };
    Ok(SplitMeasure {
        betas,
        lambdas,
        stop: d.stop,
        chain: d.chain,
    })
}
