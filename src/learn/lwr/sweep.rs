//! Choosing k: a log grid of candidates, and a sweep that searches each
//! validation query's neighbours once for every k.

use rayon::prelude::*;

use super::errors::LwrError;
use super::hyperparams::{LwrParams, LwrValidParams, MAX_K};
use crate::learn::data::{check_paired, check_width};
use crate::learn::index::Neighbour;
use crate::learn::knn::KScore;
use crate::learn::model::ModelError;
use crate::learn::select::{ModelKind, Search, Sweep, SweepData, search};
use crate::learn::{Learner, ParamGuard, Regressor};
use crate::matrix::RowMatrix;

/// The default candidates for k: about a factor 1.5 apart from 4 to
/// [`MAX_K`], since a local linear fit wants a few neighbours per input
/// dimension and the best k grows with the noise, the dimension and the
/// size of the data.
pub const K_GRID: [usize; 12] = [4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128, 192];

/// The values of [`K_GRID`] that `n_rows` training rows allow (at least
/// the largest k they allow, so the grid is never empty).
pub fn k_grid(n_rows: usize) -> Vec<usize> {
    let mut ks: Vec<usize> = K_GRID.iter().copied().filter(|&k| k <= n_rows).collect();
    if ks.is_empty() {
        ks.push(n_rows.clamp(1, MAX_K));
    }
    ks
}

/// Fits `params` (its k replaced by each of `ks`) on `train_*` (`n x d_in`,
/// `n x d_out`) once and scores every k on `val_*` (`m x d_in`, `m x d_out`),
/// in parallel over the validation rows; results in the order of `ks`.
///
/// ```
/// use tendon_ik::learn::lwr::{LwrParams, sweep_k};
/// use tendon_ik::matrix::RowMatrix;
/// // y = 2x + 1: every local line is exact, whatever k.
/// let x = RowMatrix::from_vec(8, 1, (0..8).map(f64::from).collect()).unwrap();
/// let y = RowMatrix::from_vec(8, 1, (0..8).map(|i| 2.0 * i as f64 + 1.0).collect()).unwrap();
/// let vx = RowMatrix::from_vec(1, 1, vec![3.5]).unwrap();
/// let vy = RowMatrix::from_vec(1, 1, vec![8.0]).unwrap();
/// let scores = sweep_k(&x, &y, &vx, &vy, &[3, 6], LwrParams::default().ridge(0.0)).unwrap();
/// assert!(scores.iter().all(|s| s.mean_rmse < 1e-12));
/// ```
pub fn sweep_k(
    train_in: &RowMatrix,
    train_out: &RowMatrix,
    val_in: &RowMatrix,
    val_out: &RowMatrix,
    ks: &[usize],
    params: LwrParams,
) -> Result<Vec<KScore>, LwrError> {
    let checked: Vec<LwrValidParams> = ks
        .iter()
        .map(|&k| params.k(k).check())
        .collect::<Result<_, _>>()?;
    let k_max = ks.iter().copied().max().unwrap_or(1);
    let model = params.k(k_max).check()?.fit(train_in, train_out)?;
    check_paired(val_in, val_out)?;
    check_width("validation inputs", val_in, model.n_inputs())?;
    check_width("validation outputs", val_out, model.n_outputs())?;
    let m = model.n_outputs();
    // Squared errors per (k, output), summed over the validation rows in a
    // fixed order of row blocks so the figures do not depend on the threads.
    let blocks: Vec<Vec<f64>> = (0..val_in.n_rows())
        .collect::<Vec<_>>()
        .par_chunks(64)
        .map(|rows| {
            let mut sq = vec![0.0; ks.len() * m];
            let mut pred = vec![0.0; m];
            let mut nb = vec![Neighbour::EMPTY; k_max];
            let (inputs, outputs) = model.leaf_rows();
            for &r in rows {
                let x = val_in.row(r);
                model.index().k_nearest_into(x, &mut nb);
                for (c, p) in checked.iter().enumerate() {
                    // The k nearest are the first k of the k_max nearest.
                    let fit = super::local_fit::LocalFit::new(
                        p,
                        inputs,
                        outputs,
                        &nb[..p.k()],
                        p.degree() >= 1,
                    );
                    fit.predict_into(x, &mut pred);
                    for ((s, p), t) in sq[c * m..(c + 1) * m]
                        .iter_mut()
                        .zip(&pred)
                        .zip(val_out.row(r))
                    {
                        *s += (p - t) * (p - t);
                    }
                }
            }
            sq
        })
        .collect();
    let n = val_in.n_rows().max(1) as f64;
    Ok(ks
        .iter()
        .enumerate()
        .map(|(c, &k)| {
            let rmse_per_output: Vec<f64> = (0..m)
                .map(|j| (blocks.iter().map(|b| b[c * m + j]).sum::<f64>() / n).sqrt())
                .collect();
            let mean_rmse = rmse_per_output.iter().sum::<f64>() / m as f64;
            KScore {
                k,
                rmse_per_output,
                mean_rmse,
            }
        })
        .collect())
}

/// The model selection of [`crate::learn::select::sweep`] for LWR, with the
/// kernel, ridge and degree of `template`: exactly the k of `ks`, each fitted
/// and scored by the same candidate code as every learner's search
/// ([`crate::learn::select::search`]), on the training and validation rows of
/// `data`; the choice is the highest mean validation accuracy, the smaller k
/// on a tie. `progress` is called once per finished fit.
pub fn sweep_lwr(
    template: LwrParams,
    ks: &[usize],
    data: &SweepData<'_>,
    progress: &(dyn Fn() + Sync),
) -> Result<Sweep, ModelError> {
    let mut plan = Search::fixed(ks, 1, 0);
    plan.lwr = template;
    search(ModelKind::Lwr, &plan, std::slice::from_ref(data), &progress)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_fits_the_rows() {
        assert_eq!(k_grid(10), vec![4, 6, 8]);
        assert_eq!(k_grid(3), vec![3]);
        assert_eq!(k_grid(100_000).len(), K_GRID.len());
        assert!(K_GRID.iter().all(|&k| k <= MAX_K));
        assert!(K_GRID.windows(2).all(|w| w[1] > w[0]));
    }
}
