//! Far-field (stresslet) kernel: the velocity of a force-dipole swimmer and the closed-form
//! displacement of a fixed tracer by one straight run.
//!
//! # Conventions
//! Every function here takes the **swimmer's position relative to the tracer**,
//! `p = x_swimmer − x_tracer`, and the unit swimming direction `k`. The paper (and
//! `shared/docs/physics.md`) write `r = x_tracer − x_swimmer = −p`; because `A_k` is even,
//! `A_k(r) = A_k(−r)`, so the displacement formula is the same in either variable. During a run
//! of length `s` the swimmer moves `p → p + s k`.
//!
//! Results are in units of `κ/V`: multiply by `κ/V` (length², > 0 for pushers) to get a length.
//!
//! # Formula
//! `Δ = (κ/V) [A_k(p_f) − A_k(p_i)]`, `A_k(p) = k·J(p) = (k + p̂ (k·p̂)) / |p|`.
//! The paper's eq. (5) carries a minus sign; with eq. (1) as the velocity the plus sign here is
//! the one that matches quadrature of the velocity field (pinned by a test).
//!
//! # Conditioning
//! The naive difference `A_k(p_f) − A_k(p_i)` loses `log10(|p|/s)` digits for short runs. We
//! split `p = b + z k` (impact vector `b ⊥ k`, axial coordinate `z`; `b` is the same at both
//! ends), so `A_k = k G(z) + b H(z)` with `G = 1/r + z²/r³`, `H = z/r³`, and write the
//! differences `G_f − G_i`, `H_f − H_i` with the factor `s` taken out analytically. The algebra
//! is anchored at the end nearer the tracer so that neither very long runs nor runs that end
//! close to the tracer cancel. The remaining cancellation is the physical zero of the dipole
//! field on its nodal cone `3 cos²θ = 1`, where the first-order displacement vanishes.

use nalgebra::{Matrix3, Vector3};

use crate::simd::{dispatch, Isa, Kernel, Real, SimdPath};

/// Radii below this (relative to the run's length scale) are treated as the tracer itself:
/// `A_k(0) := 0`, so a run end exactly at the tracer never emits NaN or inf. Such a run is a
/// near pass that the caller excludes or integrates separately. (1e-150, not smaller: the
/// checks compare `|p|²` with `R_ZERO²`, which must not underflow to zero.)
const R_ZERO: f64 = 1e-150;

/// With the scale `max(|p|, s)` inside `[SCALE_LO, SCALE_HI]` the closed form neither
/// overflows nor loses digits to subnormals (it forms `r⁷ ≤ (3·10⁴⁰)⁷`, and
/// `r_min³ r_max⁴ ≥ 10⁻⁶⁰ (10⁻³⁰/2)⁷` on the lanes it accepts), so the rescaling path is
/// skipped.
const SCALE_LO: f64 = 1e-30;
const SCALE_HI: f64 = 1e40;

/// Stresslet velocity per unit dipole strength, `v/κ = (3 cos²θ − 1) r̂ / r²`, at the tracer, for
/// a swimmer at relative position `p = x_swimmer − x_tracer` swimming along unit `k`.
/// `r = −p` points from the swimmer to the tracer and `cos θ = k·r̂`. Units: 1/length².
/// Returns zero at `p = 0`.
#[inline]
pub fn stresslet_velocity(p: &Vector3<f64>, k: &Vector3<f64>) -> Vector3<f64> {
    let r2 = p.norm_squared();
    if r2 < R_ZERO * R_ZERO {
        return Vector3::zeros();
    }
    let r = r2.sqrt();
    let c = -k.dot(p) / r;
    // r̂ = −p/r; divide by r and r² separately so that r³ cannot underflow to zero.
    (p / r) * (-(3.0 * c * c - 1.0) / r2)
}

