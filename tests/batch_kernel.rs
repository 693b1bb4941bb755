//! The batched far-field kernels (`run_displacement_batch`, `run_displacement_batch_lengths`)
//! against the scalar `run_displacement`, lane by lane.
//!
//! The batch runs the same operations in the same order as the scalar closed form and hands
//! every lane it does not accept back to the scalar path, so the expected agreement is exact
//! (bitwise, up to the sign of zero), not a tolerance. The geometries cover the estimators'
//! range and the hard cases: `p = 0`, a run ending at the tracer, axis-aligned `k`, runs
//! on the axis, huge and tiny scales (the rescaling path), `s = 0`, runs far shorter or longer
//! than `|p|`, and infinite inputs; hard cases are placed in every lane of a block and in the
//! tail that is not a whole block.

use nalgebra::Vector3;
use rand::RngExt;
use stir::kernel::far_field::{
    run_displacement, run_displacement_batch, run_displacement_batch_lengths,
};
use stir::rng::{stream, Purpose, Stream};
use stir::swimmer::unit_vector;

/// A batch length that is not a multiple of the 8-lane block, so the tail path is exercised.
const N: usize = 4099;

/// Runs the batch with one length `s` and checks every lane against the scalar kernel.
fn check_one_length(p: &[Vector3<f64>], k: &Vector3<f64>, s: f64) {
    let px: Vec<f64> = p.iter().map(|v| v.x).collect();
    let py: Vec<f64> = p.iter().map(|v| v.y).collect();
    let pz: Vec<f64> = p.iter().map(|v| v.z).collect();
    let n = p.len();
    // Pre-fill with NaN so a lane the batch forgot to write is caught.
    let (mut dx, mut dy, mut dz) = (vec![f64::NAN; n], vec![f64::NAN; n], vec![f64::NAN; n]);
    run_displacement_batch(&px, &py, &pz, k, s, &mut dx, &mut dy, &mut dz);
    for i in 0..n {
        let want = run_displacement(&p[i], k, s);
        let got = Vector3::new(dx[i], dy[i], dz[i]);
        assert_lane(i, &p[i], k, s, &got, &want);
    }
}

/// Runs the per-lane-length batch and checks every lane against the scalar kernel.
fn check_lengths(p: &[Vector3<f64>], k: &Vector3<f64>, s: &[f64]) {
    let px: Vec<f64> = p.iter().map(|v| v.x).collect();
    let py: Vec<f64> = p.iter().map(|v| v.y).collect();
    let pz: Vec<f64> = p.iter().map(|v| v.z).collect();
    let n = p.len();
    let (mut dx, mut dy, mut dz) = (vec![f64::NAN; n], vec![f64::NAN; n], vec![f64::NAN; n]);
    run_displacement_batch_lengths(&px, &py, &pz, k, s, &mut dx, &mut dy, &mut dz);
    for i in 0..n {
        let want = run_displacement(&p[i], k, s[i]);
        let got = Vector3::new(dx[i], dy[i], dz[i]);
        assert_lane(i, &p[i], k, s[i], &got, &want);
    }
}

fn assert_lane(
    i: usize,
    p: &Vector3<f64>,
    k: &Vector3<f64>,
    s: f64,
    got: &Vector3<f64>,
    want: &Vector3<f64>,
) {
    assert!(
        got.iter().all(|x| x.is_finite()),
        "lane {i}: non-finite batch result {got:?} for p = {p:?}, k = {k:?}, s = {s:e}"
    );
    // `==` on f64: exact equality, with 0.0 == -0.0.
    assert!(
        got == want,
        "lane {i}: batch {got:?} != scalar {want:?} for p = {p:?}, k = {k:?}, s = {s:e}"
    );
}

/// `|p|` log-uniform over `[10^lo, 10^hi]`, uniform direction.
fn random_p(rng: &mut Stream, lo: f64, hi: f64) -> Vector3<f64> {
    unit_vector(rng) * 10f64.powf(lo + (hi - lo) * rng.random::<f64>())
}

#[test]
fn random_geometries_match_scalar_exactly() {
    let mut rng = stream(7, Purpose::SelfCheck, 1);
    for _ in 0..8 {
        let k = unit_vector(&mut rng);
        // One run length per batch (as in the engine), |p| over six decades around it, so
        // s/|p| spans 1e-3 … 1e3 and the anchor switches ends within a block.
        let s = 10f64.powf(4.0 * rng.random::<f64>() - 2.0);
        let p: Vec<Vector3<f64>> = (0..N)
            .map(|_| random_p(&mut rng, s.log10() - 3.0, s.log10() + 3.0))
            .collect();
        check_one_length(&p, &k, s);
    }
}

