//! The capture geometry (`stir::kernel::near_field::capture`) against independent paths: the
//! closed region's volume by quadrature of the set where the stream function is positive
//! (edges by bisection), the shell's by quadrature of its membership test, uniform draws
//! against the quadrature's moments, the time-reversed inverse run against the forward one,
//! the exact pruning of `Reach`, and the mirror symmetry `β → −β`. Sizes, seeds and
//! tolerances (each justified): `tests/data/capture.toml`.

use std::f64::consts::PI;

use nalgebra::Vector3;
use rand::RngExt;
use serde::Deserialize;
use stir::kernel::near_field::{
    end_for_start, start_for_end, stream_function, swimmer_frame_velocity, ClosedRegion, Reach,
    SeparatrixShell,
};
use stir::kernel::quadrature::{integrate, QuadOptions};
use stir::kernel::squirmer::Squirmer;
use stir::rng::{stream, Purpose, Stream};
use stir::swimmer::{orthonormal_pair, unit_vector, SwimmerParams};

#[derive(Deserialize)]
struct Reference {
    volume: Volume,
    draws: Draws,
    inverse: Inverse,
    reach: ReachRef,
}

#[derive(Deserialize)]
struct Volume {
    betas: Vec<f64>,
    rel_tol: f64,
    shell_widths: Vec<f64>,
    quoted_betas: Vec<f64>,
    quoted_volumes: Vec<f64>,
    quoted_tol: Vec<f64>,
}

#[derive(Deserialize)]
struct Draws {
    seed: u64,
    samples: usize,
    betas: Vec<f64>,
    shell_width: f64,
    sigmas: f64,
}

#[derive(Deserialize)]
struct Inverse {
    seed: u64,
    samples: usize,
    betas: Vec<f64>,
    lengths: Vec<f64>,
    tol: f64,
    factor: f64,
}

#[derive(Deserialize)]
struct ReachRef {
    seed: u64,
    samples: usize,
    betas: Vec<f64>,
    #[serde(rename = "box")]
    box_half: f64,
    length_max: f64,
    tol: f64,
    min_pruned: f64,
}

fn reference() -> Reference {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/capture.toml");
    let text = std::fs::read_to_string(path).expect("tests/data/capture.toml");
    toml::from_str(&text).expect("valid capture reference file")
}

fn sq(beta: f64) -> Squirmer {
    Squirmer::new(&SwimmerParams {
        radius: 1.0,
        speed: 1.0,
        beta,
    })
}

fn rng(seed: u64, index: u64) -> Stream {
    stream(seed, Purpose::SelfCheck, index)
}

fn quad(f: impl FnMut(f64) -> f64, a: f64, b: f64) -> f64 {
    let q = integrate(
        f,
        a,
        b,
        &QuadOptions {
            abs_tol: 1e-13,
            rel_tol: 1e-12,
            ..QuadOptions::default()
        },
    );
    assert!(q.converged, "quadrature on [{a}, {b}] did not converge");
    q.value
}

