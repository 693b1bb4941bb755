//! The accuracy-versus-cost study of `stir cost`: every method a scene supports (the fast
//! estimator `drr`, in samples; the event engine `events` and time stepping `timestep`, in
//! realizations at one step) run at doubling budgets within a wall-time allowance, their rows
//! ([`CostRow`]: estimate, standard error, bias against the most precise row, wall time), the
//! speed ratios at equal error and the time step's own bias ([`compare`]).
//!
//! The study is built and gated before any work ([`Study::new`]: every method's first budget,
//! and the step's check at dt/2, are checked against the limits of [`crate::cost`], so a study
//! that would be refused half-way is refused at once), then run ([`Study::run`]), reporting
//! each row to a callback as it is measured. Nothing here prints or writes files.

pub mod compare;

pub use compare::{paired_difference, set_bias, speed_ratio, CostRow};

use crate::cost::{self, CostError};
use crate::domain::Boundary;
use crate::engine::{run_msd, EngineError, MsdResult};
use crate::error::{Classify, ErrorClass, Interrupted};
use crate::estimate::drr::{estimate_drr, DrrConfig, DrrError};
use crate::numfmt::sig;
use crate::output::{msd_svg, MsdPlot, Series, Style};
use crate::scene::{ChainLength, DrrMeasure, DrrStop, MsdMethod, Scene, SceneError};

/// The fast estimator's first budget (samples).
pub const DRR_FIRST: u64 = 4096;
/// The engine's and time stepping's first budget (realizations).
pub const MSD_FIRST: u64 = 2;
/// Realizations of the paired dt against dt/2 check of the time step's bias.
pub const STEP_CHECK_REALIZATIONS: u64 = 4;

/// How a study runs.
#[derive(Debug, Clone)]
pub struct StudyConfig {
    /// Wall time per method (s, > 0): each method's budget doubles while the next run is
    /// expected to fit.
    pub seconds: f64,
    /// Time step (time) of time stepping when the scene's `[measure.msd]` gives none; `None`:
    /// a/(10 V).
    pub dt: Option<f64>,
    /// Start runs whose estimated work is beyond the limits.
    pub force: bool,
    /// No progress reports from the runs.
    pub quiet: bool,
    /// What errors call the scene (its file, as given).
    pub label: String,
}

/// Why a study cannot start or did not finish.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The scene has no `[measure.msd]`, or a run failed.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The scene's `[measure.msd]` has no `fit`.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A run is beyond the limits.
    #[error(transparent)]
    Cost(#[from] CostError),
    /// The fast estimator failed.
    #[error(transparent)]
    Drr(#[from] DrrError),
    /// The time step is not in `(0, duration]`.
    #[error("time step dt = {dt}: must be a time step in (0, duration = {duration}]")]
    TimeStep {
        /// As given.
        dt: f64,
        /// The scene's `[measure.msd] duration`.
        duration: f64,
    },
    /// A run of the engine gave no long-time fit.
    #[error(
        "{0}: [measure.msd] gives no long-time fit (set fit = [t_min, t_max] with at least two \
         output times inside)"
    )]
    NoFit(String),
    /// SIGINT or SIGTERM came: the run it was in stopped early, so its row would be wrong.
    #[error(transparent)]
    Interrupted(#[from] Interrupted),
}

impl Classify for StudyError {
    fn class(&self) -> ErrorClass {
        match self {
            StudyError::Engine(e) => e.class(),
            StudyError::Scene(e) => e.class(),
            StudyError::Cost(e) => e.class(),
            StudyError::Drr(e) => e.class(),
            StudyError::TimeStep { .. } => ErrorClass::BadInput,
            StudyError::NoFit(_) => ErrorClass::Runtime,
            StudyError::Interrupted(e) => e.class(),
        }
    }
}

