//! The floating-point range: limits on the scene's lengths, and on the quantities derived
//! from several keys, that keep every intermediate number of the estimator and the engine
//! finite and resolved. Each error names the key that takes the quantity out of range.
//!
//! # The limits and why
//! - **Lengths** (`swimmer.radius`, `swimmer.run.length`, `domain.box`,
//!   `effects.far_field.exclusion`, the lengths of `[measure.scan]`) lie in
//!   [[`MIN_LENGTH`], [`MAX_LENGTH`]] = [1e-30, 1e30] scene units, and `swimmer.speed` in the
//!   same range. The estimator's proposal density is `R/((ρ+R)² 4π ρ²)`, a fourth power of
//!   lengths; its sampled `ρ` spans `1e-16 R` to `1e16 R` in open space. Measured with
//!   `stir drr` (a = 1, 1e5 samples): `D/D_bulk` is 1.00142 for λ from 1e6 to 1e72, starts
//!   to drift at 1e73 (1.00135), is 0.396 at 1e77 and `0.0 ± 0.0` at 1e80, where `ρ⁴` has
//!   left the range. With lengths in [1e-30, 1e30], `ρ⁴` stays within 1e±184, a margin of
//!   1e120 either side.
//! - **Ratios to the radius**: `λ/a`, `L/a` and, for straight swimmers, the run length up to
//!   the last output time `V t_last / a` are at most [`MAX_LENGTH_RATIO`] = 1e12. Positions
//!   carry rounding errors of a few `1e-16` times the run length (`domain` module docs), so a
//!   run of 1e12 radii still places the swimmer to 1e-4 radii, where the exclusion
//!   `ε ≈ a` is decided.
//! - **Runs per clock**: `t_last/τ̄` (mean run time `τ̄ = λ̄/V`) and `t_last/h` (thermal
//!   step) are at most [`MAX_TICKS`] = 1e12, so that `t + τ̄` is 1e4 ulps past `t` at every
//!   event and the event loop always advances.
//! - **`D_bulk = (4π/3)(β a²)² n V`** is 0 (β = 0 or n = 0) or in
//!   [[`MIN_D_BULK`], [`MAX_D_BULK`]] = [1e-200, 1e200]: results are reported as `D/D_bulk`,
//!   and the estimator's prefactor `D_bulk/(8π λ̄)` must stay a normal number. The key blamed
//!   is the factor furthest from 1 (`κ/V = β a²` itself is at most 1e66 by the ranges
//!   above).
//! - **MSD scale**: `6 (D_bulk + D_T) t_last` (length²) is at most [`MAX_MSD_SCALE`] = 1e100,
//!   so that the squares summed in the error bars stay finite.
//! - `n L³` is checked where the swimmer count is resolved (at most `MAX_SWIMMERS`), and the
//!   event engine's (swimmer, tracer) pairs per box are at most [`MAX_PAIRS`].

use super::{Ctx, MAX_PAIRS, MAX_VOLUME_FRACTION};
use crate::scene::error::{Num, SceneError};
use crate::scene::{Scene, SuspensionKey, Sweep};
use crate::swimmer::RunLaw;

/// Smallest length (and speed) a scene may give, in its own units.
pub const MIN_LENGTH: f64 = 1e-30;
/// Largest length (and speed) a scene may give, in its own units.
pub const MAX_LENGTH: f64 = 1e30;
/// Largest `λ/a`, `L/a` and straight-run `V t_last/a`.
pub const MAX_LENGTH_RATIO: f64 = 1e12;
/// Largest number of mean run times `t_last/τ̄`, and of thermal steps `t_last/h`.
pub const MAX_TICKS: f64 = 1e12;
/// Smallest non-zero `D_bulk` (length²/time).
pub const MIN_D_BULK: f64 = 1e-200;
/// Largest `D_bulk` (length²/time).
pub const MAX_D_BULK: f64 = 1e200;
/// Largest `6 (D_bulk + D_T) t_last` (length²).
pub const MAX_MSD_SCALE: f64 = 1e100;

