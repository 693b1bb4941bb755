//! `stir._stir`: the native module of the Python package `stir` (PyO3, abi3).
//!
//! Glue only, as the binary's `src/cli` is: keyword arguments are written into a
//! [`RawScene`] and validated by the library's scene validator (so a bad value is the
//! validator's one-line error, under the keyword's name), the library's estimators and engine
//! run on a [`Driver`], and results come back as plain dicts of floats, ints and lists, which
//! `stir/__init__.py` turns into result objects with numpy arrays.
//!
//! Long calls release the GIL: the work runs on a thread of its own while the calling thread
//! waits with the GIL released, taking it back every [`POLL`] to run Python's signal handlers
//! (`PyErr_CheckSignals`: Ctrl-C raises `KeyboardInterrupt` and halts the driver) and the
//! progress callback. No signal handler is installed.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Duration;

use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use stir::cost;
use stir::driver::{Driver, Exec};
use stir::estimate::drr::{estimate_drr_on, DrrConfig, DrrError, DrrResult};
use stir::estimate::pdf::{PdfPredictConfig, PdfPredictParams, PdfPrediction};
use stir::estimate::scan::DrrRow;
use stir::estimate::split::{
    estimate_splits_on, CaptureChoice, CaptureWeights, SplitConfig, SplitResult,
};
use stir::model::Model;
use stir::scene::options::{front_name, parse_tumble, ModelOptions, DEFAULT_DENSITY};
use stir::scene::raw::{BcName, RawChain, RawNearField, RawQuantity, RawScene, RunLawName};
use stir::scene::{self, DrrStop, Scene};
use stir::stats::Estimate;
use stir::units::Kind;

pyo3::create_exception!(
    _stir,
    SceneError,
    PyValueError,
    "Bad input: a scene or a keyword argument out of range. The message is the library's one \
     line naming the source, the key (or keyword) and the allowed range."
);
pyo3::create_exception!(
    _stir,
    TooMuchWork,
    PyRuntimeError,
    "The estimated work or memory is beyond the limits of stir::cost; pass force=True to run \
     anyway."
);
pyo3::create_exception!(
    _stir,
    StirError,
    PyRuntimeError,
    "A run-time failure (an output folder that cannot be written, a thread pool that cannot \
     start)."
);

/// How often the waiting thread takes the GIL back to check signals and report progress.
const POLL: Duration = Duration::from_millis(100);

/// The stir version the scene files and manifests name (the library's; this crate has the
/// same version).
const STIR_VERSION: &str = env!("CARGO_PKG_VERSION");

/// The message of `e` with its causes, as the CLI prints them (`a: b: c`).
fn chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    text
}

fn scene_err(e: stir::scene::SceneError) -> PyErr {
    SceneError::new_err(chain(&e))
}

fn stir_err(e: impl std::error::Error + 'static) -> PyErr {
    StirError::new_err(chain(&e))
}

/// A cost refusal as `TooMuchWork`.
fn gate(estimate: &cost::WorkEstimate, force: bool, label: &str) -> PyResult<()> {
    cost::check(estimate, force, label).map_err(|e| {
        // The library's message, with the Python spelling of the override.
        TooMuchWork::new_err(e.to_string().replace("run with --force", "pass force=True"))
    })
}

// ---------------------------------------------------------------------------------------------
// Progress, interruption and the GIL.

/// Driver progress kept in atomics, read by the waiting thread.
#[derive(Default)]
struct Tracker {
    done: AtomicU64,
    total: AtomicU64,
}

impl stir::driver::Progress for Tracker {
    fn advance(&self, units: u64) {
        self.done.fetch_add(units, Ordering::Relaxed);
    }
    fn expect(&self, total: u64) {
        self.total.store(total, Ordering::Relaxed);
    }
}

impl Tracker {
    fn get(&self) -> (u64, u64) {
        (
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
        )
    }
}

/// Run `work` on a thread of its own with the GIL released; every [`POLL`] take the GIL back
/// to run Python's signal handlers and call `callback(done, total)` when the progress moved.
/// A raised exception (Ctrl-C's `KeyboardInterrupt`, or the callback's own) calls `halt`, waits
/// for the work to stop (units in flight finish) and is returned.
fn blocking<T: Send>(
    py: Python<'_>,
    tracker: &Tracker,
    callback: Option<&Bound<'_, PyAny>>,
    halt: &(dyn Fn() + Sync),
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    let finished = (Mutex::new(false), Condvar::new());
    let outcome = std::thread::scope(|s| {
        let fin = &finished;
        let handle = s.spawn(move || {
            // Flag the end even when `work` panics.
            struct Flag<'a>(&'a (Mutex<bool>, Condvar));
            impl Drop for Flag<'_> {
                fn drop(&mut self) {
                    if let Ok(mut f) = self.0 .0.lock() {
                        *f = true;
                    }
                    self.0 .1.notify_all();
                }
            }
            let _flag = Flag(fin);
            work()
        });
        let mut reported = None;
        let mut failure: Option<PyErr> = None;
        loop {
            let done = py.detach(|| {
                let (lock, cv) = fin;
                let Ok(guard) = lock.lock() else { return true };
                match cv.wait_timeout_while(guard, POLL, |f| !*f) {
                    Ok((g, _)) => *g,
                    Err(_) => true,
                }
            });
            if done {
                break;
            }
            if let Err(e) = py.check_signals() {
                failure = Some(e);
            } else if let Some(cb) = callback {
                let now = tracker.get();
                if reported != Some(now) {
                    reported = Some(now);
                    if let Err(e) = cb.call1(now) {
                        failure = Some(e);
                    }
                }
            }
            if let Some(e) = failure.take() {
                halt();
                // The units in flight finish; no other starts.
                let _ = py.detach(|| handle.join());
                return Err(e);
            }
        }
        let r = py
            .detach(|| handle.join())
            .map_err(|_| PyRuntimeError::new_err("stir: the computation panicked"))?;
        if let Some(cb) = callback {
            let now = tracker.get();
            if reported != Some(now) {
                cb.call1(now)?;
            }
        }
        Ok(r)
    });
    outcome
}

// ---------------------------------------------------------------------------------------------
// Keyword arguments.

/// The keyword arguments of one call, taken one by one; leftovers are a `TypeError`.
struct Kw<'py> {
    dict: Option<Bound<'py, PyDict>>,
    /// The call's label in error messages (`stir.drr()`).
    label: String,
}

