//! One block of the split's chains: the proposal that places the tracer (the fast estimator's
//! mixture, the tube and the capture components, see [`SplitProposal`]), the tracer carried
//! from run to run through the chain (the full field for the near runs), and the chain's
//! integrands of `D_total`, `D_rr` and the rides' parts.

use nalgebra::Vector3;
use rand::RngExt;

use super::super::chain::{chain_runs, dot, finite_or_zero, padded, ChainBuf, Proposal, DOT_CHUNK};
use super::super::split_capture::{Capture, CaptureCost};
use super::{SplitConfig, SplitTally};
use crate::domain::{segment_min_dist_sq, Domain};
use crate::kernel::far_field::run_displacement;
use crate::kernel::near_field::{moving_tracer_displacement, off_surface};
use crate::kernel::squirmer::Squirmer;
use crate::rng::{stream, Purpose};
use crate::simd::Isa;

/// The split's proposal: the fast estimator's mixture (radial components at every vertex),
/// plus a *tube* component that puts the tracer near the middle of a run, where the near
/// passes that carry entrainment happen and the radial components rarely go: a run `j` of the
/// chain uniformly, a point along it uniformly, an impact parameter `ρ ≤ ρ_t` with density
/// `1/((ρ + a) ln((ρ_t + a)/a))` and a uniform azimuth. Multiple importance sampling with the
/// balance heuristic: every sample's weight is `1/q` with `q` the whole mixture's density at
/// the sampled chain.
///
/// With capture weights `w_c + w_s > 0` the mixture also has the capture components of
/// [`super::split_capture`] with those weights; the tube and the radial components share the
/// rest as 0.4 : 0.6.
#[derive(Debug, Clone, Copy)]
pub(super) struct SplitProposal {
    base: Proposal,
    /// Weight of the tube component.
    w_tube: f64,
    /// Weight of the radial components (`1 − w_tube − w_c − w_s`).
    w_radial: f64,
    /// Tube radius `ρ_t` (length) and `ln((ρ_t + a)/a)`.
    rho_t: f64,
    log_norm: f64,
    a: f64,
    /// The capture components, when on.
    capture: Option<Capture>,
}

impl SplitProposal {
    pub(super) fn new(
        base: Proposal,
        near_radius: f64,
        a: f64,
        capture: Option<Capture>,
    ) -> SplitProposal {
        let rho_t = 2.0 * near_radius.max(a);
        let w_cap = capture.map_or(0.0, |c| c.weight());
        let w_tube = if capture.is_some() {
            0.4 * (1.0 - w_cap)
        } else {
            0.4
        };
        SplitProposal {
            base,
            w_tube,
            w_radial: 1.0 - w_tube - w_cap,
            rho_t,
            log_norm: ((rho_t + a) / a).ln(),
            a,
            capture,
        }
    }

    /// Draw the start of the chain `c` (its runs already drawn) by one component of the
    /// mixture: the vertex `v` whose start the tracer was placed at, or `None` for a capture
    /// draw with no preimage in the capture maps' valid region (a zero sample).
    fn place_start<R: RngExt + ?Sized>(
        &self,
        c: &mut ChainBuf,
        rng: &mut R,
        cost: &mut CaptureCost,
    ) -> Option<usize> {
        let m = c.k.len();
        let u: f64 = rng.random();
        if u < self.w_tube {
            let j = ((u / self.w_tube * m as f64) as usize).min(m - 1);
            self.sample_tube(c, j, rng);
            return Some(j);
        }
        match &self.capture {
            Some(cap) if u - self.w_tube < cap.weight() => cap.place(c, u - self.w_tube, rng, cost),
            _ => Some(c.place(&self.base, &Domain::unbounded(), rng)),
        }
    }

    /// Place the tracer in the tube of run `j` (chosen by the caller): the start `x[j]` of run
    /// `j` relative to the tracer.
    fn sample_tube<R: RngExt + ?Sized>(&self, c: &mut ChainBuf, j: usize, rng: &mut R) {
        let k = c.k[j];
        let t = rng.random::<f64>() * c.s[j];
        let u: f64 = rng.random();
        let rho = self.a * (u * self.log_norm).exp() - self.a;
        let (e1, e2) = crate::swimmer::orthonormal_pair(&k);
        let (co, si) = crate::swimmer::unit_circle(rng);
        // The tracer at `t k + ρ e` from the run's start: the start is at minus that.
        c.x[j] = -(k * t + (e1 * co + e2 * si) * rho);
    }

