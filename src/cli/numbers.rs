//! Whole-number flags that state their accepted range: clap alone reads
//! `--k -1` as an unknown flag ("unexpected argument '-1'"), and a value
//! past the type's range as a bare parse error.

/// Parses a whole number in `min..=max`, or says what is accepted.
fn whole(s: &str, min: u64, max: u64) -> Result<u64, String> {
    let expected = || format!("expected a whole number from {min} to {max}");
    match s.trim().parse::<i128>() {
        Ok(v) if v >= i128::from(min) && v <= i128::from(max) => Ok(v as u64),
        Ok(v) => Err(format!("{v} is out of range: {}", expected())),
        Err(_) => Err(format!("'{s}' is not a whole number: {}", expected())),
    }
}

/// A seed: any `u64`.
pub fn seed(s: &str) -> Result<u64, String> {
    whole(s, 0, u64::MAX)
}

/// KNN's and LWR's k: 1 to the larger of their maxima
/// ([`knn::MAX_K`](tendon_ik::learn::knn::MAX_K),
/// [`lwr::MAX_K`](tendon_ik::learn::lwr::MAX_K)); each learner's check
/// refuses a k beyond its own.
pub fn k(s: &str) -> Result<usize, String> {
    let max = tendon_ik::learn::knn::MAX_K.max(tendon_ik::learn::lwr::MAX_K);
    whole(s, 1, max as u64).map(|v| v as usize)
}

/// LWR's local polynomial degree: 0 to
/// [`MAX_DEGREE`](tendon_ik::learn::lwr::MAX_DEGREE).
pub fn degree(s: &str) -> Result<usize, String> {
    whole(s, 0, tendon_ik::learn::lwr::MAX_DEGREE as u64).map(|v| v as usize)
}

/// A penalty: a finite number >= 0.
pub fn ridge(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!(
            "'{s}' is not a penalty: expected a finite number >= 0"
        )),
    }
}

/// ELM's hidden size: 1 to [`MAX_HIDDEN`](tendon_ik::learn::elm::MAX_HIDDEN).
pub fn hidden(s: &str) -> Result<usize, String> {
    whole(s, 1, tendon_ik::learn::elm::MAX_HIDDEN as u64).map(|v| v as usize)
}

/// ELMs in one `--ensemble`: 1 to [`tendon_ik::learn::elm::MAX_ENSEMBLE`].
pub fn ensemble(s: &str) -> Result<usize, String> {
    whole(s, 1, tendon_ik::learn::elm::MAX_ENSEMBLE as u64).map(|v| v as usize)
}

/// Samples of one collection: 1 to
/// [`MAX_SAMPLES`](tendon_ik::dataset::collect::MAX_SAMPLES); the protocol's
/// own check says how many a sweep needs.
pub fn samples(s: &str) -> Result<usize, String> {
    whole(s, 1, tendon_ik::dataset::collect::MAX_SAMPLES as u64).map(|v| v as usize)
}

/// A count that may be zero (warm-up laps).
pub fn count(s: &str) -> Result<usize, String> {
    whole(s, 0, usize::MAX as u64).map(|v| v as usize)
}

/// A count of at least one (components; its upper bound is the data's).
pub fn positive(s: &str) -> Result<usize, String> {
    whole(s, 1, usize::MAX as u64).map(|v| v as usize)
}

/// Folds of the search's cross-validation: 1 (one validation split) to
/// [`MAX_FOLDS`](tendon_ik::learn::select::MAX_FOLDS).
pub fn folds(s: &str) -> Result<usize, String> {
    whole(s, 1, tendon_ik::learn::select::MAX_FOLDS as u64).map(|v| v as usize)
}

/// Seeds per ELM hidden size: 1 to
/// [`MAX_REPEATS`](tendon_ik::learn::select::MAX_REPEATS).
pub fn repeats(s: &str) -> Result<usize, String> {
    whole(s, 1, tendon_ik::learn::select::MAX_REPEATS as u64).map(|v| v as usize)
}

/// Replicates of the hysteresis study: 1 to
/// [`MAX_REPLICATES`](tendon_ik::experiment::hysteresis::replicates::MAX_REPLICATES).
pub fn replicates(s: &str) -> Result<usize, String> {
    whole(
        s,
        1,
        tendon_ik::experiment::hysteresis::replicates::MAX_REPLICATES as u64,
    )
    .map(|v| v as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_and_oversized_values_state_the_range() {
        assert_eq!(k("3"), Ok(3));
        let e = k("-1").unwrap_err();
        assert!(
            e.contains("-1 is out of range") && e.contains("from 1 to 256"),
            "{e}"
        );
        let e = seed("-1").unwrap_err();
        assert!(e.contains("from 0 to 18446744073709551615"), "{e}");
        assert_eq!(seed("18446744073709551615"), Ok(u64::MAX));
        assert!(hidden("100000").unwrap_err().contains("from 1 to 10000"));
        assert!(positive("two").unwrap_err().contains("not a whole number"));
        assert_eq!(degree("0"), Ok(0));
        assert!(degree("2").unwrap_err().contains("from 0 to 1"));
        // The folds' bound is the search's, not the type's.
        let e = folds("0").unwrap_err();
        assert!(
            e.contains(&format!(
                "from 1 to {}",
                tendon_ik::learn::select::MAX_FOLDS
            )),
            "{e}"
        );
        assert_eq!(folds("5"), Ok(5));
        assert!(samples("-3").unwrap_err().contains("-3 is out of range"));
        assert!(
            samples("20000001")
                .unwrap_err()
                .contains("from 1 to 10000000")
        );
        assert_eq!(count("0"), Ok(0));
        assert!(count("-1").unwrap_err().contains("from 0 to"));
        assert_eq!(ridge("1e-2"), Ok(0.01));
        for bad in ["-0.1", "nan", "inf", "x"] {
            assert!(ridge(bad).unwrap_err().contains(">= 0"), "{bad}");
        }
    }
}
