//! `[domain]`, `[suspension]` and `[tracers]`: where the swimmers live and how many there are.

use super::quantity::as_written;
use super::{
    density_from_volume_fraction, preimage, Ctx, MAX_SWIMMERS, MAX_TRACERS, MAX_VOLUME_FRACTION,
};
use crate::domain::{Boundary, Domain};
use crate::scene::error::{Num, SceneError};
use crate::scene::raw::{BcName, RawDomain, RawQuantity, RawSuspension};
use crate::scene::{Suspension, SuspensionKey, TracerMotion};
use crate::units::Kind;

/// `[domain]` → the domain and its side (`None` when unbounded).
pub(super) fn domain(
    c: &Ctx,
    d: RawDomain,
    radius: f64,
) -> Result<(Domain, Option<f64>), SceneError> {
    let mut side = None;
    let domain = match (d.bc, d.side) {
        (None, None) | (Some(BcName::Unbounded), None) => Domain::unbounded(),
        (None, Some(_)) => {
            return Err(c.rule(
                "domain.bc",
                "missing required key (\"unbounded\", \"periodic\" or \"antipodal\")",
            ))
        }
        (Some(BcName::Unbounded), Some(l)) => {
            return Err(c.value(
                "domain.box",
                l.to_string(),
                "not allowed with bc = \"unbounded\" (unbounded space has no box)",
            ))
        }
        (Some(bc), None) => {
            return Err(c.rule(
                "domain.box",
                format!("missing required key for bc = \"{}\"", bc.as_str()),
            ))
        }
        (Some(bc), Some(q)) => {
            let l = c.checked("domain.box", &q, Kind::Length, |l| box_side(c, l, radius))?;
            let b = match bc {
                BcName::Periodic => Boundary::Periodic,
                BcName::Antipodal => Boundary::Antipodal,
                BcName::Unbounded => unreachable!("matched above"),
            };
            side = Some(l);
            Domain::new(b, l)
        }
    };
    Ok((domain, side))
}

/// `domain.box = l`: a length whose cube is finite, larger than the swimmer's diameter.
fn box_side(c: &Ctx, l: f64, radius: f64) -> Result<f64, SceneError> {
    let l = c.length("domain.box", l)?;
    // Counts and densities use L³.
    if !(l * l * l).is_finite() {
        return Err(c.value(
            "domain.box",
            Num(l).to_string(),
            "too large: box³ must be a finite number",
        ));
    }
    if l <= 2.0 * radius {
        return Err(c.value(
            "domain.box",
            Num(l).to_string(),
            format!(
                "must be larger than the swimmer diameter 2·radius = {}",
                Num(2.0 * radius)
            ),
        ));
    }
    Ok(l)
}

/// `[suspension]` → the number density and, in a box of side `side`, the swimmer count.
pub(super) fn suspension(
    c: &Ctx,
    su: RawSuspension,
    radius: f64,
    side: Option<f64>,
) -> Result<Suspension, SceneError> {
    let found: Vec<&str> = [
        ("swimmers", su.swimmers.is_some()),
        ("density", su.density.is_some()),
        ("volume_fraction", su.volume_fraction.is_some()),
    ]
    .iter()
    .filter(|(_, on)| *on)
    .map(|(k, _)| *k)
    .collect();
    if found.len() != 1 {
        let what = match found.len() {
            0 => "none".to_string(),
            2 => format!("{} and {}", found[0], found[1]),
            _ => "swimmers, density and volume_fraction".to_string(),
        };
        return Err(c.rule(
            "suspension",
            format!("give exactly one of swimmers, density, volume_fraction (found {what})"),
        ));
    }
    if let Some(nsw) = su.swimmers {
        let key = "suspension.swimmers";
        let nsw = c.int(key, nsw, 0, MAX_SWIMMERS as i64)? as u64;
        let Some(l) = side else {
            return Err(c.value(
                key,
                nsw.to_string(),
                "needs a box (domain.bc = \"periodic\" or \"antipodal\" with domain.box); \
                 in unbounded space give density or volume_fraction",
            ));
        };
        return Ok(Suspension {
            density: nsw as f64 / (l * l * l),
            swimmers: Some(nsw),
            given: SuspensionKey::Swimmers,
        });
    }
    let (key, q, density, given) = match su.density {
        Some(q) => {
            let key = "suspension.density";
            let n = c.checked(key, &q, Kind::Density, |n| c.non_negative(key, n))?;
            (key, q, n, SuspensionKey::Density)
        }
        None => {
            let key = "suspension.volume_fraction";
            let q = su.volume_fraction.unwrap_or(RawQuantity::Num(f64::NAN));
            let n = c.checked(key, &q, Kind::Fraction, |phi| {
                volume_fraction(c, phi, radius)
            })?;
            (key, q, n, SuspensionKey::VolumeFraction)
        }
    };
    let swimmers = match side {
        Some(l) => Some(count_in_box(c, key, density, l).map_err(|e| as_written(e, &q))?),
        None => None,
    };
    Ok(Suspension {
        density,
        swimmers,
        given,
    })
}

