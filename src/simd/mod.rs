//! Explicit vector code for the hot loops, chosen at run time.
//!
//! stir is built for the default `x86_64` target, so the binary runs on any x86-64 CPU. The
//! hot loops (the far-field batch kernel, the engine's classification of runs against the
//! tracers' cube, the compaction of flagged lanes, the estimator's folds) are compiled three
//! times, and [`SimdPath::detect`] picks one when a pass object is built:
//! - [`SimdPath::Avx512`]: AVX-512F/BW/DQ/VL. The closed form runs on eight lanes at once in one
//!   512-bit register ([`Real`] for `F64x8`), flags are compacted with a 16-lane compress, and
//!   the surrounding loops are vectorized by the compiler with the same features;
//! - [`SimdPath::Avx2`]: the same eight-lane blocks in two 256-bit registers ([`Real`] for
//!   `F64x4x2`), flags compacted lane by lane, the surrounding loops vectorized by the compiler
//!   with AVX2;
//! - [`SimdPath::Portable`]: the same code for the baseline target (SSE2).
//!
//! The choice is made once per pass object, not per call: objects store their [`SimdPath`]
//! and route each pass through [`dispatch`], whose `match` is predictable. The environment
//! variable `STIR_SIMD` (`portable`, `avx2`, `avx512`) forces a path (a path the CPU lacks
//! falls back to the best one it has), so the tests run every path on one machine.
//!
//! Every operation is the IEEE operation of the scalar code (no fused multiply–add, no
//! approximate reciprocal), in the same order, so every path gives the same bits (pinned by
//! the batch-kernel tests, the engine's pair-by-pair test and the golden scenes).
//!
//! Why an explicit vector type for AVX-512: the batch kernel runs 1.1–1.15× faster in 512-bit
//! registers than in 256-bit ones, while compiling the estimator's folds for 512-bit vectors
//! made them up to 14% slower (see `docs/performance.md`). So the estimator uses the AVX2 path
//! even where AVX-512 exists ([`SimdPath::folds`]).

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};
use std::sync::OnceLock;

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;

#[cfg(target_arch = "x86_64")]
pub(crate) use avx2::{F64x4x2, M64x4x2};

#[cfg(target_arch = "x86_64")]
pub(crate) use avx512::F64x8;

/// Which compiled version of the hot loops runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SimdPath {
    /// Baseline target, lane by lane (SSE2 on x86-64).
    Portable,
    /// Explicit eight-lane blocks in two 256-bit registers, the rest of the code compiled with
    /// AVX2 and FMA enabled (no fused operations are generated, Rust never contracts
    /// `a * b + c`).
    Avx2,
    /// Explicit 512-bit blocks and AVX-512 compaction.
    Avx512,
}

impl SimdPath {
    /// Every path, slowest first.
    pub const ALL: [SimdPath; 3] = [SimdPath::Portable, SimdPath::Avx2, SimdPath::Avx512];

