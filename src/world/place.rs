//! Where the tracers start: uniform in the box, and outside the swimmers' bodies when the flow
//! has them.

use nalgebra::Vector3;

use super::Plan;
use crate::rng::{stream, Purpose, Stream};

/// A point uniform in the cube `[−L/2, L/2]³` (three draws, x then y then z).
pub(crate) fn draw_point(rng: &mut Stream, side: f64) -> Vector3<f64> {
    use rand::RngExt;
    Vector3::new(
        (rng.random::<f64>() - 0.5) * side,
        (rng.random::<f64>() - 0.5) * side,
        (rng.random::<f64>() - 0.5) * side,
    )
}

/// `plan.tracers` tracers uniform in the box, drawn from `rng` (the realization's stream,
/// before the swimmers).
pub(crate) fn draw_tracers(plan: &Plan, rng: &mut Stream) -> Vec<Vector3<f64>> {
    (0..plan.tracers)
        .map(|_| draw_point(rng, plan.side))
        .collect()
}

/// With bodies in the flow ([`Plan::has_bodies`]), move every tracer that the uniform draw put
/// inside a swimmer's body (`|x − x_j| < a`, minimum image) to a new uniform point outside all
/// of them, drawn from its own stream (`Purpose::TracerPlacement`, realization `r`), so the
/// other draws are unchanged. Tracers are fluid particles: the fluid fills the box minus the
/// bodies. A tracer left on a surface would stay on it for ever (the flow never crosses a
/// surface) and ride with the swimmer, a diffusivity `∝ λ` that no fluid particle has.
pub(crate) fn outside_bodies(
    plan: &Plan,
    r: u64,
    swimmers: &[Vector3<f64>],
    lab: &mut [Vector3<f64>],
) {
    let a2 = plan.swimmer.radius * plan.swimmer.radius;
    let inside = |x: &Vector3<f64>| {
        swimmers
            .iter()
            .any(|s| plan.domain.min_image(&(x - s)).norm_squared() < a2)
    };
    let mut rng: Option<Stream> = None;
    for x in lab.iter_mut() {
        // The bodies fill a fraction Φ < 1 of the box (validated), so this ends; the cap
        // keeps a pathological scene from spinning.
        let mut tries = 0;
        while inside(x) && tries < 10_000 {
            let g = rng.get_or_insert_with(|| stream(plan.seed, Purpose::TracerPlacement, r));
            *x = draw_point(g, plan.side);
            tries += 1;
        }
    }
}