/// [`stresslet_velocity`] in the form of one lane of a pass over tracers (time stepping's pair
/// loop, `crate::timestep`): `v/κ = (1 − 3 (k·p)²/|p|²) p / |p|³` (1/length²) for the swimmer
/// at `p = x_swimmer − x_tracer` along unit `k`, the same field written without `r̂`.
/// Straight-line arithmetic with one select, so that a loop of lanes vectorizes. Zero when
/// `|p|² ≤ cut2` (a cut-off radius², length²) and when `|p| < 1e-150`, never NaN for finite
/// input.
#[inline(always)]
pub fn stresslet_velocity_lane(
    px: f64,
    py: f64,
    pz: f64,
    k: (f64, f64, f64),
    cut2: f64,
) -> (f64, f64, f64) {
    let r2 = px * px + py * py + pz * pz;
    let kp = k.0 * px + k.1 * py + k.2 * pz;
    let inv2 = 1.0 / r2;
    let f = (1.0 - 3.0 * kp * kp * inv2) * inv2 * inv2.sqrt();
    // A select, not a product: the lanes it rejects may hold ∞ or NaN.
    let f = if r2 > cut2 && r2 >= R_ZERO * R_ZERO {
        f
    } else {
        0.0
    };
    (f * px, f * py, f * pz)
}

/// `A_k(p) = (k + p̂ (k·p̂)) / |p|`, the Oseen tensor contracted with `k`. Units: 1/length.
/// Even in `p`. Returns zero for `|p| < 1e-150` (the `R_ZERO` threshold).
#[inline]
// `!(r2 >= …)` on purpose: NaN takes the zero branch.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub fn a_k(p: &Vector3<f64>, k: &Vector3<f64>) -> Vector3<f64> {
    let r2 = p.norm_squared();
    if !(r2 >= R_ZERO * R_ZERO) {
        return Vector3::zeros();
    }
    let r = r2.sqrt();
    let inv_r = 1.0 / r;
    (k + p * (k.dot(p) / r2)) * inv_r
}

/// `∂A_k/∂p` (1/length², as a matrix `[a][b] = ∂A_k^a/∂p^b`) of [`a_k`]:
/// `(−k p̂ᵀ + (k·p̂) I + p̂ kᵀ − 3 (k·p̂) p̂ p̂ᵀ) / |p|²`; zero where [`a_k`] is. Its operator norm
/// is at most `3/|p|²` (the antisymmetric part has norm `sin θ`, the symmetric one `2|cos θ|`).
pub fn a_k_gradient(p: &Vector3<f64>, k: &Vector3<f64>) -> Matrix3<f64> {
    let r2 = p.norm_squared();
    if !r2.is_finite() || r2 < R_ZERO * R_ZERO {
        return Matrix3::zeros();
    }
    let u = p / r2.sqrt();
    let c = k.dot(&u);
    (-k * u.transpose() + Matrix3::identity() * c + u * k.transpose()
        - u * u.transpose() * (3.0 * c))
        / r2
}

/// `∂/∂p` of [`run_displacement`] (1/length), `∇A_k(p + s k) − ∇A_k(p)` ([`a_k_gradient`]).
pub fn run_displacement_gradient(p: &Vector3<f64>, k: &Vector3<f64>, s: f64) -> Matrix3<f64> {
    a_k_gradient(&(p + k * s), k) - a_k_gradient(p, k)
}

/// Displacement of a fixed tracer, in units of `κ/V`, by a straight run of length `s ≥ 0`
/// (length) that starts at `p` (swimmer relative to tracer) along unit `k`:
/// `A_k(p + s k) − A_k(p)`.
///
/// Accurate to a few ulps of `|Δ|` for every ratio `s/|p|` (tested from 1e-12 to 1e6), away from
/// the dipole's nodal cone. Finite for every finite input.
#[inline]
// `!(m > 0.0)` on purpose: NaN takes the zero branch.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub fn run_displacement(p: &Vector3<f64>, k: &Vector3<f64>, s: f64) -> Vector3<f64> {
    // The closed form runs out of line, compiled for the vector path this CPU has (the same
    // bits on every path).
    match SimdPath::detect() {
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx512 => run_displacement_on::<crate::simd::Avx512>(p, k, s),
        SimdPath::Avx2 => run_displacement_on::<crate::simd::Avx2>(p, k, s),
        _ => run_displacement_on::<crate::simd::Portable>(p, k, s),
    }
}

