//! The chains of runs the fast estimator (and the split) sample: the chain's buffers, its
//! placement relative to the tracer by the proposal ([`Proposal`]), its evaluation through the
//! kernels (outwards from the placed vertex), the padded dot products of the lag sums, and the
//! sums of a block of chains ([`BlockTally`]).

use nalgebra::Vector3;
use rand::{Rng, RngExt};

pub(crate) use super::proposal::{finite_or_zero, Proposal};
use crate::domain::Domain;
use crate::model::Model;
use crate::run::{run_effect_on, RunEffect};
use crate::simd::Isa;
use crate::stats::{PairTally, Tally};
use crate::swimmer::unit_vector;

/// Per-block sums of the fast estimator (journaled by `crate::ops` for resumed and sharded
/// estimates).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BlockTally {
    /// (long-time integrand, single-run integrand), jointly.
    pub(crate) pair: PairTally,
    /// Per-lag integrands `2 Δ₀·Δ_l / q`.
    pub(crate) lags: Vec<Tally>,
    pub(crate) excluded: u64,
}

impl BlockTally {
    /// Add `o`'s sums (the merge of blocks, in index order).
    pub fn merge(&mut self, o: &BlockTally) {
        self.pair.merge(&o.pair);
        if self.lags.len() < o.lags.len() {
            self.lags.resize(o.lags.len(), Tally::default());
        }
        for (a, b) in self.lags.iter_mut().zip(&o.lags) {
            a.merge(b);
        }
        self.excluded += o.excluded;
    }
}

impl crate::driver::Sums for BlockTally {
    fn merge(&mut self, o: &BlockTally) {
        BlockTally::merge(self, o);
    }
}

/// Runs per sampled chain for `lags` correlation lags: `M = 2m` (at least 1), so every lag
/// `l ≤ m` is seen at least `M − m ≥ m` times per chain.
pub fn chain_runs(lags: u32) -> usize {
    (2 * lags as usize).max(1)
}

/// Reusable per-block buffers for one chain.
pub(crate) struct ChainBuf {
    pub(crate) k: Vec<Vector3<f64>>,
    pub(crate) s: Vec<f64>,
    pub(crate) x: Vec<Vector3<f64>>,
    /// Displacements of the chain's runs, flat `[Δ₀x, Δ₀y, Δ₀z, Δ₁x, …]`, so that a lag-`l`
    /// correlation is one dot product of the slice with itself shifted by `3l`; then
    /// [`DOT_CHUNK`] zeros, so that every such dot product runs over whole chunks.
    pub(crate) d: Vec<f64>,
    /// Scratch for one sample's integrands ([`ChainBuf::tally`]).
    pub(crate) vals: Vec<f64>,
}

/// Partial sums of [`dot`], and the zero padding of [`ChainBuf::d`].
pub(crate) const DOT_CHUNK: usize = 16;

/// Length of a dot product over the first `n` entries of a padded [`ChainBuf::d`], rounded up
/// to whole [`DOT_CHUNK`]s: the extra terms pair an entry with the padding, so they are zero.
#[inline]
pub(crate) fn padded(n: usize) -> usize {
    n.next_multiple_of(DOT_CHUNK)
}

impl ChainBuf {
    /// Buffers for chains of `m` runs. Inlined, so that the block's loop sees their lengths
    /// (without, its indexing keeps bounds checks: 2% more instructions in a box).
    #[inline(always)]
    pub(crate) fn new(m: usize) -> ChainBuf {
        ChainBuf {
            k: vec![Vector3::zeros(); m],
            s: vec![0.0; m],
            x: vec![Vector3::zeros(); m + 1],
            d: vec![0.0; 3 * m + DOT_CHUNK],
            vals: Vec::new(),
        }
    }

    /// The chain's directions and lengths: run 0 isotropic (the stationary law of every tumble
    /// law here), then the tumble law.
    #[inline(always)]
    pub(crate) fn draw<R: Rng + ?Sized>(&mut self, model: &Model, rng: &mut R) {
        self.k[0] = unit_vector(rng);
        self.s[0] = model.run_law.sample(rng);
        for j in 1..self.k.len() {
            self.k[j] = model.tumble.tumble(&self.k[j - 1], rng);
            self.s[j] = model.run_law.sample(rng);
        }
    }

