//! The split's capture components: chains whose tracer starts a run of the chain inside that
//! run's region of closed streamlines (it rides the whole run) or in a shell around the
//! separatrix, drawn on purpose and weighted exactly.
//!
//! # The integration variable and the components
//! The split integrates over the chain's position relative to the tracer (the tracer starts at
//! the origin, the chain's shape — directions and lengths — is drawn first), so a component is
//! any density in that position, given the shape. Component `(C, j)` (weight `w_c/M`, `M` runs,
//! `j` uniform) makes `Φ_j`, a point computed from the chain, uniform in the closed region
//! `C(k_j)` of run `j` ([`ClosedRegion`]); `(S, j)` (weight `w_s/M`) in the shell `S(k_j)`
//! ([`SeparatrixShell`]). `Φ_j` is meant to be where run `j` finds the estimator's tracer:
//!
//! - **A fresh capture** (`Φ_j` not in `C(k_{j−1})`): `Φ_j = F_j(x)`, the tracer moved from the
//!   origin by runs `0 … j − 1`: run `j − 1` and every earlier run whose path passes within
//!   `R_p = R_near + ` (the sets' outer radius) of vertex `j` in the full field
//!   ([`moving_tracer_displacement`]), the others by the far field, as the estimator moves it
//!   (`(κ/V) Δ(X_i − y)` at the tracer's current `y`). Which runs are full-field is a property of
//!   the shape, so `F_j` is one map; when the estimator makes the same choices (the usual case)
//!   `F_j` is the estimator's own tracer, and its integrations are reused.
//! - **A re-capture** (`Φ_j` in `C(k_{j−1})`, i.e. at the end of a ride of run `j − 1`, which a
//!   tracer cannot enter during a run): the rides back to the fresh capture `f` that began them,
//!   `Φ_j = R_{j−1} ∘ … ∘ R_f ∘ F_f(x)` with `R_i` the full-field ride of run `i`. So a chain
//!   of `N` rides counts in `N` components and its weight falls as its integrand grows.
//!
//! A draw picks the set's point and inverts: the rides back by time reversal
//! ([`start_for_end`]), then `F_f`: run `f − 1` and the full-field runs by time reversal, the
//! far-field maps by fixed-point iteration.
//!
//! # The density at every sample
//! Multiple importance sampling with the balance heuristic needs the whole mixture's density
//! at every sample: `q_cap = Σ_j [ (w_c/M) J_j 1_C(Φ_j)/V_c + (w_s/M) J_j 1_S(Φ_j)/V_S ]`, with
//! `Φ_j` as above, counted once for each fresh capture and the rides that follow it. The
//! full-field maps preserve volume (the flow is incompressible, to the integrator's
//! tolerance); a far-field map `y ↦ y + (κ/V) Δ(X_i − y)` has the Jacobian
//! `det(I − (κ/V) ∇Δ)` ([`run_displacement_gradient`]), so `J_j` is the product of those along
//! `F_f`. A far-field map is used only where it is one-to-one and its inverse converges
//! ([`ValidRadii`]); elsewhere `F_f` is undefined (the component does not reach there) and a
//! draw that would need it counts as a zero sample, so the draws' density is exactly the one
//! evaluated. `F_f` costs one integration of run `f − 1` at most, needed only when its end can
//! lie in a set: [`Reach`] rules out, exactly, the starts whose stream function is too low
//! (with a rigorous bound on how far the far field can have moved the tracer), most samples.
//!
//! # Precision
//! `V_c` and `V_S` are closed forms (exact to rounding). The maps and their inverses agree to
//! the integrator's tolerance (`1e-8` by default) and the fixed-point inverses to rounding, so
//! a drawn point moves by `~1e-8 a` when the density recomputes it: the share of draws whose
//! membership can change that way is `~1e-8 a × area/volume`, far below any statistical error.
//! A chain that the components do not reach (a mismatch between the shape's choice of
//! full-field runs and the estimator's, a far-field map outside its valid region) keeps its
//! natural-rate weight: variance, never bias.

use nalgebra::{Matrix3, Vector3};
use rand::Rng;

use super::chain::ChainBuf;
use crate::domain::segment_min_dist_sq;
use crate::kernel::far_field::{run_displacement, run_displacement_gradient};
use crate::kernel::near_field::{
    moving_tracer_displacement, start_for_end, ClosedRegion, NearRun, Reach, SeparatrixShell,
};
use crate::kernel::squirmer::Squirmer;
use crate::swimmer::{RunLaw, SwimmerParams};

