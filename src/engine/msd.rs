//! Statistics of the event engine: per-realization sums, MSD(t) with standard errors, the
//! long-time diffusivity `D` by a slope fit with a jackknife error, and the output files.
//!
//! # Why realizations, not tracers
//! Tracers in one box are stirred by the same swimmers, so their displacements are correlated.
//! The unit of independent sampling is therefore the realization (box): every standard error
//! here comes from the spread between realizations. A realization contributes its tracer sums
//! `Σ_i |Δ_i(t)|²` (and per axis) at each output time; these are kept ([`RealizationSums`]) and
//! also tallied ([`MsdTally`], `n, Σx, Σx²` of each realization's tracer mean), so runs can be
//! split, checkpointed and merged by adding sums.
//!
//! # The fit
//! `D` is the slope of an ordinary least-squares line `MSD(t) = c + 6 D t` through the mean
//! curve, over the scene's `fit = [t_min, t_max]`, or by default over the last half of the run,
//! `t ∈ [t_last/2, t_last]` (`t_last` the last output time; the phase where the MSD is linear
//! once `t_last` is many run times). Its standard error is the jackknife over realizations
//! (leave one box out, refit). With a single realization no error can be estimated: the error
//! fields are then left empty (never NaN or inf) and a warning says why.

use std::io;
use std::path::Path;

use crate::domain::Boundary;
use crate::stats::{fit_line, jackknife, Tally};

/// Event and work counters of one or more realizations (all counts).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Run ends processed.
    pub events: u64,
    /// Tracer–run far-field evaluations: one per (run, tracer) when the run ends (the same
    /// evaluation decides its exclusion), plus one per (run in progress, tracer it is not
    /// excluded from) at each output time.
    pub pair_evaluations: u64,
    /// (run, tracer) pairs excluded because the run passes within `ε` of the tracer: counted
    /// when the run ends, or at the last output time for the runs still in progress.
    pub excluded_passes: u64,
    /// Thermal increments drawn (one per tracer per output interval, three axes each).
    pub thermal_increments: u64,
    /// Runs in progress evaluated at output times (one per swimmer per output time, once the
    /// run has started).
    pub splits: u64,
}

impl Counters {
    /// Add another set of counters (exact).
    pub fn merge(&mut self, o: &Counters) {
        self.events += o.events;
        self.pair_evaluations += o.pair_evaluations;
        self.excluded_passes += o.excluded_passes;
        self.thermal_increments += o.thermal_increments;
        self.splits += o.splits;
    }
}

/// What one realization (box) contributes: tracer sums at every output time and its counters.
#[derive(Debug, Clone, PartialEq)]
pub struct RealizationSums {
    /// Per output time: `[Σ_i |Δ_i|², Σ_i Δx², Σ_i Δy², Σ_i Δz²]` over the box's tracers
    /// (length²), `Δ_i` the unwrapped displacement since `t = 0`.
    pub sq: Vec<[f64; 4]>,
    /// Tracers in the box.
    pub tracers: u64,
    /// Work done.
    pub counters: Counters,
}

impl RealizationSums {
    /// The box's tracer-mean `[MSD, MSD_x, MSD_y, MSD_z]` at output index `m` (0 if no tracers).
    pub fn mean(&self, m: usize) -> [f64; 4] {
        if self.tracers == 0 {
            return [0.0; 4];
        }
        let t = self.tracers as f64;
        self.sq[m].map(|v| v / t)
    }
}

/// Mergeable tallies over realizations: at each output time, `n, Σx, Σx²` of the box means of
/// `[MSD, MSD_x, MSD_y, MSD_z]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MsdTally {
    /// One `[Tally; 4]` per output time.
    pub per_time: Vec<[Tally; 4]>,
    /// Total tracer samples per output time (`Σ_r T_r`).
    pub samples: u64,
}

impl MsdTally {
    /// Empty tally for `m` output times.
    pub fn new(m: usize) -> Self {
        MsdTally {
            per_time: vec![[Tally::default(); 4]; m],
            samples: 0,
        }
    }

    /// Add one realization.
    pub fn push(&mut self, r: &RealizationSums) {
        for (m, slot) in self.per_time.iter_mut().enumerate() {
            let v = r.mean(m);
            for c in 0..4 {
                slot[c].push(v[c]);
            }
        }
        self.samples += r.tracers;
    }

