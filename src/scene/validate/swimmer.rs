//! `[swimmer]`: radius, speed, dipole strength, the run-length law and the tumble law.

use super::quantity::{as_written, with_unit};
use super::{Ctx, MAX_ABS_BETA};
use crate::scene::error::{Num, SceneError};
use crate::scene::presets;
use crate::scene::raw::{RawQuantity, RawRunLaw, RawSwimmer, RawTumble, RunLawName, TumbleLawName};
use crate::swimmer::{RunLaw, SwimmerParams, TumbleLaw};
use crate::units::{self, Kind, Scale};

/// `[swimmer]` → the swimmer's parameters and laws, and the physical scale when the radius and
/// speed carry units (the radius and speed are then 1: the scene is in swimmer units).
pub(super) fn check(
    c: &Ctx,
    s: RawSwimmer,
) -> Result<(SwimmerParams, RunLaw, TumbleLaw, Option<Scale>), SceneError> {
    let s = match &s.preset {
        None => s,
        Some(name) => presets::find(name)
            .ok_or_else(|| {
                c.value(
                    "swimmer.preset",
                    format!("{name:?}"),
                    format!("unknown preset (known: {})", presets::names()),
                )
            })?
            .fill(s),
    };
    let scale = scale(c, &s)?;
    let c = &c.with_scale(scale);
    let (radius, speed) = match scale {
        Some(_) => (1.0, 1.0),
        None => (
            c.checked(
                "swimmer.radius",
                &s.radius.unwrap_or(RawQuantity::Num(1.0)),
                Kind::Length,
                |x| c.length_at_most("swimmer.radius", x),
            )?,
            c.checked(
                "swimmer.speed",
                &s.speed.unwrap_or(RawQuantity::Num(1.0)),
                Kind::Speed,
                |x| c.length("swimmer.speed", x),
            )?,
        ),
    };
    let beta = s.beta.unwrap_or(2.0);
    if !(beta.is_finite() && beta.abs() <= MAX_ABS_BETA) {
        return Err(c.value(
            "swimmer.beta",
            Num(beta).to_string(),
            format!(
                "must be a finite number with |beta| ≤ {}",
                Num(MAX_ABS_BETA)
            ),
        ));
    }
    let params = SwimmerParams {
        radius,
        speed,
        beta,
    };
    let run = s.run.ok_or_else(|| {
        c.rule(
            "swimmer.run",
            "missing required key (e.g. run = { law = \"fixed\", length = 100.0 })",
        )
    })?;
    Ok((params, run_law(c, run)?, tumble(c, s.tumble)?, scale))
}

/// The physical scale set by a radius and a speed that both carry units; `None` when neither
/// does; an error when only one does.
fn scale(c: &Ctx, s: &RawSwimmer) -> Result<Option<Scale>, SceneError> {
    use RawQuantity::Text;
    let other = |key: &str, q: &Option<RawQuantity>, has: &str, example: &str| match q {
        None => c.rule(
            key,
            format!(
                "missing: with swimmer.{has} in physical units this key needs a unit too (e.g. \
                 {example}): the radius and the speed together set the swimmer units"
            ),
        ),
        Some(q) => c.value(
            key,
            q.to_string(),
            format!(
                "needs a unit (e.g. {example}) when swimmer.{has} has one: the radius and the \
                 speed together set the swimmer units"
            ),
        ),
    };
    match (&s.radius, &s.speed) {
        (Some(Text(a)), Some(Text(v))) => Ok(Some(Scale {
            radius_um: physical(c, "swimmer.radius", a, Kind::Length)?,
            speed_um_s: physical(c, "swimmer.speed", v, Kind::Speed)?,
        })),
        (Some(Text(_)), q) => Err(other("swimmer.speed", q, "radius", "\"20 um/s\"")),
        (q, Some(Text(_))) => Err(other("swimmer.radius", q, "speed", "\"1 um\"")),
        _ => Ok(None),
    }
}

/// The radius or the speed with a unit, in µm or µm/s, in the range of lengths.
fn physical(c: &Ctx, key: &str, text: &str, kind: Kind) -> Result<f64, SceneError> {
    let q = RawQuantity::Text(text.to_string());
    let x = units::parse_as(text, kind).map_err(|e| c.value(key, q.to_string(), e.to_string()))?;
    c.length(key, x).map_err(|e| as_written(e, &q))
}

