//! One realization: swimmer and tracer state, the event loop, and the per-pair kernels.
//!
//! # The model: each run acts on a tracer held fixed
//! This is the paper's approximation, made exact in the bookkeeping: run `ρ` of swimmer `j`
//! displaces tracer `i` by `(κ/V)·run_effect(p_ij, k, s).delta`, where `p_ij` is the swimmer's
//! position relative to the tracer **at the start of the run** and the tracer is held there
//! for the whole run. The displacement is computed when the run starts (one kernel call or one
//! fold, which also decides the exclusion), stored per pair, and applied to the tracer when the
//! run ends (the event). Displacements of different runs add. This is exactly the integrand of the fast estimator (a uniform start
//! relative to a fixed tracer, exclusion decided on the same path), so the two agree for any
//! density, not only in the dilute limit.
//!
//! Two tempting shortcuts break that agreement, and were measured to (in a periodic box
//! `L = 100`, `N = 2000`, `λ = 5`, `ε = a`, where the fast estimator gives `D/D_bulk = 0.633`):
//! applying each split segment to the tracer as it goes, then evaluating the rest of the run
//! from the moved tracer, gave `0.756 ± 0.035`, because a run that passes near a tracer no
//! longer telescopes when the tracer jumps halfway through it; and evaluating a run against the
//! tracer's position at the run's end (moved meanwhile by other swimmers) decouples the
//! exclusion test from the displacement it gates.
//!
//! # Output times
//! At an output time every run in progress contributes its partial displacement, from its
//! start to the swimmer's current point, to the reported positions only: `u_i(t) + Σ_j
//! partial_ij(t)`. Nothing is applied, so later segments of the run are unaffected, and MSD(t) is
//! exact within the model at every output time.
//!
//! # What is stored
//! - **Tracers** as a struct of arrays: the unwrapped displacement since `t = 0` (`ux, uy, uz`,
//!   length) and, in a periodic box, the lab position wrapped into the cube `[−L/2, L/2]³`
//!   (`x, y, z`).
//! - **Swimmers**: direction `k`, current run length, run start time, and the tracers the current
//!   run is excluded from.
//! - **Pairs**: `p_ij`, swimmer `j` relative to tracer `i` at the start of `j`'s current run,
//!   in tracer `i`'s cube (`N × T` vectors, contiguous per swimmer).
//!   - *periodic*: swimmers also keep a lab position (their run start, wrapped into the cube);
//!     at a run start `p_ij` is the minimum image of `x_j − x_i`. Both points lie in the cube,
//!     so the difference lies in `[−L, L]³` and the minimum image is one compare per axis.
//!   - *antipodal*: the convention re-injects at `−p` about the **tracer**, so each tracer has
//!     its own swimmer frame and there is no common lab frame. `p_ij` is then the only record of
//!     where swimmer `j` is for tracer `i`. A tracer's own motion shifts all its relative
//!     positions by `−δ`; rather than touching `N` pairs whenever a tracer moves, each pair keeps
//!     the tracer displacement `D_i` it was last synchronised with (its *stamp*). When swimmer
//!     `j` starts a run, `p_ij` (the previous run's folded end) is shifted by
//!     `−(D_i,now − stamp)`, folded through the cube as a short straight move
//!     ([`Domain::run_end`]), and restamped. Initially `p_ij = minimum image(x_j − y_i)` for
//!     uniform lab positions `x_j`, `y_i`: uniform in every frame, with all frames sharing the
//!     swimmers' directions and run clocks.
//!
//! # Exclusion
//! Decided once per run, when it starts, over the run's whole path inside the simulated
//! interval: if the folded path passes within `ε` of tracer `i`, the run contributes nothing to
//! tracer `i`, neither at output times nor at its end. The part of a run beyond the last output
//! time is never simulated and is not examined; the first run (already in progress at `t = 0`)
//! is examined from `t = 0`; an infinite run is examined over the whole simulated interval.
//!
//! # Fast path
//! A run that stays in the tracer's cube (its end does; then, by convexity, so does the whole
//! straight run) is one [`run_displacement`] call plus the closest approach of one segment;
//! otherwise one [`run_effect`] call folds it and returns both. An event is a single pass over
//! the tracers: add the stored displacement of the ending run, form the new run's pair, evaluate
//! it.

use nalgebra::Vector3;
use rand::RngExt;
use rand_distr::StandardNormal;

