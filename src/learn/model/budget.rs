//! Memory a fit will need, estimated before anything is allocated, against
//! a budget of the machine's memory: a size that cannot fit is refused with
//! the figures instead of aborting on an allocation (or a capacity overflow)
//! part way through.

use super::{Hyperparameters, ModelError};
use crate::learn::ParamGuard;

/// The budget used where `/proc/meminfo` cannot be read (4 GiB).
pub const FALLBACK_BUDGET_BYTES: u64 = 4 << 30;

/// The memory one fit may use: half of the physical memory (`MemTotal` in
/// `/proc/meminfo`), so the data, the model and the rest of the machine keep
/// the other half; [`FALLBACK_BUDGET_BYTES`] where that cannot be read.
pub fn memory_budget_bytes() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| {
            let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
            let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kib.saturating_mul(1024) / 2)
        })
        .unwrap_or(FALLBACK_BUDGET_BYTES)
}

/// Bytes the fit of `hyper` on `n_rows` rows of `d_in` inputs and `d_out`
/// outputs allocates beyond the data, in `u128` so no size overflows:
///
/// - ELM: `H'H` and the QR fallback's R factor, `(L + d_out)^2` values each,
///   plus one block of H (`block_rows x L`) per thread and the weights.
/// - GMR: per restart running at once, the responsibilities (`n x K`) and
///   the means and covariances (`K x d^2`), `d = d_in + d_out`.
/// - KNN and LWR: the k-d tree's copy of the inputs and the outputs.
pub fn fit_bytes(hyper: &Hyperparameters, n_rows: usize, d_in: usize, d_out: usize) -> u128 {
    let (n, di, dout) = (n_rows as u128, d_in as u128, d_out as u128);
    let threads = rayon::current_num_threads().max(1) as u128;
    let values = match hyper {
        Hyperparameters::Elm(p) => match p.check_ref() {
            Ok(p) => {
                let l = p.n_hidden() as u128;
                let block = (p.block_rows() as u128).min(n.max(1));
                2 * (l + dout) * (l + dout) + threads * block * (l + dout) + l * (di + 1 + dout)
            }
            Err(_) => 0,
        },
        Hyperparameters::Gmr(p) => match p.check_ref() {
            Ok(p) => {
                let k = p.n_components() as u128;
                let d = di + dout;
                let parallel = (p.n_restarts() as u128).min(threads);
                parallel * (n * k + 2 * k * d * d + k * d)
            }
            Err(_) => 0,
        },
        Hyperparameters::Knn(_) | Hyperparameters::Lwr(_) => 2 * n * (di + dout),
    };
    values * 8
}

/// Refuses a fit whose [`fit_bytes`] exceed [`memory_budget_bytes`].
pub fn check_fit(
    hyper: &Hyperparameters,
    n_rows: usize,
    d_in: usize,
    d_out: usize,
) -> Result<(), ModelError> {
    let need = fit_bytes(hyper, n_rows, d_in, d_out);
    let budget = memory_budget_bytes();
    if need > u128::from(budget) {
        return Err(ModelError::OverBudget {
            kind: hyper.kind(),
            summary: hyper.summary(),
            rows: n_rows,
            need_bytes: need,
            budget_bytes: budget,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::elm::ElmParams;
    use crate::learn::gmr::GmrParams;

    #[test]
    fn the_elm_estimate_grows_with_the_square_of_the_hidden_size() {
        let small = fit_bytes(&Hyperparameters::Elm(ElmParams::new(100)), 1000, 3, 2);
        let big = fit_bytes(&Hyperparameters::Elm(ElmParams::new(10_000)), 1000, 3, 2);
        // 2 x 10002^2 values of 8 bytes at least.
        assert!(big >= 2 * 10_002 * 10_002 * 8, "{big}");
        assert!(big > 1000 * small / 2, "{small} {big}");
    }

    #[test]
    fn the_gmr_estimate_counts_the_responsibilities() {
        let b = fit_bytes(&Hyperparameters::Gmr(GmrParams::new(50)), 1_000_000, 3, 2);
        assert!(b >= 1_000_000 * 50 * 8, "{b}");
    }

    #[test]
    fn the_budget_is_positive() {
        assert!(memory_budget_bytes() > 0);
    }
}
