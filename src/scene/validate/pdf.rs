//! `[measure.pdf]`: the displacement histograms taken on the `[measure.msd]` run.

use super::{Ctx, MAX_GRID_POINTS};
use crate::scene::error::{Num, SceneError};
use crate::scene::raw::RawPdf;
use crate::scene::{MsdMeasure, PdfMeasure};
use crate::units::Kind;

/// `[measure.pdf]` (it observes the `[measure.msd]` run: its times must be output times of
/// that run; thresholds are lengths in `[PDF_X_MIN·a, PDF_X_MAX·a]`, `a` the swimmer radius).
pub(super) fn pdf(
    c: &Ctx,
    m: RawPdf,
    msd: Option<&MsdMeasure>,
    radius: f64,
) -> Result<PdfMeasure, SceneError> {
    let Some(msd) = msd else {
        return Err(c.rule(
            "measure.pdf",
            "needs [measure.msd]: the histograms are recorded on the event engine's run",
        ));
    };
    let Some(t) = m.times else {
        return Err(c.rule(
            "measure.pdf.times",
            "missing required key (output times, each one of measure.msd.times)",
        ));
    };
    let key = "measure.pdf.times";
    let wanted = c
        .times(t, msd.duration)
        .map_err(|e| e.rename_key(|k| (k == "measure.msd.times").then(|| key.to_string())))?;
    // Matched, not merged into the engine's output times: adding times would change the MSD
    // run's rows and its default fit, so the pdf only picks times the MSD run already has.
    let mut times = Vec::with_capacity(wanted.len());
    for w in wanted {
        let hit = msd
            .times
            .iter()
            .find(|&&t| (t - w).abs() <= 1e-9 * t.abs().max(w.abs()));
        match hit {
            Some(&t) => times.push(t),
            None => {
                return Err(c.value(
                    key,
                    format!("[..., {}, ...]", Num(w)),
                    "every time must be one of measure.msd.times (the histograms are taken at the \
                     engine's output times; add it there)",
                ))
            }
        }
    }
    times.dedup();
    let exceed = match m.exceed {
        None => None,
        Some(raw) => {
            let (lo, hi) = (PDF_X_MIN * radius, PDF_X_MAX * radius);
            if raw.is_empty() || raw.len() > MAX_GRID_POINTS as usize {
                return Err(c.value(
                    "measure.pdf.exceed",
                    format!("[... {} values]", raw.len()),
                    format!("must list 1 to {MAX_GRID_POINTS} thresholds"),
                ));
            }
            let mut v = c.qty_list("measure.pdf.exceed", &raw, Kind::Length)?;
            if let Some(bad) =
                (0..v.len()).find(|&i| !(v[i].is_finite() && v[i] >= lo && v[i] <= hi))
            {
                return Err(c.value(
                    "measure.pdf.exceed",
                    raw[bad].to_string(),
                    format!(
                        "every threshold must be a length in [1e-9·radius, 1e6·radius] = [{}, {}]",
                        Num(lo),
                        Num(hi)
                    ),
                ));
            }
            v.sort_by(f64::total_cmp);
            v.dedup();
            Some(v)
        }
    };
    Ok(PdfMeasure { times, exceed })
}

/// Smallest `measure.pdf.exceed` threshold, in swimmer radii (the histograms' stated range).
pub const PDF_X_MIN: f64 = 1e-9;
/// Largest `measure.pdf.exceed` threshold, in swimmer radii.
pub const PDF_X_MAX: f64 = 1e6;