    /// The tube components' density (per unit volume, weight included) at the chain `c`.
    fn tube_density(&self, c: &ChainBuf) -> f64 {
        let m = c.k.len();
        let mut q = 0.0;
        for j in 0..m {
            let (k, s) = (c.k[j], c.s[j]);
            let tracer = -c.x[j];
            let t = tracer.dot(&k);
            if !(0.0..=s).contains(&t) || s <= 0.0 {
                continue;
            }
            let rho = (tracer - k * t).norm();
            if rho > self.rho_t || rho <= 0.0 {
                continue;
            }
            let p = 1.0 / ((rho + self.a) * self.log_norm);
            q += p / (2.0 * std::f64::consts::PI * rho * s * m as f64);
        }
        self.w_tube * q
    }
}

/// Scratch of one block.
struct SplitBuf {
    chain: ChainBuf,
    /// The total's displacements (length), laid out as the chain's `d`, padded.
    total: Vec<f64>,
    /// The far field's (length).
    rr: Vec<f64>,
    /// Whether run `j` started with the tracer in its closed region (a ride).
    trapped: Vec<bool>,
    /// The near runs' `(p, Δ)` (start and displacement), for the capture density.
    model: Vec<Option<(Vector3<f64>, Vector3<f64>)>>,
}

/// `D_rr` and `D_total` integrands of one chain: `(1/M) Σ |Δ_j|² + 2 Σ_l (1/(M−l)) Σ Δ_j·Δ_{j+l}`.
fn chain_integrand(d: &[f64], m: usize, lags: u32) -> f64 {
    let n0 = padded(3 * m);
    let mut v = dot(&d[..n0], &d[..n0]) / m as f64;
    for l in 1..=lags as usize {
        let n3 = padded(3 * (m - l));
        v += 2.0 * dot(&d[..n3], &d[3 * l..3 * l + n3]) / (m - l) as f64;
    }
    v
}

/// The parts of [`chain_integrand`] that rides carry: `(1/M) Σ_{j trapped} |Δ_j|²`, and the
/// lag terms `2 Σ_l (1/(M−l)) Σ_j Δ_j·Δ_{j+l}` with run `j` or run `j + l` trapped.
fn ride_parts(d: &[f64], trapped: &[bool], lags: u32) -> (f64, f64) {
    let m = trapped.len();
    let at = |j: usize| Vector3::new(d[3 * j], d[3 * j + 1], d[3 * j + 2]);
    let mut ride = 0.0;
    for j in (0..m).filter(|&j| trapped[j]) {
        ride += at(j).norm_squared();
    }
    let mut lag = 0.0;
    for l in 1..=(lags as usize).min(m - 1) {
        let mut s = 0.0;
        for j in (0..m - l).filter(|&j| trapped[j] || trapped[j + l]) {
            s += at(j).dot(&at(j + l));
        }
        lag += 2.0 * s / (m - l) as f64;
    }
    (ride / m as f64, lag)
}

impl SplitBuf {
    /// The scratch of chains of `m` runs.
    fn new(m: usize) -> SplitBuf {
        SplitBuf {
            chain: ChainBuf {
                k: vec![Vector3::zeros(); m],
                s: vec![0.0; m],
                x: vec![Vector3::zeros(); m + 1],
                d: vec![0.0; 3 * m + DOT_CHUNK],
                vals: Vec::new(),
            },
            total: vec![0.0; 3 * m + DOT_CHUNK],
            rr: vec![0.0; 3 * m + DOT_CHUNK],
            trapped: vec![false; m],
            model: vec![None; m],
        }
    }
}