fn run_law(c: &Ctx, r: RawRunLaw) -> Result<RunLaw, SceneError> {
    let key = "swimmer.run.length";
    Ok(match (r.law, r.length) {
        (RunLawName::Infinite, None) => RunLaw::Infinite,
        (RunLawName::Infinite, Some(l)) => {
            return Err(c.value(
                key,
                l.to_string(),
                "not allowed with law = \"infinite\" (infinite runs have no length)",
            ))
        }
        (law, None) => {
            return Err(c.rule(
                key,
                format!("missing required key for law = \"{}\"", law.as_str()),
            ))
        }
        (RunLawName::Fixed, Some(l)) => {
            RunLaw::Fixed(c.checked(key, &l, Kind::Length, |x| c.length(key, x))?)
        }
        (RunLawName::Exponential, Some(l)) => {
            RunLaw::Exponential(c.checked(key, &l, Kind::Length, |x| c.length(key, x))?)
        }
    })
}

fn tumble(c: &Ctx, t: Option<RawTumble>) -> Result<TumbleLaw, SceneError> {
    let Some(t) = t else {
        return Ok(TumbleLaw::Uniform);
    };
    // Keys of the other laws are errors, not silently ignored.
    let foreign: &[(&str, Option<f64>)] = match t.law {
        TumbleLawName::Uniform => &[("angle_deg", t.angle_deg), ("mean_cosine", t.mean_cosine)],
        TumbleLawName::FixedAngle => &[("mean_cosine", t.mean_cosine)],
        TumbleLawName::MeanCosine => &[("angle_deg", t.angle_deg)],
    };
    let law_name = t.law.as_str();
    for (k, v) in foreign {
        if let Some(v) = v {
            return Err(c.value(
                &format!("swimmer.tumble.{k}"),
                Num(*v).to_string(),
                format!("not allowed with law = \"{law_name}\""),
            ));
        }
    }
    Ok(match t.law {
        TumbleLawName::FixedAngle => {
            let key = "swimmer.tumble.angle_deg";
            let deg = t
                .angle_deg
                .ok_or_else(|| c.rule(key, "missing required key for law = \"fixed_angle\""))?;
            if !(deg.is_finite() && (0.0..=180.0).contains(&deg)) {
                return Err(c.value(
                    key,
                    Num(deg).to_string(),
                    "must be an angle in degrees in [0, 180]",
                ));
            }
            TumbleLaw::FixedAngle(deg.to_radians())
        }
        TumbleLawName::MeanCosine => {
            let key = "swimmer.tumble.mean_cosine";
            let g = t
                .mean_cosine
                .ok_or_else(|| c.rule(key, "missing required key for law = \"mean_cosine\""))?;
            if !(g.is_finite() && g > -1.0 && g < 1.0) {
                return Err(c.value(
                    key,
                    Num(g).to_string(),
                    "must be a number in (-1, 1) (open interval)",
                ));
            }
            TumbleLaw::MeanCosine(g)
        }
        TumbleLawName::Uniform => TumbleLaw::Uniform,
    })
}

/// The inverse of [`check`]: every key written out. The tumble angle is stored in radians; the
/// nearest input in degrees that converts back to exactly the stored value is written. With a
/// physical scale the radius and speed are written with their units (µm, µm/s: the text reads
/// back to exactly the scale), and every other value in swimmer units.
pub(super) fn raw(
    p: &SwimmerParams,
    run: RunLaw,
    tumble: TumbleLaw,
    scale: Option<Scale>,
) -> RawSwimmer {
    let run = match run {
        RunLaw::Fixed(l) => RawRunLaw {
            law: RunLawName::Fixed,
            length: Some(l.into()),
        },
        RunLaw::Exponential(l) => RawRunLaw {
            law: RunLawName::Exponential,
            length: Some(l.into()),
        },
        RunLaw::Infinite => RawRunLaw {
            law: RunLawName::Infinite,
            length: None,
        },
    };
    let (law, angle_deg, mean_cosine) = match tumble {
        TumbleLaw::Uniform => (TumbleLawName::Uniform, None, None),
        TumbleLaw::FixedAngle(th) => (
            TumbleLawName::FixedAngle,
            Some(super::preimage(th.to_degrees(), th, |d| d.to_radians())),
            None,
        ),
        TumbleLaw::MeanCosine(g) => (TumbleLawName::MeanCosine, None, Some(g)),
    };
    let (radius, speed) = match scale {
        Some(s) => (
            with_unit(s.radius_um, "um"),
            with_unit(s.speed_um_s, "um/s"),
        ),
        None => (p.radius.into(), p.speed.into()),
    };
    RawSwimmer {
        preset: None,
        radius: Some(radius),
        speed: Some(speed),
        beta: Some(p.beta),
        run: Some(run),
        tumble: Some(RawTumble {
            law,
            angle_deg,
            mean_cosine,
        }),
    }
}