/// What a study measured.
#[derive(Debug, Clone)]
pub struct StudyResult {
    /// One row per run with a finite estimate, error and wall time (`cost.csv`), with its
    /// bias against the reference row.
    pub rows: Vec<CostRow>,
    /// The reference, the speed ratios at equal error and the time step's bias, as sentences.
    pub notes: Vec<String>,
    /// The time step time stepping ran at (time).
    pub dt: f64,
}

/// A study of one scene, checked and gated, not yet run.
pub struct Study<'a> {
    scene: &'a Scene,
    cfg: StudyConfig,
    dt: f64,
    methods: Vec<(&'static str, MsdMethod)>,
    drr_base: Option<DrrConfig>,
}

impl<'a> Study<'a> {
    /// The study of `scene` (which needs a `[measure.msd]` with a `fit`): its methods, its
    /// time step, and every method's first budget gated.
    pub fn new(scene: &'a Scene, cfg: StudyConfig) -> Result<Study<'a>, StudyError> {
        let msd = scene
            .measures
            .msd
            .as_ref()
            .ok_or(EngineError::NoMsdMeasure)?;
        if msd.fit.is_none() {
            return Err(SceneError::Rule {
                file: cfg.label.clone(),
                key: "measure.msd.fit".into(),
                message: "stir cost compares the long-time D: give fit = [t_min, t_max]".into(),
            }
            .into());
        }
        let scene_dt = match msd.method {
            MsdMethod::Timestep { dt } => Some(dt),
            MsdMethod::Events => None,
        };
        let dt = match cfg.dt.or(scene_dt) {
            Some(dt) if dt.is_finite() && dt > 0.0 && dt <= msd.duration => dt,
            Some(dt) => {
                return Err(StudyError::TimeStep {
                    dt,
                    duration: msd.duration,
                })
            }
            None => 0.1 * scene.swimmer.radius / scene.swimmer.speed,
        };
        let mut methods = vec![("events", MsdMethod::Events)];
        if scene.domain.boundary() == Boundary::Periodic {
            methods.push(("timestep", MsdMethod::Timestep { dt }));
        }
        // The fast estimator: the far-field model of the event engine without other effects.
        let fx = scene.effects;
        let drr_base = match fx.far_field.is_some() && fx.near_field.is_none() {
            true if fx.thermal.is_none() => drr_config(scene).ok(),
            _ => None,
        };
        let study = Study {
            scene,
            cfg,
            dt,
            methods,
            drr_base,
        };
        if let Some(base) = &study.drr_base {
            study.gate_drr(base, DRR_FIRST)?;
        }
        for (_, method) in &study.methods {
            study.gate(*method, MSD_FIRST)?;
        }
        if study.methods.len() > 1 {
            study.gate(
                MsdMethod::Timestep { dt: 0.5 * dt },
                STEP_CHECK_REALIZATIONS,
            )?;
        }
        Ok(study)
    }

    /// The names of the methods the study runs, in order.
    pub fn methods(&self) -> Vec<&'static str> {
        let drr = self.drr_base.as_ref().map(|_| "drr");
        drr.into_iter()
            .chain(self.methods.iter().map(|(name, _)| *name))
            .collect()
    }