use super::msd::{Counters, RealizationSums};
use super::queue::EventQueue;
use crate::domain::{segment_min_dist_sq, Boundary, Domain};
use crate::kernel::far_field::run_displacement;
use crate::rng::{stream, Purpose, Stream};
use crate::run::run_effect;
use crate::swimmer::{unit_vector, RunLaw, TumbleLaw};

/// Offset added to the realization index to derive the thermal-noise stream, so that turning
/// thermal noise on or off leaves every swimmer draw unchanged.
const THERMAL_STREAM: u64 = 1 << 63;

/// Everything one realization needs, resolved once from the scene.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Periodic or antipodal cube.
    pub domain: Domain,
    /// Its side `L` (length).
    pub side: f64,
    /// `κ/V` (length²): kernel displacements are in these units.
    pub kappa_over_v: f64,
    /// Swimming speed `V` (length/time).
    pub speed: f64,
    /// Run-length law.
    pub run_law: RunLaw,
    /// Tumble law.
    pub tumble: TumbleLaw,
    /// Swimmers per box `N`.
    pub swimmers: usize,
    /// Tracers per box `T`.
    pub tracers: usize,
    /// Far field on, with this exclusion radius `ε` (length).
    pub exclusion: Option<f64>,
    /// Thermal noise on, with this diffusivity `D_T` (length²/time).
    pub thermal: Option<f64>,
    /// Output times, ascending (time).
    pub times: Vec<f64>,
    /// Master seed.
    pub seed: u64,
}

impl Plan {
    /// Whether any swimmer state is needed at all.
    fn swimmers_active(&self) -> bool {
        self.exclusion.is_some() && self.swimmers > 0 && self.tracers > 0
    }
}

/// Tracers, struct of arrays.
struct Tracers {
    /// Lab positions wrapped into the cube (periodic only; empty otherwise).
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    /// Unwrapped displacement since `t = 0`.
    ux: Vec<f64>,
    uy: Vec<f64>,
    uz: Vec<f64>,
}

impl Tracers {
    #[inline(always)]
    fn u(&self, i: usize) -> Vector3<f64> {
        Vector3::new(self.ux[i], self.uy[i], self.uz[i])
    }
}

/// Side, half side and `κ/V` of the box, copied into the hot loops.
#[derive(Clone, Copy)]
struct Geometry {
    side: f64,
    half: f64,
    kv: f64,
}

impl Geometry {
    /// Minimum image of a difference of two points of the cube (so `|d| ≤ L` per axis).
    #[inline(always)]
    fn near(&self, d: f64) -> f64 {
        if d > self.half {
            d - self.side
        } else if d < -self.half {
            d + self.side
        } else {
            d
        }
    }

    #[inline(always)]
    fn near3(&self, d: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(self.near(d.x), self.near(d.y), self.near(d.z))
    }

    /// Any coordinate back into `[−L/2, L/2]`.
    #[inline]
    fn wrap(&self, v: f64) -> f64 {
        if v.abs() <= self.half {
            v
        } else {
            (v - self.side * (v / self.side).round()).clamp(-self.half, self.half)
        }
    }

    #[inline(always)]
    fn inside(&self, p: &Vector3<f64>) -> bool {
        (p.x.abs() <= self.half) & (p.y.abs() <= self.half) & (p.z.abs() <= self.half)
    }
}

/// Far-field displacement (units of `κ/V`) of the run `p → p + s k` on a fixed tracer, with the
/// folded end: the straight closed form when the run stays in the cube, else the full fold.
#[inline(always)]
fn run_on_pair(
    domain: &Domain,
    geo: Geometry,
    p: &Vector3<f64>,
    k: &Vector3<f64>,
    s: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    let e = p + k * s;
    if geo.inside(&e) {
        (run_displacement(p, k, s), e)
    } else {
        let eff = run_effect(domain, p, k, s);
        (eff.delta, eff.end)
    }
}

/// A run starts at `p` along `k` with (simulated) length `s`: its whole displacement of the
/// tracer held at its run-start position (length, already times `κ/V`; zero when excluded), and
/// whether it is excluded (its folded path passes within `ε`, `eps_sq = ε²`). One kernel call
/// (or one fold) decides both, exactly as the fast estimator does.
#[inline(always)]
fn start_pair(
    domain: &Domain,
    geo: Geometry,
    p: &Vector3<f64>,
    k: &Vector3<f64>,
    s: f64,
    eps_sq: f64,
) -> (Vector3<f64>, bool) {
    let e = p + k * s;
    let (d, d2) = if geo.inside(&e) {
        (run_displacement(p, k, s), segment_min_dist_sq(p, k, s))
    } else {
        let eff = run_effect(domain, p, k, s);
        (eff.delta, eff.min_dist_sq)
    };
    if d2 < eps_sq {
        (Vector3::zeros(), true)
    } else {
        (d * geo.kv, false)
    }
}

