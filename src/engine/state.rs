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
//!   in tracer `i`'s cube (`N × T` vectors as three coordinate arrays, contiguous per swimmer).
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
//! straight run) is one closed-form displacement plus the closest approach of one segment;
//! otherwise one [`run_effect`] call folds it and returns both. An event is three passes over
//! the tracers: add the stored displacement of the ending run and form the new run's pairs
//! (stored as structure of arrays), evaluate the closed form on all of them in one
//! vectorized [`run_displacement_batch`] call (equal, lane by lane, to
//! [`run_displacement`](crate::kernel::far_field::run_displacement)), then fold the runs that
//! leave the cube and decide the exclusions. In a periodic box the folds only collect their
//! pieces ([`Domain::fold_run`]); all pieces of an event are then evaluated in one more batch
//! call (`run_displacement_batch_lengths`) and summed per tracer in order, as [`run_effect`]
//! sums them, so every result is bitwise the one the scalar path gives.

use nalgebra::Vector3;
use rand::RngExt;
use rand_distr::StandardNormal;

use super::msd::{Counters, RealizationSums};
use super::queue::EventQueue;
use crate::domain::{segment_min_dist_sq, Boundary, Domain};
use crate::kernel::far_field::{run_displacement_batch, run_displacement_batch_lengths};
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

    /// [`Geometry::near`] as two independent selects (vectorizes): identical results, because for
    /// `d > L/2` the shifted `d − L` is `≥ −L/2`, so the two corrections never both apply.
    #[inline(always)]
    fn near_sel(&self, d: f64) -> f64 {
        let d = if d > self.half { d - self.side } else { d };
        if d < -self.half {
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

/// Structure-of-arrays scratch for the passes over the tracers, sized once (no allocation per
/// event once the piece buffers have grown).
struct Scratch {
    /// The batch kernel's straight closed forms (units of `κ/V`).
    dx: Vec<f64>,
    dy: Vec<f64>,
    dz: Vec<f64>,
    /// Closest approach² of the straight run (length²); `∞` for runs that leave the cube.
    d2: Vec<f64>,
    /// Lanes whose run leaves the cube, ascending (the first `n_out` entries are valid).
    out: Vec<u32>,
    /// Periodic folds: the pieces of the runs that leave the cube, in order; lane `out[f]`
    /// owns pieces `fold_first[f]..fold_first[f + 1]`.
    pieces: Pieces,
    fold_first: Vec<u32>,
}

/// One swimmer's pairs `p_ij` (length), structure of arrays `[x, y, z]`, `T` each.
type Rel<'a> = [&'a [f64]; 3];

#[inline(always)]
fn rel_at(rel: Rel, i: usize) -> Vector3<f64> {
    Vector3::new(rel[0][i], rel[1][i], rel[2][i])
}

/// Straight pieces of folded runs, structure of arrays: start (length), length (length), and
/// the batch kernel's displacement (units of `κ/V`).
#[derive(Default)]
struct Pieces {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    len: Vec<f64>,
    dx: Vec<f64>,
    dy: Vec<f64>,
    dz: Vec<f64>,
    /// Closest approach² of each piece (length²).
    d2: Vec<f64>,
}

impl Pieces {
    fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
        self.len.clear();
    }

    /// Push the pieces of the periodic fold of `p → p + s k` ([`Domain::fold_run`], as
    /// [`run_effect`] folds it).
    #[inline]
    fn fold(&mut self, domain: &Domain, p: &Vector3<f64>, k: &Vector3<f64>, s: f64) {
        // The common run that crosses one face, inline (no visitor call, `p` in registers).
        if let Some((a, b)) = domain.fold_one_crossing(p, k, s) {
            self.x.extend_from_slice(&[a.start.x, b.start.x]);
            self.y.extend_from_slice(&[a.start.y, b.start.y]);
            self.z.extend_from_slice(&[a.start.z, b.start.z]);
            self.len.extend_from_slice(&[a.length, b.length]);
            return;
        }
        domain.fold_run(p, k, s, |pc| {
            self.x.push(pc.start.x);
            self.y.push(pc.start.y);
            self.z.push(pc.start.z);
            self.len.push(pc.length);
        });
    }

    /// Every piece's closest approach² (length²), in one vectorizable pass.
    fn min_dists(&mut self, k: &Vector3<f64>) {
        let n = self.len.len();
        self.d2.resize(n, 0.0);
        let (x, y, z, len) = (&self.x[..n], &self.y[..n], &self.z[..n], &self.len[..n]);
        for (i, d2) in self.d2.iter_mut().enumerate() {
            *d2 = segment_min_dist_sq(&Vector3::new(x[i], y[i], z[i]), k, len[i]);
        }
    }

    /// Minimum of the closest approaches² of pieces `a..b` (as [`run_effect`] takes it).
    #[inline]
    fn min_dist(&self, a: usize, b: usize) -> f64 {
        self.d2[a..b].iter().fold(f64::INFINITY, |m, &d| m.min(d))
    }

    /// Every piece's closed form, in one batch call.
    fn evaluate(&mut self, k: &Vector3<f64>) {
        let n = self.len.len();
        self.dx.resize(n, 0.0);
        self.dy.resize(n, 0.0);
        self.dz.resize(n, 0.0);
        run_displacement_batch_lengths(
            &self.x,
            &self.y,
            &self.z,
            k,
            &self.len,
            &mut self.dx,
            &mut self.dy,
            &mut self.dz,
        );
    }

    /// Sum of the displacements of pieces `a..b`, in order (as [`run_effect`] sums them).
    #[inline]
    fn sum(&self, a: usize, b: usize) -> Vector3<f64> {
        let mut d = Vector3::zeros();
        for i in a..b {
            d += Vector3::new(self.dx[i], self.dy[i], self.dz[i]);
        }
        d
    }
}

