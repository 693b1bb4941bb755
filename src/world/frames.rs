//! Tracers and the (swimmer, tracer) pair frames of one realization.
//!
//! # Tracers
//! Structure of arrays: the unwrapped displacement since `t = 0` (total, and per effect when
//! the scene has more than one effect) and, in a periodic box, the lab position wrapped into
//! the cube `[−L/2, L/2]³`. Effects move tracers only through [`Tracers::apply`].
//!
//! # Pairs
//! Each run acts on each tracer as on a tracer held at its run-start position (the paper's
//! approximation, applied per run): with `motion = "advected"` that is where the earlier runs
//! left it, with `motion = "fixed"` its initial position (the *frame position* a pair is
//! relative to never moves; [`Tracers::apply`] then moves only the displacements). Every (swimmer, tracer) pair stores only the swimmer's
//! position relative to the tracer at the start of the swimmer's current run, `p_ij`, in the
//! tracer's cube (`N × T` vectors as three coordinate arrays, contiguous per swimmer). An
//! effect computes a run's displacement from it when the run ends, and the pair is then
//! restarted for the next run ([`Pairs::restart_periodic`], [`Pairs::restart_antipodal`]).
//! - *Periodic*: swimmers keep a lab position (their run start, wrapped into the cube), and
//!   `p_ij` is the minimum image of `x_j − x_i`. Both points lie in the cube, so the difference
//!   lies in `[−L, L]³` and the minimum image is one compare per axis.
//! - *Antipodal*: the convention re-injects at `−p` about the **tracer**, so each tracer has
//!   its own swimmer frame and there is no common lab frame. `p_ij` is then the only record of
//!   where swimmer `j` is for tracer `i`. A tracer's own motion shifts all its relative
//!   positions by `−δ`; rather than touching `N` pairs whenever a tracer moves, each pair keeps
//!   the tracer displacement it was last synchronised with (its *stamp*). When swimmer `j`
//!   starts a run, `p_ij` (the previous run's folded end) is shifted by `−(u_i − stamp)`,
//!   folded through the cube as a short straight move ([`Domain::run_end`]), and restamped.
//!   Initially `p_ij = minimum image(x_j − y_i)` for uniform lab positions: uniform in every
//!   frame, with all frames sharing the swimmers' directions and run clocks.

use nalgebra::Vector3;

use super::effect::Displacement;
use super::population::Population;
use crate::domain::{Cube, Domain};
use crate::simd::{dispatch, Isa, Kernel, SimdPath};

/// The tracers of one realization.
pub struct Tracers {
    /// Frame positions wrapped into the cube, the points the pairs are relative to (periodic
    /// only; empty otherwise): the lab positions (advected), or the initial ones (fixed).
    pub x: Vec<f64>,
    /// See `x`.
    pub y: Vec<f64>,
    /// See `x`.
    pub z: Vec<f64>,
    /// Unwrapped total displacement since `t = 0` (length).
    pub ux: Vec<f64>,
    /// See `ux`.
    pub uy: Vec<f64>,
    /// See `ux`.
    pub uz: Vec<f64>,
    /// Per effect (with two or more effects; empty otherwise): each effect's share of the
    /// displacement, `[x, y, z]` (length).
    pub channels: Vec<[Vec<f64>; 3]>,
    /// Whether the lab positions `x, y, z` follow the displacements (periodic and advected).
    periodic: bool,
    cube: Cube,
    path: SimdPath,
}

impl Tracers {
    /// Tracers at lab positions `lab` (periodic: kept, wrapped; antipodal: only their frames
    /// matter), with `channels` per-effect channels (0 when there is at most one effect).
    /// With `fixed`, the positions stay at `lab` and only the displacements move.
    pub fn new(
        lab: &[Vector3<f64>],
        periodic: bool,
        fixed: bool,
        cube: Cube,
        channels: usize,
        path: SimdPath,
    ) -> Tracers {
        let nt = lab.len();
        let coord = |c: usize| -> Vec<f64> {
            if periodic {
                lab.iter().map(|p| p[c]).collect()
            } else {
                Vec::new()
            }
        };
        Tracers {
            x: coord(0),
            y: coord(1),
            z: coord(2),
            ux: vec![0.0; nt],
            uy: vec![0.0; nt],
            uz: vec![0.0; nt],
            channels: (0..channels)
                .map(|_| [vec![0.0; nt], vec![0.0; nt], vec![0.0; nt]])
                .collect(),
            periodic: periodic && !fixed,
            cube,
            path,
        }
    }

    /// Number of tracers.
    pub fn len(&self) -> usize {
        self.ux.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.ux.is_empty()
    }

    /// Tracer `i`'s total displacement (length).
    #[inline(always)]
    pub fn u(&self, i: usize) -> Vector3<f64> {
        Vector3::new(self.ux[i], self.uy[i], self.uz[i])
    }