/// The far-field machinery of one realization (absent when the effect is off).
struct FarField {
    /// Direction of each swimmer's current run.
    k: Vec<Vector3<f64>>,
    /// Length of each swimmer's current run as simulated (length; ∞ for infinite runs).
    len: Vec<f64>,
    /// Start time of each swimmer's current run.
    t_start: Vec<f64>,
    /// Tracers each swimmer's current run is excluded from, ascending.
    excluded: Vec<Vec<u32>>,
    /// Periodic: each swimmer's run start, lab frame, wrapped into the cube. Empty otherwise.
    pos: Vec<Vector3<f64>>,
    /// `p_ij` at `j`'s run start, index `j·T + i`.
    rel: Vec<Vector3<f64>>,
    /// Displacement (length) the current run of `j` will give tracer `i` when it ends, computed
    /// when it starts (zero when excluded), index `j·T + i`.
    delta: Vec<Vector3<f64>>,
    /// Antipodal: tracer displacement each pair was last synchronised with. Empty otherwise.
    stamp: Vec<Vector3<f64>>,
    queue: EventQueue,
    /// `ε²`; 0 means nothing is ever excluded and no decision is made.
    eps_sq: f64,
    /// Weight per tracer for the run being applied: 1, or 0 when excluded.
    mask: Vec<f64>,
    periodic: bool,
}

/// Simulate realization `r` of `plan` and return its sums and counters.
pub fn simulate(plan: &Plan, r: u64) -> RealizationSums {
    let mut rng = stream(plan.seed, Purpose::Realization, r);
    let side = plan.side;
    let geo = Geometry {
        side,
        half: 0.5 * side,
        kv: plan.kappa_over_v,
    };
    let nt = plan.tracers;
    let periodic = plan.domain.boundary() == Boundary::Periodic;
    let mut counters = Counters::default();

    let draw_point = |rng: &mut Stream| {
        Vector3::new(
            (rng.random::<f64>() - 0.5) * side,
            (rng.random::<f64>() - 0.5) * side,
            (rng.random::<f64>() - 0.5) * side,
        )
    };
    let lab: Vec<Vector3<f64>> = (0..nt).map(|_| draw_point(&mut rng)).collect();
    let mut tr = Tracers {
        x: Vec::new(),
        y: Vec::new(),
        z: Vec::new(),
        ux: vec![0.0; nt],
        uy: vec![0.0; nt],
        uz: vec![0.0; nt],
    };
    if periodic {
        tr.x = lab.iter().map(|p| p.x).collect();
        tr.y = lab.iter().map(|p| p.y).collect();
        tr.z = lab.iter().map(|p| p.z).collect();
    }

    let t_final = plan.times.last().copied().unwrap_or(0.0);
    let mut ff = plan.swimmers_active().then(|| {
        let n = plan.swimmers;
        let mut pos = Vec::with_capacity(n);
        let mut k = Vec::with_capacity(n);
        let mut len = Vec::with_capacity(n);
        for _ in 0..n {
            pos.push(draw_point(&mut rng));
            k.push(unit_vector(&mut rng));
            len.push(plan.run_law.sample_residual(&mut rng));
        }
        let mut rel = Vec::with_capacity(n * nt);
        for x in &pos {
            for y in &lab {
                rel.push(geo.near3(&(x - y)));
            }
        }
        let eps = plan.exclusion.unwrap_or(0.0);
        let mut f = FarField {
            k,
            len,
            t_start: vec![0.0; n],
            excluded: vec![Vec::new(); n],
            pos: if periodic { pos } else { Vec::new() },
            rel,
            delta: vec![Vector3::zeros(); n * nt],
            stamp: if periodic {
                Vec::new()
            } else {
                vec![Vector3::zeros(); n * nt]
            },
            queue: EventQueue::with_capacity(n),
            eps_sq: eps * eps,
            mask: vec![1.0; nt],
            periodic,
        };
        for j in 0..n {
            let l = f.len[j];
            let t_end = l / plan.speed;
            let s = if t_end <= t_final {
                l
            } else {
                plan.speed * t_final
            };
            f.start_initial(j, s, &plan.domain, geo, &mut counters);
            if t_end <= t_final {
                f.queue.push(t_end, j as u32);
            }
        }
        f
    });

    let mut thermal = plan.thermal.map(|dt| {
        (
            dt,
            stream(
                plan.seed,
                Purpose::Realization,
                r.wrapping_add(THERMAL_STREAM),
            ),
        )
    });

    let mut sq = Vec::with_capacity(plan.times.len());
    let mut t_prev = 0.0;
    // Reported displacement: tracer displacement plus the runs in progress (scratch).
    let mut vx = vec![0.0; nt];
    let mut vy = vec![0.0; nt];
    let mut vz = vec![0.0; nt];
    for &t_out in &plan.times {
        if let Some(f) = ff.as_mut() {
            while let Some(ev) = f.queue.pop_until(t_out) {
                let j = ev.swimmer as usize;
                f.end_run(
                    j,
                    ev.time,
                    t_final,
                    plan,
                    geo,
                    &mut tr,
                    &mut rng,
                    &mut counters,
                );
            }
        }
        if let Some((dt, trng)) = thermal.as_mut() {
            let dt_out = t_out - t_prev;
            if dt_out > 0.0 && nt > 0 {
                let sigma = (2.0 * *dt * dt_out).sqrt();
                for i in 0..nt {
                    let d = Vector3::new(
                        sigma * trng.sample::<f64, _>(StandardNormal),
                        sigma * trng.sample::<f64, _>(StandardNormal),
                        sigma * trng.sample::<f64, _>(StandardNormal),
                    );
                    move_tracer(&mut tr, i, &d, geo, periodic);
                }
                counters.thermal_increments += nt as u64;
            }
        }
        t_prev = t_out;
        vx.copy_from_slice(&tr.ux);
        vy.copy_from_slice(&tr.uy);
        vz.copy_from_slice(&tr.uz);
        if let Some(f) = ff.as_mut() {
            f.add_partials(t_out, plan, geo, [&mut vx, &mut vy, &mut vz], &mut counters);
        }
        let mut acc = [0.0f64; 4];
        for i in 0..nt {
            let (a, b, c) = (vx[i] * vx[i], vy[i] * vy[i], vz[i] * vz[i]);
            acc[0] += a + b + c;
            acc[1] += a;
            acc[2] += b;
            acc[3] += c;
        }
        sq.push(acc);
    }
    RealizationSums {
        sq,
        tracers: nt as u64,
        counters,
    }
}

