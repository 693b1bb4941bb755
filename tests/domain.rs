//! Properties of run folding in the periodic and antipodal cubes, and of the per-run effect.
//!
//! Independent paths used here: a naive step-by-step ray/box fold (crossing by crossing, the
//! obvious algorithm), the minimum image of the unfolded straight line `p + t k` (periodic),
//! the backward run, a chi-square test of volume preservation, and the per-piece kernel sum
//! against the O(1) telescoped antipodal displacement.
//!
//! Tolerances are in units of `L` and come from rounding: a position computed from a run
//! length `t` carries an error of a few `ε t`, a piece count `N` adds at most a few `ε L` per
//! piece in the naive reference (which accumulates), and the fold merges axis crossings closer
//! than `1e-12 L`.

use nalgebra::Vector3;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use rand::RngExt;
use statrs::distribution::{ChiSquared, ContinuousCDF};
use stir::domain::{segment_min_dist_sq, Boundary, Domain, Piece};
use stir::kernel::far_field::{a_k, run_displacement};
use stir::rng::{stream, Purpose};
use stir::run::run_effect;

const EPS: f64 = f64::EPSILON;

/// Neumaier-compensated sum, so the test's own summation does not add `N ε s` of error.
fn neumaier(xs: impl IntoIterator<Item = f64>) -> f64 {
    let mut sum = 0.0f64;
    let mut c = 0.0f64;
    for x in xs {
        let t = sum + x;
        if sum.abs() >= x.abs() {
            c += (sum - t) + x;
        } else {
            c += (x - t) + sum;
        }
        sum = t;
    }
    sum + c
}

/// Whether `a` and `b` are the same point of the folded domain, to `tol` (length).
fn same_point(dom: &Domain, a: &Vector3<f64>, b: &Vector3<f64>, tol: f64) -> bool {
    match dom.boundary() {
        Boundary::Unbounded => (a - b).amax() <= tol,
        Boundary::Periodic => dom.min_image(&(a - b)).amax() <= tol,
        Boundary::Antipodal => {
            let h = dom.half();
            (a - b).amax() <= tol || ((a + b).amax() <= tol && a.amax() >= h - tol)
        }
    }
}

/// Position tolerance (length) for comparing two computations of the end of a run of length
/// `s` with `n` pieces: `ε s` from the run length, plus, per piece, the rounding of a chord
/// length. An antipodal chord is recomputed from a point that carries rounding `~ε L`, which
/// moves its exit on face `j` by `~ε L/|k_j|` along the line; after `n` pieces that is
/// `n ε L/|k_j|` (grazing lines are ill-conditioned). Periodic crossings are per-axis and
/// have no such factor. `4e-12 L` covers the `1e-12 L` merging of axis crossings.
fn end_tol(dom: &Domain, k: &Vector3<f64>, s: f64, n: u64) -> f64 {
    let l = dom.side().unwrap();
    let k_min = match dom.boundary() {
        Boundary::Antipodal => k
            .iter()
            .filter(|c| **c != 0.0)
            .fold(1.0f64, |m, c| m.min(c.abs())),
        _ => 1.0,
    };
    4e-12 * l + 64.0 * EPS * (s + n as f64 * l / k_min)
}

/// A parked antipodal run (see the `domain` module docs): its piece lengths add up to the
/// first piece only.
fn expected_total_len(dom: &Domain, p: &Vector3<f64>, k: &Vector3<f64>, s: f64) -> f64 {
    if dom.boundary() == Boundary::Antipodal {
        let ch = dom.chord(p, k);
        if s > ch.t_fwd && ch.len <= 1e-12 * dom.side().unwrap() {
            return ch.t_fwd;
        }
    }
    s
}

/// The obvious fold, crossing by crossing with accumulated positions: exit time over the
/// axes, move there, re-inject, repeat. Returns the end and the number of pieces of positive
/// length (plus one for `s = 0`).
fn naive_fold(dom: &Domain, p: &Vector3<f64>, k: &Vector3<f64>, s: f64) -> (Vector3<f64>, u64) {
    let l = dom.side().unwrap();
    let h = 0.5 * l;
    let mut x = p.map(|c| c.clamp(-h, h));
    let mut rem = s;
    let mut n = 0u64;
    loop {
        let mut t = [f64::INFINITY; 3];
        for j in 0..3 {
            if k[j] > 0.0 {
                t[j] = (h - x[j]) / k[j];
            } else if k[j] < 0.0 {
                t[j] = (-h - x[j]) / k[j];
            }
        }
        let tmin = t[0].min(t[1]).min(t[2]).max(0.0);
        if rem <= tmin {
            if rem > 0.0 || n == 0 {
                n += 1;
            }
            return ((x + k * rem).map(|c| c.clamp(-h, h)), n);
        }
        if tmin > 0.0 {
            n += 1;
        }
        let q = x + k * tmin;
        match dom.boundary() {
            Boundary::Periodic => {
                x = q.map(|c| c.clamp(-h, h));
                for j in 0..3 {
                    if t[j] <= tmin + 1e-12 * l {
                        x[j] = -k[j].signum() * h;
                    }
                }
            }
            Boundary::Antipodal => x = -q.map(|c| c.clamp(-h, h)),
            Boundary::Unbounded => unreachable!(),
        }
        rem -= tmin;
    }
}

