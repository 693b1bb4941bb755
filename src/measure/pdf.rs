//! The displacement-histogram observer (`[measure.pdf]`): at each of its output times, every
//! tracer's `|Δ_x|, |Δ_y|, |Δ_z|` (pooled into one histogram, component `x`) and `|Δ|`
//! (component `r`), per realization, in sums that serialize and merge exactly.
//!
//! # Quantization
//! hdrhistogram counts `u64` values, so a length `d ≥ 0` is recorded as
//! `v = ⌊d/q⌋` units of the quantum `q = QUANTUM_PER_RADIUS · a` = `1e-12·a` (`a` the swimmer
//! radius). The histograms keep [`SIGFIG`] = 2 significant digits: values below 256 units
//! have bins one unit wide, above that a bin `[lo, hi]` (units) is `2^k` units wide at
//! `128·2^k ≤ lo < 256·2^k`, a relative width between `2⁻⁸` and `2⁻⁷` (0.39 % to 0.78 %). A bin
//! of lowest value `lo` and highest `hi` holds exactly the lengths `d ∈ [lo·q, (hi+1)·q)`.
//!
//! - From `256 q = 2.56e-10·a` to `HIGH_UNITS · q ≈ 4.6e6·a` the relative bin width is at
//!   most 0.78 %: the stated range `1e-9·a` to `1e6·a` lies inside it.
//! - Lengths under `q = 1e-12·a` (including exact zeros: no swimmer, `t = 0`) fall in the
//!   zero bin `[0, q)`, which is kept like any other bin.
//! - Lengths of `HIGH_UNITS` units or more, and non-finite ones (which the engine does not
//!   produce), are counted in [`Bins::above`], never dropped: they count in every total and in
//!   every exceedance, and are reported in a row of their own in `pdf.csv`.
//!
//! # Exact exceedances
//! The thresholds `[measure.pdf] exceed` are known before the run, so the observer also counts,
//! per output time and threshold `x`, the values `|Δ_x|, |Δ_y|, |Δ_z| > x` and `|Δ| > x`
//! exactly ([`PdfSums::exact`]), not at a bin edge. Non-finite values count above every
//! threshold, as they count in [`Bins::above`]. The histogram still gives the densities and the
//! default grid of thresholds.
//!
//! # Storage
//! While a realization runs, the observer holds two dense histograms (7296 counters, 58 kB each),
//! reset after every output time. What it leaves in the realization's sums ([`PdfSums`]) is
//! sparse: per
//! output time, the nonzero bins as `[lowest value, count]` pairs, at most `min(4T, bins)`
//! pairs of 16 bytes for `T` tracers. Sums of different realizations add bin by bin
//! ([`PdfSums::merge`]), exactly, in any order.

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

use super::observer::{Observer, ObserverSpec, ObserverSums, Snapshot, Sums};

/// The quantum `q` in swimmer radii.
pub const QUANTUM_PER_RADIUS: f64 = 1e-12;
/// Significant decimal digits of the histograms (relative bin width ≤ 2⁻⁷).
pub const SIGFIG: u8 = 2;
/// Largest recordable value (units): `2⁶² q ≈ 4.6e6·a`.
pub const HIGH_UNITS: u64 = 1 << 62;

/// How lengths become histogram values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quantization {
    /// The quantum `q` (length).
    pub quantum: f64,
    /// Significant digits.
    pub sigfig: u8,
    /// Largest recordable value (units).
    pub high: u64,
}

impl Quantization {
    /// The quantization for swimmers of radius `radius` (length).
    pub fn for_radius(radius: f64) -> Quantization {
        Quantization {
            quantum: QUANTUM_PER_RADIUS * radius,
            sigfig: SIGFIG,
            high: HIGH_UNITS,
        }
    }

    /// An empty histogram with these bounds. The bounds are constants checked by a test, so
    /// building one cannot fail.
    pub fn histogram(&self) -> Histogram<u64> {
        Histogram::new_with_bounds(1, self.high, self.sigfig)
            .unwrap_or_else(|_| Histogram::new(SIGFIG).expect("2 significant digits are valid"))
    }

    /// `⌊d/q⌋`, or `None` beyond [`Quantization::high`] or for a non-finite `d`. Negative
    /// values are taken as their absolute value (the observer records magnitudes).
    #[inline]
    pub fn units(&self, d: f64) -> Option<u64> {
        // Truncation is the floor of a value ≥ 0; `f64::floor` would be a libm call on the
        // baseline target (measured: 13 ns a value). NaN fails the comparison.
        let u = d.abs() / self.quantum;
        (u <= self.high as f64).then_some(u as u64)
    }
}

