//! The rows a sweep validates on: one shuffled 10 % validation split, or k
//! folds, carved out of the rows a sweep may see (raw units). The caller
//! keeps its own test rows out of them.

use super::SweepData;
use crate::dataset::split::{k_fold, train_test_split};
use crate::matrix::RowMatrix;

/// The most folds: each fold is one more fit of every candidate, and past
/// twenty the folds' validation rows are too few to score on their own.
pub const MAX_FOLDS: usize = 20;

/// One validation split: fitting rows and validation rows.
pub struct ValidationSplit {
    pub fit_inputs: RowMatrix,
    pub fit_outputs: RowMatrix,
    pub val_inputs: RowMatrix,
    pub val_outputs: RowMatrix,
}

impl ValidationSplit {
    /// Splits `inputs` (`n x d_in`) and `outputs` (`n x d_out`) from
    /// `split_seed`: 10 % of the rows validate.
    pub fn new(inputs: &RowMatrix, outputs: &RowMatrix, split_seed: u64) -> Self {
        let split = train_test_split(inputs.n_rows(), 0.1, split_seed);
        Self::of(inputs, outputs, &split.train, &split.test)
    }

    fn of(inputs: &RowMatrix, outputs: &RowMatrix, fit: &[usize], val: &[usize]) -> Self {
        Self {
            fit_inputs: inputs.select_rows(fit),
            fit_outputs: outputs.select_rows(fit),
            val_inputs: inputs.select_rows(val),
            val_outputs: outputs.select_rows(val),
        }
    }

    /// `folds` splits for k-fold cross-validation (see
    /// [`k_fold`](crate::dataset::split::k_fold)), or the one 10 % split of
    /// [`ValidationSplit::new`] when `folds` is 0 or 1. `folds` is at most
    /// the number of rows.
    pub fn folds(
        inputs: &RowMatrix,
        outputs: &RowMatrix,
        folds: usize,
        split_seed: u64,
    ) -> Vec<Self> {
        if folds <= 1 {
            return vec![Self::new(inputs, outputs, split_seed)];
        }
        k_fold(inputs.n_rows(), folds, split_seed)
            .iter()
            .map(|s| Self::of(inputs, outputs, &s.train, &s.test))
            .collect()
    }

    /// The split as a sweep sees it.
    pub fn data<'a>(
        &'a self,
        input_columns: &'a [String],
        output_columns: &'a [String],
    ) -> SweepData<'a> {
        SweepData {
            train_inputs: &self.fit_inputs,
            train_outputs: &self.fit_outputs,
            val_inputs: &self.val_inputs,
            val_outputs: &self.val_outputs,
            input_columns,
            output_columns,
        }
    }
}
