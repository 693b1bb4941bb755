//! `[effects]`: only the effects listed are built and run.

use super::Ctx;
use crate::kernel::near_field::{TOL_MAX, TOL_MIN};
use crate::scene::error::Num;
use crate::scene::error::SceneError;
use crate::scene::raw::{RawEffects, RawFarField, RawNearField, RawQuantity, RawThermal};
use crate::scene::{Effects, FarField, NearField, Thermal};
use crate::units::Kind;

/// `[effects]` → the effects and their settings (`radius` is the far field's default
/// exclusion).
pub(super) fn check(c: &Ctx, e: RawEffects, radius: f64) -> Result<Effects, SceneError> {
    let near_field = match e.near_field {
        None => None,
        Some(n) => Some(near_field(c, n, radius)?),
    };
    let far_field = match (e.far_field, near_field) {
        (None, _) => None,
        (Some(RawFarField { exclusion: Some(x) }), Some(_)) => {
            return Err(c.value(
                "effects.far_field.exclusion",
                x.to_string(),
                "not allowed with effects.near_field: the near field takes every pair within \
                 near_field.radius (and the body excludes), so the far field needs no exclusion",
            ))
        }
        // With the near field, the far field hands it exactly the pairs within `R_near`.
        (Some(_), Some(n)) => Some(FarField {
            exclusion: n.radius,
        }),
        (Some(f), None) => {
            let key = "effects.far_field.exclusion";
            let q = f.exclusion.unwrap_or(RawQuantity::Num(radius));
            Some(FarField {
                exclusion: c.checked(key, &q, Kind::Length, |x| c.non_negative(key, x))?,
            })
        }
    };
    let thermal = match e.thermal {
        None => None,
        Some(t) => {
            let key = "effects.thermal.diffusivity";
            let dt = t.diffusivity.ok_or_else(|| {
                c.rule(
                    key,
                    "missing required key (thermal diffusivity D_T ≥ 0, length²/time)",
                )
            })?;
            let step = "effects.thermal.step";
            Some(Thermal {
                diffusivity: c.checked(key, &dt, Kind::Diffusivity, |x| c.non_negative(key, x))?,
                step: match t.step {
                    None => None,
                    Some(h) => Some(c.checked(step, &h, Kind::Time, |x| c.positive(step, x))?),
                },
            })
        }
    };
    Ok(Effects {
        far_field,
        thermal,
        near_field,
    })
}

/// `effects.near_field`.
fn near_field(c: &Ctx, n: RawNearField, radius: f64) -> Result<NearField, SceneError> {
    let key = "effects.near_field.radius";
    let q = n
        .radius
        .unwrap_or(RawQuantity::Num(NearField::DEFAULT_RADIUS * radius));
    let r = c.checked(key, &q, Kind::Length, |x| c.positive(key, x))?;
    if r <= radius {
        // Inside the body the squirmer field is not the fluid's: a near field of radius ≤ a
        // would never integrate a pass.
        return Err(c.value(
            key,
            q.to_string(),
            format!(
                "must exceed the swimmer radius a = {} (the near field is the fluid around the \
                 body; the default is {} a)",
                Num(radius),
                NearField::DEFAULT_RADIUS
            ),
        ));
    }
    let key = "effects.near_field.tolerance";
    let tol = n.tolerance.unwrap_or(NearField::DEFAULT_TOLERANCE);
    if !(tol.is_finite() && (TOL_MIN..=TOL_MAX).contains(&tol)) {
        return Err(c.value(
            key,
            Num(tol).to_string(),
            format!(
                "must be a relative tolerance in [{}, {}]",
                Num(TOL_MIN),
                Num(TOL_MAX)
            ),
        ));
    }
    Ok(NearField {
        radius: r,
        tolerance: tol,
    })
}

/// The inverse of [`check`] (with the near field, the far field's exclusion is its radius and
/// is not written).
pub(super) fn raw(e: &Effects) -> RawEffects {
    RawEffects {
        far_field: e.far_field.map(|f| RawFarField {
            exclusion: e.near_field.is_none().then_some(f.exclusion.into()),
        }),
        near_field: e.near_field.map(|n| RawNearField {
            radius: Some(n.radius.into()),
            tolerance: Some(n.tolerance),
        }),
        thermal: e.thermal.map(|t| RawThermal {
            diffusivity: Some(t.diffusivity.into()),
            step: t.step.map(RawQuantity::Num),
        }),
    }
}
