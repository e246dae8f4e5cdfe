//! k-means with k-means++ seeding: the initial partition EM starts from.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::mvn::{Dim, dispatch_dim};
use crate::matrix::RowMatrix;

/// Lloyd iterations stop here even if labels still move; EM refines the rest.
const MAX_LLOYD_ITER: usize = 100;

/// Lloyd also stops once the centres move (summed squared shift) by less than
/// this fraction of the mean column variance: scikit-learn's KMeans `tol`.
const SHIFT_TOL: f64 = 1e-4;

fn mean_column_variance(x: &RowMatrix) -> f64 {
    let n = x.n_rows() as f64;
    let d = x.n_cols();
    let mut mean = vec![0.0; d];
    for r in x.rows() {
        mean.iter_mut().zip(r).for_each(|(m, v)| *m += v / n);
    }
    let mut var = 0.0;
    for r in x.rows() {
        var += r
            .iter()
            .zip(&mean)
            .map(|(v, m)| (v - m) * (v - m))
            .sum::<f64>()
            / n;
    }
    var / d as f64
}

#[inline(always)]
fn dist_sq<D: Dim>(dim: D, a: &[f64], b: &[f64]) -> f64 {
    let d = dim.get();
    a[..d]
        .iter()
        .zip(&b[..d])
        .map(|(x, y)| (x - y) * (x - y))
        .sum()
}

/// k-means++ seeding (Arthur and Vassilvitskii 2007): each new centre is a row
/// drawn with probability proportional to its squared distance to the nearest
/// centre so far. Returns `k x d` centres. Needs `k <= x.n_rows()`.
fn seed_centres<D: Dim>(dim: D, x: &RowMatrix, k: usize, rng: &mut ChaCha8Rng) -> RowMatrix {
    let n = x.n_rows();
    let mut centres = RowMatrix::zeros(k, x.n_cols());
    let first = rng.random_range(0..n);
    centres.row_mut(0).copy_from_slice(x.row(first));
    let mut nearest: Vec<f64> = x.rows().map(|r| dist_sq(dim, r, centres.row(0))).collect();
    for c in 1..k {
        let total: f64 = nearest.iter().sum();
        let pick = if total > 0.0 {
            let target = rng.random::<f64>() * total;
            let mut cum = 0.0;
            // Falls back to the last row with positive weight if rounding
            // leaves `target` just above the cumulative sum.
            let mut chosen = nearest.iter().rposition(|&d| d > 0.0).unwrap_or(0);
            for (i, d) in nearest.iter().enumerate() {
                cum += d;
                if cum > target && *d > 0.0 {
                    chosen = i;
                    break;
                }
            }
            chosen
        } else {
            // Every row coincides with a centre (duplicated data): any row will do.
            rng.random_range(0..n)
        };
        centres.row_mut(c).copy_from_slice(x.row(pick));
        for (i, r) in x.rows().enumerate() {
            nearest[i] = nearest[i].min(dist_sq(dim, r, centres.row(c)));
        }
    }
    centres
}

/// Labels in `0..k` for every row of `x` (`n x d`) after k-means++ seeding and
/// Lloyd iterations. No cluster is left empty: an emptied cluster takes the
/// row farthest from its centre, so every EM component starts with data.
pub fn kmeans_labels(x: &RowMatrix, k: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    dispatch_dim!(x.n_cols(), lloyd(x, k, rng))
}

fn lloyd<D: Dim>(dim: D, x: &RowMatrix, k: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let n = x.n_rows();
    let d = x.n_cols();
    let mut centres = seed_centres(dim, x, k, rng);
    let mut labels = vec![usize::MAX; n];
    let mut best_dist = vec![0.0; n];
    let shift_tol = SHIFT_TOL * mean_column_variance(x);
    for _ in 0..MAX_LLOYD_ITER {
        let mut changed = false;
        for (i, r) in x.rows().enumerate() {
            let mut best = (0, f64::INFINITY);
            for c in 0..k {
                let dd = dist_sq(dim, r, centres.row(c));
                if dd < best.1 {
                    best = (c, dd);
                }
            }
            if labels[i] != best.0 {
                labels[i] = best.0;
                changed = true;
            }
            best_dist[i] = best.1;
        }
        let mut counts = vec![0usize; k];
        for &l in &labels {
            counts[l] += 1;
        }
        for c in 0..k {
            if counts[c] > 0 {
                continue;
            }
            let donor = (0..n)
                .filter(|&i| counts[labels[i]] > 1)
                .max_by(|&a, &b| best_dist[a].total_cmp(&best_dist[b]).then(b.cmp(&a)));
            if let Some(i) = donor {
                counts[labels[i]] -= 1;
                labels[i] = c;
                counts[c] = 1;
                best_dist[i] = 0.0;
                changed = true;
            }
        }
        let mut sums = RowMatrix::zeros(k, d);
        for (i, r) in x.rows().enumerate() {
            for (s, v) in sums.row_mut(labels[i]).iter_mut().zip(r) {
                *s += v;
            }
        }
        let mut shift = 0.0;
        for (c, count) in counts.iter().enumerate() {
            if *count == 0 {
                // Only possible with fewer rows than clusters: keep the centre.
                continue;
            }
            let inv = 1.0 / *count as f64;
            for (dst, s) in centres.row_mut(c).iter_mut().zip(sums.row(c)) {
                let new = s * inv;
                shift += (new - *dst) * (new - *dst);
                *dst = new;
            }
        }
        if !changed || shift <= shift_tol {
            break;
        }
    }
    labels
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn two_separated_blobs_get_two_labels() {
        let mut rows = Vec::new();
        for i in 0..20 {
            let t = i as f64 * 0.01;
            rows.push([t, -t]);
            rows.push([10.0 + t, 10.0 - t]);
        }
        let x = RowMatrix::from_rows(2, &rows).unwrap();
        let labels = kmeans_labels(&x, 2, &mut ChaCha8Rng::seed_from_u64(3));
        for pair in labels.chunks(2) {
            assert_ne!(pair[0], pair[1]);
        }
        assert!(labels.iter().step_by(2).all(|&l| l == labels[0]));
    }

    #[test]
    fn duplicated_rows_still_fill_every_cluster() {
        let x = RowMatrix::from_rows(2, &[[1.0, 2.0]; 6]).unwrap();
        let labels = kmeans_labels(&x, 4, &mut ChaCha8Rng::seed_from_u64(0));
        for c in 0..4 {
            assert!(labels.contains(&c), "cluster {c} empty: {labels:?}");
        }
    }
}
