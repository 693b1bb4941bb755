//! Effects: what moves the tracers. Each effect is its own module implementing the interfaces
//! of [`crate::world::effect`]: a kind ([`EffectKind`]: its name, its counters, its settings
//! from the scene), a configured effect ([`crate::world::EffectSpec`]: what the loops and the
//! cost estimate need to know, its share of the work), and its state in one realization under
//! the event loop and under time stepping. Only the effects the scene turns on are built: an
//! effect that is off costs nothing.
//!
//! | effect | scene key | acts through | module |
//! |---|---|---|---|
//! | far field | `effects.far_field` | swimmers' runs: the stresslet displacement of a tracer held at its run-start position | [`far_field`] |
//! | near field | `effects.near_field` | swimmers' runs that pass within `R_near` of a tracer: the tracer's motion integrated in the full squirmer field | [`near_field`] |
//! | thermal | `effects.thermal` | its own clock: independent Brownian steps of each tracer | [`thermal`] |
//!
//! The built-in registry ([`EffectRegistry::builtin`]) lists them in this order, the order of
//! their channels. The far field excludes the pairs within its radius and hands them on
//! ([`crate::world::HandOff`]); the near field resolves that radius, so with both on each pair
//! is counted once and the near field's search costs nothing.
//!
//! # Adding an effect
//! 1. a module here implementing [`EffectKind`] and [`crate::world::EffectSpec`], with its
//!    states under the event loop ([`crate::world::Effect`]) and time stepping
//!    ([`crate::world::StepEffect`]);
//! 2. its table in the scene (`scene::raw::RawEffects`, one checked field in
//!    `scene::validate`, one field of [`crate::scene::Effects`]);
//! 3. one line in [`EffectRegistry::builtin`].
//!
//! An effect defined outside the crate needs only step 1 and a registration (see
//! [`crate::world::effect`]); `tests/custom_effect.rs` does that.
//!
//! The loops apply what an effect returns to every tracer's total displacement and, when
//! the scene has more than one effect, to the effect's own channel, so MSD(t) is reported per
//! effect with the cross terms between effects ([`crate::measure::msd`]).

pub mod far_field;
pub mod near_field;
pub mod proximity;
pub mod thermal;

use std::sync::Arc;

use crate::world::{EffectKind, EffectRegistry};

impl EffectRegistry {
    /// stir's own effects: far field, near field, thermal noise (channel order).
    pub fn builtin() -> EffectRegistry {
        let kinds: [Arc<dyn EffectKind>; 3] = [
            Arc::new(far_field::FarFieldKind),
            Arc::new(near_field::NearFieldKind),
            Arc::new(thermal::ThermalKind),
        ];
        let mut r = EffectRegistry::empty();
        for k in kinds {
            r.register(k);
        }
        r
    }
}
