//! The sampler of the displacement-distribution prediction (`super::pdf`, whose module docs
//! describe the estimator): one swimmer's path from the run and tumble laws, the tracer placed
//! relative to it by a mixture of radial laws, and the sums of a block of samples on a grid
//! of `q`.

use nalgebra::Vector3;
use rand::{Rng, RngExt};

use super::pdf::PdfPredictConfig;
use super::pdf_near::{NearCounts, NearOutcome, NearSampler, RunGeom, CLASSES};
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
    /// With the near field: `Σ w 1(|Δx| > x_i)` of each threshold `x_i` and contribution
    /// class `c` (far field, close passes, rides), at `i·CLASSES + c`.
    #[serde(default)]
    pub(super) rates: Vec<Tally>,
    /// With the near field: its counters.
    #[serde(default)]
    pub(super) near: NearCounts,
}

impl BlockSums {
    pub(super) fn new(nq: usize) -> BlockSums {
        BlockSums {
            f: vec![Tally::default(); nq],
            ..Default::default()
        }
    }

    /// Sums for `nq` grid points and, with the near field, the rates of `nx` thresholds.
    pub(super) fn with_rates(nq: usize, nx: usize, near: bool) -> BlockSums {
        BlockSums {
            f: vec![Tally::default(); nq],
            rates: if near {
                vec![Tally::default(); nx * CLASSES]
            } else {
                Vec::new()
            },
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
        if self.rates.len() < o.rates.len() {
            self.rates.resize(o.rates.len(), Tally::default());
        }
        for (a, b) in self.rates.iter_mut().zip(&o.rates) {
            a.merge(b);
        }
        self.near.merge(&o.near);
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
    /// The near field, when on (`super::pdf_near`).
    near: Option<NearSampler>,
}

impl<'a> Sampler<'a> {
    pub(super) fn new(cfg: &'a PdfPredictConfig, t: f64) -> Sampler<'a> {
        let v = cfg.model.swimmer.speed;
        let len_t = v * t;
        let rho_max = cfg.model.domain.side().map_or(f64::INFINITY, |l| 0.5 * l);
        let ra = cfg.model.run_law.mean().min(len_t).min(rho_max);
        let vertex_laws = [ra, ra / 30.0, ra / 1000.0].map(|s| Radial::new(s, rho_max));
        let near = cfg
            .params
            .near
            .as_ref()
            .map(|n| NearSampler::new(&cfg.model.swimmer, cfg.model.domain, n));
        // The capture component takes `w_c`; the far-field components share the rest as before.
        let rest = 1.0 - near.as_ref().map_or(0.0, |n| n.w_cap);
        let w_uniform = if rho_max.is_finite() { 0.1 } else { 0.0 };
        let w_wide = 0.2 * (1.0 - w_uniform);
        let (w_uniform, w_wide) = (w_uniform * rest, w_wide * rest);
        Sampler {
            cfg,
            len_t,
            len_horizon: v * cfg.params.horizon,
            vertex_laws,
            rho_max,
            w_uniform,
            w_vertex: (rest - w_uniform - w_wide) / 3.0,
            w_wide,
            kv: cfg.model.swimmer.kappa_over_v(),
            near,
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

    /// The start of the path from the far-field components, `c ∈ [0, 1 − w_c)` choosing one
    /// (their weights sum to `1 − w_c`):
    /// uniform in the cube, the wide radial law around the start, or a radial law around a
    /// vertex `u[v]` chosen uniformly.
    #[inline]
    fn place_far<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        c: f64,
        u: &[Vector3<f64>],
        wide: &Radial,
    ) -> Vector3<f64> {
        let domain = &self.cfg.model.domain;
        let m = u.len() - 1;
        if c < self.w_uniform {
            let h = domain.half();
            Vector3::new(
                h * (2.0 * rng.random::<f64>() - 1.0),
                h * (2.0 * rng.random::<f64>() - 1.0),
                h * (2.0 * rng.random::<f64>() - 1.0),
            )
        } else if c < self.w_uniform + self.w_wide {
            wide.sample(rng)
        } else {
            let law = ((c - self.w_uniform - self.w_wide) / self.w_vertex) as usize;
            let law = &self.vertex_laws[law.min(2)];
            let v = (rng.random::<f64>() * (m + 1) as f64) as usize;
            let v = v.min(m);
            domain.fold_point(&(law.sample(rng) - u[v]))
        }
    }

    /// The far-field components' density (weights included, per unit volume) at the sample
    /// whose start is `start` and vertices (in the cube) `p`.
    #[inline]
    fn far_density(&self, start: &Vector3<f64>, p: &[Vector3<f64>], wide: &Radial) -> f64 {
        let m = p.len() - 1;
        let wv = self.w_vertex / (m + 1) as f64;
        let mut dens = self.w_uniform * self.cfg.model.domain.volume().map_or(0.0, |v| 1.0 / v)
            + self.w_wide * wide.density(start.norm_squared());
        for x in p {
            let r2 = x.norm_squared();
            for law in &self.vertex_laws {
                dens += wv * law.density(r2);
            }
        }
        dens
    }

    /// One block: `n` samples from stream `index`, evaluated on grid `q` (and, with the near
    /// field, the rates at the thresholds `xs`).
    pub(super) fn block(&self, q: &[f64], xs: &[f64], index: u64, n: u64) -> BlockSums {
        let cfg = self.cfg;
        let mut rng = stream(cfg.exec.seed, Purpose::PdfPredictBlock, index);
        let domain = &cfg.model.domain;
        let eps2 = cfg.model.exclusion * cfg.model.exclusion;
        let mut out = BlockSums::with_rates(q.len(), xs.len(), self.near.is_some());
        let (mut runs, mut u, mut p) = (Vec::new(), Vec::new(), Vec::new());
        let mut nb = NearBuf::default();
        for _ in 0..n {
            self.draw_path(&mut rng, &mut runs, &mut u);
            let m = runs.len();
            let extent = u.iter().map(|x| x.norm()).fold(0.0, f64::max);
            let wide = Radial::new(extent.max(self.vertex_laws[0].scale), self.rho_max);
            // Place the start.
            let c: f64 = rng.random();
            let start = match &self.near {
                Some(nf) if c < nf.w_cap => {
                    nb.geometry(&runs);
                    let g = nb.geom(&u);
                    match nf.place(&g, c / nf.w_cap, &mut rng, &mut out.near) {
                        Some(x) => x,
                        None => {
                            // No start in the cube: a zero sample.
                            out.runs += m as u64;
                            out.push_zero();
                            continue;
                        }
                    }
                }
                // `c − w_c` is uniform on `[0, 1 − w_c)`, which the far-field components'
                // (scaled) weights divide.
                Some(nf) => self.place_far(&mut rng, c - nf.w_cap, &u, &wide),
                None => self.place_far(&mut rng, c, &u, &wide),
            };
            if self
                .near
                .as_ref()
                .is_some_and(|nf| nf.excluded_start(&start))
            {
                // The tracer would start inside the swimmer's body: no such path.
                out.runs += m as u64;
                out.push_zero();
                continue;
            }
            // Evaluate the runs forward; the vertices (in the cube) are the ends.
            p.clear();
            p.push(start);
            let (dx, class) = match &self.near {
                None => {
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
                    (dx * self.kv, 0)
                }
                Some(nf) => {
                    let oc = self.evaluate_near(nf, &runs, &mut p, &mut nb);
                    out.near.near_runs += oc.1.near_runs;
                    out.near.rides += oc.1.rides;
                    out.near.steps += oc.1.steps;
                    (oc.0, oc.1.class())
                }
            };
            out.runs += m as u64;
            let mut dens = self.far_density(&start, &p, &wide);
            if let Some(nf) = &self.near {
                nb.geometry(&runs);
                dens += nf.density(&nb.geom(&u), &p, &nb.cache, &mut out.near);
            }
            let w = if dens.is_finite() && dens > 0.0 {
                1.0 / dens
            } else {
                0.0
            };
            out.push(q, xs, w, dx, class);
        }
        out
    }

    /// The path's runs from the start `p[0]` with the near field (`super::pdf_near`): the
    /// vertices into `p`, the estimator's reusable integrations into `nb.cache`; returns the
    /// displacement `Δx` (length) and what the near runs did.
    fn evaluate_near(
        &self,
        nf: &NearSampler,
        runs: &[PathRun],
        p: &mut Vec<Vector3<f64>>,
        nb: &mut NearBuf,
    ) -> (f64, NearOutcome) {
        let domain = &self.cfg.model.domain;
        let mut oc = NearOutcome::default();
        // The tracer's displacement by the near runs so far (length): the later runs meet it
        // there. Far-field runs leave it where it is (the fixed tracer of the far field).
        let mut y = Vector3::<f64>::zeros();
        let (mut dx_far, mut dx_near) = (0.0, 0.0);
        nb.cache.clear();
        for r in runs {
            let x = p[p.len() - 1];
            let e = run_effect(domain, &x, &r.k, r.len);
            let at_rest = y == Vector3::zeros();
            let xt = if at_rest {
                x
            } else {
                domain.fold_point(&(x - y))
            };
            let min2 = if r.exam > r.len || !at_rest {
                domain.run_min_dist_sq(&xt, &r.k, r.exam)
            } else {
                e.min_dist_sq
            };
            if min2 < nf.r2() {
                let (d, reusable) = nf.near_run(&xt, &r.k, r.len, &mut oc, &mut nb.pieces);
                nb.cache.push((at_rest && reusable).then_some((xt, d)));
                dx_near += d.x;
                y += d;
            } else {
                nb.cache.push(None);
                let d = if at_rest {
                    e.delta
                } else {
                    run_effect(domain, &xt, &r.k, r.len).delta
                };
                dx_far += d.x;
            }
            p.push(e.end);
        }
        (dx_far * self.kv + dx_near, oc)
    }
}

/// Scratch of the near field's samples.
#[derive(Default)]
struct NearBuf {
    k: Vec<Vector3<f64>>,
    s: Vec<f64>,
    cache: Vec<Option<(Vector3<f64>, Vector3<f64>)>>,
    pieces: Vec<crate::domain::Piece>,
}

impl NearBuf {
    /// The runs' directions and lengths, for [`RunGeom`].
    fn geometry(&mut self, runs: &[PathRun]) {
        self.k.clear();
        self.s.clear();
        for r in runs {
            self.k.push(r.k);
            self.s.push(r.len);
        }
    }

    fn geom<'a>(&'a self, u: &'a [Vector3<f64>]) -> RunGeom<'a> {
        RunGeom {
            k: &self.k,
            s: &self.s,
            u,
        }
    }
}

impl BlockSums {
    /// One sample of weight `w` and displacement `dx` (length) of contribution class `class`.
    #[inline]
    fn push(&mut self, q: &[f64], xs: &[f64], w: f64, dx: f64, class: usize) {
        let wdx = finite_or_zero(w * dx * dx);
        self.var.push(wdx);
        for (t, &qj) in self.f.iter_mut().zip(q) {
            // cos(qΔ) − 1 = −2 sin²(qΔ/2), without cancellation at small qΔ.
            let s = (0.5 * qj * dx).sin();
            t.push(finite_or_zero(-2.0 * s * s * w));
        }
        if !self.rates.is_empty() {
            let w = finite_or_zero(w);
            for (i, &x) in xs.iter().enumerate() {
                let hit = dx.abs() > x;
                for c in 0..CLASSES {
                    let v = if hit && c == class { w } else { 0.0 };
                    self.rates[i * CLASSES + c].push(v);
                }
            }
        }
    }

    /// A zero sample (a capture draw with no start in the cube).
    fn push_zero(&mut self) {
        self.var.push(0.0);
        for t in &mut self.f {
            t.push(0.0);
        }
        for t in &mut self.rates {
            t.push(0.0);
        }
    }
}
