//! The far field under time stepping: every tracer moves with the stresslet velocity of every
//! swimmer, `κ (1 − 3(k·p)²/p²) p/|p|³` ([`stresslet_velocity_lane`], the velocity whose time
//! integral is the event engine's closed form), at its current position.
//!
//! # Which pairs feel it
//! Each (swimmer, tracer) pair is classified once per run, at the run's start, exactly as the
//! event engine classifies it ([`Proximity`]: the run's folded path, from the tracer's position
//! at the run's start over the run's examined length, passes within `ε` of the tracer or not).
//! A pair within `ε` feels nothing for the whole run (the run is excluded for it, as in the
//! event engine); the list is handed on ([`crate::world::HandOff`]), and an effect that
//! resolves `ε` (the near field) takes those pairs. A tracer that moves during a run keeps its
//! pair's class.
//!
//! # The cut-off
//! A pair contributes nothing while the tracer is within the cut-off of the swimmer, which
//! keeps the field finite at moving tracers: `ε`, or the body radius `a` when the flow has the
//! bodies in it ([`crate::world::Plan::has_bodies`]), where the pairs within `ε` are another
//! effect's and a far pair may come as close as the body.
//!
//! # Cost
//! One stage costs `N·T` lanes, branch-free over the tracers of one swimmer, compiled for the
//! CPU's vector path (the same bits on every path: no fused operations, IEEE square root and
//! division).

use nalgebra::Vector3;

use crate::domain::{Cube, Domain};
use crate::effects::proximity::Proximity;
use crate::kernel::far_field::stresslet_velocity_lane;
use crate::simd::{dispatch, Isa, Kernel, SimdPath};
use crate::world::frames::PairsOf;
use crate::world::{Candidates, Motion, Plan, Population, Soa, Stage, StepEffect};

/// The far field under time stepping, in one realization.
pub struct FarFieldStep {
    /// `κ = β V a²` (length³/time).
    kappa: f64,
    /// The cut-off radius² (length², see the module docs).
    cut2: f64,
    /// `ε` (length) and `ε²`; 0 means nothing is excluded and no pair is classified.
    exclusion: f64,
    excl2: f64,
    /// Whether the exclusions are counted: they are not when another effect resolves `ε`
    /// (those pairs are its, not excluded).
    count_excluded: bool,
    /// Stresslet weight of pair `j·T + i`: 1, or 0 when the pair is excluded.
    weight: Vec<f64>,
    prox: Proximity,
    cube: Cube,
    tracers: usize,
    path: SimdPath,
    /// Stresslet lanes evaluated.
    lanes: u64,
    /// (run, tracer) pairs excluded (see `count_excluded`).
    excluded: u64,
}

impl FarFieldStep {
    /// The far field with settings `cfg` of `plan`, where it is effect `index`.
    pub fn new(cfg: crate::scene::FarField, plan: &Plan, index: usize) -> FarFieldStep {
        let (n, nt) = (plan.swimmers, plan.tracers);
        let radius = plan.swimmer.radius;
        let cut = if plan.has_bodies() {
            radius
        } else {
            cfg.exclusion
        };
        FarFieldStep {
            kappa: plan.kappa_over_v * plan.speed,
            cut2: cut * cut,
            exclusion: cfg.exclusion,
            excl2: cfg.exclusion * cfg.exclusion,
            count_excluded: !plan.resolved_by_other(index, cfg.exclusion),
            weight: vec![1.0; n * nt],
            prox: Proximity::new(Domain::periodic(plan.side), plan.side, nt, plan.simd),
            cube: Cube::new(plan.side),
            tracers: nt,
            path: plan.simd,
            lanes: 0,
            excluded: 0,
        }
    }
}

impl StepEffect for FarFieldStep {
    fn motion(&self) -> Motion {
        Motion::Velocity
    }

    fn run_start(&mut self, j: usize, pop: &Population, rel: PairsOf, _handed: Option<Candidates>) {
        let nt = self.tracers;
        let w = &mut self.weight[j * nt..(j + 1) * nt];
        w.fill(1.0);
        if self.excl2 > 0.0 {
            let list = self.prox.within(rel, &pop.k[j], pop.exam[j], self.excl2);
            for &i in list {
                w[i as usize] = 0.0;
            }
            if self.count_excluded {
                self.excluded += list.len() as u64;
            }
        }
    }

