//! Organism presets (`[swimmer] preset = "e_coli"`): a radius and speed with units, `β`, the
//! run law and the tumble law of a real swimmer, each filling the key the scene leaves out
//! (an explicit key overrides the preset's). Their sources and the model's simplifications
//! are in `docs/experiments.md`; the numbers live only here.

use super::raw::{RawQuantity, RawRunLaw, RawSwimmer, RawTumble, RunLawName, TumbleLawName};

/// One organism.
#[derive(Debug, Clone, Copy)]
pub struct Preset {
    /// `swimmer.preset` name.
    pub name: &'static str,
    /// Radius `a` of the squirmer that stands for the organism.
    pub radius: &'static str,
    /// Swimming speed `V`.
    pub speed: &'static str,
    /// `β = κ/(V a²)`: > 0 pusher, < 0 puller.
    pub beta: f64,
    /// Run-length law.
    pub run_law: RunLawName,
    /// (Mean) run length, `V` times the (mean) run time.
    pub run_length: &'static str,
    /// Tumble law.
    pub tumble: TumbleLawName,
    /// `angle_deg` of a fixed-angle tumble.
    pub angle_deg: Option<f64>,
    /// One line: what the preset stands for.
    pub summary: &'static str,
}

/// The presets.
pub const PRESETS: &[Preset] = &[
    // Drescher et al. 2011: κ = Fℓ/(8πη) with F = 0.42 pN, ℓ = 1.9 µm, η = 1 mPa·s gives
    // 31.75 µm³/s; at V = 22 µm/s and a = 1 µm, β = κ/(V a²) = 1.44. Runs: Berg & Brown 1972
    // (exponential, mean 0.86 s, so λ = 22 µm/s × 0.86 s; mean turning angle 68°).
    Preset {
        name: "e_coli",
        radius: "1 um",
        speed: "22 um/s",
        beta: 1.44,
        run_law: RunLawName::Exponential,
        run_length: "18.92 um",
        tumble: TumbleLawName::FixedAngle,
        angle_deg: Some(68.0),
        summary: "E. coli as a pusher squirmer: a = 1 µm, V = 22 µm/s, β = 1.44, exponential \
                  runs of 0.86 s, tumbles of 68°",
    },
    // Leptos et al. 2009 (a ≈ 5 µm, V ≈ 100 µm/s); β from the Stokes drag 6πηaV and a dipole
    // arm ℓ of one radius, β = (3/4) ℓ/a (an estimate, see docs/experiments.md); runs of 10 s (Polin et al.
    // 2009: synchronous beating of the order of 10 s between asynchronous turns).
    Preset {
        name: "c_reinhardtii",
        radius: "5 um",
        speed: "100 um/s",
        beta: -0.75,
        run_law: RunLawName::Exponential,
        run_length: "1000 um",
        tumble: TumbleLawName::Uniform,
        angle_deg: None,
        summary: "C. reinhardtii as a puller squirmer: a = 5 µm, V = 100 µm/s, β = −0.75, \
                  exponential runs of 10 s, uniform tumbles",
    },
    // Howse et al. 2007 (Pt–polystyrene Janus spheres, 1.62 µm across, up to about 3 µm/s);
    // no stresslet (β = 0); rotational diffusion D_r = kT/(8πηa³) at 20 °C (η = 1 mPa·s)
    // stands as uniform tumbles at rate 2 D_r (the same orientation correlation time
    // 1/(2 D_r) = 1.65 s, so λ = 3 µm/s × 1.65 s).
    Preset {
        name: "janus_colloid",
        radius: "0.81 um",
        speed: "3 um/s",
        beta: 0.0,
        run_law: RunLawName::Exponential,
        run_length: "4.95 um",
        tumble: TumbleLawName::Uniform,
        angle_deg: None,
        summary: "a Pt–polystyrene Janus colloid as a neutral squirmer: a = 0.81 µm, \
                  V = 3 µm/s, β = 0, rotational diffusion as tumbles every 1.65 s",
    },
];

/// The preset called `name`.
pub fn find(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name)
}

/// The preset names, quoted and comma separated, for messages.
pub fn names() -> String {
    PRESETS
        .iter()
        .map(|p| format!("\"{}\"", p.name))
        .collect::<Vec<_>>()
        .join(", ")
}

impl Preset {
    /// `s` with every key it leaves out taken from this preset (the preset key removed).
    pub fn fill(&self, s: RawSwimmer) -> RawSwimmer {
        let text = |t: &str| Some(RawQuantity::Text(t.to_string()));
        RawSwimmer {
            preset: None,
            radius: s.radius.or_else(|| text(self.radius)),
            speed: s.speed.or_else(|| text(self.speed)),
            beta: s.beta.or(Some(self.beta)),
            run: s.run.or_else(|| {
                Some(RawRunLaw {
                    law: self.run_law,
                    length: text(self.run_length),
                })
            }),
            tumble: s.tumble.or(Some(RawTumble {
                law: self.tumble,
                angle_deg: self.angle_deg,
                mean_cosine: None,
            })),
        }
    }
}
