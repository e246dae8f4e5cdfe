//! k-means with k-means++ seeding: the initial partition EM starts from.

use nalgebra::Dim;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::columns::{BLOCK_ROWS, CHUNK_ROWS, Columns};
use super::mvn::{LANES, dispatch_dim};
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
    let d = dim.value();
    a[..d]
        .iter()
        .zip(&b[..d])
        .map(|(x, y)| (x - y) * (x - y))
        .sum()
}

/// k-means++ seeding (Arthur and Vassilvitskii 2007): each new centre is the
/// best of `trials` rows drawn with probability proportional to their squared
/// distance to the nearest centre so far, the best leaving the smallest
/// summed squared distance (one trial: the plain draw; more: the greedy
/// seeding of their section 5, scikit-learn's). With one trial the draws
/// and picks are the plain seeding's, so its fits are unchanged. Returns
/// `k x d` centres. Needs `k <= x.n_rows()`.
fn seed_centres<D: Dim>(
    dim: D,
    x: &RowMatrix,
    k: usize,
    trials: usize,
    rng: &mut ChaCha8Rng,
) -> RowMatrix {
    let n = x.n_rows();
    let mut centres = RowMatrix::zeros(k, x.n_cols());
    let first = rng.random_range(0..n);
    centres.row_mut(0).copy_from_slice(x.row(first));
    let mut nearest: Vec<f64> = x.rows().map(|r| dist_sq(dim, r, centres.row(0))).collect();
    let mut trial = vec![0.0; n];
    let mut best = vec![0.0; n];
    for c in 1..k {
        let total: f64 = nearest.iter().sum();
        let mut best_pot = f64::INFINITY;
        for _ in 0..trials.max(1) {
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
            let candidate = x.row(pick);
            for ((t, r), near) in trial.iter_mut().zip(x.rows()).zip(&nearest) {
                *t = near.min(dist_sq(dim, r, candidate));
            }
            let pot: f64 = trial.iter().sum();
            // The first candidate of the lowest potential wins a tie.
            if pot < best_pot {
                best_pot = pot;
                centres.row_mut(c).copy_from_slice(candidate);
                std::mem::swap(&mut best, &mut trial);
            }
        }
        std::mem::swap(&mut nearest, &mut best);
    }
    centres
}

/// Labels in `0..k` for every row of `x` (`n x d`) after k-means++ seeding and
/// Lloyd iterations. No cluster is left empty: an emptied cluster takes the
/// row farthest from its centre, so every EM component starts with data.
/// `cols` holds the same rows as `x`; `trials` are the seeding's draws per
/// centre ([`Seeding::trials`](super::Seeding::trials)).
pub fn kmeans_labels(
    x: &RowMatrix,
    cols: &Columns,
    k: usize,
    trials: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<usize> {
    dispatch_dim!(x.n_cols(), lloyd(x, cols, k, trials, rng))
}

/// One work item of the assignment step: its blocks of [`Columns`] and the
/// centres (`k x d`).
struct AssignJob<'a> {
    cols: &'a Columns,
    first_block: usize,
    data: &'a [f64],
    centres: &'a [f64],
}

/// Nearest centre and its squared distance for every row of the work item
/// into `labels` and `best`; whether any label changed. Compiled for the
/// widest vector unit; the distances are summed as in [`dist_sq`], so the
/// labels do not depend on the CPU.
fn assign_chunk(job: &AssignJob<'_>, labels: &mut [usize], best: &mut [f64]) -> bool {
    let mut changed = false;
    assign_dispatch(job, labels, best, &mut changed);
    changed
}

fn assign_dispatch(
    job: &AssignJob<'_>,
    labels: &mut [usize],
    best: &mut [f64],
    changed: &mut bool,
) {
    crate::simd::dispatch!(
        assign_any,
        job: &AssignJob<'_>,
        labels: &mut [usize],
        best: &mut [f64],
        changed: &mut bool
    )
}

