//! The predictive variance of a local fit: the residual variance of the
//! neighbours about their weighted line, and the leverage of the query.
//!
//! The prediction is linear in the neighbours' outputs, `yhat(q) = sum_i l_i y_i`,
//! with `l_i = w_i (1 + (q - xbar)' A^-1 (x_i - xbar))`, `A = S + lambda s^2 I`
//! (the weighted covariance of the inputs plus the ridge). For outputs with
//! independent noise of variance `sigma^2` around the local line, a new
//! observation at `q` differs from the prediction by a variance of
//! `sigma^2 (1 + sum_i l_i^2)`: the noise itself and the fit's own spread
//! (its leverage, large at the edge of the data and beyond it).
//!
//! `sigma^2` is estimated as loess does, from the weighted residual sum of
//! squares `sum_i w_i r_i^2` divided by its expected share of one noise
//! variance, `1 - nu / n_eff`, with `nu` the fit's degrees of freedom (the
//! trace of its hat matrix: 1 for the mean, plus `tr(A^-1 S)` for the slopes)
//! and `n_eff = 1 / sum_i w_i^2` the number of neighbours the weights
//! amount to (Kish's effective sample size; k for equal weights, where this
//! is the unbiased sample variance). With fewer effective neighbours than
//! degrees of freedom the share is floored at `1 / n_eff`: the residuals
//! then say little, and the variance is an underestimate.

use super::hyperparams::MAX_K;
use super::local_fit::{LocalFit, MAX_WIDTH};
use super::model::Lwr;
use crate::learn::index::{Neighbour, Search, with_neighbours};

impl Lwr {
    /// Writes the per-output predictive variance at `input` (finite,
    /// `len == n_inputs()`) to `variance` (`len == n_outputs()`), in the
    /// squared units of the outputs the model was fitted on. Allocates nothing.
    pub fn variance_into(&self, input: &[f64], variance: &mut [f64]) {
        let k = self.params().k();
        with_neighbours::<MAX_K, _>(k, |nb| {
            self.index().gather(input, nb, Search::Tree);
            let fit = self.fit_on(nb);
            self.variance_of(&fit, input, nb, variance);
        });
    }

    fn variance_of(&self, fit: &LocalFit, input: &[f64], nb: &[Neighbour], variance: &mut [f64]) {
        let (d, m, k) = (fit.d, fit.m, fit.k);
        let (inputs, outputs) = self.leaf_rows();
        let w = &fit.w[..k];
        let sum_w2: f64 = w.iter().map(|w| w * w).sum();
        // The query's offset from the neighbours' mean, through A^-1.
        let mut v = [0.0; MAX_WIDTH];
        let mut nu = 1.0;
        if fit.linear {
            for i in 0..d {
                v[i] = input[i] - fit.xbar[i];
            }
            fit.solve_vector(&mut v[..d]);
            // tr(A^-1 S) = d - lambda s^2 tr(A^-1).
            let lift = fit.lift;
            let mut trace_inv = 0.0;
            if lift > 0.0 {
                for i in 0..d {
                    let mut e = [0.0; MAX_WIDTH];
                    e[i] = 1.0;
                    fit.solve_vector(&mut e[..d]);
                    trace_inv += e[i];
                }
            }
            nu += d as f64 - lift * trace_inv;
        }
        let mut rss = [0.0; MAX_WIDTH];
        let mut leverage = 0.0;
        let mut at = [0.0; MAX_WIDTH];
        for (wi, n) in w.iter().zip(nb) {
            let x = inputs.row(n.slot);
            fit.predict_into(x, &mut at[..m]);
            for ((s, y), p) in rss[..m].iter_mut().zip(outputs.row(n.slot)).zip(&at[..m]) {
                *s += wi * (y - p) * (y - p);
            }
            let mut reach = 1.0;
            if fit.linear {
                for i in 0..d {
                    reach += v[i] * (x[i] - fit.xbar[i]);
                }
            }
            let l = wi * reach;
            leverage += l * l;
        }
        let share = (1.0 - nu * sum_w2).max(sum_w2);
        for (o, s) in variance.iter_mut().zip(&rss[..m]) {
            *o = s / share * (1.0 + leverage);
        }
    }
}