/// One histogram, sparse.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Bins {
    /// `[lowest value of the bin (units), count]` of every nonzero bin, ascending.
    pub bins: Vec<[u64; 2]>,
    /// Values beyond the recordable range (counted, not binned).
    pub above: u64,
}

impl Bins {
    /// Every value counted, binned or not.
    pub fn total(&self) -> u64 {
        self.bins.iter().map(|b| b[1]).sum::<u64>() + self.above
    }

    /// Values of at least `lo` units (a bin's lowest value), plus those beyond the range.
    pub fn count_at_least(&self, lo: u64) -> u64 {
        let i = self.bins.partition_point(|b| b[0] < lo);
        self.bins[i..].iter().map(|b| b[1]).sum::<u64>() + self.above
    }

    /// Add `o`'s counts (exact; both must come from the same [`Quantization`], so that equal
    /// lowest values are the same bin).
    pub fn merge(&mut self, o: &Bins) {
        let mut out = Vec::with_capacity(self.bins.len() + o.bins.len());
        let (mut i, mut j) = (0, 0);
        while i < self.bins.len() || j < o.bins.len() {
            let a = self.bins.get(i).copied();
            let b = o.bins.get(j).copied();
            match (a, b) {
                (Some(a), Some(b)) if a[0] == b[0] => {
                    out.push([a[0], a[1] + b[1]]);
                    i += 1;
                    j += 1;
                }
                (Some(a), Some(b)) if a[0] < b[0] => {
                    out.push(a);
                    i += 1;
                }
                (Some(a), None) => {
                    out.push(a);
                    i += 1;
                }
                (_, Some(b)) => {
                    out.push(b);
                    j += 1;
                }
                (None, None) => break,
            }
        }
        self.bins = out;
        self.above += o.above;
    }

    /// The nonzero bins of `h`, and `above`; `h` is left as it was.
    fn of(h: &Histogram<u64>, above: u64) -> Bins {
        let bins = h
            .iter_recorded()
            .map(|v| {
                [
                    h.lowest_equivalent(v.value_iterated_to()),
                    v.count_at_value(),
                ]
            })
            .collect();
        Bins { bins, above }
    }
}

/// The pdf observer's sums for one realization.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PdfSums {
    /// How lengths were binned.
    pub quantization: Quantization,
    /// The engine's output indices observed (into `[measure.msd]`'s times), ascending.
    pub indices: Vec<usize>,
    /// Their times (time).
    pub times: Vec<f64>,
    /// Per observed time: `|Δ_x|, |Δ_y|, |Δ_z|` of every tracer, pooled (3 T values).
    pub x: Vec<Bins>,
    /// Per observed time: `|Δ|` of every tracer (T values).
    pub r: Vec<Bins>,
    /// The thresholds of the exact exceedances (length), ascending: `[measure.pdf] exceed`,
    /// empty without it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub thresholds: Vec<f64>,
    /// Per observed time, per threshold `x`: `[values of |Δ_x|, |Δ_y|, |Δ_z| above x, values
    /// of |Δ| above x]` (strictly above; empty without thresholds).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub exact: Vec<Vec<[u64; 2]>>,
}

impl Sums for PdfSums {
    const NAME: &'static str = "pdf";
}

/// The displacement-histogram observer of `[measure.pdf]`: its outputs are `pdf.csv`,
/// `exceedance.csv`, `tails.csv`, `pdf.svg` and `pdf_rescaled.svg` ([`super::pdf_out`]).
#[derive(Debug, Clone)]
pub struct PdfSpec {
    /// Its times and binning.
    pub plan: PdfPlan,
}

impl ObserverSpec for PdfSpec {
    fn name(&self) -> &'static str {
        PdfSums::NAME
    }

    fn start(&self, _channels: &[&'static str]) -> Box<dyn Observer> {
        Box::new(PdfObserver::new(&self.plan))
    }

    fn stage(
        &self,
        scene: &crate::scene::Scene,
        result: &super::msd::MsdResult,
        out: &mut crate::output::OutputSet,
    ) -> Result<Option<String>, crate::output::OutputError> {
        let p = super::pdf_out::stage_pdf_outputs(scene, result, out)?;
        Ok(p.map(|p| p.summary_text()))
    }
}

/// Why two [`PdfSums`] cannot be merged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("pdf sums of different plans (quantization or output times differ) cannot be merged")]
pub struct MergeMismatch;

