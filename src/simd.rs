//! Vectorised numerics shared by the learners.
//!
//! - [`Lanes`]: eight f64 lanes with the handful of operations the kernels
//!   need, on three backends: [`Avx512`] (one register), [`Avx2`] (two) and
//!   [`Scalar`] (an array). Every lane sees the same IEEE operations in the
//!   same order on every backend, so a kernel written once against `Lanes`
//!   gives the same bits whichever backend [`dispatch_lanes!`] picks.
//! - [`exp_lanes`] and the scalar [`exp`]: one branch-free `e^x`, the same bits.
//! - [`dispatch!`]: an auto-vectorised kernel compiled for the widest unit.

/// Calls `kernel(args)` compiled for the widest vector unit the CPU has, then
/// returns from the enclosing function (all kernels write into their
/// arguments). The kernels are `inline(always)`, so each copy takes on its
/// wrapper's target features; Rust never fuses or reorders float operations,
/// so every path gives the same bits.
macro_rules! dispatch {
    ($kernel:path, $($arg:ident: $ty:ty),* $(,)?) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx512f")]
            fn avx512($($arg: $ty),*) {
                $kernel($($arg),*)
            }
            #[target_feature(enable = "avx2,fma")]
            fn avx2($($arg: $ty),*) {
                $kernel($($arg),*)
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports AVX-512F, checked just above.
                unsafe { avx512($($arg),*) };
                return;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU supports AVX2 and FMA, checked just above.
                unsafe { avx2($($arg),*) };
                return;
            }
        }
        $kernel($($arg),*)
    }};
}

pub(crate) use dispatch;

/// `e^x` within about 1 ulp, branch-free so loops over it vectorise (glibc's
/// `exp` does not, and computing H was dominated by it). `x` is clamped to
/// [-708, 709], where `e^x` is a normal number: below, the result is
/// `e^-708` instead of a subnormal or 0 (a sigmoid cannot tell); above, it
/// would overflow anyway. NaN stays NaN.
///
/// `x = k ln 2 + r` with `|r| <= ln 2 / 2` (ln 2 split in two so `k ln 2` is
/// exact; `k` and `r` by fused multiply-adds), `e^r` by its Taylor series to
/// degree 13 (truncation below 1e-17 relative) in Estrin's scheme, pairs of
/// terms combined by powers `r^2, r^4, r^8`, so the chain of dependent steps
/// is 5 long instead of Horner's 13 (a single query is bounded by that
/// chain), in fused multiply-adds (one rounding and one instruction per step
/// where the CPU has FMA; elsewhere libm's `fma`, the same bits), and `2^k`
/// put straight into the exponent bits.
#[inline]
pub fn exp(x: f64) -> f64 {
    let x = x.clamp(-708.0, 709.0);
    let t = x.mul_add(std::f64::consts::LOG2_E, SHIFTER);
    let k = SHIFTER - t;
    let r = k.mul_add(LN2_LO, k.mul_add(LN2_HI, x));
    let c = &EXP_TAYLOR;
    let q = |i: usize| c[i + 1].mul_add(r, c[i]);
    let r2 = r * r;
    let s = |i: usize| q(i + 2).mul_add(r2, q(i));
    let r4 = r2 * r2;
    let low = s(4).mul_add(r4, s(0));
    let high = q(12).mul_add(r4, s(8));
    high.mul_add(r4 * r4, low) * pow2_of_shifted(t)
}

// fdlibm's split: LN2_HI has 11 trailing zero bits, LN2_HI + LN2_LO = ln 2.
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);

/// `1/n!` for n = 0 to 13: the Taylor series of `e^r`.
const EXP_TAYLOR: [f64; 14] = [
    1.0,
    1.0,
    0.5,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5_040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];

/// Clears the upper halves of the vector registers after a faer call.
///
/// faer's AVX-512 kernels return with those halves dirty, and until they are
/// cleared every SSE instruction on the thread pays a transition penalty:
/// measured here, glibc's `exp` (the sigmoid) ran 20x slower after one faer
/// matmul, which made both the rest of the fit and every later prediction on
/// that thread slow. VZEROUPPER is what compilers emit at AVX function exits.
#[inline]
pub fn clear_upper_vector_state() {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx")]
        fn zero_upper() {
            std::arch::x86_64::_mm256_zeroupper();
        }
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU supports AVX, checked just above.
            unsafe { zero_upper() };
        }
    }
}