    /// Move every tracer by effect `effect`'s displacement `d`: its total displacement, its
    /// effect channel (when channels are kept) and, in a periodic box with advected tracers,
    /// its wrapped lab position.
    pub fn apply(&mut self, d: Displacement, effect: usize) {
        let (d, scale) = match d {
            Displacement::None => return,
            Displacement::Sparse { idx, d } => return self.apply_sparse(idx, d, effect),
            Displacement::Dense { d, scale } => (d, scale),
        };
        struct Op<'a> {
            tr: &'a mut Tracers,
            d: [&'a [f64]; 3],
            scale: f64,
            effect: usize,
        }
        impl Kernel for Op<'_> {
            type Out = ();
            #[inline(always)]
            fn run<I: Isa>(self) {
                self.tr.apply_dense(self.d, self.scale, self.effect);
            }
        }
        let path = self.path;
        dispatch(
            path,
            Op {
                tr: self,
                d,
                scale,
                effect,
            },
        );
    }

    /// Move tracer `idx[m]` by `d[m]` (length).
    fn apply_sparse(&mut self, idx: &[u32], d: &[Vector3<f64>], effect: usize) {
        for (&i, d) in idx.iter().zip(d) {
            let i = i as usize;
            self.ux[i] += d.x;
            self.uy[i] += d.y;
            self.uz[i] += d.z;
            if let Some([cx, cy, cz]) = self.channels.get_mut(effect) {
                cx[i] += d.x;
                cy[i] += d.y;
                cz[i] += d.z;
            }
            if self.periodic {
                let c = self.cube;
                self.x[i] = c.wrap(self.x[i] + d.x);
                self.y[i] = c.wrap(self.y[i] + d.y);
                self.z[i] = c.wrap(self.z[i] + d.z);
            }
        }
    }

    #[inline(always)]
    fn apply_dense(&mut self, d: [&[f64]; 3], kv: f64, effect: usize) {
        let nt = self.len();
        let (dx, dy, dz) = (&d[0][..nt], &d[1][..nt], &d[2][..nt]);
        if let Some([cx, cy, cz]) = self.channels.get_mut(effect) {
            let (cx, cy, cz) = (&mut cx[..nt], &mut cy[..nt], &mut cz[..nt]);
            for i in 0..nt {
                cx[i] += dx[i] * kv;
                cy[i] += dy[i] * kv;
                cz[i] += dz[i] * kv;
            }
        }
        let (ux, uy, uz) = (&mut self.ux[..nt], &mut self.uy[..nt], &mut self.uz[..nt]);
        if !self.periodic {
            for i in 0..nt {
                ux[i] += dx[i] * kv;
                uy[i] += dy[i] * kv;
                uz[i] += dz[i] * kv;
            }
            return;
        }
        // The total and the wrapped lab position in one branch-free pass: the rare wrap of a
        // tracer that crossed a face is a second pass, taken only when one did.
        let cube = self.cube;
        let (tx, ty, tz) = (&mut self.x[..nt], &mut self.y[..nt], &mut self.z[..nt]);
        let mut crossed = false;
        for i in 0..nt {
            let (ex, ey, ez) = (dx[i] * kv, dy[i] * kv, dz[i] * kv);
            ux[i] += ex;
            uy[i] += ey;
            uz[i] += ez;
            let (x, y, z) = (tx[i] + ex, ty[i] + ey, tz[i] + ez);
            crossed |= !cube.inside(&Vector3::new(x, y, z));
            tx[i] = x;
            ty[i] = y;
            tz[i] = z;
        }
        if crossed {
            // `wrap` is the identity on the cube, so applying it to every tracer is exact.
            for i in 0..nt {
                tx[i] = cube.wrap(tx[i]);
                ty[i] = cube.wrap(ty[i]);
                tz[i] = cube.wrap(tz[i]);
            }
        }
    }
}

/// One swimmer's pairs `p_ij` (length), `[x, y, z]`, one entry per tracer.
pub type PairsOf<'a> = [&'a [f64]; 3];

/// Every (swimmer, tracer) pair's relative position at the swimmer's run start.
pub struct Pairs {
    /// `p_ij` at `j`'s run start, index `j·T + i`, structure of arrays `[x, y, z]`.
    rel: [Vec<f64>; 3],
    /// Antipodal: the tracer displacement each pair was last synchronised with (empty
    /// otherwise).
    stamp: Vec<Vector3<f64>>,
    tracers: usize,
    periodic: bool,
    /// `motion = "fixed"`: a pair never follows its tracer's displacement.
    fixed: bool,
    cube: Cube,
    path: SimdPath,
}

