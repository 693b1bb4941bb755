//! The model every method shares: the swimmer, its run and tumble laws, the domain, the
//! suspension's density and the far field's exclusion radius, resolved once from a scene
//! ([`Model::from_scene`]). The estimators' configurations (`crate::estimate::drr::DrrConfig`,
//! `crate::estimate::split::SplitConfig`, `crate::estimate::pdf::PdfPredictConfig`) each hold
//! one, next to their own settings and the execution settings (`crate::driver::Exec`).

use crate::domain::Domain;
use crate::scene::Scene;
use crate::swimmer::{RunLaw, SwimmerParams, TumbleLaw};

/// The physical model of a suspension, as every method sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    /// Swimmer `(a, V, β)`.
    pub swimmer: SwimmerParams,
    /// Run-length law.
    pub run_law: RunLaw,
    /// Tumble law.
    pub tumble: TumbleLaw,
    /// Domain.
    pub domain: Domain,
    /// Swimmer number density `n` (1/length³).
    pub density: f64,
    /// Exclusion radius `ε` (length, ≥ 0): runs whose folded path passes within it of a
    /// tracer move it by nothing (the far field's; 0 without one).
    pub exclusion: f64,
}

impl Model {
    /// The model of a validated scene: its swimmer, laws, domain and density, and the
    /// exclusion radius of its far field (0 when the scene has none).
    pub fn from_scene(scene: &Scene) -> Model {
        Model {
            swimmer: scene.swimmer,
            run_law: scene.run_law,
            tumble: scene.tumble,
            domain: scene.domain,
            density: scene.suspension.density,
            exclusion: scene.effects.far_field.map_or(0.0, |f| f.exclusion),
        }
    }

    /// The same swimmers as point dipoles in open space: unbounded domain, no exclusion (the
    /// far field of the entrainment–reorientation split).
    pub fn point_dipoles_in_open_space(self) -> Model {
        Model {
            domain: Domain::unbounded(),
            exclusion: 0.0,
            ..self
        }
    }

    /// The same model with run length `lambda` (the law's kind kept; a fixed length for
    /// infinite runs): how sweeps vary λ.
    pub fn with_run_length(self, lambda: f64) -> Model {
        Model {
            run_law: match self.run_law {
                RunLaw::Exponential(_) => RunLaw::Exponential(lambda),
                _ => RunLaw::Fixed(lambda),
            },
            ..self
        }
    }
}