impl Scratch {
    fn new(nt: usize) -> Scratch {
        Scratch {
            dx: vec![0.0; nt],
            dy: vec![0.0; nt],
            dz: vec![0.0; nt],
            d2: vec![0.0; nt],
            out: vec![0; nt],
            pieces: Pieces::default(),
            fold_first: Vec::new(),
        }
    }

    /// The straight closed form of the run `(k, s)` on every pair `rel` (length), in one
    /// batch call.
    #[inline]
    fn evaluate(&mut self, rel: Rel, k: &Vector3<f64>, s: f64) {
        let [px, py, pz] = rel;
        run_displacement_batch(px, py, pz, k, s, &mut self.dx, &mut self.dy, &mut self.dz);
    }

    /// Branch-free pass over the lanes after [`Scratch::evaluate`]: the straight runs'
    /// closest approach² into `d2` (`∞` for a run that leaves the cube, which is decided by
    /// its fold), and the lanes that leave the cube compacted into `out`. Returns how many
    /// leave.
    #[inline(always)]
    fn classify(&mut self, rel: Rel, geo: Geometry, k: &Vector3<f64>, s: f64) -> usize {
        let nt = self.d2.len();
        if nt == 0 {
            return 0;
        }
        let [px, py, pz] = rel;
        let (px, py, pz) = (&px[..nt], &py[..nt], &pz[..nt]);
        let d2 = &mut self.d2[..nt];
        let out = &mut self.out[..nt];
        for i in 0..nt {
            let p = Vector3::new(px[i], py[i], pz[i]);
            let inside = geo.inside(&(p + k * s));
            d2[i] = if inside {
                segment_min_dist_sq(&p, k, s)
            } else {
                f64::INFINITY
            };
        }
        // A separate pass, so the one above vectorizes. Unconditional store, conditional
        // advance: compaction without a branch (`d2` is finite for every run that stays in).
        let mut n_out = 0;
        for (i, &d) in d2.iter().enumerate() {
            out[n_out.min(nt - 1)] = i as u32;
            n_out += usize::from(d == f64::INFINITY);
        }
        n_out
    }
}