impl Pairs {
    /// The pairs of swimmers at lab positions `swimmers` and tracers at `tracers`: minimum
    /// images of the differences. With `fixed`, the pairs of every later run are relative to
    /// these tracer positions (periodic: the tracers' frame positions, which then stay put).
    pub fn new(
        swimmers: &[Vector3<f64>],
        tracers: &[Vector3<f64>],
        periodic: bool,
        fixed: bool,
        cube: Cube,
        path: SimdPath,
    ) -> Pairs {
        let (n, nt) = (swimmers.len(), tracers.len());
        let mut rel = [
            Vec::with_capacity(n * nt),
            Vec::with_capacity(n * nt),
            Vec::with_capacity(n * nt),
        ];
        for x in swimmers {
            for y in tracers {
                let p = cube.near3(&(x - y));
                rel[0].push(p.x);
                rel[1].push(p.y);
                rel[2].push(p.z);
            }
        }
        Pairs {
            rel,
            stamp: if periodic {
                Vec::new()
            } else {
                vec![Vector3::zeros(); n * nt]
            },
            tracers: nt,
            periodic,
            fixed,
            cube,
            path,
        }
    }

    /// Swimmer `j`'s pairs, one per tracer.
    #[inline(always)]
    pub fn of(&self, j: usize) -> PairsOf<'_> {
        let r = j * self.tracers..(j + 1) * self.tracers;
        [
            &self.rel[0][r.clone()],
            &self.rel[1][r.clone()],
            &self.rel[2][r],
        ]
    }

    /// Swimmer `j`'s run has ended and the tracers have moved: store the pairs of its next
    /// run, which starts where this one ended (`pop` still holds the ended run; periodic: its
    /// lab position must already be advanced, [`Population::advance_position`]).
    pub fn restart(&mut self, j: usize, pop: &Population, tracers: &Tracers, domain: &Domain) {
        struct Op<'a> {
            pairs: &'a mut Pairs,
            j: usize,
            pop: &'a Population,
            tracers: &'a Tracers,
            domain: &'a Domain,
        }
        impl Kernel for Op<'_> {
            type Out = ();
            #[inline(always)]
            fn run<I: Isa>(self) {
                if self.pairs.periodic {
                    self.pairs
                        .restart_periodic(self.j, &self.pop.pos[self.j], self.tracers);
                } else {
                    self.pairs.restart_antipodal(
                        self.j,
                        &self.pop.k[self.j],
                        self.pop.len[self.j],
                        self.tracers,
                        self.domain,
                    );
                }
            }
        }
        let path = self.path;
        dispatch(
            path,
            Op {
                pairs: self,
                j,
                pop,
                tracers,
                domain,
            },
        );
    }

    /// Periodic: `p_ij` = minimum image of the swimmer's new run start `x_new` minus each
    /// tracer's lab position.
    #[inline(always)]
    fn restart_periodic(&mut self, j: usize, x_new: &Vector3<f64>, tr: &Tracers) {
        let nt = self.tracers;
        let cube = self.cube;
        let base = j * nt;
        let [rx, ry, rz] = &mut self.rel;
        let (rx, ry, rz) = (
            &mut rx[base..base + nt],
            &mut ry[base..base + nt],
            &mut rz[base..base + nt],
        );
        let (tx, ty, tz) = (&tr.x[..nt], &tr.y[..nt], &tr.z[..nt]);
        for i in 0..nt {
            rx[i] = cube.near_sel(x_new.x - tx[i]);
            ry[i] = cube.near_sel(x_new.y - ty[i]);
            rz[i] = cube.near_sel(x_new.z - tz[i]);
        }
    }

    /// Antipodal: each pair's end of the ended run `(k_old, s_old)`, brought up to date with
    /// its tracer's displacement ([`sync`]; fixed tracers: not moved).
    #[inline(always)]
    fn restart_antipodal(
        &mut self,
        j: usize,
        k_old: &Vector3<f64>,
        s_old: f64,
        tr: &Tracers,
        domain: &Domain,
    ) {
        let nt = self.tracers;
        let cube = self.cube;
        let base = j * nt;
        let [rx, ry, rz] = &mut self.rel;
        let (rx, ry, rz) = (
            &mut rx[base..base + nt],
            &mut ry[base..base + nt],
            &mut rz[base..base + nt],
        );
        let stamp = &mut self.stamp[base..base + nt];
        for i in 0..nt {
            let q = Vector3::new(rx[i], ry[i], rz[i]);
            let e = q + k_old * s_old;
            let end = if cube.inside(&e) {
                e
            } else {
                domain.run_end(&q, k_old, s_old)
            };
            let p = if self.fixed {
                end
            } else {
                sync(&end, &mut stamp[i], &tr.u(i), domain, cube)
            };
            rx[i] = p.x;
            ry[i] = p.y;
            rz[i] = p.z;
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
    cube: Cube,
) -> Vector3<f64> {
    let delta = u - *stamp;
    *stamp = *u;
    if delta == Vector3::zeros() {
        return *p;
    }
    let q = p - delta;
    if cube.inside(&q) {
        q
    } else {
        let n = delta.norm();
        domain.run_end(p, &(-delta / n), n)
    }
}
