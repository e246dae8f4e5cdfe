//! Choosing the vector unit at run time: one macro for every kernel, and
//! the clean-up faer's AVX-512 kernels need.

/// Calls a kernel compiled for the widest vector unit the CPU has (AVX-512F,
/// else AVX2 with FMA, else the baseline target), then returns from the
/// enclosing function (all kernels write into their arguments):
///
/// - `dispatch!(lanes kernel, a: A, b: B)` calls `kernel(lanes, a, b)` with
///   the [`Lanes`](super::Lanes) backend for that unit, for kernels written
///   against `Lanes`;
/// - `dispatch!(kernel, a: A, b: B)` calls `kernel(a, b)`, for plain loops
///   the compiler vectorises.
///
/// Either way the kernel is `inline(always)`, so each copy takes on its
/// wrapper's target features; Rust never fuses or reorders float operations,
/// and the backends give the scalar path's bits, so every unit gives the
/// same bits.
macro_rules! dispatch {
    (lanes $kernel:path, $($arg:ident: $ty:ty),* $(,)?) => {
        $crate::simd::dispatch!(@units s => $kernel(s, $($arg),*); $($arg: $ty),*)
    };
    ($kernel:path, $($arg:ident: $ty:ty),* $(,)?) => {
        $crate::simd::dispatch!(@units _s => $kernel($($arg),*); $($arg: $ty),*)
    };
    (@units $s:ident => $call:expr; $($arg:ident: $ty:ty),*) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx512f")]
            fn avx512($s: $crate::simd::Avx512, $($arg: $ty),*) {
                $call
            }
            #[target_feature(enable = "avx2,fma")]
            fn avx2($s: $crate::simd::Avx2, $($arg: $ty),*) {
                $call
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
        let $s = $crate::simd::Scalar;
        $call
    }};
}

pub(crate) use dispatch;

/// Clears the upper halves of the vector registers after a faer call.
///
/// faer's AVX-512 kernels return with those halves dirty, and until they are
/// cleared every SSE instruction on the thread pays a transition penalty
/// (glibc's `exp`, say), which would slow both the rest of the fit and every
/// later prediction on that thread. VZEROUPPER is what compilers emit at AVX
/// function exits.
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