/// Runs start along `k` with (simulated) length `s` from the pairs `rel`: store
/// each pair's whole displacement of the tracer held at its run-start position (length,
/// already times `κ/V`; zero when excluded) in `delta`, and the tracers whose folded path
/// passes within `ε` (`eps_sq = ε²`) in `excluded`, ascending. A run that stays in the cube
/// uses the batch result and one closest approach; one that leaves it is folded (periodic:
/// [`Domain::fold_run`] with its pieces batch-evaluated; antipodal: [`run_effect`]), which
/// decides both, exactly as [`run_effect`] and the fast estimator do.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn finish_starts(
    domain: &Domain,
    geo: Geometry,
    rel: Rel,
    sc: &mut Scratch,
    k: &Vector3<f64>,
    s: f64,
    eps_sq: f64,
    delta: &mut [Vector3<f64>],
    excluded: &mut Vec<u32>,
) {
    let nt = delta.len();
    sc.evaluate(rel, k, s);
    let n_out = sc.classify(rel, geo, k, s);
    {
        let (dx, dy, dz) = (&sc.dx[..nt], &sc.dy[..nt], &sc.dz[..nt]);
        let d2 = &sc.d2[..nt];
        for i in 0..nt {
            delta[i] = Vector3::new(dx[i], dy[i], dz[i]) * geo.kv;
        }
        // Straight runs within ε are rare: a vectorized count first, so the scalar pass that
        // collects them runs only when there are some.
        let near = d2.iter().map(|&d| u32::from(d < eps_sq)).sum::<u32>();
        if near > 0 {
            for i in 0..nt {
                if d2[i] < eps_sq {
                    delta[i] = Vector3::zeros();
                    excluded.push(i as u32);
                }
            }
        }
    }
    let n_straight_ex = excluded.len();
    let periodic = domain.boundary() == Boundary::Periodic;
    let out = &sc.out[..n_out];
    if periodic {
        // Fold every run that leaves the cube, then evaluate all pieces in two batch passes.
        let pc = &mut sc.pieces;
        pc.clear();
        sc.fold_first.clear();
        for &i in out {
            sc.fold_first.push(pc.len.len() as u32);
            pc.fold(domain, &rel_at(rel, i as usize), k, s);
        }
        sc.fold_first.push(pc.len.len() as u32);
        if n_out > 0 {
            pc.min_dists(k);
            pc.evaluate(k);
        }
        for (f, &i) in out.iter().enumerate() {
            let (a, b) = (sc.fold_first[f] as usize, sc.fold_first[f + 1] as usize);
            if pc.min_dist(a, b) < eps_sq {
                delta[i as usize] = Vector3::zeros();
                excluded.push(i);
            } else {
                delta[i as usize] = pc.sum(a, b) * geo.kv;
            }
        }
    } else {
        for &i in out {
            let eff = run_effect(domain, &rel_at(rel, i as usize), k, s);
            if eff.min_dist_sq < eps_sq {
                delta[i as usize] = Vector3::zeros();
                excluded.push(i);
            } else {
                delta[i as usize] = eff.delta * geo.kv;
            }
        }
    }
    if n_straight_ex > 0 && excluded.len() > n_straight_ex {
        excluded.sort_unstable();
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
    /// `p_ij` at `j`'s run start, index `j·T + i`, structure of arrays `[x, y, z]`.
    rel: [Vec<f64>; 3],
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
    /// Per-pass scratch for the batch kernel.
    sc: Scratch,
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
        let mut rel = [
            Vec::with_capacity(n * nt),
            Vec::with_capacity(n * nt),
            Vec::with_capacity(n * nt),
        ];
        for x in &pos {
            for y in &lab {
                let p = geo.near3(&(x - y));
                rel[0].push(p.x);
                rel[1].push(p.y);
                rel[2].push(p.z);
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
            sc: Scratch::new(nt),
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
        let r = base..base + nt;
        let rel = [
            &self.rel[0][r.clone()],
            &self.rel[1][r.clone()],
            &self.rel[2][r],
        ];
        finish_starts(
            domain,
            geo,
            rel,
            &mut self.sc,
            &k,
            s,
            self.eps_sq,
            &mut self.delta[base..base + nt],
            &mut ex,
        );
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
        let [rx, ry, rz] = &mut self.rel;
        let (rx, ry, rz) = (
            &mut rx[base..base + nt],
            &mut ry[base..base + nt],
            &mut rz[base..base + nt],
        );
        let delta = &mut self.delta[base..base + nt];
        if self.periodic {
            let x = self.pos[j] + k_old * s_old;
            let x_new = Vector3::new(geo.wrap(x.x), geo.wrap(x.y), geo.wrap(x.z));
            self.pos[j] = x_new;
            // `move_tracer` and `near3`, split so each part is branch-free: the rare wrap of a
            // tracer that crossed a face is a second pass, taken only when one did.
            let (ux, uy, uz) = (&mut tr.ux[..nt], &mut tr.uy[..nt], &mut tr.uz[..nt]);
            let (tx, ty, tz) = (&mut tr.x[..nt], &mut tr.y[..nt], &mut tr.z[..nt]);
            let mut crossed = false;
            for i in 0..nt {
                let d = delta[i];
                ux[i] += d.x;
                uy[i] += d.y;
                uz[i] += d.z;
                let (x, y, z) = (tx[i] + d.x, ty[i] + d.y, tz[i] + d.z);
                crossed |= !geo.inside(&Vector3::new(x, y, z));
                tx[i] = x;
                ty[i] = y;
                tz[i] = z;
            }
            if crossed {
                // `wrap` is the identity on the cube, so applying it to every tracer is exact.
                for i in 0..nt {
                    tx[i] = geo.wrap(tx[i]);
                    ty[i] = geo.wrap(ty[i]);
                    tz[i] = geo.wrap(tz[i]);
                }
            }
            for i in 0..nt {
                rx[i] = geo.near_sel(x_new.x - tx[i]);
                ry[i] = geo.near_sel(x_new.y - ty[i]);
                rz[i] = geo.near_sel(x_new.z - tz[i]);
            }
        } else {
            let stamp = &mut self.stamp[base..base + nt];
            for i in 0..nt {
                move_tracer(tr, i, &delta[i], geo, false);
                let q = Vector3::new(rx[i], ry[i], rz[i]);
                let e = q + k_old * s_old;
                let end = if geo.inside(&e) {
                    e
                } else {
                    domain.run_end(&q, &k_old, s_old)
                };
                let p = sync(&end, &mut stamp[i], &tr.u(i), domain, geo);
                rx[i] = p.x;
                ry[i] = p.y;
                rz[i] = p.z;
            }
        }
        finish_starts(
            domain,
            geo,
            [&*rx, &*ry, &*rz],
            &mut self.sc,
            &k_new,
            s_new,
            eps_sq,
            delta,
            &mut excluded,
        );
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
            let r = j * nt..(j + 1) * nt;
            let rel = [
                &self.rel[0][r.clone()],
                &self.rel[1][r.clone()],
                &self.rel[2][r],
            ];
            self.sc.evaluate(rel, &k, s);
            let n_out = self.sc.classify(rel, geo, &k, s);
            {
                let sc = &self.sc;
                let (dx, dy, dz) = (&sc.dx[..nt], &sc.dy[..nt], &sc.dz[..nt]);
                let (d2, mask) = (&sc.d2[..nt], &self.mask[..nt]);
                let (vx, vy, vz) = (&mut vx[..nt], &mut vy[..nt], &mut vz[..nt]);
                for i in 0..nt {
                    // Runs that leave the cube add 0 here and their fold below.
                    let straight = f64::from(u8::from(d2[i] < f64::INFINITY));
                    let w = mask[i] * geo.kv;
                    vx[i] += dx[i] * straight * w;
                    vy[i] += dy[i] * straight * w;
                    vz[i] += dz[i] * straight * w;
                }
            }
            let periodic = self.periodic;
            let sc = &mut self.sc;
            sc.pieces.clear();
            sc.fold_first.clear();
            for &i in &sc.out[..n_out] {
                let i = i as usize;
                if periodic {
                    sc.fold_first.push(sc.pieces.len.len() as u32);
                    sc.pieces.fold(&plan.domain, &rel_at(rel, i), &k, s);
                } else {
                    let d = run_effect(&plan.domain, &rel_at(rel, i), &k, s).delta;
                    let w = self.mask[i] * geo.kv;
                    vx[i] += d.x * w;
                    vy[i] += d.y * w;
                    vz[i] += d.z * w;
                }
            }
            if periodic && n_out > 0 {
                sc.pieces.evaluate(&k);
                sc.fold_first.push(sc.pieces.len.len() as u32);
                for (f, &i) in sc.out[..n_out].iter().enumerate() {
                    let i = i as usize;
                    let (a, b) = (sc.fold_first[f] as usize, sc.fold_first[f + 1] as usize);
                    let d = sc.pieces.sum(a, b);
                    let w = self.mask[i] * geo.kv;
                    vx[i] += d.x * w;
                    vy[i] += d.y * w;
                    vz[i] += d.z * w;
                }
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