    /// Name written in `summary.csv`, `stir --version` and accepted by `STIR_SIMD`.
    pub fn name(self) -> &'static str {
        match self {
            SimdPath::Portable => "portable",
            SimdPath::Avx2 => "avx2",
            SimdPath::Avx512 => "avx512",
        }
    }

    /// The path named `s` (as [`SimdPath::name`] spells it).
    pub fn from_name(s: &str) -> Option<SimdPath> {
        SimdPath::ALL.into_iter().find(|p| p.name() == s)
    }

    /// Whether this CPU can run the path.
    pub fn available(self) -> bool {
        match self {
            SimdPath::Portable => true,
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => {
                is_x86_feature_detected!("avx2")
                    && is_x86_feature_detected!("fma")
                    && is_x86_feature_detected!("bmi1")
                    && is_x86_feature_detected!("bmi2")
                    && is_x86_feature_detected!("lzcnt")
                    && is_x86_feature_detected!("popcnt")
            }
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 => {
                SimdPath::Avx2.available()
                    && is_x86_feature_detected!("avx512f")
                    && is_x86_feature_detected!("avx512bw")
                    && is_x86_feature_detected!("avx512dq")
                    && is_x86_feature_detected!("avx512vl")
                    && is_x86_feature_detected!("avx512cd")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The fastest path this CPU has.
    pub fn best() -> SimdPath {
        SimdPath::ALL
            .into_iter()
            .rev()
            .find(|p| p.available())
            .unwrap_or(SimdPath::Portable)
    }

    /// The path to use: the best one this CPU has, or the one `STIR_SIMD` names if the CPU has
    /// it (a path it lacks falls back to the best). Detected once per process.
    pub fn detect() -> SimdPath {
        static PATH: OnceLock<SimdPath> = OnceLock::new();
        *PATH.get_or_init(|| {
            let best = SimdPath::best();
            match std::env::var("STIR_SIMD")
                .ok()
                .and_then(|s| SimdPath::from_name(s.trim()))
            {
                Some(p) if p.available() => p,
                _ => best,
            }
        })
    }

    /// The path for the estimator's folds: AVX-512 machines use the AVX2 build there, whose
    /// 256-bit loops measured faster than 512-bit ones (see the module docs).
    pub fn folds(self) -> SimdPath {
        match self {
            SimdPath::Avx512 => SimdPath::Avx2,
            p => p,
        }
    }
}

/// The vector blocks each path provides; the code between them is shared and generic.
pub(crate) trait Isa: Copy {
    /// Whether this path evaluates generic 8-lane blocks in one register ([`Isa::Wide`]).
    const WIDE: bool;

    /// Eight lanes in vector registers (`F64x8` for AVX-512, `F64x4x2` for AVX2; for the
    /// portable path `f64`, never used because [`Isa::WIDE`] is false).
    type Wide: Real<Mask = Self::WideMask>;
    /// Its lane mask.
    type WideMask: Copy;

    /// Load eight lanes.
    fn load(a: &[f64; 8]) -> Self::Wide;
    /// Store eight lanes.
    fn store(v: Self::Wide, a: &mut [f64; 8]);
    /// A mask as eight bits (lane `l` in bit `l`).
    fn bits(m: Self::WideMask) -> u8;

    /// The indices of the nonzero `flags` (0 or 1), ascending, into the front of `out`; returns
    /// how many (entries after those are overwritten with unspecified indices).
    fn compact(flags: &[u8], out: &mut [u32]) -> usize;

    /// Run `k` as its own function (not inlined into the caller), compiled for this path: for
    /// hot helpers whose inlining into a large caller measured slower (the engine's folds of
    /// the leaving lanes: 35% of an event at λ/L = 0.2 when inlined).
    fn call<K: Kernel>(k: K) -> K::Out;
}

/// The baseline path.
#[derive(Clone, Copy)]
pub(crate) struct Portable;
/// AVX2: explicit blocks in two 256-bit registers.
#[derive(Clone, Copy)]
pub(crate) struct Avx2;
/// Explicit AVX-512.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(crate) struct Avx512;

macro_rules! lane_by_lane_isa {
    ($t:ty, $call:expr) => {
        impl Isa for $t {
            const WIDE: bool = false;
            type Wide = f64;
            type WideMask = bool;
            #[inline(always)]
            fn load(a: &[f64; 8]) -> f64 {
                a[0]
            }
            #[inline(always)]
            fn store(v: f64, a: &mut [f64; 8]) {
                a[0] = v;
            }
            #[inline(always)]
            fn bits(m: bool) -> u8 {
                u8::from(m)
            }
            #[inline(always)]
            fn compact(flags: &[u8], out: &mut [u32]) -> usize {
                compact_tail(flags, 0, 0, out)
            }
            #[inline(always)]
            fn call<K: Kernel>(k: K) -> K::Out {
                $call(k)
            }
        }
    };
}
lane_by_lane_isa!(Portable, run_portable);
// Off x86-64 there is no AVX2 code: the path is never available, and `Avx2` is the portable
// code.
#[cfg(not(target_arch = "x86_64"))]
lane_by_lane_isa!(Avx2, run_portable);

#[cfg(target_arch = "x86_64")]
impl Isa for Avx2 {
    const WIDE: bool = true;
    type Wide = F64x4x2;
    type WideMask = M64x4x2;
    #[inline(always)]
    fn load(a: &[f64; 8]) -> F64x4x2 {
        F64x4x2::load(a)
    }
    #[inline(always)]
    fn store(v: F64x4x2, a: &mut [f64; 8]) {
        v.store(a)
    }
    #[inline(always)]
    fn bits(m: M64x4x2) -> u8 {
        m.bits()
    }
    #[inline(always)]
    fn compact(flags: &[u8], out: &mut [u32]) -> usize {
        compact_tail(flags, 0, 0, out)
    }
    #[inline(always)]
    fn call<K: Kernel>(k: K) -> K::Out {
        // SAFETY: `Avx2` code only runs inside `dispatch`'s AVX2 branch, on a CPU that has
        // these features.
        unsafe { run_avx2(k) }
    }
}

#[cfg(target_arch = "x86_64")]
impl Isa for Avx512 {
    const WIDE: bool = true;
    type Wide = F64x8;
    type WideMask = u8;
    #[inline(always)]
    fn load(a: &[f64; 8]) -> F64x8 {
        F64x8::load(a)
    }
    #[inline(always)]
    fn store(v: F64x8, a: &mut [f64; 8]) {
        v.store(a)
    }
    #[inline(always)]
    fn bits(m: u8) -> u8 {
        m
    }
    #[inline(always)]
    fn compact(flags: &[u8], out: &mut [u32]) -> usize {
        assert!(
            out.len() >= flags.len(),
            "compact: `out` shorter than `flags`"
        );
        let (n, done) = avx512::compact_blocks(flags, out);
        compact_tail(&flags[done..], done, n, out)
    }
    #[inline(always)]
    fn call<K: Kernel>(k: K) -> K::Out {
        // SAFETY: `Avx512` code only runs inside `dispatch`'s AVX-512 branch, on a CPU that
        // has these features.
        unsafe { run_avx512(k) }
    }
}

/// A piece of hot code compiled once per [`SimdPath`]: [`dispatch`] runs `run::<I>` inside a
/// function compiled with that path's CPU features, so everything `run` inlines (mark the
/// callees `#[inline(always)]`) is compiled with them too.
pub(crate) trait Kernel {
    /// What the code returns.
    type Out;
    /// The code, generic over the path's vector blocks.
    fn run<I: Isa>(self) -> Self::Out;
}

/// Run `k` on `path`. `path` must be [`SimdPath::available`] (every [`SimdPath`] a pass object
/// holds comes from [`SimdPath::detect`], [`SimdPath::best`] or a checked choice); an
/// unavailable path runs the portable code instead, so this is safe for any input.
#[inline(always)]
pub(crate) fn dispatch<K: Kernel>(path: SimdPath, k: K) -> K::Out {
    match path {
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx512 if available_cached(SimdPath::Avx512) => {
            // SAFETY: the CPU has every feature `run_avx512` enables (checked just above).
            unsafe { run_avx512(k) }
        }
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx2 if available_cached(SimdPath::Avx2) => {
            // SAFETY: as above, for `run_avx2`.
            unsafe { run_avx2(k) }
        }
        _ => run_portable(k),
    }
}

#[inline(never)]
fn run_portable<K: Kernel>(k: K) -> K::Out {
    k.run::<Portable>()
}

/// [`SimdPath::available`] behind a cache (one relaxed load per call).
#[inline(always)]
fn available_cached(p: SimdPath) -> bool {
    static AVX2: OnceLock<bool> = OnceLock::new();
    static AVX512: OnceLock<bool> = OnceLock::new();
    match p {
        SimdPath::Portable => true,
        SimdPath::Avx2 => *AVX2.get_or_init(|| SimdPath::Avx2.available()),
        SimdPath::Avx512 => *AVX512.get_or_init(|| SimdPath::Avx512.available()),
    }
}

// `inline(never)`: these are the functions the paths' code is compiled in; nested calls
// through `Isa::call` stay separate functions, as they would be without dispatch.
#[cfg(target_arch = "x86_64")]
#[inline(never)]
#[target_feature(
    enable = "avx512f,avx512bw,avx512dq,avx512vl,avx512cd,avx2,fma,bmi1,bmi2,lzcnt,popcnt"
)]
unsafe fn run_avx512<K: Kernel>(k: K) -> K::Out {
    k.run::<Avx512>()
}

