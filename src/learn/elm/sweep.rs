//! Choosing the hidden size: fits over sizes and repeated seeds, with the
//! spread of the error over the seeds, as the paper's 100 repeated
//! trainings report it.

use rayon::prelude::*;
use serde::Serialize;

use super::errors::ElmError;
use super::hyperparams::ElmParams;
use super::layers::Layers;
use super::model::check_training;
use crate::learn::ParamGuard;
use crate::learn::data::check_width;
use crate::matrix::RowMatrix;

/// Mean, spread and range of one figure over repeated seeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub mean: f64,
    /// Sample standard deviation (n - 1 in the denominator; 0 for one run).
    pub std: f64,
    pub min: f64,
    pub max: f64,
}

impl Spread {
    /// Summarises `values` (at least one).
    pub fn of(values: &[f64]) -> Spread {
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = if values.len() > 1 {
            values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0)
        } else {
            0.0
        };
        Spread {
            mean,
            std: var.sqrt(),
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

/// One hidden size in [`sweep_hidden`]: per-output RMSE over the repeats.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HiddenScore {
    pub n_hidden: usize,
    /// RMSE of each output column on the training rows, over the seeds.
    pub train_rmse: Vec<Spread>,
    /// RMSE of each output column on the validation rows, over the seeds.
    pub test_rmse: Vec<Spread>,
    /// Mean over outputs of the validation RMSE, over the seeds: rank by its mean.
    pub mean_test_rmse: Spread,
}

fn rmse_per_output(layers: &Layers, inputs: &RowMatrix, outputs: &RowMatrix) -> Vec<f64> {
    let m = outputs.n_cols();
    let mut sq = vec![0.0; m];
    let mut pred = vec![0.0; m];
    for (x, y) in inputs.rows().zip(outputs.rows()) {
        layers.predict_into(x, &mut pred);
        for ((s, p), t) in sq.iter_mut().zip(&pred).zip(y) {
            *s += (p - t) * (p - t);
        }
    }
    let n = inputs.n_rows().max(1) as f64;
    sq.iter().map(|s| (s / n).sqrt()).collect()
}

/// Fits an ELM for every size in `sizes` and every seed `base.seed + r`,
/// `r < repeats` (the other settings from `base`), in parallel, and scores it
/// on the training rows (`n x d_in`, `n x d_out`) and the validation rows
/// (`m x d_in`, `m x d_out`). Deterministic: the same arguments give the same
/// numbers on any number of threads. Results follow the order of `sizes`.
///
/// ```
/// use tendon_ik::learn::elm::{sweep_hidden, ElmParams};
/// use tendon_ik::matrix::RowMatrix;
/// let x = RowMatrix::from_vec(50, 1, (0..50).map(|i| i as f64 / 25.0 - 1.0).collect()).unwrap();
/// let y = RowMatrix::from_vec(50, 1, x.as_slice().iter().map(|v| (3.0 * v).sin()).collect()).unwrap();
/// let s = sweep_hidden(&x, &y, &x, &y, &[1, 20], 3, &ElmParams::default()).unwrap();
/// assert_eq!(s[1].test_rmse[0].min <= s[1].test_rmse[0].max, true);
/// assert!(s[1].mean_test_rmse.mean < s[0].mean_test_rmse.mean); // 20 neurons beat 1
/// ```
pub fn sweep_hidden(
    train_in: &RowMatrix,
    train_out: &RowMatrix,
    val_in: &RowMatrix,
    val_out: &RowMatrix,
    sizes: &[usize],
    repeats: usize,
    base: &ElmParams,
) -> Result<Vec<HiddenScore>, ElmError> {
    check_training(train_in, train_out)?;
    check_training(val_in, val_out)?;
    check_width("validation inputs", val_in, train_in.n_cols())?;
    check_width("validation outputs", val_out, train_out.n_cols())?;
    let repeats = repeats.max(1);
    let jobs: Vec<(usize, u64)> = sizes
        .iter()
        .flat_map(|&l| (0..repeats as u64).map(move |r| (l, r)))
        .collect();
    // Per job: (training RMSE per output, validation RMSE per output).
    let runs: Vec<[Vec<f64>; 2]> = jobs
        .par_iter()
        .map(|&(l, r)| {
            let sized = base.n_hidden(l).check()?;
            let params = ElmParams::from(sized)
                .seed(sized.seed().wrapping_add(r))
                .check()?;
            let layers = params.fit_layers(train_in, train_out)?;
            Ok([
                rmse_per_output(&layers, train_in, train_out),
                rmse_per_output(&layers, val_in, val_out),
            ])
        })
        .collect::<Result<_, ElmError>>()?;
    let m = train_out.n_cols();
    Ok(sizes
        .iter()
        .zip(runs.chunks(repeats))
        .map(|(&n_hidden, runs)| {
            let per_output = |set: usize| -> Vec<Spread> {
                (0..m)
                    .map(|j| Spread::of(&runs.iter().map(|r| r[set][j]).collect::<Vec<_>>()))
                    .collect()
            };
            let means: Vec<f64> = runs
                .iter()
                .map(|r| r[1].iter().sum::<f64>() / m as f64)
                .collect();
            HiddenScore {
                n_hidden,
                train_rmse: per_output(0),
                test_rmse: per_output(1),
                mean_test_rmse: Spread::of(&means),
            }
        })
        .collect())
}