/// `suspension.volume_fraction = Φ` → the number density `Φ/((4π/3) a³)`.
fn volume_fraction(c: &Ctx, phi: f64, radius: f64) -> Result<f64, SceneError> {
    let key = "suspension.volume_fraction";
    if !(phi.is_finite() && (0.0..=MAX_VOLUME_FRACTION).contains(&phi)) {
        return Err(c.value(
            key,
            Num(phi).to_string(),
            format!(
                "must be a number in [0, {}] (the dilute-suspension model)",
                MAX_VOLUME_FRACTION
            ),
        ));
    }
    let n = density_from_volume_fraction(phi, radius);
    if !n.is_finite() {
        return Err(c.value(
            key,
            Num(phi).to_string(),
            format!(
                "gives a non-finite number density Φ/((4π/3) a³) with radius = {}",
                Num(radius)
            ),
        ));
    }
    Ok(n)
}

/// The swimmer count `round(n L³)` of density `n` (given under `key`) in a box of side `l`.
fn count_in_box(c: &Ctx, key: &str, n: f64, l: f64) -> Result<u64, SceneError> {
    let count = (n * l * l * l).round();
    if count > MAX_SWIMMERS as f64 {
        return Err(c.value(
            key,
            Num(n).to_string(),
            format!(
                "gives round(n·box³) = {} swimmers in the box, more than the limit {}",
                Num(count),
                MAX_SWIMMERS
            ),
        ));
    }
    Ok(count as u64)
}

/// `[tracers] count` (default 1).
pub(super) fn tracers(c: &Ctx, count: Option<i64>) -> Result<u64, SceneError> {
    Ok(c.int("tracers.count", count.unwrap_or(1), 0, MAX_TRACERS as i64)? as u64)
}

/// `[tracers] motion` (default `"advected"`); `"fixed"` is refused with time stepping, whose
/// tracers move continuously (`timestep`: the scene's `[measure.msd] method` is time stepping).
pub(super) fn motion(
    c: &Ctx,
    motion: Option<&str>,
    timestep: bool,
) -> Result<TracerMotion, SceneError> {
    let key = "tracers.motion";
    match motion {
        None | Some("advected") => Ok(TracerMotion::Advected),
        Some("fixed") if timestep => Err(c.value(
            key,
            "\"fixed\"".into(),
            "is the event engine's model; time stepping (measure.msd.method = \"timestep\") \
             moves tracers continuously: use \"advected\" or method = \"events\"",
        )),
        Some("fixed") => Ok(TracerMotion::Fixed),
        Some(other) => Err(c.value(
            key,
            format!("{other:?}"),
            "must be \"advected\" or \"fixed\"",
        )),
    }
}

/// The inverse of [`domain`].
pub(super) fn raw_domain(d: &Domain) -> RawDomain {
    RawDomain {
        bc: Some(match d.boundary() {
            Boundary::Unbounded => BcName::Unbounded,
            Boundary::Periodic => BcName::Periodic,
            Boundary::Antipodal => BcName::Antipodal,
        }),
        side: d.side().map(RawQuantity::Num),
    }
}

/// The inverse of [`suspension`]: the key the user gave. A volume fraction is stored as a
/// density; the nearest fraction that converts back to exactly that density is written.
pub(super) fn raw_suspension(s: &Suspension, radius: f64) -> RawSuspension {
    let n = s.density;
    match s.given {
        SuspensionKey::Swimmers => RawSuspension {
            swimmers: s.swimmers.map(|v| v as i64),
            ..Default::default()
        },
        SuspensionKey::Density => RawSuspension {
            density: Some(n.into()),
            ..Default::default()
        },
        SuspensionKey::VolumeFraction => {
            let guess = n * (4.0 * std::f64::consts::PI / 3.0) * radius.powi(3);
            RawSuspension {
                volume_fraction: Some(
                    preimage(guess, n, |phi| density_from_volume_fraction(phi, radius)).into(),
                ),
                ..Default::default()
            }
        }
    }
}
