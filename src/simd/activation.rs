//! The sigmoid and tanh neurons' activations on lanes, from `e^x` as a
//! Pade ratio whose division the activation's own quotient absorbs.

use super::exp::{LN2_HI, LN2_LO};
use super::lanes::{Lanes, SHIFTER};

/// The largest `|a|` at which [`sigmoid_many`] and [`tanh_many`] may skip
/// their clamps: inside both (tanh's doubled argument too), with room for
/// the rounding of a computed pre-activation.
pub const UNCLAMPED_LIMIT: f64 = 170.0;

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
/// needs neither a table (a gather on AVX2, slow on some CPUs) nor a
/// polynomial of the degree 13 that `e^r` alone would.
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
#[cfg(test)]
#[inline(always)]
pub(super) fn sigmoid_lanes<S: Lanes>(s: S, a: S::V) -> S::V {
    let [y] = sigmoid_many::<S, 1, true>(s, [a]);
    y
}

/// `sigmoid_lanes` on `K` vectors at once (see [`exp_many`]): `p / (p +
/// q)` for `e^a = p / q` (`exp_ratio`).
///
/// With `CLAMP` false the clamp is skipped: the caller guarantees every
/// lane in [-[`UNCLAMPED_LIMIT`], [`UNCLAMPED_LIMIT`]], where the clamp
/// changes nothing, so both forms give the same bits.
#[inline(always)]
pub fn sigmoid_many<S: Lanes, const K: usize, const CLAMP: bool>(s: S, a: [S::V; K]) -> [S::V; K] {
    let mut a = a;
    if CLAMP {
        for a in a.iter_mut() {
            *a = s.min(s.splat(354.0), s.max(s.splat(-708.0), *a));
        }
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
#[cfg(test)]
#[inline(always)]
pub(super) fn tanh_lanes<S: Lanes>(s: S, a: S::V) -> S::V {
    let [y] = tanh_many::<S, 1, true>(s, [a]);
    y
}

/// `tanh_lanes` on `K` vectors at once (see [`exp_many`]): `(p - q) /
/// (p + q)` for `e^{2a} = p / q` (`exp_ratio`).
///
/// `CLAMP` as for [`sigmoid_many`].
#[inline(always)]
pub fn tanh_many<S: Lanes, const K: usize, const CLAMP: bool>(s: S, a: [S::V; K]) -> [S::V; K] {
    let mut a = a;
    for a in a.iter_mut() {
        if CLAMP {
            let a1 = s.min(s.splat(177.0), *a);
            *a = s.max(s.splat(-708.0), s.add(a1, a1));
        } else {
            *a = s.add(*a, *a);
        }
    }
    let (p, q) = exp_ratio(s, a);
    let (mut n, mut d) = (p, p);
    for ((n, d), q) in n.iter_mut().zip(d.iter_mut()).zip(q) {
        *n = s.sub(*n, q);
        *d = s.add(*d, q);
    }
    quotients(s, n, d)
}
