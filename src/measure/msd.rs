//! The MSD observer and its statistics: per-realization sums, MSD(t) with standard errors, the
//! long-time diffusivity `D` by a slope fit with a jackknife error, per effect and in total.
//!
//! # Why realizations, not tracers
//! Tracers in one box are stirred by the same swimmers, so their displacements are correlated.
//! The unit of independent sampling is therefore the realization (box): every standard error
//! here comes from the spread between realizations. A realization contributes its tracer sums
//! `Σ_i |Δ_i(t)|²` (and per axis) at each output time, and with two or more effects the sums
//! `Σ_i u_e·u_f` of every pair of effect channels `e ≤ f`, so that
//! `MSD = Σ_e MSD_e + 2 Σ_{e<f} C_ef` splits the total into effects and their cross terms.
//!
//! # The fit
//! `D` is the slope of an ordinary least-squares line `MSD(t) = c + 6 D t` through the mean
//! curve, over the scene's `fit = [t_min, t_max]`, or by default over the last half of the run,
//! `t ∈ [t_last/2, t_last]` (`t_last` the last output time; the phase where the MSD is linear
//! once `t_last` is many run times). Its standard error is the jackknife over realizations
//! (leave one box out, refit). With a single realization no error can be estimated: the error
//! fields are then left empty (never NaN or inf) and a warning says why.

use serde::{Deserialize, Serialize};

use super::observer::{
    Counters, Observer, ObserverSpec, ObserverSums, RealizationSums, Snapshot, Sums,
};
use crate::domain::Boundary;
use crate::stats::{fit_line, jackknife, Tally};

/// The MSD observer of `[measure.msd]`, over `times` output times: its outputs are `msd.csv`,
/// `summary.csv` and `msd.svg` ([`super::msd_out`]).
#[derive(Debug, Clone, Copy)]
pub struct MsdSpec {
    /// Output times.
    pub times: usize,
}

impl ObserverSpec for MsdSpec {
    fn name(&self) -> &'static str {
        MsdSums::NAME
    }

    fn start(&self, channels: &[&'static str]) -> Box<dyn Observer> {
        Box::new(MsdObserver::new(self.times, channels))
    }

    fn stage(
        &self,
        scene: &crate::scene::Scene,
        result: &MsdResult,
        out: &mut crate::output::OutputSet,
    ) -> Result<Option<String>, crate::output::OutputError> {
        super::msd_out::stage(scene, result, out)?;
        Ok(Some(match scene.units {
            None => result.summary_text(),
            Some(u) => format!(
                "{}\n{}\n",
                result.summary_text().trim_end(),
                u.msd_summary(result)
            ),
        }))
    }
}

/// The MSD observer's sums for one realization.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MsdSums {
    /// Per output time: `[Σ_i |Δ_i|², Σ_i Δx², Σ_i Δy², Σ_i Δz²]` over the box's tracers
    /// (length²), `Δ_i` the unwrapped displacement since `t = 0`.
    pub sq: Vec<[f64; 4]>,
    /// The effect channels (empty with a single effect).
    pub channels: Vec<String>,
    /// Per output time, with channels: `Σ_i u_e·u_f` for `e ≤ f` in the order `(0,0), (0,1), …,
    /// (0,E−1), (1,1), …` (length²).
    pub cross: Vec<Vec<f64>>,
}

impl Sums for MsdSums {
    const NAME: &'static str = "msd";
}

impl MsdSums {
    /// The box's tracer-mean `[MSD, MSD_x, MSD_y, MSD_z]` at output index `m` over `tracers`
    /// tracers (0 if none).
    pub fn mean(&self, m: usize, tracers: u64) -> [f64; 4] {
        if tracers == 0 {
            return [0.0; 4];
        }
        let t = tracers as f64;
        self.sq[m].map(|v| v / t)
    }

    /// The box's tracer mean of `u_e·u_f` at output index `m` over `tracers` tracers (0
    /// without tracers or channels).
    pub fn cross_mean(&self, m: usize, e: usize, f: usize, tracers: u64) -> f64 {
        let n = self.channels.len();
        match self.cross.get(m) {
            Some(c) if tracers > 0 && e < n && f < n => c[pair_index(e, f, n)] / tracers as f64,
            _ => 0.0,
        }
    }
}

/// The index of the channel pair `(e, f)`, `e ≤ f`, among `n` channels.
pub fn pair_index(e: usize, f: usize, n: usize) -> usize {
    let (e, f) = if e <= f { (e, f) } else { (f, e) };
    e * n - e * (e + 1) / 2 + f
}