#[test]
fn per_lane_lengths_match_scalar_exactly() {
    let mut rng = stream(7, Purpose::SelfCheck, 2);
    for _ in 0..4 {
        let k = unit_vector(&mut rng);
        let p: Vec<Vector3<f64>> = (0..N).map(|_| random_p(&mut rng, -3.0, 3.0)).collect();
        // s/|p| from 1e-12 to 1e6, as the scalar kernel's accuracy tests.
        let s: Vec<f64> = p
            .iter()
            .map(|v| v.norm() * 10f64.powf(18.0 * rng.random::<f64>() - 12.0))
            .collect();
        check_lengths(&p, &k, &s);
    }
}

/// Hard geometries for a run `(k, s)`: each is placed in every lane of a block and in the tail.
fn hard_cases(k: &Vector3<f64>, s: f64) -> Vec<Vector3<f64>> {
    let (u, _) = stir::swimmer::orthonormal_pair(k);
    vec![
        Vector3::zeros(),               // run starts at the tracer
        -k * s,                         // run ends exactly at the tracer
        -k * (0.5 * s),                 // passes through the tracer, on the axis
        -k * s + u * (1e-25 * s),       // ends relatively at the tracer (r_f < 1e-20 r_i)
        k * (3.0 * s),                  // on the axis, ahead of the swimmer
        u * s,                          // beside the start, b ⊥ k
        -k * s + u * s,                 // beside the end
        u * (1e-9 * s),                 // starts very near the tracer
        (k + u * 2f64.sqrt()) * s,      // near the dipole's nodal cone
        u * (1e12 * s) + k * (7.0 * s), // run far shorter than |p|
        Vector3::new(1e-300, 0.0, 0.0), // a denormal-scale offset
    ]
}

fn place_everywhere(cases: &[Vector3<f64>], filler: &Vector3<f64>) -> Vec<Vector3<f64>> {
    // 8 copies of a block of 8 (hard case in lane l of block l) plus a 5-lane tail per case.
    let mut out = Vec::new();
    for c in cases {
        for l in 0..8 {
            for m in 0..8 {
                out.push(if m == l { *c } else { *filler });
            }
        }
    }
    for c in cases {
        out.extend([*filler, *c, *filler, *c, *c]);
    }
    // The total is a multiple of 8 plus 5·cases: keep a ragged tail.
    out.push(*cases.last().unwrap());
    out
}

#[test]
fn hard_cases_match_scalar_exactly() {
    let mut rng = stream(7, Purpose::SelfCheck, 3);
    let mut ks = vec![
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.0, -1.0, 0.0),
    ];
    ks.extend((0..3).map(|_| unit_vector(&mut rng)));
    for k in &ks {
        for s in [1.0f64, 20.0, 1e-30, 1e-60, 1e40, 1e60, 1e150, 1e-150] {
            let filler = random_p(&mut rng, s.log10() - 1.0, s.log10() + 1.0);
            let p = place_everywhere(&hard_cases(k, s), &filler);
            check_one_length(&p, k, s);
            // s = 0 on the same geometries: exactly zero, via the scalar path.
            check_one_length(&p, k, 0.0);
        }
        // Huge and tiny |p| at a unit run, and infinite and NaN inputs (the scalar gives
        // zero; the closed form's `ok` must reject them without a finiteness test).
        let p = place_everywhere(
            &[
                Vector3::new(1e200, -3e199, 1e198),
                Vector3::new(1e-200, 2e-201, 0.0),
                Vector3::new(1e46, 0.0, 0.0),
                Vector3::new(f64::INFINITY, 0.0, 1.0),
                Vector3::new(0.0, f64::NEG_INFINITY, 1.0),
                Vector3::new(f64::NAN, 0.0, 1.0),
                Vector3::new(0.3, f64::NAN, -0.2),
                Vector3::new(0.3, -0.1, f64::NAN),
            ],
            &Vector3::new(0.3, -0.4, 0.5),
        );
        check_one_length(&p, k, 1.0);
        check_one_length(&p, k, f64::INFINITY);
        check_one_length(&p, k, f64::NAN);
    }
}

#[test]
fn short_slices_take_the_tail_path() {
    let k = Vector3::new(0.0, 0.6, 0.8);
    for n in 0..8 {
        let p: Vec<Vector3<f64>> = (0..n)
            .map(|i| Vector3::new(i as f64 - 3.0, 1.0, -2.0))
            .collect();
        check_one_length(&p, &k, 2.5);
    }
}

#[test]
#[should_panic(expected = "slice lengths differ")]
fn mismatched_lengths_panic() {
    let k = Vector3::new(0.0, 0.0, 1.0);
    let a = [1.0; 8];
    let b = [1.0; 7];
    let (mut dx, mut dy, mut dz) = ([0.0; 8], [0.0; 8], [0.0; 8]);
    run_displacement_batch(&a, &b, &a, &k, 1.0, &mut dx, &mut dy, &mut dz);
}