impl<'py> Kw<'py> {
    fn new(kw: Option<&Bound<'py, PyDict>>, label: &str) -> Kw<'py> {
        Kw {
            dict: kw.cloned(),
            label: label.to_string(),
        }
    }

    /// The value of `key`, removed; `None` when absent or `None`.
    fn take(&self, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        let Some(d) = &self.dict else { return Ok(None) };
        let v = d.get_item(key)?;
        if v.is_some() {
            d.del_item(key)?;
        }
        Ok(v.filter(|v| !v.is_none()))
    }

    fn value_error(&self, key: &str, value: &Bound<'py, PyAny>, rule: &str) -> PyErr {
        let shown = value
            .repr()
            .map(|r| r.to_string())
            .unwrap_or_else(|_| "?".into());
        SceneError::new_err(format!("{}: {key} = {shown}: {rule}", self.label))
    }

    /// A length, time or density: a number (swimmer units, or the scene's) or a string with a
    /// unit (`"20um"`), checked by the validator.
    fn qty(&self, key: &str) -> PyResult<Option<RawQuantity>> {
        let Some(v) = self.take(key)? else {
            return Ok(None);
        };
        if v.is_instance_of::<PyString>() {
            return Ok(Some(RawQuantity::from_flag(&v.extract::<String>()?)));
        }
        if v.is_instance_of::<PyBool>() {
            return Err(self.value_error(key, &v, "must be a number or a string with a unit"));
        }
        match v.extract::<f64>() {
            Ok(x) => Ok(Some(RawQuantity::Num(x))),
            Err(_) => Err(self.value_error(key, &v, "must be a number or a string with a unit")),
        }
    }

    /// A plain number.
    fn num(&self, key: &str) -> PyResult<Option<f64>> {
        let Some(v) = self.take(key)? else {
            return Ok(None);
        };
        if v.is_instance_of::<PyBool>() {
            return Err(self.value_error(key, &v, "must be a number"));
        }
        v.extract::<f64>()
            .map(Some)
            .map_err(|_| self.value_error(key, &v, "must be a number"))
    }

    /// An integer count: an int, or a float of integral value (`1e6`).
    fn count(&self, key: &str) -> PyResult<Option<i64>> {
        let Some(v) = self.take(key)? else {
            return Ok(None);
        };
        let bad =
            |kw: &Kw<'py>| kw.value_error(key, &v, "must be an integer (forms: 1000000, 1e6)");
        if v.is_instance_of::<PyBool>() {
            return Err(bad(self));
        }
        if v.is_instance_of::<PyInt>() {
            return v
                .extract::<i64>()
                .map(Some)
                .map_err(|_| self.value_error(key, &v, "is too large for an integer count"));
        }
        if v.is_instance_of::<PyFloat>() {
            let x: f64 = v.extract()?;
            if x.is_finite() && x.fract() == 0.0 && x.abs() < 9.2e18 {
                return Ok(Some(x as i64));
            }
        }
        Err(bad(self))
    }

    fn string(&self, key: &str) -> PyResult<Option<String>> {
        let Some(v) = self.take(key)? else {
            return Ok(None);
        };
        v.extract::<String>()
            .map(Some)
            .map_err(|_| self.value_error(key, &v, "must be a string"))
    }

    fn flag(&self, key: &str) -> PyResult<bool> {
        Ok(match self.take(key)? {
            Some(v) => v.is_truthy()?,
            None => false,
        })
    }

    /// A list of quantities (or one).
    fn qty_list(&self, key: &str) -> PyResult<Option<Vec<RawQuantity>>> {
        let Some(v) = self.take(key)? else {
            return Ok(None);
        };
        let one = |x: &Bound<'py, PyAny>| -> PyResult<RawQuantity> {
            if x.is_instance_of::<PyString>() {
                return Ok(RawQuantity::from_flag(&x.extract::<String>()?));
            }
            if x.is_instance_of::<PyBool>() {
                return Err(self.value_error(key, x, "must be a number or a string with a unit"));
            }
            x.extract::<f64>()
                .map(RawQuantity::Num)
                .map_err(|_| self.value_error(key, x, "must be a number or a string with a unit"))
        };
        if v.is_instance_of::<PyString>() || v.extract::<f64>().is_ok() {
            return Ok(Some(vec![one(&v)?]));
        }
        let mut out = Vec::new();
        for x in v
            .try_iter()
            .map_err(|_| self.value_error(key, &v, "must be a number or a sequence of numbers"))?
        {
            out.push(one(&x?)?);
        }
        Ok(Some(out))
    }

    /// The callback `progress=` (a callable), if any.
    fn callback(&self) -> PyResult<Option<Bound<'py, PyAny>>> {
        match self.take("progress")? {
            Some(v) if v.is_callable() => Ok(Some(v)),
            Some(v) if !v.is_truthy()? => Ok(None),
            Some(v) => Err(PyTypeError::new_err(format!(
                "{}: progress = {}: must be a callable (done, total) -> None",
                self.label,
                v.repr()?
            ))),
            None => Ok(None),
        }
    }

    /// Every keyword taken.
    fn finish(&self) -> PyResult<()> {
        if let Some(d) = &self.dict {
            if let Some((k, _)) = d.iter().next() {
                return Err(PyTypeError::new_err(format!(
                    "{}: unexpected keyword argument {}",
                    self.label,
                    k.repr()?
                )));
            }
        }
        Ok(())
    }
}

/// Validate `raw` under `label` with keys renamed to the keywords that set them.
fn validate(raw: RawScene, label: &str) -> PyResult<Scene> {
    scene::validate::validate(raw, label)
        .map_err(|e| e.rename_key(|k| front_name(k, false).map(str::to_string)))
        .map_err(scene_err)
}

/// The model keywords shared by `drr`, `split`, `pdf` and `scan` (the binary's `ModelArgs`),
/// as the library's [`ModelOptions`].
fn model_options(kw: &Kw<'_>) -> PyResult<ModelOptions> {
    let run_law = match kw.string("run_law")?.as_deref() {
        None => None,
        Some("fixed") => Some(RunLawName::Fixed),
        Some("exponential") => Some(RunLawName::Exponential),
        Some("infinite") => Some(RunLawName::Infinite),
        Some(other) => {
            return Err(SceneError::new_err(format!(
                "{}: run_law = {other:?}: must be one of \"fixed\", \"exponential\", \"infinite\"",
                kw.label
            )))
        }
    };
    let tumble = match kw.string("tumble")? {
        None => None,
        Some(t) => Some(
            parse_tumble(&t)
                .map_err(|e| SceneError::new_err(format!("{}: tumble {e}", kw.label)))?,
        ),
    };
    let chain = match kw.take("chain")? {
        None => RawChain::Auto,
        Some(v) if v.extract::<String>().is_ok_and(|s| s == "auto") => RawChain::Auto,
        Some(v) => {
            kw.dict
                .as_ref()
                .map(|d| d.set_item("chain", &v))
                .transpose()?;
            match kw.count("chain")? {
                Some(n) => RawChain::Lags(n),
                None => RawChain::Auto,
            }
        }
    };
    Ok(ModelOptions {
        preset: kw.string("preset")?,
        beta: kw.num("beta")?,
        radius: kw.qty("radius")?,
        speed: kw.qty("speed")?,
        run_law,
        tumble,
        density: kw.qty("density")?,
        volume_fraction: kw.qty("volume_fraction")?,
        swimmers: kw.count("swimmers")?,
        exclusion: kw.qty("exclusion")?,
        samples: kw.count("samples")?,
        rel_error: kw.num("rel_error")?,
        max_samples: kw.count("max_samples")?,
        chain,
        seed: kw.count("seed")?,
        threads: kw.count("threads")?,
    })
}

fn bc_name(bc: Option<String>, label: &str) -> PyResult<BcName> {
    match bc.as_deref() {
        None | Some("unbounded") => Ok(BcName::Unbounded),
        Some("periodic") => Ok(BcName::Periodic),
        Some("antipodal") => Ok(BcName::Antipodal),
        Some(other) => Err(SceneError::new_err(format!(
            "{label}: bc = {other:?}: must be one of \"unbounded\", \"periodic\", \"antipodal\""
        ))),
    }
}

/// The estimator's configuration: straight swimmers are the `run_law` keyword's fault.
fn drr_config(scene: &Scene, label: &str) -> PyResult<DrrConfig> {
    DrrConfig::from_scene(scene).map_err(|e| match e {
        DrrError::InfiniteRuns => SceneError::new_err(format!(
            "{label}: run_law = \"infinite\": straight swimmers never reorient, so D_rr is not \
             defined; use run_law=\"fixed\" or \"exponential\" (or stir.run with a [measure.msd] scene)"
        )),
        DrrError::ThreadPool(e) => stir_err(e),
        e => SceneError::new_err(format!("{label}: {e}")),
    })
}