impl Ctx<'_> {
    /// A finite number > 0 in `[MIN_LENGTH, MAX_LENGTH]` (a length, or the speed).
    pub(super) fn length(&self, key: &str, x: f64) -> Result<f64, SceneError> {
        let x = self.length_at_most(key, x)?;
        if x >= MIN_LENGTH {
            Ok(x)
        } else {
            Err(self.value(
                key,
                Num(x).to_string(),
                format!("too small: {}", range_rule()),
            ))
        }
    }

    /// A finite number > 0 at most [`MAX_LENGTH`]. The radius is checked this way in
    /// `[swimmer]` (the box and the volume fraction are compared with it); its lower bound
    /// comes in [`check`], after the keys that would overflow first with a tiny radius.
    pub(super) fn length_at_most(&self, key: &str, x: f64) -> Result<f64, SceneError> {
        let x = self.positive(key, x)?;
        if x <= MAX_LENGTH {
            Ok(x)
        } else {
            Err(self.value(
                key,
                Num(x).to_string(),
                format!("too large: {}", range_rule()),
            ))
        }
    }

    /// `x` (under `key`, shown as `shown`) at most [`MAX_LENGTH_RATIO`] radii; `what` names
    /// the length.
    fn radii(
        &self,
        key: &str,
        shown: f64,
        what: &str,
        x: f64,
        radius: f64,
    ) -> Result<(), SceneError> {
        let ratio = x / radius;
        if ratio <= MAX_LENGTH_RATIO {
            return Ok(());
        }
        Err(self.value(
            key,
            Num(shown).to_string(),
            format!(
                "{what} = {} radii (radius = {}); at most {} (positions carry rounding errors \
                 of 1e-16 times the run, and must still resolve the swimmer)",
                sci(ratio),
                Num(radius),
                Num(MAX_LENGTH_RATIO)
            ),
        ))
    }
}

/// The rule of lengths and speeds, for messages.
fn range_rule() -> String {
    format!(
        "must be in [{}, {}] (in the scene's units: stir keeps lengths and speeds there so \
         that their fourth powers stay in the floating-point range)",
        Num(MIN_LENGTH),
        Num(MAX_LENGTH)
    )
}

/// A derived ratio for a message: 3 significant digits (`5e13`, `2.5e300`).
fn sci(x: f64) -> String {
    crate::numfmt::sig(x, 3)
}

/// `10^l` as text, for quantities that overflow (`4.2e308`).
fn pow10(l: f64) -> String {
    if !l.is_finite() {
        return if l > 0.0 { "inf" } else { "0" }.into();
    }
    let e = l.floor();
    let m = 10f64.powf(l - e);
    format!("{}e{e}", crate::numfmt::sig(m, 2))
}

/// Check the derived quantities of a validated `scene` (see the module docs).
/// `explicit_times`: whether `measure.msd.times` was given (it is then the key blamed for
/// the last output time, else `measure.msd.duration`).
pub(super) fn check(c: &Ctx, scene: &Scene, explicit_times: bool) -> Result<(), SceneError> {
    let a = c.length("swimmer.radius", scene.swimmer.radius)?;
    if let RunLaw::Fixed(l) | RunLaw::Exponential(l) = scene.run_law {
        c.radii("swimmer.run.length", l, "the run length λ", l, a)?;
    }
    if let Some(l) = scene.domain.side() {
        c.radii("domain.box", l, "the box side L", l, a)?;
    }
    if let Some(f) = scene.effects.far_field {
        if f.exclusion > MAX_LENGTH {
            return Err(c.value(
                "effects.far_field.exclusion",
                Num(f.exclusion).to_string(),
                format!(
                    "must be at most {} (its square must be finite)",
                    Num(MAX_LENGTH)
                ),
            ));
        }
    }
    d_bulk(c, scene)?;
    dilute(c, scene, a)?;
    if let Some(sweep) = &scene.measures.scan {
        scan(c, sweep, a)?;
    }
    pairs(c, scene)?;
    msd(c, scene, explicit_times)
}

