//! The eight-lane vector every kernel is written against, the portable
//! backend, and the exponent-field helpers both backends share.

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
    /// `exp_lanes`, which has both forms of `n` at hand); NaN `v` stays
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
pub(super) const SHIFTER: f64 = 6_755_399_441_055_744.0;

#[inline(always)]
pub(super) fn pow2_of_shifted(t: f64) -> f64 {
    // The low bits of t are k + 2^51; shift k + 1023 into the exponent field.
    let biased = t
        .to_bits()
        .wrapping_sub(SHIFTER.to_bits())
        .wrapping_add(1023);
    f64::from_bits(biased << 52)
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
