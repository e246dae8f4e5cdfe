//! The paper's random 90/10 train/test split, reproducible from a seed.

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

/// Row indices of a shuffled split: `test_fraction` of the rows (rounded; when
/// the fraction is above 0 and there are two or more rows, at least one and at
/// most all but one) go to `test`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Split {
    pub train: Vec<usize>,
    pub test: Vec<usize>,
}

/// Splits `0..n_rows` at random from `seed`.
///
/// ```
/// use tendon_ik::dataset::split::train_test_split;
/// let s = train_test_split(100, 0.1, 7);
/// assert_eq!((s.train.len(), s.test.len()), (90, 10));
/// assert_eq!(s, train_test_split(100, 0.1, 7));
/// ```
pub fn train_test_split(n_rows: usize, test_fraction: f64, seed: u64) -> Split {
    let mut idx: Vec<usize> = (0..n_rows).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    idx.shuffle(&mut rng);
    let mut n_test = (n_rows as f64 * test_fraction.clamp(0.0, 1.0)).round() as usize;
    if n_rows >= 2 && test_fraction > 0.0 {
        n_test = n_test.clamp(1, n_rows - 1);
    }
    let test = idx.split_off(n_rows - n_test);
    Split { train: idx, test }
}

/// `folds` splits of `0..n_rows` for k-fold cross-validation: the rows are
/// shuffled from `seed` and dealt into `folds` parts of nearly equal size
/// (the first `n_rows % folds` one row larger); split `f` tests on part `f`
/// and trains on the others, each in increasing row order. Every row is
/// tested exactly once. `folds` must be in `2..=n_rows`.
///
/// ```
/// use tendon_ik::dataset::split::k_fold;
/// let f = k_fold(10, 3, 7);
/// assert_eq!(f.iter().map(|s| s.test.len()).collect::<Vec<_>>(), [4, 3, 3]);
/// assert_eq!(f, k_fold(10, 3, 7));
/// ```
pub fn k_fold(n_rows: usize, folds: usize, seed: u64) -> Vec<Split> {
    assert!(
        folds >= 2 && folds <= n_rows,
        "k_fold needs 2 <= folds <= n_rows"
    );
    let mut idx: Vec<usize> = (0..n_rows).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    idx.shuffle(&mut rng);
    let (base, extra) = (n_rows / folds, n_rows % folds);
    let mut part = vec![0; n_rows];
    let mut at = 0;
    for f in 0..folds {
        let len = base + usize::from(f < extra);
        for &i in &idx[at..at + len] {
            part[i] = f;
        }
        at += len;
    }
    (0..folds)
        .map(|f| {
            let (test, train) = (0..n_rows).partition(|&i| part[i] == f);
            Split { train, test }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn k_fold_tests_every_row_once_and_depends_on_the_seed() {
        let f = k_fold(103, 5, 1);
        let mut tested: Vec<usize> = f.iter().flat_map(|s| s.test.clone()).collect();
        tested.sort_unstable();
        assert_eq!(tested, (0..103).collect::<Vec<_>>());
        for s in &f {
            assert_eq!(s.train.len() + s.test.len(), 103);
            assert!(s.train.iter().all(|i| !s.test.contains(i)));
        }
        assert_eq!(f, k_fold(103, 5, 1));
        assert_ne!(f, k_fold(103, 5, 2));
    }

    #[test]
    fn split_is_a_partition_and_depends_on_seed() {
        let s = train_test_split(1000, 0.1, 1);
        let mut all: Vec<usize> = s.train.iter().chain(&s.test).copied().collect();
        all.sort_unstable();
        assert_eq!(all, (0..1000).collect::<Vec<_>>());
        assert_eq!(s.test.len(), 100);
        assert_ne!(s.test, train_test_split(1000, 0.1, 2).test);
    }
}