/// Add `d` (length) to tracer `i`: its displacement and, in a periodic box, its wrapped lab
/// position.
#[inline(always)]
fn move_tracer(tr: &mut Tracers, i: usize, d: &Vector3<f64>, geo: Geometry, periodic: bool) {
    tr.ux[i] += d.x;
    tr.uy[i] += d.y;
    tr.uz[i] += d.z;
    if periodic {
        tr.x[i] = geo.wrap(tr.x[i] + d.x);
        tr.y[i] = geo.wrap(tr.y[i] + d.y);
        tr.z[i] = geo.wrap(tr.z[i] + d.z);
    }
}

impl FarField {
    /// Exclusions and whole-run displacements of swimmer `j`'s first run (examined length
    /// `s`), from the initial pairs.
    fn start_initial(
        &mut self,
        j: usize,
        s: f64,
        domain: &Domain,
        geo: Geometry,
        counters: &mut Counters,
    ) {
        let nt = self.mask.len();
        let k = self.k[j];
        let base = j * nt;
        let mut ex = Vec::new();
        for i in 0..nt {
            let (d, out) = start_pair(domain, geo, &self.rel[base + i], &k, s, self.eps_sq);
            self.delta[base + i] = d;
            if out {
                ex.push(i as u32);
            }
        }
        counters.pair_evaluations += nt as u64;
        counters.excluded_passes += ex.len() as u64;
        self.excluded[j] = ex;
    }