/// Eight f64 lanes. A backend value is a proof that the CPU has the
/// instructions it uses (only [`Scalar`] can be made unconditionally), so the
/// operations are safe to call.
///
/// Every operation is the lane-wise IEEE one with one rounding (`mul_add`
/// is fused), `max`/`min` return the second argument when either is NaN (the
/// x86 rule, so `max(lo, x)` keeps a NaN `x`).
pub trait Lanes: Copy + Send + Sync + 'static {
    type V: Copy;
    fn splat(self, v: f64) -> Self::V;
    fn load(self, s: &[f64; 8]) -> Self::V;
    fn store(self, v: Self::V, out: &mut [f64; 8]);
    fn add(self, a: Self::V, b: Self::V) -> Self::V;
    fn sub(self, a: Self::V, b: Self::V) -> Self::V;
    fn mul(self, a: Self::V, b: Self::V) -> Self::V;
    fn div(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a * b + c` with one rounding.
    fn mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V;
    /// `if a > b { a } else { b }` per lane.
    fn max(self, a: Self::V, b: Self::V) -> Self::V;
    /// `if a < b { a } else { b }` per lane.
    fn min(self, a: Self::V, b: Self::V) -> Self::V;
    /// Bitwise and of the lanes' bit patterns: with a mask of all-ones or
    /// zero lanes, keeps or zeroes each lane (even a NaN).
    fn and(self, a: Self::V, mask: Self::V) -> Self::V;
    /// `2^k` for `t = k + SHIFTER` (see [`exp_lanes`]), `-1022 <= k <= 1023`.
    fn pow2_of_shifted(self, t: Self::V) -> Self::V;
}

/// The portable backend: plain arrays, which LLVM vectorises as far as the
/// baseline target allows.
#[derive(Debug, Clone, Copy, Default)]
pub struct Scalar;

macro_rules! scalar_lanes {
    ($($name:ident($($a:ident),*) => $e:expr;)*) => {
        $(
            #[inline(always)]
            fn $name(self, $($a: [f64; 8]),*) -> [f64; 8] {
                std::array::from_fn(|i| {
                    $(let $a = $a[i];)*
                    $e
                })
            }
        )*
    };
}

impl Lanes for Scalar {
    type V = [f64; 8];
    #[inline(always)]
    fn splat(self, v: f64) -> [f64; 8] {
        [v; 8]
    }
    #[inline(always)]
    fn load(self, s: &[f64; 8]) -> [f64; 8] {
        *s
    }
    #[inline(always)]
    fn store(self, v: [f64; 8], out: &mut [f64; 8]) {
        *out = v;
    }
    scalar_lanes! {
        add(a, b) => a + b;
        sub(a, b) => a - b;
        mul(a, b) => a * b;
        div(a, b) => a / b;
        mul_add(a, b, c) => a.mul_add(b, c);
        max(a, b) => if a > b { a } else { b };
        min(a, b) => if a < b { a } else { b };
        and(a, b) => f64::from_bits(a.to_bits() & b.to_bits());
        pow2_of_shifted(t) => pow2_of_shifted(t);
    }
}

/// 1.5 * 2^52: adding it to `|x| < 2^51` rounds `x` to an integer held in the
/// low mantissa bits.
const SHIFTER: f64 = 6_755_399_441_055_744.0;

#[inline(always)]
fn pow2_of_shifted(t: f64) -> f64 {
    // The low bits of t are k + 2^51; shift k + 1023 into the exponent field.
    let biased = t
        .to_bits()
        .wrapping_sub(SHIFTER.to_bits())
        .wrapping_add(1023);
    f64::from_bits(biased << 52)
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{Lanes, SHIFTER};
    use std::arch::x86_64::*;

    /// AVX-512F: one 512-bit register per 8 lanes.
    #[derive(Debug, Clone, Copy)]
    pub struct Avx512(());

    impl Avx512 {
        /// The backend, if this CPU has AVX-512F.
        #[inline]
        pub fn detect() -> Option<Self> {
            is_x86_feature_detected!("avx512f").then_some(Self(()))
        }
    }

    // SAFETY (every `unsafe` block in this impl): an `Avx512` exists only
    // after `detect` found AVX-512F, and loads and stores touch exactly the
    // 8 values of the array they are given.
    impl Lanes for Avx512 {
        type V = __m512d;
        #[inline(always)]
        fn splat(self, v: f64) -> __m512d {
            unsafe { _mm512_set1_pd(v) }
        }
        #[inline(always)]
        fn load(self, s: &[f64; 8]) -> __m512d {
            unsafe { _mm512_loadu_pd(s.as_ptr()) }
        }
        #[inline(always)]
        fn store(self, v: __m512d, out: &mut [f64; 8]) {
            unsafe { _mm512_storeu_pd(out.as_mut_ptr(), v) }
        }
        #[inline(always)]
        fn add(self, a: __m512d, b: __m512d) -> __m512d {
            unsafe { _mm512_add_pd(a, b) }
        }
        #[inline(always)]
        fn sub(self, a: __m512d, b: __m512d) -> __m512d {
            unsafe { _mm512_sub_pd(a, b) }
        }
        #[inline(always)]
        fn mul(self, a: __m512d, b: __m512d) -> __m512d {
            unsafe { _mm512_mul_pd(a, b) }
        }
        #[inline(always)]
        fn div(self, a: __m512d, b: __m512d) -> __m512d {
            unsafe { _mm512_div_pd(a, b) }
        }
        #[inline(always)]
        fn mul_add(self, a: __m512d, b: __m512d, c: __m512d) -> __m512d {
            unsafe { _mm512_fmadd_pd(a, b, c) }
        }
        #[inline(always)]
        fn max(self, a: __m512d, b: __m512d) -> __m512d {
            unsafe { _mm512_max_pd(a, b) }
        }
        #[inline(always)]
        fn min(self, a: __m512d, b: __m512d) -> __m512d {
            unsafe { _mm512_min_pd(a, b) }
        }
        #[inline(always)]
        fn and(self, a: __m512d, mask: __m512d) -> __m512d {
            unsafe {
                _mm512_castsi512_pd(_mm512_and_si512(
                    _mm512_castpd_si512(a),
                    _mm512_castpd_si512(mask),
                ))
            }
        }
        #[inline(always)]
        fn pow2_of_shifted(self, t: __m512d) -> __m512d {
            unsafe {
                let k = _mm512_sub_epi64(
                    _mm512_castpd_si512(t),
                    _mm512_set1_epi64(SHIFTER.to_bits() as i64 - 1023),
                );
                _mm512_castsi512_pd(_mm512_slli_epi64::<52>(k))
            }
        }
    }

    /// AVX2 with FMA: two 256-bit registers per 8 lanes.
    #[derive(Debug, Clone, Copy)]
    pub struct Avx2(());

    impl Avx2 {
        /// The backend, if this CPU has AVX2 and FMA.
        #[inline]
        pub fn detect() -> Option<Self> {
            (is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"))
                .then_some(Self(()))
        }
    }

    macro_rules! avx2_pairs {
        ($($name:ident($($a:ident),*) => $f:ident;)*) => {
            $(
                #[inline(always)]
                fn $name(self, $($a: [__m256d; 2]),*) -> [__m256d; 2] {
                    unsafe { [$f($($a[0]),*), $f($($a[1]),*)] }
                }
            )*
        };
    }

    // SAFETY (every `unsafe` block in this impl): an `Avx2` exists only after
    // `detect` found AVX2 and FMA, and loads and stores touch exactly the 8
    // values of the array they are given (two halves of 4).
    impl Lanes for Avx2 {
        type V = [__m256d; 2];
        #[inline(always)]
        fn splat(self, v: f64) -> [__m256d; 2] {
            unsafe { [_mm256_set1_pd(v); 2] }
        }
        #[inline(always)]
        fn load(self, s: &[f64; 8]) -> [__m256d; 2] {
            unsafe {
                [
                    _mm256_loadu_pd(s.as_ptr()),
                    _mm256_loadu_pd(s.as_ptr().add(4)),
                ]
            }
        }
        #[inline(always)]
        fn store(self, v: [__m256d; 2], out: &mut [f64; 8]) {
            unsafe {
                _mm256_storeu_pd(out.as_mut_ptr(), v[0]);
                _mm256_storeu_pd(out.as_mut_ptr().add(4), v[1]);
            }
        }
        avx2_pairs! {
            add(a, b) => _mm256_add_pd;
            sub(a, b) => _mm256_sub_pd;
            mul(a, b) => _mm256_mul_pd;
            div(a, b) => _mm256_div_pd;
            mul_add(a, b, c) => _mm256_fmadd_pd;
            max(a, b) => _mm256_max_pd;
            min(a, b) => _mm256_min_pd;
            and(a, b) => _mm256_and_pd;
        }
        #[inline(always)]
        fn pow2_of_shifted(self, t: [__m256d; 2]) -> [__m256d; 2] {
            let one = |t: __m256d| unsafe {
                let k = _mm256_sub_epi64(
                    _mm256_castpd_si256(t),
                    _mm256_set1_epi64x(SHIFTER.to_bits() as i64 - 1023),
                );
                _mm256_castsi256_pd(_mm256_slli_epi64::<52>(k))
            };
            [one(t[0]), one(t[1])]
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub use x86::{Avx2, Avx512};

/// Calls `kernel(lanes, args)` with the widest [`Lanes`] backend this CPU
/// has, inside a function compiled for that backend's instructions, then
/// returns from the enclosing function (kernels write into their
/// arguments). `kernel` is generic over `S: Lanes` and `inline(always)`.
macro_rules! dispatch_lanes {
    ($kernel:path, $($arg:ident: $ty:ty),* $(,)?) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx512f")]
            fn avx512(s: $crate::simd::Avx512, $($arg: $ty),*) {
                $kernel(s, $($arg),*)
            }
            #[target_feature(enable = "avx2,fma")]
            fn avx2(s: $crate::simd::Avx2, $($arg: $ty),*) {
                $kernel(s, $($arg),*)
            }
            if let Some(s) = $crate::simd::Avx512::detect() {
                // SAFETY: `s` exists only because the CPU has AVX-512F.
                unsafe { avx512(s, $($arg),*) };
                return;
            }
            if let Some(s) = $crate::simd::Avx2::detect() {
                // SAFETY: `s` exists only because the CPU has AVX2 and FMA.
                unsafe { avx2(s, $($arg),*) };
                return;
            }
        }
        $kernel($crate::simd::Scalar, $($arg),*)
    }};
}

pub(crate) use dispatch_lanes;

/// [`exp`] on eight lanes: the same operations, so the same bits as the
/// scalar function lane by lane.
#[inline(always)]
pub fn exp_lanes<S: Lanes>(s: S, x: S::V) -> S::V {
    let [e] = exp_many(s, [x]);
    e
}

/// [`exp_lanes`] on `K` vectors at once, step by step across all of them:
/// each is a long chain of dependent operations, and independent chains side
/// by side keep the vector units busy while each waits on its last step.
#[inline(always)]
pub fn exp_many<S: Lanes, const K: usize>(s: S, x: [S::V; K]) -> [S::V; K] {
    let x = x.map(|x| s.min(s.splat(709.0), s.max(s.splat(-708.0), x)));
    let t = x.map(|x| s.mul_add(x, s.splat(std::f64::consts::LOG2_E), s.splat(SHIFTER)));
    let mut r = t;
    for (r, x) in r.iter_mut().zip(x) {
        let k = s.sub(s.splat(SHIFTER), *r);
        *r = s.mul_add(k, s.splat(LN2_LO), s.mul_add(k, s.splat(LN2_HI), x));
    }
    let c = |i: usize| s.splat(EXP_TAYLOR[i]);
    let mut p = r;
    for (p, t) in p.iter_mut().zip(t) {
        let r = *p;
        let q = |i: usize| s.mul_add(c(i + 1), r, c(i));
        let r2 = s.mul(r, r);
        let pair = |i: usize| s.mul_add(q(i + 2), r2, q(i));
        let r4 = s.mul(r2, r2);
        let low = s.mul_add(pair(4), r4, pair(0));
        let high = s.mul_add(q(12), r4, pair(8));
        *p = s.mul(s.mul_add(high, s.mul(r4, r4), low), s.pow2_of_shifted(t));
    }
    p
}

/// `1 / (1 + e^-a)` on eight lanes.
#[inline(always)]
pub fn sigmoid_lanes<S: Lanes>(s: S, a: S::V) -> S::V {
    let [y] = sigmoid_many(s, [a]);
    y
}

/// [`sigmoid_lanes`] on `K` vectors at once (see [`exp_many`]).
#[inline(always)]
pub fn sigmoid_many<S: Lanes, const K: usize>(s: S, a: [S::V; K]) -> [S::V; K] {
    let one = s.splat(1.0);
    exp_many(s, a.map(|a| s.sub(s.splat(0.0), a))).map(|e| s.div(one, s.add(one, e)))
}

/// `tanh a = 1 - 2 / (e^{2a} + 1)` on eight lanes: within a few ulp of 1 in
/// absolute terms (near 0 the relative error grows like `eps / |a|`, which
/// a hidden layer, whose outputs are weighted sums, cannot tell).
#[inline(always)]
pub fn tanh_lanes<S: Lanes>(s: S, a: S::V) -> S::V {
    let [y] = tanh_many(s, [a]);
    y
}

/// [`tanh_lanes`] on `K` vectors at once (see [`exp_many`]).
#[inline(always)]
pub fn tanh_many<S: Lanes, const K: usize>(s: S, a: [S::V; K]) -> [S::V; K] {
    let one = s.splat(1.0);
    exp_many(s, a.map(|a| s.add(a, a))).map(|e| s.sub(one, s.div(s.splat(2.0), s.add(e, one))))
}

/// The sum of the eight lanes in one fixed tree (halves added lane-wise, as
/// a vector reduction would), the same bits on every backend.
#[inline(always)]
pub fn reduce_sum<S: Lanes>(s: S, v: S::V) -> f64 {
    let mut a = [0.0; 8];
    s.store(v, &mut a);
    let b = [a[0] + a[4], a[1] + a[5], a[2] + a[6], a[3] + a[7]];
    let c = [b[0] + b[2], b[1] + b[3]];
    c[0] + c[1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_matches_libm_to_two_ulp_over_its_whole_range() {
        let mut worst = 0.0f64;
        for i in 0..=200_000 {
            let x = -708.0 + 1417.0 * i as f64 / 200_000.0;
            let (ours, libm) = (exp(x), x.exp());
            worst = worst.max(((ours - libm) / libm).abs());
        }
        assert!(
            worst <= 2.0 * f64::EPSILON,
            "worst relative error {worst:e}"
        );
        assert_eq!(exp(0.0), 1.0);
        assert!(exp(f64::NAN).is_nan());
        assert_eq!(exp(-1e6), exp(-708.0));
    }

    /// Arguments across exp's range, NaN and the clamps included.
    fn arguments() -> Vec<f64> {
        let mut v: Vec<f64> = (0..=4000).map(|i| (i as f64 - 2000.0) / 2.9).collect();
        v.extend([f64::NAN, 1e6, -1e6, 0.0, -0.0, 709.5, -708.5]);
        while !v.len().is_multiple_of(8) {
            v.push(1.0);
        }
        v
    }

    /// `f` lane by lane over [`arguments`] on backend `s`.
    fn on_lanes<S: Lanes>(s: S, f: impl Fn(S, S::V) -> S::V) -> Vec<f64> {
        let args = arguments();
        let mut out = vec![0.0; args.len()];
        for (a, o) in args
            .as_chunks::<8>()
            .0
            .iter()
            .zip(out.as_chunks_mut::<8>().0)
        {
            s.store(f(s, s.load(a)), o);
        }
        out
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn scalar_lanes_give_the_scalar_exp_and_accurate_sigmoid_and_tanh() {
        let args = arguments();
        let e = on_lanes(Scalar, exp_lanes);
        assert_eq!(
            bits(&e),
            bits(&args.iter().map(|x| exp(*x)).collect::<Vec<_>>())
        );
        let sig = on_lanes(Scalar, sigmoid_lanes);
        let th = on_lanes(Scalar, tanh_lanes);
        for ((a, s), t) in args.iter().zip(&sig).zip(&th) {
            if a.is_nan() {
                assert!(s.is_nan() && t.is_nan());
                continue;
            }
            let libm = 1.0 / (1.0 + (-a).exp());
            if *a > -700.0 {
                assert!(
                    (s - libm).abs() <= 4.0 * f64::EPSILON * libm,
                    "sigmoid({a})"
                );
            } else {
                // exp's clamp: e^-708 rather than 0, far below anything a sum can see.
                assert!((0.0..1e-300).contains(s), "sigmoid({a}) = {s}");
            }
            assert!(
                (t - a.tanh()).abs() <= 4.0 * f64::EPSILON,
                "tanh({a}): {t} vs {}",
                a.tanh()
            );
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn vector_backends_give_the_bits_of_the_scalar_one() {
        fn all<S: Lanes>(s: S) -> [Vec<u64>; 3] {
            [
                bits(&on_lanes(s, exp_lanes)),
                bits(&on_lanes(s, sigmoid_lanes)),
                bits(&on_lanes(s, tanh_lanes)),
            ]
        }
        #[target_feature(enable = "avx512f")]
        fn avx512(s: Avx512) -> [Vec<u64>; 3] {
            all(s)
        }
        #[target_feature(enable = "avx2,fma")]
        fn avx2(s: Avx2) -> [Vec<u64>; 3] {
            all(s)
        }
        let scalar = all(Scalar);
        if let Some(s) = Avx512::detect() {
            // SAFETY: `s` exists only because the CPU has AVX-512F.
            assert_eq!(unsafe { avx512(s) }, scalar);
        }
        if let Some(s) = Avx2::detect() {
            // SAFETY: `s` exists only because the CPU has AVX2 and FMA.
            assert_eq!(unsafe { avx2(s) }, scalar);
        }
    }
}
