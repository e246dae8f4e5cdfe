//! Vectorisable numerics shared by the learners: a branch-free `exp` that
//! loops over slices can vectorise, and dispatch of a kernel to the widest
//! vector unit the CPU has.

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
/// exact), `e^r` by its Taylor series to degree 13 (truncation below 1e-17
/// relative) in fused multiply-adds (one rounding and one instruction per
/// step where the CPU has FMA; elsewhere libm's `fma`, the same bits), and
/// `2^k` put straight into the exponent bits.
#[inline]
pub fn exp(x: f64) -> f64 {
    // fdlibm's split: LN2_HI has 11 trailing zero bits, LN2_HI + LN2_LO = ln 2.
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    // 1.5 * 2^52: adding it rounds to an integer held in the low mantissa bits.
    const SHIFTER: f64 = 6_755_399_441_055_744.0;
    let x = x.clamp(-708.0, 709.0);
    let t = x * std::f64::consts::LOG2_E + SHIFTER;
    let k = t - SHIFTER;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    let mut p: f64 = 1.0 / 6_227_020_800.0;
    for c in [
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = p.mul_add(r, c);
    }
    // The low bits of t are k + 2^51; shift k + 1023 into the exponent field.
    let biased = t
        .to_bits()
        .wrapping_sub(SHIFTER.to_bits())
        .wrapping_add(1023);
    p * f64::from_bits(biased << 52)
}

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