    /// Run every method at doubling budgets, calling `on_row` with each row as it is
    /// measured (before the bias, which needs every row, is set).
    pub fn run(&self, on_row: &mut dyn FnMut(&CostRow)) -> Result<StudyResult, StudyError> {
        let mut rows: Vec<CostRow> = Vec::new();
        let mut push = |row: CostRow, rows: &mut Vec<CostRow>| {
            on_row(&row);
            rows.push(row);
        };
        if let Some(base) = &self.drr_base {
            self.ladder(DRR_FIRST, |n| {
                let cfg = self.gate_drr(base, n)?;
                let r = estimate_drr(&cfg)?;
                let row = CostRow::new("drr", n, r.d, r.wall_s);
                let wall = row.wall_s;
                push(row, &mut rows);
                Ok(wall)
            })?;
        }
        let mut at4: Option<MsdResult> = None;
        for &(name, method) in &self.methods {
            self.ladder(MSD_FIRST, |r| {
                let res = self.msd(method, r)?;
                let f = res
                    .fit
                    .ok_or_else(|| StudyError::NoFit(self.cfg.label.clone()))?;
                let d = crate::stats::Estimate {
                    value: f.d,
                    stderr: f.d_stderr.unwrap_or(f64::NAN),
                };
                let row = CostRow::new(name, r, d, res.meta.wall_s);
                let wall = row.wall_s;
                push(row, &mut rows);
                if name == "timestep" && r == STEP_CHECK_REALIZATIONS {
                    at4 = Some(res);
                }
                Ok(wall)
            })?;
        }
        rows.retain(|r| r.stderr.is_finite() && r.estimate.is_finite() && r.wall_s.is_finite());
        let reference = set_bias(&mut rows);
        let mut notes = ratio_notes(&rows, reference);
        // The step's own bias: the same realizations at dt and dt/2 (paired).
        if let Some(coarse) = &at4 {
            let fine = self.msd(
                MsdMethod::Timestep { dt: 0.5 * self.dt },
                STEP_CHECK_REALIZATIONS,
            )?;
            interrupted()?;
            notes.extend(step_note(coarse, &fine, self.dt));
        }
        Ok(StudyResult {
            rows,
            notes,
            dt: self.dt,
        })
    }

    /// Run `f` at budgets `b0, 2 b0, 4 b0, …` while the next run (about twice the last) is
    /// expected to fit in the time left of `seconds`; at least two budgets unless the first
    /// alone takes longer. `f` returns its wall time.
    fn ladder(
        &self,
        b0: u64,
        mut f: impl FnMut(u64) -> Result<f64, StudyError>,
    ) -> Result<(), StudyError> {
        let (mut b, mut used, mut runs) = (b0, 0.0, 0);
        loop {
            let wall = f(b)?;
            interrupted()?;
            used += wall;
            runs += 1;
            let fits = used + 2.0 * wall <= self.cfg.seconds;
            if !(fits || (runs < 2 && wall < self.cfg.seconds)) || b > u64::MAX / 4 {
                return Ok(());
            }
            b *= 2;
        }
    }

    /// The fast estimator at `n` samples, refused (unless forced) beyond the limits.
    fn gate_drr(&self, base: &DrrConfig, n: u64) -> Result<DrrConfig, StudyError> {
        let mut cfg = base.clone();
        cfg.stop = DrrStop::Samples(n);
        cost::check(&cost::estimate_drr(&cfg), self.cfg.force, &self.cfg.label)?;
        Ok(cfg)
    }

    /// The scene's `[measure.msd]` alone, with `method` and `r` realizations.
    fn msd_scene(&self, method: MsdMethod, r: u64) -> Scene {
        let mut s = self.scene.clone();
        if let Some(m) = s.measures.msd.as_mut() {
            m.method = method;
            m.realizations = r;
        }
        s.measures.drr = None;
        s.measures.scan = None;
        s.measures.split = None;
        s
    }

    /// Refuse (unless forced) when `method` with `r` realizations is beyond the limits.
    fn gate(&self, method: MsdMethod, r: u64) -> Result<(), StudyError> {
        let s = self.msd_scene(method, r);
        Ok(cost::check(
            &cost::estimate_msd(&s),
            self.cfg.force,
            &self.cfg.label,
        )?)
    }

    /// The scene's `[measure.msd]` with `method` and `r` realizations, gated by its cost.
    fn msd(&self, method: MsdMethod, r: u64) -> Result<MsdResult, StudyError> {
        self.gate(method, r)?;
        let s = self.msd_scene(method, r);
        let threads = s.settings.threads;
        Ok(run_msd(&s, s.settings.seed, threads, self.cfg.quiet)?)
    }
}

/// The study's error once SIGINT or SIGTERM has come.
fn interrupted() -> Result<(), StudyError> {
    match crate::interrupt::requested() {
        true => Err(Interrupted(
            "stir cost: nothing written (a study has no journal; run it again)".into(),
        )
        .into()),
        false => Ok(()),
    }
}

