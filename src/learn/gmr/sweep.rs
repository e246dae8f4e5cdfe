//! Choosing the number of mixture components: one fit per count, scored by
//! BIC and AIC on the training rows.

use std::ops::RangeInclusive;
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::errors::GmrError;
use super::hyperparams::GmmParams;
use crate::learn::ParamGuard;
use crate::matrix::RowMatrix;

/// One row of a component-count sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComponentScore {
    pub k: usize,
    pub bic: f64,
    pub aic: f64,
    /// Training mean log-likelihood per sample.
    pub mean_log_likelihood: f64,
    pub n_iter: usize,
    pub converged: bool,
    /// Wall time of this fit (all restarts); the only non-deterministic field.
    pub fit_time_s: f64,
}

/// Fits one mixture per `k` in `ks` to `joint` (`n x d`) with `base`'s other
/// settings, in parallel, and scores each on the training rows. The same seed
/// gives the same scores whatever the thread count.
pub fn sweep_components(
    joint: &RowMatrix,
    ks: RangeInclusive<usize>,
    base: &GmmParams,
) -> Result<Vec<ComponentScore>, GmrError> {
    if ks.is_empty() || *ks.start() == 0 {
        return Err(GmrError::InvalidParam {
            field: "ks",
            value: format!("{}..={}", ks.start(), ks.end()),
            expected: "give a non-empty range of component counts starting at 1 or more",
        });
    }
    ks.collect::<Vec<_>>()
        .into_par_iter()
        .map(|k| {
            let start = Instant::now();
            let gmm = base.clone().n_components(k).check()?.fit(joint)?;
            let fit_time_s = start.elapsed().as_secs_f64();
            let mean_log_likelihood = gmm.mean_log_likelihood(joint)?;
            Ok(ComponentScore {
                k,
                // One scoring pass for all three numbers.
                bic: gmm.bic_of(mean_log_likelihood, joint.n_rows()),
                aic: gmm.aic_of(mean_log_likelihood, joint.n_rows()),
                mean_log_likelihood,
                n_iter: gmm.n_iter(),
                converged: gmm.converged(),
                fit_time_s,
            })
        })
        .collect()
}

/// The sweep entry with the lowest BIC (the smaller `k` on ties).
pub fn best_by_bic(scores: &[ComponentScore]) -> Option<&ComponentScore> {
    scores
        .iter()
        .min_by(|a, b| a.bic.total_cmp(&b.bic).then(a.k.cmp(&b.k)))
}
