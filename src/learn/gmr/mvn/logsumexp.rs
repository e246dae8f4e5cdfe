//! The numerically guarded sums of the mixture code, in one place: a
//! log-sum-exp that neither overflows nor underflows, and the softmax of
//! log-weights (by rows and by columns) with its cut-off for negligible
//! components. Everything that turns log-densities into weights goes through
//! here, so a term of `-inf` or of `1e4` never becomes a NaN.

use super::dim::LANES;

/// Log-sum-exp accumulated one term at a time, so callers need no buffer of
/// the terms: the running maximum keeps every `exp` in [0, 1].
///
/// Terms must be finite or `-inf` (a log-density of a finite point); `-inf`
/// terms contribute nothing.
#[derive(Debug, Clone, Copy)]
pub struct OnlineLogSumExp {
    max: f64,
    sum: f64,
}

impl OnlineLogSumExp {
    pub const fn new() -> Self {
        Self {
            max: f64::NEG_INFINITY,
            sum: 0.0,
        }
    }

    /// Adds `exp(term)`. Returns `(rescale, weight)`: a caller that keeps sums
    /// weighted by `exp(term_i - max)` multiplies them by `rescale` and then adds
    /// the new item with `weight`; dividing by [`Self::scaled_sum`] at the end
    /// gives the normalised (softmax-weighted) sum.
    #[inline]
    pub fn push(&mut self, term: f64) -> (f64, f64) {
        if term == f64::NEG_INFINITY {
            (1.0, 0.0)
        } else if term > self.max {
            let rescale = (self.max - term).exp();
            self.sum = self.sum * rescale + 1.0;
            self.max = term;
            (rescale, 1.0)
        } else {
            let w = (term - self.max).exp();
            self.sum += w;
            (1.0, w)
        }
    }

    /// `sum_i exp(term_i - max)`: the normaliser of the caller's weighted sums.
    pub fn scaled_sum(&self) -> f64 {
        self.sum
    }

    /// `ln sum_i exp(term_i)`, `-inf` when empty or when every term was `-inf`.
    pub fn value(&self) -> f64 {
        if self.sum == 0.0 {
            f64::NEG_INFINITY
        } else {
            self.max + self.sum.ln()
        }
    }
}

impl Default for OnlineLogSumExp {
    fn default() -> Self {
        Self::new()
    }
}

/// `ln sum_i exp(values_i)` without overflow or underflow.
pub fn logsumexp(values: &[f64]) -> f64 {
    let mut acc = OnlineLogSumExp::new();
    for &v in values {
        acc.push(v);
    }
    acc.value()
}

/// Entries further than this below the largest log-weight are set to exactly
/// zero by [`normalise_log_weights`]: their weight is below `exp(-50) = 2e-22`
/// of the largest, so no sum of at most a few million of them registers next to
/// it in f64, and the exact zero lets the M-step skip them.
pub const NEGLIGIBLE_LOG_RATIO: f64 = -50.0;

/// Replaces log-weights by the normalised weights `exp(v_i - lse)` and returns
/// `lse = logsumexp(values)`: the E-step's softmax, with at most one `exp`
/// per entry and none for the negligible ones (see [`NEGLIGIBLE_LOG_RATIO`]).
/// Every entry `-inf` leaves zeros and returns `-inf`.
pub fn normalise_log_weights(values: &mut [f64]) -> f64 {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY {
        values.fill(0.0);
        return max;
    }
    let mut sum = 0.0;
    for v in values.iter_mut() {
        let rel = *v - max;
        *v = if rel < NEGLIGIBLE_LOG_RATIO {
            0.0
        } else {
            rel.exp()
        };
        sum += *v;
    }
    let inv = 1.0 / sum;
    values.iter_mut().for_each(|v| *v *= inv);
    max + sum.ln()
}

/// Groups of [`LANES`] rows whose softmax normalisers are multiplied before a
/// single `ln`: each normaliser lies in [1, K], so the product of this many
/// stays finite for any K below 4e9, and the `ln` per row (a libm call that
/// does not vectorise) becomes one per 256 rows. The rounding of the product
/// (at most 32 half-ulps) is far below the EM tolerance.
const LN_GROUPS: usize = 32;

