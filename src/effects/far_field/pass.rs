//! The far field's pass over the tracers at one event: the batch kernel, the classification
//! of each (run, tracer) pair against the tracer's cube, the folds of the runs that leave it
//! and the exclusions. Every result equals [`run_effect`]'s, pair by pair (a unit test checks
//! it on every vector path).
//!
//! A run that stays in the tracer's cube (its end does; then, by convexity, so does the whole
//! straight run) is one closed-form displacement plus the closest approach of one segment;
//! otherwise it is folded.
//! - **Periodic.** One branch-free sweep, block by block of eight lanes, finds each lane's
//!   *first piece* (the whole run when its end stays in the cube, else its part up to the first
//!   face; the exit times are [`exit_time`](crate::domain::exit_time)'s multiplications by
//!   `1/|k_j|`, computed once per run) and evaluates its closed form, and the lanes that leave
//!   are compacted from the block's flag bits. For the leaving lanes, a second branch-free pass folds the runs that cross one face
//!   once (their second piece), [`Domain::fold_run`] folds the rare others, and one more batch
//!   call evaluates all those pieces ([`super::pieces`]). Each tracer's pieces are summed in
//!   order, as [`run_effect`] sums them.
//! - **Antipodal.** The closed form on all pairs in one batch call, a branch-free pass that
//!   finds the lanes whose run leaves the cube, and [`run_effect`] itself for those.
//!
//! The classification and the one-crossing folds are written once over the [`Real`] trait and
//! run in 8-lane vectors on the AVX2 and AVX-512 paths ([`crate::simd`]); `docs/performance.md`
//! has the measurements behind these choices.

use nalgebra::Vector3;

use super::pieces::{fold_all_on, min_dists_on, Pieces};
use crate::domain::{
    exit_time_of, segment_min_dist_sq, segment_min_dist_sq_of, Boundary, Cube, Domain,
};
use crate::kernel::far_field::{batch_with, block_on, run_displacement_on};
#[cfg(doc)]
use crate::run::run_effect;
use crate::run::run_effect_on;
use crate::simd::{dispatch, Isa, Kernel, Real, SimdPath};

/// Structure-of-arrays scratch for the passes over the tracers, sized once (no allocation per
/// event once the piece buffers have grown).
pub(in crate::effects) struct Scratch {
    /// The batch kernel's straight closed forms (units of `κ/V`); after [`run_effects`], each
    /// tracer's whole displacement by the run (units of `κ/V`, zero when excluded).
    pub(super) dx: Vec<f64>,
    pub(super) dy: Vec<f64>,
    pub(super) dz: Vec<f64>,
    /// Closest approach² (length²) of the lane's first piece: the straight run, or, in a
    /// periodic box, the part up to the first face for a run that leaves the cube; `∞` for
    /// runs that leave (antipodal) and for the periodic runs whose first piece is not
    /// evaluated here (see `first`).
    d2: Vec<f64>,
    /// Periodic: 1 when the main batch evaluates the lane's first piece (a run that stays, or
    /// one that leaves after a positive distance), 0 for a run that leaves at its start (on a
    /// face, pointing out), whose pieces all come from its fold.
    first: Vec<u8>,
    /// 1 for a lane whose run leaves the cube.
    leave: Vec<u8>,
    /// Periodic: the `leave` flags of each block of eight lanes as the bits of one byte.
    leave_bits: Vec<u8>,
    /// Lanes whose run leaves the cube, ascending (the first `n_out` entries are valid; `nt + 8`
    /// entries, so that the compaction can write whole blocks).
    out: Vec<u32>,
    /// Periodic folds: the pieces of the runs that leave the cube (lane `out[f]` is folded
    /// lane `f`).
    pieces: Pieces,
    /// [`run_effects`]' result: the tracers the run is excluded from, ascending.
    pub(in crate::effects) excluded: Vec<u32>,
}

/// One swimmer's pairs `p_ij` (length), structure of arrays `[x, y, z]`, `T` each.
pub(in crate::effects) type Rel<'a> = [&'a [f64]; 3];

/// The first `nt` pairs of `rel` (the pass's tracers), so that the loops over them index
/// slices of one known length and need no bounds checks.
#[inline(always)]
fn rel_prefix(rel: Rel, nt: usize) -> Rel {
    let [px, py, pz] = rel;
    [&px[..nt], &py[..nt], &pz[..nt]]
}

