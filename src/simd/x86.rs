//! The x86-64 backends of [`Lanes`]: AVX-512F and AVX2 with FMA, each made
//! only by a run-time check of the CPU.

use super::lanes::{Lanes, SHIFTER};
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
        (is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")).then_some(Self(()))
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