/// The MSD observer of one realization.
pub struct MsdObserver {
    sums: MsdSums,
}

impl MsdObserver {
    /// An observer for `times` output times and the effect channels `channels`.
    pub fn new(times: usize, channels: &[&'static str]) -> MsdObserver {
        let channels: Vec<String> = if channels.len() > 1 {
            channels.iter().map(|c| c.to_string()).collect()
        } else {
            Vec::new()
        };
        MsdObserver {
            sums: MsdSums {
                sq: Vec::with_capacity(times),
                channels,
                cross: Vec::new(),
            },
        }
    }
}

impl Observer for MsdObserver {
    fn observe(&mut self, snap: &Snapshot) {
        let [vx, vy, vz] = snap.total;
        let nt = vx.len();
        let mut acc = [0.0f64; 4];
        for i in 0..nt {
            let (a, b, c) = (vx[i] * vx[i], vy[i] * vy[i], vz[i] * vz[i]);
            acc[0] += a + b + c;
            acc[1] += a;
            acc[2] += b;
            acc[3] += c;
        }
        self.sums.sq.push(acc);
        let n = snap.channels.len();
        if n > 1 {
            let mut cross = vec![0.0; n * (n + 1) / 2];
            for e in 0..n {
                for f in e..n {
                    let (a, b) = (snap.channels[e].1, snap.channels[f].1);
                    let mut s = 0.0;
                    for i in 0..nt {
                        s += a[0][i] * b[0][i] + a[1][i] * b[1][i] + a[2][i] * b[2][i];
                    }
                    cross[pair_index(e, f, n)] = s;
                }
            }
            self.sums.cross.push(cross);
        }
    }

    fn finish(self: Box<Self>) -> ObserverSums {
        self.sums.into_stored()
    }
}

/// One realization's MSD sums with its tracer count, decoded once for the statistics.
pub struct BoxSums {
    /// The sums.
    pub sums: MsdSums,
    /// Tracers in the box.
    pub tracers: u64,
}

impl BoxSums {
    /// The MSD sums of every realization of `per`, in order (empty sums for a realization
    /// without them).
    pub fn of(per: &[RealizationSums]) -> Vec<BoxSums> {
        per.iter()
            .map(|r| BoxSums {
                sums: r
                    .get::<MsdSums>()
                    .map(|s| s.into_owned())
                    .unwrap_or_default(),
                tracers: r.tracers,
            })
            .collect()
    }

    /// See [`MsdSums::mean`].
    pub fn mean(&self, m: usize) -> [f64; 4] {
        self.sums.mean(m, self.tracers)
    }

    /// See [`MsdSums::cross_mean`].
    pub fn cross_mean(&self, m: usize, e: usize, f: usize) -> f64 {
        self.sums.cross_mean(m, e, f, self.tracers)
    }
}

/// One row of `msd.csv`.
#[derive(Debug, Clone, PartialEq)]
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
    /// With two or more effects: `⟨u_e·u_f⟩` for `e ≤ f` ([`pair_index`] order) and the
    /// standard errors (length²).
    pub cross: Vec<(f64, Option<f64>)>,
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
    /// Realizations read from a journal (`--resume`), not run in [`ResultMeta::wall_s`].
    pub resumed: u64,
    /// The pair evaluations of those realizations (work not done in [`ResultMeta::wall_s`]).
    pub resumed_pair_evaluations: u64,
    /// Realizations the run was asked for (`R`, or a shard's share); fewer in the result
    /// means the run was interrupted and its outputs are partial.
    pub planned: u64,
    /// `(I, N)` when the run is shard `I` of `N` (`stir run --shard`).
    pub shard: Option<(u64, u64)>,
    /// The vector path the hot loops ran on.
    pub simd: &'static str,
    /// The effects, in channel order.
    pub effects: Vec<&'static str>,
    /// The tracer model: `[tracers] motion` of the event engine (`"advected"` or `"fixed"`),
    /// `"moving"` for time stepping, whose tracers move continuously.
    pub motion: &'static str,
}

/// Everything one `[measure.msd]` run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct MsdResult {
    /// What was run.
    pub meta: ResultMeta,
    /// Realizations `R`.
    pub realizations: u64,
    /// MSD(t) at every output time.
    pub points: Vec<MsdPoint>,
    /// Each realization's sums, in realization order (for the jackknife and for merging).
    pub per_realization: Vec<RealizationSums>,
    /// Long-time fit of the total; `None` when the window holds fewer than two output times or
    /// there are no tracers.
    pub fit: Option<DiffusivityFit>,
    /// With two or more effects: each effect's own long-time fit (`MSD_e = c + 6 D_e t`).
    pub effect_fits: Vec<(String, Option<DiffusivityFit>)>,
    /// The effect channels, in channel order (empty with a single effect).
    pub channels: Vec<String>,
    /// Work counters summed over realizations.
    pub counters: Counters,
    /// Things the user should know (e.g. why an error bar is missing).
    pub warnings: Vec<String>,
    /// When a few trapped rides carry much of the MSD ([`RareEvents::of`]): the note
    /// `summary.csv` carries in its `rare_events` column (also among the warnings).
    pub rare_events: Option<RareEvents>,
}

