//! Each model's hyperparameter and history weight, chosen on held-out rows.
//!
//! The both-ways data holds several times the paper's rows, in more
//! directions of motion, and a history-aware model's input is wider: the
//! capacity that suits the paper's data (Table 1's K, k, H) need not suit
//! it. And a learner that measures distances (KNN, LWR, k-means' start of
//! GMR) or draws a random hidden layer (ELM) mixes the tip's millimetres with
//! the history's units, weighted by nothing but each column's extremes
//! ([`History::weight`]). So every model of the study, static or not, is
//! chosen the same way: fitted on four fifths of its rows for each
//! candidate, scored on the rest (teacher forcing: the recorded history),
//! the least command RMSE wins, and the winner is refitted on every row.
//! If the history does not help on some rows, a small weight or a static
//! model's score says so here, before any trajectory is tracked.

use serde::Serialize;

use crate::learn::model::{History, IkModel, ModelError};
use crate::learn::select::ModelKind;
use crate::matrix::RowMatrix;

/// Consecutive rows per validation block: about ten seconds of recording,
/// one sweep of the paper's protocol, so a held-out row's neighbours in time
/// (nearly the same tip, the same history) are held out with it.
pub const BLOCK_ROWS: usize = 320;

/// Every `HOLDOUT_EVERY`-th block is held out: a fifth of the rows.
pub const HOLDOUT_EVERY: usize = 5;

/// The largest value the study's grid grows to for `kind`, and why: the
/// fitting rows' own limit ([`ModelKind::cap`], the one `train`'s search
/// uses), or, for the learners whose fits on the both-ways rows dominate the
/// study's run, a limit on run time. An EM fit's cost grows with the
/// components and an ELM's with the square of its neurons, and the study
/// must stay a benchmark of minutes: GMR stops at 192 components and the
/// ELM at 1600 neurons (an 80,000 x 1600 hidden matrix per candidate and
/// weight), each two doublings past the study's grid. KNN's queries stay
/// cheap, so it grows to the most neighbours a query may use.
pub fn limit(kind: ModelKind, n_rows: usize, d_joint: usize) -> (usize, &'static str) {
    let (cap, why) = kind.cap(n_rows, d_joint);
    let (time, time_why) = match kind {
        ModelKind::Gmr => (192, "the study's run time (EM on the both-ways rows)"),
        ModelKind::Elm => (1600, "the study's run time (the hidden matrix)"),
        ModelKind::Knn | ModelKind::Lwr => (usize::MAX, ""),
    };
    if time < cap {
        (time, time_why)
    } else {
        (cap, why)
    }
}

/// One candidate's score on the held-out rows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// The learner's hyperparameter ([`ModelKind::parameter`]).
    pub value: usize,
    /// The history weight (1 for a static model).
    pub weight: f64,
    /// RMSE of the predicted commands over every held-out row and output, deg.
    pub rmse_deg: f64,
}

/// The candidate with the least held-out RMSE, and every candidate tried.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Choice {
    pub value: usize,
    /// The history with the chosen weight.
    #[serde(skip)]
    pub history: History,
    pub rmse_deg: f64,
    pub tried: Vec<Candidate>,
    /// How many times the grid grew past its largest value.
    pub grown: usize,
    /// The chosen value is the largest tried, after growing: a larger one
    /// might score better still.
    pub at_edge: bool,
    /// Why the grid stopped growing with the choice at its top ([`limit`]),
    /// `None` when the choice is inside the grid or the value was fixed.
    pub limited_by: Option<&'static str>,
    /// How many weights were tried past the weight grid's ends.
    pub weight_grown: usize,
    /// The chosen weight is the smallest or largest tried and the next step
    /// out would pass [`WEIGHT_LIMITS`]: a weight further out might score
    /// better still.
    pub weight_at_edge: bool,
}

/// The history weights the study's line search stays within: at 1/64 the
/// history spans a sixty-fourth of the tip's scaled range (nearly a static
/// model), at 64 the tip counts as little against the history.
pub const WEIGHT_LIMITS: (f64, f64) = (1.0 / 64.0, 64.0);