impl crate::error::Classify for MergeMismatch {
    fn class(&self) -> crate::error::ErrorClass {
        crate::error::ErrorClass::Runtime
    }
}

impl PdfSums {
    /// Add `o`'s counts, time by time (exact). Refused unless both observed the same times
    /// with the same quantization.
    pub fn merge(&mut self, o: &PdfSums) -> Result<(), MergeMismatch> {
        if self.quantization != o.quantization
            || self.indices != o.indices
            || self.thresholds != o.thresholds
            || self.exact.len() != o.exact.len()
        {
            return Err(MergeMismatch);
        }
        for (a, b) in self.exact.iter_mut().zip(&o.exact) {
            for (a, b) in a.iter_mut().zip(b) {
                a[0] += b[0];
                a[1] += b[1];
            }
        }
        for (a, b) in self.x.iter_mut().zip(&o.x) {
            a.merge(b);
        }
        for (a, b) in self.r.iter_mut().zip(&o.r) {
            a.merge(b);
        }
        Ok(())
    }
}

/// Which of the engine's output times `[measure.pdf]` records, and how.
#[derive(Debug, Clone, PartialEq)]
pub struct PdfPlan {
    /// Output indices to observe (into the plan's times), ascending.
    pub indices: Vec<usize>,
    /// Their times (time).
    pub times: Vec<f64>,
    /// The binning.
    pub quantization: Quantization,
    /// Thresholds of the exact exceedances (length), ascending; empty: none.
    pub exceed: Vec<f64>,
}

impl PdfPlan {
    /// The plan for the pdf `times`, each one of the engine's output `engine_times` (matched
    /// to a relative 1e-9, as scene validation does; unmatched times are left out), for
    /// swimmers of radius `radius`, counting exceedances exactly at the thresholds `exceed`
    /// (length).
    pub fn new(times: &[f64], engine_times: &[f64], radius: f64, exceed: &[f64]) -> PdfPlan {
        let mut indices: Vec<usize> = times
            .iter()
            .filter_map(|&w| {
                engine_times
                    .iter()
                    .position(|&t| (t - w).abs() <= 1e-9 * t.abs().max(w.abs()))
            })
            .collect();
        indices.sort_unstable();
        indices.dedup();
        PdfPlan {
            times: indices.iter().map(|&i| engine_times[i]).collect(),
            indices,
            quantization: Quantization::for_radius(radius),
            exceed: {
                let mut e = exceed.to_vec();
                e.sort_by(f64::total_cmp);
                e.dedup();
                e
            },
        }
    }
}

/// Counters in hdrhistogram's layout for [`SIGFIG`] = 2 and a lowest discernible value of 1:
/// index `v` for `v < 256`, else `(b + 1)·128 + (v >> b) − 128` with `b = 56 − lz(v | 255)`,
/// the bin of lowest value `(v >> b) << b`. The observer counts here rather than through
/// `Histogram::record` and `iter_recorded`, which cost about twice as much per value plus a
/// walk of about 10 µs per histogram (this made the observer 16 % of the dilute scene of
/// `benches/pdf.rs`); the bins are hdrhistogram's exactly ([`bins_reference`] checks them
/// against the crate, which also defines the edges the statistics use).
struct Counts {
    counts: Box<[u64; COUNTS_LEN]>,
}

/// Counters of a 2-significant-digit histogram up to `2⁶²` (hdrhistogram's `distinct_values`).
const COUNTS_LEN: usize = 7296;

impl Counts {
    fn new() -> Counts {
        Counts {
            counts: Box::new([0; COUNTS_LEN]),
        }
    }

    #[inline]
    fn index(v: u64) -> usize {
        let b = 56 - (v | 255).leading_zeros();
        (((b as u64 + 1) << 7) + (v >> b) - 128) as usize
    }

    #[inline]
    fn lowest(i: usize) -> u64 {
        if i < 256 {
            i as u64
        } else {
            let b = (i >> 7) - 1;
            (((i & 127) + 128) as u64) << b
        }
    }

    /// Count `v` (units, at most [`HIGH_UNITS`]).
    #[inline]
    fn add(&mut self, v: u64) {
        // `v ≤ 2⁶²` gives an index below COUNTS_LEN, so `get_mut` never misses; unlike
        // indexing it has no panic path in the hot loop.
        let i = Self::index(v);
        if let Some(c) = self.counts.get_mut(i) {
            *c += 1;
        }
    }