/// Fewer trapped rides than this carrying more than [`RARE_SHARE`] of the last MSD make the
/// answer rest on a handful of rare events.
pub const RARE_RIDES: u64 = 10;
/// See [`RARE_RIDES`].
pub const RARE_SHARE: f64 = 0.2;

/// A few trapped rides (tracers carried along a whole run inside a squirmer's closed
/// streamlines, a jump of about a run length) carrying a large share of the MSD: the engine
/// sees them at their natural rate, so its estimate and error bar rest on a handful of
/// events.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RareEvents {
    /// Trapped rides of whole runs in all realizations (the near field's `rides`).
    pub rides: u64,
    /// `Σ |Δ_ride|²` over them (length², from the near field's `ride_sq_milli`) over
    /// `MSD(t_last)` times its tracer samples: the share of the last MSD the rides carry
    /// (an estimate: the rides' cross terms with the rest of the motion are left out).
    pub share: f64,
}

impl RareEvents {
    /// The note for `counters` and the last MSD point `last`, when fewer than [`RARE_RIDES`]
    /// rides carry more than [`RARE_SHARE`] of it.
    pub fn of(counters: &Counters, last: Option<&MsdPoint>) -> Option<RareEvents> {
        let rides = counters.get("rides");
        let sq = counters.get("ride_sq_milli") as f64 * 1e-3;
        let p = last?;
        let total = p.msd * p.samples as f64;
        if rides == 0 || rides >= RARE_RIDES || total.is_nan() || total <= 0.0 {
            return None;
        }
        let share = sq / total;
        (share > RARE_SHARE).then_some(RareEvents { rides, share })
    }

    /// The note as text: how many rides, their share, and what resolves them.
    pub fn text(&self) -> String {
        format!(
            "rare events: {} trapped ride{} about {:.0}% of the last MSD; the estimate and its \
             error rest on them (`stir split` samples the rides on purpose)",
            self.rides,
            if self.rides == 1 {
                " carries"
            } else {
                "s carry"
            },
            100.0 * self.share.min(1.0)
        )
    }
}

/// `n, Σx, Σx²` over realizations of one series (a box mean at each output time).
fn tally_series(per: &[BoxSums], m_times: usize, v: impl Fn(&BoxSums, usize) -> f64) -> Vec<Tally> {
    let mut t = vec![Tally::default(); m_times];
    for r in per {
        for (m, slot) in t.iter_mut().enumerate() {
            slot.push(v(r, m));
        }
    }
    t
}

/// A standard error, or `None` when it cannot be estimated.
fn opt_se(t: &Tally) -> Option<f64> {
    let se = t.stderr();
    se.is_finite().then_some(se)
}

/// The rows of `msd.csv` from the tallies of the total and per axis (`tl`) and of the channel
/// pairs (`cross`).
fn points(times: &[f64], tl: &[Vec<Tally>], cross: &[Vec<Tally>], samples: u64) -> Vec<MsdPoint> {
    (0..times.len())
        .map(|m| MsdPoint {
            t: times[m],
            msd: tl[0][m].mean(),
            msd_stderr: opt_se(&tl[0][m]),
            msd_x: tl[1][m].mean(),
            msd_y: tl[2][m].mean(),
            msd_z: tl[3][m].mean(),
            samples,
            cross: cross.iter().map(|t| (t[m].mean(), opt_se(&t[m]))).collect(),
        })
        .collect()
}

/// The fit window's output indices.
fn window(meta: &ResultMeta) -> (f64, f64, Vec<usize>) {
    let t_last = meta.times.last().copied().unwrap_or(0.0);
    let (w_lo, w_hi) = meta.fit_window.unwrap_or((0.5 * t_last, t_last));
    let idx = (0..meta.times.len())
        .filter(|&m| meta.times[m] >= w_lo && meta.times[m] <= w_hi)
        .collect();
    (w_lo, w_hi, idx)
}