/// [`run_displacement`] inside code compiled for vector path `I`: its out-of-line closed form
/// is compiled for `I` too.
#[inline(always)]
// `!(m > 0.0)` on purpose: NaN takes the zero branch.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub(crate) fn run_displacement_on<I: Isa>(
    p: &Vector3<f64>,
    k: &Vector3<f64>,
    s: f64,
) -> Vector3<f64> {
    let m = p.amax().max(s);
    if !(m > 0.0) || !m.is_finite() {
        return Vector3::zeros();
    }
    if in_window(p.norm_squared(), s) {
        struct Scaled<'a>(&'a Vector3<f64>, &'a Vector3<f64>, f64);
        impl Kernel for Scaled<'_> {
            type Out = Vector3<f64>;
            #[inline(always)]
            fn run<J: Isa>(self) -> Vector3<f64> {
                run_displacement_scaled(self.0, self.1, self.2)
            }
        }
        I::call(Scaled(p, k, s))
    } else {
        // A_k is homogeneous of degree −1: Δ(p, s) = Δ(p/m, s/m) / m.
        let inv = 1.0 / m;
        let d = run_displacement_scaled(&(p * inv), k, s * inv) * inv;
        d.map(|x| if x.is_finite() { x } else { 0.0 })
    }
}

/// The closed form for moderately scaled inputs (`max(|p|, s)` in `[1e-30, 1e40]`, [`in_window`]).
#[inline(always)]
fn run_displacement_scaled(p: &Vector3<f64>, k: &Vector3<f64>, s: f64) -> Vector3<f64> {
    // One formula for the scalar and the batch kernels: `lane` is the closed form.
    let (dx, dy, dz, ok) = lane(p.x, p.y, p.z, k.x, k.y, k.z, s);
    if ok {
        return Vector3::new(dx, dy, dz);
    }
    if s == 0.0 {
        return Vector3::zeros();
    }
    // A run end (relatively) at the tracer: the near end dominates by ≥ 1e20, so the direct
    // difference is exact to rounding.
    a_k(&(p + k * s), k) - a_k(p, k)
}

/// Whether the scale `max(|p|, s)` (from `|p|²` and `s`) lies in `[SCALE_LO, SCALE_HI]`,
/// where the closed form needs no rescaling. Squares, so that `lane` reuses its `|p|²`.
#[inline(always)]
fn in_window<T: Real>(p2: T, s: T) -> T::Mask {
    let m = p2.max(s * s);
    T::splat(SCALE_LO * SCALE_LO).le(m) & m.le(T::splat(SCALE_HI * SCALE_HI))
}

/// Lanes per block of the batch kernels: one AVX-512 register of `f64` (two AVX2 registers).
const LANES: usize = 8;

/// One lane of the closed form (the module docs derive it) in `f64`: [`lane_of`], used by
/// the scalar [`run_displacement`] and the periodic piece sums of `run::run_effect`.
/// Returns `(Δx, Δy, Δz, ok)`; `ok` is false when the scalar path must decide: the scale
/// `max(|p|, s)` outside `[SCALE_LO, SCALE_HI]`, `s = 0`, a run end (relatively) at the tracer
/// (`r_min < 1e-20 r_max`), or NaN or ∞ in the inputs.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn lane(
    px: f64,
    py: f64,
    pz: f64,
    kx: f64,
    ky: f64,
    kz: f64,
    s: f64,
) -> (f64, f64, f64, bool) {
    lane_of(px, py, pz, kx, ky, kz, s)
}