// ---------------------------------------------------------------------------------------------
// Results as dicts.

/// A standard error, `None` when undefined (fewer than two samples), as the CSV leaves it
/// empty.
fn se(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

fn est<'py>(d: &Bound<'py, PyDict>, name: &str, e: &Estimate) -> PyResult<()> {
    d.set_item(name, e.value)?;
    d.set_item(format!("{name}_stderr"), se(e.stderr))?;
    Ok(())
}

fn drr_dict<'py>(py: Python<'py>, cfg: &DrrConfig, r: &DrrResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let m = &cfg.model;
    est(&d, "ratio", &r.ratio)?;
    est(&d, "d", &r.d)?;
    est(&d, "single_run_ratio", &r.single_run_ratio)?;
    est(&d, "correlation_ratio", &r.correlation_ratio)?;
    d.set_item("d_bulk", r.d_bulk)?;
    d.set_item(
        "lag_ratios",
        r.lag_ratios.iter().map(|e| e.value).collect::<Vec<f64>>(),
    )?;
    d.set_item(
        "lag_ratios_stderr",
        r.lag_ratios
            .iter()
            .map(|e| {
                if e.stderr.is_finite() {
                    e.stderr
                } else {
                    f64::NAN
                }
            })
            .collect::<Vec<f64>>(),
    )?;
    d.set_item("chain", r.chain)?;
    d.set_item("samples", r.samples)?;
    d.set_item("runs", r.runs)?;
    d.set_item("excluded_runs", r.excluded_runs)?;
    d.set_item("wall_s", r.wall_s)?;
    d.set_item("warnings", r.warnings.clone())?;
    d.set_item("lam", m.run_law.mean())?;
    d.set_item("box", m.domain.side())?;
    d.set_item("bc", m.domain.boundary().name())?;
    d.set_item("run_law", m.run_law.name())?;
    d.set_item("tumble", m.tumble.label())?;
    d.set_item("beta", m.swimmer.beta)?;
    d.set_item("exclusion", m.exclusion)?;
    d.set_item("density", m.density)?;
    d.set_item("seed", cfg.exec.seed)?;
    Ok(d)
}

/// The split `r` of `cfg` (a point of `scene`), with `csv`: its row of `split.csv` (the text
/// of `stir split --csv`, with the physical columns when the scene has units).
fn split_dict<'py>(
    py: Python<'py>,
    scene: &Scene,
    cfg: &SplitConfig,
    r: &SplitResult,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let row = stir::measure::split_out::SplitRow::new(cfg, r);
    let csv = stir::measure::split_out::split_csv(&[row], scene.units).map_err(stir_err)?;
    d.set_item("csv", String::from_utf8_lossy(&csv).to_string())?;
    est(&d, "d_total", &r.d_total)?;
    est(&d, "d_rr", &r.d_rr)?;
    est(&d, "d_entr", &r.d_entr)?;
    est(&d, "residual", &r.residual)?;
    est(&d, "near_part", &r.near_part)?;
    d.set_item("chain", r.chain)?;
    d.set_item("samples", r.samples)?;
    d.set_item("near_runs", r.near_runs)?;
    d.set_item("trapped_runs", r.trapped_runs)?;
    d.set_item("steps", r.steps)?;
    d.set_item("inside_body", r.inside_body)?;
    est(&d, "d_ride", &r.d_ride)?;
    est(&d, "d_ride_lag", &r.d_ride_lag)?;
    d.set_item("capture", r.capture.capture)?;
    d.set_item("shell", r.capture.shell)?;
    d.set_item("shell_width", r.capture.shell_width)?;
    d.set_item("capture_drawn", r.capture_drawn)?;
    d.set_item("capture_runs", r.capture_runs)?;
    d.set_item("capture_steps", r.capture_steps)?;
    d.set_item("wall_s", r.wall_s)?;
    d.set_item("beta", cfg.model.swimmer.beta)?;
    d.set_item("lam", cfg.model.run_law.mean())?;
    d.set_item("near_radius", cfg.near_radius)?;
    d.set_item("tolerance", cfg.tolerance)?;
    d.set_item("seed", cfg.exec.seed)?;
    Ok(d)
}

fn pdf_dict<'py>(py: Python<'py>, p: &PdfPrediction) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let mut cols: [Vec<f64>; 6] = Default::default();
    // Values below the inversion's floor are masked (`p_x_below_floor`, `density_below_floor`)
    // and stored as 0 under the mask, never as the number the inversion gave.
    let (mut p_below, mut d_below) = (Vec::new(), Vec::new());
    for tp in &p.times {
        for r in &tp.rows {
            let (pe, de) = (r.exceed_resolved(), r.density_resolved());
            cols[0].push(tp.t);
            cols[1].push(r.x);
            cols[2].push(pe.map_or(0.0, |e| e.value));
            cols[3].push(pe.map_or(0.0, |e| e.stderr));
            cols[4].push(de.map_or(0.0, |e| e.value));
            cols[5].push(de.map_or(0.0, |e| e.stderr));
            p_below.push(pe.is_none());
            d_below.push(de.is_none());
        }
    }
    for (name, c) in ["t", "x", "p_x", "p_x_stderr", "density", "density_stderr"]
        .iter()
        .zip(cols)
    {
        d.set_item(*name, c)?;
    }
    d.set_item("p_x_below_floor", p_below)?;
    d.set_item("density_below_floor", d_below)?;
    d.set_item("floor", stir::estimate::pdf::P_FLOOR)?;
    let times = PyList::empty(py);
    for tp in &p.times {
        let t = PyDict::new(py);
        t.set_item("t", tp.t)?;
        est(&t, "var_x", &tp.var_x)?;
        t.set_item("q", tp.q.clone())?;
        t.set_item(
            "log_phi",
            tp.log_phi.iter().map(|e| e.value).collect::<Vec<f64>>(),
        )?;
        t.set_item(
            "log_phi_stderr",
            tp.log_phi.iter().map(|e| e.stderr).collect::<Vec<f64>>(),
        )?;
        t.set_item("samples", tp.samples)?;
        t.set_item("runs", tp.runs)?;
        t.set_item("excluded_runs", tp.excluded_runs)?;
        times.append(t)?;
    }
    d.set_item("times", times)?;
    d.set_item("wall_s", p.wall_s)?;
    Ok(d)
}

// ---------------------------------------------------------------------------------------------
// The estimators.

/// Run the D_rr estimate of `cfg` (interruptible, GIL released).
fn run_drr(py: Python<'_>, cfg: &DrrConfig, cb: Option<&Bound<'_, PyAny>>) -> PyResult<DrrResult> {
    let tracker = Tracker::default();
    let d = Driver::new(cfg.exec.threads)
        .map_err(stir_err)?
        .progress(&tracker);
    d.expect(cost::drr_blocks(cfg));
    blocking(py, &tracker, cb, &|| d.halt(), || {
        estimate_drr_on(cfg, &d, 0)
    })
}