/// Fit `6 D t + c` to the realization mean of the series `v` (tallied in `tl`) over the window
/// `idx`, with a leave-one-realization-out jackknife error. `None` with fewer than two times.
fn fit_series(
    meta: &ResultMeta,
    idx: &[usize],
    tl: &[Tally],
    per: &[BoxSums],
    v: impl Fn(&BoxSums, usize) -> f64,
) -> Option<DiffusivityFit> {
    let xs: Vec<f64> = idx.iter().map(|&m| meta.times[m]).collect();
    let curve = |skip: Option<usize>| -> Vec<f64> {
        idx.iter()
            .map(|&m| match skip {
                None => tl[m].mean(),
                Some(r) => (tl[m].sum - v(&per[r], m)) / (tl[m].n - 1) as f64,
            })
            .collect()
    };
    let (c0, c1) = fit_line(&xs, &curve(None))?;
    let d = c1 / 6.0;
    let d_stderr = if per.len() >= 2 {
        let loo: Vec<f64> = (0..per.len())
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

impl MsdResult {
    /// Build the statistics from the realizations, in index order (so the result does not
    /// depend on how they were scheduled, or on how a run was split and merged).
    pub fn assemble(meta: ResultMeta, mut per_realization: Vec<RealizationSums>) -> MsdResult {
        per_realization.sort_by_key(|r| r.index);
        let boxes = BoxSums::of(&per_realization);
        let per = &boxes;
        let m_times = meta.times.len();
        let mut counters = Counters::default();
        let mut samples = 0u64;
        for r in &per_realization {
            counters.merge(&r.counters);
            samples += r.tracers;
        }
        let r_count = per.len() as u64;
        let mut warnings = Vec::new();
        if r_count < 2 {
            warnings.push(
                "only one realization: standard errors need at least two and are left empty"
                    .to_string(),
            );
        }
        let tl: Vec<Vec<Tally>> = (0..4)
            .map(|c| tally_series(per, m_times, |r, m| r.mean(m)[c]))
            .collect();
        let channels: Vec<String> = per
            .first()
            .map(|r| r.sums.channels.clone())
            .unwrap_or_default();
        let nc = channels.len();
        let pairs: Vec<(usize, usize)> =
            (0..nc).flat_map(|e| (e..nc).map(move |f| (e, f))).collect();
        let cross_tl: Vec<Vec<Tally>> = pairs
            .iter()
            .map(|&(e, f)| tally_series(per, m_times, |r, m| r.cross_mean(m, e, f)))
            .collect();
        let points = points(&meta.times, &tl, &cross_tl, samples);
        let (w_lo, w_hi, idx) = window(&meta);
        let fit = if meta.tracers == 0 || r_count == 0 {
            warnings.push("no tracers: D is not estimated".to_string());
            None
        } else {
            let f = fit_series(&meta, &idx, &tl[0], per, |r, m| r.mean(m)[0]);
            if f.is_none() {
                warnings.push(format!(
                    "fit window [{}, {}] holds {} output time(s); D needs at least two",
                    crate::numfmt::sig(w_lo, 6),
                    crate::numfmt::sig(w_hi, 6),
                    idx.len()
                ));
            }
            f
        };
        let effect_fits = (0..nc)
            .map(|e| {
                let k = pairs.iter().position(|&p| p == (e, e)).unwrap_or(0);
                let f = if fit.is_some() {
                    fit_series(&meta, &idx, &cross_tl[k], per, |r, m| r.cross_mean(m, e, e))
                } else {
                    None
                };
                (channels[e].clone(), f)
            })
            .collect();
        let rare_events = RareEvents::of(&counters, points.last());
        if let Some(r) = &rare_events {
            warnings.push(r.text());
        }
        MsdResult {
            rare_events,
            meta,
            realizations: r_count,
            points,
            per_realization,
            fit,
            effect_fits,
            channels,
            counters,
            warnings,
        }
    }

    /// Whether every planned realization is in the result (else it is partial: an
    /// interrupted run).
    pub fn complete(&self) -> bool {
        self.realizations >= self.meta.planned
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
        let done = self
            .counters
            .get("pair_evaluations")
            .saturating_sub(self.meta.resumed_pair_evaluations);
        if self.meta.wall_s > 0.0 {
            done as f64 / self.meta.wall_s
        } else {
            0.0
        }
    }

    /// The channel pairs `(e, f)`, `e ≤ f`, in [`pair_index`] order.
    pub fn channel_pairs(&self) -> Vec<(String, String)> {
        let ch = &self.channels;
        let n = ch.len();
        (0..n)
            .flat_map(|e| (e..n).map(move |f| (e, f)))
            .map(|(e, f)| (ch[e].clone(), ch[f].clone()))
            .collect()
    }
}
