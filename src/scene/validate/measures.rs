//! `[measure.*]`: the fast estimator (`drr`), the event engine (`msd`) and sweeps (`scan`), and
//! the time and parameter grids they take.

use super::quantity::as_written;
use super::{
    default_times, log_grid, Ctx, DEFAULT_DRR_MAX_SAMPLES, DEFAULT_DRR_SAMPLES, MAX_CHAIN_LAGS,
    MAX_GRID_POINTS, MAX_REALIZATIONS, MAX_TIMES,
};
use crate::domain::Boundary;
use crate::scene::error::{Num, SceneError};
use crate::scene::raw::{
    BcName, RawChain, RawDrr, RawMeasures, RawMsd, RawPdf, RawQuantity, RawScan, RawSplit,
    RawTimes, RawTimestep,
};
use crate::scene::{
    ChainLength, DrrMeasure, DrrStop, Effects, Measures, MsdMeasure, MsdMethod, Sweep,
};
use crate::units::Kind;

/// `[measure.drr]` (it needs the far field).
pub(super) fn drr(
    c: &Ctx,
    m: Option<RawDrr>,
    effects: &Effects,
) -> Result<Option<DrrMeasure>, SceneError> {
    Ok(match m {
        None => None,
        Some(m) => {
            if effects.far_field.is_none() {
                return Err(c.rule(
                    "measure.drr",
                    "needs effects.far_field (add `far_field = {}` under [effects])",
                ));
            }
            if let (Some(_), Some(_)) = (m.samples, m.rel_error) {
                return Err(c.rule(
                    "measure.drr",
                    "give at most one of samples, rel_error (found samples and rel_error)",
                ));
            }
            let stop = match m.rel_error {
                Some(r) => {
                    if !(r.is_finite() && r > 0.0 && r < 1.0) {
                        return Err(c.value(
                            "measure.drr.rel_error",
                            Num(r).to_string(),
                            "must be a number in (0, 1) (open interval)",
                        ));
                    }
                    let max = match m.max_samples {
                        Some(v) => c.int("measure.drr.max_samples", v, 1, i64::MAX)? as u64,
                        None => DEFAULT_DRR_MAX_SAMPLES,
                    };
                    DrrStop::RelError {
                        target: r,
                        max_samples: max,
                    }
                }
                None => {
                    if let Some(v) = m.max_samples {
                        return Err(c.value(
                            "measure.drr.max_samples",
                            v.to_string(),
                            "only allowed with rel_error",
                        ));
                    }
                    match m.samples {
                        Some(v) => {
                            DrrStop::Samples(c.int("measure.drr.samples", v, 1, i64::MAX)? as u64)
                        }
                        None => DrrStop::Samples(DEFAULT_DRR_SAMPLES),
                    }
                }
            };
            let chain = match m.chain {
                None | Some(RawChain::Auto) => ChainLength::Auto,
                Some(RawChain::Lags(v)) => {
                    ChainLength::Lags(c.int("measure.drr.chain", v, 0, MAX_CHAIN_LAGS)? as u32)
                }
            };
            Some(DrrMeasure { stop, chain })
        }
    })
}