fn run_splits(
    py: Python<'_>,
    configs: &[SplitConfig],
    cb: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<SplitResult>> {
    let tracker = Tracker::default();
    let threads = configs.first().map_or(0, |c| c.exec.threads);
    let d = Driver::new(threads).map_err(stir_err)?.progress(&tracker);
    // Each point has a block range of its own (as `stir run`'s sweep: the points' random
    // streams differ).
    let per = configs.first().map_or(0, |c| cost::stop_blocks(&c.stop));
    d.expect(per.saturating_mul(configs.len() as u64));
    blocking(py, &tracker, cb, &|| d.halt(), || {
        estimate_splits_on(configs, &d)
    })
}

/// The capture weights of `split`'s keywords `capture`, `shell`, `shell_width` (each missing
/// one the point's default), checked by the rules of `stir split --capture/--shell/--shell-width`;
/// none given: [`CaptureChoice::Auto`], as the binary without those flags.
fn capture_choice(
    cfg: &SplitConfig,
    (capture, shell, shell_width): (Option<f64>, Option<f64>, Option<f64>),
    label: &str,
) -> PyResult<CaptureChoice> {
    if capture.is_none() && shell.is_none() && shell_width.is_none() {
        return Ok(CaptureChoice::Auto);
    }
    let auto = stir::estimate::split::capture_weights(cfg);
    let w = CaptureWeights {
        capture: capture.unwrap_or(auto.capture),
        shell: shell.unwrap_or(auto.shell),
        shell_width: shell_width.unwrap_or(auto.shell_width),
    };
    let max = CaptureWeights::MAX_TOTAL;
    let bad = |key: &str, v: f64, rule: &str| {
        SceneError::new_err(format!(
            "{label}: {key} = {}: {rule}",
            stir::scene::error::fmt_num(v)
        ))
    };
    if !(0.0..=max).contains(&w.capture) {
        return Err(bad("capture", w.capture, "must be a number in [0, 0.9]"));
    }
    if !(0.0..=max).contains(&w.shell) {
        return Err(bad("shell", w.shell, "must be a number in [0, 0.9]"));
    }
    if w.capture + w.shell > max {
        return Err(bad(
            "shell",
            w.shell,
            "must be at most 0.9 minus capture (the radial components keep a tenth)",
        ));
    }
    if !(w.shell_width > 0.0 && w.shell_width < 1.0) {
        return Err(bad(
            "shell_width",
            w.shell_width,
            "must be a number in (0, 1)",
        ));
    }
    Ok(CaptureChoice::Weights(w))
}

/// `stir.drr(**kw)`: the fast D_rr estimate (see `stir/__init__.py` for the keywords).
#[pyfunction]
#[pyo3(signature = (**kw))]
fn drr<'py>(py: Python<'py>, kw: Option<&Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyDict>> {
    let label = "stir.drr()";
    let kw = Kw::new(kw.map(|d| d.copy()).transpose()?.as_ref(), label);
    let model = model_options(&kw)?;
    let lam = kw.qty("lam")?;
    let bc = bc_name(kw.string("bc")?, label)?;
    let side = kw.qty("box")?;
    let force = kw.flag("force")?;
    let cb = kw.callback()?;
    kw.finish()?;
    let raw = model.raw_scene("drr", model.run_length(lam), bc, side);
    let scene = validate(raw, label)?;
    let cfg = drr_config(&scene, label)?;
    gate(&cost::estimate_drr(&cfg), force, label)?;
    let r = run_drr(py, &cfg, cb.as_ref())?;
    let d = drr_dict(py, &cfg, &r)?;
    d.set_item(
        "csv",
        String::from_utf8_lossy(&drr_csv(&scene, &cfg, &r)?).to_string(),
    )?;
    Ok(d)
}

/// `drr.csv`'s bytes (the CLI's `stir drr --csv`), with the physical columns when the scene
/// has units.
fn drr_csv(scene: &Scene, cfg: &DrrConfig, r: &DrrResult) -> PyResult<Vec<u8>> {
    let csv = stir::output::csv_of(&[DrrRow::new(cfg, r)]).map_err(stir_err)?;
    match scene.units {
        None => Ok(csv),
        Some(u) => u.drr_csv(&[r], &csv).map_err(stir_err),
    }
}

/// `stir.split(**kw)`: the entrainment–reorientation split in open space.
#[pyfunction]
#[pyo3(signature = (**kw))]
fn split<'py>(py: Python<'py>, kw: Option<&Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyDict>> {
    let label = "stir.split()";
    let kw = Kw::new(kw.map(|d| d.copy()).transpose()?.as_ref(), label);
    let model = model_options(&kw)?;
    let lam = kw.qty("lam")?;
    let near_radius = kw.qty("near_radius")?;
    let tolerance = kw.num("tolerance")?;
    let weights = (kw.num("capture")?, kw.num("shell")?, kw.num("shell_width")?);
    let force = kw.flag("force")?;
    let cb = kw.callback()?;
    kw.finish()?;
    let lambda = model.run_length(lam);
    let mut raw = model.raw_scene("split", lambda, BcName::Unbounded, None);
    raw.effects.near_field = Some(RawNearField {
        radius: near_radius,
        tolerance,
    });
    let scene = validate(raw, label)?;
    let mut cfg = SplitConfig::from_scene(&scene);
    cfg.capture = capture_choice(&cfg, weights, label)?;
    gate(&cost::estimate_split(&cfg, 1), force, label)?;
    let configs = [cfg];
    let r = run_splits(py, &configs, cb.as_ref())?;
    let r = r
        .first()
        .ok_or_else(|| StirError::new_err("the split gave no result"))?;
    split_dict(py, &scene, &configs[0], r)
}

/// `stir.pdf(**kw)`: the time-free prediction of the displacement distribution.
#[pyfunction]
#[pyo3(signature = (**kw))]
fn pdf<'py>(py: Python<'py>, kw: Option<&Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyDict>> {
    let label = "stir.pdf()";
    let kw = Kw::new(kw.map(|d| d.copy()).transpose()?.as_ref(), label);
    let mut model = model_options(&kw)?;
    let lam = kw.qty("lam")?;
    let side = kw.qty("box")?;
    let t = kw.qty_list("t")?;
    let x = kw.qty_list("x")?;
    let horizon = kw.qty("horizon")?;
    let force = kw.flag("force")?;
    let cb = kw.callback()?;
    kw.finish()?;
    let Some(t) = t.filter(|t| !t.is_empty()) else {
        return Err(SceneError::new_err(format!(
            "{label}: t: at least one output time is required (time, ≥ 0)"
        )));
    };
    // As `stir pdf`: the density is 1e-6 unless given, samples 2e5 unless given.
    if !model.has_suspension() {
        model.density = Some(DEFAULT_DENSITY.into());
    }
    model.samples = Some(model.samples.unwrap_or(DEFAULT_PDF_SAMPLES));
    model.rel_error = None;
    let (bc, side) = match side {
        Some(l) => (BcName::Periodic, Some(l)),
        None => (BcName::Unbounded, None),
    };
    let raw = model.raw_scene("pdf", model.run_length(lam), bc, side);
    let scene = validate(raw, label)?;
    let values = |key: &str, v: &[RawQuantity], kind: Kind| -> PyResult<Vec<f64>> {
        v.iter()
            .map(|q| scene::validate::quantity_in(scene.units, q, kind, label, key))
            .collect::<Result<Vec<f64>, _>>()
            .map_err(scene_err)
    };
    let mut times = values("t", &t, Kind::Time)?;
    for &t in &times {
        if !(t.is_finite() && (0.0..=1e12).contains(&t)) {
            return Err(SceneError::new_err(format!(
                "{label}: t = {t}: each time must be a finite number in [0, 1e12]"
            )));
        }
    }
    times.sort_by(f64::total_cmp);
    times.dedup();
    let t_last = *times.last().unwrap_or(&0.0);
    let horizon = match &horizon {
        Some(h) => values("horizon", std::slice::from_ref(h), Kind::Time)?[0],
        None => t_last,
    };
    if !(horizon.is_finite() && horizon >= t_last && horizon <= 1e12) {
        return Err(SceneError::new_err(format!(
            "{label}: horizon = {horizon}: must be a finite number ≥ the last t (and ≤ 1e12)"
        )));
    }
    let thresholds = match &x {
        Some(x) => {
            let xs = values("x", x, Kind::Length)?;
            if let Some(x) = xs
                .iter()
                .find(|x| !(x.is_finite() && **x > 0.0 && **x <= 1e12))
            {
                return Err(SceneError::new_err(format!(
                    "{label}: x = {x}: each threshold must be a finite number in (0, 1e12]"
                )));
            }
            Some(xs)
        }
        None => None,
    };
    let samples = match scene.measures.drr.map(|d| d.stop) {
        Some(DrrStop::Samples(n)) => n,
        _ => DEFAULT_PDF_SAMPLES as u64,
    };
    let cfg = PdfPredictConfig {
        model: Model::from_scene(&scene),
        params: PdfPredictParams {
            times,
            horizon,
            near: None,
            samples,
            thresholds,
        },
        exec: Exec::from_scene(&scene),
    };
    stir::estimate::pdf::check(&cfg).map_err(|e| SceneError::new_err(format!("{label}: {e}")))?;
    gate(&cost::estimate_pdf_predict(&cfg), force, label)?;
    let tracker = Tracker::default();
    let d = Driver::new(cfg.exec.threads)
        .map_err(stir_err)?
        .progress(&tracker);
    d.expect(stir::estimate::pdf::units(&cfg));
    let p = blocking(py, &tracker, cb.as_ref(), &|| d.halt(), || {
        stir::estimate::pdf::predict_on(&cfg, &d)
    })?
    .ok_or_else(|| StirError::new_err("the prediction was interrupted before every block ran"))?;
    pdf_dict(py, &p)
}

/// `stir.scan(**kw)`: D/D_bulk against λ/L (boxes) or λ (open space), as `stir scan`.
#[pyfunction]
#[pyo3(signature = (**kw))]
fn scan<'py>(py: Python<'py>, kw: Option<&Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyDict>> {
    use stir::scene::error::fmt_num;
    use stir::scene::raw::{RawScan, RawTimes};
    let label = "stir.scan()";
    let kw = Kw::new(kw.map(|d| d.copy()).transpose()?.as_ref(), label);
    let model = model_options(&kw)?;
    let boxes = kw.qty_list("box")?.unwrap_or_default();
    let bcs: Vec<BcName> = match kw.take("bc")? {
        None => vec![BcName::Periodic, BcName::Antipodal],
        Some(v) => {
            let names: Vec<String> = if v.is_instance_of::<PyString>() {
                vec![v.extract()?]
            } else {
                v.extract()
                    .map_err(|_| kw.value_error("bc", &v, "must be a name or a list of names"))?
            };
            names
                .into_iter()
                .map(|n| bc_name(Some(n), label))
                .collect::<PyResult<_>>()?
        }
    };
    let values: Option<Vec<f64>> = match kw.take("values")? {
        None => None,
        Some(v) => Some(
            v.extract()
                .map_err(|_| kw.value_error("values", &v, "must be a sequence of numbers"))?,
        ),
    };
    let from = kw.num("x_from")?;
    let to = kw.num("x_to")?;
    let points = kw.count("points")?;
    let force = kw.flag("force")?;
    let cb = kw.callback()?;
    kw.finish()?;
    let listed = values.is_some();
    let grid = match values {
        Some(v) => {
            if from.is_some() || to.is_some() || points.is_some() {
                return Err(SceneError::new_err(format!(
                    "{label}: values: give either values or x_from/x_to/points, not both"
                )));
            }
            RawTimes::list(&v)
        }
        None => {
            // The defaults and checks of `stir scan --from/--to/--points`.
            let (from, to, points) = (
                from.unwrap_or(0.01),
                to.unwrap_or(10.0),
                points.unwrap_or(13),
            );
            if !(from.is_finite() && from > 0.0) {
                return Err(SceneError::new_err(format!(
                    "{label}: x_from = {}: must be a finite number > 0",
                    fmt_num(from)
                )));
            }
            if !(to.is_finite() && to >= from) {
                return Err(SceneError::new_err(format!(
                    "{label}: x_to = {}: must be a finite number ≥ x_from = {}",
                    fmt_num(to),
                    fmt_num(from)
                )));
            }
            if !(1..=scene::validate::MAX_GRID_POINTS).contains(&points) {
                return Err(SceneError::new_err(format!(
                    "{label}: points = {points}: must be an integer in [1, {}]",
                    scene::validate::MAX_GRID_POINTS
                )));
            }
            RawTimes::log(from, to, points)
        }
    };
    let boxed = !boxes.is_empty();
    // The run length is a placeholder every point replaces; infinite runs have none.
    let lambda = (model.run_law != Some(RunLawName::Infinite)).then_some(1.0.into());
    let (bc, side) = if boxed {
        (
            bcs.first().copied().unwrap_or(BcName::Periodic),
            Some(boxes[0].clone()),
        )
    } else {
        (BcName::Unbounded, None)
    };
    let mut raw = model.raw_scene("scan", lambda, bc, side);
    raw.measure.scan = Some(if boxed {
        RawScan {
            lambda_over_box: Some(grid),
            boxes: Some(boxes),
            bcs: Some(bcs),
            lambda: None,
        }
    } else {
        RawScan {
            lambda: Some(grid),
            ..Default::default()
        }
    });
    let scene = validate(raw, label).map_err(|e| grid_key(e, listed, from, to))?;
    let sweep = scene
        .measures
        .scan
        .clone()
        .ok_or_else(|| StirError::new_err("the sweep is missing after validation"))?;
    let base = drr_config(&scene, label)?;
    gate(&cost::estimate_sweep(&base, &sweep), force, label)?;
    let results = run_sweep(py, &base, &sweep, cb.as_ref())?;
    scan_dict(py, &sweep, &results)
}

/// A validator error about the grid under the keyword that set it: `values`, or `x_from` or
/// `x_to` when the value is that end of the grid (as `stir scan` names `--from`/`--to`; the
/// limits are monotone in λ, so a point inside the grid breaks none that its ends keep).
fn grid_key(e: PyErr, listed: bool, from: Option<f64>, to: Option<f64>) -> PyErr {
    use stir::scene::error::fmt_num;
    let text = Python::attach(|py| e.value(py).to_string());
    let grid = "values/x_from/x_to/points = ";
    let Some(at) = text.find(grid) else { return e };
    let rest = &text[at + grid.len()..];
    let key = if listed {
        Some("values")
    } else {
        let value = rest.split(':').next().unwrap_or("");
        [
            ("x_to", to.unwrap_or(10.0)),
            ("x_from", from.unwrap_or(0.01)),
        ]
        .into_iter()
        .find(|(_, x)| fmt_num(*x) == value)
        .map(|(k, _)| k)
    };
    match key {
        Some(key) => SceneError::new_err(format!("{}{key} = {rest}", &text[..at])),
        None => e,
    }
}

/// Run the sweep `sweep` of `base` (interruptible, GIL released), as `stir scan` runs it.
fn run_sweep(
    py: Python<'_>,
    base: &DrrConfig,
    sweep: &stir::scene::Sweep,
    cb: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<(DrrConfig, DrrResult)>> {
    let tracker = Tracker::default();
    let d = Driver::new(base.exec.threads)
        .map_err(stir_err)?
        .progress(&tracker);
    d.expect(cost::sweep_blocks(base, sweep));
    blocking(py, &tracker, cb, &|| d.halt(), || {
        stir::estimate::scan::run_sweep_on(base, sweep, &d)
    })
}

/// A sweep's results as columns, and `scan.csv`'s text.
fn scan_dict<'py>(
    py: Python<'py>,
    sweep: &stir::scene::Sweep,
    results: &[(DrrConfig, DrrResult)],
) -> PyResult<Bound<'py, PyDict>> {
    let boxed = matches!(sweep, stir::scene::Sweep::Boxes { .. });
    let rows: Vec<DrrRow> = results.iter().map(|(c, r)| DrrRow::new(c, r)).collect();
    let out = PyDict::new(py);
    // The abscissa of `stir scan`'s plot: λ/L in boxes, λ/a in open space.
    let x: Vec<f64> = results
        .iter()
        .map(|(c, _)| {
            let m = &c.model;
            match m.domain.side() {
                Some(l) if boxed => m.run_law.mean() / l,
                _ => m.run_law.mean() / m.swimmer.radius,
            }
        })
        .collect();
    out.set_item("x", x)?;
    let col = |f: &dyn Fn(&DrrRow) -> f64| -> Vec<f64> { rows.iter().map(f).collect() };
    let nan = |x: Option<f64>| x.unwrap_or(f64::NAN);
    out.set_item("lam", col(&|r| r.lambda))?;
    out.set_item("box", col(&|r| r.box_side.unwrap_or(f64::INFINITY)))?;
    out.set_item(
        "bc",
        rows.iter().map(|r| r.bc.clone()).collect::<Vec<String>>(),
    )?;
    out.set_item("ratio", col(&|r| r.ratio))?;
    out.set_item("ratio_stderr", col(&|r| nan(r.ratio_stderr)))?;
    out.set_item("single_run_ratio", col(&|r| r.single_run_ratio))?;
    out.set_item(
        "single_run_ratio_stderr",
        col(&|r| nan(r.single_run_ratio_stderr)),
    )?;
    out.set_item("d", col(&|r| r.d))?;
    out.set_item("d_stderr", col(&|r| nan(r.d_stderr)))?;
    out.set_item("d_bulk", col(&|r| r.d_bulk))?;
    out.set_item("chain", rows.iter().map(|r| r.chain).collect::<Vec<u32>>())?;
    out.set_item(
        "samples",
        rows.iter().map(|r| r.samples).collect::<Vec<u64>>(),
    )?;
    out.set_item("wall_s", col(&|r| r.wall_s))?;
    let csv = stir::output::csv_of(&rows).map_err(stir_err)?;
    out.set_item("csv", String::from_utf8_lossy(&csv).to_string())?;
    Ok(out)
}