/// The rows of the training part and of the held-out part, by block.
pub fn split(n_rows: usize) -> (Vec<usize>, Vec<usize>) {
    (0..n_rows).partition(|i| (i / BLOCK_ROWS) % HOLDOUT_EVERY != HOLDOUT_EVERY - 1)
}

/// Fits `kind` at each of `values` and, for a history-aware model, each of
/// `weights`, on the training blocks of `x` (`[tip | history]`) and `y`,
/// and scores it on the held-out blocks; while the best value is the
/// largest of two or more and twice it is within [`limit`] of the training
/// blocks, doubles it and tries again (a single value is a fixed choice).
/// Then, while the best weight is the smallest or the largest of two or
/// more tried, the weight one step further out (half the smallest, twice
/// the largest, within [`WEIGHT_LIMITS`]) is tried at the best value: a
/// line search along the weight from the grid's best point, not a second
/// grid (each ELM candidate on the both-ways rows is a large fit).
/// Ties go to the earlier candidate.
#[allow(clippy::too_many_arguments)]
pub fn choose(
    x: &RowMatrix,
    y: &RowMatrix,
    tip_columns: &[String],
    command_columns: &[String],
    kind: ModelKind,
    values: &[usize],
    history: History,
    weights: &[f64],
    seed: u64,
) -> Result<Choice, ModelError> {
    let (train, held) = split(x.n_rows());
    let (xt, yt) = (x.select_rows(&train), y.select_rows(&train));
    let (xv, yv) = (x.select_rows(&held), y.select_rows(&held));
    let weights: &[f64] = if history.is_none() { &[1.0] } else { weights };
    let score = |value: usize, h: History| -> Result<Candidate, ModelError> {
        let model = IkModel::fit_with_history(
            &kind.hyperparameters(value, seed),
            h,
            &xt,
            &yt,
            tip_columns,
            command_columns,
        )?;
        let (pred, _) = model.predict_batch(&xv)?;
        let sq: f64 = pred
            .as_slice()
            .iter()
            .zip(yv.as_slice())
            .map(|(p, t)| (p - t) * (p - t))
            .sum();
        Ok(Candidate {
            value,
            weight: h.weight,
            rmse_deg: (sq / pred.as_slice().len().max(1) as f64).sqrt(),
        })
    };
    let mut tried: Vec<Candidate> = Vec::with_capacity(values.len() * weights.len());
    let mut values = values.to_vec();
    let (cap, why) = limit(kind, xt.n_rows(), x.n_cols() + y.n_cols());
    let mut grown = 0;
    let mut next = 0;
    loop {
        for &value in &values[next..] {
            for &weight in weights {
                tried.push(score(value, History { weight, ..history })?);
            }
        }
        let largest = *values.last().expect("at least one value");
        // One value is a fixed choice, not a search: it does not grow.
        let fixed = values.len() == 1;
        if fixed || best(&tried).value < largest || 2 * largest > cap {
            break;
        }
        grown += 1;
        next = values.len();
        values.push(2 * largest);
    }
    let mut weights = weights.to_vec();
    let mut weight_grown = 0;
    let mut weight_at_edge = false;
    if weights.len() > 1 {
        let value = best(&tried).value;
        loop {
            let w = best(&tried).weight;
            let (lo, hi) = weights
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(lo, hi), &w| {
                    (lo.min(w), hi.max(w))
                });
            let next = if w == hi {
                2.0 * hi
            } else if w == lo {
                0.5 * lo
            } else {
                break;
            };
            if !(WEIGHT_LIMITS.0..=WEIGHT_LIMITS.1).contains(&next) {
                weight_at_edge = true;
                break;
            }
            weight_grown += 1;
            weights.push(next);
            let h = History {
                weight: next,
                ..history
            };
            tried.push(score(value, h)?);
        }
    }
    let best = best(&tried);
    let at_edge = best.value == *values.last().expect("at least one value") && values.len() > 1;
    Ok(Choice {
        at_edge,
        limited_by: at_edge.then_some(why),
        weight_grown,
        weight_at_edge,
        value: best.value,
        history: History {
            weight: best.weight,
            ..history
        },
        rmse_deg: best.rmse_deg,
        tried,
        grown,
    })
}