/// `[measure.msd]` (it needs a box of side `side`; time stepping needs it periodic).
pub(super) fn msd(
    c: &Ctx,
    m: Option<RawMsd>,
    side: Option<f64>,
    boundary: Boundary,
) -> Result<Option<MsdMeasure>, SceneError> {
    Ok(match m {
        None => None,
        Some(m) => {
            if side.is_none() {
                return Err(c.rule(
                    "measure.msd",
                    "needs a box (domain.bc = \"periodic\" or \"antipodal\" with domain.box)",
                ));
            }
            let duration_given = m.duration.as_ref().map_or(String::new(), |t| t.to_string());
            let duration = match &m.duration {
                None => {
                    return Err(c.rule(
                        "measure.msd.duration",
                        "missing required key (simulated time per realization, ≥ 0)",
                    ))
                }
                Some(t) => c.checked("measure.msd.duration", t, Kind::Time, |x| {
                    c.non_negative("measure.msd.duration", x)
                })?,
            };
            let realizations = c.int(
                "measure.msd.realizations",
                m.realizations.unwrap_or(1),
                1,
                MAX_REALIZATIONS,
            )? as u64;
            let times = match m.times {
                None => default_times(duration),
                Some(t) => c.times(t, duration)?,
            };
            // A realization is simulated up to its last output time, so a duration beyond it
            // would claim a simulated time that no realization runs (issue 23 C16: 1e300 with
            // times up to 200 was accepted); the times are within the duration already, so
            // the last one is the duration, to rounding of units.
            let last = times.last().copied().unwrap_or(0.0);
            if last < duration * (1.0 - 1e-9) {
                // The last time in the duration's own unit ("1 min"), when it has one.
                let shown = match &m.duration {
                    Some(RawQuantity::Text(t)) => t
                        .trim()
                        .split_once(' ')
                        .and_then(|(n, unit)| Some((n.parse::<f64>().ok()?, unit.trim())))
                        .map(|(n, unit)| {
                            format!("\"{} {unit}\"", crate::numfmt::sig(last * n / duration, 6))
                        })
                        .unwrap_or_else(|| Num(last).to_string()),
                    _ => Num(last).to_string(),
                };
                return Err(c.value(
                    "measure.msd.duration",
                    duration_given,
                    format!(
                        "is beyond the last output time t = {} of measure.msd.times: a \
                         realization is simulated up to its last output time, so the duration \
                         must be that time; set duration = {}, or add output times up to the \
                         duration",
                        shown, shown
                    ),
                ));
            }
            let fit = match m.fit {
                None => None,
                Some([qa, qb]) => {
                    let key = "measure.msd.fit";
                    let (a, b) = (c.qty(key, &qa, Kind::Time)?, c.qty(key, &qb, Kind::Time)?);
                    if !(a.is_finite() && b.is_finite() && 0.0 <= a && a < b && b <= duration) {
                        return Err(c.value(
                            key,
                            format!("[{qa}, {qb}]"),
                            format!(
                                "must be [t_min, t_max] with 0 ≤ t_min < t_max ≤ duration = {}",
                                Num(duration)
                            ),
                        ));
                    }
                    Some((a, b))
                }
            };
            let method = msd_method(c, m.method.as_deref(), m.timestep, duration, boundary)?;
            Some(MsdMeasure {
                duration,
                realizations,
                times,
                fit,
                method,
            })
        }
    })
}

/// `measure.msd.method` and `[measure.msd.timestep]`.
fn msd_method(
    c: &Ctx,
    method: Option<&str>,
    ts: Option<RawTimestep>,
    duration: f64,
    boundary: Boundary,
) -> Result<MsdMethod, SceneError> {
    match method {
        None | Some("events") => {
            if ts.is_some() {
                return Err(c.rule(
                    "measure.msd.timestep",
                    "only with measure.msd.method = \"timestep\" (the event engine takes no step)",
                ));
            }
            Ok(MsdMethod::Events)
        }
        Some("timestep") => {
            if boundary != Boundary::Periodic {
                return Err(c.rule(
                    "measure.msd.method",
                    "\"timestep\" needs domain.bc = \"periodic\" (moving tracers have no \
                     common frame in the antipodal convention)",
                ));
            }
            let key = "measure.msd.timestep.dt";
            let q = ts.and_then(|t| t.dt).ok_or_else(|| {
                c.rule(
                    key,
                    "missing required key (the time step, > 0, with method = \"timestep\")",
                )
            })?;
            let dt = c.qty(key, &q, Kind::Time)?;
            if !(dt.is_finite() && dt > 0.0 && (duration == 0.0 || dt <= duration)) {
                return Err(c.value(
                    key,
                    q.to_string(),
                    format!(
                        "must be a time step in (0, duration = {}]",
                        Num(duration.max(f64::MIN_POSITIVE))
                    ),
                ));
            }
            Ok(MsdMethod::Timestep { dt })
        }
        Some(other) => Err(c.value(
            "measure.msd.method",
            format!("{other:?}"),
            "must be \"events\" or \"timestep\"",
        )),
    }
}