#[inline(always)]
pub(super) fn rel_at(rel: Rel, i: usize) -> Vector3<f64> {
    Vector3::new(rel[0][i], rel[1][i], rel[2][i])
}

/// The run `(k, s)` as [`Scratch::sweep_periodic`] tests it against every lane: the half
/// side, `s`, `k`, `s k` and `1/|k_j|` per axis, in `f64` or splatted into vectors.
#[derive(Clone, Copy)]
struct ClassifyRun<T> {
    h: T,
    s: T,
    k: [f64; 3],
    kv: [T; 3],
    ks: [T; 3],
    inv: [T; 3],
}

impl ClassifyRun<f64> {
    fn new(h: f64, k: &Vector3<f64>, s: f64) -> ClassifyRun<f64> {
        let k = [k.x, k.y, k.z];
        ClassifyRun {
            h,
            s,
            k,
            kv: k,
            ks: k.map(|kj| kj * s),
            // One reciprocal per axis for the whole run: the exit times are then
            // multiplications, the very ones `Domain::fold_run` makes, so both agree bitwise.
            inv: k.map(|kj| 1.0 / kj.abs()),
        }
    }

    #[inline(always)]
    fn splat<T: Real>(&self) -> ClassifyRun<T> {
        ClassifyRun {
            h: T::splat(self.h),
            s: T::splat(self.s),
            k: self.k,
            kv: self.kv.map(T::splat),
            ks: self.ks.map(T::splat),
            inv: self.inv.map(T::splat),
        }
    }
}

impl<T: Real> ClassifyRun<T> {
    /// One lane (or vector of lanes) with pair `p`: whether the run's end stays in the cube
    /// (`run_effect`'s test, `|p + s k|∞ ≤ L/2`); the length of its first piece (the straight
    /// run when it stays, else the part up to the first face, the first piece
    /// [`Domain::fold_run`] visits; 0 when there is none); that piece's closest approach²
    /// ([`segment_min_dist_sq`]; `∞` when there is none); and whether it has one
    /// (`fold_run` skips a zero-length first piece: a start on a face, pointing out).
    #[inline(always)]
    fn lane(&self, p: [T; 3]) -> (T::Mask, T, T, T::Mask) {
        let (h, s) = (self.h, self.s);
        let inside = (p[0] + self.ks[0]).abs().le(h)
            & (p[1] + self.ks[1]).abs().le(h)
            & (p[2] + self.ks[2]).abs().le(h);
        let exit = |j: usize| exit_time_of(p[j], self.k[j], h, self.inv[j]);
        let t1 = exit(0).min(exit(1)).min(exit(2));
        let has = inside | t1.gt(T::splat(0.0));
        let l1 = T::select(inside, s, t1.min(s));
        let l1 = T::select(has, l1, T::splat(0.0));
        let m = segment_min_dist_sq_of(p, self.kv, l1);
        (inside, l1, T::select(has, m, T::splat(f64::INFINITY)), has)
    }
}

impl Scratch {
    pub(in crate::effects) fn new(nt: usize) -> Scratch {
        Scratch {
            dx: vec![0.0; nt],
            dy: vec![0.0; nt],
            dz: vec![0.0; nt],
            d2: vec![0.0; nt],
            first: vec![0; nt],
            leave: vec![0; nt],
            leave_bits: Vec::with_capacity(nt.div_ceil(8)),
            out: vec![0; nt + 8],
            pieces: Pieces::with_capacity(nt),
            excluded: Vec::new(),
        }
    }

    /// The straight closed form of the run `(k, s)` on every pair `rel` (length), in one
    /// batch call.
    #[inline(always)]
    fn evaluate<I: Isa>(&mut self, rel: Rel, k: &Vector3<f64>, s: f64) {
        let [px, py, pz] = rel;
        batch_with::<I>(
            px,
            py,
            pz,
            k,
            |_| s,
            &mut self.dx,
            &mut self.dy,
            &mut self.dz,
        );
    }