/// Bisection of a sign change of `f` on `[lo, hi]` (`f(lo)` and `f(hi)` of opposite truth).
fn bisect(f: impl Fn(f64) -> bool, mut lo: f64, mut hi: f64) -> f64 {
    let at_lo = f(lo);
    assert_ne!(at_lo, f(hi), "no change on [{lo}, {hi}]");
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) == at_lo {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The region's side (`+1` in front for pushers) and its stagnation point, found by bisection
/// of the swimmer-frame axial velocity on the axis.
fn side_and_stagnation(s: &Squirmer) -> (f64, f64) {
    let side = if s.b2 < 0.0 { 1.0 } else { -1.0 };
    let w = |x: f64| swimmer_frame_velocity(s, 0.0, side * x)[1] * side > 0.0;
    (side, bisect(w, 1.0 + 1e-12, 50.0))
}

/// `c*(x)`: the polar cosine (towards the region's side) above which `ψ > 0` at radius `x`.
fn region_edge(s: &Squirmer, side: f64, x: f64) -> f64 {
    let inside = |c: f64| {
        let rho = x * (1.0 - c * c).max(0.0).sqrt();
        stream_function(s, rho, side * x * c) > 0.0
    };
    bisect(inside, 0.0, 1.0 - 1e-13)
}

#[test]
fn closed_region_volume_matches_quadrature_of_the_stream_function() {
    let cfg = reference().volume;
    for &beta in &cfg.betas {
        let s = sq(beta);
        let region = ClosedRegion::new(&s).expect("a closed region for |β| > 3/4");
        let (side, x_s) = side_and_stagnation(&s);
        let v = 2.0 * PI * quad(|x| x * x * (1.0 - region_edge(&s, side, x)), 1.0, x_s);
        let rel = (region.volume() - v).abs() / v;
        println!(
            "β {beta}: V_c = {:.12} (quadrature {v:.12}, rel. diff {rel:.1e}), x_s {x_s:.9}",
            region.volume()
        );
        assert!(rel <= cfg.rel_tol, "β {beta}: {} vs {v}", region.volume());
        assert!((region.outer_radius() - x_s).abs() <= 1e-12 * x_s);
    }
    for ((b, v), tol) in cfg
        .quoted_betas
        .iter()
        .zip(&cfg.quoted_volumes)
        .zip(&cfg.quoted_tol)
    {
        let got = ClosedRegion::new(&sq(*b)).unwrap().volume();
        assert!(
            (got - v).abs() <= *tol,
            "β {b}: V_c {got} vs the quoted {v}"
        );
    }
    for beta in [0.0, 0.5, 0.75, -0.75] {
        assert!(ClosedRegion::new(&sq(beta)).is_none(), "β {beta}");
    }
}

/// The intervals of `σc` at radius `x` where `contains` holds: edges by bisection after a scan.
fn shell_band_at(shell: &SeparatrixShell, side: f64, x: f64) -> Vec<(f64, f64)> {
    let k = Vector3::z();
    let at = |c: f64| {
        let s = (1.0 - c * c).max(0.0).sqrt();
        shell.contains(&Vector3::new(x * s, 0.0, side * x * c), &k)
    };
    let n = 4000;
    let grid = |i: usize| -1.0 + 2.0 * i as f64 / n as f64;
    let mut bands = Vec::new();
    let mut start = if at(-1.0) { Some(-1.0) } else { None };
    for i in 1..=n {
        let (c0, c1) = (grid(i - 1), grid(i));
        match (at(c0), at(c1), start) {
            (false, true, _) => start = Some(bisect(at, c0, c1)),
            (true, false, Some(lo)) => {
                bands.push((lo, bisect(at, c0, c1)));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(lo) = start {
        bands.push((lo, 1.0));
    }
    bands
}

/// `∫ c^p dc` over the shell's band at `x` (`p` = 0 or 1).
fn shell_moment_at(shell: &SeparatrixShell, side: f64, x: f64, p: i32) -> f64 {
    shell_band_at(shell, side, x)
        .iter()
        .map(|(lo, hi)| {
            if p == 0 {
                hi - lo
            } else {
                0.5 * (hi * hi - lo * lo)
            }
        })
        .sum()
}

#[test]
fn shell_volume_matches_quadrature_of_its_membership() {
    let cfg = reference().volume;
    for &beta in &cfg.betas {
        let s = sq(beta);
        let side = if s.b2 < 0.0 { 1.0 } else { -1.0 };
        for &h in &cfg.shell_widths {
            let shell = SeparatrixShell::new(&s, h).unwrap();
            let xo = shell.outer_radius();
            let v = 2.0 * PI * quad(|x| x * x * shell_moment_at(&shell, side, x, 0), 1.0, xo);
            let rel = (shell.volume() - v).abs() / v;
            println!(
                "β {beta}, h {h}: V_S = {:.10} (quadrature {v:.10}, rel. diff {rel:.1e})",
                shell.volume()
            );
            assert!(
                rel <= cfg.rel_tol,
                "β {beta} h {h}: {} vs {v}",
                shell.volume()
            );
            // Nothing beyond the outer radius.
            assert!(shell_band_at(&shell, side, xo * (1.0 + 1e-9)).is_empty());
        }
        assert!(SeparatrixShell::new(&s, 0.0).is_none() && SeparatrixShell::new(&s, 1.0).is_none());
    }
}

/// Mean and standard error of `values`.
fn mean_se(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let m = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

#[test]
fn draws_are_uniform_in_their_sets() {
    let cfg = reference().draws;
    for (bi, &beta) in cfg.betas.iter().enumerate() {
        let s = sq(beta);
        let region = ClosedRegion::new(&s).unwrap();
        let shell = SeparatrixShell::new(&s, cfg.shell_width).unwrap();
        let (side, x_s) = side_and_stagnation(&s);
        // Moments of C by quadrature: ∫ σz dV and ∫ r² dV over the set, per unit volume.
        let edge = |x: f64| region_edge(&s, side, x);
        let vol = 2.0 * PI * quad(|x| x * x * (1.0 - edge(x)), 1.0, x_s);
        let z_c = 2.0 * PI * quad(|x| x.powi(3) * 0.5 * (1.0 - edge(x).powi(2)), 1.0, x_s) / vol;
        let r2_c = 2.0 * PI * quad(|x| x.powi(4) * (1.0 - edge(x)), 1.0, x_s) / vol;
        // The shell's: its band [lo, hi] in σc at each x, from the membership scan.
        let xo = shell.outer_radius();
        let band = |x: f64, p: i32| shell_moment_at(&shell, side, x, p);
        let vol_s = 2.0 * PI * quad(|x| x * x * band(x, 0), 1.0, xo);
        let z_s = 2.0 * PI * quad(|x| x.powi(3) * band(x, 1), 1.0, xo) / vol_s;
        let r2_s = 2.0 * PI * quad(|x| x.powi(4) * band(x, 0), 1.0, xo) / vol_s;
        let mut r = rng(cfg.seed, bi as u64);
        for (name, want_z, want_r2) in [("C", z_c, r2_c), ("S", z_s, r2_s)] {
            let (mut zs, mut r2s, mut perp) = (Vec::new(), Vec::new(), Vec::new());
            for _ in 0..cfg.samples {
                let k = unit_vector(&mut r);
                let p = if name == "C" {
                    region.sample(&k, &mut r)
                } else {
                    shell.sample(&k, &mut r)
                };
                let inside = if name == "C" {
                    region.contains(&p, &k) && region.density(&p, &k) == 1.0 / region.volume()
                } else {
                    shell.contains(&p, &k) && shell.density(&p, &k) == 1.0 / shell.volume()
                };
                assert!(inside, "β {beta}: draw {p:?} outside {name}");
                zs.push(side * p.dot(&k));
                r2s.push(p.norm_squared());
                perp.push(p.dot(&orthonormal_pair(&k).0));
            }
            let (mz, ez) = (mean_se(&zs).0, mean_se(&zs).1);
            let (mr, er) = mean_se(&r2s);
            let (mp, ep) = mean_se(&perp);
            println!(
                "β {beta} {name}: ⟨σz⟩ {mz:.5} ± {ez:.1e} (quadrature {want_z:.5}), ⟨r²⟩ {mr:.5} \
                 ± {er:.1e} ({want_r2:.5}), ⟨e₁·r⟩ {mp:.1e} ± {ep:.1e}"
            );
            let k = cfg.sigmas;
            assert!((mz - want_z).abs() <= k * ez, "{name} z");
            assert!((mr - want_r2).abs() <= k * er, "{name} r²");
            assert!(mp.abs() <= k * ep, "{name} azimuth");
        }
        // Outside points have density 0.
        let k = Vector3::z();
        assert_eq!(
            region.density(&Vector3::new(0.0, 0.0, -side * 1.5), &k),
            0.0
        );
        assert_eq!(region.density(&Vector3::new(0.0, 0.0, side * 0.5), &k), 0.0);
    }
}

#[test]
fn the_inverse_run_undoes_the_forward_run() {
    let cfg = reference().inverse;
    for (bi, &beta) in cfg.betas.iter().enumerate() {
        let s = sq(beta);
        let region = ClosedRegion::new(&s).unwrap();
        let shell = SeparatrixShell::new(&s, 0.2).unwrap();
        let mut r = rng(cfg.seed, bi as u64);
        let mut worst: f64 = 0.0;
        for i in 0..cfg.samples {
            let k = unit_vector(&mut r);
            // Ends in C, in S, and anywhere within 4 a outside the body.
            let end = match i % 3 {
                0 => region.sample(&k, &mut r),
                1 => shell.sample(&k, &mut r),
                _ => unit_vector(&mut r) * (1.0 + 3.0 * r.random::<f64>()),
            };
            for &len in &cfg.lengths {
                let (start, back) = start_for_end(&s, &end, &k, len, cfg.tol);
                let (again, fwd) = end_for_start(&s, &start, &k, len, cfg.tol);
                let err = (again - end).norm();
                let bound = [&back, &fwd]
                    .iter()
                    .map(|run| cfg.factor * run.steps as f64 * cfg.tol * (1.0 + run.delta.norm()))
                    .sum::<f64>();
                worst = worst.max(err / bound);
                assert!(
                    err <= bound,
                    "β {beta}, {end:?}, s {len}: {err:e} > {bound:e}"
                );
                assert!(start.norm() >= 1.0 && again.norm() >= 1.0);
                if region.contains(&end, &k) {
                    // A ride: the start is in the region too, and the run is trapped.
                    assert!(region.contains(&start, &k) && fwd.trapped);
                }
            }
        }
        println!("β {beta}: worst error / bound {worst:.2e}");
    }
}

#[test]
fn reach_rules_out_only_starts_that_cannot_end_near() {
    let cfg = reference().reach;
    for (bi, &beta) in cfg.betas.iter().enumerate() {
        let s = sq(beta);
        let radius = ClosedRegion::new(&s).unwrap().outer_radius() + 0.5;
        let reach = Reach::new(&s, radius);
        let rho_max = reach.axis_distance_bound();
        let mut r = rng(cfg.seed, bi as u64);
        let mut pruned = 0usize;
        for _ in 0..cfg.samples {
            let k = unit_vector(&mut r);
            let start = Vector3::new(
                cfg.box_half * (2.0 * r.random::<f64>() - 1.0),
                cfg.box_half * (2.0 * r.random::<f64>() - 1.0),
                cfg.box_half * (2.0 * r.random::<f64>() - 1.0),
            );
            if start.norm() <= 1.0 {
                continue;
            }
            let len = cfg.length_max * r.random::<f64>();
            let rho = (start - k * start.dot(&k)).norm();
            if reach.may_end_within(&start, &k) {
                assert!(rho <= rho_max, "ρ {rho} beyond the bound {rho_max}");
                continue;
            }
            pruned += 1;
            let (end, _) = end_for_start(&s, &start, &k, len, cfg.tol);
            assert!(end.norm() > radius, "β {beta}: {start:?} ends at {end:?}");
        }
        let share = pruned as f64 / cfg.samples as f64;
        println!("β {beta}: {share:.3} of the starts ruled out, axis bound {rho_max:.3}");
        assert!(share >= cfg.min_pruned, "only {share} ruled out");
    }
}

#[test]
fn the_sets_of_minus_beta_are_the_mirror_images() {
    let mut r = rng(17, 0);
    for beta in [1.0, 2.0, 3.0] {
        let (p, m) = (
            ClosedRegion::new(&sq(beta)).unwrap(),
            ClosedRegion::new(&sq(-beta)).unwrap(),
        );
        let (ps, ms) = (
            SeparatrixShell::new(&sq(beta), 0.1).unwrap(),
            SeparatrixShell::new(&sq(-beta), 0.1).unwrap(),
        );
        assert_eq!(p.volume(), m.volume());
        assert_eq!(ps.volume(), ms.volume());
        for _ in 0..20000 {
            let k = unit_vector(&mut r);
            let x = unit_vector(&mut r) * (1.0 + 2.5 * r.random::<f64>());
            let mirrored = x - k * (2.0 * x.dot(&k));
            assert_eq!(p.contains(&x, &k), m.contains(&mirrored, &k), "{x:?}");
            assert_eq!(ps.contains(&x, &k), ms.contains(&mirrored, &k), "{x:?}");
            // In front of a pusher, behind a puller.
            if p.contains(&x, &k) {
                assert!(x.dot(&k) > 0.0);
            }
        }
    }
}