    /// The nonzero bins, and the counters zeroed.
    fn take(&mut self, above: u64) -> Bins {
        let mut bins = Vec::new();
        for (i, c) in self.counts.iter_mut().enumerate() {
            if *c > 0 {
                bins.push([Self::lowest(i), *c]);
                *c = 0;
            }
        }
        Bins { bins, above }
    }
}

/// The bins of `values` (lengths) as the observer makes them, and through hdrhistogram
/// (`record`, then `iter_recorded` with `lowest_equivalent`): `(observer, hdrhistogram)`,
/// for tests. Quantizations other than [`Quantization::for_radius`]'s are not supported.
pub fn bins_reference(q: &Quantization, values: &[f64]) -> (Bins, Bins) {
    let mut c = Counts::new();
    let mut above = 0;
    for &d in values {
        count(&mut c, q, d, &mut above);
    }
    let fast = c.take(above);
    let mut h = q.histogram();
    let mut above = 0;
    for &d in values {
        match q.units(d) {
            Some(v) if h.record(v).is_ok() => {}
            _ => above += 1,
        }
    }
    (fast, Bins::of(&h, above))
}

/// The pdf observer of one realization.
pub struct PdfObserver {
    sums: PdfSums,
    cx: Counts,
    cr: Counts,
    /// Scratch of the exact exceedances: `[x, r]` values with exactly `k` thresholds below
    /// them, at index `k` (`thresholds + 1` entries).
    above_k: Vec<[u64; 2]>,
    next: usize,
}

/// How many of `thresholds` (ascending) lie strictly below `d`: all of them for a non-finite
/// `d`, which counts above every threshold.
#[inline]
fn thresholds_below(thresholds: &[f64], d: f64) -> usize {
    if d.is_finite() {
        thresholds.partition_point(|&x| x < d)
    } else {
        thresholds.len()
    }
}

impl PdfObserver {
    /// An observer for `plan`.
    pub fn new(plan: &PdfPlan) -> PdfObserver {
        let q = plan.quantization;
        PdfObserver {
            sums: PdfSums {
                quantization: q,
                indices: plan.indices.clone(),
                times: plan.times.clone(),
                x: Vec::with_capacity(plan.indices.len()),
                r: Vec::with_capacity(plan.indices.len()),
                thresholds: plan.exceed.clone(),
                exact: Vec::new(),
            },
            cx: Counts::new(),
            cr: Counts::new(),
            above_k: vec![[0; 2]; plan.exceed.len() + 1],
            next: 0,
        }
    }
}

/// Count `d` in `c`, or in `above`.
#[inline]
fn count(c: &mut Counts, q: &Quantization, d: f64, above: &mut u64) {
    match q.units(d) {
        Some(v) => c.add(v),
        None => *above += 1,
    }
}

impl Observer for PdfObserver {
    fn observe(&mut self, snap: &Snapshot) {
        if self.sums.indices.get(self.next) != Some(&snap.m) {
            return;
        }
        self.next += 1;
        let q = self.sums.quantization;
        let [vx, vy, vz] = snap.total;
        let (mut above_x, mut above_r) = (0, 0);
        for ((&x, &y), &z) in vx.iter().zip(vy).zip(vz) {
            count(&mut self.cx, &q, x, &mut above_x);
            count(&mut self.cx, &q, y, &mut above_x);
            count(&mut self.cx, &q, z, &mut above_x);
            count(
                &mut self.cr,
                &q,
                (x * x + y * y + z * z).sqrt(),
                &mut above_r,
            );
        }
        self.sums.x.push(self.cx.take(above_x));
        self.sums.r.push(self.cr.take(above_r));
        let th = &self.sums.thresholds;
        if th.is_empty() {
            return;
        }
        self.above_k.iter_mut().for_each(|c| *c = [0; 2]);
        for ((&x, &y), &z) in vx.iter().zip(vy).zip(vz) {
            for v in [x, y, z] {
                self.above_k[thresholds_below(th, v.abs())][0] += 1;
            }
            let r = (x * x + y * y + z * z).sqrt();
            self.above_k[thresholds_below(th, r)][1] += 1;
        }
        // Threshold i is exceeded by the values with more than i thresholds below them.
        let mut run = [0u64; 2];
        let mut exact = vec![[0u64; 2]; th.len()];
        for i in (0..th.len()).rev() {
            run[0] += self.above_k[i + 1][0];
            run[1] += self.above_k[i + 1][1];
            exact[i] = run;
        }
        self.sums.exact.push(exact);
    }

    fn finish(self: Box<Self>) -> ObserverSums {
        self.sums.into_stored()
    }
}