    /// Periodic: one branch-free sweep over the lanes: each lane's first piece (the straight
    /// run when its end stays in the cube, else the part up to the first face, the first piece
    /// [`Domain::fold_run`] visits), its closest approach² into `d2` and whether it has one
    /// into `first`, its closed form into `dx, dy, dz` (with `DISPLACE`), and the lanes that
    /// leave the cube compacted into `out`. Classification and kernel run block by block, so
    /// each block's pairs are loaded once and the classification's arithmetic overlaps the
    /// kernel's square roots and division. Returns how many lanes leave.
    #[inline(always)]
    fn sweep_periodic<I: Isa, const DISPLACE: bool>(
        &mut self,
        rel: Rel,
        geo: Cube,
        k: &Vector3<f64>,
        s: f64,
    ) -> usize {
        let nt = self.d2.len();
        if nt == 0 {
            return 0;
        }
        let [px, py, pz] = rel_prefix(rel, nt);
        let d2 = &mut self.d2[..nt];
        let (first, leave) = (&mut self.first[..nt], &mut self.leave[..nt]);
        let (dx, dy, dz) = (&mut self.dx[..nt], &mut self.dy[..nt], &mut self.dz[..nt]);
        let bits = &mut self.leave_bits;
        bits.clear();
        let c = ClassifyRun::new(geo.half, k, s);
        let cv = c.splat::<I::Wide>();
        let blocks = nt / 8;
        for b in 0..blocks {
            let r = 8 * b..8 * b + 8;
            let a8 = |v: &[f64]| -> [f64; 8] { v[r.clone()].try_into().unwrap() };
            let (bx, by, bz) = (a8(px), a8(py), a8(pz));
            let mut l1 = [0.0; 8];
            let (has, inside) = if I::WIDE {
                // Eight lanes in one vector block (AVX2: two registers; AVX-512: one).
                let (inside, l, m, has) = cv.lane([I::load(&bx), I::load(&by), I::load(&bz)]);
                I::store(l, &mut l1);
                I::store(m, (&mut d2[r.clone()]).try_into().unwrap());
                (I::bits(has), I::bits(inside))
            } else {
                let (mut has, mut inside) = (0u8, 0u8);
                for l in 0..8 {
                    let (ins, len, m, h) = c.lane([bx[l], by[l], bz[l]]);
                    l1[l] = len;
                    d2[8 * b + l] = m;
                    has |= u8::from(h) << l;
                    inside |= u8::from(ins) << l;
                }
                (has, inside)
            };
            first[r.clone()].copy_from_slice(&spread(has));
            leave[r.clone()].copy_from_slice(&spread(!inside));
            bits.push(!inside);
            if DISPLACE {
                block_on::<I>(
                    [&bx, &by, &bz],
                    k,
                    &l1,
                    [block8(dx, b), block8(dy, b), block8(dz, b)],
                );
            }
        }
        let mut tail = 0u8;
        for i in 8 * blocks..nt {
            let (inside, l1, m, has) = c.lane([px[i], py[i], pz[i]]);
            d2[i] = m;
            first[i] = u8::from(has);
            leave[i] = u8::from(!inside);
            tail |= u8::from(!inside) << (i - 8 * blocks);
            if DISPLACE {
                let d = run_displacement_on::<I>(&Vector3::new(px[i], py[i], pz[i]), k, l1);
                set(dx, dy, dz, i, d);
            }
        }
        if nt > 8 * blocks {
            bits.push(tail);
        }
        compact_bits(bits, &mut self.out)
    }

    /// Antipodal: branch-free pass over the lanes after [`Scratch::evaluate`]: the straight runs'
    /// closest approach² into `d2` (`∞` for a run that leaves the cube, which is decided by
    /// its fold), and the lanes that leave the cube compacted into `out`. Returns how many
    /// leave.
    #[inline(always)]
    fn classify<I: Isa>(&mut self, rel: Rel, geo: Cube, k: &Vector3<f64>, s: f64) -> usize {
        let nt = self.d2.len();
        if nt == 0 {
            return 0;
        }
        let [px, py, pz] = rel_prefix(rel, nt);
        let (d2, leave) = (&mut self.d2[..nt], &mut self.leave[..nt]);
        for i in 0..nt {
            let p = Vector3::new(px[i], py[i], pz[i]);
            let inside = geo.inside(&(p + k * s));
            d2[i] = if inside {
                segment_min_dist_sq(&p, k, s)
            } else {
                f64::INFINITY
            };
            leave[i] = u8::from(!inside);
        }
        I::compact(leave, &mut self.out[..nt])
    }
}