/// The estimated rides' share of `D_total` below which [`CaptureWeights::default_for`] turns
/// the capture components off (measured: `docs/split.md`, "Default weights").
pub const MIN_RIDE_SHARE: f64 = 0.2;

/// The capture components' weights in the split's proposal (fractions of all samples).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CaptureWeights {
    /// Weight `w_c` of the closed-region components, in `[0, 0.9]`.
    pub capture: f64,
    /// Weight `w_s` of the separatrix-shell components, in `[0, 0.9]`; `w_c + w_s ≤ 0.9`.
    pub shell: f64,
    /// The shell's half-width `h` in `cos θ`, in `(0, 1)`.
    pub shell_width: f64,
}

impl CaptureWeights {
    /// No capture components: the natural-rate estimator.
    pub const OFF: CaptureWeights = CaptureWeights {
        capture: 0.0,
        shell: 0.0,
        shell_width: 0.1,
    };

    /// Largest `w_c + w_s`: the radial and tube components keep at least this share, so that
    /// every chain that contributes can be drawn.
    pub const MAX_TOTAL: f64 = 0.9;

    /// The defaults for the swimmer `sw` and the run law `law`: none without a closed region
    /// (`|β| ≤ 3/4`), otherwise `w_c = clamp(r², 0.05, 0.9)`, no shell, where
    /// `r = R/(R + D_rr)` estimates the rides' share of `D_total` from their expected term
    /// `R = 1.25 V_c ⟨s²⟩/(6 ⟨s⟩ a⁴)` (the rides' `V_c λ/6`, plus the quarter that the
    /// re-captures add) and `D_rr = (4π/3) β²`. The rule follows the least variance per unit of
    /// work measured over `|β| ∈ {1, 2, 3}`, `λ ∈ [3, 1000] a` and `w_c ∈ [0.05, 0.9]`
    /// (`docs/split.md`); near the optimum the efficiency changes slowly with `w_c`. Below
    /// `r =` [`MIN_RIDE_SHARE`] the components are off: there the natural rate needs 1.5–6
    /// times less work for the same error, because the capture densities integrate every
    /// chain's close runs while the rides carry little of `D_total`.
    pub fn default_for(sw: &SwimmerParams, law: &RunLaw) -> CaptureWeights {
        let sq = Squirmer::new(sw);
        let Some(region) = ClosedRegion::new(&sq) else {
            return CaptureWeights::OFF;
        };
        // ⟨s²⟩/⟨s⟩: λ for fixed runs, 2λ for exponential ones.
        let lambda = match *law {
            RunLaw::Fixed(l) => l,
            RunLaw::Exponential(l) => 2.0 * l,
            RunLaw::Infinite => return CaptureWeights::OFF,
        };
        let a = sw.radius;
        let rides = 1.25 * region.volume() * lambda / (6.0 * a.powi(4));
        let d_rr = 4.0 * std::f64::consts::PI / 3.0 * sw.beta * sw.beta;
        let r = rides / (rides + d_rr);
        if !r.is_finite() || r < MIN_RIDE_SHARE {
            return CaptureWeights::OFF;
        }
        CaptureWeights {
            capture: (r * r).clamp(0.05, CaptureWeights::MAX_TOTAL),
            shell: 0.0,
            shell_width: 0.1,
        }
    }

    /// Whether any capture component is on.
    pub fn any(&self) -> bool {
        self.capture > 0.0 || self.shell > 0.0
    }
}

/// How the split chooses its capture weights (journaled in a split's header, see
/// `crate::ops`, since no scene key holds it).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum CaptureChoice {
    /// [`CaptureWeights::default_for`] the point's swimmer and run law.
    Auto,
    /// These weights.
    Weights(CaptureWeights),
}

impl CaptureChoice {
    /// The weights for the swimmer `sw` and the run law `law`.
    pub fn weights(&self, sw: &SwimmerParams, law: &RunLaw) -> CaptureWeights {
        match self {
            CaptureChoice::Auto => CaptureWeights::default_for(sw, law),
            CaptureChoice::Weights(w) => *w,
        }
    }
}