impl Ctx<'_> {
    /// A positive grid, `{ log = [from, to, points] }` or a list of finite numbers > 0, of
    /// `kind` (`None`: plain numbers only, a ratio).
    pub(super) fn grid(
        &self,
        key: &str,
        t: RawTimes,
        kind: Option<Kind>,
    ) -> Result<Vec<f64>, SceneError> {
        let value = |q: &RawQuantity| match kind {
            Some(k) => self.qty(key, q, k),
            None => self.plain(key, q),
        };
        match t {
            RawTimes::Log {
                from: qf,
                to: qt,
                points,
            } => {
                let (from, to) = (value(&qf)?, value(&qt)?);
                let ok = from.is_finite() && to.is_finite() && 0.0 < from && from <= to;
                if !ok || !(1..=MAX_GRID_POINTS).contains(&points) {
                    return Err(self.value(
                        key,
                        format!("{{ log = [{qf}, {qt}, {points}] }}"),
                        "must be { log = [from, to, points] } with 0 < from ≤ to < ∞ and points in [1, 10000]",
                    ));
                }
                Ok(log_grid(from, to, points as usize))
            }
            RawTimes::List(v) => {
                if v.is_empty() || v.len() > MAX_GRID_POINTS as usize {
                    return Err(self.value(key, "[]".into(), "must list 1 to 10000 values"));
                }
                let mut out = Vec::with_capacity(v.len());
                for q in &v {
                    let x = value(q)?;
                    out.push(self.positive(key, x).map_err(|e| as_written(e, q))?);
                }
                Ok(out)
            }
        }
    }

    /// `[measure.scan]`.
    pub(super) fn scan(&self, m: RawScan, has_drr: bool, radius: f64) -> Result<Sweep, SceneError> {
        if !has_drr {
            return Err(self.rule(
                "measure.scan",
                "needs [measure.drr], which sets the samples or rel_error and the chain of every point",
            ));
        }
        match (m.lambda_over_box, m.lambda) {
            (Some(x), None) => self.box_scan(x, m.boxes, m.bcs, radius),
            (None, Some(l)) => {
                if m.boxes.is_some() || m.bcs.is_some() {
                    return Err(self.rule(
                        "measure.scan",
                        "boxes and bcs belong to a lambda_over_box sweep, not to an open-space lambda sweep",
                    ));
                }
                Ok(Sweep::Unbounded {
                    lambdas: self.grid("measure.scan.lambda", l, Some(Kind::Length))?,
                })
            }
            (Some(_), Some(_)) => Err(self.rule(
                "measure.scan",
                "give exactly one of lambda_over_box, lambda (found both)",
            )),
            (None, None) => Err(self.rule(
                "measure.scan",
                "give exactly one of lambda_over_box (box sweep) or lambda (open space)",
            )),
        }
    }

    /// A box sweep: `λ/L` values, box sides and conventions.
    fn box_scan(
        &self,
        x: RawTimes,
        boxes: Option<Vec<RawQuantity>>,
        bcs: Option<Vec<BcName>>,
        radius: f64,
    ) -> Result<Sweep, SceneError> {
        let lambda_over_box = self.grid("measure.scan.lambda_over_box", x, None)?;
        let boxes = boxes.ok_or_else(|| {
            self.rule(
                "measure.scan.boxes",
                "missing required key for a lambda_over_box sweep (box sides L > 2·radius)",
            )
        })?;
        if boxes.is_empty() {
            return Err(self.value(
                "measure.scan.boxes",
                "[]".into(),
                "must list at least one box side",
            ));
        }
        let key = "measure.scan.boxes";
        let mut sides = Vec::with_capacity(boxes.len());
        for q in &boxes {
            sides.push(self.checked(key, q, Kind::Length, |l| {
                let l = self.positive(key, l)?;
                if l <= 2.0 * radius {
                    return Err(self.value(
                        key,
                        Num(l).to_string(),
                        format!(
                            "must be larger than the swimmer diameter 2·radius = {}",
                            Num(2.0 * radius)
                        ),
                    ));
                }
                Ok(l)
            })?);
        }
        let boxes = sides;
        let names = bcs.unwrap_or_else(|| vec![BcName::Periodic, BcName::Antipodal]);
        let mut bcs = Vec::new();
        for b in names {
            bcs.push(match b {
                BcName::Periodic => Boundary::Periodic,
                BcName::Antipodal => Boundary::Antipodal,
                BcName::Unbounded => {
                    return Err(self.value(
                        "measure.scan.bcs",
                        "\"unbounded\"".into(),
                        "a box sweep takes \"periodic\" and/or \"antipodal\" (use lambda = ... for open space)",
                    ))
                }
            });
        }
        if bcs.is_empty() {
            return Err(self.value(
                "measure.scan.bcs",
                "[]".into(),
                "must list at least one convention",
            ));
        }
        Ok(Sweep::Boxes {
            lambda_over_box,
            boxes,
            bcs,
        })
    }

    /// `measure.msd.times` → sorted, unique times in `[0, duration]`.
    pub(super) fn times(&self, t: RawTimes, duration: f64) -> Result<Vec<f64>, SceneError> {
        let key = "measure.msd.times";
        match t {
            RawTimes::Log {
                from: qf,
                to: qt,
                points,
            } => {
                let shown = format!("{{ log = [{qf}, {qt}, {points}] }}");
                let (from, to) = (
                    self.qty(key, &qf, Kind::Time)?,
                    self.qty(key, &qt, Kind::Time)?,
                );
                let ok_range = from.is_finite()
                    && to.is_finite()
                    && 0.0 < from
                    && from <= to
                    && to <= duration;
                if !ok_range {
                    return Err(self.value(
                        key,
                        shown,
                        format!(
                            "log = [from, to, points] needs 0 < from ≤ to ≤ duration = {}",
                            Num(duration)
                        ),
                    ));
                }
                let min_points = if from < to { 2 } else { 1 };
                if !(min_points..=MAX_TIMES as i64).contains(&points) {
                    return Err(self.value(
                        key,
                        shown,
                        format!("the number of points must be an integer in [{min_points}, {MAX_TIMES}]"),
                    ));
                }
                Ok(log_grid(from, to, points as usize))
            }
            RawTimes::List(raw) => {
                let mut v = self.qty_list(key, &raw, Kind::Time)?;
                if v.is_empty() || v.len() > MAX_TIMES {
                    return Err(self.value(
                        key,
                        if v.is_empty() {
                            "[]".into()
                        } else {
                            format!("[... {} times]", v.len())
                        },
                        format!("must list between 1 and {MAX_TIMES} times"),
                    ));
                }
                if let Some(bad) =
                    (0..v.len()).find(|&i| !(v[i].is_finite() && v[i] >= 0.0 && v[i] <= duration))
                {
                    return Err(self.value(
                        key,
                        format!("[..., {}, ...]", raw[bad]),
                        format!("every time must be in [0, duration = {}]", Num(duration)),
                    ));
                }
                v.sort_by(f64::total_cmp);
                v.dedup();
                Ok(v)
            }
        }
    }
}

