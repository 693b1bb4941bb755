//! The work ledger: counts of the kinds of work stir does, their weights in work units, and
//! the shape of an engine run that an effect's share of the work is estimated from.
//!
//! [`crate::cost`] sums these into the estimate of a command; each effect of the engine states
//! its own share ([`crate::world::EffectSpec::work`]) from an [`MsdShape`]. A work unit is one
//! far-field evaluation of a (run, tracer) pair in the event engine's pass, about
//! [`UNITS_PER_SECOND`] a second on the 2-core machine the README's timings come from; the
//! other operations are weighted by their measured cost relative to it (the `*_UNITS`
//! constants).

use crate::domain::{Boundary, Domain};
use crate::numfmt::sig;
use crate::scene::MsdMethod;
use crate::swimmer::RunLaw;

/// Work units per second of wall time on the reference machine (2 cores): the event engine's
/// pair evaluations ran at 0.85–2.6e8 /s in the README's scenes (`paper_msd_25.toml`: 4.2e9
/// in 46 s).
pub const UNITS_PER_SECOND: f64 = 1e8;
/// Units per event (queue, tumble, next run): measured at about 20 pair evaluations.
pub const EVENT_UNITS: f64 = 20.0;
/// Units per sampled run of the fast estimator with one piece (open space: 2.2–2.6e7 runs/s).
pub const DRR_RUN_UNITS: f64 = 5.0;
/// Units per folded piece beyond a run's first (periodic λ/L = 10: 1.8e6 runs/s of 16 pieces).
pub const PIECE_UNITS: f64 = 3.0;
/// Units per stresslet lane of time stepping: measured at 3.8e8 lanes/s on one core of the
/// reference machine (quickstart, `dt = 0.2`), against [`UNITS_PER_SECOND`] on two.
pub const STEP_LANE_UNITS: f64 = 0.25;
/// Units per thermal increment (three normal deviates for one tracer).
pub const THERMAL_UNITS: f64 = 2.0;
/// Units per observation (one tracer at one output time).
pub const OBSERVE_UNITS: f64 = 0.25;
/// Units per histogram record of `[measure.pdf]` (one tracer at one of its times: four
/// values binned), an upper bound from `benches/pdf.rs`.
pub const PDF_RECORD_UNITS: f64 = 1.0;
/// Mean of `|k_x| + |k_y| + |k_z|` over directions uniform on the sphere.
pub const MEAN_AXIS_SUM: f64 = 1.5;

/// Work units of one integrand evaluation of `stir pdf` at one `q` (a sine and a product):
/// measured 1.3e5 samples/s of about 1350 `q` points on the 2 cores, under load.
pub const PDF_Q_UNITS: f64 = 0.6;
/// Units per near-field integration of one (run, tracer) pair (at a run end, or of a run in
/// progress at an output time): measured at 190 far-field pair evaluations in one run of a
/// periodic box `L = 20` with `N = 20`, `T = 200`, `λ = 10`, `β = 2`, `R_near = 5`
/// (0.22 s for about 2.2e4 integrations, 20 integrator steps each, against 1.9e7 pair
/// evaluations a second in the same box with the far field).
pub const NEAR_PAIR_UNITS: f64 = 190.0;

/// Mean folded pieces beyond the first of a run of length `s` in `domain`.
pub fn extra_pieces(domain: &Domain, s: f64) -> f64 {
    match (domain.boundary(), domain.side()) {
        (Boundary::Periodic, Some(l)) => MEAN_AXIS_SUM * s / l,
        (Boundary::Antipodal, Some(l)) => (MEAN_AXIS_SUM * s / l).min(2.0),
        _ => 0.0,
    }
}