fn best(tried: &[Candidate]) -> Candidate {
    tried
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.rmse_deg.total_cmp(&b.1.rmse_deg).then(a.0.cmp(&b.0)))
        .map(|(_, c)| c.clone())
        .expect("at least one candidate")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A seeded uniform draw in [0, 1) (a linear congruential step), so
    /// the tests' noise needs no generator crate and never changes.
    fn uniform(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn held_out_rows_come_in_whole_blocks_a_fifth_of_them() {
        let n = 10 * BLOCK_ROWS + 7;
        let (train, held) = split(n);
        assert_eq!(train.len() + held.len(), n);
        assert_eq!(held.len(), 2 * BLOCK_ROWS);
        assert_eq!(held[0], 4 * BLOCK_ROWS);
        assert!(held.windows(2).filter(|w| w[1] != w[0] + 1).count() == 1);
    }

    /// A target that only many neighbours average well (noise about a
    /// constant): the best k is past the grid's top, so the grid grows by
    /// doubling up to KNN's limit (the most neighbours a query may use),
    /// and the choice says it stopped there; a target that varies within a
    /// few rows' spacing (a fast sine) is blurred by many neighbours, its
    /// choice is inside the grid and the grid does not grow.
    #[test]
    fn the_grid_grows_while_the_choice_is_at_its_top() {
        let n = 5 * BLOCK_ROWS;
        let mut x = RowMatrix::zeros(n, 1);
        let (mut noisy, mut wiggly) = (RowMatrix::zeros(n, 1), RowMatrix::zeros(n, 1));
        let mut state = 12345u64;
        for i in 0..n {
            let u = uniform(&mut state);
            // A low-discrepancy sequence: every held-out tip has training
            // tips close by on both sides.
            let tip = 10.0 * (i as f64 * 0.618_033_988_749_895).fract();
            x.row_mut(i)[0] = tip;
            noisy.row_mut(i)[0] = u - 0.5;
            wiggly.row_mut(i)[0] = (40.0 * tip).sin();
        }
        let s = |v: &[&str]| v.iter().map(|c| c.to_string()).collect::<Vec<_>>();
        let (tips, cmds) = (s(&["x_mm"]), s(&["right"]));
        let run = |y: &RowMatrix, values: &[usize]| {
            let none = History::none();
            choose(&x, y, &tips, &cmds, ModelKind::Knn, values, none, &[1.0], 1).unwrap()
        };
        let c = run(&noisy, &[4, 8]);
        let values: Vec<usize> = c.tried.iter().map(|t| t.value).collect();
        let (top, why) = limit(ModelKind::Knn, split(n).0.len(), 2);
        assert_eq!(top, crate::learn::knn::MAX_K);
        assert_eq!(values, vec![4, 8, 16, 32, 64], "{:?}", c.tried);
        assert_eq!(c.grown, 3);
        assert_eq!(c.value, top);
        assert!(c.at_edge);
        assert_eq!(c.limited_by, Some(why));
        let c = run(&wiggly, &[2, 4, 8]);
        assert_eq!(c.tried.len(), 3, "{:?}", c.tried);
        assert!(c.value < 8 && c.grown == 0 && !c.at_edge, "{c:?}");
        assert_eq!(c.limited_by, None);
    }

    /// Two branches the tip alone cannot tell apart: the output is the
    /// history's sign. A history weight that lets the history count must
    /// win over one that drowns it, and the static model loses to both.
    #[test]
    fn validation_prefers_the_weight_that_separates_the_branches() {
        let n = 5 * BLOCK_ROWS;
        let mut x = RowMatrix::zeros(n, 2);
        let mut y = RowMatrix::zeros(n, 1);
        for i in 0..n {
            let tip = (i as f64 * 0.37).sin() * 10.0;
            let branch = if (i / 7) % 2 == 0 { 1.0 } else { -1.0 };
            x.row_mut(i).copy_from_slice(&[tip, branch * 0.01]);
            y.row_mut(i)[0] = tip + 5.0 * branch;
        }
        let s = |v: &[&str]| v.iter().map(|c| c.to_string()).collect::<Vec<_>>();
        let h = History::parse("direction").unwrap();
        let c = choose(
            &x,
            &y,
            &s(&["x_mm"]),
            &s(&["right"]),
            ModelKind::Knn,
            &[4],
            h,
            &[1e-6, 1.0],
            1,
        )
        .unwrap();
        assert_eq!((c.tried[0].weight, c.tried[1].weight), (1e-6, 1.0));
        assert!(c.history.weight >= 1.0, "{:?}", c.tried);
        assert!(
            c.tried[0].rmse_deg > 2.0 * c.tried[1].rmse_deg,
            "{:?}",
            c.tried
        );
    }

    /// Two branches again, the history column now the branch plus a
    /// nuisance of nearly its size: too small a weight lets the tip alone
    /// pick the neighbours (both branches), too large a one the history
    /// alone (its nuisance, whatever their tip), so the best weight lies
    /// between. From a grid far below it the best weight is the grid's top,
    /// and the line search doubles it until a weight scores worse than the
    /// one before: the choice is inside what was tried. From a grid whose
    /// best end is already at the limit it stops there and says so.
    #[test]
    fn the_weight_grows_past_the_grid_until_the_choice_is_inside() {
        let n = 5 * BLOCK_ROWS;
        let mut x = RowMatrix::zeros(n, 2);
        let mut y = RowMatrix::zeros(n, 1);
        let mut state = 99u64;
        for i in 0..n {
            let u = uniform(&mut state);
            let tip = (i as f64 * 0.37).sin() * 10.0;
            let branch = if (i / 7) % 2 == 0 { 1.0 } else { -1.0 };
            let nuisance = 0.009 * (2.0 * u - 1.0);
            x.row_mut(i)
                .copy_from_slice(&[tip, branch * 0.01 + nuisance]);
            y.row_mut(i)[0] = tip + 5.0 * branch;
        }
        let s = |v: &[&str]| v.iter().map(|c| c.to_string()).collect::<Vec<_>>();
        let h = History::parse("direction").unwrap();
        let run = |weights: &[f64]| {
            let (tips, cmds) = (s(&["x_mm"]), s(&["right"]));
            choose(&x, &y, &tips, &cmds, ModelKind::Knn, &[4], h, weights, 1).unwrap()
        };
        let c = run(&[1.0 / 32.0, 1.0 / 16.0]);
        let tried: Vec<f64> = c.tried.iter().map(|t| t.weight).collect();
        assert!(c.weight_grown >= 1, "{tried:?}");
        assert!(!c.weight_at_edge, "{:?}", c.tried);
        assert_eq!(tried.len(), 2 + c.weight_grown);
        for (w, next) in tried[1..].iter().zip(&tried[2..]) {
            assert_eq!(*next, 2.0 * w, "{tried:?}");
        }
        // Inside: the last weight tried scored worse than the chosen one.
        let last = c.tried.last().unwrap();
        assert!(last.weight > c.history.weight, "{:?}", c.tried);
        assert!(last.rmse_deg > c.rmse_deg, "{:?}", c.tried);
        assert!(c.history.weight > 1.0 / 16.0, "{:?}", c.tried);
        // Grown downward from a grid whose bottom is best and already at
        // the lower limit: nothing is tried past it, and the edge is named.
        let (lo, _) = WEIGHT_LIMITS;
        let c = run(&[lo, 1e6]);
        assert_eq!(c.weight_grown, 0, "{:?}", c.tried);
        assert_eq!(c.history.weight, lo, "{:?}", c.tried);
        assert!(c.weight_at_edge);
    }
}