/// The effect of the run along `k` with (examined) length `s` from the pairs `rel` (swimmer
/// relative to each tracer at the run's start) on every tracer held at its run-start
/// position: each tracer's displacement (units of `κ/V`, so the caller's one multiplication by
/// `κ/V` is fused into its pass over the tracers; zero when excluded) into `sc.dx, sc.dy,
/// sc.dz`, and the tracers whose folded path passes within `ε` (`eps_sq = ε²`)
/// into `sc.excluded`, ascending. A run that stays in the cube uses the batch result and one
/// closest approach; one that leaves it is folded (periodic: [`Domain::fold_run`] with its
/// pieces batch-evaluated; antipodal: [`run_effect`]), which decides both, exactly as
/// [`run_effect`] and the fast estimator do.
///
/// With `DISPLACE = false` only the exclusions are decided, without evaluating a kernel (the
/// closest approaches of the straight runs and of the folded pieces; `sc.dx..` are then
/// meaningless): for the runs in progress at an output time, whose exclusion is decided by their
/// whole examined path while only a part of it is evaluated. One body, so both decide the
/// exclusions identically.
#[inline(always)]
pub(super) fn run_effects<I: Isa, const DISPLACE: bool>(
    domain: &Domain,
    geo: Cube,
    rel: Rel,
    sc: &mut Scratch,
    k: &Vector3<f64>,
    s: f64,
    eps_sq: f64,
) {
    sc.excluded.clear();
    let periodic = domain.boundary() == Boundary::Periodic;
    // Periodic: the main batch evaluates every lane's first piece (the whole run for the lanes
    // that stay in the cube), and the folds add the rest. Antipodal: the main batch evaluates
    // the straight runs, and the leaving lanes go through `run_effect`.
    let n_out = if periodic {
        sc.sweep_periodic::<I, DISPLACE>(rel, geo, k, s)
    } else {
        if DISPLACE {
            sc.evaluate::<I>(rel, k, s);
        }
        sc.classify::<I>(rel, geo, k, s)
    };
    sc.exclude_straight(eps_sq);
    if periodic {
        sc.fold_periodic::<I, DISPLACE>(domain, rel, n_out, k, s, eps_sq);
    } else {
        sc.fold_antipodal::<I>(domain, rel, n_out, k, s, eps_sq);
    }
    // Straight, one-crossing and other folded lanes are pushed in three groups.
    if !sc.excluded.is_sorted() {
        sc.excluded.sort_unstable();
    }
}

/// Block `b` of eight lanes of `v`.
#[inline(always)]
fn block8(v: &mut [f64], b: usize) -> &mut [f64; 8] {
    (&mut v[8 * b..8 * b + 8]).try_into().unwrap()
}

/// The eight bits of `b` as eight bytes 0 or 1 (lane `l` from bit `l`), by a table.
#[inline(always)]
fn spread(b: u8) -> [u8; 8] {
    const TABLE: [u64; 256] = {
        let mut t = [0u64; 256];
        let mut b = 0;
        while b < 256 {
            let mut l = 0;
            while l < 8 {
                t[b] |= (((b >> l) & 1) as u64) << (8 * l);
                l += 1;
            }
            b += 1;
        }
        t
    };
    TABLE[b as usize].to_le_bytes()
}

/// The indices of the set bits of `bits` (lane `8 j + l` is bit `l` of `bits[j]`), ascending,
/// into the front of `out`; returns how many. Branch-free: each byte writes its block's eight
/// entries from a table of the set bits' positions and advances by their count, so `out` must
/// have `8 bits.len()` entries or more; entries after the count are unspecified.
#[inline(always)]
fn compact_bits(bits: &[u8], out: &mut [u32]) -> usize {
    const TABLE: [[u8; 8]; 256] = {
        let mut t = [[0u8; 8]; 256];
        let mut b = 0;
        while b < 256 {
            let (mut l, mut n) = (0, 0);
            while l < 8 {
                if (b >> l) & 1 == 1 {
                    t[b][n] = l as u8;
                    n += 1;
                }
                l += 1;
            }
            b += 1;
        }
        t
    };
    assert!(out.len() >= 8 * bits.len(), "compact_bits: `out` too short");
    let mut n = 0;
    for (j, &b) in bits.iter().enumerate() {
        let idx = &TABLE[b as usize];
        let dst: &mut [u32; 8] = (&mut out[n..n + 8]).try_into().unwrap();
        let base = 8 * j as u32;
        for l in 0..8 {
            dst[l] = base + u32::from(idx[l]);
        }
        n += b.count_ones() as usize;
    }
    n
}

