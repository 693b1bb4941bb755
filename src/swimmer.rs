//! The swimmer model: size, speed and dipole strength, run-length laws and tumble laws.

use nalgebra::Vector3;
use rand::Rng;
use rand::RngExt;

/// Parameters of one spherical squirmer. Lengths in units of choice (default `a = 1`),
/// speeds in length/time (default `V = 1`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwimmerParams {
    /// Radius `a` (length), > 0.
    pub radius: f64,
    /// Swimming speed `V` (length/time), > 0.
    pub speed: f64,
    /// Dimensionless dipole strength `β = κ/(V a²)`; `β > 0` pusher, `β < 0` puller.
    pub beta: f64,
}

impl SwimmerParams {
    /// Dipole strength `κ = β V a²` (length³/time); far-field velocity `κ (3cos²θ − 1) r̂ / r²`.
    pub fn kappa(&self) -> f64 {
        self.beta * self.speed * self.radius * self.radius
    }

    /// `κ/V = β a²` (length²): the factor that turns kernel displacements into lengths.
    pub fn kappa_over_v(&self) -> f64 {
        self.beta * self.radius * self.radius
    }

    /// First squirmer mode `B1 = 3V/2` (length/time).
    pub fn b1(&self) -> f64 {
        1.5 * self.speed
    }

    /// Second squirmer mode `B2 = −2κ/a² = −2βV` (length/time). Pushers have `B2 < 0`.
    /// The squirmer literature's ratio `B2/B1` equals `−4β/3`.
    pub fn b2(&self) -> f64 {
        -2.0 * self.beta * self.speed
    }

    /// Bulk diffusivity `D_bulk = (4π/3)(κ/V)² n V` for number density `n` (1/length³).
    pub fn d_bulk(&self, density: f64) -> f64 {
        let kv = self.kappa_over_v();
        4.0 * std::f64::consts::PI / 3.0 * kv * kv * density * self.speed
    }
}

/// Distribution of run lengths (lengths; the run time is `length / V`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RunLaw {
    /// Every run has length `λ`.
    Fixed(f64),
    /// Run lengths are exponential with mean `λ` (Poisson tumbling, as for *E. coli*).
    Exponential(f64),
    /// Straight swimmers that never tumble.
    Infinite,
}

impl RunLaw {
    /// Mean run length `λ̄` (∞ for [`RunLaw::Infinite`]).
    pub fn mean(&self) -> f64 {
        match *self {
            RunLaw::Fixed(l) | RunLaw::Exponential(l) => l,
            RunLaw::Infinite => f64::INFINITY,
        }
    }

    /// Draw one run length.
    #[inline(always)]
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match *self {
            RunLaw::Fixed(l) => l,
            RunLaw::Exponential(l) => -l * open01(rng).ln(),
            RunLaw::Infinite => f64::INFINITY,
        }
    }

    /// Remaining length of the run in progress at a random time in the stationary state
    /// (the forward recurrence length): uniform on `[0, λ]` for fixed runs, exponential again
    /// for exponential runs (memoryless), ∞ for infinite runs.
    pub fn sample_residual<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match *self {
            RunLaw::Fixed(l) => l * rng.random::<f64>(),
            RunLaw::Exponential(_) | RunLaw::Infinite => self.sample(rng),
        }
    }

    /// Short name used in CSV output.
    pub fn name(&self) -> &'static str {
        match self {
            RunLaw::Fixed(_) => "fixed",
            RunLaw::Exponential(_) => "exponential",
            RunLaw::Infinite => "infinite",
        }
    }
}

/// How a swimmer picks its new direction at a tumble.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TumbleLaw {
    /// New direction uniform on the sphere, independent of the old one.
    Uniform,
    /// Turn by a fixed polar angle (radians) about the old direction, azimuth uniform.
    /// Mean cosine `cos θ`.
    FixedAngle(f64),
    /// Von Mises–Fisher turn with the given mean cosine `g = ⟨k_new·k_old⟩ ∈ (−1, 1)`
    /// (about 0.33 for *E. coli*). `g < 0` turns backwards (mirror of the `|g|` law).
    MeanCosine(f64),
}

impl TumbleLaw {
    /// Mean cosine of the turning angle, `⟨k_new·k_old⟩`.
    pub fn mean_cosine(&self) -> f64 {
        match *self {
            TumbleLaw::Uniform => 0.0,
            TumbleLaw::FixedAngle(t) => t.cos(),
            TumbleLaw::MeanCosine(g) => g,
        }
    }