#[cfg(target_arch = "x86_64")]
#[inline(never)]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
unsafe fn run_avx2<K: Kernel>(k: K) -> K::Out {
    k.run::<Avx2>()
}

/// Numbers the closed form is written in: `f64`, or a vector of `f64` lanes with a lane mask.
pub(crate) trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The result of a comparison: `bool`, or one bit per lane.
    type Mask: Copy
        + BitAnd<Output = Self::Mask>
        + BitOr<Output = Self::Mask>
        + Not<Output = Self::Mask>;
    fn splat(x: f64) -> Self;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    /// `self > o` (false when either is NaN).
    fn gt(self, o: Self) -> Self::Mask;
    /// The smaller of the two as [`f64::min`] takes it: a NaN operand gives the other.
    fn min(self, o: Self) -> Self;
    /// `self ≤ o` (false when either is NaN).
    fn le(self, o: Self) -> Self::Mask;
    /// `self < o` (false when either is NaN).
    fn lt(self, o: Self) -> Self::Mask;
    /// `self == o` (false when either is NaN).
    fn eq(self, o: Self) -> Self::Mask;
    /// Whether `self` is NaN.
    fn is_nan(self) -> Self::Mask;
    /// `self ≥ o` (false when either is NaN).
    fn ge(self, o: Self) -> Self::Mask;
    /// `self ≠ o` (true when either is NaN).
    fn ne(self, o: Self) -> Self::Mask;
    /// `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// The larger of the two. `f64` follows [`f64::max`] (a NaN operand gives the other); a
    /// vector lane gives `o` when either is NaN (`maxpd`). They agree whenever `o` is not NaN,
    /// as in `segment_min_dist_sq_of` (`o = 0`); where `o` may be NaN (the kernel's scale
    /// window, `o = s²`), a NaN input also makes `r_min` NaN and fails the lane whatever this
    /// returns.
    fn max(self, o: Self) -> Self;
    /// [`f64::clamp`]'s arithmetic: `lo` below `lo`, `hi` above `hi`, NaN stays NaN.
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        let x = Self::select(self.lt(lo), lo, self);
        Self::select(x.gt(hi), hi, x)
    }
}