/// A density given as such is dilute: its volume fraction `Φ = (4π/3) a³ n` is at most
/// [`MAX_VOLUME_FRACTION`], the bound of `suspension.volume_fraction` (the model is of
/// swimmers far apart; a swimmer count in a box is bounded by the box and `MAX_SWIMMERS`).
fn dilute(c: &Ctx, scene: &Scene, a: f64) -> Result<(), SceneError> {
    if scene.suspension.given != SuspensionKey::Density {
        return Ok(());
    }
    let n = scene.suspension.density;
    let phi = 4.0 / 3.0 * std::f64::consts::PI * a3(a) * n;
    if phi > MAX_VOLUME_FRACTION {
        return Err(c.value(
            "suspension.density",
            Num(n).to_string(),
            format!(
                "gives a volume fraction Φ = (4π/3) a³ n = {} with a = {}, above {}: stir's \
                 model is a dilute suspension",
                crate::numfmt::sig(phi, 3),
                Num(a),
                Num(MAX_VOLUME_FRACTION)
            ),
        ));
    }
    Ok(())
}

/// The suspension's key the scene gave (`suspension.swimmers`, `.density` or
/// `.volume_fraction`) and its value as given.
fn given(scene: &Scene) -> (&'static str, String) {
    let n = scene.suspension.density;
    match scene.suspension.given {
        SuspensionKey::Swimmers => (
            "suspension.swimmers",
            scene.suspension.swimmers.unwrap_or(0).to_string(),
        ),
        SuspensionKey::Density => ("suspension.density", Num(n).to_string()),
        SuspensionKey::VolumeFraction => (
            "suspension.volume_fraction",
            Num(n * 4.0 * std::f64::consts::PI / 3.0 * a3(scene.swimmer.radius)).to_string(),
        ),
    }
}

/// The event engine's (swimmer, tracer) pairs per box, each holding its own state, are at most
/// [`MAX_PAIRS`] when an effect that moves tracers by swimmers is on (the far and near
/// fields; thermal noise alone needs no pairs). Checked here so that the refusal names the
/// file and the key that set the swimmer count (a density in a box gives `round(n L³)`
/// swimmers), before the cost gate and any announcement; the engine's plan checks it again
/// for effects added through the library.
fn pairs(c: &Ctx, scene: &Scene) -> Result<(), SceneError> {
    let fx = &scene.effects;
    let Some(swimmers) = scene.suspension.swimmers else {
        return Ok(());
    };
    if scene.measures.msd.is_none() || (fx.far_field.is_none() && fx.near_field.is_none()) {
        return Ok(());
    }
    let pairs = swimmers.saturating_mul(scene.tracers);
    if pairs <= MAX_PAIRS {
        return Ok(());
    }
    let (key, value) = given(scene);
    let count = match scene.suspension.given {
        SuspensionKey::Swimmers => String::new(),
        _ => format!(
            "gives {swimmers} swimmers in the box L = {}, and ",
            Num(scene.domain.side().unwrap_or(0.0))
        ),
    };
    Err(c.value(
        key,
        value,
        format!(
            "{count}with tracers.count = {} that is {} (swimmer, tracer) pairs per box, above the \
             limit {}: the event engine keeps each pair's state; use fewer tracers per box and \
             more realizations, or fewer swimmers",
            scene.tracers,
            crate::numfmt::sig(pairs as f64, 3),
            crate::numfmt::sig(MAX_PAIRS as f64, 3)
        ),
    ))
}