#[inline(always)]
fn set(ex: &mut [f64], ey: &mut [f64], ez: &mut [f64], i: usize, d: Vector3<f64>) {
    ex[i] = d.x;
    ey[i] = d.y;
    ez[i] = d.z;
}

impl Scratch {
    /// The straight runs within `ε` (`eps_sq = ε²`): zeroed and listed as excluded. Rare, so a
    /// vectorized count first, and the scalar pass that collects them only when there are
    /// some. (Periodic leaving lanes have their first piece's approach in `d2` too; they are
    /// decided with their folds.)
    #[inline(always)]
    fn exclude_straight(&mut self, eps_sq: f64) {
        let nt = self.dx.len();
        let (dx, dy, dz) = (&mut self.dx[..nt], &mut self.dy[..nt], &mut self.dz[..nt]);
        let d2 = &self.d2[..nt];
        let leave = &self.leave[..nt];
        let near = d2.iter().map(|&d| u32::from(d < eps_sq)).sum::<u32>();
        if near > 0 {
            for i in 0..nt {
                if d2[i] < eps_sq && leave[i] == 0 {
                    dx[i] = 0.0;
                    dy[i] = 0.0;
                    dz[i] = 0.0;
                    self.excluded.push(i as u32);
                }
            }
        }
    }

    /// Periodic: fold every run of the `n_out` leaving lanes, evaluate all their later pieces
    /// in two batch passes, and sum or exclude each lane.
    #[inline(always)]
    fn fold_periodic<I: Isa, const DISPLACE: bool>(
        &mut self,
        domain: &Domain,
        rel: Rel,
        n_out: usize,
        k: &Vector3<f64>,
        s: f64,
        eps_sq: f64,
    ) {
        let nt = self.dx.len();
        let out = &self.out[..n_out];
        let pc = &mut self.pieces;
        fold_all_on::<I>(pc, domain, rel, out, &self.first, k, s);
        if n_out == 0 {
            return;
        }
        min_dists_on::<I>(pc, k);
        if DISPLACE {
            pc.evaluate::<I>(k);
        }
        // Folded lanes in two tight passes over local slices (so that pushing an exclusion
        // does not make the compiler reload every vector's pointer): first every lane as if it
        // crossed one face once (second piece at `f`), branch-free, keeping the others'
        // first-piece results untouched, then the others from their compacted list. Each sums
        // its pieces as [`Pieces::lane_sum`] does.
        let (dx, dy, dz) = (&mut self.dx[..nt], &mut self.dy[..nt], &mut self.dz[..nt]);
        let (d2, first) = (&self.d2[..nt], &self.first[..nt]);
        let excluded = &mut self.excluded;
        let (extra, pd2) = (&pc.extra_a[..n_out], &pc.d2[..n_out]);
        for f in 0..n_out {
            let i = out[f] as usize;
            let one = extra[f] == u32::MAX;
            if one & (d2[i].min(pd2[f]) < eps_sq) {
                excluded.push(out[f]);
                set(dx, dy, dz, i, Vector3::zeros());
            } else if DISPLACE {
                let d1 = Vector3::new(dx[i], dy[i], dz[i]);
                let mut d = Vector3::zeros();
                if first[i] == 1 {
                    d += d1;
                }
                d += Vector3::new(pc.dx[f], pc.dy[f], pc.dz[f]);
                set(dx, dy, dz, i, if one { d } else { d1 });
            }
        }
        for &f in &pc.others[..pc.n_other] {
            let f = f as usize;
            let i = out[f] as usize;
            let d = if pc.lane_min(f, d2[i]) < eps_sq {
                excluded.push(out[f]);
                Vector3::zeros()
            } else if DISPLACE {
                let d1 = Vector3::new(dx[i], dy[i], dz[i]);
                pc.lane_sum(f, d1, first[i] == 1)
            } else {
                continue;
            };
            set(dx, dy, dz, i, d);
        }
    }

    /// Antipodal: the `n_out` leaving lanes through [`run_effect`] (the O(1) chord arithmetic).
    #[inline(always)]
    fn fold_antipodal<I: Isa>(
        &mut self,
        domain: &Domain,
        rel: Rel,
        n_out: usize,
        k: &Vector3<f64>,
        s: f64,
        eps_sq: f64,
    ) {
        for &i in &self.out[..n_out] {
            let eff = run_effect_on::<I>(domain, &rel_at(rel, i as usize), k, s);
            let d = if eff.min_dist_sq < eps_sq {
                self.excluded.push(i);
                Vector3::zeros()
            } else {
                eff.delta
            };
            set(&mut self.dx, &mut self.dy, &mut self.dz, i as usize, d);
        }
    }
}