/// Counters of the capture components, per block.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct CaptureCost {
    /// Samples drawn by a capture or shell component.
    pub(crate) drawn: u64,
    /// Near-field integrations for the draws (inverse runs) and for `Φ_j` (forward runs).
    pub(crate) runs: u64,
    /// Their integrator steps.
    pub(crate) steps: u64,
    /// Draws with no preimage in the maps' valid region (zero samples).
    pub(crate) void: u64,
}

impl CaptureCost {
    pub(crate) fn merge(&mut self, o: &CaptureCost) {
        self.drawn += o.drawn;
        self.runs += o.runs;
        self.steps += o.steps;
        self.void += o.void;
    }

    fn count(&mut self, r: &NearRun) {
        self.runs += 1;
        self.steps += r.steps;
    }
}

/// The capture components of one split (module docs).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Capture {
    /// `w_c`, `w_s`.
    pub(crate) w_cap: f64,
    pub(crate) w_shell: f64,
    region: ClosedRegion,
    shell: Option<SeparatrixShell>,
    reach: Reach,
    sq: Squirmer,
    /// `κ/V` (length²): the far field's scale ([`run_displacement`] times this).
    kv: f64,
    tol: f64,
    a2: f64,
    /// `R_p²`: the earlier runs that pass within `R_p` of vertex `f` move the tracer of `F_f`
    /// in the full field.
    rp2: f64,
    /// The radii within which the far-field map of a run is not used (module docs).
    valid: ValidRadii,
    /// A start farther than this from the axis of a run cannot end it within reach (length):
    /// [`Reach`]'s bound as a distance.
    rho_reach: f64,
}

/// `ρ(s)`: where both ends of a run of length `s` are at least `ρ` from the tracer, its
/// far-field map `y ↦ y + (κ/V) Δ(X − y)` is one-to-one and its inverse is the limit of the
/// fixed-point iteration `z ← y' − (κ/V) Δ(X − z)` from `z = y'`.
///
/// Proof: there `|Δ (κ/V)| ≤ δ = 2|κ/V| (1/ρ + 1/max(ρ, s/2))` (`|A_k(r)| ≤ 2/r`, and the
/// farther end is at least `s/2` away), so two points with the same image are within `2δ` of
/// each other and every point between them is within `δ` of one of them, hence at least
/// `c = ρ − δ` from both ends, with `r₁ + r₂ ≥ s`. There the map's displacement is Lipschitz
/// with `L ≤ 3|κ/V| (1/c² + 1/max(c, s − c)²)` (`‖∇A_k(r)‖ ≤ 3/r²`); `L ≤ 0.8 < 1` makes the
/// two points one. The iteration from `y'` stays within `δ` of the preimage and contracts by
/// `L`. `ρ(s)` decreases with `s`; it is tabulated on a geometric grid and looked up at the
/// grid point below `s` (a larger, still valid, radius).
#[derive(Debug, Clone, Copy)]
struct ValidRadii {
    /// `ρ(s_k)`, `s_k = S_MIN · 2^{k/8}`; `ρ(0)` for `s < S_MIN`.
    table: [f64; VALID_GRID],
    at_zero: f64,
}

/// Grid of [`ValidRadii`]: `S_MIN · 2^{k/8}` for `k < VALID_GRID` (lengths in units of `|κ/V|^½`
/// would do; the grid is absolute, from `1e-3` to beyond `10⁸` length units).
const VALID_GRID: usize = 300;
const S_MIN: f64 = 1e-3;

impl ValidRadii {
    fn new(kv: f64) -> ValidRadii {
        let k = kv.abs();
        let ok = |rho: f64, s: f64| {
            let delta = 2.0 * k * (1.0 / rho + 1.0 / rho.max(0.5 * s));
            let c = rho - delta;
            c > 0.0 && 3.0 * k * (1.0 / (c * c) + 1.0 / (c.max(s - c)).powi(2)) <= 0.8
        };
        let solve = |s: f64| {
            // `ok` is monotone in ρ: bisection between a failing and a passing radius.
            let (mut lo, mut hi) = (0.0, 10.0 * (1.0 + k.sqrt()));
            while !ok(hi, s) {
                hi *= 2.0;
            }
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if ok(mid, s) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            hi
        };
        let mut table = [0.0; VALID_GRID];
        for (i, t) in table.iter_mut().enumerate() {
            *t = solve(S_MIN * (i as f64 / 8.0).exp2());
        }
        ValidRadii {
            table,
            at_zero: solve(0.0),
        }
    }

