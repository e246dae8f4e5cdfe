//! Vectorised numerics shared by the learners.
//!
//! - [`Lanes`]: eight f64 lanes with the handful of operations the kernels
//!   need, on three backends: [`Avx512`] (one register), [`Avx2`] (two) and
//!   [`Scalar`] (an array). Every lane sees the same IEEE operations in the
//!   same order on every backend, so a kernel written once against `Lanes`
//!   gives the same bits whichever backend [`dispatch_lanes!`] picks.
//! - [`exp_lanes`] (a table and a short polynomial, for kernels written
//!   against `Lanes`) and the scalar [`exp`] (no table, so loops over it
//!   auto-vectorise): branch-free `e^x` within 2 ulp. The activations
//!   [`sigmoid_lanes`] and [`tanh_lanes`] take `e^x` as a Pade ratio
//!   instead (their quotient absorbs its division, and it needs no table),
//!   with one division for two vectors.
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

/// `e^x` within about 1 ulp, branch-free and table-free so loops over it
/// vectorise (glibc's `exp` does not; the EM's E-step runs on this). `x` is clamped to
/// [-708, 709], where `e^x` is a normal number: below, the result is
/// `e^-708` instead of a subnormal or 0 (a sigmoid cannot tell); above, it
/// would overflow anyway. NaN stays NaN.
///
/// `x = k ln 2 + r` with `|r| <= ln 2 / 2` (ln 2 split in two so `k ln 2` is
/// exact; `k` and `r` by fused multiply-adds), `e^r` by its Taylor series to
/// degree 13 (truncation below 1e-17 relative) in Estrin's scheme, pairs of
/// terms combined by powers `r^2, r^4, r^8`, so the chain of dependent steps
/// is 5 long instead of Horner's 13, in fused multiply-adds (one rounding and one instruction per step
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
    /// Values of `V` the CPU's vector registers hold at once (32 zmm for
    /// AVX-512, 16 ymm two to a `V` for AVX2): kernels that keep
    /// accumulators in registers size their tiles by it, since a tile that
    /// does not fit is spilled to the stack on every step.
    const REGISTERS: usize;
    fn splat(self, v: f64) -> Self::V;
    fn load(self, s: &[f64; 8]) -> Self::V;
    fn store(self, v: Self::V, out: &mut [f64; 8]);
    fn add(self, a: Self::V, b: Self::V) -> Self::V;
    fn sub(self, a: Self::V, b: Self::V) -> Self::V;
    fn mul(self, a: Self::V, b: Self::V) -> Self::V;
    fn div(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a * b + c` with one rounding.
    fn mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V;
    /// `-(a * b + c)` with one rounding.
    fn neg_mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V;
    /// `if a > b { a } else { b }` per lane.
    fn max(self, a: Self::V, b: Self::V) -> Self::V;
    /// `if a < b { a } else { b }` per lane.
    fn min(self, a: Self::V, b: Self::V) -> Self::V;
    /// Bitwise and of the lanes' bit patterns: with a mask of all-ones or
    /// zero lanes, keeps or zeroes each lane (even a NaN).
    fn and(self, a: Self::V, mask: Self::V) -> Self::V;
    /// `table[i]` per lane, `i` the low 4 bits of the lane's bit pattern
    /// (for `t = n + SHIFTER`, `n mod 16`).
    fn lookup16(self, table: &[f64; 16], t: Self::V) -> Self::V;
    /// `v * 2^n` for `t = n + SHIFTER`, `n` in [-1022, 1023] and a normal
    /// result, which is exact (the scaling of `exp_ratio`); NaN `v` stays
    /// NaN.
    fn scale_pow2_shifted(self, v: Self::V, t: Self::V) -> Self::V;
    /// `v * 2^floor(n / 16)` for `t = n + SHIFTER` and `neg_n = -n`, `n` in
    /// [-16_368, 16_383] and a normal result, which is exact (the scaling of
    /// [`exp_lanes`], which has both forms of `n` at hand); NaN `v` stays
    /// NaN.
    fn scale_pow2_sixteenths(self, v: Self::V, t: Self::V, neg_n: Self::V) -> Self::V;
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
    // The baseline target's 16 xmm registers, four to a `V`.
    const REGISTERS: usize = 4;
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
        neg_mul_add(a, b, c) => -a.mul_add(b, c);
        max(a, b) => if a > b { a } else { b };
        min(a, b) => if a < b { a } else { b };
        and(a, b) => f64::from_bits(a.to_bits() & b.to_bits());
        scale_pow2_shifted(v, t) => v * pow2_of_shifted(t);
        scale_pow2_sixteenths(v, t, neg_n) => {
            let _ = t;
            v * pow2((neg_n * (-1.0 / 16.0)).floor())
        };
    }
    #[inline(always)]
    fn lookup16(self, table: &[f64; 16], t: [f64; 8]) -> [f64; 8] {
        t.map(|t| table[(t.to_bits() & 15) as usize])
    }
}

/// `2^k` for an integral `k` in [-1022, 1023] (NaN gives 1: the caller's
/// value is NaN already).
#[inline(always)]
fn pow2(k: f64) -> f64 {
    f64::from_bits(((k as i64 + 1023) as u64) << 52)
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

    macro_rules! avx512_ops {
        ($($name:ident($($a:ident),*) => $f:ident;)*) => {
            $(
                #[inline(always)]
                fn $name(self, $($a: __m512d),*) -> __m512d {
                    unsafe { $f($($a),*) }
                }
            )*
        };
    }

    // SAFETY (every `unsafe` block in this impl): an `Avx512` exists only
    // after `detect` found AVX-512F, and loads and stores touch exactly the
    // 8 values of the array they are given.
    impl Lanes for Avx512 {
        type V = __m512d;
        const REGISTERS: usize = 32;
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
        avx512_ops! {
            add(a, b) => _mm512_add_pd;
            sub(a, b) => _mm512_sub_pd;
            mul(a, b) => _mm512_mul_pd;
            div(a, b) => _mm512_div_pd;
            mul_add(a, b, c) => _mm512_fmadd_pd;
            neg_mul_add(a, b, c) => _mm512_fnmsub_pd;
            max(a, b) => _mm512_max_pd;
            min(a, b) => _mm512_min_pd;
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
        fn lookup16(self, table: &[f64; 16], t: __m512d) -> __m512d {
            unsafe {
                let lo = _mm512_loadu_pd(table.as_ptr());
                let hi = _mm512_loadu_pd(table.as_ptr().add(8));
                // Bit 3 of each index picks `hi`, bits 0-2 the entry.
                _mm512_permutex2var_pd(lo, _mm512_castpd_si512(t), hi)
            }
        }
        // scalef multiplies by 2^floor(y) in one step.
        #[inline(always)]
        fn scale_pow2_shifted(self, v: __m512d, t: __m512d) -> __m512d {
            unsafe { _mm512_scalef_pd(v, _mm512_sub_pd(t, _mm512_set1_pd(SHIFTER))) }
        }
        #[inline(always)]
        fn scale_pow2_sixteenths(self, v: __m512d, _t: __m512d, neg_n: __m512d) -> __m512d {
            unsafe { _mm512_scalef_pd(v, _mm512_mul_pd(neg_n, _mm512_set1_pd(-1.0 / 16.0))) }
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
        const REGISTERS: usize = 8;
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
            neg_mul_add(a, b, c) => _mm256_fnmsub_pd;
            max(a, b) => _mm256_max_pd;
            min(a, b) => _mm256_min_pd;
            and(a, b) => _mm256_and_pd;
        }
        #[inline(always)]
        fn lookup16(self, table: &[f64; 16], t: [__m256d; 2]) -> [__m256d; 2] {
            let one = |t: __m256d| unsafe {
                let i = _mm256_and_si256(_mm256_castpd_si256(t), _mm256_set1_epi64x(15));
                // SAFETY: every index is in 0..16, inside `table`.
                _mm256_i64gather_pd::<8>(table.as_ptr(), i)
            };
            [one(t[0]), one(t[1])]
        }
        #[inline(always)]
        fn scale_pow2_shifted(self, v: [__m256d; 2], t: [__m256d; 2]) -> [__m256d; 2] {
            // t's bits minus SHIFTER's are n: plus 1023, the biased exponent.
            times_pow2_of_bits::<0>(v, t, SHIFTER.to_bits() as i64 - 1023)
        }
        #[inline(always)]
        fn scale_pow2_sixteenths(
            self,
            v: [__m256d; 2],
            t: [__m256d; 2],
            _neg_n: [__m256d; 2],
        ) -> [__m256d; 2] {
            // Plus 16 * 1023, n + 16368 = 16 (floor(n / 16) + 1023) + (n mod
            // 16) >= 0, so a logical shift by 4 leaves the biased exponent
            // (integer steps for the floor, the shifter and the conversion).
            times_pow2_of_bits::<4>(v, t, SHIFTER.to_bits() as i64 - 16 * 1023)
        }
    }

    /// `v * 2^e` per lane, for `e + 1023 = (bits(t) - offset) >> DOWN` in
    /// [1, 2046] (an exact scaling by a power of two built in the exponent
    /// field).
    #[inline(always)]
    fn times_pow2_of_bits<const DOWN: i32>(
        v: [__m256d; 2],
        t: [__m256d; 2],
        offset: i64,
    ) -> [__m256d; 2] {
        // SAFETY: called only by `Avx2`'s methods, and an `Avx2` exists only
        // after `detect` found AVX2.
        let one = |v: __m256d, t: __m256d| unsafe {
            let biased = _mm256_srli_epi64::<DOWN>(_mm256_sub_epi64(
                _mm256_castpd_si256(t),
                _mm256_set1_epi64x(offset),
            ));
            _mm256_mul_pd(v, _mm256_castsi256_pd(_mm256_slli_epi64::<52>(biased)))
        };
        [one(v[0], t[0]), one(v[1], t[1])]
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

/// `e^x` on eight lanes within about 2 ulp, for kernels written against
/// [`Lanes`] (the ELM's RBF neurons); [`exp`] is the scalar function for
/// loops the compiler vectorises. The clamp to [-708, 709] and NaN are as
/// for [`exp`].
///
/// `x = (16 k + j) ln 2 / 16 + r` with `|r| <= ln 2 / 32` (the split of
/// `ln 2` as in [`exp`]), so `e^x = 2^k 2^(j/16) e^r`: `2^(j/16)` from a
/// 16-entry table (one permute across two registers on AVX-512, a gather
/// on AVX2), `e^r` by its Taylor series to degree 7 (truncation below
/// 2e-18 relative) in Estrin's scheme, `2^k` applied exactly. Against
/// [`exp`]'s degree 13 and no table, this is 9 fewer operations and a chain
/// 2 steps shorter. (Sigmoid and tanh neurons use `exp_ratio` instead.)
#[inline(always)]
pub fn exp_lanes<S: Lanes>(s: S, x: S::V) -> S::V {
    let [e] = exp_many(s, [x]);
    e
}

/// `2^(j/16)` for j = 0 to 15, correctly rounded.
const EXP2_SIXTEENTHS: [f64; 16] = [
    f64::from_bits(0x3ff0_0000_0000_0000),
    f64::from_bits(0x3ff0_b558_6cf9_890f),
    f64::from_bits(0x3ff1_72b8_3c7d_517b),
    f64::from_bits(0x3ff2_387a_6e75_6238),
    f64::from_bits(0x3ff3_06fe_0a31_b715),
    f64::from_bits(0x3ff3_dea6_4c12_3422),
    f64::from_bits(0x3ff4_bfda_d536_2a27),
    f64::from_bits(0x3ff5_ab07_dd48_5429),
    f64::from_bits(0x3ff6_a09e_667f_3bcd),
    f64::from_bits(0x3ff7_a114_73eb_0187),
    f64::from_bits(0x3ff8_ace5_422a_a0db),
    f64::from_bits(0x3ff9_c491_82a3_f090),
    f64::from_bits(0x3ffa_e89f_995a_d3ad),
    f64::from_bits(0x3ffc_199b_dd85_529c),
    f64::from_bits(0x3ffd_5818_dcfb_a487),
    f64::from_bits(0x3ffe_a4af_a2a4_90da),
];

/// [`exp_lanes`] on `K` vectors at once, step by step across all of them:
/// each is a long chain of dependent operations, and independent chains side
/// by side keep the vector units busy while each waits on its last step.
/// (Plain loops over the arrays, not `array::map`, which is not always
/// inlined: a copy of it compiled without the vector features makes every
/// 512-bit operation a call, and K = 4 ran 11x slower.)
#[inline(always)]
pub fn exp_many<S: Lanes, const K: usize>(s: S, x: [S::V; K]) -> [S::V; K] {
    let mut x = x;
    for x in x.iter_mut() {
        *x = s.min(s.splat(709.0), s.max(s.splat(-708.0), *x));
    }
    exp_clamped::<S, K>(s, x)
}

/// `e^x` for `x` already in [-708, 709] (see [`exp_many`]).
///
/// `2^k` scales the table entry before the polynomial is ready rather than
/// the result after it, so the step does not lengthen the chain of
/// dependent operations, which bounds the speed. Scaling by `2^k` is exact
/// while the result stays normal, which the clamp ensures, so `e^x` has the
/// bits it had with the scaling last.
#[inline(always)]
fn exp_clamped<S: Lanes, const K: usize>(s: S, x: [S::V; K]) -> [S::V; K] {
    let mut t = x;
    for t in t.iter_mut() {
        *t = s.mul_add(
            *t,
            s.splat(16.0 * std::f64::consts::LOG2_E),
            s.splat(SHIFTER),
        );
    }
    let c = |i: usize| s.splat(EXP_TAYLOR[i]);
    let mut e = x;
    for ((e, x), t) in e.iter_mut().zip(x).zip(t) {
        // k = -(16 k + j), exactly.
        let k = s.sub(s.splat(SHIFTER), t);
        let high = s.mul_add(k, s.splat(LN2_HI / 16.0), x);
        let r = s.mul_add(k, s.splat(LN2_LO / 16.0), high);
        let q = |i: usize| s.mul_add(c(i + 1), r, c(i));
        let r2 = s.mul(r, r);
        let tail = s.mul_add(q(6), s.mul(r2, r2), s.mul_add(q(4), r2, q(2)));
        // e^r - 1, then T + T (e^r - 1): adding the 1 last keeps its
        // rounding out of the product with T.
        let em1 = s.mul_add(tail, r2, r);
        let table = s.lookup16(&EXP2_SIXTEENTHS, t);
        let scaled = s.scale_pow2_sixteenths(table, t, k);
        *e = s.mul_add(scaled, em1, scaled);
    }
    e
}

/// The Pade approximant of degree (6, 6) of `e^r`: its numerator's
/// coefficients `p_j = (12 - j)! 6! / (12! j! (6 - j)!)`, and `e^r = P(r) /
/// P(-r)` within 2e-19 relative for `|r| <= ln 2 / 2`.
const EXP_PADE: [f64; 7] = [
    1.0,
    0.5,
    5.0 / 44.0,
    1.0 / 66.0,
    1.0 / 792.0,
    1.0 / 15_840.0,
    1.0 / 665_280.0,
];

/// `e^x` as a ratio `(p, q)`, `e^x = p / q`, for `x` already in [-708,
/// 354]: `x = n ln 2 + r` with `|r| <= ln 2 / 2` (the split of `ln 2` as in
/// [`exp`]), `p = 2^n P(r)` and `q = P(-r)` in [0.84, 1.19], `P` the Pade
/// numerator [`EXP_PADE`] in its even and odd parts. The activations need a
/// quotient anyway, so the ratio costs them no division of its own, and it
/// needs neither a table (a gather on AVX2, a fifth of an activation on Zen
/// 3) nor a polynomial of the degree 13 that `e^r` alone would.
#[inline(always)]
fn exp_ratio<S: Lanes, const K: usize>(s: S, x: [S::V; K]) -> ([S::V; K], [S::V; K]) {
    let c = |i: usize| s.splat(EXP_PADE[i]);
    let (mut p, mut q) = (x, x);
    for ((p, q), x) in p.iter_mut().zip(q.iter_mut()).zip(x) {
        let t = s.mul_add(x, s.splat(std::f64::consts::LOG2_E), s.splat(SHIFTER));
        // -n, exactly.
        let k = s.sub(s.splat(SHIFTER), t);
        let r = s.mul_add(k, s.splat(LN2_LO), s.mul_add(k, s.splat(LN2_HI), x));
        let r2 = s.mul(r, r);
        let even = s.mul_add(s.mul_add(s.mul_add(c(6), r2, c(4)), r2, c(2)), r2, c(0));
        let odd = s.mul(s.mul_add(s.mul_add(c(5), r2, c(3)), r2, c(1)), r);
        *p = s.scale_pow2_shifted(s.add(even, odd), t);
        *q = s.sub(even, odd);
    }
    (p, q)
}

/// `n / d` for every lane, two vectors for one division: `n0/d0 = n0 d1 /
/// (d0 d1)` and `n1/d1 = n1 d0 / (d0 d1)` (the division is the slowest
/// operation in an activation, its unit the bottleneck of the ELM's hidden
/// layer). Needs `d0 d1` and `n d` finite and normal: the callers keep `d`
/// in [0.84, 1.2 e^354] and `|n| <= d`.
#[inline(always)]
fn quotients<S: Lanes, const K: usize>(s: S, n: [S::V; K], d: [S::V; K]) -> [S::V; K] {
    let one = s.splat(1.0);
    let mut y = n;
    let mut j = 0;
    while j + 2 <= K {
        let inv = s.div(one, s.mul(d[j], d[j + 1]));
        y[j] = s.mul(s.mul(n[j], d[j + 1]), inv);
        y[j + 1] = s.mul(s.mul(n[j + 1], d[j]), inv);
        j += 2;
    }
    if j < K {
        y[j] = s.div(n[j], d[j]);
    }
    y
}

/// `1 / (1 + e^-a) = e^a / (e^a + 1)` on eight lanes, within 4 eps relative
/// for `a > -708`; below, the value at -708 (3e-308), and above 354 the
/// value there (1, as from 37 on).
#[inline(always)]
pub fn sigmoid_lanes<S: Lanes>(s: S, a: S::V) -> S::V {
    let [y] = sigmoid_many(s, [a]);
    y
}

/// [`sigmoid_lanes`] on `K` vectors at once (see [`exp_many`]): `p / (p +
/// q)` for `e^a = p / q` (`exp_ratio`).
#[inline(always)]
pub fn sigmoid_many<S: Lanes, const K: usize>(s: S, a: [S::V; K]) -> [S::V; K] {
    let mut a = a;
    for a in a.iter_mut() {
        *a = s.min(s.splat(354.0), s.max(s.splat(-708.0), *a));
    }
    let (p, q) = exp_ratio(s, a);
    let mut d = p;
    for (d, q) in d.iter_mut().zip(q) {
        *d = s.add(*d, q);
    }
    quotients(s, p, d)
}

/// `tanh a = (e^{2a} - 1) / (e^{2a} + 1)` on eight lanes: within 4 eps in
/// absolute terms (near 0 the relative error grows like `eps / |a|`, which
/// a hidden layer, whose outputs are weighted sums, cannot tell). `a` is
/// clamped to 177, where tanh is 1 in f64 already.
#[inline(always)]
pub fn tanh_lanes<S: Lanes>(s: S, a: S::V) -> S::V {
    let [y] = tanh_many(s, [a]);
    y
}

/// [`tanh_lanes`] on `K` vectors at once (see [`exp_many`]): `(p - q) /
/// (p + q)` for `e^{2a} = p / q` (`exp_ratio`).
#[inline(always)]
pub fn tanh_many<S: Lanes, const K: usize>(s: S, a: [S::V; K]) -> [S::V; K] {
    let mut a = a;
    for a in a.iter_mut() {
        let a1 = s.min(s.splat(177.0), *a);
        *a = s.max(s.splat(-708.0), s.add(a1, a1));
    }
    let (p, q) = exp_ratio(s, a);
    let (mut n, mut d) = (p, p);
    for ((n, d), q) in n.iter_mut().zip(d.iter_mut()).zip(q) {
        *n = s.sub(*n, q);
        *d = s.add(*d, q);
    }
    quotients(s, n, d)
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
        // Densely where activations are neither 0 nor 1, at steps that fall
        // on every part of the reduced range.
        v.extend((0..20_000).map(|i| -40.0 + i as f64 * 0.004_012_345_678_9));
        v.extend([
            f64::NAN,
            1e6,
            -1e6,
            0.0,
            -0.0,
            709.5,
            -708.5,
            -709.0,
            -707.9,
        ]);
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
    fn lane_exp_matches_libm_to_two_ulp_over_its_whole_range() {
        let args: Vec<f64> = (0..200_000)
            .map(|i| -708.0 + 1417.0 * i as f64 / 199_999.0)
            .collect();
        let mut worst = 0.0f64;
        for x in args.as_chunks::<8>().0 {
            let mut e = [0.0; 8];
            Scalar.store(exp_lanes(Scalar, Scalar.load(x)), &mut e);
            for (x, e) in x.iter().zip(e) {
                worst = worst.max(((e - x.exp()) / x.exp()).abs());
            }
        }
        assert!(
            worst <= 2.0 * f64::EPSILON,
            "worst relative error {worst:e}"
        );
    }

    #[test]
    fn the_table_holds_sixteenths_of_an_octave() {
        for (j, t) in EXP2_SIXTEENTHS.iter().enumerate() {
            let libm = (j as f64 / 16.0).exp2();
            assert!(
                t.to_bits().abs_diff(libm.to_bits()) <= 1,
                "2^({j}/16): {t} vs {libm}"
            );
        }
    }

    #[test]
    fn scalar_lanes_give_accurate_exp_sigmoid_and_tanh_at_the_edges() {
        let args = arguments();
        let e = on_lanes(Scalar, exp_lanes);
        let sig = on_lanes(Scalar, sigmoid_lanes);
        let th = on_lanes(Scalar, tanh_lanes);
        for (((a, e), s), t) in args.iter().zip(&e).zip(&sig).zip(&th) {
            if a.is_nan() {
                assert!(e.is_nan() && s.is_nan() && t.is_nan());
                continue;
            }
            let clamped = a.clamp(-708.0, 709.0);
            assert!(
                (e - clamped.exp()).abs() <= 2.0 * f64::EPSILON * clamped.exp(),
                "exp({a})"
            );
            assert_activations_accurate(*a, *s, *t, "one vector");
        }
    }

    /// `sigmoid(a) = s` within 4 eps relative above the clamp at -708 (below
    /// it, the value at -708), `tanh(a) = t` within 4 eps absolute, against
    /// libm.
    fn assert_activations_accurate(a: f64, s: f64, t: f64, case: &str) {
        let libm = 1.0 / (1.0 + (-a).exp());
        if a > -708.0 {
            assert!(
                (s - libm).abs() <= 4.0 * f64::EPSILON * libm,
                "{case}: sigmoid({a}) = {s}, libm {libm}"
            );
        } else {
            let floor = 1.0 / (1.0 + 708f64.exp());
            assert!(
                (s - floor).abs() <= 4.0 * f64::EPSILON * floor,
                "{case}: sigmoid({a}) = {s}"
            );
        }
        assert!(
            (t - a.tanh()).abs() <= 4.0 * f64::EPSILON,
            "{case}: tanh({a}) = {t}, libm {}",
            a.tanh()
        );
    }

    /// The activations on `K` vectors at once, where neighbouring vectors
    /// share a division, against libm: the same bounds as one vector alone,
    /// with every lane's neighbours at the far end of the range too (the
    /// products of denominators are largest there).
    #[test]
    fn activations_sharing_a_division_stay_as_accurate() {
        fn check<const K: usize>() {
            let mut args = arguments();
            args.retain(|a| !a.is_nan());
            // Whole groups first, so each run of far values below is one group.
            args.truncate(args.len() / (8 * K) * (8 * K));
            for far in [-708.0, -710.0, -360.0, 177.0, 354.0, 708.0] {
                args.extend(std::iter::repeat_n(far, 8 * K));
            }
            for group in args.chunks_exact(8 * K) {
                let v: [[f64; 8]; K] =
                    std::array::from_fn(|j| group[8 * j..8 * j + 8].try_into().expect("8 lanes"));
                let sig = sigmoid_many(Scalar, v.map(|c| Scalar.load(&c)));
                let th = tanh_many(Scalar, v.map(|c| Scalar.load(&c)));
                for j in 0..K {
                    let (mut s, mut t) = ([0.0; 8], [0.0; 8]);
                    Scalar.store(sig[j], &mut s);
                    Scalar.store(th[j], &mut t);
                    for ((a, s), t) in v[j].iter().zip(s).zip(t) {
                        assert_activations_accurate(*a, s, t, &format!("K = {K}"));
                    }
                }
            }
        }
        check::<2>();
        check::<3>();
        check::<5>();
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