/// The estimated work of a command, summed over its measures and sweep points. Counts are
/// `f64` so that absurd scenes (1e300 events) are estimated rather than overflowing.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WorkEstimate {
    /// Run ends processed by the event engine, all realizations.
    pub events: f64,
    /// Far-field evaluations of (run, tracer) pairs: at run ends and at output times.
    pub pair_evaluations: f64,
    /// Time stepping: stresslet evaluations of (swimmer, tracer) pairs, two per step.
    pub step_lanes: f64,
    /// Output times of `[measure.msd]` (per realization).
    pub output_times: f64,
    /// Observations: tracers × output times × realizations.
    pub observations: f64,
    /// `[measure.pdf]` histogram records: tracers × its times × realizations.
    pub pdf_records: f64,
    /// Thermal increments (one tracer, one step).
    pub thermal_increments: f64,
    /// Chains sampled by the fast estimator, all points.
    pub samples: f64,
    /// Runs sampled by the fast estimator, all points.
    pub sampled_runs: f64,
    /// Folded pieces beyond each run's first, in the estimator and the engine.
    pub folded_pieces: f64,
    /// Points of the fast estimator (1 for `drr`, the grid for a scan).
    pub drr_points: f64,
    /// Time-free prediction (`stir pdf`): evaluations of one sample's integrand at one `q`.
    pub pdf_q_evaluations: f64,
    /// Near-field integrations of (run, tracer) pairs, at run ends and output times.
    pub near_pairs: f64,
    /// Work of effects that state it in units directly (no count of their own above).
    pub effect_units: f64,
    /// Most memory held at once (bytes).
    pub memory_bytes: f64,
    /// Bytes of the journal written in the output folder (one record per realization).
    pub journal_bytes: f64,
}

impl WorkEstimate {
    /// The weighted total in work units (see the module docs).
    pub fn units(&self) -> f64 {
        self.events * EVENT_UNITS
            + self.pair_evaluations
            + self.step_lanes * STEP_LANE_UNITS
            + self.observations * OBSERVE_UNITS
            + self.pdf_records * PDF_RECORD_UNITS
            + self.thermal_increments * THERMAL_UNITS
            + self.sampled_runs * DRR_RUN_UNITS
            + self.folded_pieces * PIECE_UNITS
            + self.pdf_q_evaluations * PDF_Q_UNITS
            + self.near_pairs * NEAR_PAIR_UNITS
            + self.effect_units
    }

    /// The estimated wall time on the reference machine (s).
    pub fn seconds(&self) -> f64 {
        self.units() / UNITS_PER_SECOND
    }

    /// Sum of two estimates (one command's measures); memory is the larger of the two, since
    /// measures run one after the other.
    pub fn plus(self, o: WorkEstimate) -> WorkEstimate {
        WorkEstimate {
            events: self.events + o.events,
            pair_evaluations: self.pair_evaluations + o.pair_evaluations,
            step_lanes: self.step_lanes + o.step_lanes,
            output_times: self.output_times + o.output_times,
            observations: self.observations + o.observations,
            pdf_records: self.pdf_records + o.pdf_records,
            thermal_increments: self.thermal_increments + o.thermal_increments,
            samples: self.samples + o.samples,
            sampled_runs: self.sampled_runs + o.sampled_runs,
            folded_pieces: self.folded_pieces + o.folded_pieces,
            drr_points: self.drr_points + o.drr_points,
            pdf_q_evaluations: self.pdf_q_evaluations + o.pdf_q_evaluations,
            near_pairs: self.near_pairs + o.near_pairs,
            effect_units: self.effect_units + o.effect_units,
            memory_bytes: self.memory_bytes.max(o.memory_bytes),
            journal_bytes: self.journal_bytes + o.journal_bytes,
        }
    }