fn unit(theta_cos: f64, phi: f64) -> Vector3<f64> {
    let st = (1.0 - theta_cos * theta_cos).max(0.0).sqrt();
    Vector3::new(st * phi.cos(), st * phi.sin(), theta_cos)
}

/// Directions: mostly uniform on the sphere, sometimes axis-aligned, face- or body-diagonal
/// (the edge and corner cases), with random signs.
fn direction() -> impl Strategy<Value = Vector3<f64>> {
    prop_oneof![
        6 => (-1.0f64..=1.0, 0.0f64..std::f64::consts::TAU).prop_map(|(c, f)| unit(c, f)),
        1 => (0usize..3, any::<bool>()).prop_map(|(j, neg)| {
            let mut k = Vector3::zeros();
            k[j] = if neg { -1.0 } else { 1.0 };
            k
        }),
        1 => (0usize..3, any::<bool>(), any::<bool>()).prop_map(|(j, a, b)| {
            let mut k = Vector3::new(1.0, 1.0, 1.0);
            k[j] = 0.0;
            k[(j + 1) % 3] *= if a { -1.0 } else { 1.0 };
            k[(j + 2) % 3] *= if b { -1.0 } else { 1.0 };
            k.normalize()
        }),
        1 => (any::<bool>(), any::<bool>(), any::<bool>()).prop_map(|(a, b, c)| {
            let f = |x: bool| if x { -1.0 } else { 1.0 };
            Vector3::new(f(a), f(b), f(c)).normalize()
        }),
    ]
}

/// One coordinate of a start, in units of `L/2`: mostly uniform, sometimes on a face, at 0,
/// or outside by a few ulps (as a rounded position can be).
fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![
        12 => -1.0f64..=1.0,
        2 => Just(1.0),
        2 => Just(-1.0),
        2 => Just(0.0),
        1 => Just(1.0 + 4.0 * EPS),
        1 => Just(-1.0 - 4.0 * EPS),
    ]
}

/// `(domain, start, direction, run length)`, with `L ∈ [0.5, 4]` and `s/L` log-uniform in
/// `[1e-6, s_max]`, or exactly 0.
fn case(s_max: f64) -> impl Strategy<Value = (Domain, Vector3<f64>, Vector3<f64>, f64)> {
    (
        any::<bool>(),
        0.5f64..4.0,
        (coord(), coord(), coord()),
        direction(),
        prop_oneof![1 => Just(None), 19 => (-6.0f64..s_max.log10()).prop_map(Some)],
    )
        .prop_map(|(per, l, (x, y, z), k, e)| {
            let dom = if per {
                Domain::periodic(l)
            } else {
                Domain::antipodal(l)
            };
            let p = Vector3::new(x, y, z) * (0.5 * l);
            let s = e.map_or(0.0, |e| 10f64.powf(e) * l);
            (dom, p, k, s)
        })
}