    /// The radius for a run of length `s` (length).
    #[inline]
    fn radius(&self, s: f64) -> f64 {
        if s.is_nan() || s < S_MIN {
            return self.at_zero;
        }
        let i = (8.0 * (s / S_MIN).log2()).floor() as usize;
        self.table[i.min(VALID_GRID - 1)]
    }
}

/// Fixed-point iterations allowed to invert a far-field map (the contraction factor is at
/// most 0.8 where the inverse is valid, and far smaller in practice).
const INVERSE_ITERATIONS: usize = 400;

/// `Y` with `Y + κ/V·Δ(X_i − Y) = y` and `Y` in the map's valid region, by fixed-point iteration
/// from `y`; `None` when there is none.
type Inverse = Option<Vector3<f64>>;

impl Capture {
    /// The components of weights `w` for `sq`, the split's near radius `near_radius` (length)
    /// and the near-field tolerance `tol`; `None` when they are all off or `sq` has no closed
    /// region.
    pub(crate) fn new(
        sq: &Squirmer,
        w: CaptureWeights,
        near_radius: f64,
        tol: f64,
    ) -> Option<Capture> {
        if !w.any() {
            return None;
        }
        let region = ClosedRegion::new(sq)?;
        let shell = if w.shell > 0.0 {
            Some(SeparatrixShell::new(sq, w.shell_width)?)
        } else {
            None
        };
        let outer = region
            .outer_radius()
            .max(shell.map_or(0.0, |s| s.outer_radius()));
        let rp = near_radius.max(0.0) + outer;
        let reach = Reach::new(sq, outer);
        let kv = sq.kappa() / sq.speed;
        Some(Capture {
            w_cap: w.capture,
            w_shell: if shell.is_some() { w.shell } else { 0.0 },
            region,
            shell,
            reach,
            sq: *sq,
            kv,
            tol,
            a2: sq.radius * sq.radius,
            rp2: rp * rp,
            valid: ValidRadii::new(kv),
            rho_reach: reach.axis_distance_bound(),
        })
    }

    /// `w_c + w_s`.
    pub(crate) fn weight(&self) -> f64 {
        self.w_cap + self.w_shell
    }

    /// Whether `F_f` moves its tracer through run `i < f − 1` in the full field: the run's
    /// path passes within `R_p` of vertex `f` (a property of the chain's shape).
    #[inline]
    fn selected(&self, c: &ChainBuf, i: usize, f: usize) -> bool {
        segment_min_dist_sq(&(c.x[i] - c.x[f]), &c.k[i], c.s[i]) < self.rp2
    }

    /// Whether the far-field map of run `i` is valid (one-to-one, and its inverse found by
    /// iteration) at the tracer `y`: both ends at least `ρ(s_i)` away ([`ValidRadii`]).
    #[inline]
    fn far_valid(&self, c: &ChainBuf, i: usize, y: &Vector3<f64>) -> bool {
        let r = self.valid.radius(c.s[i]);
        let r2 = r * r;
        (c.x[i] - y).norm_squared() >= r2 && (c.x[i + 1] - y).norm_squared() >= r2
    }

    /// The far field's displacement of a tracer at `y` by run `i` (length).
    #[inline]
    fn far(&self, c: &ChainBuf, i: usize, y: &Vector3<f64>) -> Vector3<f64> {
        run_displacement(&(c.x[i] - y), &c.k[i], c.s[i]) * self.kv
    }

    /// The inverse of the far-field map of run `i` at `y` (see [`Inverse`]).
    fn far_inverse(&self, c: &ChainBuf, i: usize, y: &Vector3<f64>) -> Inverse {
        let mut z = *y;
        for _ in 0..INVERSE_ITERATIONS {
            let next = y - self.far(c, i, &z);
            let step = (next - z).norm();
            z = next;
            if step <= 4.0 * f64::EPSILON * (1.0 + z.norm()) {
                return self.far_valid(c, i, &z).then_some(z);
            }
        }
        None
    }

