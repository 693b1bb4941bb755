//! The radial proposal every estimator samples positions with, and the fast estimator's
//! mixture of it (see `super::drr`'s module docs).
//!
//! [`Radial`]: a point at distance `ρ` from a centre, `ρ` from `g(ρ) = R/(ρ+R)²` truncated at
//! `ρ_max`, direction uniform; its 3-D density `q(ρ) = g(ρ)/(4πρ² G(ρ_max))` is `∝ 1/(Rρ²)` near
//! the centre and `∝ R/ρ⁴` far away. The fast estimator and the split place chain vertices with
//! one ([`Proposal`]); the displacement-distribution prediction (`super::pdf`) mixes several.

use nalgebra::Vector3;
use rand::{Rng, RngExt};

use crate::domain::Domain;
use crate::swimmer::unit_vector;

/// The radial law `g(ρ) = R/(ρ+R)²` truncated at `ρ_max`, with a uniform direction.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Radial {
    /// Radial scale `R` (length).
    pub(crate) scale: f64,
    /// Truncation `ρ_max` (length; ∞ in open space).
    rho_max: f64,
    /// `G(ρ_max) = ρ_max/(ρ_max + R)`, the mass of the untruncated law below `ρ_max`.
    g_max: f64,
}

impl Radial {
    /// Scale `scale` (clamped to `(0, ρ_max]`), truncated at `rho_max`.
    pub(crate) fn new(scale: f64, rho_max: f64) -> Radial {
        let scale = scale.min(rho_max).max(f64::MIN_POSITIVE);
        let g_max = if rho_max.is_finite() {
            rho_max / (rho_max + scale)
        } else {
            1.0
        };
        Radial {
            scale,
            rho_max,
            g_max,
        }
    }

    /// A point at distance `ρ ~ g` truncated at `ρ_max`, uniform direction.
    #[inline]
    pub(crate) fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Vector3<f64> {
        let v = rng.random::<f64>() * self.g_max;
        // ρ/(ρ+R) = v  ⇒  ρ = R v/(1 − v); v < G(ρ_max) < 1 keeps ρ < ρ_max (clamped for rounding).
        let rho = (self.scale * v / (1.0 - v)).min(self.rho_max);
        unit_vector(rng) * rho
    }

    /// 3-D density at squared distance `rho2` (1/length³).
    #[inline]
    pub(crate) fn density(&self, rho2: f64) -> f64 {
        let rho = rho2.sqrt();
        if rho > self.rho_max {
            return 0.0;
        }
        let r = self.scale;
        // g(ρ)/(4πρ² G) with g = R/(ρ+R)²; +∞ only at ρ = 0 exactly, where the weight 1/q = 0
        // the callers use is the right limit.
        r / ((rho + r) * (rho + r) * 4.0 * std::f64::consts::PI * rho2 * self.g_max)
    }
}

/// The proposal mixture for the vertices of a chain of runs (see `super::drr`'s module docs):
/// uniform in the box with weight `w_uniform`, radial around a vertex otherwise.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Proposal {
    /// Mixture weights (uniform, start, end); sum to 1.
    pub(crate) w_uniform: f64,
    pub(crate) w_ends: f64,
    /// The radial component, of scale `R` (the mean run length, or the fast estimator's
    /// exclusion radius when larger; at most `L/2`), truncated at `L/2` in a box.
    radial: Radial,
    /// `1 / V_box` (0 in open space).
    pub(crate) inv_volume: f64,
}

impl Proposal {
    /// Radial scale `scale` (length); in a box, the uniform component has weight 0.2.
    pub(crate) fn new(domain: Domain, scale: f64) -> Proposal {
        Proposal::with_uniform(domain, scale, 0.2)
    }

    /// Radial scale `scale` (length); in a box, the uniform component has weight `w_uniform`
    /// (in `(0, 1)`; ignored in open space, where there is no uniform component).
    pub(crate) fn with_uniform(domain: Domain, scale: f64, w_uniform: f64) -> Proposal {
        let (rho_max, inv_volume, w_uniform) = match domain.side() {
            None => (f64::INFINITY, 0.0, 0.0),
            Some(l) => (0.5 * l, 1.0 / (l * l * l), w_uniform),
        };
        Proposal {
            w_uniform,
            w_ends: 0.5 * (1.0 - w_uniform),
            radial: Radial::new(scale, rho_max),
            inv_volume,
        }
    }

    /// A point of the radial component.
    #[inline]
    pub(crate) fn sample_radial<R: Rng + ?Sized>(&self, rng: &mut R) -> Vector3<f64> {
        self.radial.sample(rng)
    }

    /// 3-D density of the radial component at squared distance `rho2` (1/length³).
    #[inline]
    pub(crate) fn radial_density(&self, rho2: f64) -> f64 {
        self.radial.density(rho2)
    }
}

/// `x`, or 0 when it is not finite (a weight `1/q` at a singular point of the proposal).
#[inline]
pub(crate) fn finite_or_zero(x: f64) -> f64 {
    if x.is_finite() {
        x
    } else {
        0.0
    }
}
