//! The shapes the kernels are compiled for: the width of their row groups
//! and the dimension dispatch that lets one kernel serve a compile-time
//! dimension (nalgebra's [`Const`](nalgebra::Const), so every loop unrolls)
//! and a run-time one ([`Dyn`](nalgebra::Dyn)).

/// Rows the column kernels handle at once: one AVX-512 register of `f64`
/// (two AVX2 ones). Each `[f64; LANES]` loop body becomes one vector operation.
pub const LANES: usize = 8;

/// Calls `$f(dim, args...)` with `dim` a [`nalgebra::Const`] for 2 to 8 and
/// a [`nalgebra::Dyn`] otherwise; `$f` takes any `D: nalgebra::Dim` and reads
/// the dimension with `dim.value()`.
macro_rules! dispatch_dim {
    ($d:expr, $f:ident ( $($arg:expr),* $(,)? )) => {
        match $d {
            2 => $f(::nalgebra::Const::<2>, $($arg),*),
            3 => $f(::nalgebra::Const::<3>, $($arg),*),
            4 => $f(::nalgebra::Const::<4>, $($arg),*),
            5 => $f(::nalgebra::Const::<5>, $($arg),*),
            6 => $f(::nalgebra::Const::<6>, $($arg),*),
            7 => $f(::nalgebra::Const::<7>, $($arg),*),
            8 => $f(::nalgebra::Const::<8>, $($arg),*),
            d => $f(::nalgebra::Dyn(d), $($arg),*),
        }
    };
}
pub(crate) use dispatch_dim;

#[cfg(test)]
mod tests {
    use nalgebra::Dim;

    fn seen<D: Dim>(dim: D, offset: usize) -> (usize, bool) {
        (dim.value() + offset, D::try_to_usize().is_some())
    }

    #[test]
    fn small_dimensions_are_compile_time_and_the_rest_run_time() {
        for d in 0..12 {
            let (value, fixed) = dispatch_dim!(d, seen(100));
            assert_eq!(value, d + 100);
            assert_eq!(fixed, (2..=8).contains(&d), "d = {d}");
        }
    }
}
