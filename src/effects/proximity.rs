//! A k-d tree over the tracers' lab positions (periodic box), for the near field's candidate
//! search when no pass over all pairs is made anyway.
//!
//! A run's lab path is folded into pieces in the cube ([`Domain::fold_run`] from the swimmer's
//! lab run start); points are placed along each piece at most `h = R` apart, and each point's
//! ball of radius `√((R + δ)² + (h/2)²)` is queried with the periodic (minimum-image) metric.
//! Every tracer whose run-start position lies within `R` of the path is in some ball when `δ`
//! bounds how far a tracer's run-start position can be from its position in the tree (the near
//! field keeps that bound from the displacements it applied, and rebuilds the tree when it
//! grows past `R`). The candidates are then decided exactly from their pairs, as everywhere
//! else.
//!
//! Only valid while the near field is the only effect that moves tracers; otherwise the near
//! field uses the vectorized pass ([`Proximity`]), which time stepping uses too.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::Vector3;

use super::far_field::pass::{run_effects_on, Scratch};
use crate::domain::{Cube, Domain, Piece};
use crate::simd::SimdPath;
use crate::world::frames::PairsOf;

/// The tree and its bookkeeping.
pub struct TracerTree {
    tree: ImmutableKdTree<f64, 3>,
    period: [f64; 3],
    /// Scratch: the run's pieces, and a stamp per tracer so each is reported once per query.
    pieces: Vec<Piece>,
    seen: Vec<u32>,
    stamp: u32,
    /// Ball queries so far.
    pub queries: u64,
}

impl TracerTree {
    /// A tree over the tracers at lab positions `x, y, z` in the periodic cube of side `side`.
    pub fn new(x: &[f64], y: &[f64], z: &[f64], side: f64) -> TracerTree {
        let mut t = TracerTree {
            tree: ImmutableKdTree::new_from_slice(&[[0.0; 3]]).expect("one point"),
            period: [side; 3],
            pieces: Vec::new(),
            seen: vec![0; x.len()],
            stamp: 0,
            queries: 0,
        };
        t.rebuild(x, y, z);
        t
    }

    /// Rebuild from the tracers' current lab positions.
    pub fn rebuild(&mut self, x: &[f64], y: &[f64], z: &[f64]) {
        // The tree's periodic metric takes coordinates in `[0, L)`: shift the cube by `L/2`.
        let h = 0.5 * self.period[0];
        let pts: Vec<[f64; 3]> = (0..x.len())
            .map(|i| [x[i] + h, y[i] + h, z[i] + h].map(|c| c.clamp(0.0, 2.0 * h)))
            .collect();
        if let Ok(t) = ImmutableKdTree::new_from_slice(&pts) {
            self.tree = t;
        }
    }

    /// The tracers (indices into `out`, unsorted, each once) whose position in the tree lies
    /// within `r` of the lab path from `x0` along `k` of length `s` in `domain` (periodic), and
    /// some farther ones (up to `√(r² + h²/4)`, `h ≤ r` the spacing of the balls).
    pub fn near_path(
        &mut self,
        domain: &Domain,
        x0: &Vector3<f64>,
        k: &Vector3<f64>,
        s: f64,
        r: f64,
        out: &mut Vec<u32>,
    ) {
        out.clear();
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.seen.fill(0);
            self.stamp = 1;
        }
        self.pieces.clear();
        let pieces = &mut self.pieces;
        domain.fold_run(x0, k, s, |pc| pieces.push(*pc));
        let h = r.max(f64::MIN_POSITIVE);
        let r2 = r * r + 0.25 * h * h;
        for pc in &self.pieces {
            let n = (pc.length / h).ceil().max(1.0) as usize;
            let step = pc.length / n as f64;
            for m in 0..=n {
                let q = pc.start + k * (step * m as f64);
                let h = 0.5 * self.period[0];
                let q = q.map(|c| (c + h).clamp(0.0, 2.0 * h));
                self.queries += 1;
                let (seen, stamp) = (&mut self.seen, self.stamp);
                for hit in self
                    .tree
                    .query(&[q.x, q.y, q.z])
                    .periodic_boundary_condition(&self.period)
                    .within::<SquaredEuclidean<f64>>(r2)
                    .unsorted()
                    .execute()
                {
                    let i = hit.item as usize;
                    if seen[i] != stamp {
                        seen[i] = stamp;
                        out.push(hit.item);
                    }
                }
            }
        }
    }
}

/// The classification of the far field's pass as a proximity search: the tracers whose folded
/// run path passes within a radius, decided exactly as the far field's exclusions are (the same
/// function, without evaluating a kernel). The near field uses it when no effect hands it its
/// pairs, and for the runs in progress at output times; time stepping classifies each run's
/// pairs with it.
pub struct Proximity {
    domain: Domain,
    geo: Cube,
    sc: Scratch,
    path: SimdPath,
}

impl Proximity {
    /// A search over `tracers` tracers in `domain` (periodic or antipodal).
    pub fn new(domain: Domain, side: f64, tracers: usize, path: SimdPath) -> Proximity {
        Proximity {
            domain,
            geo: Cube::new(side),
            sc: Scratch::new(tracers),
            path,
        }
    }

    /// The tracers (ascending) whose folded path of the run `(k, s)` from the pairs `rel`
    /// passes within `√r2` of them.
    pub fn within(&mut self, rel: PairsOf, k: &Vector3<f64>, s: f64, r2: f64) -> &[u32] {
        run_effects_on::<false>(
            self.path,
            &self.domain,
            self.geo,
            rel,
            &mut self.sc,
            k,
            s,
            r2,
        );
        &self.sc.excluded
    }

    /// The last [`Proximity::within`]'s tracers, ascending.
    pub fn last(&self) -> &[u32] {
        &self.sc.excluded
    }
}