/// Samples per output time of `stir.pdf` by default (as `stir pdf`).
const DEFAULT_PDF_SAMPLES: i64 = 200_000;

// ---------------------------------------------------------------------------------------------
// Scenes and runs.

/// A validated scene (schema v1). Build it with `Scene.from_toml`, `Scene.from_dict` or
/// `stir.quickstart()`.
#[pyclass(name = "Scene", module = "stir._stir", frozen)]
#[derive(Clone)]
struct PyScene {
    inner: Scene,
}

/// The label of the embedded quickstart scene (as the binary names it).
const EMBEDDED: &str = "scenarios/quickstart.toml (embedded)";
/// The scene `stir run` uses when no file is given.
const QUICKSTART: &str = include_str!("../../scenarios/quickstart.toml");

#[pymethods]
impl PyScene {
    /// Parse and validate TOML text; `label` names it in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, label = "<string>"))]
    fn from_toml_text(text: &str, label: &str) -> PyResult<PyScene> {
        scene::parse_str(text, label)
            .map(|inner| PyScene { inner })
            .map_err(scene_err)
    }

    /// Read and validate the scene file at `path`.
    #[staticmethod]
    fn from_toml_file(path: PathBuf) -> PyResult<PyScene> {
        scene::load(&path)
            .map(|inner| PyScene { inner })
            .map_err(scene_err)
    }

