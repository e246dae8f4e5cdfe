//! The rows a sweep validates on: one 10 % validation split or k folds,
//! either shuffled rows or contiguous blocks of rows, carved out of the rows
//! a sweep may see (raw units). The caller keeps its own test rows out of them.

use serde::{Deserialize, Serialize};

use super::SweepData;
use crate::dataset::split::{Split, k_fold, train_test_split};
use crate::matrix::RowMatrix;

/// The most folds: each fold is one more fit of every candidate, and past
/// twenty the folds' validation rows are too few to score on their own.
pub const MAX_FOLDS: usize = 20;

/// Contiguous blocks the rows are cut into for blocked validation, each a
/// twentieth of them: long enough to hold several whole motions of a
/// recording (so a block's rows are not predicted from their own neighbours
/// in time), and enough of them that every fold validates on blocks spread
/// over the whole recording rather than on one kind of motion. Equals
/// [`MAX_FOLDS`]: at most one fold per block.
pub const BLOCKS: usize = MAX_FOLDS;

/// How the validation rows are drawn from the rows a sweep may see.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Validation {
    /// Contiguous blocks of rows in the order given: for a time-ordered
    /// recording the validation rows are whole stretches of motion whose
    /// neighbours in time are not fitted on, as new motions will be. A
    /// shuffled split leaves every validation row's predecessor and successor
    /// in the fit, which rewards interpolating models (a small k) that a new
    /// motion then defeats.
    #[default]
    Blocked,
    /// Rows dealt at random from the seed (scikit-learn's shuffled split),
    /// right for rows with no order.
    Random,
}

impl Validation {
    /// `blocked` or `random`, as on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Blocked => "blocked",
            Self::Random => "random",
        }
    }
}

impl std::str::FromStr for Validation {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "blocked" => Ok(Self::Blocked),
            "random" => Ok(Self::Random),
            _ => Err(format!(
                "unknown validation '{s}': expected blocked or random"
            )),
        }
    }
}

/// The block of each row: `min(BLOCKS, n_rows)` contiguous blocks of
/// nearly equal size, in row order.
fn block_of_rows(n_rows: usize) -> (usize, Vec<usize>) {
    let blocks = BLOCKS.min(n_rows).max(1);
    (blocks, (0..n_rows).map(|i| i * blocks / n_rows).collect())
}

/// `folds` splits of `0..n_rows` for blocked k-fold cross-validation: the
/// rows, in their order, are cut into `BLOCKS` contiguous blocks (one per
/// row when there are fewer rows), and block `b` validates in fold
/// `b % folds`, so each fold's validation rows are a few stretches spread
/// over the recording. Every row is validated exactly once; each split
/// lists its rows in increasing order. `folds` must be in
/// `2..=min(n_rows, BLOCKS)`.
///
/// ```
/// use tendon_ik::learn::select::blocked_k_fold;
/// let f = blocked_k_fold(40, 5);
/// // Blocks of two rows; fold 0 validates on blocks 0, 5, 10 and 15.
/// assert_eq!(f[0].test, [0, 1, 10, 11, 20, 21, 30, 31]);
/// assert_eq!(f[0].train.len(), 32);
/// ```
pub fn blocked_k_fold(n_rows: usize, folds: usize) -> Vec<Split> {
    assert!(
        folds >= 2 && folds <= n_rows.min(BLOCKS),
        "blocked_k_fold needs 2 <= folds <= min(n_rows, BLOCKS)"
    );
    let (_, block) = block_of_rows(n_rows);
    (0..folds)
        .map(|f| {
            let (test, train) = (0..n_rows).partition(|&i| block[i] % folds == f);
            Split { train, test }
        })
        .collect()
}