/// The closed form, the only copy of the formula, in any [`Real`]: `f64` for one lane, or a
/// vector of lanes for the batch kernels (each vector lane equals the `f64` result bit for
/// bit). Straight-line arithmetic with selects, so that a block of `f64` lanes also
/// vectorizes by itself. Returns `(Δx, Δy, Δz, ok)` as [`lane`] does, `ok` per lane.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn lane_of<T: Real>(px: T, py: T, pz: T, kx: T, ky: T, kz: T, s: T) -> (T, T, T, T::Mask) {
    let zi = kx * px + ky * py + kz * pz;
    let zf = zi + s;
    let bx = px - kx * zi;
    let by = py - ky * zi;
    let bz = pz - kz * zi;
    let b2 = bx * bx + by * by + bz * bz;
    let ri2 = px * px + py * py + pz * pz;
    let rf2 = b2 + zf * zf;
    let ri = ri2.sqrt();
    let rf = rf2.sqrt();
    let near_i = ri.le(rf);
    let rmin = T::select(near_i, ri, rf);
    let rmax = T::select(near_i, rf, ri);
    let sigma = zi + zf;
    let sum = ri + rf;
    let cube = ri2 * ri * rf2 * rf;
    // One division for both reciprocals `1/(r_i + r_f)` and `1/(r_i³ r_f³)`: divisions (with
    // the two square roots) dominate the lane's cost, and this costs one extra rounding.
    let t = T::splat(1.0) / (cube * sum);
    let inv_sum = t * cube;
    let w = t * sum;
    let q = ri2 + ri * rf + rf2;
    let ra = rmin;
    let za = T::select(near_i, zi, zf);
    let ra3 = ra * ra * ra;
    let dg = s * sigma * w * (ra3 - (za * za * q + ri2 * rf2) * inv_sum);
    let dh = s * w * (ra3 - za * sigma * q * inv_sum);
    // These three tests make the result finite, so it needs no finiteness test of its own
    // (which cost 6 of the lane's ~85 operations):
    // - inside the scale window, with `r_min ≥ 1e-20 r_max`, nothing overflows or underflows
    //   (the bounds at `SCALE_LO`);
    // - a NaN anywhere in `p`, `k` or `s` reaches `r_f` (through `z_f` or `b`), which makes
    //   `r_min` or `r_max` NaN and the `r_min` test false (NaN fails every comparison; `max`
    //   in `m` may skip a NaN, this test does not); an infinite `p` or `s` fails the window,
    //   an infinite `k` makes `r_max` infinite or NaN and fails the `r_min` test.
    let ok = in_window(ri2, s) & s.ne(T::splat(0.0)) & rmin.ge(T::splat(1e-20) * rmax);
    (kx * dg + bx * dh, ky * dg + by * dh, kz * dg + bz * dh, ok)
}

/// One block of [`LANES`] lanes of the closed form on vector path `I`: in one register of
/// eight lanes where the path has one ([`Isa::WIDE`], AVX-512: [`block_wide`]), else lane by
/// lane ([`block_lanes`]). Returns each lane's `ok` as bit `l` of the mask. `I::WIDE` is a
/// constant, so the branch is resolved at compile time.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn kernel_block<I: Isa>(
    px: &[f64; LANES],
    py: &[f64; LANES],
    pz: &[f64; LANES],
    k: (f64, f64, f64),
    s: &[f64; LANES],
    dx: &mut [f64; LANES],
    dy: &mut [f64; LANES],
    dz: &mut [f64; LANES],
) -> u8 {
    if I::WIDE {
        block_wide::<I>(px, py, pz, k, s, dx, dy, dz)
    } else {
        block_lanes(px, py, pz, k, s, dx, dy, dz)
    }
}