    /// Merge another tally over the same output times (exact).
    pub fn merge(&mut self, o: &MsdTally) {
        for (a, b) in self.per_time.iter_mut().zip(&o.per_time) {
            for c in 0..4 {
                a[c].merge(&b[c]);
            }
        }
        self.samples += o.samples;
    }
}

/// One row of `msd.csv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MsdPoint {
    /// Output time (time).
    pub t: f64,
    /// Mean squared displacement `⟨|Δ|²⟩` (length²).
    pub msd: f64,
    /// Its standard error from the spread between realizations; `None` with one realization.
    pub msd_stderr: Option<f64>,
    /// `⟨Δx²⟩`, `⟨Δy²⟩`, `⟨Δz²⟩` (length²).
    pub msd_x: f64,
    /// See `msd_x`.
    pub msd_y: f64,
    /// See `msd_x`.
    pub msd_z: f64,
    /// Tracer samples averaged (tracers × realizations).
    pub samples: u64,
}

/// The long-time slope fit `MSD = c + 6 D t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiffusivityFit {
    /// Long-time diffusivity `D` (length²/time), including thermal noise when it is on.
    pub d: f64,
    /// Jackknife standard error of `D` over realizations; `None` with one realization.
    pub d_stderr: Option<f64>,
    /// Intercept `c` (length²).
    pub intercept: f64,
    /// First and last output time used (time).
    pub t_min: f64,
    /// See `t_min`.
    pub t_max: f64,
    /// Output times in the window.
    pub points: usize,
}

/// Everything one `[measure.msd]` run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct MsdResult {
    /// What was run: scene name, seed, box, counts, output times, fit window, `D_bulk` and the
    /// wall time.
    pub meta: ResultMeta,
    /// Realizations `R`.
    pub realizations: u64,
    /// MSD(t) at every output time.
    pub points: Vec<MsdPoint>,
    /// Mergeable tallies behind `points`.
    pub tally: MsdTally,
    /// Each realization's sums, in realization order (for the jackknife and for merging).
    pub per_realization: Vec<RealizationSums>,
    /// Long-time fit; `None` when the window holds fewer than two output times or there are
    /// no tracers.
    pub fit: Option<DiffusivityFit>,
    /// Work counters summed over realizations.
    pub counters: Counters,
    /// Things the user should know (e.g. why an error bar is missing).
    pub warnings: Vec<String>,
}

/// What an [`MsdResult`] was computed for (the inputs of [`MsdResult::assemble`] that are not
/// statistics).
#[derive(Debug, Clone, PartialEq)]
pub struct ResultMeta {
    /// Scene name.
    pub name: String,
    /// Seed used.
    pub seed: u64,
    /// Worker threads requested (0 = all cores).
    pub threads: usize,
    /// Box convention.
    pub boundary: Boundary,
    /// Box side `L` (length).
    pub side: f64,
    /// Swimmers per box `N`.
    pub swimmers: u64,
    /// Tracers per box `T`.
    pub tracers: u64,
    /// Output times (time).
    pub times: Vec<f64>,
    /// Fit window from the scene, `[t_min, t_max]` (time); `None` for the default.
    pub fit_window: Option<(f64, f64)>,
    /// `D_bulk = (4π/3)(κ/V)² n V` with `n = N/L³` (length²/time).
    pub d_bulk: f64,
    /// Wall-clock time of the simulation (s).
    pub wall_s: f64,
}