    /// Short name used in CSV output, e.g. `uniform`, `angle:68`, `cos:0.33`.
    pub fn label(&self) -> String {
        match *self {
            TumbleLaw::Uniform => "uniform".into(),
            // Stored in radians: back in degrees to 12 digits, so 60° reads `angle:60`
            // rather than `angle:59.99999999999999`.
            TumbleLaw::FixedAngle(t) => format!("angle:{}", crate::numfmt::sig(t.to_degrees(), 12)),
            TumbleLaw::MeanCosine(g) => format!("cos:{g}"),
        }
    }

    /// Draw the new direction given the old unit direction `k`.
    // Always inlined: its callers are compiled for their vector path, and a separate copy
    // would be compiled for the baseline target.
    #[inline(always)]
    pub fn tumble<R: Rng + ?Sized>(&self, k: &Vector3<f64>, rng: &mut R) -> Vector3<f64> {
        match *self {
            TumbleLaw::Uniform => unit_vector(rng),
            TumbleLaw::FixedAngle(theta) => rotate_about(k, theta.cos(), rng),
            TumbleLaw::MeanCosine(g) => {
                let conc = vmf_concentration_cached(g.abs());
                let c = vmf_cosine(conc, rng);
                rotate_about(k, if g < 0.0 { -c } else { c }, rng)
            }
        }
    }
}

/// A uniform number in (0, 1], safe for `ln`.
#[inline(always)]
pub fn open01<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    1.0 - rng.random::<f64>()
}

/// A direction uniform on the unit sphere (Marsaglia 1972: a point uniform in the unit disk,
/// mapped onto the sphere; no trigonometric calls, 4/π pairs of draws on average).
#[inline(always)]
pub fn unit_vector<R: Rng + ?Sized>(rng: &mut R) -> Vector3<f64> {
    loop {
        let x1 = 2.0 * rng.random::<f64>() - 1.0;
        let x2 = 2.0 * rng.random::<f64>() - 1.0;
        let s = x1 * x1 + x2 * x2;
        if s < 1.0 {
            let f = 2.0 * (1.0 - s).sqrt();
            return Vector3::new(x1 * f, x2 * f, 1.0 - 2.0 * s);
        }
    }
}

/// `(cos φ, sin φ)` for an azimuth `φ` uniform on [0, 2π): a point uniform in the unit disk,
/// doubled in angle (`(x² − y², 2xy)/r²`), so no trigonometric calls.
#[inline(always)]
pub fn unit_circle<R: Rng + ?Sized>(rng: &mut R) -> (f64, f64) {
    loop {
        let x = 2.0 * rng.random::<f64>() - 1.0;
        let y = 2.0 * rng.random::<f64>() - 1.0;
        let r2 = x * x + y * y;
        if r2 < 1.0 && r2 > 1e-300 {
            return ((x * x - y * y) / r2, 2.0 * x * y / r2);
        }
    }
}

/// A unit vector at polar cosine `c` from unit `k`, with a uniform azimuth.
#[inline(always)]
pub fn rotate_about<R: Rng + ?Sized>(k: &Vector3<f64>, c: f64, rng: &mut R) -> Vector3<f64> {
    let (e1, e2) = orthonormal_pair(k);
    let (co, s) = unit_circle(rng);
    let rho = (1.0 - c * c).max(0.0).sqrt();
    let v = k * c + (e1 * co + e2 * s) * rho;
    v / v.norm()
}

/// Two unit vectors completing `k` to a right-handed orthonormal frame (Duff et al. 2017,
/// branch-free apart from the sign and stable for every `k`, including the axes).
#[inline(always)]
pub fn orthonormal_pair(k: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let sign = 1f64.copysign(k.z);
    let a = -1.0 / (sign + k.z);
    let b = k.x * k.y * a;
    (
        Vector3::new(1.0 + sign * k.x * k.x * a, sign * b, -sign * k.x),
        Vector3::new(b, sign + k.y * k.y * a, -k.y),
    )
}

/// [`vmf_concentration`] behind a one-entry per-thread cache: the tumble law's `g` is fixed for
/// a whole run, and solving for the concentration (200 bisection steps) on every tumble would
/// cost ~10 µs, far more than the run itself. A pure function, so caching changes no result.
#[inline]
fn vmf_concentration_cached(g: f64) -> f64 {
    use std::cell::Cell;
    thread_local! {
        static LAST: Cell<(f64, f64)> = const { Cell::new((f64::NAN, 0.0)) };
    }
    LAST.with(|c| {
        let (g0, conc0) = c.get();
        if g0 == g {
            conc0
        } else {
            let conc = vmf_concentration(g);
            c.set((g, conc));
            conc
        }
    })
}