/// One block of [`LANES`] lanes of the closed form into `dx, dy, dz`, lane by lane in `f64`
/// (the compiler vectorizes the loop); returns each lane's `ok` as bit `l` of the mask.
/// The block of the portable and AVX2 paths.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn block_lanes(
    px: &[f64; LANES],
    py: &[f64; LANES],
    pz: &[f64; LANES],
    (kx, ky, kz): (f64, f64, f64),
    s: &[f64; LANES],
    dx: &mut [f64; LANES],
    dy: &mut [f64; LANES],
    dz: &mut [f64; LANES],
) -> u8 {
    let mut ok = 0u8;
    for l in 0..LANES {
        let (x, y, z, good) = lane(px[l], py[l], pz[l], kx, ky, kz, s[l]);
        dx[l] = x;
        dy[l] = y;
        dz[l] = z;
        ok |= u8::from(good) << l;
    }
    ok
}

/// [`block_lanes`] in one vector register of eight lanes ([`Isa::Wide`], AVX-512): the same
/// formula ([`lane_of`]), the same bits.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn block_wide<I: Isa>(
    px: &[f64; LANES],
    py: &[f64; LANES],
    pz: &[f64; LANES],
    (kx, ky, kz): (f64, f64, f64),
    s: &[f64; LANES],
    dx: &mut [f64; LANES],
    dy: &mut [f64; LANES],
    dz: &mut [f64; LANES],
) -> u8 {
    let (x, y, z, good) = lane_of(
        I::load(px),
        I::load(py),
        I::load(pz),
        I::Wide::splat(kx),
        I::Wide::splat(ky),
        I::Wide::splat(kz),
        I::load(s),
    );
    I::store(x, dx);
    I::store(y, dy);
    I::store(z, dz);
    I::bits(good)
}

/// The scalar path for one lane of a batch.
#[inline(never)]
#[cold]
fn lane_scalar(px: f64, py: f64, pz: f64, k: &Vector3<f64>, s: f64) -> Vector3<f64> {
    run_displacement(&Vector3::new(px, py, pz), k, s)
}

/// One block of [`LANES`] lanes of [`batch_with`]: lane `l` is the run
/// `p_l → p_l + s[l] k` (`p = [px, py, pz]`, length), its displacement (units of `κ/V`) into
/// `d = [dx, dy, dz]`, equal to [`run_displacement`]'s (the lanes the closed form does not
/// accept are recomputed by it).
#[inline(always)]
pub(crate) fn block_on<I: Isa>(
    p: [&[f64; LANES]; 3],
    k: &Vector3<f64>,
    s: &[f64; LANES],
    d: [&mut [f64; LANES]; 3],
) {
    let [px, py, pz] = p;
    let [dx, dy, dz] = d;
    let ok = kernel_block::<I>(px, py, pz, (k.x, k.y, k.z), s, dx, dy, dz);
    if ok != u8::MAX {
        for l in 0..LANES {
            if ok & (1 << l) == 0 {
                let r = lane_scalar(px[l], py[l], pz[l], k, s[l]);
                dx[l] = r.x;
                dy[l] = r.y;
                dz[l] = r.z;
            }
        }
    }
}