/// The fast estimator of `scene` (its `[measure.drr]` chain, or the automatic one).
fn drr_config(scene: &Scene) -> Result<DrrConfig, DrrError> {
    let mut s = scene.clone();
    let chain = s.measures.drr.map_or(ChainLength::Auto, |d| d.chain);
    s.measures.drr = Some(DrrMeasure {
        stop: DrrStop::Samples(DRR_FIRST),
        chain,
    });
    DrrConfig::from_scene(&s)
}

/// The reference row and the speed ratios at equal error, as sentences.
fn ratio_notes(rows: &[CostRow], reference: Option<usize>) -> Vec<String> {
    let mut notes = Vec::new();
    if let Some(r) = reference.map(|i| &rows[i]) {
        notes.push(format!(
            "reference D = {} ± {} ({} at budget {}); bias = estimate − reference",
            sig(r.estimate, 6),
            sig(r.stderr, 2),
            r.method,
            r.budget
        ));
    }
    let pairs = [
        ("events", "timestep"),
        ("drr", "timestep"),
        ("drr", "events"),
    ];
    for (fast, slow) in pairs {
        if let Some(x) = speed_ratio(rows, fast, slow) {
            notes.push(format!(
                "speed ratio at equal error, {fast} against {slow}: {}×",
                sig(x, 3)
            ));
        }
    }
    notes
}

/// The time step's bias from the paired runs at `dt` and dt/2, as a sentence.
fn step_note(coarse: &MsdResult, fine: &MsdResult, dt: f64) -> Option<String> {
    let d = paired_difference(coarse, fine)?;
    let d_ref = fine.fit.map_or(f64::NAN, |f| f.d);
    Some(format!(
        "time-step bias: D(dt = {}) − D(dt/2) = {} ± {} (paired, {STEP_CHECK_REALIZATIONS} \
         realizations; {} of D; a second-order scheme's bias at dt is ≈ 4/3 of it)",
        sig(dt, 3),
        sig(d.value, 3),
        sig(d.stderr, 2),
        pct(d.value / d_ref)
    ))
}

/// A ratio as a signed percentage.
fn pct(x: f64) -> String {
    match x.is_finite() {
        true => format!("{}%", sig(100.0 * x, 2)),
        false => "n/a".into(),
    }
}

/// `cost.svg`: error against wall time, one line per method, the notes as its caption;
/// `threads` (0 = all cores) names the wall times' thread count.
pub fn plot(scene: &Scene, study: &StudyResult, threads: usize) -> std::io::Result<String> {
    let series: Vec<Series> = ["drr", "events", "timestep"]
        .iter()
        .enumerate()
        .filter_map(|(i, m)| {
            let pts: Vec<(f64, f64, f64)> = study
                .rows
                .iter()
                .filter(|r| r.method == *m && r.wall_s > 0.0 && r.error() > 0.0)
                .map(|r| (r.wall_s, r.error(), 0.0))
                .collect();
            (!pts.is_empty()).then(|| Series {
                label: match *m {
                    "drr" => "fast estimator (drr), budget = samples".to_string(),
                    "events" => "event engine, budget = realizations".to_string(),
                    _ => "time stepping, budget = realizations".to_string(),
                },
                points: pts,
                style: Style::auto(i),
            })
        })
        .collect();
    let threads = match threads {
        0 => "all cores".to_string(),
        1 => "1 thread".to_string(),
        n => format!("{n} threads"),
    };
    msd_svg(&MsdPlot {
        title: format!("Error of D against wall time: {}", scene.name),
        x_label: format!("wall time (s, {threads})"),
        y_label: "error √(σ² + bias²) of D (length²/time)".to_string(),
        d_unit: "length²/time".to_string(),
        series,
        references: Vec::new(),
        fit: None,
        caption: study.notes.clone(),
    })
}