/// Concentration `κ_vmf` of the von Mises–Fisher law on S² whose mean cosine is `g ∈ [0, 1)`:
/// solves `coth κ − 1/κ = g` (Langevin function) by bisection on a log scale.
pub fn vmf_concentration(g: f64) -> f64 {
    if g <= 1e-12 {
        return 0.0;
    }
    let langevin = |x: f64| {
        if x < 1e-4 {
            x / 3.0
        } else {
            1.0 / x.tanh() - 1.0 / x
        }
    };
    let (mut lo, mut hi) = (1e-12f64, 1e12f64);
    for _ in 0..200 {
        let mid = (lo * hi).sqrt();
        if langevin(mid) < g {
            lo = mid
        } else {
            hi = mid
        }
    }
    (lo * hi).sqrt()
}

/// Draw the cosine `w = k_new·k_old` of a von Mises–Fisher law with concentration `conc`
/// (inverse CDF, written to stay accurate for large `conc`).
pub fn vmf_cosine<R: Rng + ?Sized>(conc: f64, rng: &mut R) -> f64 {
    if conc < 1e-8 {
        return 2.0 * rng.random::<f64>() - 1.0;
    }
    let u = open01(rng);
    // w = 1 + ln(u + (1−u) e^{−2κ}) / κ
    let w = 1.0 + (u + (1.0 - u) * (-2.0 * conc).exp()).ln() / conc;
    w.clamp(-1.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{stream, Purpose};

    #[test]
    fn tumble_laws_have_their_mean_cosine() {
        let mut rng = stream(7, Purpose::SelfCheck, 0);
        let k = Vector3::new(0.0, 0.0, 1.0);
        for law in [
            TumbleLaw::Uniform,
            TumbleLaw::FixedAngle(1.2),
            TumbleLaw::MeanCosine(0.33),
            TumbleLaw::MeanCosine(-0.5),
        ] {
            let n = 200_000;
            let mut t = crate::stats::Tally::default();
            for _ in 0..n {
                let k2 = law.tumble(&k, &mut rng);
                assert!((k2.norm() - 1.0).abs() < 1e-12);
                t.push(k2.dot(&k));
            }
            let g = law.mean_cosine();
            assert!(
                (t.mean() - g).abs() < 4.0 * t.stderr().max(1e-12),
                "{law:?}: {} vs {g}",
                t.mean()
            );
        }
    }

    #[test]
    fn unit_vectors_are_uniform() {
        // Each coordinate of a uniform direction is uniform on [−1, 1]: mean 0, variance 1/3;
        // and the azimuth helper gives ⟨cos φ⟩ = ⟨sin φ⟩ = 0, ⟨cos² φ⟩ = 1/2.
        let mut rng = stream(8, Purpose::SelfCheck, 0);
        let mut m = [crate::stats::Tally::default(); 3];
        let mut q = [crate::stats::Tally::default(); 3];
        let mut c2 = crate::stats::Tally::default();
        for _ in 0..200_000 {
            let v = unit_vector(&mut rng);
            assert!((v.norm() - 1.0).abs() < 1e-12);
            for i in 0..3 {
                m[i].push(v[i]);
                q[i].push(v[i] * v[i]);
            }
            let (c, _) = unit_circle(&mut rng);
            c2.push(c * c);
        }
        for i in 0..3 {
            assert!(m[i].mean().abs() < 4.0 * m[i].stderr());
            assert!((q[i].mean() - 1.0 / 3.0).abs() < 4.0 * q[i].stderr());
        }
        assert!((c2.mean() - 0.5).abs() < 4.0 * c2.stderr());
    }

    #[test]
    fn orthonormal_pair_on_axes() {
        for k in [
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(0.0, 0.0, -1.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, -1.0, 0.0),
        ] {
            let (a, b) = orthonormal_pair(&k);
            assert!(a.dot(&k).abs() < 1e-15 && b.dot(&k).abs() < 1e-15 && a.dot(&b).abs() < 1e-15);
            assert!((a.norm() - 1.0).abs() < 1e-15 && (b.norm() - 1.0).abs() < 1e-15);
        }
    }
}