/// One block of `n` chains from stream `block`.
pub(super) fn run_block<I: Isa>(
    cfg: &SplitConfig,
    sq: &Squirmer,
    sp: &SplitProposal,
    lags: u32,
    block: u64,
    n: u64,
) -> SplitTally {
    let prop = &sp.base;
    let mut rng = stream(cfg.exec.seed, Purpose::SplitBlock, block);
    let domain = Domain::unbounded();
    let m = chain_runs(lags);
    let mut t = SplitTally::default();
    let mut b = SplitBuf::new(m);
    let w_vertex = prop.w_ends * 2.0 / (m as f64 + 1.0);
    let mut unused = 0u64;
    for _ in 0..n {
        b.chain.draw(&cfg.model, &mut rng);
        let Some(v) = sp.place_start(&mut b.chain, &mut rng, &mut t.capture) else {
            t.long.push(0.0, 0.0);
            t.ride.push(0.0);
            t.ride_lag.push(0.0);
            continue;
        };
        let c = &mut b.chain;
        let q = w_vertex * prop.radial_density(c.x[v].norm_squared());
        let q = c.evaluate::<I>(&domain, v, prop, (q, w_vertex), 0.0, &mut unused);
        let q = sp.w_radial * q + sp.tube_density(c);
        carry_tracer(cfg, sq, &mut b, &mut t);
        let q = match &sp.capture {
            Some(cap) => q + cap.density(&b.chain, &b.model, &mut t.capture),
            None => q,
        };
        let w = if q.is_finite() && q > 0.0 {
            1.0 / q
        } else {
            0.0
        };
        let total = finite_or_zero(chain_integrand(&b.total, m, lags) * w);
        let rr = finite_or_zero(chain_integrand(&b.rr, m, lags) * w);
        t.long.push(total, rr);
        let (ride, ride_lag) = if b.trapped.contains(&true) {
            ride_parts(&b.total, &b.trapped, lags)
        } else {
            (0.0, 0.0)
        };
        t.ride.push(finite_or_zero(ride * w));
        t.ride_lag.push(finite_or_zero(ride_lag * w));
    }
    t
}

/// The displacements of the chain in `b` (its far-field ones in `b.chain.d`, in units of
/// `V/κ`) with the tracer moving: `b.rr` the point dipole's, `b.total` the model's, with the
/// near runs integrated in the full field, `b.trapped` and `b.model` theirs.
fn carry_tracer(cfg: &SplitConfig, sq: &Squirmer, b: &mut SplitBuf, t: &mut SplitTally) {
    let base = &cfg.model;
    let c = &b.chain;
    let m = c.k.len();
    let kv = base.swimmer.kappa_over_v();
    let r2 = cfg.near_radius * cfg.near_radius;
    let a2 = base.swimmer.radius * base.swimmer.radius;
    // The tracer moves: `shift` is its displacement by the chain's earlier runs, so each
    // run acts on the tracer where the earlier runs left it (a tracer carried along by the
    // body is met again by the next run, which a fixed tracer would miss). `D_rr` keeps
    // the fixed point-dipole tracer.
    let mut shift = Vector3::zeros();
    for j in 0..m {
        let far = Vector3::new(c.d[3 * j], c.d[3 * j + 1], c.d[3 * j + 2]) * kv;
        let x = c.x[j] - shift;
        b.trapped[j] = false;
        b.model[j] = None;
        let moved = if shift == Vector3::zeros() && x.norm_squared() < a2 {
            // The run would start with the tracer inside the swimmer's body, which a
            // tracer never is: the body excludes that volume.
            t.inside += 1;
            Vector3::zeros()
        } else if segment_min_dist_sq(&x, &c.k[j], c.s[j]) < r2 {
            // A tracer the earlier runs left on the surface is lifted off it, as in the
            // event engine (`off_surface`).
            let (x, lift) = off_surface(&x, &c.k[j], base.swimmer.radius);
            let r = moving_tracer_displacement(sq, &x, &c.k[j], c.s[j], cfg.tolerance);
            t.near_runs += 1;
            t.trapped += u64::from(r.trapped);
            t.steps += r.steps;
            b.trapped[j] = r.trapped;
            if lift == Vector3::zeros() {
                b.model[j] = Some((x, r.delta));
            }
            r.delta + lift
        } else if shift == Vector3::zeros() {
            far
        } else {
            run_displacement(&x, &c.k[j], c.s[j]) * kv
        };
        shift += moved;
        b.rr[3 * j..3 * j + 3].copy_from_slice(far.as_slice());
        b.total[3 * j..3 * j + 3].copy_from_slice(moved.as_slice());
    }
}