/// 256 cases from a fixed seed: the same cases every run, no regression files. For a stress
/// run set `DOM_CASES` (number of cases) and `DOM_SEED` (a u64).
fn config() -> ProptestConfig {
    ProptestConfig {
        cases: std::env::var("DOM_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(256),
        rng_seed: std::env::var("DOM_SEED")
            .ok()
            .and_then(|v| v.parse().ok())
            .map_or(RngSeed::Fixed(0x5717_D0A1), RngSeed::Fixed),
        failure_persistence: None,
        max_global_rejects: 4096,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    /// Lengths add up to `s`; pieces are in the box, straight along `k`, of positive length
    /// (one zero-length piece for `s = 0`), and consecutive pieces are joined by the
    /// re-injection map.
    #[test]
    fn pieces_are_consistent((dom, p, k, s) in case(1e3)) {
        let l = dom.side().unwrap();
        let h = dom.half();
        let pieces = dom.fold_pieces(&p, &k, s);
        prop_assert!(!pieces.is_empty());
        let total = neumaier(pieces.iter().map(|pc| pc.length));
        let want = expected_total_len(&dom, &p, &k, s);
        prop_assert!((total - want).abs() <= 1e-12 * want + 1e-300, "sum {total} vs {want}");
        if s == 0.0 {
            prop_assert_eq!(pieces.len(), 1);
            prop_assert_eq!(pieces[0].length, 0.0);
        }
        let straight_tol = 4e-12 * l + 16.0 * EPS * s;
        for (i, pc) in pieces.iter().enumerate() {
            prop_assert!(pc.start.amax() <= h + 1e-12 * l && pc.end.amax() <= h + 1e-12 * l);
            prop_assert!(pc.length > 0.0 || s == 0.0 || (pieces.len() == 1), "piece {i}: {pc:?}");
            let miss = (pc.end - pc.start - k * pc.length).amax();
            prop_assert!(miss <= straight_tol, "piece {i} not straight: {miss:e}");
            if let Some(nx) = pieces.get(i + 1) {
                match dom.boundary() {
                    Boundary::Periodic => {
                        // Coordinates either continue or jump by exactly L between faces.
                        for j in 0..3 {
                            let d = nx.start[j] - pc.end[j];
                            prop_assert!(d == 0.0 || (d.abs() == l && pc.end[j].abs() == h),
                                "jump {d} on axis {j}");
                        }
                    }
                    _ => prop_assert_eq!(nx.start, -pc.end),
                }
            }
        }
    }

    /// Folding back from the end along `−k` for the same length returns to the start.
    #[test]
    fn backward_fold_returns((dom, p, k, s) in case(1e3)) {
        let n = dom.run_summary(&p, &k, s).pieces;
        let want = expected_total_len(&dom, &p, &k, s);
        prop_assume!(want == s); // parked runs are not reversible; tested separately
        let end = dom.fold_run(&p, &k, s, |_| {});
        let back = dom.fold_run(&end, &(-k), s, |_| {});
        let tol = end_tol(&dom, &k, s, n);
        prop_assert!(same_point(&dom, &back, &dom.fold_point(&p), tol),
            "start {p:?} back {back:?} (tol {tol:e})");
    }

    /// A run traversed backwards (from its end along `−k`, as the `D_rr` estimator evaluates
    /// the runs before the vertex it placed) has the same effect: the same displacement, since
    /// `A_{−k} = −A_k`, and the same closest approach. The two evaluations differ only by the
    /// rounding of the piece ends (`end_tol`, `δ`), which moves `A_k` by at most `2δ/r²` per end
    /// at distance `r ≥ r_min` from the tracer, and of the kernel itself.
    #[test]
    fn backward_run_has_the_same_effect((dom, p, k, s) in case(30.0)) {
        let want = expected_total_len(&dom, &p, &k, s);
        prop_assume!(want == s); // parked runs are not reversible; tested separately
        let fwd = run_effect(&dom, &p, &k, s);
        let back = run_effect(&dom, &fwd.end, &(-k), s);
        prop_assert!(back.delta.iter().chain(fwd.delta.iter()).all(|x| x.is_finite()));
        prop_assert!(back.min_dist_sq.is_finite() && fwd.min_dist_sq.is_finite());
        let n = fwd.pieces.max(back.pieces) as f64;
        let delta = end_tol(&dom, &k, s, fwd.pieces as u64);
        let scale: f64 = dom
            .fold_pieces(&p, &k, s)
            .iter()
            .map(|pc| a_k(&pc.start, &k).norm() + a_k(&pc.end, &k).norm())
            .sum();
        let r2 = fwd.min_dist_sq.min(back.min_dist_sq);
        let tol = 4.0 * n * delta / r2 + 64.0 * EPS * scale;
        let miss = (back.delta - fwd.delta).amax();
        prop_assert!(miss <= tol, "Δ {:?} vs {:?}: {miss:e} > {tol:e}", fwd.delta, back.delta);
        let r_tol = 2.0 * delta * (r2.sqrt() + delta);
        prop_assert!((back.min_dist_sq - fwd.min_dist_sq).abs() <= r_tol,
            "closest approach² {} vs {}", fwd.min_dist_sq, back.min_dist_sq);
    }

    /// `run_end`, `run_min_dist_sq` and `run_summary` agree with the visited pieces.
    #[test]
    fn fast_queries_agree_with_fold((dom, p, k, s) in case(1e3)) {
        let l = dom.side().unwrap();
        let pieces = dom.fold_pieces(&p, &k, s);
        let last = pieces.last().unwrap().end;
        let folded_end = dom.fold_run(&p, &k, s, |_| {});
        prop_assert_eq!(folded_end, last);
        let end = dom.run_end(&p, &k, s);
        match dom.boundary() {
            Boundary::Periodic => {
                let tol = 1e-12 * l + 16.0 * EPS * (s + l);
                prop_assert!(same_point(&dom, &end, &last, tol), "{end:?} vs {last:?}");
            }
            _ => prop_assert_eq!(end, last),
        }
        let m = pieces
            .iter()
            .map(|pc| segment_min_dist_sq(&pc.start, &k, pc.length))
            .fold(f64::INFINITY, f64::min);
        prop_assert_eq!(dom.run_min_dist_sq(&p, &k, s), m);
        let sum = dom.run_summary(&p, &k, s);
        prop_assert_eq!(sum.pieces, pieces.len() as u64);
        prop_assert_eq!(sum.end, last);
        prop_assert_eq!(sum.first_len, pieces[0].length);
        prop_assert_eq!(sum.first_start, pieces[0].start);
    }

    /// The fold agrees with the naive crossing-by-crossing fold.
    #[test]
    fn fold_matches_naive_reference((dom, p, k, s) in case(30.0)) {
        let l = dom.side().unwrap();
        // The naive antipodal fold would bounce forever on a (near) zero chord.
        prop_assume!(dom.boundary() == Boundary::Periodic || dom.chord(&p, &k).len > 1e-6 * l);
        let (naive_end, naive_n) = naive_fold(&dom, &p, &k, s);
        let sum = dom.run_summary(&p, &k, s);
        let tol = end_tol(&dom, &k, s, naive_n);
        prop_assert!(same_point(&dom, &sum.end, &naive_end, tol),
            "{:?} vs naive {naive_end:?}", sum.end);
        prop_assert_eq!(sum.pieces, naive_n);
    }

    /// Periodic pieces are the minimum image of the unfolded line `p + t k`.
    #[test]
    fn periodic_pieces_are_min_image_of_line((d, p, k, s) in case(100.0)) {
        let l = d.side().unwrap();
        let dom = Domain::periodic(l);
        let pieces = dom.fold_pieces(&p, &k, s);
        // Start times of the pieces by a compensated running sum.
        let mut t0 = Vec::with_capacity(pieces.len());
        for i in 0..pieces.len() {
            t0.push(neumaier(pieces[..i].iter().map(|pc| pc.length)));
        }
        let tol = 4e-12 * l + 64.0 * EPS * (s + l);
        for (pc, t) in pieces.iter().zip(t0) {
            let mid = pc.start + k * (0.5 * pc.length);
            let line = p + k * (t + 0.5 * pc.length);
            let miss = dom.min_image(&(mid - line)).amax();
            prop_assert!(miss <= tol, "miss {miss:e} tol {tol:e}");
        }
    }

    /// `run_effect` equals the per-piece kernel sum (periodic: by construction, fast path or
    /// not; antipodal: the telescoping claim `Σ [A_k(end_i) − A_k(start_i)] = A_k(end) −
    /// A_k(p)`), and its end/closest approach/count agree with the fold.
    #[test]
    fn run_effect_equals_piece_sum((dom, p, k, s) in case(50.0)) {
        let pieces = dom.fold_pieces(&p, &k, s);
        let per_piece: Vec<Vector3<f64>> =
            pieces.iter().map(|pc| run_displacement(&pc.start, &k, pc.length)).collect();
        let sum = Vector3::new(
            neumaier(per_piece.iter().map(|d| d.x)),
            neumaier(per_piece.iter().map(|d| d.y)),
            neumaier(per_piece.iter().map(|d| d.z)),
        );
        // Rounding scale: every term is a difference of A_k values at the piece ends, and the
        // kernel's own end `start + length k` differs from the folded end by rounding
        // `δx ~ ε (|start| + length)`, which moves `A_k ~ 1/r` by `|A_k| δx / r`.
        let scale: f64 = pieces
            .iter()
            .map(|pc| {
                let r = pc.start.norm().min(pc.end.norm());
                let lever = 1.0 + (pc.start.norm() + pc.length) / r.max(1e-300);
                (a_k(&pc.start, &k).norm() + a_k(&pc.end, &k).norm()) * lever
            })
            .sum();
        let eff = run_effect(&dom, &p, &k, s);
        let err = (eff.delta - sum).amax();
        prop_assert!(err <= 16.0 * EPS * scale, "err {err:e} scale {scale:e}");
        prop_assert!(eff.delta.iter().all(|x| x.is_finite()));
        prop_assert_eq!(eff.pieces as usize, pieces.len());
        let m = pieces
            .iter()
            .map(|pc| segment_min_dist_sq(&pc.start, &k, pc.length))
            .fold(f64::INFINITY, f64::min);
        // The fast path takes `p` as given, the fold its canonical (clamped) form, which may
        // differ by a few ulps for starts just outside the cube.
        let dp = (p - dom.fold_point(&p)).norm();
        let tol = 4.0 * EPS * m + 2.0 * dp * m.sqrt() + dp * dp;
        prop_assert!((eff.min_dist_sq - m).abs() <= tol, "{} vs {m}", eff.min_dist_sq);
        let l = dom.side().unwrap();
        let last = pieces.last().unwrap().end;
        prop_assert!(same_point(&dom, &eff.end, &last, 1e-12 * l + 16.0 * EPS * s));
    }

    /// Unbounded: one piece, `run_effect` is exactly `run_displacement`.
    #[test]
    fn unbounded_is_one_straight_run(p in (coord(), coord(), coord()), k in direction(),
                                     s in 0.0f64..1e3) {
        let dom = Domain::unbounded();
        let p = Vector3::new(p.0, p.1, p.2) * 3.0;
        let pieces = dom.fold_pieces(&p, &k, s);
        prop_assert_eq!(pieces.len(), 1);
        prop_assert_eq!(pieces[0], Piece { start: p, end: p + k * s, length: s });
        let eff = run_effect(&dom, &p, &k, s);
        prop_assert_eq!(eff.delta, run_displacement(&p, &k, s));
        prop_assert_eq!(eff.end, p + k * s);
        prop_assert_eq!(eff.min_dist_sq, segment_min_dist_sq(&p, &k, s));
        prop_assert_eq!(eff.pieces, 1);
    }
}

/// Chi-square statistic of `n` points of the cube of side `l` binned on an `m³` grid.
fn chi_square(points: &[Vector3<f64>], l: f64, m: usize) -> f64 {
    let mut counts = vec![0u64; m * m * m];
    for q in points {
        let cell = |x: f64| (((x / l + 0.5) * m as f64).floor() as isize).clamp(0, m as isize - 1);
        let idx = (cell(q.x) * m as isize + cell(q.y)) * m as isize + cell(q.z);
        counts[idx as usize] += 1;
    }
    let e = points.len() as f64 / counts.len() as f64;
    counts.iter().map(|&c| (c as f64 - e).powi(2) / e).sum()
}

/// The fold preserves volume: uniform starts give uniform ends, for runs shorter and longer
/// than `L`. Threshold: the chi-square quantile at `p = 1e-6` (fixed seed); a map that does
/// not preserve volume (clamping instead of folding) is rejected by the same threshold.
#[test]
fn fold_preserves_uniform_density() {
    let l = 1.3;
    let m = 8;
    let n = 51_200;
    let dof = (m * m * m - 1) as f64;
    let limit = ChiSquared::new(dof).unwrap().inverse_cdf(1.0 - 1e-6);
    let k = Vector3::new(0.3, -0.5, 0.8).normalize();
    let mut rng = stream(20_240_601, Purpose::SelfCheck, 0);
    let starts: Vec<Vector3<f64>> = (0..n)
        .map(|_| {
            Vector3::new(
                rng.random::<f64>(),
                rng.random::<f64>(),
                rng.random::<f64>(),
            )
            .map(|u| (u - 0.5) * l)
        })
        .collect();
    for dom in [Domain::periodic(l), Domain::antipodal(l)] {
        for s in [0.37 * l, 2.9 * l, 17.3 * l] {
            let ends: Vec<_> = starts.iter().map(|p| dom.run_end(p, &k, s)).collect();
            let chi = chi_square(&ends, l, m);
            assert!(
                chi < limit,
                "{:?} s={s}: chi² {chi} ≥ {limit}",
                dom.boundary()
            );
            let folded: Vec<_> = starts
                .iter()
                .map(|p| dom.fold_run(p, &k, s, |_| {}))
                .collect();
            let chi = chi_square(&folded, l, m);
            assert!(
                chi < limit,
                "{:?} s={s}: chi² {chi} ≥ {limit}",
                dom.boundary()
            );
        }
    }
    // Power: clamping p + s k onto the cube piles mass onto the faces.
    let h = 0.5 * l;
    let clamped: Vec<_> = starts
        .iter()
        .map(|p| (p + k * (0.37 * l)).map(|x| x.clamp(-h, h)))
        .collect();
    assert!(chi_square(&clamped, l, m) > limit);
}

fn assert_close(a: &Vector3<f64>, b: &Vector3<f64>, tol: f64) {
    assert!((a - b).amax() <= tol, "{a:?} vs {b:?}");
}

#[test]
fn axis_aligned_runs() {
    let p = Vector3::new(0.1, 0.2, 0.3);
    let k = Vector3::x();
    let per = Domain::periodic(1.0).fold_pieces(&p, &k, 2.5);
    let lens: Vec<f64> = per.iter().map(|pc| pc.length).collect();
    assert_eq!(lens.len(), 4);
    for (a, b) in lens.iter().zip([0.4, 1.0, 1.0, 0.1]) {
        assert!((a - b).abs() < 1e-15, "{lens:?}");
    }
    for pc in &per {
        assert_eq!(
            (pc.start.y, pc.start.z, pc.end.y, pc.end.z),
            (0.2, 0.3, 0.2, 0.3)
        );
    }
    assert_close(&per[3].end, &Vector3::new(-0.4, 0.2, 0.3), 1e-15);
    assert_close(
        &Domain::periodic(1.0).run_end(&p, &k, 2.5),
        &per[3].end,
        1e-15,
    );

    let anti = Domain::antipodal(1.0).fold_pieces(&p, &k, 2.5);
    assert_eq!(anti.len(), 4);
    assert_eq!(anti[1].start, Vector3::new(-0.5, -0.2, -0.3));
    assert_eq!(anti[2].start, Vector3::new(-0.5, 0.2, 0.3));
    assert_close(&anti[3].end, &Vector3::new(-0.4, -0.2, -0.3), 1e-15);
}

#[test]
fn starts_on_faces_edges_and_corners() {
    let c = Vector3::new(0.5, 0.5, 0.5);
    let diag = Vector3::new(1.0, 1.0, 1.0).normalize();
    let want = Vector3::repeat(-0.5) + diag * 0.1;
    for dom in [Domain::periodic(1.0), Domain::antipodal(1.0)] {
        // Corner start moving out: re-injected at t = 0, no zero-length piece.
        let pcs = dom.fold_pieces(&c, &diag, 0.1);
        assert_eq!(pcs.len(), 1, "{pcs:?}");
        assert_eq!(pcs[0].start, Vector3::repeat(-0.5));
        assert_close(&pcs[0].end, &want, 1e-16);
        // Face start moving in: one piece.
        let p = Vector3::new(-0.5, 0.1, 0.2);
        let pcs = dom.fold_pieces(&p, &Vector3::x(), 0.3);
        assert_eq!(pcs.len(), 1);
        assert_close(&pcs[0].end, &Vector3::new(-0.2, 0.1, 0.2), 1e-16);
        // Edge start moving along the edge.
        let p = Vector3::new(0.5, 0.5, 0.0);
        let pcs = dom.fold_pieces(&p, &Vector3::z(), 0.7);
        assert_eq!(pcs.len(), 2);
        assert!(pcs.iter().all(|pc| pc.length > 0.0));
    }
    // Start on a face moving tangentially.
    let p = Vector3::new(0.5, 0.1, 0.2);
    let per = Domain::periodic(1.0).fold_pieces(&p, &Vector3::y(), 1.0);
    assert_eq!(per.len(), 2);
    assert!(per.iter().all(|pc| pc.start.x == 0.5 && pc.end.x == 0.5));
    assert_close(&per[1].end, &Vector3::new(0.5, 0.1, 0.2), 1e-15);
    let anti = Domain::antipodal(1.0).fold_pieces(&p, &Vector3::y(), 1.0);
    assert_eq!(anti.len(), 2);
    assert_close(&anti[1].end, &Vector3::new(-0.5, 0.1, -0.2), 1e-15);
}

#[test]
fn runs_through_corners_and_edges_cross_once() {
    let l = 1.0;
    let diag = Vector3::new(1.0, 1.0, 1.0).normalize();
    let r3 = 3f64.sqrt();
    let s = 0.5 * r3 + r3 + 0.25;
    let pcs = Domain::periodic(l).fold_pieces(&Vector3::zeros(), &diag, s);
    assert_eq!(pcs.len(), 3, "{pcs:?}");
    assert_eq!(pcs[1].start, Vector3::repeat(-0.5));
    assert_eq!(pcs[1].end, Vector3::repeat(0.5));
    assert!((pcs[2].length - 0.25).abs() < 1e-15);

    let edge = Vector3::new(1.0, 1.0, 0.0).normalize();
    let pcs = Domain::periodic(l).fold_pieces(&Vector3::new(0.0, 0.0, 0.3), &edge, 2.0);
    assert_eq!(pcs.len(), 2);
    assert_eq!(pcs[0].end, Vector3::new(0.5, 0.5, 0.3));
    assert_eq!(pcs[1].start, Vector3::new(-0.5, -0.5, 0.3));

    // A generic direction aimed at a corner from a rounded start: the near-simultaneous axis
    // crossings are one crossing, with no sliver piece.
    let k = Vector3::new(0.31, 0.52, 0.79).normalize();
    let corner = Vector3::repeat(0.5);
    let p = corner - k * 0.37;
    for dom in [Domain::periodic(l), Domain::antipodal(l)] {
        let pcs = dom.fold_pieces(&p, &k, 0.57);
        assert_eq!(pcs.len(), 2, "{:?}: {pcs:?}", dom.boundary());
        assert!((pcs[0].length - 0.37).abs() < 1e-15 && (pcs[1].length - 0.2).abs() < 1e-15);
        assert_close(&pcs[1].start, &Vector3::repeat(-0.5), 1e-15);
    }
}

#[test]
fn zero_length_run_is_one_empty_piece() {
    let p = Vector3::new(0.1, -0.2, 0.45);
    let k = Vector3::new(0.0, 0.6, 0.8);
    for dom in [
        Domain::unbounded(),
        Domain::periodic(1.0),
        Domain::antipodal(1.0),
    ] {
        let pcs = dom.fold_pieces(&p, &k, 0.0);
        assert_eq!(
            pcs,
            vec![Piece {
                start: p,
                end: p,
                length: 0.0
            }]
        );
        assert_eq!(dom.run_end(&p, &k, 0.0), p);
        let eff = run_effect(&dom, &p, &k, 0.0);
        assert_eq!(eff.delta, Vector3::zeros());
        assert_eq!(eff.min_dist_sq, p.norm_squared());
        assert_eq!(eff.pieces, 1);
    }
    // On an exit face with s = 0: no crossing happens.
    let c = Vector3::repeat(0.5);
    let pcs = Domain::periodic(1.0).fold_pieces(&c, &Vector3::x(), 0.0);
    assert_eq!(
        pcs,
        vec![Piece {
            start: c,
            end: c,
            length: 0.0
        }]
    );
}

#[test]
fn very_long_runs_complete_without_drift() {
    let l = 1.0;
    let h = 0.5 * l;
    let s = 1e6 * l;
    let k = Vector3::new(0.3, -0.5, 0.8).normalize();
    let p = Vector3::new(0.1, 0.2, -0.3);
    for dom in [Domain::periodic(l), Domain::antipodal(l)] {
        let mut n = 0u64;
        let mut lens = Vec::new();
        let mut worst = 0.0f64;
        let mut last = Vector3::zeros();
        let end = dom.fold_run(&p, &k, s, |pc| {
            n += 1;
            lens.push(pc.length);
            worst = worst.max(pc.start.amax()).max(pc.end.amax());
            last = pc.end;
        });
        assert!(n > 100_000, "{n}");
        assert!((neumaier(lens) - s).abs() <= 1e-12 * s);
        assert!(worst <= h);
        assert_eq!(end, last);
        let e = dom.run_end(&p, &k, s);
        assert!(
            same_point(&dom, &e, &last, 64.0 * EPS * s),
            "{e:?} vs {last:?}"
        );
        let back = dom.fold_run(&end, &(-k), s, |_| {});
        // Rounding of positions at distance s along the run: a few ε s.
        assert!(same_point(&dom, &back, &p, 64.0 * EPS * s), "{back:?}");
        let eff = run_effect(&dom, &p, &k, s);
        assert!(eff.delta.iter().all(|x| x.is_finite()) && eff.min_dist_sq.is_finite());
    }
}

#[test]
fn antipodal_zero_chord_parks() {
    let dom = Domain::antipodal(1.0);
    let cases = [
        (
            Vector3::new(0.5, 0.5, 0.0),
            Vector3::new(1.0, -1.0, 0.0).normalize(),
        ),
        (
            Vector3::new(0.5, 0.5, 0.5),
            Vector3::new(1.0, -1.0, -1.0).normalize(),
        ),
        (
            Vector3::new(0.5, 0.5 - 1e-14, 0.0),
            Vector3::new(1.0, -1.0, 0.0).normalize(),
        ),
    ];
    for (p, k) in cases {
        let ch = dom.chord(&p, &k);
        assert!(ch.len <= 1e-12, "{ch:?}");
        let pcs = dom.fold_pieces(&p, &k, 3.0);
        assert_eq!(pcs.len(), 1, "{pcs:?}");
        assert!(pcs[0].length <= 1e-12);
        let end = dom.run_end(&p, &k, 3.0);
        assert_eq!(end, pcs[0].end);
        assert!((end - p).amax() <= 1e-12);
        let eff = run_effect(&dom, &p, &k, 3.0);
        assert!(eff.delta.iter().all(|x| x.is_finite()));
        assert!(eff.delta.amax() <= 1e-11, "{:?}", eff.delta);
        assert_eq!(eff.pieces, 1);
        assert!(eff.min_dist_sq.is_finite());
    }
}

#[test]
fn starts_slightly_outside_are_accepted() {
    let l = 1.0;
    for dom in [Domain::periodic(l), Domain::antipodal(l)] {
        for kx in [1.0, -1.0] {
            let k = Vector3::new(kx, 0.0, 0.0);
            let p = Vector3::new(0.5 + 1e-15, 0.1, -0.5 - 1e-16);
            let pcs = dom.fold_pieces(&p, &k, 1.7);
            assert!(pcs
                .iter()
                .all(|pc| pc.start.amax() <= 0.5 && pc.end.amax() <= 0.5));
            assert!((neumaier(pcs.iter().map(|pc| pc.length)) - 1.7).abs() < 1e-14);
            let eff = run_effect(&dom, &p, &k, 1.7);
            assert!(eff.end.amax() <= 0.5);
        }
    }
}

#[test]
fn runs_touching_the_tracer_are_finite() {
    let x = Vector3::x();
    let cases = [
        (Vector3::zeros(), 0.0),
        (Vector3::zeros(), 2.3),
        (Vector3::new(-0.3, 0.0, 0.0), 0.3),
        // Antipodal: exits at (0.5, 0, 0) after 0.4, re-enters at (−0.5, 0, 0), ends at 0.
        (Vector3::new(0.1, 0.0, 0.0), 0.9),
        (Vector3::new(0.1, 0.0, 0.0), 3.7),
    ];
    for dom in [
        Domain::unbounded(),
        Domain::periodic(1.0),
        Domain::antipodal(1.0),
    ] {
        for (i, (p, s)) in cases.into_iter().enumerate() {
            let eff = run_effect(&dom, &p, &x, s);
            assert!(eff.delta.iter().all(|v| v.is_finite()), "{dom:?} {p:?} {s}");
            assert!(eff.min_dist_sq.is_finite() && eff.end.iter().all(|v| v.is_finite()));
            // All of these touch the tracer, except the last two in open space.
            let through = i < 3 || dom.boundary() != Boundary::Unbounded;
            assert_eq!(eff.min_dist_sq == 0.0, through, "{dom:?} {p:?} {s}");
        }
    }
    let end = Domain::antipodal(1.0).run_end(&Vector3::new(0.1, 0.0, 0.0), &x, 0.9);
    assert!(end.amax() < 1e-15, "{end:?}");
}

#[test]
fn min_image_and_contains() {
    let dom = Domain::periodic(2.0);
    let v = dom.min_image(&Vector3::new(1.0, -1.0, 5.3));
    assert_eq!(v.x, -1.0);
    assert_eq!(v.y, -1.0);
    assert!((v.z - (-0.7)).abs() < 1e-15);
    let v = dom.min_image(&Vector3::new(-3.0, 2.999_999, 1e-300));
    assert!(v.x == -1.0 && (v.y - 0.999_999).abs() < 1e-12 && v.z == 1e-300);
    assert!(dom.contains(&Vector3::new(1.0 + 1e-12, 0.0, -1.0)));
    assert!(!dom.contains(&Vector3::new(1.0 + 1e-11, 0.0, 0.0)));
    assert!(Domain::unbounded().contains(&Vector3::repeat(1e300)));
    assert_eq!(
        Domain::antipodal(2.0).min_image(&Vector3::repeat(5.0)),
        Vector3::repeat(5.0)
    );
    assert_eq!(Domain::periodic(2.0).volume(), Some(8.0));
    assert_eq!(Domain::unbounded().side(), None);
    assert_eq!(Domain::new(Boundary::Unbounded, 3.0), Domain::unbounded());
    assert_eq!(Domain::antipodal(2.0).half(), 1.0);
}

/// Why the periodic `g(λ/L)` does not fall to zero as `λ/L → ∞` (README, "Box conventions"):
/// in the minimum-image convention a run along a lattice direction crosses the cube along the
/// same chord again and again, and every traversal kicks the tracer by the same amount, so
/// the displacement grows linearly with the number of wraps. The kick is checked against
/// quadrature of the stresslet velocity along one traversal (an independent path). In the
/// antipodal convention the same run telescopes and stays bounded.
#[test]
fn periodic_lattice_runs_drift_while_antipodal_ones_stay_bounded() {
    use stir::kernel::far_field::stresslet_velocity;
    use stir::kernel::quadrature::{integrate_vec, QuadOptions};
    let l = 10.0;
    let h = 0.5 * l;
    let k = Vector3::new(1.0, 0.0, 0.0);
    let p = Vector3::new(-h, 1.3, -2.1);
    // One traversal, face to face: the kick.
    let opts = QuadOptions {
        rel_tol: 1e-12,
        ..QuadOptions::default()
    };
    let q = integrate_vec(|s| stresslet_velocity(&(p + k * s), &k), 0.0, l, &opts);
    let kick = run_effect(&Domain::periodic(l), &p, &k, l).delta;
    assert!(kick.norm() > 1e-3, "{kick:?}");
    assert!(
        (kick - q.value).norm() < 1e-10 * kick.norm(),
        "{kick:?} vs {:?}",
        q.value
    );
    for wraps in [2u32, 7, 100] {
        let s = l * f64::from(wraps);
        let per = run_effect(&Domain::periodic(l), &p, &k, s);
        assert_eq!(per.pieces, wraps, "one piece per traversal");
        let want = kick * f64::from(wraps);
        assert!(
            (per.delta - want).norm() < 1e-12 * want.norm(),
            "{wraps}: {per:?}"
        );
        // Antipodal: re-entry at −p alternates two chords and the sum telescopes.
        let anti = run_effect(&Domain::antipodal(l), &p, &k, s);
        let bound = 2.0 * (2.0 / h); // |A_k| ≤ 2/|p| and every end lies at |p| ≥ h
        assert!(anti.delta.norm() <= bound, "{wraps}: {anti:?}");
    }
}