impl Real for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline(always)]
    fn gt(self, o: f64) -> bool {
        self > o
    }
    #[inline(always)]
    fn min(self, o: f64) -> f64 {
        f64::min(self, o)
    }
    #[inline(always)]
    fn le(self, o: f64) -> bool {
        self <= o
    }
    #[inline(always)]
    fn ge(self, o: f64) -> bool {
        self >= o
    }
    #[inline(always)]
    fn lt(self, o: f64) -> bool {
        self < o
    }
    #[inline(always)]
    fn eq(self, o: f64) -> bool {
        self == o
    }
    #[inline(always)]
    fn is_nan(self) -> bool {
        f64::is_nan(self)
    }
    #[inline(always)]
    fn ne(self, o: f64) -> bool {
        self != o
    }
    #[inline(always)]
    fn select(m: bool, a: f64, b: f64) -> f64 {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn max(self, o: f64) -> f64 {
        f64::max(self, o)
    }
}

/// The indices of the nonzero `flags` (0 or 1), ascending, into the front of `out`, on `path`;
/// returns how many. Entries of `out` after those are overwritten with unspecified indices. Pass
/// objects call [`Isa::compact`] inside their own dispatched pass; this entry serves the tests.
///
/// # Panics
/// If `out` is shorter than `flags`.
#[cfg(test)]
pub(crate) fn compact_on(path: SimdPath, flags: &[u8], out: &mut [u32]) -> usize {
    struct Op<'a>(&'a [u8], &'a mut [u32]);
    impl Kernel for Op<'_> {
        type Out = usize;
        #[inline(always)]
        fn run<I: Isa>(self) -> usize {
            I::compact(self.0, self.1)
        }
    }
    assert!(
        out.len() >= flags.len(),
        "compact: `out` shorter than `flags`"
    );
    dispatch(path, Op(flags, out))
}

/// The compaction's scalar loop from flag `done` on, with `n` indices already written: an
/// unconditional store and a conditional advance, so no branch to mispredict.
#[inline(always)]
pub(crate) fn compact_tail(flags: &[u8], done: usize, mut n: usize, out: &mut [u32]) -> usize {
    if flags.is_empty() {
        return n;
    }
    let last = out.len() - 1;
    for (i, &f) in flags.iter().enumerate() {
        out[n.min(last)] = (done + i) as u32;
        n += usize::from(f);
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The vector blocks and the scalar tail together give the ascending set indices, for
    /// every length around the block size and flag densities from none to all, on every path
    /// this CPU has.
    #[test]
    fn compact_lists_the_set_flags_in_order() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for path in SimdPath::ALL.into_iter().filter(|p| p.available()) {
            for len in (0..70).chain([255, 256, 257, 1000]) {
                for density in [0u64, 1, 3, 8] {
                    let flags: Vec<u8> = (0..len)
                        .map(|_| {
                            state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
                            u8::from((state >> 60) < 2 * density)
                        })
                        .collect();
                    let want: Vec<u32> = (0..len as u32)
                        .filter(|&i| flags[i as usize] == 1)
                        .collect();
                    let mut out = vec![u32::MAX; len];
                    let n = compact_on(path, &flags, &mut out);
                    assert_eq!(
                        &out[..n],
                        &want[..],
                        "{path:?} len {len}, density {density}"
                    );
                }
            }
        }
    }

    #[test]
    fn names_round_trip_and_portable_is_always_available() {
        for p in SimdPath::ALL {
            assert_eq!(SimdPath::from_name(p.name()), Some(p));
        }
        assert!(SimdPath::Portable.available());
        assert!(SimdPath::detect().available());
        assert!(SimdPath::best().available());
    }
}
