use super::activation::{sigmoid_lanes, tanh_lanes};
use super::exp::{EXP2_SIXTEENTHS, exp_lanes};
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
            let sig = sigmoid_many::<_, K, true>(Scalar, v.map(|c| Scalar.load(&c)));
            let th = tanh_many::<_, K, true>(Scalar, v.map(|c| Scalar.load(&c)));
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

/// Inside [`UNCLAMPED_LIMIT`] the activations without their clamps give the
/// clamped ones' bits, on every backend (the kernels pick the form per row
/// of inputs, so a row's outputs must not depend on that choice).
#[test]
fn activations_without_the_clamp_give_the_same_bits_inside_the_limit() {
    fn both<S: Lanes>(s: S) -> Vec<u64> {
        let mut args: Vec<f64> = arguments()
            .into_iter()
            .filter(|a| a.abs() <= UNCLAMPED_LIMIT)
            .collect();
        args.extend([UNCLAMPED_LIMIT, -UNCLAMPED_LIMIT]);
        while !args.len().is_multiple_of(24) {
            args.push(0.5);
        }
        let mut out = Vec::new();
        for group in args.chunks_exact(24) {
            let v: [S::V; 3] = std::array::from_fn(|j| {
                s.load(group[8 * j..8 * j + 8].try_into().expect("8 lanes"))
            });
            let pairs = [
                (
                    sigmoid_many::<S, 3, true>(s, v),
                    sigmoid_many::<S, 3, false>(s, v),
                ),
                (
                    tanh_many::<S, 3, true>(s, v),
                    tanh_many::<S, 3, false>(s, v),
                ),
            ];
            for (clamped, free) in pairs {
                for (c, f) in clamped.iter().zip(&free) {
                    let (mut a, mut b) = ([0.0; 8], [0.0; 8]);
                    s.store(*c, &mut a);
                    s.store(*f, &mut b);
                    assert_eq!(bits(&a), bits(&b));
                    out.extend(bits(&b));
                }
            }
        }
        out
    }
    let scalar = both(Scalar);
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx512f")]
        fn avx512(s: Avx512) -> Vec<u64> {
            both(s)
        }
        #[target_feature(enable = "avx2,fma")]
        fn avx2(s: Avx2) -> Vec<u64> {
            both(s)
        }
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