    /// Place the chain: the uniform component places vertex 0, a radial one vertex `v`;
    /// returns the placed vertex.
    #[inline(always)]
    pub(crate) fn place<R: Rng + ?Sized>(
        &mut self,
        prop: &Proposal,
        domain: &Domain,
        rng: &mut R,
    ) -> usize {
        let m = self.k.len();
        let u: f64 = rng.random();
        if u < prop.w_uniform {
            let h = domain.half();
            self.x[0] = Vector3::new(
                h * (2.0 * rng.random::<f64>() - 1.0),
                h * (2.0 * rng.random::<f64>() - 1.0),
                h * (2.0 * rng.random::<f64>() - 1.0),
            );
            0
        } else {
            let v = ((u - prop.w_uniform) / (1.0 - prop.w_uniform) * (m + 1) as f64) as usize;
            let v = v.min(m);
            self.x[v] = prop.sample_radial(rng);
            v
        }
    }

    /// Evaluate the chain outward from the placed vertex `v`: the runs after it forwards, the
    /// runs before it backwards; returns the mixture density `q` (given with the placed vertex's
    /// share, `q_w.0`) with every other vertex's radial component (weight `q_w.1`) added, in
    /// the order the vertices are reached.
    ///
    /// A run traversed backwards (from its end along `−k`) has the same folded path and the
    /// same displacement, `A_{−k} = −A_k` being linear in `k`, so the vertices before `v` come
    /// out of the evaluation itself and need no separate fold. Each vertex is computed exactly
    /// once, and `q` is evaluated at those very points. That is needed, not only faster: an
    /// antipodal run that wraps n times moves its end by ~n δ when its start moves by δ, so
    /// two evaluations of a long chain (folded back, then forwards again) drift apart to the
    /// size of the box, and the weight of one would not belong to the other (tests/drr.rs
    /// compares with plain uniform sampling).
    #[inline(always)]
    pub(crate) fn evaluate<I: Isa>(
        &mut self,
        domain: &Domain,
        v: usize,
        prop: &Proposal,
        (q, w_vertex): (f64, f64),
        eps2: f64,
        excluded: &mut u64,
    ) -> f64 {
        let q = self.half::<I>(domain, (v, true), (prop, w_vertex), (q, eps2), excluded);
        self.half::<I>(domain, (v, false), (prop, w_vertex), (q, eps2), excluded)
    }

    /// Evaluate one half of the chain outward from the placed vertex `v`: with `forward`, the
    /// runs after it from `x_v` (setting `x_{v+1..M}`), else the runs before it backwards
    /// (setting `x_{v−1}..x_0`). Records their displacements and returns
    /// `q0 + Σ w_vertex q_radial(x_j)` over the vertices reached, added in order. The two halves
    /// make [`ChainBuf::evaluate`]; an antithetic partner re-evaluates only the half it changed.
    #[inline(always)]
    pub(crate) fn half<I: Isa>(
        &mut self,
        domain: &Domain,
        (v, forward): (usize, bool),
        (prop, w_vertex): (&Proposal, f64),
        (q0, eps2): (f64, f64),
        excluded: &mut u64,
    ) -> f64 {
        let n = if forward { self.k.len() - v } else { v };
        let mut q = q0;
        for i in 0..n {
            let j = if forward { v + i } else { v - 1 - i };
            q += self.step::<I>(domain, j, forward, (prop, w_vertex), eps2, excluded);
        }
        q
    }