impl MsdResult {
    /// Build the statistics from the realizations, in index order (so the result does not
    /// depend on how they were scheduled).
    pub fn assemble(meta: ResultMeta, per_realization: Vec<RealizationSums>) -> MsdResult {
        let m_times = meta.times.len();
        let mut tally = MsdTally::new(m_times);
        let mut counters = Counters::default();
        for r in &per_realization {
            tally.push(r);
            counters.merge(&r.counters);
        }
        let r_count = per_realization.len() as u64;
        let mut warnings = Vec::new();
        if r_count < 2 {
            warnings.push(
                "only one realization: standard errors need at least two and are left empty"
                    .to_string(),
            );
        }
        let points: Vec<MsdPoint> = meta
            .times
            .iter()
            .enumerate()
            .map(|(m, &t)| {
                let tl = &tally.per_time[m];
                let se = tl[0].stderr();
                MsdPoint {
                    t,
                    msd: tl[0].mean(),
                    msd_stderr: se.is_finite().then_some(se),
                    msd_x: tl[1].mean(),
                    msd_y: tl[2].mean(),
                    msd_z: tl[3].mean(),
                    samples: tally.samples,
                }
            })
            .collect();

        let t_last = meta.times.last().copied().unwrap_or(0.0);
        let (w_lo, w_hi) = meta.fit_window.unwrap_or((0.5 * t_last, t_last));
        let idx: Vec<usize> = (0..m_times)
            .filter(|&m| meta.times[m] >= w_lo && meta.times[m] <= w_hi)
            .collect();
        let xs: Vec<f64> = idx.iter().map(|&m| meta.times[m]).collect();
        let fit = if meta.tracers == 0 || r_count == 0 {
            warnings.push("no tracers: D is not estimated".to_string());
            None
        } else {
            let curve = |skip: Option<usize>| -> Vec<f64> {
                idx.iter()
                    .map(|&m| {
                        let tl = &tally.per_time[m][0];
                        match skip {
                            None => tl.mean(),
                            Some(r) => (tl.sum - per_realization[r].mean(m)[0]) / (tl.n - 1) as f64,
                        }
                    })
                    .collect()
            };
            match fit_line(&xs, &curve(None)) {
                None => {
                    warnings.push(format!(
                        "fit window [{w_lo}, {w_hi}] holds {} output time(s); D needs at least two",
                        xs.len()
                    ));
                    None
                }
                Some((c0, c1)) => {
                    let d = c1 / 6.0;
                    let d_stderr = if r_count >= 2 {
                        let loo: Vec<f64> = (0..per_realization.len())
                            .map(|r| fit_line(&xs, &curve(Some(r))).map_or(d, |f| f.1 / 6.0))
                            .collect();
                        let se = jackknife(d, &loo).stderr;
                        se.is_finite().then_some(se)
                    } else {
                        None
                    };
                    Some(DiffusivityFit {
                        d,
                        d_stderr,
                        intercept: c0,
                        t_min: xs[0],
                        t_max: xs[xs.len() - 1],
                        points: xs.len(),
                    })
                }
            }
        };
        MsdResult {
            meta,
            realizations: r_count,
            points,
            tally,
            per_realization,
            fit,
            counters,
            warnings,
        }
    }

    /// `D / D_bulk`, when both are available (`D_bulk > 0`).
    pub fn ratio(&self) -> Option<f64> {
        match &self.fit {
            Some(f) if self.meta.d_bulk > 0.0 => Some(f.d / self.meta.d_bulk),
            _ => None,
        }
    }

    /// Standard error of `D / D_bulk`, when available.
    pub fn ratio_stderr(&self) -> Option<f64> {
        match &self.fit {
            Some(f) if self.meta.d_bulk > 0.0 => f.d_stderr.map(|s| s / self.meta.d_bulk),
            _ => None,
        }
    }

    /// Far-field pair evaluations per second of wall time (0 when nothing was timed).
    pub fn throughput(&self) -> f64 {
        if self.meta.wall_s > 0.0 {
            self.counters.pair_evaluations as f64 / self.meta.wall_s
        } else {
            0.0
        }
    }

