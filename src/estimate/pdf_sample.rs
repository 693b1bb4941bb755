//! The sampler of the displacement-distribution prediction (`super::pdf`, whose module docs
//! describe the estimator): one swimmer's path from the run and tumble laws, the tracer placed
//! relative to it by a mixture of radial laws, and the sums of a block of samples on a grid
//! of `q`.

use nalgebra::Vector3;
use rand::{Rng, RngExt};

use super::pdf::PdfPredictConfig;
use super::proposal::{finite_or_zero, Radial};
use crate::driver;
use crate::rng::{stream, Purpose};
use crate::run::run_effect;
use crate::stats::Tally;
use crate::swimmer::unit_vector;

/// One sampled run of the path: direction, length up to `t`, length examined for `ε`.
#[derive(Debug, Clone, Copy)]
struct PathRun {
    k: Vector3<f64>,
    len: f64,
    exam: f64,
}

/// Sums of blocks at one time (a unit's: one jackknife group).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BlockSums {
    /// `Σ w (cos(qΔx) − 1)` and its square, per grid point.
    pub(super) f: Vec<Tally>,
    /// `Σ w Δx²`.
    pub(super) var: Tally,
    pub(super) runs: u64,
    pub(super) excluded: u64,
}

impl BlockSums {
    pub(super) fn new(nq: usize) -> BlockSums {
        BlockSums {
            f: vec![Tally::default(); nq],
            ..Default::default()
        }
    }
}

impl driver::Sums for BlockSums {
    fn merge(&mut self, o: &BlockSums) {
        for (a, b) in self.f.iter_mut().zip(&o.f) {
            a.merge(b);
        }
        self.var.merge(&o.var);
        self.runs += o.runs;
        self.excluded += o.excluded;
    }
}

/// The sampler of one time (shared by its blocks).
pub(super) struct Sampler<'a> {
    cfg: &'a PdfPredictConfig,
    /// Path length to `t` and to the horizon (length).
    len_t: f64,
    len_horizon: f64,
    vertex_laws: [Radial; 3],
    rho_max: f64,
    w_uniform: f64,
    w_vertex: f64,
    w_wide: f64,
    kv: f64,
}

impl<'a> Sampler<'a> {
    pub(super) fn new(cfg: &'a PdfPredictConfig, t: f64) -> Sampler<'a> {
        let v = cfg.model.swimmer.speed;
        let len_t = v * t;
        let rho_max = cfg.model.domain.side().map_or(f64::INFINITY, |l| 0.5 * l);
        let ra = cfg.model.run_law.mean().min(len_t).min(rho_max);
        let vertex_laws = [ra, ra / 30.0, ra / 1000.0].map(|s| Radial::new(s, rho_max));
        let w_uniform = if rho_max.is_finite() { 0.1 } else { 0.0 };
        let w_wide = 0.2 * (1.0 - w_uniform);
        Sampler {
            cfg,
            len_t,
            len_horizon: v * cfg.params.horizon,
            vertex_laws,
            rho_max,
            w_uniform,
            w_vertex: (1.0 - w_uniform - w_wide) / 3.0,
            w_wide,
            kv: cfg.model.swimmer.kappa_over_v(),
        }
    }

    /// Draw the path's runs (lengths, not positions) into `runs`, and its unfolded vertices
    /// relative to the start into `u`.
    fn draw_path<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        runs: &mut Vec<PathRun>,
        u: &mut Vec<Vector3<f64>>,
    ) {
        runs.clear();
        u.clear();
        u.push(Vector3::zeros());
        let mut k = unit_vector(rng);
        let model = &self.cfg.model;
        let mut s = model.run_law.sample_residual(rng);
        let mut done = 0.0;
        loop {
            let left = self.len_t - done;
            if s >= left {
                let exam = s.min(self.len_horizon - done).max(left);
                runs.push(PathRun { k, len: left, exam });
                u.push(u[u.len() - 1] + k * left);
                return;
            }
            runs.push(PathRun { k, len: s, exam: s });
            u.push(u[u.len() - 1] + k * s);
            done += s;
            k = model.tumble.tumble(&k, rng);
            s = model.run_law.sample(rng);
        }
    }

    /// One block: `n` samples from stream `index`, evaluated on grid `q`.
    pub(super) fn block(&self, q: &[f64], index: u64, n: u64) -> BlockSums {
        let cfg = self.cfg;
        let mut rng = stream(cfg.exec.seed, Purpose::PdfPredictBlock, index);
        let domain = &cfg.model.domain;
        let eps2 = cfg.model.exclusion * cfg.model.exclusion;
        let mut out = BlockSums::new(q.len());
        let (mut runs, mut u, mut p) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..n {
            self.draw_path(&mut rng, &mut runs, &mut u);
            let m = runs.len();
            let extent = u.iter().map(|x| x.norm()).fold(0.0, f64::max);
            let wide = Radial::new(extent.max(self.vertex_laws[0].scale), self.rho_max);
            // Place the start.
            let c: f64 = rng.random();
            let start = if c < self.w_uniform {
                let h = domain.half();
                Vector3::new(
                    h * (2.0 * rng.random::<f64>() - 1.0),
                    h * (2.0 * rng.random::<f64>() - 1.0),
                    h * (2.0 * rng.random::<f64>() - 1.0),
                )
            } else if c < self.w_uniform + self.w_wide {
                wide.sample(&mut rng)
            } else {
                let law = ((c - self.w_uniform - self.w_wide) / self.w_vertex) as usize;
                let law = &self.vertex_laws[law.min(2)];
                let v = (rng.random::<f64>() * (m + 1) as f64) as usize;
                let v = v.min(m);
                domain.fold_point(&(law.sample(&mut rng) - u[v]))
            };
            // Evaluate the runs forward; the vertices (in the cube) are the ends.
            p.clear();
            p.push(start);
            let mut dx = 0.0;
            for r in &runs {
                let x = p[p.len() - 1];
                let e = run_effect(domain, &x, &r.k, r.len);
                let min2 = if r.exam > r.len {
                    run_effect(domain, &x, &r.k, r.exam).min_dist_sq
                } else {
                    e.min_dist_sq
                };
                if min2 < eps2 {
                    out.excluded += 1;
                } else {
                    dx += e.delta.x;
                }
                p.push(e.end);
            }
            out.runs += m as u64;
            let dx = dx * self.kv;
            let wv = self.w_vertex / (m + 1) as f64;
            let mut dens = self.w_uniform * domain.volume().map_or(0.0, |v| 1.0 / v)
                + self.w_wide * wide.density(start.norm_squared());
            for x in &p {
                let r2 = x.norm_squared();
                for law in &self.vertex_laws {
                    dens += wv * law.density(r2);
                }
            }
            let w = if dens.is_finite() && dens > 0.0 {
                1.0 / dens
            } else {
                0.0
            };
            let wdx = finite_or_zero(w * dx * dx);
            out.var.push(wdx);
            for (t, &qj) in out.f.iter_mut().zip(q) {
                // cos(qΔ) − 1 = −2 sin²(qΔ/2), without cancellation at small qΔ.
                let s = (0.5 * qj * dx).sin();
                t.push(finite_or_zero(-2.0 * s * s * w));
            }
        }
        out
    }
}