/// Batch form of [`run_displacement`] for many tracers and runs sharing a direction `k`
/// (unit), structure of arrays: lane `i` is the run `p_i → p_i + s_i k` with
/// `p_i = (px[i], py[i], pz[i])` (swimmer relative to tracer, length) and length
/// `s_i = s(i)` (length, ≥ 0). Writes `A_k(p_i + s_i k) − A_k(p_i)` (units of `κ/V`, 1/length)
/// to `(dx[i], dy[i], dz[i])`.
///
/// Blocks of [`LANES`] lanes run the closed form branch-free; lanes the closed form does not
/// accept (see [`lane`]) are recomputed by [`run_displacement`], so every lane equals the
/// scalar result.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn batch_with<I: Isa>(
    px: &[f64],
    py: &[f64],
    pz: &[f64],
    k: &Vector3<f64>,
    s: impl Fn(usize) -> f64,
    dx: &mut [f64],
    dy: &mut [f64],
    dz: &mut [f64],
) {
    let n = px.len();
    assert!(
        py.len() == n && pz.len() == n && dx.len() == n && dy.len() == n && dz.len() == n,
        "run_displacement_batch: slice lengths differ"
    );
    let blocks = n / LANES;
    for c in 0..blocks {
        let o = c * LANES;
        let bpx: &[f64; LANES] = px[o..o + LANES].try_into().unwrap();
        let bpy: &[f64; LANES] = py[o..o + LANES].try_into().unwrap();
        let bpz: &[f64; LANES] = pz[o..o + LANES].try_into().unwrap();
        let bdx: &mut [f64; LANES] = (&mut dx[o..o + LANES]).try_into().unwrap();
        let bdy: &mut [f64; LANES] = (&mut dy[o..o + LANES]).try_into().unwrap();
        let bdz: &mut [f64; LANES] = (&mut dz[o..o + LANES]).try_into().unwrap();
        let mut sl = [0.0; LANES];
        for (l, v) in sl.iter_mut().enumerate() {
            *v = s(o + l);
        }
        block_on::<I>([bpx, bpy, bpz], k, &sl, [bdx, bdy, bdz]);
    }
    for i in blocks * LANES..n {
        let d = run_displacement(&Vector3::new(px[i], py[i], pz[i]), k, s(i));
        dx[i] = d.x;
        dy[i] = d.y;
        dz[i] = d.z;
    }
}

/// Batch form of [`run_displacement`] for many tracers and one run `(k, s)`, structure of
/// arrays in and out: lane `i` has `p_i = (px[i], py[i], pz[i])` (swimmer relative to tracer
/// `i`, length) and receives `Δ_i = A_k(p_i + s k) − A_k(p_i)` (units of `κ/V`) in
/// `(dx[i], dy[i], dz[i])`. `k` is a unit vector, `s ≥ 0` a length.
///
/// Equal to [`run_displacement`] lane by lane (the same operations in the same order; lanes
/// that need the rescaled, near-tracer or `s = 0` paths are recomputed by it). Runs on the
/// vector path [`SimdPath::detect`] chose ([`run_displacement_batch_on`] takes one).
///
/// # Panics
/// If the six slices do not all have the same length.
#[allow(clippy::too_many_arguments)]
pub fn run_displacement_batch(
    px: &[f64],
    py: &[f64],
    pz: &[f64],
    k: &Vector3<f64>,
    s: f64,
    dx: &mut [f64],
    dy: &mut [f64],
    dz: &mut [f64],
) {
    run_displacement_batch_on(SimdPath::detect(), px, py, pz, k, s, dx, dy, dz);
}

/// [`run_displacement_batch`] on the vector path `path` (every path gives the same bits).
#[allow(clippy::too_many_arguments)]
pub fn run_displacement_batch_on(
    path: SimdPath,
    px: &[f64],
    py: &[f64],
    pz: &[f64],
    k: &Vector3<f64>,
    s: f64,
    dx: &mut [f64],
    dy: &mut [f64],
    dz: &mut [f64],
) {
    struct Op<'a> {
        p: [&'a [f64]; 3],
        k: &'a Vector3<f64>,
        s: f64,
        d: [&'a mut [f64]; 3],
    }
    impl Kernel for Op<'_> {
        type Out = ();
        #[inline(always)]
        fn run<I: Isa>(self) {
            let [px, py, pz] = self.p;
            let [dx, dy, dz] = self.d;
            let s = self.s;
            batch_with::<I>(px, py, pz, self.k, |_| s, dx, dy, dz);
        }
    }
    dispatch(
        path,
        Op {
            p: [px, py, pz],
            k,
            s,
            d: [dx, dy, dz],
        },
    );
}