/// One blocked validation split of about a tenth of `0..n_rows`: the two
/// blocks `o` and `o + BLOCKS / 2` of [`blocked_k_fold`]'s blocks, `o`
/// chosen by `seed`; the rest to fit on. Fewer than two rows: the last row
/// validates.
fn blocked_split(n_rows: usize, seed: u64) -> Split {
    if n_rows < 2 {
        return Split {
            train: Vec::new(),
            test: (0..n_rows).collect(),
        };
    }
    let (blocks, block) = block_of_rows(n_rows);
    let half = blocks / 2;
    let pick = {
        use rand::{RngExt, SeedableRng};
        rand_chacha::ChaCha8Rng::seed_from_u64(seed).random_range(0..half)
    };
    let (test, train) = (0..n_rows).partition(|&i| block[i] == pick || block[i] == pick + half);
    Split { train, test }
}

/// One validation split: fitting rows and validation rows.
pub struct ValidationSplit {
    pub fit_inputs: RowMatrix,
    pub fit_outputs: RowMatrix,
    pub val_inputs: RowMatrix,
    pub val_outputs: RowMatrix,
}

impl ValidationSplit {
    /// Splits `inputs` (`n x d_in`) and `outputs` (`n x d_out`) from
    /// `split_seed`: 10 % of the rows, shuffled, validate (the paper's split).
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

    /// `folds` splits for k-fold cross-validation (shuffled:
    /// [`k_fold`](crate::dataset::split::k_fold); blocked:
    /// [`blocked_k_fold`]), or one 10 % split when `folds` is 0 or 1
    /// (shuffled: [`ValidationSplit::new`]; blocked: one of ten contiguous
    /// blocks, chosen by `split_seed`). `folds` is at most the number of rows.
    pub fn folds(
        inputs: &RowMatrix,
        outputs: &RowMatrix,
        folds: usize,
        validation: Validation,
        split_seed: u64,
    ) -> Vec<Self> {
        let n = inputs.n_rows();
        let splits = match (validation, folds <= 1) {
            (Validation::Random, true) => return vec![Self::new(inputs, outputs, split_seed)],
            (Validation::Random, false) => k_fold(n, folds, split_seed),
            (Validation::Blocked, true) => vec![blocked_split(n, split_seed)],
            (Validation::Blocked, false) => blocked_k_fold(n, folds),
        };
        splits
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The runs of consecutive rows in `rows`.
    fn runs(rows: &[usize]) -> usize {
        1 + rows.windows(2).filter(|w| w[1] != w[0] + 1).count()
    }

    #[test]
    fn blocked_folds_validate_every_row_once_on_whole_blocks() {
        let f = blocked_k_fold(1003, 5);
        let mut tested: Vec<usize> = f.iter().flat_map(|s| s.test.clone()).collect();
        tested.sort_unstable();
        assert_eq!(tested, (0..1003).collect::<Vec<_>>());
        for s in &f {
            assert_eq!(s.train.len() + s.test.len(), 1003);
            assert!(s.train.iter().all(|i| !s.test.contains(i)));
            assert!(s.train.windows(2).all(|w| w[1] > w[0]));
            // Four blocks of about fifty rows each, apart.
            assert_eq!(runs(&s.test), 4, "{:?}", s.test);
            assert!((199..=202).contains(&s.test.len()), "{}", s.test.len());
        }
        assert_eq!(f, blocked_k_fold(1003, 5));
        // As many folds as blocks: leave one block out.
        let one = blocked_k_fold(1003, BLOCKS);
        assert!(one.iter().all(|s| runs(&s.test) == 1));
        // Fewer rows than blocks: a row per block, every fold non-empty.
        assert!(blocked_k_fold(7, 7).iter().all(|s| s.test.len() == 1));
    }

    #[test]
    fn one_blocked_split_is_two_blocks_chosen_by_the_seed() {
        let picks: Vec<Split> = (0..8).map(|s| blocked_split(1000, s)).collect();
        for s in &picks {
            assert_eq!((s.train.len(), s.test.len()), (900, 100));
            assert_eq!(runs(&s.test), 2, "{:?}", s.test);
            assert_eq!(s.test[50] - s.test[0], 500);
        }
        assert_eq!(picks[3], blocked_split(1000, 3));
        assert!(picks.iter().any(|s| s.test != picks[0].test));
        let tiny = blocked_split(4, 1);
        assert_eq!(tiny.train.len() + tiny.test.len(), 4);
        assert!(!tiny.test.is_empty() && !tiny.train.is_empty());
    }
}