#[inline(always)]
fn assign_any(job: &AssignJob<'_>, labels: &mut [usize], best: &mut [f64], changed: &mut bool) {
    dispatch_dim!(job.cols.d, assign_dim(job, labels, best, changed))
}

#[inline(always)]
fn assign_dim<D: Dim>(
    dim: D,
    job: &AssignJob<'_>,
    labels: &mut [usize],
    best: &mut [f64],
    changed: &mut bool,
) {
    let d = dim.value();
    let k = job.centres.len() / d;
    for (b, xt) in job.data.chunks_exact(d * BLOCK_ROWS).enumerate() {
        let valid = job.cols.valid(job.first_block + b);
        let (lb, bb) = (
            &mut labels[b * BLOCK_ROWS..][..valid],
            &mut best[b * BLOCK_ROWS..][..valid],
        );
        for g in (0..valid).step_by(LANES) {
            let mut near = [f64::INFINITY; LANES];
            let mut label = [0usize; LANES];
            for c in 0..k {
                let centre = &job.centres[c * d..][..d];
                let mut dist = [0.0; LANES];
                for (j, m) in centre.iter().enumerate() {
                    let col = &xt[j * BLOCK_ROWS + g..][..LANES];
                    for t in 0..LANES {
                        let e = col[t] - m;
                        dist[t] += e * e;
                    }
                }
                for t in 0..LANES {
                    if dist[t] < near[t] {
                        near[t] = dist[t];
                        label[t] = c;
                    }
                }
            }
            let live = (valid - g).min(LANES);
            let (lb, bb) = (&mut lb[g..g + live], &mut bb[g..g + live]);
            *changed |= lb != &label[..live];
            lb.copy_from_slice(&label[..live]);
            bb.copy_from_slice(&near[..live]);
        }
    }
}

fn lloyd<D: Dim>(
    dim: D,
    x: &RowMatrix,
    cols: &Columns,
    k: usize,
    trials: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<usize> {
    let n = x.n_rows();
    let d = x.n_cols();
    let mut centres = seed_centres(dim, x, k, trials, rng);
    let mut labels = vec![usize::MAX; n];
    let mut best_dist = vec![0.0; n];
    let shift_tol = SHIFT_TOL * mean_column_variance(x);
    for _ in 0..MAX_LLOYD_ITER {
        let cs = centres.as_slice();
        // Rows are independent, so the parallel assignment is deterministic.
        let mut changed = cols
            .chunks()
            .zip(labels.par_chunks_mut(CHUNK_ROWS))
            .zip(best_dist.par_chunks_mut(CHUNK_ROWS))
            .map(|(((first_block, data), lc), bc)| {
                let job = AssignJob {
                    cols,
                    first_block,
                    data,
                    centres: cs,
                };
                assign_chunk(&job, lc, bc)
            })
            .reduce(|| false, |a, b| a || b);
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
        let sum_rows = sums.as_mut_slice();
        for (r, &c) in x.rows().zip(&labels) {
            for (s, v) in sum_rows[c * d..(c + 1) * d].iter_mut().zip(r) {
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
        let labels = kmeans_labels(
            &x,
            &Columns::new(&x),
            2,
            1,
            &mut ChaCha8Rng::seed_from_u64(3),
        );
        for pair in labels.chunks(2) {
            assert_ne!(pair[0], pair[1]);
        }
        assert!(labels.iter().step_by(2).all(|&l| l == labels[0]));
    }

    #[test]
    fn duplicated_rows_still_fill_every_cluster() {
        let x = RowMatrix::from_rows(2, &[[1.0, 2.0]; 6]).unwrap();
        let labels = kmeans_labels(
            &x,
            &Columns::new(&x),
            4,
            4,
            &mut ChaCha8Rng::seed_from_u64(0),
        );
        for c in 0..4 {
            assert!(labels.contains(&c), "cluster {c} empty: {labels:?}");
        }
    }
}