/// The inverse of the `[measure.*]` checks.
pub(super) fn raw(m: &Measures) -> RawMeasures {
    let drr = m.drr.map(|m| {
        let (samples, rel_error, max_samples) = match m.stop {
            DrrStop::Samples(s) => (Some(s as i64), None, None),
            DrrStop::RelError {
                target,
                max_samples,
            } => (None, Some(target), Some(max_samples as i64)),
        };
        RawDrr {
            samples,
            rel_error,
            max_samples,
            chain: Some(match m.chain {
                ChainLength::Auto => RawChain::Auto,
                ChainLength::Lags(k) => RawChain::Lags(i64::from(k)),
            }),
        }
    });
    let msd = m.msd.as_ref().map(|m| RawMsd {
        duration: Some(m.duration.into()),
        realizations: Some(m.realizations as i64),
        times: Some(RawTimes::list(&m.times)),
        fit: m.fit.map(|(a, b)| [a.into(), b.into()]),
        // Written only for time stepping, so event-engine scenes serialize as before.
        method: match m.method {
            MsdMethod::Events => None,
            MsdMethod::Timestep { .. } => Some("timestep".to_string()),
        },
        timestep: match m.method {
            MsdMethod::Events => None,
            MsdMethod::Timestep { dt } => Some(RawTimestep {
                dt: Some(dt.into()),
            }),
        },
    });

    let scan = m.scan.as_ref().map(|sw| match sw {
        Sweep::Boxes {
            lambda_over_box,
            boxes,
            bcs,
        } => RawScan {
            lambda_over_box: Some(RawTimes::list(lambda_over_box)),
            boxes: Some(boxes.iter().map(|&l| l.into()).collect()),
            bcs: Some(
                bcs.iter()
                    .map(|b| match b {
                        Boundary::Periodic => BcName::Periodic,
                        Boundary::Antipodal => BcName::Antipodal,
                        Boundary::Unbounded => BcName::Unbounded,
                    })
                    .collect(),
            ),
            lambda: None,
        },
        Sweep::Unbounded { lambdas } => RawScan {
            lambda: Some(RawTimes::list(lambdas)),
            ..Default::default()
        },
    });
    let split = m.split.as_ref().map(|sp| {
        let (samples, rel_error, max_samples) = match sp.stop {
            DrrStop::Samples(s) => (Some(s as i64), None, None),
            DrrStop::RelError {
                target,
                max_samples,
            } => (None, Some(target), Some(max_samples as i64)),
        };
        RawSplit {
            betas: Some(sp.betas.clone()),
            lambdas: Some(RawTimes::list(&sp.lambdas)),
            samples,
            rel_error,
            max_samples,
            chain: Some(match sp.chain {
                ChainLength::Auto => RawChain::Auto,
                ChainLength::Lags(k) => RawChain::Lags(i64::from(k)),
            }),
        }
    });
    let pdf = m.pdf.as_ref().map(|p| RawPdf {
        times: Some(RawTimes::list(&p.times)),
        exceed: p
            .exceed
            .as_ref()
            .map(|v| v.iter().map(|&x| x.into()).collect()),
    });
    RawMeasures {
        drr,
        msd,
        scan,
        split,
        pdf,
    }
}