    /// The non-zero counts, e.g. `3.6e7 events, 3.9e9 pair evaluations, 40 output times`.
    pub fn describe(&self) -> String {
        let parts: Vec<String> = [
            (self.events, "events"),
            (self.pair_evaluations, "pair evaluations"),
            (self.step_lanes, "time-step pair evaluations"),
            (self.output_times, "output times"),
            (self.pdf_records, "histogram records"),
            (self.thermal_increments, "thermal increments"),
            (self.samples, "sampled chains"),
            (self.sampled_runs, "sampled runs"),
            (self.folded_pieces, "folded pieces"),
            (
                self.pdf_q_evaluations,
                "characteristic-function evaluations",
            ),
            (self.near_pairs, "near-field pair integrations"),
            (self.effect_units, "units of other effects"),
        ]
        .iter()
        .filter(|(v, _)| *v != 0.0)
        .map(|(v, what)| format!("{} {what}", sig(*v, 2)))
        .collect();
        if parts.is_empty() {
            "nothing to compute".into()
        } else {
            parts.join(", ")
        }
    }

    /// What to change to make the work smaller: the largest contribution's keys and flags.
    pub fn hint(&self) -> &'static str {
        let terms = [
            (
                self.events * EVENT_UNITS
                    + self.pair_evaluations
                    + self.observations * 0.25
                    + self.pdf_records * PDF_RECORD_UNITS,
                "fewer realizations, swimmers, tracers or output times, or a shorter duration",
            ),
            (
                self.step_lanes * STEP_LANE_UNITS,
                "a larger measure.msd.timestep.dt (or method = \"events\"), fewer realizations, \
                 swimmers or tracers, or a shorter duration",
            ),
            (
                self.thermal_increments * THERMAL_UNITS,
                "a longer effects.thermal.step or a shorter duration",
            ),
            (
                self.sampled_runs * DRR_RUN_UNITS,
                "fewer samples (samples, --samples), a larger rel_error (--rel-error), a \
                 smaller max_samples (--max-samples) or fewer sweep points",
            ),
            (
                self.folded_pieces * PIECE_UNITS,
                "shorter runs against the box: a periodic run crosses ≈ 1.5 λ/L faces \
                 (an antipodal one costs the same at any length)",
            ),
            (
                self.pdf_q_evaluations * PDF_Q_UNITS,
                "fewer samples (--samples) or output times (--t)",
            ),
            (
                self.near_pairs * NEAR_PAIR_UNITS,
                "a smaller effects.near_field.radius, fewer swimmers, tracers or output times, \
                 or a shorter duration",
            ),
            (
                self.effect_units,
                "fewer realizations, tracers or output times, or a shorter duration",
            ),
        ];
        terms
            .iter()
            .fold((f64::NEG_INFINITY, terms[0].1), |best, t| {
                if t.0 > best.0 {
                    (t.0, t.1)
                } else {
                    best
                }
            })
            .1
    }
}

/// The shape of an engine run (`[measure.msd]`), all realizations: what an effect's share of
/// the work is estimated from.
#[derive(Debug, Clone, PartialEq)]
pub struct MsdShape {
    /// Realizations `R`.
    pub realizations: f64,
    /// Swimmers per box `N`.
    pub swimmers: f64,
    /// Tracers per box `T`.
    pub tracers: f64,
    /// Output times (time), ascending; `K` of them.
    pub times: Vec<f64>,
    /// The box side `L` (length).
    pub side: f64,
    /// The box.
    pub domain: Domain,
    /// Swimming speed `V` (length/time).
    pub speed: f64,
    /// Run-length law.
    pub run_law: RunLaw,
    /// Which time loop runs.
    pub method: MsdMethod,
    /// Run ends processed, all realizations (0 when no swimmer is simulated).
    pub events: f64,
    /// Time steps, all realizations (0 for the event engine).
    pub steps: f64,
    /// Radii of the candidate lists that effects hand on at run ends (see
    /// [`crate::world::HandOff`]): an effect that resolves one of them finds its pairs at no
    /// cost.
    pub hand_offs: Vec<f64>,
}

impl MsdShape {
    /// Output times `K`.
    pub fn output_times(&self) -> f64 {
        self.times.len() as f64
    }

    /// The last output time (time).
    pub fn t_last(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    /// Whether swimmers act on tracers at all (both counts positive).
    pub fn with_swimmers(&self) -> bool {
        self.swimmers > 0.0 && self.tracers > 0.0
    }
}
