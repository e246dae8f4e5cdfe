//! `e^x`: the scalar [`exp`] for loops the compiler vectorises, and
//! [`exp_many`] on lanes for kernels written against [`Lanes`].

use super::lanes::{Lanes, SHIFTER, pow2_of_shifted};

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
pub(super) const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
pub(super) const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);

/// `1/n!` for n = 0 to 13: the Taylor series of `e^r`.
pub(super) const EXP_TAYLOR: [f64; 14] = [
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
#[cfg(test)]
#[inline(always)]
pub(super) fn exp_lanes<S: Lanes>(s: S, x: S::V) -> S::V {
    let [e] = exp_many(s, [x]);
    e
}

/// `2^(j/16)` for j = 0 to 15, correctly rounded.
pub(super) const EXP2_SIXTEENTHS: [f64; 16] = [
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

/// `exp_lanes` on `K` vectors at once, step by step across all of them:
/// each is a long chain of dependent operations, and independent chains side
/// by side keep the vector units busy while each waits on its last step.
/// (Plain loops over the arrays, not `array::map`, which is not always
/// inlined: a copy of it compiled without the vector features makes every
/// 512-bit operation a call.)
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