/// [`run_displacement_batch`] with one run length per lane: lane `i` is the run
/// `p_i → p_i + s[i] k` (`s[i] ≥ 0`, length). Equal to [`run_displacement`] lane by lane.
///
/// # Panics
/// If the seven slices do not all have the same length.
#[allow(clippy::too_many_arguments)]
pub fn run_displacement_batch_lengths(
    px: &[f64],
    py: &[f64],
    pz: &[f64],
    k: &Vector3<f64>,
    s: &[f64],
    dx: &mut [f64],
    dy: &mut [f64],
    dz: &mut [f64],
) {
    run_displacement_batch_lengths_on(SimdPath::detect(), px, py, pz, k, s, dx, dy, dz);
}

/// [`run_displacement_batch_lengths`] on the vector path `path` (every path gives the same
/// bits).
///
/// # Panics
/// If the seven slices do not all have the same length.
#[allow(clippy::too_many_arguments)]
pub fn run_displacement_batch_lengths_on(
    path: SimdPath,
    px: &[f64],
    py: &[f64],
    pz: &[f64],
    k: &Vector3<f64>,
    s: &[f64],
    dx: &mut [f64],
    dy: &mut [f64],
    dz: &mut [f64],
) {
    assert!(
        s.len() == px.len(),
        "run_displacement_batch_lengths: slice lengths differ"
    );
    struct Op<'a> {
        p: [&'a [f64]; 3],
        k: &'a Vector3<f64>,
        s: &'a [f64],
        d: [&'a mut [f64]; 3],
    }
    impl Kernel for Op<'_> {
        type Out = ();
        #[inline(always)]
        fn run<I: Isa>(self) {
            let [px, py, pz] = self.p;
            let [dx, dy, dz] = self.d;
            let s = self.s;
            batch_with::<I>(px, py, pz, self.k, |i| s[i], dx, dy, dz);
        }
    }
    dispatch(
        path,
        Op {
            p: [px, py, pz],
            k,
            s,
            d: [dx, dy, dz],
        },
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_run_is_zero_and_end_at_tracer_is_finite() {
        let k = Vector3::new(0.0, 0.0, 1.0);
        let p = Vector3::new(0.3, -0.2, 0.1);
        assert_eq!(run_displacement(&p, &k, 0.0), Vector3::zeros());
        // run ends exactly at the tracer
        let p = Vector3::new(0.0, 0.0, -2.0);
        let d = run_displacement(&p, &k, 2.0);
        assert!(d.iter().all(|x| x.is_finite()));
        // run starts at the tracer
        let d = run_displacement(&Vector3::zeros(), &k, 2.0);
        assert!(d.iter().all(|x| x.is_finite()));
    }

    /// The gradient against fourth-order central differences of `run_displacement`, and
    /// its bound `3/|p|²` per end.
    #[test]
    fn run_displacement_gradient_matches_finite_differences() {
        let k = Vector3::new(0.48, -0.6, 0.64);
        for (p, s) in [
            (Vector3::new(3.0, -2.0, 1.5), 7.0),
            (Vector3::new(-0.4, 0.9, 0.2), 0.5),
            (Vector3::new(30.0, 10.0, -5.0), 100.0),
        ] {
            let g = run_displacement_gradient(&p, &k, s);
            let h = 1e-3 * p.norm();
            for b in 0..3 {
                let mut e = Vector3::zeros();
                e[b] = h;
                let f = |t: f64| run_displacement(&(p + e * t), &k, s);
                let d = (f(-2.0) - f(-1.0) * 8.0 + f(1.0) * 8.0 - f(2.0)) / (12.0 * h);
                for a in 0..3 {
                    // Truncation ~h⁴ |∂⁵A| ~ (h/|p|)⁴/|p|² relative, far below 1e-6 here.
                    assert!((g[(a, b)] - d[a]).abs() <= 1e-6 * g.norm(), "{p:?} {a}{b}");
                }
            }
            let q = p + k * s;
            let bound = 3.0 / p.norm_squared() + 3.0 / q.norm_squared();
            let op = g.svd(false, false).singular_values.max();
            assert!(op <= bound * (1.0 + 1e-12), "{g} {bound}");
        }
    }
}