    /// A readable summary: D ± σ, the ratio to bulk, the fit window, counters, wall time and
    /// throughput, then any warnings.
    pub fn summary_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let pm = |v: f64, e: Option<f64>| match e {
            Some(e) => format!("{v:.6e} ± {e:.2e}"),
            None => format!("{v:.6e} (no error bar)"),
        };
        let _ = writeln!(
            s,
            "stir run: {} — {} box L = {}, {} swimmers, {} tracers, {} realizations (seed {})",
            self.meta.name,
            self.meta.boundary.name(),
            self.meta.side,
            self.meta.swimmers,
            self.meta.tracers,
            self.realizations,
            self.meta.seed
        );
        match &self.fit {
            Some(f) => {
                let _ = writeln!(s, "  D         = {}", pm(f.d, f.d_stderr));
                let _ = writeln!(
                    s,
                    "  fit       : MSD = c + 6 D t over t ∈ [{}, {}] ({} output times)",
                    f.t_min, f.t_max, f.points
                );
            }
            None => {
                let _ = writeln!(s, "  D         : not estimated");
            }
        }
        let _ = writeln!(s, "  D_bulk    = {:.6e}", self.meta.d_bulk);
        match self.ratio() {
            Some(r) => {
                let _ = writeln!(s, "  D/D_bulk  = {}", pm(r, self.ratio_stderr()));
            }
            None => {
                let _ = writeln!(s, "  D/D_bulk  : not available");
            }
        }
        let c = &self.counters;
        let _ = writeln!(
            s,
            "  events {}, pair evaluations {}, excluded passes {}, thermal increments {}, splits {}",
            c.events, c.pair_evaluations, c.excluded_passes, c.thermal_increments, c.splits
        );
        let _ = writeln!(
            s,
            "  wall {:.3} s, {:.3e} pair evaluations/s",
            self.meta.wall_s,
            self.throughput()
        );
        for w in &self.warnings {
            let _ = writeln!(s, "  warning: {w}");
        }
        s
    }

    /// `msd.csv` as bytes: `t, msd, msd_stderr, msd_x, msd_y, msd_z, samples`. Cells that have
    /// no value (an error bar from one realization, any value with no samples) are empty.
    pub fn msd_csv(&self) -> io::Result<Vec<u8>> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record([
            "t",
            "msd",
            "msd_stderr",
            "msd_x",
            "msd_y",
            "msd_z",
            "samples",
        ])?;
        for p in &self.points {
            let has = p.samples > 0;
            let v = |x: f64| if has { num(x) } else { String::new() };
            w.write_record([
                num(p.t),
                v(p.msd),
                if has {
                    opt(p.msd_stderr)
                } else {
                    String::new()
                },
                v(p.msd_x),
                v(p.msd_y),
                v(p.msd_z),
                p.samples.to_string(),
            ])?;
        }
        w.into_inner().map_err(|e| e.into_error())
    }

    /// `summary.csv` as bytes (header and one row; see the module docs of `engine`).
    pub fn summary_csv(&self) -> io::Result<Vec<u8>> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record([
            "d",
            "d_stderr",
            "d_bulk",
            "ratio",
            "ratio_stderr",
            "fit_t_min",
            "fit_t_max",
            "realizations",
            "tracers",
            "swimmers",
            "events",
            "pair_evaluations",
            "excluded_passes",
            "thermal_increments",
            "wall_s",
            "splits",
        ])?;
        let f = self.fit.as_ref();
        let c = &self.counters;
        w.write_record([
            opt(f.map(|f| f.d)),
            opt(f.and_then(|f| f.d_stderr)),
            num(self.meta.d_bulk),
            opt(self.ratio()),
            opt(self.ratio_stderr()),
            opt(f.map(|f| f.t_min)),
            opt(f.map(|f| f.t_max)),
            self.realizations.to_string(),
            self.meta.tracers.to_string(),
            self.meta.swimmers.to_string(),
            c.events.to_string(),
            c.pair_evaluations.to_string(),
            c.excluded_passes.to_string(),
            c.thermal_increments.to_string(),
            num(self.meta.wall_s),
            c.splits.to_string(),
        ])?;
        w.into_inner().map_err(|e| e.into_error())
    }

    /// The plotted series: `(t, msd, stderr)` at the output times where both are positive
    /// (log–log axes).
    pub fn plot_series(&self) -> Vec<(f64, f64, f64)> {
        self.points
            .iter()
            .filter(|p| p.t > 0.0 && p.msd > 0.0 && p.samples > 0)
            .map(|p| (p.t, p.msd, p.msd_stderr.unwrap_or(0.0)))
            .collect()
    }
}

/// A finite number in shortest round-trip form; non-finite values (which the engine never
/// produces) become an empty cell rather than `NaN`/`inf`.
fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        String::new()
    }
}

fn opt(x: Option<f64>) -> String {
    x.map_or(String::new(), num)
}

/// Write a file only if the directory exists (helper for error context).
pub(crate) fn ensure_dir(dir: &Path) -> io::Result<()> {
    std::fs::create_dir_all(dir)
}