    /// Validate a scene given as nested dicts (the TOML tables), labelled `label`.
    #[staticmethod]
    #[pyo3(signature = (tables, label = "<dict>"))]
    fn from_dict(tables: &Bound<'_, PyDict>, label: &str) -> PyResult<PyScene> {
        let table = to_table(tables, label, "")?;
        let text = toml::to_string(&table)
            .map_err(|e| SceneError::new_err(format!("{label}: cannot be written as TOML: {e}")))?;
        Self::from_toml_text(&text, label)
    }

    /// The resolved scene as TOML, every default written out; it parses back to an equal
    /// scene.
    fn to_toml(&self) -> String {
        scene::to_toml(&self.inner, STIR_VERSION)
    }

    /// A copy with `[run] seed` and `threads` replaced (checked by the scene's rules).
    #[pyo3(signature = (seed = None, threads = None))]
    fn with_run(&self, seed: Option<i64>, threads: Option<i64>) -> PyResult<PyScene> {
        let mut inner = self.inner.clone();
        inner.settings =
            scene::validate::override_run(inner.settings, seed, threads, "Scene.with_run()")
                .map_err(scene_err)?;
        Ok(PyScene { inner })
    }

    /// `name`.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// `[run] seed`.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.settings.seed
    }

    /// `[run] threads` (0 = all cores).
    #[getter]
    fn threads(&self) -> usize {
        self.inner.settings.threads
    }

    /// The `[measure.*]` tables the scene has.
    #[getter]
    fn measures(&self) -> Vec<&'static str> {
        let m = &self.inner.measures;
        let mut v = Vec::new();
        if m.drr.is_some() {
            v.push("drr");
        }
        if m.scan.is_some() {
            v.push("scan");
        }
        if m.split.is_some() {
            v.push("split");
        }
        if m.msd.is_some() {
            v.push("msd");
        }
        v
    }

    fn __eq__(&self, other: &PyScene) -> bool {
        self.inner == other.inner
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene(name={:?}, measures={:?}, seed={})",
            self.inner.name,
            self.measures(),
            self.inner.settings.seed
        )
    }
}

/// Nested dicts as a TOML table (keys must be strings; values numbers, strings, booleans,
/// lists and dicts).
fn to_table(d: &Bound<'_, PyDict>, label: &str, path: &str) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in d.iter() {
        let k: String = k
            .extract()
            .map_err(|_| SceneError::new_err(format!("{label}: {path}: keys must be strings")))?;
        let key = if path.is_empty() {
            k.clone()
        } else {
            format!("{path}.{k}")
        };
        t.insert(k, to_value(&v, label, &key)?);
    }
    Ok(t)
}

fn to_value(v: &Bound<'_, PyAny>, label: &str, key: &str) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return Ok(toml::Value::Table(to_table(d, label, key)?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut a = Vec::new();
        for x in v.try_iter()? {
            a.push(to_value(&x?, label, key)?);
        }
        return Ok(toml::Value::Array(a));
    }
    Err(SceneError::new_err(format!(
        "{label}: {key}: a {} is not a TOML value (use numbers, strings, booleans, lists, dicts)",
        v.get_type().name()?
    )))
}

/// `stir.quickstart()`: the embedded quickstart scene (`scenarios/quickstart.toml`).
#[pyfunction]
fn quickstart() -> PyResult<PyScene> {
    PyScene::from_toml_text(QUICKSTART, EMBEDDED)
}

