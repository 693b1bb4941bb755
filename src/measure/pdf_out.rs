//! `[measure.pdf]` outputs: `pdf.csv`, `exceedance.csv`, `tails.csv`, `pdf.svg` and
//! `pdf_rescaled.svg`, from the histograms the engine's run left in its realizations (see
//! [`crate::measure::pdf_stats`]).

use std::path::Path;

use crate::measure::msd::MsdResult;
use crate::measure::pdf_stats::{PdfOptions, PdfResult};
use crate::output::{OutputError, OutputSet};
use crate::scene::Scene;
use crate::tails::TailConfig;

/// Displayed times in `pdf.svg`: the first, the last and evenly between (all are in the CSV).
pub const PLOT_TIMES: usize = 6;

/// The statistics' settings for `scene`: its thresholds, its seed for the bootstrap, and the
/// tail fit's defaults (`crate::tails::TailConfig`).
pub fn pdf_options(scene: &Scene) -> PdfOptions {
    PdfOptions {
        exceed: scene.measures.pdf.as_ref().and_then(|p| p.exceed.clone()),
        tail: TailConfig {
            seed: scene.settings.seed,
            ..TailConfig::default()
        },
        radius: scene.swimmer.radius,
    }
}

/// Write `pdf.csv`, `exceedance.csv`, `tails.csv`, `pdf.svg` and `pdf_rescaled.svg` (the
/// densities as `σ_x p(σ_x u)` against `u = |Δx|/σ_x`, which collapse on the unit Gaussian when
/// the distributions are self-similar) of `result`'s realizations
/// into `out`, and return the statistics (`None`, writing nothing, when the run recorded no
/// histograms).
pub fn stage_pdf_outputs(
    scene: &Scene,
    result: &MsdResult,
    out: &mut OutputSet,
) -> Result<Option<PdfResult>, OutputError> {
    let Some(p) = PdfResult::assemble(&result.per_realization, &pdf_options(scene)) else {
        return Ok(None);
    };
    let io = |what: &'static str, path: &Path| {
        let path = path.display().to_string();
        move |source| OutputError::Io { path, what, source }
    };
    let bytes = crate::output::csv_of(&p.pdf).map_err(io("format pdf.csv", out.dir()))?;
    out.write("pdf.csv", &bytes)?;
    let bytes = crate::output::csv_of(&p.exceed).map_err(io("format exceedance.csv", out.dir()))?;
    out.write("exceedance.csv", &bytes)?;
    let bytes = crate::output::csv_of(&p.tails).map_err(io("format tails.csv", out.dir()))?;
    out.write("tails.csv", &bytes)?;
    let fig = plot(scene, result, &p);
    let svg = crate::output::pdf_svg(&fig).map_err(io("draw pdf.svg", out.dir()))?;
    out.write("pdf.svg", svg.as_bytes())?;
    let svg = crate::output::pdf_svg(&rescaled(fig, &p))
        .map_err(io("draw pdf_rescaled.svg", out.dir()))?;
    out.write("pdf_rescaled.svg", svg.as_bytes())?;
    Ok(Some(p))
}

/// The figure: up to [`PLOT_TIMES`] times with their Gaussians, and `x⁻⁴` through the last
/// plotted time's density at its tail threshold (or, without a fit, at 5σ).
fn plot(scene: &Scene, result: &MsdResult, p: &PdfResult) -> crate::output::PdfPlot {
    let n = p.times.len();
    let mut shown: Vec<usize> = if n <= PLOT_TIMES {
        (0..n).collect()
    } else {
        (0..PLOT_TIMES)
            .map(|i| i * (n - 1) / (PLOT_TIMES - 1))
            .collect()
    };
    shown.dedup();
    let curves: Vec<crate::output::PdfCurve> = shown
        .iter()
        .map(|&m| {
            let t = p.times[m];
            let points = p
                .pdf
                .iter()
                .filter(|r| r.t == t && r.component == "x" && r.lo > 0.0)
                .filter_map(|r| {
                    let (hi, d) = (r.hi?, r.density?);
                    Some(((r.lo * hi).sqrt(), d, r.density_stderr.unwrap_or(0.0)))
                })
                .filter(|p| p.1 > 0.0)
                .collect();
            crate::output::PdfCurve {
                label: format!("t = {}", crate::numfmt::sig(t, 4)),
                points,
                sigma: p.sigma_x[m],
            }
        })
        .collect();
    let anchor = shown.last().and_then(|&m| {
        let x = p.fits[m]
            .as_ref()
            .map(|f| f.x_min)
            .unwrap_or(5.0 * p.sigma_x[m]);
        let c = curves.last()?;
        c.points
            .iter()
            .filter(|q| q.0 >= x)
            .map(|q| (q.0, q.1))
            .next()
    });
    let unit = scene.swimmer.radius == 1.0 && scene.swimmer.speed == 1.0;
    let m = &result.meta;
    crate::output::PdfPlot {
        title: format!("Density of |Δx| (axes pooled): {}", m.name),
        x_label: format!("|Δx| ({})", if unit { "length, a" } else { "length" }),
        y_label: format!("density of |Δx| ({})", if unit { "1/a" } else { "1/length" }),
        curves,
        power_anchor: anchor,
        caption: vec![
            format!(
                "Event engine: {} box L = {}, {} swimmers, {} tracers, {} realizations; errors between realizations.",
                m.boundary.name(),
                m.side,
                m.swimmers,
                m.tracers,
                p.realizations
            ),
            "Log bins, 10 per decade, on histogram edges (quantum 10⁻¹² a, relative width ≤ 0.78%).".to_string(),
        ]
        .into_iter()
        .chain((shown.len() < n).then(|| format!("{} of {n} times shown; all in pdf.csv.", shown.len())))
        .collect(),
    }
}

/// `fig` in the rescaled variables `u = x/σ_x(t)`, `σ_x p`: one unit Gaussian (drawn with the
/// first curve), and the `u⁻⁴` line through the last curve's anchor.
fn rescaled(mut fig: crate::output::PdfPlot, p: &PdfResult) -> crate::output::PdfPlot {
    let sigmas: Vec<f64> = fig.curves.iter().map(|c| c.sigma).collect();
    fig.curves.retain(|c| c.sigma > 0.0);
    for (i, c) in fig.curves.iter_mut().enumerate() {
        let s = c.sigma;
        for q in c.points.iter_mut() {
            *q = (q.0 / s, q.1 * s, q.2 * s);
        }
        c.sigma = if i == 0 { 1.0 } else { 0.0 };
    }
    let last = sigmas.iter().rev().find(|&&s| s > 0.0).copied();
    fig.power_anchor = match (fig.power_anchor, last) {
        (Some((x, y)), Some(s)) => Some((x / s, y * s)),
        _ => None,
    };
    fig.title = fig
        .title
        .replace("Density of |Δx|", "Rescaled densities σ_x p(|Δx|)");
    fig.x_label = "u = |Δx| / σ_x(t)".to_string();
    fig.y_label = "σ_x p(σ_x u)".to_string();
    fig.caption.push(format!(
        "σ_x(t) = ⟨Δx²⟩^½ from the MSD sums; the tail fits of all {} times are in tails.csv.",
        p.times.len()
    ));
    fig
}