/// [`normalise_log_weights`] for a block of rows stored component by
/// component: entry `c * stride + i` is the log-weight of component `c` for
/// row `i`, `stride` a multiple of [`LANES`], `k` components. Each row is
/// replaced by its softmax (same cut-off at [`NEGLIGIBLE_LOG_RATIO`]); rows at
/// and after `valid` are padding and become zeros. Returns the sum over the
/// valid rows of their log-sum-exp (`-inf` if any row is all `-inf`).
///
/// Written over `[f64; LANES]` groups so it vectorises, with the branch-free
/// `simd::exp`; callers compile it for the CPU's vector unit.
#[inline(always)]
pub fn normalise_log_weight_columns(
    values: &mut [f64],
    k: usize,
    stride: usize,
    valid: usize,
) -> f64 {
    assert!(stride.is_multiple_of(LANES) && values.len() >= k * stride && valid <= stride);
    let mut max_sum = [0.0; LANES];
    let mut ln_sum = [0.0; LANES];
    let mut product = [1.0; LANES];
    for (group, g) in (0..stride).step_by(LANES).enumerate() {
        let mut max = [f64::NEG_INFINITY; LANES];
        for c in 0..k {
            let v = &values[c * stride + g..][..LANES];
            for t in 0..LANES {
                max[t] = max[t].max(v[t]);
            }
        }
        // An all `-inf` row gets weights 0 and a sum of 0, hence ln = -inf.
        for m in &mut max {
            *m = if *m == f64::NEG_INFINITY { 0.0 } else { *m };
        }
        let mut sum = [0.0; LANES];
        for c in 0..k {
            let v = &mut values[c * stride + g..][..LANES];
            for t in 0..LANES {
                let rel = v[t] - max[t];
                let e = crate::simd::exp(rel);
                v[t] = if rel < NEGLIGIBLE_LOG_RATIO { 0.0 } else { e };
                sum[t] += v[t];
            }
        }
        let mut inv = [0.0; LANES];
        for t in 0..LANES {
            let live = g + t < valid;
            inv[t] = if live && sum[t] > 0.0 {
                1.0 / sum[t]
            } else {
                0.0
            };
            max_sum[t] += if live { max[t] } else { 0.0 };
            product[t] *= if live { sum[t] } else { 1.0 };
        }
        for c in 0..k {
            let v = &mut values[c * stride + g..][..LANES];
            for t in 0..LANES {
                v[t] *= inv[t];
            }
        }
        if (group + 1) % LN_GROUPS == 0 {
            for t in 0..LANES {
                ln_sum[t] += product[t].ln();
                product[t] = 1.0;
            }
        }
    }
    let mut total = 0.0;
    for t in 0..LANES {
        total += max_sum[t] + (ln_sum[t] + product[t].ln());
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logsumexp_survives_huge_and_tiny_terms() {
        assert_eq!(logsumexp(&[]), f64::NEG_INFINITY);
        assert_eq!(
            logsumexp(&[f64::NEG_INFINITY, f64::NEG_INFINITY]),
            f64::NEG_INFINITY
        );
        // Naive exp() overflows at 710 and underflows below -745.
        let big = logsumexp(&[1e4, 1e4 - 2f64.ln()]);
        assert!((big - (1e4 + 1.5f64.ln())).abs() < 1e-9, "{big}");
        let small = logsumexp(&[-1e4, -1e4, -1e4]);
        assert!((small - (-1e4 + 3f64.ln())).abs() < 1e-9, "{small}");
        // A negligible term next to a dominant one, in either order.
        assert_eq!(logsumexp(&[0.0, -800.0]), 0.0);
        assert_eq!(logsumexp(&[-800.0, 0.0]), 0.0);
        assert_eq!(logsumexp(&[f64::NEG_INFINITY, 3.0]), 3.0);
        // Ordinary values against the direct formula.
        let v = [0.3, -1.2, 2.5, 0.0];
        let direct = v.iter().map(|x: &f64| x.exp()).sum::<f64>().ln();
        assert!((logsumexp(&v) - direct).abs() < 1e-14);
    }

    #[test]
    fn normalised_log_weights_are_the_softmax() {
        let mut v = [1e4, 1e4 - 2f64.ln(), -1e4];
        let lse = normalise_log_weights(&mut v);
        assert!((lse - (1e4 + 1.5f64.ln())).abs() < 1e-9);
        // 1e4 - ln 2 is only exact to ~2e-12, hence the tolerance.
        assert!((v[0] - 2.0 / 3.0).abs() < 1e-11 && (v[1] - 1.0 / 3.0).abs() < 1e-11);
        assert_eq!(v[2], 0.0);
        // Just inside the cut-off the weight is kept, just outside it is zero.
        let mut edge = [0.0, -49.0, -51.0];
        let lse = normalise_log_weights(&mut edge);
        assert!((edge[1] - (-49f64).exp()).abs() < 1e-30 && edge[2] == 0.0);
        assert!((lse - logsumexp(&[0.0, -49.0, -51.0])).abs() < 1e-15);
        let mut none = [f64::NEG_INFINITY; 2];
        assert_eq!(normalise_log_weights(&mut none), f64::NEG_INFINITY);
        assert_eq!(none, [0.0, 0.0]);
    }

    #[test]
    fn column_softmax_matches_the_row_softmax() {
        // 33 groups of rows cross the product-then-ln boundary; the last 5 are padding.
        let (k, stride, valid) = (3, 33 * LANES, 33 * LANES - 5);
        let mut rows: Vec<[f64; 3]> = (0..stride)
            .map(|i| {
                let t = i as f64;
                [-3.0 * t.sin(), 400.0 + (0.3 * t).cos(), -0.01 * t]
            })
            .collect();
        rows[1] = [f64::NEG_INFINITY, 2.0, -60.0];
        rows[2] = [5.0, 5.0 - 49.0, 5.0 - 51.0];
        let mut cols = vec![0.0; k * stride];
        for (i, r) in rows.iter().enumerate() {
            for c in 0..k {
                cols[c * stride + i] = r[c];
            }
        }
        let total = normalise_log_weight_columns(&mut cols, k, stride, valid);
        let mut expected = 0.0;
        for (i, r) in rows.iter_mut().enumerate() {
            let lse = normalise_log_weights(r);
            for c in 0..k {
                let got = cols[c * stride + i];
                if i < valid {
                    assert!((got - r[c]).abs() <= 1e-15 * r[c].max(1e-300), "row {i}");
                    assert_eq!(got == 0.0, r[c] == 0.0, "row {i} component {c}");
                    continue;
                }
                assert_eq!(got, 0.0, "padding row {i}");
            }
            if i < valid {
                expected += lse;
            }
        }
        assert!(
            (total - expected).abs() < 1e-13 * expected.abs(),
            "{total} vs {expected}"
        );

        let mut dead = vec![0.0; 2 * LANES];
        dead[..LANES].fill(f64::NEG_INFINITY);
        dead[LANES..].fill(f64::NEG_INFINITY);
        assert_eq!(
            normalise_log_weight_columns(&mut dead, 2, LANES, LANES),
            f64::NEG_INFINITY
        );
        assert!(dead.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn online_weights_give_the_softmax_weighted_mean() {
        let terms = [-3.0, 5.0, 1.0, 7.0, -50.0];
        let values = [1.0, 2.0, 3.0, 4.0, 5.0];
        let mut lse = OnlineLogSumExp::new();
        let mut acc = 0.0;
        for (t, v) in terms.iter().zip(values) {
            let (rescale, w) = lse.push(*t);
            acc = acc * rescale + w * v;
        }
        let z = logsumexp(&terms);
        let expected: f64 = terms
            .iter()
            .zip(values)
            .map(|(t, v)| (t - z).exp() * v)
            .sum();
        assert!((acc / lse.scaled_sum() - expected).abs() < 1e-14);
        assert!((lse.value() - z).abs() < 1e-14);
    }
}