    /// Run `j` of the chain, forwards from `x_j` (setting `x_{j+1}`) or backwards from
    /// `x_{j+1}` along `−k_j` (setting `x_j`); records its displacement and returns the radial
    /// density of the vertex it reached, times `w_vertex`.
    #[inline(always)]
    fn step<I: Isa>(
        &mut self,
        domain: &Domain,
        j: usize,
        forward: bool,
        (prop, w_vertex): (&Proposal, f64),
        eps2: f64,
        excluded: &mut u64,
    ) -> f64 {
        let (from, to, k) = if forward {
            (j, j + 1, self.k[j])
        } else {
            (j + 1, j, -self.k[j])
        };
        let e = run_effect_on::<I>(domain, &self.x[from], &k, self.s[j]);
        self.x[to] = e.end;
        record(&mut self.d, excluded, j, &e, eps2);
        w_vertex * prop.radial_density(e.end.norm_squared())
    }

    /// The sample's integrands with importance weight `w`: `out[0]` the single-run one,
    /// `out[l]` the lag-`l` one (`2 C_l w`), `l = 1..=lags`, as [`ChainBuf::tally`] computes them.
    #[inline(always)]
    pub(crate) fn integrands(&self, lags: u32, w: f64, out: &mut [f64]) {
        let m = self.k.len();
        let n0 = padded(3 * m);
        let c0 = dot(&self.d[..n0], &self.d[..n0]) / m as f64;
        out[0] = finite_or_zero(c0 * w);
        for (l, o) in out.iter_mut().enumerate().take(lags as usize + 1).skip(1) {
            // Terms past run `m − 1 − l` on the left pair with the padding on the right.
            let n3 = padded(3 * (m - l));
            let cl = dot(&self.d[..n3], &self.d[3 * l..3 * l + n3]) / (m - l) as f64;
            *o = finite_or_zero(2.0 * cl * w);
        }
    }

    /// The sample's integrands with importance weight `w` ([`ChainBuf::integrands`]), into the
    /// block's tallies ([`push_integrands`]).
    #[inline(always)]
    pub(crate) fn tally(&mut self, lags: u32, w: f64, t: &mut BlockTally) {
        let mut vals = std::mem::take(&mut self.vals);
        vals.resize(lags as usize + 1, 0.0);
        self.integrands(lags, w, &mut vals);
        push_integrands(&vals, t);
        self.vals = vals;
    }
}

/// Push one sample's integrands `vals` ([`ChainBuf::integrands`]) into the block's tallies.
#[inline(always)]
pub(crate) fn push_integrands(vals: &[f64], t: &mut BlockTally) {
    let mut long = vals[0];
    for (l, &c) in vals.iter().enumerate().skip(1) {
        t.lags[l - 1].push(c);
        long += c;
    }
    t.pair.push(long, vals[0]);
}

/// Store run `j`'s displacement in the flat buffer `d`, zeroed (and counted in `excluded`)
/// when the run's folded path passes within `√eps2` of the tracer.
#[inline(always)]
fn record(d: &mut [f64], excluded: &mut u64, j: usize, e: &RunEffect, eps2: f64) {
    let delta = if e.min_dist_sq < eps2 {
        *excluded += 1;
        Vector3::zeros()
    } else {
        e.delta
    };
    d[3 * j..3 * j + 3].copy_from_slice(delta.as_slice());
}

/// `Σ x_i y_i` with [`DOT_CHUNK`] partial sums: independent accumulators, so the loop is not
/// bound by the latency of one chain of additions (the lag correlations are a noticeable part
/// of the estimator's time with 16 lags). Callers pass whole chunks ([`padded`]).
#[inline]
pub(crate) fn dot(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let (x, y) = (&x[..n], &y[..n]);
    let mut acc = [0.0; DOT_CHUNK];
    let (xc, yc) = (x.chunks_exact(DOT_CHUNK), y.chunks_exact(DOT_CHUNK));
    let (xr, yr) = (xc.remainder(), yc.remainder());
    for (a, b) in xc.zip(yc) {
        for i in 0..DOT_CHUNK {
            acc[i] += a[i] * b[i];
        }
    }
    let mut tail = 0.0;
    for (a, b) in xr.iter().zip(yr) {
        tail += a * b;
    }
    // Pairwise, so the reduction is a few vector additions.
    let mut w = DOT_CHUNK;
    while w > 1 {
        w /= 2;
        for i in 0..w {
            acc[i] += acc[i + w];
        }
    }
    acc[0] + tail
}