    fn candidates(&self) -> Option<Candidates<'_>> {
        (self.excl2 > 0.0).then(|| Candidates {
            radius: self.exclusion,
            tracers: self.prox.last(),
        })
    }

    fn velocity(&mut self, _t: f64, stage: Option<&Stage>, pos: &Soa, out: &mut Soa) {
        let Some(stage) = stage else { return };
        self.lanes += (stage.at.len() * self.tracers) as u64;
        far_pass(self, stage.population, stage.at, pos, out);
    }

    fn velocity_of(
        &mut self,
        j: usize,
        x: &Vector3<f64>,
        k: &Vector3<f64>,
        pos: &Soa,
        scale: f64,
        out: &mut Soa,
    ) {
        let nt = self.tracers;
        self.lanes += nt as u64;
        let w = &self.weight[j * nt..(j + 1) * nt];
        let [fx, fy, fz] = out;
        pass_one(
            self.cube,
            self.cut2,
            self.kappa * scale,
            x,
            (k.x, k.y, k.z),
            [&pos[0], &pos[1], &pos[2]],
            w,
            [&mut fx[..], &mut fy[..], &mut fz[..]],
        );
    }

    fn counters(&self) -> Vec<(&'static str, u64)> {
        vec![
            (super::COUNTERS[0], self.lanes),
            (super::COUNTERS[1], self.excluded),
        ]
    }
}

/// The stresslet lanes of every swimmer (at `xs`, along `pop.k`) on every tracer at `pos`,
/// compiled for the vector path.
fn far_pass(ff: &FarFieldStep, pop: &Population, xs: &[Vector3<f64>], pos: &Soa, out: &mut Soa) {
    struct Op<'a> {
        ff: &'a FarFieldStep,
        pop: &'a Population,
        xs: &'a [Vector3<f64>],
        pos: &'a Soa,
        out: &'a mut Soa,
    }
    impl Kernel for Op<'_> {
        type Out = ();
        #[inline(always)]
        fn run<I: Isa>(self) {
            let nt = self.ff.tracers;
            let (c, cut2, kappa) = (self.ff.cube, self.ff.cut2, self.ff.kappa);
            let [px, py, pz] = self.pos;
            let (px, py, pz) = (&px[..nt], &py[..nt], &pz[..nt]);
            let [vx, vy, vz] = self.out;
            let (vx, vy, vz) = (&mut vx[..nt], &mut vy[..nt], &mut vz[..nt]);
            for (j, x) in self.xs.iter().enumerate() {
                let k = self.pop.k[j];
                let w = &self.ff.weight[j * nt..(j + 1) * nt];
                pass_one(
                    c,
                    cut2,
                    kappa,
                    x,
                    (k.x, k.y, k.z),
                    [px, py, pz],
                    w,
                    [vx, vy, vz],
                );
            }
        }
    }
    dispatch(
        ff.path,
        Op {
            ff,
            pop,
            xs,
            pos,
            out,
        },
    );
}

/// One swimmer at `x` along `k` on every tracer at `p`: `v += w κ stresslet` (module docs).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pass_one(
    c: Cube,
    cut2: f64,
    kappa: f64,
    x: &Vector3<f64>,
    k: (f64, f64, f64),
    p: [&[f64]; 3],
    w: &[f64],
    v: [&mut [f64]; 3],
) {
    let n = w.len();
    let [tx, ty, tz] = p;
    let (tx, ty, tz) = (&tx[..n], &ty[..n], &tz[..n]);
    let [vx, vy, vz] = v;
    let (vx, vy, vz) = (&mut vx[..n], &mut vy[..n], &mut vz[..n]);
    for i in 0..n {
        let dx = c.near_sel(x.x - tx[i]);
        let dy = c.near_sel(x.y - ty[i]);
        let dz = c.near_sel(x.z - tz[i]);
        let (fx, fy, fz) = stresslet_velocity_lane(dx, dy, dz, k, cut2);
        let s = w[i] * kappa;
        vx[i] += s * fx;
        vy[i] += s * fy;
        vz[i] += s * fz;
    }
}

/// The stresslet pair loop on its own, for benches: one stage of `swimmers` (lab positions
/// `xs`, directions `ks`) on the tracers at `pos`, velocities per unit `κ` added to `out`.
/// Returns the lanes evaluated (`xs.len() × T`). Every pair has weight 1 and cut-off `cut`.
pub fn stresslet_stage(
    side: f64,
    cut: f64,
    xs: &[Vector3<f64>],
    ks: &[Vector3<f64>],
    pos: &Soa,
    out: &mut Soa,
) -> u64 {
    struct Op<'a> {
        c: Cube,
        cut2: f64,
        xs: &'a [Vector3<f64>],
        ks: &'a [Vector3<f64>],
        pos: &'a Soa,
        w: Vec<f64>,
        out: &'a mut Soa,
    }
    impl Kernel for Op<'_> {
        type Out = ();
        #[inline(always)]
        fn run<I: Isa>(self) {
            let [px, py, pz] = self.pos;
            let [vx, vy, vz] = self.out;
            for (x, k) in self.xs.iter().zip(self.ks) {
                pass_one(
                    self.c,
                    self.cut2,
                    1.0,
                    x,
                    (k.x, k.y, k.z),
                    [px, py, pz],
                    &self.w,
                    [&mut vx[..], &mut vy[..], &mut vz[..]],
                );
            }
        }
    }
    let nt = pos[0].len();
    dispatch(
        SimdPath::detect(),
        Op {
            c: Cube::new(side),
            cut2: cut * cut,
            xs,
            ks,
            pos,
            w: vec![1.0; nt],
            out,
        },
    );
    (xs.len() * nt) as u64
}