/// `D_bulk` in range, blaming the factor furthest from 1.
fn d_bulk(c: &Ctx, scene: &Scene) -> Result<(), SceneError> {
    let sw = scene.swimmer;
    let n = scene.suspension.density;
    if sw.beta == 0.0 || n == 0.0 {
        return Ok(());
    }
    let d = sw.d_bulk(n);
    if (MIN_D_BULK..=MAX_D_BULK).contains(&d) {
        return Ok(());
    }
    let (skey, sval) = given(scene);
    // log10 of each factor's part in D_bulk.
    let factors = [
        (
            "swimmer.beta",
            Num(sw.beta).to_string(),
            2.0 * sw.beta.abs().log10(),
        ),
        (
            "swimmer.radius",
            Num(sw.radius).to_string(),
            4.0 * sw.radius.log10(),
        ),
        (skey, sval, n.log10()),
        ("swimmer.speed", Num(sw.speed).to_string(), sw.speed.log10()),
    ];
    let too_large = d > MAX_D_BULK || !d.is_finite();
    let pick = |best: usize, (i, f): (usize, &(&str, String, f64))| {
        let better = if too_large {
            f.2 > factors[best].2
        } else {
            f.2 < factors[best].2
        };
        if better {
            i
        } else {
            best
        }
    };
    let i = factors.iter().enumerate().fold(0, pick);
    let log_d =
        (4.0 * std::f64::consts::PI / 3.0).log10() + factors.iter().map(|f| f.2).sum::<f64>();
    Err(c.value(
        factors[i].0,
        factors[i].1.clone(),
        format!(
            "gives D_bulk = (4π/3)(β a²)² n V ≈ {} length²/time (β = {}, a = {}, n = {}, V = {}); \
             it must be 0 or in [{}, {}], where the estimator's and the engine's sums stay finite",
            pow10(log_d),
            Num(sw.beta),
            Num(sw.radius),
            Num(n),
            Num(sw.speed),
            Num(MIN_D_BULK),
            Num(MAX_D_BULK)
        ),
    ))
}

fn a3(a: f64) -> f64 {
    a * a * a
}

/// The largest and the smallest value of `v` (the limits are intervals, so checking both
/// ends checks every value, and the value blamed is one of the grid's ends).
fn ends(v: &[f64]) -> [f64; 2] {
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    [hi, lo]
}

/// The lengths of a sweep: each in range and at most [`MAX_LENGTH_RATIO`] radii.
fn scan(c: &Ctx, sweep: &Sweep, a: f64) -> Result<(), SceneError> {
    match sweep {
        Sweep::Unbounded { lambdas } => {
            for l in ends(lambdas) {
                c.length("measure.scan.lambda", l)?;
                c.radii("measure.scan.lambda", l, "the run length λ", l, a)?;
            }
        }
        Sweep::Boxes {
            lambda_over_box,
            boxes,
            ..
        } => {
            for l in ends(boxes) {
                c.length("measure.scan.boxes", l)?;
                c.radii("measure.scan.boxes", l, "the box side L", l, a)?;
            }
            let key = "measure.scan.lambda_over_box";
            let [l_max, l_min] = ends(boxes);
            let [x_max, x_min] = ends(lambda_over_box);
            for (x, l) in [(x_max, l_max), (x_min, l_min)] {
                let lambda = x * l;
                if !(MIN_LENGTH..=MAX_LENGTH).contains(&lambda) {
                    return Err(c.value(
                        key,
                        Num(x).to_string(),
                        format!(
                            "gives the run length λ = (λ/L)·L = {} with box L = {}: it must be in \
                             [{}, {}]",
                            sci(lambda),
                            Num(l),
                            Num(MIN_LENGTH),
                            Num(MAX_LENGTH)
                        ),
                    ));
                }
                let what = format!("with box L = {}, the run length λ", Num(l));
                c.radii(key, x, &what, lambda, a)?;
            }
        }
    }
    Ok(())
}