    /// Whether `r` (the tracer relative to vertex `j`) is the end of a ride of run `j − 1`: in
    /// that run's closed region, which a tracer cannot enter during the run.
    #[inline]
    fn rode(&self, c: &ChainBuf, j: usize, r: &Vector3<f64>) -> bool {
        j >= 1 && self.region.contains(r, &c.k[j - 1])
    }

    /// Draw the chain's position from the component that `y ∈ [0, w_c + w_s)` selects
    /// (`[0, w_c)`: a closed region, the rest: a shell; the run `j` from the position of `y` in
    /// its interval); returns the vertex placed (the one [`ChainBuf::evaluate`] starts from),
    /// or `None` when the draw has no preimage in the maps' valid region (the sample then
    /// counts as zero).
    pub(crate) fn place<R: Rng + ?Sized>(
        &self,
        c: &mut ChainBuf,
        y: f64,
        rng: &mut R,
        cost: &mut CaptureCost,
    ) -> Option<usize> {
        let m = c.k.len();
        let pick = |t: f64| ((t * m as f64) as usize).min(m - 1);
        let (j, mut r) = match self.shell {
            Some(shell) if y >= self.w_cap => {
                let j = pick((y - self.w_cap) / self.w_shell);
                (j, shell.sample(&c.k[j], rng))
            }
            _ => {
                let j = pick(y / self.w_cap);
                (j, self.region.sample(&c.k[j], rng))
            }
        };
        cost.drawn += 1;
        // The chain's shape with vertex j at 0 (the evaluation lays it out again from the
        // placed vertex).
        c.x[j] = Vector3::zeros();
        for i in (0..j).rev() {
            c.x[i] = c.x[i + 1] - c.k[i] * c.s[i];
        }
        // Back along the rides that end at r, to the fresh capture f.
        let mut f = j;
        while self.rode(c, f, &r) {
            let (start, run) = start_for_end(&self.sq, &r, &c.k[f - 1], c.s[f - 1], self.tol);
            cost.count(&run);
            r = start;
            f -= 1;
        }
        if f == 0 {
            c.x[0] = -r;
            return Some(0);
        }
        // Back through F_f: run f − 1, then the earlier runs, latest first. `y_t` is the
        // tracer in the shape's frame.
        let (start, run) = start_for_end(&self.sq, &r, &c.k[f - 1], c.s[f - 1], self.tol);
        cost.count(&run);
        let mut y_t = c.x[f - 1] + start;
        for i in (0..f - 1).rev() {
            if self.selected(c, i, f) {
                let end = y_t - c.x[i + 1];
                let (start, run) = start_for_end(&self.sq, &end, &c.k[i], c.s[i], self.tol);
                cost.count(&run);
                y_t = c.x[i] + start;
            } else {
                let Some(z) = self.far_inverse(c, i, &y_t) else {
                    cost.void += 1;
                    return None;
                };
                y_t = z;
            }
        }
        // The tracer's start is the origin.
        c.x[f - 1] -= y_t;
        Some(f - 1)
    }

    /// The capture components' density (per unit volume, weights included) at the evaluated
    /// chain `c`. `model[j]` is the estimator's own full-field integration of run `j`, when it
    /// made one: `(p, Δ)` (the swimmer relative to the tracer at the start, the tracer's
    /// displacement), reused where a map here starts run `j` at the same point.
    pub(crate) fn density(
        &self,
        c: &ChainBuf,
        model: &[Option<(Vector3<f64>, Vector3<f64>)>],
        cost: &mut CaptureCost,
    ) -> f64 {
        let m = c.k.len();
        let (mut n_c, mut n_s) = (0.0, 0.0);
        let mut count = |j: usize, r: &Vector3<f64>, jac: f64| {
            let captured = self.region.contains(r, &c.k[j]);
            if captured {
                n_c += jac;
            }
            if let Some(shell) = &self.shell {
                if shell.contains(r, &c.k[j]) {
                    n_s += jac;
                }
            }
            captured
        };
        for f in 0..m {
            let end = if f == 0 {
                Some((-c.x[0], 1.0))
            } else {
                self.fresh(c, f, model, cost)
            };
            let Some((mut r, jac)) = end else { continue };
            if self.rode(c, f, &r) {
                // Counted, if at all, along the rides from its own fresh capture.
                continue;
            }
            // Φ_j = F_f(x) for j = f, then the rides that follow it.
            let mut j = f;
            while count(j, &r, jac) && j + 1 < m {
                let delta = self.run(c, j, &(-r), model, cost);
                r = r - c.k[j] * c.s[j] + delta;
                j += 1;
                if !self.rode(c, j, &r) {
                    // Numerically released (a start within the tolerance of the separatrix):
                    // the draw's inverse would not come back through this ride.
                    break;
                }
            }
        }
        let mut q = self.w_cap * n_c / (m as f64 * self.region.volume());
        if let Some(shell) = &self.shell {
            q += self.w_shell * n_s / (m as f64 * shell.volume());
        }
        q
    }