    /// Swimmer `j`'s run ends at `time`: apply its stored displacement to every tracer, tumble,
    /// draw the next run, and in the same pass over the tracers set up the new run's pairs,
    /// exclusions and displacements; schedule its end.
    #[allow(clippy::too_many_arguments)]
    fn end_run(
        &mut self,
        j: usize,
        time: f64,
        t_final: f64,
        plan: &Plan,
        geo: Geometry,
        tr: &mut Tracers,
        rng: &mut Stream,
        counters: &mut Counters,
    ) {
        let nt = self.mask.len();
        let k_old = self.k[j];
        let s_old = self.len[j];
        let k_new = plan.tumble.tumble(&k_old, rng);
        let len_new = plan.run_law.sample(rng);
        let t_end = time + len_new / plan.speed;
        let ends_inside = t_end <= t_final;
        let s_new = if ends_inside {
            len_new
        } else {
            plan.speed * (t_final - time)
        };
        let domain = &plan.domain;
        let mut excluded = std::mem::take(&mut self.excluded[j]);
        excluded.clear();
        let eps_sq = self.eps_sq;
        let base = j * nt;
        let rel = &mut self.rel[base..base + nt];
        let delta = &mut self.delta[base..base + nt];
        if self.periodic {
            let x = self.pos[j] + k_old * s_old;
            let x_new = Vector3::new(geo.wrap(x.x), geo.wrap(x.y), geo.wrap(x.z));
            self.pos[j] = x_new;
            for i in 0..nt {
                move_tracer(tr, i, &delta[i], geo, true);
                let p = geo.near3(&(x_new - Vector3::new(tr.x[i], tr.y[i], tr.z[i])));
                rel[i] = p;
                let (d, out) = start_pair(domain, geo, &p, &k_new, s_new, eps_sq);
                delta[i] = d;
                if out {
                    excluded.push(i as u32);
                }
            }
        } else {
            let stamp = &mut self.stamp[base..base + nt];
            for i in 0..nt {
                move_tracer(tr, i, &delta[i], geo, false);
                let e = rel[i] + k_old * s_old;
                let end = if geo.inside(&e) {
                    e
                } else {
                    domain.run_end(&rel[i], &k_old, s_old)
                };
                let p = sync(&end, &mut stamp[i], &tr.u(i), domain, geo);
                rel[i] = p;
                let (d, out) = start_pair(domain, geo, &p, &k_new, s_new, eps_sq);
                delta[i] = d;
                if out {
                    excluded.push(i as u32);
                }
            }
        }
        counters.events += 1;
        counters.pair_evaluations += nt as u64;
        counters.excluded_passes += excluded.len() as u64;
        self.excluded[j] = excluded;
        self.k[j] = k_new;
        self.len[j] = len_new;
        self.t_start[j] = time;
        if ends_inside {
            self.queue.push(t_end, j as u32);
        }
    }

    /// Add every run in progress at `t` (its part from its start to the swimmer's current point,
    /// evaluated on the tracer held at its run-start position) to the reported displacements
    /// `v` (length). Nothing is applied to the state.
    fn add_partials(
        &mut self,
        t: f64,
        plan: &Plan,
        geo: Geometry,
        v: [&mut Vec<f64>; 3],
        counters: &mut Counters,
    ) {
        let nt = self.mask.len();
        let [vx, vy, vz] = v;
        for j in 0..self.k.len() {
            let s = (plan.speed * (t - self.t_start[j])).min(self.len[j]);
            // Also skips a NaN length (never produced; kept out of the sums regardless).
            if s.is_nan() || s <= 0.0 {
                continue;
            }
            let k = self.k[j];
            for &i in &self.excluded[j] {
                self.mask[i as usize] = 0.0;
            }
            let rel = &self.rel[j * nt..(j + 1) * nt];
            for i in 0..nt {
                let (d, _) = run_on_pair(&plan.domain, geo, &rel[i], &k, s);
                let w = self.mask[i] * geo.kv;
                vx[i] += d.x * w;
                vy[i] += d.y * w;
                vz[i] += d.z * w;
            }
            for &i in &self.excluded[j] {
                self.mask[i as usize] = 1.0;
            }
            counters.pair_evaluations += (nt - self.excluded[j].len()) as u64;
            counters.splits += 1;
        }
    }
}

/// Bring an antipodal pair's relative position `p` up to date with tracer displacement `u`:
/// shift by `−(u − stamp)`, folded through the cube, and restamp.
#[inline(always)]
fn sync(
    p: &Vector3<f64>,
    stamp: &mut Vector3<f64>,
    u: &Vector3<f64>,
    domain: &Domain,
    geo: Geometry,
) -> Vector3<f64> {
    let delta = u - *stamp;
    *stamp = *u;
    if delta == Vector3::zeros() {
        return *p;
    }
    let q = p - delta;
    if geo.inside(&q) {
        q
    } else {
        let n = delta.norm();
        domain.run_end(p, &(-delta / n), n)
    }
}