/// The event engine's clocks and MSD scale.
fn msd(c: &Ctx, scene: &Scene, explicit_times: bool) -> Result<(), SceneError> {
    let Some(m) = &scene.measures.msd else {
        return Ok(());
    };
    let t_last = m.times.last().copied().unwrap_or(0.0);
    let (key, shown) = if explicit_times {
        ("measure.msd.times", format!("[..., {}]", Num(t_last)))
    } else {
        ("measure.msd.duration", Num(m.duration).to_string())
    };
    run_clock(c, scene, t_last, key, &shown)?;
    let mut scale = thermal_clock(c, scene, t_last, key, &shown)?;
    if scene.effects.far_field.is_some() {
        scale += scene.swimmer.d_bulk(scene.suspension.density);
    }
    let msd = 6.0 * scale * t_last;
    if msd > MAX_MSD_SCALE {
        let (k, v) = match scene.effects.thermal {
            Some(th) if th.diffusivity * 6.0 * t_last > MAX_MSD_SCALE => (
                "effects.thermal.diffusivity",
                Num(th.diffusivity).to_string(),
            ),
            _ => (key, shown),
        };
        return Err(c.value(
            k,
            v,
            format!(
                "gives an MSD of order 6 (D_bulk + D_T) t = {} length² at the last output time t = {}; \
                 at most {} (its squares, summed in the error bars, must stay finite)",
                sci(msd),
                Num(t_last),
                Num(MAX_MSD_SCALE)
            ),
        ));
    }
    Ok(())
}

/// The last output time `t_last` (set by `key`, shown as `shown`) against the run clock: a
/// straight swimmer's path must still resolve the swimmer, and event times must stay resolved.
fn run_clock(
    c: &Ctx,
    scene: &Scene,
    t_last: f64,
    key: &str,
    shown: &str,
) -> Result<(), SceneError> {
    let speed = scene.swimmer.speed;
    let tau = scene.run_law.mean() / speed;
    match scene.run_law {
        RunLaw::Infinite => {
            let ratio = speed * t_last / scene.swimmer.radius;
            if ratio > MAX_LENGTH_RATIO {
                return Err(c.value(
                    key,
                    shown.to_string(),
                    format!(
                        "straight swimmers run V·t = {} radii by the last output time t = {}; at most {} \
                         (positions must still resolve the swimmer)",
                        sci(ratio),
                        Num(t_last),
                        Num(MAX_LENGTH_RATIO)
                    ),
                ));
            }
        }
        _ => {
            if t_last / tau > MAX_TICKS {
                return Err(c.value(
                    key,
                    shown.to_string(),
                    format!(
                        "the last output time t = {} is {} mean run times τ̄ = λ̄/V = {}; at most {} \
                         (event times must stay resolved: t + τ̄ > t)",
                        Num(t_last),
                        sci(t_last / tau),
                        Num(tau),
                        Num(MAX_TICKS)
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The last output time against the thermal clock (its step must stay resolved); returns the
/// thermal diffusivity `D_T` (0 without thermal noise).
fn thermal_clock(
    c: &Ctx,
    scene: &Scene,
    t_last: f64,
    key: &str,
    shown: &str,
) -> Result<f64, SceneError> {
    let speed = scene.swimmer.speed;
    let tau = scene.run_law.mean() / speed;
    let mut scale = 0.0;
    if let Some(th) = scene.effects.thermal {
        let side = scene.domain.side().unwrap_or(f64::INFINITY);
        let h = th
            .step
            .unwrap_or(if tau.is_finite() { tau } else { side / speed })
            .min(t_last);
        if h > 0.0 && t_last / h > MAX_TICKS {
            let (k, v) = match th.step {
                Some(s) => ("effects.thermal.step", Num(s).to_string()),
                None => (key, shown.to_string()),
            };
            return Err(c.value(
                k,
                v,
                format!(
                    "the last output time t = {} is {} thermal steps h = {}; at most {} \
                     (the thermal clock must stay resolved)",
                    Num(t_last),
                    sci(t_last / h),
                    Num(h),
                    Num(MAX_TICKS)
                ),
            ));
        }
        scale += th.diffusivity;
    }
    Ok(scale)
}
