//! Values that may carry a unit ([`RawQuantity`]): a plain number stays as it is; a number
//! with a unit is read by [`crate::units`] and converted to swimmer units with the scene's
//! [`Scale`]. Range errors then show the value as the user wrote it (`"-3 um"`), not the
//! converted number.

use super::Ctx;
use crate::scene::error::SceneError;
use crate::scene::raw::RawQuantity;
use crate::units::{self, Kind, Scale};

/// The rule of a unit given where the scene has no physical scale.
const NO_SCALE: &str = "a value with a physical unit needs the swimmer's radius and speed in \
                        physical units too (swimmer.radius = \"1 um\" and swimmer.speed = \
                        \"20 um/s\", or swimmer.preset): they set the swimmer units every value \
                        is converted to";

impl<'a> Ctx<'a> {
    /// This context with the scene's physical scale (`None`: a scene without units).
    pub(super) fn with_scale(&self, scale: Option<Scale>) -> Ctx<'a> {
        Ctx {
            file: self.file,
            scale,
        }
    }

    /// `q` (under `key`) as a number of `kind` in the scene's units: a plain number as it is;
    /// a number with a unit converted to swimmer units (a volume fraction needs no scale).
    pub(super) fn qty(&self, key: &str, q: &RawQuantity, kind: Kind) -> Result<f64, SceneError> {
        let text = match q {
            RawQuantity::Num(x) => return Ok(*x),
            RawQuantity::Text(t) => t,
        };
        let base = units::parse_as(text, kind)
            .map_err(|e| self.value(key, q.to_string(), e.to_string()))?;
        match (self.scale, kind) {
            (_, Kind::Fraction) => Ok(base),
            (Some(s), _) => Ok(s.to_swimmer(kind, base)),
            (None, _) => Err(self.value(key, q.to_string(), NO_SCALE)),
        }
    }

    /// `q` read by [`Ctx::qty`], then checked by `check`, whose errors show `q` as written.
    pub(super) fn checked(
        &self,
        key: &str,
        q: &RawQuantity,
        kind: Kind,
        check: impl FnOnce(f64) -> Result<f64, SceneError>,
    ) -> Result<f64, SceneError> {
        let x = self.qty(key, q, kind)?;
        check(x).map_err(|e| as_written(e, q))
    }

    /// `q` under `key`, which takes a plain number only (a ratio such as `λ/L`).
    pub(super) fn plain(&self, key: &str, q: &RawQuantity) -> Result<f64, SceneError> {
        match q {
            RawQuantity::Num(x) => Ok(*x),
            RawQuantity::Text(_) => Err(self.value(
                key,
                q.to_string(),
                "takes a plain number (a dimensionless ratio), without a unit",
            )),
        }
    }

    /// Each value of `v` read by [`Ctx::qty`].
    pub(super) fn qty_list(
        &self,
        key: &str,
        v: &[RawQuantity],
        kind: Kind,
    ) -> Result<Vec<f64>, SceneError> {
        v.iter().map(|q| self.qty(key, q, kind)).collect()
    }
}

/// `e` with its value shown as `q` was written, when `q` carries a unit (a value error's value
/// is otherwise the converted number).
pub(super) fn as_written(e: SceneError, q: &RawQuantity) -> SceneError {
    match (e, q) {
        (
            SceneError::Value {
                file, key, rule, ..
            },
            RawQuantity::Text(_),
        ) => SceneError::Value {
            file,
            key,
            value: q.to_string(),
            rule,
        },
        (e, _) => e,
    }
}

/// `x` under `key` of a scene with units, written back as a string in µm and s (`"1 um"`):
/// used for the radius and the speed, whose unit factor is 1, so the text reads back to
/// exactly `x`.
pub(super) fn with_unit(x: f64, unit: &str) -> RawQuantity {
    RawQuantity::Text(format!("{} {unit}", crate::scene::error::fmt_num(x)))
}