/// `stir.run(scene, **kw)`: every measure of a scene (`[measure.scan]`, `[measure.drr]`,
/// `[measure.split]`, `[measure.msd]`); writes the output set into `out` when given.
#[pyfunction]
#[pyo3(signature = (scene, **kw))]
fn run<'py>(
    py: Python<'py>,
    scene: &PyScene,
    kw: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let label = "stir.run()";
    let kw = Kw::new(kw.map(|d| d.copy()).transpose()?.as_ref(), label);
    let out_dir: Option<PathBuf> = match kw.take("out")? {
        Some(v) => Some(v.extract()?),
        None => None,
    };
    let overwrite = kw.flag("overwrite")?;
    let seed = kw.count("seed")?;
    let threads = kw.count("threads")?;
    let force = kw.flag("force")?;
    let cb = kw.callback()?;
    kw.finish()?;
    let mut scene = scene.inner.clone();
    scene.settings =
        scene::validate::override_run(scene.settings, seed, threads, label).map_err(scene_err)?;
    let m = &scene.measures;
    // As `stir run`: [measure.drr] gives the stopping rule and chain of every point of a
    // [measure.scan] sweep, and is not run alone when the scene has one.
    let base = match (&m.scan, &m.drr) {
        (None, None) => None,
        _ => Some(drr_config(&scene, label)?),
    };
    let (scan_cfg, drr_cfg) = match (&m.scan, base) {
        (Some(sweep), Some(base)) => (Some((base, sweep.clone())), None),
        (_, base) => (None, base),
    };
    let split_cfgs = m
        .split
        .as_ref()
        .map(|_| stir::estimate::split::configs_of_scene(&scene));
    let mut work = cost::estimate_scene(&scene);
    if let Some(configs @ [first, ..]) = split_cfgs.as_deref() {
        work = work.plus(cost::estimate_split(first, configs.len()));
    }
    gate(&work, force, label)?;
    let mut out = match &out_dir {
        Some(dir) => Some(stir::output::OutputSet::open_with(dir, overwrite).map_err(stir_err)?),
        None => None,
    };
    let result = PyDict::new(py);
    result.set_item("name", scene.name.clone())?;
    result.set_item("seed", scene.settings.seed)?;
    if let Some((base, sweep)) = &scan_cfg {
        let results = run_sweep(py, base, sweep, cb.as_ref())?;
        let d = scan_dict(py, sweep, &results)?;
        if let Some(o) = out.as_mut() {
            stir::measure::drr_out::stage_scan(o, sweep, &results).map_err(stir_err)?;
        }
        result.set_item("scan", d)?;
    }
    if let Some(cfg) = &drr_cfg {
        let r = run_drr(py, cfg, cb.as_ref())?;
        if let Some(o) = out.as_mut() {
            stir::measure::drr_out::stage_drr(&scene, cfg, &r, o).map_err(stir_err)?;
        }
        result.set_item("drr", drr_dict(py, cfg, &r)?)?;
    }
    if let Some(configs) = &split_cfgs {
        let list = PyList::empty(py);
        let results = run_splits(py, configs, cb.as_ref())?;
        for (cfg, r) in configs.iter().zip(&results) {
            list.append(split_dict(py, &scene, cfg, r)?)?;
        }
        if let Some(o) = out.as_mut() {
            stir::measure::split_out::stage_splits(&scene, configs, &results, o)
                .map_err(stir_err)?;
        }
        result.set_item("split", list)?;
    }
    if m.msd.is_some() {
        let r = run_msd(py, &scene, cb.as_ref())?;
        if let Some(o) = out.as_mut() {
            stir::measure::stage_outputs(&scene, &r, o).map_err(stir_err)?;
        }
        result.set_item("msd", msd_dict(py, &r)?)?;
    } else if let Some(o) = out.as_mut() {
        let toml = scene::to_toml(&scene, STIR_VERSION);
        o.write("scene.toml", toml.as_bytes()).map_err(stir_err)?;
    }
    if let Some(o) = out {
        let toml = scene::to_toml(&scene, STIR_VERSION);
        o.commit(&stir::output::manifest(
            &scene.name,
            scene.settings.seed,
            &toml,
        ))
        .map_err(stir_err)?;
    }
    Ok(result)
}

/// `[measure.msd]` of `scene` on the engine: a realization in flight when Ctrl-C comes
/// finishes (the engine's event loop watches only the binary's signal flag); none starts
/// after it.
fn run_msd(
    py: Python<'_>,
    scene: &Scene,
    cb: Option<&Bound<'_, PyAny>>,
) -> PyResult<stir::engine::MsdResult> {
    let msd = scene
        .measures
        .msd
        .as_ref()
        .ok_or_else(|| SceneError::new_err("the scene has no [measure.msd]"))?;
    let spec = stir::engine::RunRange {
        seed: scene.settings.seed,
        threads: scene.settings.threads,
        quiet: true,
        range: 0..msd.realizations,
    };
    let sup = stir::engine::Supervisor::new(&scene.name);
    let stop = AtomicBool::new(false);
    let tracker = Tracker::default();
    stir::driver::Progress::expect(&tracker, msd.realizations);
    let on_done = |_: &stir::engine::RealizationSums, _: f64| {
        stir::driver::Progress::advance(&tracker, 1);
        if stop.load(Ordering::Relaxed) {
            Err(())
        } else {
            Ok(())
        }
    };
    let run = blocking(
        py,
        &tracker,
        cb,
        &|| stop.store(true, Ordering::Relaxed),
        || stir::engine::run_supervised(scene, &spec, &sup, &stir::driver::Silent, on_done),
    )?
    .map_err(|e| SceneError::new_err(e.to_string()))?;
    let per = run.done.into_iter().map(|(s, _)| s).collect();
    Ok(stir::engine::MsdResult::assemble(run.meta, per))
}

fn msd_dict<'py>(py: Python<'py>, r: &stir::engine::MsdResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let col = |f: &dyn Fn(&stir::engine::MsdPoint) -> f64| -> Vec<f64> {
        r.points.iter().map(f).collect()
    };
    d.set_item("t", col(&|p| p.t))?;
    d.set_item("msd", col(&|p| p.msd))?;
    d.set_item("msd_stderr", col(&|p| p.msd_stderr.unwrap_or(f64::NAN)))?;
    d.set_item("msd_x", col(&|p| p.msd_x))?;
    d.set_item("msd_y", col(&|p| p.msd_y))?;
    d.set_item("msd_z", col(&|p| p.msd_z))?;
    d.set_item(
        "samples",
        r.points.iter().map(|p| p.samples).collect::<Vec<u64>>(),
    )?;
    let fit = |f: &Option<stir::engine::DiffusivityFit>| -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(f) = f else { return Ok(None) };
        let x = PyDict::new(py);
        x.set_item("d", f.d)?;
        x.set_item("d_stderr", f.d_stderr)?;
        x.set_item("intercept", f.intercept)?;
        x.set_item("t_min", f.t_min)?;
        x.set_item("t_max", f.t_max)?;
        x.set_item("points", f.points)?;
        Ok(Some(x))
    };
    d.set_item("fit", fit(&r.fit)?)?;
    let effects = PyDict::new(py);
    for (name, f) in &r.effect_fits {
        effects.set_item(name, fit(f)?)?;
    }
    d.set_item("effect_fits", effects)?;
    d.set_item("d_bulk", r.meta.d_bulk)?;
    d.set_item("ratio", r.ratio())?;
    d.set_item("ratio_stderr", r.ratio_stderr())?;
    d.set_item("realizations", r.realizations)?;
    d.set_item("planned", r.meta.planned)?;
    d.set_item("wall_s", r.meta.wall_s)?;
    d.set_item("side", r.meta.side)?;
    d.set_item("swimmers", r.meta.swimmers)?;
    d.set_item("tracers", r.meta.tracers)?;
    let counters: BTreeMap<String, u64> = r.counters.0.clone();
    d.set_item("counters", counters)?;
    d.set_item("summary", r.summary_text())?;
    Ok(d)
}