/// [`run_effects`] on the vector path `path`, as one dispatched pass.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(in crate::effects) fn run_effects_on<const DISPLACE: bool>(
    path: SimdPath,
    domain: &Domain,
    geo: Cube,
    rel: Rel,
    sc: &mut Scratch,
    k: &Vector3<f64>,
    s: f64,
    eps_sq: f64,
) {
    struct Op<'a, const D: bool> {
        domain: &'a Domain,
        geo: Cube,
        rel: Rel<'a>,
        sc: &'a mut Scratch,
        k: &'a Vector3<f64>,
        s: f64,
        eps_sq: f64,
    }
    impl<const D: bool> Kernel for Op<'_, D> {
        type Out = ();
        #[inline(always)]
        fn run<I: Isa>(self) {
            run_effects::<I, D>(
                self.domain,
                self.geo,
                self.rel,
                self.sc,
                self.k,
                self.s,
                self.eps_sq,
            );
        }
    }
    dispatch(
        path,
        Op::<DISPLACE> {
            domain,
            geo,
            rel,
            sc,
            k,
            s,
            eps_sq,
        },
    );
}

/// The engine's far-field pass of one event, as a public object: one run `(k, s)` acting on
/// `T` tracers held at their run-start positions, in a periodic or antipodal cube, with
/// exclusion radius `ε`. [`KernelPass::apply`] calls the very function an event calls
/// (`run_effects`: batch kernel, classification, folds of the runs that leave the cube,
/// exclusions), so it measures and tests the engine's kernel without its event queue,
/// tumbles and tracer updates. Results are those of [`run_effect`], pair by pair.
pub struct KernelPass {
    path: SimdPath,
    domain: Domain,
    geo: Cube,
    eps_sq: f64,
    sc: Scratch,
}

impl KernelPass {
    /// A pass over `tracers` tracers in `domain` (periodic or antipodal, finite side `L`),
    /// with exclusion radius `exclusion = ε` (length, ≥ 0).
    ///
    /// # Panics
    /// If `domain` is unbounded (the engine only simulates boxes).
    pub fn new(domain: Domain, tracers: usize, exclusion: f64) -> KernelPass {
        KernelPass::with_path(SimdPath::detect(), domain, tracers, exclusion)
    }

    /// [`KernelPass::new`] on a given vector path (every path gives the same bits; an
    /// unavailable path runs the portable code).
    ///
    /// # Panics
    /// If `domain` is unbounded.
    pub fn with_path(path: SimdPath, domain: Domain, tracers: usize, exclusion: f64) -> KernelPass {
        let side = domain
            .side()
            .expect("KernelPass: the engine simulates periodic or antipodal boxes");
        KernelPass {
            domain,
            geo: Cube::new(side),
            eps_sq: exclusion * exclusion,
            sc: Scratch::new(tracers),
            path,
        }
    }

    /// The run along unit `k` of length `s` (length, ≥ 0) from the pairs `(px[i], py[i],
    /// pz[i])` (swimmer relative to tracer `i`, in tracer `i`'s cube, length): afterwards
    /// [`KernelPass::displacements`] holds each tracer's displacement (units of `κ/V`, zero when
    /// excluded) and [`KernelPass::excluded`] the tracers excluded.
    ///
    /// # Panics
    /// If a slice is shorter than the pass's tracer count.
    pub fn apply(&mut self, px: &[f64], py: &[f64], pz: &[f64], k: &Vector3<f64>, s: f64) {
        let nt = self.sc.dx.len();
        let rel = [&px[..nt], &py[..nt], &pz[..nt]];
        run_effects_on::<true>(
            self.path,
            &self.domain,
            self.geo,
            rel,
            &mut self.sc,
            k,
            s,
            self.eps_sq,
        );
    }

    /// The last [`KernelPass::apply`]'s displacements `[Δx, Δy, Δz]` (units of `κ/V`).
    pub fn displacements(&self) -> [&[f64]; 3] {
        [&self.sc.dx, &self.sc.dy, &self.sc.dz]
    }

    /// The tracers the last [`KernelPass::apply`]'s run is excluded from, ascending.
    pub fn excluded(&self) -> &[u32] {
        &self.sc.excluded
    }
}
