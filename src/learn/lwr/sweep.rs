//! Choosing k: a log grid of candidates, and a sweep that searches each
//! validation query's neighbours once for every k.

use rayon::prelude::*;

use super::errors::LwrError;
use super::hyperparams::{LwrParams, LwrValidParams, MAX_K};
use crate::learn::data::{check_paired, check_width};
use crate::learn::index::Neighbour;
use crate::learn::knn::KScore;
use crate::learn::metrics::score;
use crate::learn::model::{Hyperparameters, IkModel, ModelError};
use crate::learn::select::{MAX_SWEEP_FITS, ModelKind, Stop, Sweep, SweepData, SweepPoint, edge};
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
            for &r in rows {
                let x = val_in.row(r);
                model.index().k_nearest_into(x, &mut nb);
                for (c, p) in checked.iter().enumerate() {
                    // The k nearest are the first k of the k_max nearest.
                    let fit = super::local_fit::LocalFit::new(
                        p,
                        model.train_inputs(),
                        model.train_outputs(),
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
/// kernel, ridge and degree of `template`: every k of `ks` is fitted through
/// [`IkModel::fit`] (the normalisation and clamping training uses) on the
/// training rows of `data` and scored on its validation rows, in parallel;
/// the choice is the highest mean validation accuracy, the smaller k on a tie.
/// `progress` is called once per finished fit.
pub fn sweep_lwr(
    template: LwrParams,
    ks: &[usize],
    data: &SweepData<'_>,
    progress: &(dyn Fn() + Sync),
) -> Result<Sweep, ModelError> {
    let start = std::time::Instant::now();
    if ks.is_empty() {
        return Err(ModelError::EmptySweep);
    }
    if ks.len() > MAX_SWEEP_FITS {
        return Err(ModelError::TooManyFits {
            values: ks.len(),
            repeats: 1,
        });
    }
    let points = ks
        .par_iter()
        .map(|&k| {
            let p = sweep_point(template.k(k), data);
            progress();
            p
        })
        .collect::<Result<Vec<SweepPoint>, ModelError>>()?;
    let val = |p: &SweepPoint| {
        p.validation_accuracy_pct.iter().sum::<f64>() / p.validation_accuracy_pct.len() as f64
    };
    let best = points
        .iter()
        .max_by(|a, b| val(a).total_cmp(&val(b)).then(b.value.cmp(&a.value)))
        .map(|p| p.value)
        .unwrap_or(ks[0]);
    let at = points.iter().position(|p| p.value == best).unwrap_or(0);
    let cap = ModelKind::Lwr.cap(data.train_inputs.n_rows(), 0);
    let (at_edge, warning) = edge(ModelKind::Lwr, &points, at, Stop::FixedRange, cap);
    Ok(Sweep {
        kind: ModelKind::Lwr,
        parameter: ModelKind::Lwr.parameter(),
        criterion: "highest mean validation accuracy",
        points,
        best,
        hyperparameters: Hyperparameters::Lwr(template.k(best)),
        at_edge,
        warning,
        stop: Stop::FixedRange,
        folds: 1,
        selection_time_s: start.elapsed().as_secs_f64(),
    })
}

fn sweep_point(params: LwrParams, data: &SweepData<'_>) -> Result<SweepPoint, ModelError> {
    let model = IkModel::fit(
        &Hyperparameters::Lwr(params),
        data.train_inputs,
        data.train_outputs,
        data.input_columns,
        data.output_columns,
    )?;
    let acc = |x: &RowMatrix, y: &RowMatrix| -> Result<Vec<f64>, ModelError> {
        let (pred, _) = model.predict_batch(x)?;
        Ok(score(y, &pred, model.output_scaler())
            .into_iter()
            .map(|m| m.accuracy_pct)
            .collect())
    };
    let validation_accuracy_pct = acc(data.val_inputs, data.val_outputs)?;
    Ok(SweepPoint {
        value: params.unchecked().k(),
        train_accuracy_pct: acc(data.train_inputs, data.train_outputs)?,
        validation_accuracy_std_pct: vec![0.0; validation_accuracy_pct.len()],
        validation_accuracy_pct,
        bic: None,
        aic: None,
        ridge: None,
        fit_time_s: model.train_time_s(),
    })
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