// ---------------------------------------------------------------------------------------------
// Straight passes (`stir pass`).

/// A list of plain numbers (or one).
fn num_list(kw: &Kw<'_>, key: &str) -> PyResult<Vec<f64>> {
    let Some(v) = kw.take(key)? else {
        return Ok(Vec::new());
    };
    let one = |x: &Bound<'_, PyAny>| -> PyResult<f64> {
        if x.is_instance_of::<PyBool>() || x.is_instance_of::<PyString>() {
            return Err(kw.value_error(key, x, "must be a number or a sequence of numbers"));
        }
        x.extract::<f64>()
            .map_err(|_| kw.value_error(key, x, "must be a number or a sequence of numbers"))
    };
    if v.is_instance_of::<PyString>() || v.extract::<f64>().is_ok() {
        return Ok(vec![one(&v)?]);
    }
    let mut out = Vec::new();
    for x in v
        .try_iter()
        .map_err(|_| kw.value_error(key, &v, "must be a number or a sequence of numbers"))?
    {
        out.push(one(&x?)?);
    }
    Ok(out)
}

/// `stir.straight_pass(**kw)`: the CLI's `stir pass` (one straight pass per `rho`, and with
/// `drift=True` the drift volume and entrainment integral), the same library calls.
#[pyfunction]
#[pyo3(signature = (**kw))]
fn straight_pass<'py>(
    py: Python<'py>,
    kw: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    use stir::kernel::near_field::{
        drift_integrals, straight_pass, DriftRow, PassParams, PassRow, DEFAULT_TOLERANCE,
    };
    let label = "stir.straight_pass()";
    let kw = Kw::new(kw.map(|d| d.copy()).transpose()?.as_ref(), label);
    let beta = kw.num("beta")?.unwrap_or(2.0);
    let rhos = num_list(&kw, "rho")?;
    let length = kw.num("length")?.unwrap_or(1000.0);
    let radius = kw.num("radius")?.unwrap_or(1.0);
    let speed = kw.num("speed")?.unwrap_or(1.0);
    let tol = kw.num("tolerance")?.unwrap_or(DEFAULT_TOLERANCE);
    let drift = kw.flag("drift")?;
    let rho_max = kw.num("rho_max")?;
    kw.finish()?;
    // The checks of `stir pass`, from the library, under the keywords' names.
    let params = PassParams {
        beta,
        radius,
        speed,
        length,
        rho: rhos.clone(),
        tolerance: tol,
        rho_max,
        drift,
    };
    let rho_max = params
        .validate()
        .map_err(|e| SceneError::new_err(format!("{label}: {e}")))?;
    let sq = stir::kernel::squirmer::Squirmer::new(&stir::swimmer::SwimmerParams {
        radius,
        speed,
        beta,
    });
    let (passes, rows, drift_out) = py.detach(|| {
        let mut passes = Vec::with_capacity(rhos.len());
        let mut rows = Vec::with_capacity(rhos.len());
        for &rho in &rhos {
            let t0 = std::time::Instant::now();
            let p = straight_pass(&sq, rho, length, tol);
            rows.push(PassRow::new(beta, &p, t0.elapsed().as_secs_f64()));
            passes.push(p);
        }
        let d = drift.then(|| {
            let t0 = std::time::Instant::now();
            let d = drift_integrals(&sq, length, rho_max, tol);
            (d, DriftRow::new(&d, t0.elapsed().as_secs_f64()))
        });
        (passes, rows, d)
    });
    // The text of `stir pass --csv`: the pass rows, then the drift row.
    let mut csv = Vec::new();
    if !rows.is_empty() {
        csv.extend(stir::output::csv_of(&rows).map_err(stir_err)?);
    }
    if let Some((_, row)) = &drift_out {
        csv.extend(stir::output::csv_of(&[row]).map_err(stir_err)?);
    }
    let d = PyDict::new(py);
    d.set_item("beta", beta)?;
    d.set_item("length", length)?;
    d.set_item("radius", radius)?;
    d.set_item("speed", speed)?;
    d.set_item("tolerance", tol)?;
    d.set_item("rho", passes.iter().map(|p| p.rho).collect::<Vec<_>>())?;
    d.set_item("dz", passes.iter().map(|p| p.dz).collect::<Vec<_>>())?;
    d.set_item("drho", passes.iter().map(|p| p.drho).collect::<Vec<_>>())?;
    d.set_item(
        "psi_error",
        passes.iter().map(|p| p.psi_error).collect::<Vec<_>>(),
    )?;
    d.set_item("steps", passes.iter().map(|p| p.steps).collect::<Vec<_>>())?;
    d.set_item(
        "rejected",
        passes.iter().map(|p| p.rejected).collect::<Vec<_>>(),
    )?;
    d.set_item(
        "body_contacts",
        passes.iter().map(|p| p.body_contacts).collect::<Vec<_>>(),
    )?;
    d.set_item(
        "trapped",
        passes.iter().map(|p| p.trapped).collect::<Vec<_>>(),
    )?;
    d.set_item(
        "complete",
        passes.iter().map(|p| p.complete).collect::<Vec<_>>(),
    )?;
    d.set_item("wall_s", rows.iter().map(|r| r.wall_s).collect::<Vec<_>>())?;
    if let Some((r, row)) = &drift_out {
        let dd = PyDict::new(py);
        dd.set_item("drift_volume", r.drift_volume)?;
        dd.set_item("drift_volume_error", r.drift_volume_error)?;
        dd.set_item("entrainment", r.entrainment)?;
        dd.set_item("entrainment_error", r.entrainment_error)?;
        dd.set_item("rho_min", r.rho_min)?;
        dd.set_item("rho_max", r.rho_max)?;
        dd.set_item("length", r.length)?;
        dd.set_item("passes", r.passes)?;
        dd.set_item("converged", r.converged)?;
        dd.set_item("wall_s", row.wall_s)?;
        d.set_item("drift", dd)?;
    } else {
        d.set_item("drift", py.None())?;
    }
    d.set_item("csv", String::from_utf8_lossy(&csv).to_string())?;
    Ok(d)
}

/// The native module `stir._stir`.
#[pymodule]
fn _stir(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("SceneError", py.get_type::<SceneError>())?;
    m.add("TooMuchWork", py.get_type::<TooMuchWork>())?;
    m.add("StirError", py.get_type::<StirError>())?;
    m.add("__version__", STIR_VERSION)?;
    m.add(
        "SIMD_PATH",
        stir::simd::SimdPath::detect().name().to_string(),
    )?;
    m.add_class::<PyScene>()?;
    m.add_function(wrap_pyfunction!(drr, m)?)?;
    m.add_function(wrap_pyfunction!(split, m)?)?;
    m.add_function(wrap_pyfunction!(pdf, m)?)?;
    m.add_function(wrap_pyfunction!(scan, m)?)?;
    m.add_function(wrap_pyfunction!(quickstart, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(straight_pass, m)?)?;
    Ok(())
}