    /// `F_f(x)` for `f ≥ 1` (relative to vertex `f`) and the Jacobian `|det ∂F_f/∂x|`, or `None`
    /// when it cannot lie in a set or leaves the maps' valid region (a far-field map with an end
    /// within `R_safe`, a full-field start inside a body).
    fn fresh(
        &self,
        c: &ChainBuf,
        f: usize,
        model: &[Option<(Vector3<f64>, Vector3<f64>)>],
        cost: &mut CaptureCost,
    ) -> Option<(Vector3<f64>, f64)> {
        let k = c.k[f - 1];
        // Cheap exact pruning, when every earlier run is far: with ends at distances ≥ d_i
        // from the origin, |Δ_i| ≤ 4|κ/V|/d_i (|A_k(r)| ≤ 2/r), so if every d_i ≥ 4 B₀,
        // B₀ = Σ 4|κ/V|/d_i, the tracer stays within 2 B₀ of the origin (each step then moves
        // it by at most 4|κ/V|/(d_i/2)); too far from run f − 1's axis, it cannot end within
        // reach.
        let mut b0 = 0.0;
        let mut d_min = f64::INFINITY;
        let mut any_full = false;
        for i in 0..f - 1 {
            if self.selected(c, i, f) {
                any_full = true;
                break;
            }
            let d = c.x[i].norm().min(c.x[i + 1].norm());
            d_min = d_min.min(d);
            b0 += 4.0 * self.kv.abs() / d;
        }
        if !any_full && d_min >= 4.0 * b0 {
            let o = -c.x[f - 1];
            let rho0 = (o - k * o.dot(&k)).norm();
            if rho0 > self.rho_reach + 2.0 * b0 * (1.0 + 1e-9) {
                return None;
            }
        }
        let mut y_t = Vector3::<f64>::zeros();
        let mut jac = 1.0;
        for i in 0..f - 1 {
            if self.selected(c, i, f) {
                let p = c.x[i] - y_t;
                if p.norm_squared() < self.a2 {
                    return None;
                }
                y_t += self.run(c, i, &p, model, cost);
            } else {
                if !self.far_valid(c, i, &y_t) {
                    return None;
                }
                let p = c.x[i] - y_t;
                let g = run_displacement_gradient(&p, &c.k[i], c.s[i]) * self.kv;
                // The map y ↦ y + κ/V Δ(X_i − y) has Jacobian matrix I − κ/V ∇Δ.
                jac *= (Matrix3::identity() - g).determinant().abs();
                y_t += run_displacement(&p, &c.k[i], c.s[i]) * self.kv;
            }
        }
        let p = c.x[f - 1] - y_t;
        let start = -p;
        if p.norm_squared() < self.a2 || !self.reach.may_end_within(&start, &k) {
            return None;
        }
        let delta = self.run(c, f - 1, &p, model, cost);
        Some((start - k * c.s[f - 1] + delta, jac))
    }

    /// The full-field displacement of the tracer by run `j` from `p` (the swimmer relative to
    /// the tracer): the estimator's own integration when it started run `j` at the same point
    /// (to `1e-12` relative: the two lay the chain out with different roundings), otherwise a
    /// new one.
    fn run(
        &self,
        c: &ChainBuf,
        j: usize,
        p: &Vector3<f64>,
        model: &[Option<(Vector3<f64>, Vector3<f64>)>],
        cost: &mut CaptureCost,
    ) -> Vector3<f64> {
        if let Some((pm, dm)) = model[j] {
            if (p - pm).norm() <= 1e-12 * (1.0 + p.norm()) {
                return dm;
            }
        }
        let r = moving_tracer_displacement(&self.sq, p, &c.k[j], c.s[j], self.tol);
        cost.count(&r);
        r.delta
    }
}
