//! History inputs: what a model takes besides its target, from the step before.
//!
//! A static model maps the tip alone to the commands, so it can learn only one
//! branch of each hysteresis loop (issue 18). A model with history also takes
//! what happened `lag` steps before (default 1): the command applied then
//! (`prev-command`), the tip then (`prev-tip`), or the tip's motion since
//! (`direction`, the tip minus the tip `lag` steps before), or the way it
//! moves (`tangent`, that motion scaled to about unit length): the same tip
//! reached while pulling and while releasing a tendon then has different
//! inputs. The learners stay the same algorithms on the wider input.
//!
//! The query of a model with history is its tip columns, then the previous
//! command (one value per output column, in the model's output order), then the
//! previous tip, then the direction, then the tangent (one value per input
//! column each): [`History::columns`] names them `prev_<column>`,
//! `dir_<column>` and `tan_<column>` (without a `_mm` suffix: it has no unit).
//!
//! At training the history comes from row order ([`History::derive`]): the
//! rows must be in time order (`t_s` strictly increasing), and a row's history
//! is the row `lag` rows before it within its segment. A new segment starts at
//! the first row and after a gap in `t_s` longer than [`SEGMENT_GAP_FACTOR`]
//! times the median time step (two recordings in one file, a pause); the first
//! `lag` rows of a segment have no history and are dropped.

use serde::{Deserialize, Serialize};

use crate::dataset::scaling::MinMaxScaler;
use crate::matrix::RowMatrix;

/// A gap in `t_s` longer than this many median time steps starts a new
/// segment: the previous row is then not the step before.
pub const SEGMENT_GAP_FACTOR: f64 = 3.0;

/// The prefix of a history column's name: `prev_right` is the previous `right`.
pub const PREV_PREFIX: &str = "prev_";

/// The prefix of a direction column's name: `dir_x_mm` is `x_mm`'s motion.
pub const DIR_PREFIX: &str = "dir_";

/// The prefix of a tangent column's name: `tan_x` is the x part of the
/// tip's unit direction of motion.
pub const TAN_PREFIX: &str = "tan_";

/// The motion, in the tip's units (mm), below which the tangent shrinks
/// towards zero instead of pointing: `tangent` is `d / sqrt(|d|^2 + f^2)`
/// for the motion `d` over the lag and this floor `f`. A tip at rest has no
/// way of moving, and the unit vector of a motion within the tracker's
/// jitter is noise; well above the floor (any sweep of the paper's circle
/// over a few control steps) the tangent is the unit vector and says only
/// which way the tip moves, not how fast. Coulomb friction, the robot's
/// largest hysteresis effect, flips with the way of motion and not with its
/// speed, so the branch a command lies on is a function of the tangent that
/// a Gaussian mixture's locally linear conditionals can follow across
/// speeds, where the raw motion scales with the speed.
pub const TANGENT_FLOOR_MM: f64 = 0.5;

/// The names `train --history` accepts, in the order the columns come;
/// `lag=N` sets how many steps back the history looks and `weight=W` how
/// much the history inputs count against the tip ([`History::weight`]).
pub const HISTORY_TERMS: [&str; 4] = ["prev-command", "prev-tip", "direction", "tangent"];

/// The longest lag, in steps: the tracking loop keeps this many past steps
/// in a fixed buffer.
pub const MAX_LAG: usize = 64;

fn one() -> usize {
    1
}

fn is_one(v: &usize) -> bool {
    *v == 1
}

fn is_false(v: &bool) -> bool {
    !*v
}

fn unit_weight() -> f64 {
    1.0
}

fn is_unit_weight(v: &f64) -> bool {
    *v == 1.0
}

/// The largest history weight: beyond it the tip would hardly count.
pub const MAX_HISTORY_WEIGHT: f64 = 100.0;

/// The smallest history weight, the reciprocal of the largest: below it the
/// history would hardly count, and the widened range of a history column
/// ([`History::weigh_scaler`]) could overflow.
pub const MIN_HISTORY_WEIGHT: f64 = 1.0 / MAX_HISTORY_WEIGHT;

/// Which history inputs a model takes; the default is none (a static model,
/// and every model file written before history existed).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct History {
    /// The command applied at the previous step, one input per output column.
    #[serde(default)]
    pub prev_command: bool,
    /// The tip at the previous step, one input per input column.
    #[serde(default)]
    pub prev_tip: bool,
    /// The tip's motion since the previous step, one input per input column.
    #[serde(default)]
    pub direction: bool,
    /// The tip's way of motion since the previous step, about unit length
    /// ([`TANGENT_FLOOR_MM`]), one input per input column. Not written when
    /// off, so a file of a model without it is what it was.
    #[serde(default, skip_serializing_if = "is_false")]
    pub tangent: bool,
    /// How many steps back "previous" is (1: the row before).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub lag: usize,
    /// The half-range the history inputs span in the learner's units, the
    /// tip's being 1: the model's input scaler maps each history column's
    /// training range to `[-weight, weight]` ([`History::weigh_scaler`]).
    /// A distance (KNN, LWR, k-means' start of GMR) or a random hidden layer
    /// (ELM) mixes millimetres of tip with degrees of command or
    /// millimetres of motion; min-max scaling alone makes each count by its
    /// extremes, which say nothing of how much the history tells apart.
    #[serde(default = "unit_weight", skip_serializing_if = "is_unit_weight")]
    pub weight: f64,
}

impl Default for History {
    fn default() -> Self {
        Self {
            prev_command: false,
            prev_tip: false,
            direction: false,
            tangent: false,
            lag: 1,
            weight: 1.0,
        }
    }
}

/// Why a history specification or the rows it is derived from were refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HistoryError {
    #[error("history term '{term}' is unknown: expected none or a comma-separated list of {}", HISTORY_TERMS.join(", "))]
    UnknownTerm { term: String },
    #[error("history lag '{value}': expected a whole number of steps from 1 to {MAX_LAG}")]
    BadLag { value: String },
    #[error(
        "history weight '{value}': expected a number from {MIN_HISTORY_WEIGHT} to {MAX_HISTORY_WEIGHT}"
    )]
    BadWeight { value: String },
    #[error(
        "history options '{options}' without a term: give prev-command, prev-tip, direction or tangent beside them (or none for a static model)"
    )]
    OptionsWithoutTerm { options: String },
    /// `row` and `from` are 1-based rows of the matrix.
    #[error(
        "row {row}: the tip's motion since row {from} is not a finite number: the two tips differ by more than a float holds"
    )]
    NonFiniteMotion { row: usize, from: usize },
    #[error("history term '{term}' is given twice")]
    RepeatedTerm { term: String },
    /// `row` is the 1-based row of the matrix (the CSV row minus one).
    #[error(
        "row {row}: t_s = {t_s} is not after the previous row's {previous_t_s}: history inputs need rows in time order"
    )]
    OutOfOrder {
        row: usize,
        t_s: f64,
        previous_t_s: f64,
    },
    /// `row` is the 1-based row of the matrix.
    #[error("row {row}: t_s = {t_s} is not a finite number")]
    NonFiniteTime { row: usize, t_s: f64 },
    #[error(
        "{rows} rows in {segments} segment(s) leave no row with a row {lag} before it in its segment: history with lag {lag} needs a segment of more than {lag} rows in time order"
    )]
    NoHistoryRows {
        rows: usize,
        segments: usize,
        lag: usize,
    },
}

/// The rows kept by [`History::derive`] and their history inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Derived {
    /// Indices (0-based) of the rows that have a row `lag` rows before in
    /// their segment.
    pub rows: Vec<usize>,
    /// One row per kept row: the previous command, the previous tip, the direction.
    pub values: RowMatrix,
    /// How many segments the rows fell into.
    pub segments: usize,
}

impl Derived {
    /// `[tip | history]` for the kept rows: `tip` has one row per row given to
    /// [`History::derive`], the result one per kept row.
    pub fn widen(&self, tip: &RowMatrix) -> RowMatrix {
        let (a, b) = (tip.n_cols(), self.values.n_cols());
        let mut v = Vec::with_capacity(self.rows.len() * (a + b));
        for (k, &i) in self.rows.iter().enumerate() {
            v.extend_from_slice(tip.row(i));
            v.extend_from_slice(self.values.row(k));
        }
        RowMatrix::from_vec(self.rows.len(), a + b, v).expect("rows built to width")
    }
}

impl History {
    /// No history: a static model.
    pub fn none() -> Self {
        Self::default()
    }

    /// Parses `none` or a comma-separated list of [`HISTORY_TERMS`]
    /// (`prev-command`, `prev-command,prev-tip`).
    ///
    /// ```
    /// use tendon_ik::learn::model::History;
    /// let h = History::parse("prev-command").unwrap();
    /// assert!(h.prev_command && !h.prev_tip);
    /// assert_eq!(History::parse("none").unwrap(), History::none());
    /// assert!(History::parse("prev-speed").is_err());
    /// ```
    pub fn parse(spec: &str) -> Result<Self, HistoryError> {
        let mut h = Self::none();
        if spec.trim() == "none" {
            return Ok(h);
        }
        let (mut lag_given, mut weight_given) = (false, false);
        for term in spec.split(',').map(str::trim) {
            if let Some(v) = term.strip_prefix("weight=") {
                h.weight = v
                    .parse()
                    .ok()
                    .filter(|w: &f64| (MIN_HISTORY_WEIGHT..=MAX_HISTORY_WEIGHT).contains(w))
                    .ok_or_else(|| HistoryError::BadWeight { value: v.into() })?;
                if std::mem::replace(&mut weight_given, true) {
                    return Err(HistoryError::RepeatedTerm {
                        term: "weight".into(),
                    });
                }
                continue;
            }
            if let Some(v) = term.strip_prefix("lag=") {
                h.lag = v
                    .parse()
                    .ok()
                    .filter(|l| (1..=MAX_LAG).contains(l))
                    .ok_or_else(|| HistoryError::BadLag { value: v.into() })?;
                if std::mem::replace(&mut lag_given, true) {
                    return Err(HistoryError::RepeatedTerm { term: "lag".into() });
                }
                continue;
            }
            let slot = match term {
                "prev-command" => &mut h.prev_command,
                "prev-tip" => &mut h.prev_tip,
                "direction" => &mut h.direction,
                "tangent" => &mut h.tangent,
                _ => {
                    return Err(HistoryError::UnknownTerm {
                        term: term.to_string(),
                    });
                }
            };
            if *slot {
                return Err(HistoryError::RepeatedTerm {
                    term: term.to_string(),
                });
            }
            *slot = true;
        }
        if h.is_none() {
            return Err(HistoryError::OptionsWithoutTerm {
                options: spec.trim().to_string(),
            });
        }
        Ok(h)
    }

    /// True for a static model.
    pub fn is_none(&self) -> bool {
        !(self.prev_command || self.prev_tip || self.direction || self.tangent)
    }

    /// How many inputs the history adds to `n_tip` tip inputs and `n_command` outputs.
    pub fn width(&self, n_tip: usize, n_command: usize) -> usize {
        usize::from(self.prev_command) * n_command
            + (usize::from(self.prev_tip) + usize::from(self.direction) + usize::from(self.tangent))
                * n_tip
    }

    /// Narrows the scaler of a model's query (`n_tip` tip columns, then the
    /// history columns) so that each history column's training range maps
    /// to `[-weight, weight]` about the same centre: the scaler stays an
    /// affine map per column, so every path that scales a query (the
    /// checks, novelty, calibration) sees the weighted inputs alike.
    pub fn weigh_scaler(&self, scaler: &mut MinMaxScaler, n_tip: usize) {
        if self.weight == 1.0 {
            return;
        }
        for j in n_tip..scaler.dim() {
            let centre = 0.5 * (scaler.min[j] + scaler.max[j]);
            let half = 0.5 * (scaler.max[j] - scaler.min[j]) / self.weight;
            scaler.min[j] = centre - half;
            scaler.max[j] = centre + half;
        }
    }

    /// The names of the history inputs, in query order.
    pub fn columns(&self, tip_columns: &[String], command_columns: &[String]) -> Vec<String> {
        let mut v = Vec::with_capacity(self.width(tip_columns.len(), command_columns.len()));
        if self.prev_command {
            v.extend(command_columns.iter().map(|c| format!("{PREV_PREFIX}{c}")));
        }
        if self.prev_tip {
            v.extend(tip_columns.iter().map(|c| format!("{PREV_PREFIX}{c}")));
        }
        if self.direction {
            v.extend(tip_columns.iter().map(|c| format!("{DIR_PREFIX}{c}")));
        }
        if self.tangent {
            v.extend(
                tip_columns
                    .iter()
                    .map(|c| format!("{TAN_PREFIX}{}", c.strip_suffix("_mm").unwrap_or(c))),
            );
        }
        v
    }

    /// Writes the whole query for one step into `query[..n_tip + width]`:
    /// the target tip, then the history; `prev_command` and `prev_tip` are
    /// those of `lag` steps before (the direction is `tip - prev_tip`, the
    /// tangent [`tangent_into`] of it).
    /// Allocation-free; returns the width.
    pub fn fill_query(
        &self,
        tip: &[f64],
        prev_command: &[f64],
        prev_tip: &[f64],
        query: &mut [f64],
    ) -> usize {
        let mut k = tip.len();
        query[..k].copy_from_slice(tip);
        if self.prev_command {
            query[k..k + prev_command.len()].copy_from_slice(prev_command);
            k += prev_command.len();
        }
        if self.prev_tip {
            query[k..k + prev_tip.len()].copy_from_slice(prev_tip);
            k += prev_tip.len();
        }
        if self.direction {
            for (q, (a, b)) in query[k..k + tip.len()]
                .iter_mut()
                .zip(tip.iter().zip(prev_tip))
            {
                *q = a - b;
            }
            k += tip.len();
        }
        if self.tangent {
            tangent_into(tip, prev_tip, &mut query[k..k + tip.len()]);
            k += tip.len();
        }
        k
    }

    /// The history inputs of every row that has a previous row in its
    /// segment (see the module's documentation): `t_s` gives the time of each
    /// row, `tip` and `command` the rows' tip and applied command.
    pub fn derive(
        &self,
        t_s: &[f64],
        tip: &RowMatrix,
        command: &RowMatrix,
    ) -> Result<Derived, HistoryError> {
        let n = t_s.len();
        assert_eq!(tip.n_rows(), n, "one time per row");
        assert_eq!(command.n_rows(), n, "one time per row");
        for (i, &t) in t_s.iter().enumerate() {
            if !t.is_finite() {
                return Err(HistoryError::NonFiniteTime { row: i + 1, t_s: t });
            }
            if i > 0 && t <= t_s[i - 1] {
                return Err(HistoryError::OutOfOrder {
                    row: i + 1,
                    t_s: t,
                    previous_t_s: t_s[i - 1],
                });
            }
        }
        let mut steps: Vec<f64> = t_s.windows(2).map(|w| w[1] - w[0]).collect();
        let median = if steps.is_empty() {
            0.0
        } else {
            let mid = steps.len() / 2;
            *steps.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1
        };
        let width = self.width(tip.n_cols(), command.n_cols());
        let mut rows = Vec::with_capacity(n.saturating_sub(1));
        let mut values = Vec::with_capacity(n.saturating_sub(1) * width);
        let mut segments = usize::from(n > 0);
        let mut start = 0;
        for i in 1..n {
            if t_s[i] - t_s[i - 1] > SEGMENT_GAP_FACTOR * median {
                segments += 1;
                start = i;
            }
            if i - start < self.lag {
                continue;
            }
            let j = i - self.lag;
            rows.push(i);
            if self.prev_command {
                values.extend_from_slice(command.row(j));
            }
            if self.prev_tip {
                values.extend_from_slice(tip.row(j));
            }
            if self.direction {
                values.extend(tip.row(i).iter().zip(tip.row(j)).map(|(a, b)| a - b));
            }
            if self.tangent {
                let at = values.len();
                values.resize(at + tip.n_cols(), 0.0);
                tangent_into(tip.row(i), tip.row(j), &mut values[at..]);
            }
            // Finite tips whose difference overflows: a non-finite tip is
            // the row checks' to name, with its column.
            let overflows = || {
                tip.row(i)
                    .iter()
                    .zip(tip.row(j))
                    .any(|(a, b)| a.is_finite() && b.is_finite() && !(a - b).is_finite())
            };
            if (self.direction || self.tangent) && overflows() {
                return Err(HistoryError::NonFiniteMotion {
                    row: i + 1,
                    from: j + 1,
                });
            }
        }
        if rows.is_empty() {
            return Err(HistoryError::NoHistoryRows {
                rows: n,
                segments,
                lag: self.lag,
            });
        }
        let values = RowMatrix::from_vec(rows.len(), width, values).expect("rows built to width");
        Ok(Derived {
            rows,
            values,
            segments,
        })
    }
}

/// Writes the tangent of the motion from `prev` to `tip` into `out`:
/// `d / sqrt(|d|^2 + TANGENT_FLOOR_MM^2)` with `d = tip - prev`, so its
/// length is below 1, near 1 once the motion is well past the floor, and 0
/// at rest. Allocation-free.
pub fn tangent_into(tip: &[f64], prev: &[f64], out: &mut [f64]) {
    let mut sq = TANGENT_FLOOR_MM * TANGENT_FLOOR_MM;
    for (a, b) in tip.iter().zip(prev) {
        sq += (a - b) * (a - b);
    }
    let inv = 1.0 / sq.sqrt();
    for (o, (a, b)) in out.iter_mut().zip(tip.iter().zip(prev)) {
        *o = (a - b) * inv;
    }
}

impl std::fmt::Display for History {
    /// The `train --history` spelling: `none`, `prev-command`, `prev-command,prev-tip`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut terms: Vec<String> = [
            self.prev_command,
            self.prev_tip,
            self.direction,
            self.tangent,
        ]
        .iter()
        .zip(HISTORY_TERMS)
        .filter(|(on, _)| **on)
        .map(|(_, t)| t.to_string())
        .collect();
        if terms.is_empty() {
            return f.write_str("none");
        }
        if self.lag != 1 {
            terms.push(format!("lag={}", self.lag));
        }
        if self.weight != 1.0 {
            terms.push(format!("weight={}", self.weight));
        }
        f.write_str(&terms.join(","))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(rows: usize, cols: usize, f: impl Fn(usize, usize) -> f64) -> RowMatrix {
        let v = (0..rows * cols).map(|k| f(k / cols, k % cols)).collect();
        RowMatrix::from_vec(rows, cols, v).unwrap()
    }

    #[test]
    fn parse_and_display_round_trip() {
        for spec in [
            "none",
            "prev-command",
            "prev-tip",
            "prev-command,prev-tip",
            "direction,lag=10",
            "direction,lag=10,weight=0.5",
            "prev-tip,weight=2",
            "tangent,lag=5",
            "direction,tangent,lag=2,weight=0.5",
        ] {
            assert_eq!(History::parse(spec).unwrap().to_string(), spec);
        }
        // The order given does not matter; the query order is fixed.
        assert_eq!(
            History::parse("prev-tip, prev-command")
                .unwrap()
                .to_string(),
            "prev-command,prev-tip"
        );
        assert!(matches!(
            History::parse("prev-command,prev-command"),
            Err(HistoryError::RepeatedTerm { .. })
        ));
        let e = History::parse("speed").unwrap_err().to_string();
        assert!(e.contains("'speed'") && e.contains("prev-command"), "{e}");
        for bad in ["direction,lag=0", "direction,lag=65", "direction,lag=x"] {
            assert!(
                matches!(History::parse(bad), Err(HistoryError::BadLag { .. })),
                "{bad}"
            );
        }
        assert!(matches!(
            History::parse("direction,lag=2,lag=3"),
            Err(HistoryError::RepeatedTerm { .. })
        ));
        for bad in [
            "direction,weight=0",
            "direction,weight=-1",
            "direction,weight=x",
        ] {
            let e = History::parse(bad).unwrap_err();
            assert!(matches!(e, HistoryError::BadWeight { .. }), "{bad}");
        }
        assert!(matches!(
            History::parse("direction,weight=1,weight=2"),
            Err(HistoryError::RepeatedTerm { .. })
        ));
        // A weight so small that the history's scaled range would overflow.
        for bad in ["direction,weight=1e-310", "direction,weight=0.001"] {
            let e = History::parse(bad).unwrap_err();
            assert!(matches!(e, HistoryError::BadWeight { .. }), "{bad}");
            assert!(e.to_string().contains("from 0.01 to 100"), "{e}");
        }
        assert_eq!(
            History::parse("direction,weight=0.01").unwrap().weight,
            0.01
        );
        // Options without a term would silently train a static model.
        for bad in ["lag=5", "weight=0.5", "lag=5,weight=2"] {
            let e = History::parse(bad).unwrap_err();
            assert!(
                matches!(e, HistoryError::OptionsWithoutTerm { .. }),
                "{bad}"
            );
            assert!(e.to_string().contains("direction"), "{e}");
        }
    }

    #[test]
    fn a_motion_that_overflows_is_refused_by_row() {
        let tip = m(3, 3, |i, j| match (i, j) {
            (1, _) => -1e308,
            (2, 1) => 1e308,
            _ => 0.0,
        });
        let cmd = m(3, 2, |_, _| 0.0);
        for spec in ["direction", "tangent"] {
            let h = History::parse(spec).unwrap();
            let e = h.derive(&[0.0, 1.0, 2.0], &tip, &cmd).unwrap_err();
            assert_eq!(
                e,
                HistoryError::NonFiniteMotion { row: 3, from: 2 },
                "{spec}"
            );
            assert!(
                e.to_string()
                    .starts_with("row 3: the tip's motion since row 2"),
                "{e}"
            );
        }
        // prev-tip copies the values: nothing overflows.
        let h = History::parse("prev-tip").unwrap();
        assert!(h.derive(&[0.0, 1.0, 2.0], &tip, &cmd).is_ok());
    }

    #[test]
    fn a_weight_scales_only_the_history_columns_about_their_centre() {
        let data = m(3, 3, |i, j| {
            [[0.0, 10.0, -4.0], [5.0, 20.0, 0.0], [10.0, 30.0, 4.0]][i][j]
        });
        let mut s = MinMaxScaler::fit(&data).unwrap();
        History::parse("direction,weight=0.5")
            .unwrap()
            .weigh_scaler(&mut s, 1);
        let mut out = [0.0; 3];
        s.transform_into(&[10.0, 30.0, -4.0], &mut out);
        // The tip column keeps [-1, 1]; the history columns span [-0.5, 0.5].
        assert_eq!(out, [1.0, 0.5, -0.5]);
        s.transform_into(&[5.0, 20.0, 0.0], &mut out);
        assert_eq!(out, [0.0, 0.0, 0.0]);
        // The default weight leaves the scaler as fitted.
        let mut t = MinMaxScaler::fit(&data).unwrap();
        History::parse("direction").unwrap().weigh_scaler(&mut t, 1);
        assert_eq!(t, MinMaxScaler::fit(&data).unwrap());
    }

    #[test]
    fn the_previous_row_feeds_each_row_and_gaps_start_segments() {
        // Rows at t = 0, 1, 2, then a pause, then 10, 11.
        let t = [0.0, 1.0, 2.0, 10.0, 11.0];
        let tip = m(5, 3, |i, j| (10 * i + j) as f64);
        let cmd = m(5, 2, |i, j| -((10 * i + j) as f64));
        let h = History::parse("prev-command,prev-tip").unwrap();
        let d = h.derive(&t, &tip, &cmd).unwrap();
        // Row 0 and row 3 start segments and have no previous row.
        assert_eq!(d.rows, vec![1, 2, 4]);
        assert_eq!(d.segments, 2);
        assert_eq!(d.values.n_cols(), 5);
        // Row 4's history is row 3: command (-30, -31), tip (30, 31, 32).
        assert_eq!(d.values.row(2), &[-30.0, -31.0, 30.0, 31.0, 32.0]);
        assert_eq!(d.values.row(0), &[0.0, -1.0, 0.0, 1.0, 2.0]);
        let w = d.widen(&tip);
        assert_eq!(w.n_cols(), 8);
        assert_eq!(
            w.row(2),
            &[40.0, 41.0, 42.0, -30.0, -31.0, 30.0, 31.0, 32.0]
        );
    }

    #[test]
    fn a_lag_looks_further_back_and_direction_is_the_motion_since() {
        let t = [0.0, 1.0, 2.0, 3.0, 10.0, 11.0, 12.0];
        let tip = m(7, 3, |i, j| (10 * i + j) as f64);
        let cmd = m(7, 2, |i, _| i as f64);
        let h = History::parse("prev-command,direction,lag=2").unwrap();
        let d = h.derive(&t, &tip, &cmd).unwrap();
        // Two rows after each segment's start: rows 2, 3 and 6.
        assert_eq!(d.rows, vec![2, 3, 6]);
        // Row 6: the command of row 4, the tip's motion from row 4 (20 mm a coordinate).
        assert_eq!(d.values.row(2), &[4.0, 4.0, 20.0, 20.0, 20.0]);
        let mut q = [0.0; 8];
        let w = h.fill_query(&[5.0, 5.0, 5.0], &[1.0, 2.0], &[4.0, 6.0, 5.0], &mut q);
        assert_eq!(&q[..w], &[5.0, 5.0, 5.0, 1.0, 2.0, 1.0, -1.0, 0.0]);
    }

    /// The tangent says which way the tip moves, not how fast: the same way
    /// at twice the speed gives nearly the same inputs, the opposite way
    /// their negation, rest zero; and the query a tracking step builds is
    /// exactly the row training derived from the same two tips.
    #[test]
    fn the_tangent_is_the_way_of_motion_alike_at_training_and_query() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let pts = [
            [0.0, 0.0, 0.0],
            [6.0, 8.0, 0.0],
            [18.0, 24.0, 0.0],
            [12.0, 16.0, 0.0],
            [12.0, 16.0, 0.0],
        ];
        let tip = m(5, 3, |i, j| pts[i][j]);
        let cmd = m(5, 2, |_, _| 0.0);
        let h = History::parse("tangent").unwrap();
        let d = h.derive(&t, &tip, &cmd).unwrap();
        assert_eq!(d.values.n_cols(), 3);
        let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
        // 10 mm then 20 mm the same way: within 0.2 % of each other and of
        // the unit vector (0.6, 0.8, 0).
        let (slow, fast) = (d.values.row(0), d.values.row(1));
        for k in 0..3 {
            assert!((slow[k] - [0.6, 0.8, 0.0][k]).abs() < 2e-3, "{slow:?}");
            assert!((slow[k] - fast[k]).abs() < 2e-3, "{slow:?} {fast:?}");
        }
        assert!(norm(slow) < 1.0 && norm(fast) > norm(slow));
        // Back the other way, then at rest.
        let back = d.values.row(2);
        assert!((0..3).all(|k| (back[k] + slow[k]).abs() < 2e-3), "{back:?}");
        assert_eq!(d.values.row(3), &[0.0, 0.0, 0.0]);
        // The query from the same tips is the derived row, bit for bit.
        let mut q = [0.0; 6];
        for (k, &i) in d.rows.iter().enumerate() {
            let w = h.fill_query(tip.row(i), &[0.0, 0.0], tip.row(i - 1), &mut q);
            assert_eq!(w, 6);
            assert_eq!(&q[..3], tip.row(i));
            assert_eq!(&q[3..6], d.values.row(k));
        }
        let s = |v: &[&str]| v.iter().map(|c| c.to_string()).collect::<Vec<_>>();
        assert_eq!(
            History::parse("direction,tangent")
                .unwrap()
                .columns(&s(&["x_mm", "y"]), &s(&["right"])),
            s(&["dir_x_mm", "dir_y", "tan_x", "tan_y"])
        );
    }

    /// A model file without the tangent is written as before (no such key)
    /// and every file written before the tangent existed loads without it.
    #[test]
    fn the_tangent_is_written_only_when_on() {
        let old = History::parse("direction,lag=5").unwrap();
        let json = serde_json::to_string(&old).unwrap();
        assert_eq!(
            json,
            r#"{"prev_command":false,"prev_tip":false,"direction":true,"lag":5}"#
        );
        assert_eq!(serde_json::from_str::<History>(&json).unwrap(), old);
        let new = History::parse("tangent,lag=5").unwrap();
        let json = serde_json::to_string(&new).unwrap();
        assert!(json.contains(r#""tangent":true"#), "{json}");
        assert_eq!(serde_json::from_str::<History>(&json).unwrap(), new);
    }

    #[test]
    fn rows_out_of_time_order_are_refused_by_row() {
        let tip = m(4, 3, |i, _| i as f64);
        let cmd = m(4, 2, |i, _| i as f64);
        let h = History::parse("prev-command").unwrap();
        let e = h.derive(&[0.0, 1.0, 1.0, 2.0], &tip, &cmd).unwrap_err();
        assert_eq!(
            e,
            HistoryError::OutOfOrder {
                row: 3,
                t_s: 1.0,
                previous_t_s: 1.0
            }
        );
        let e = h
            .derive(&[0.0, f64::NAN, 1.0, 2.0], &tip, &cmd)
            .unwrap_err();
        assert!(
            matches!(e, HistoryError::NonFiniteTime { row: 2, .. }),
            "{e}"
        );
        let one = m(1, 3, |_, _| 0.0);
        let e = h.derive(&[0.0], &one, &m(1, 2, |_, _| 0.0)).unwrap_err();
        assert!(
            matches!(e, HistoryError::NoHistoryRows { rows: 1, .. }),
            "{e}"
        );
        // A lag past every segment names the lag.
        let long = History { lag: 5, ..h };
        let e = long
            .derive(
                &[0.0, 1.0, 2.0, 3.0],
                &m(4, 3, |i, j| (i + j) as f64),
                &m(4, 2, |_, _| 0.0),
            )
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "4 rows in 1 segment(s) leave no row with a row 5 before it in its segment: history with lag 5 needs a segment of more than 5 rows in time order"
        );
    }

    #[test]
    fn the_query_is_tip_then_command_then_tip() {
        let h = History::parse("prev-command,prev-tip").unwrap();
        let mut q = [0.0; 8];
        let w = h.fill_query(&[1.0, 2.0, 3.0], &[4.0, 5.0], &[6.0, 7.0, 8.0], &mut q);
        assert_eq!(w, 8);
        assert_eq!(q, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]);
        let h = History::parse("prev-tip").unwrap();
        let w = h.fill_query(&[1.0, 2.0, 3.0], &[4.0, 5.0], &[6.0, 7.0, 8.0], &mut q);
        assert_eq!(&q[..w], &[1.0, 2.0, 3.0, 6.0, 7.0, 8.0]);
        let s = |v: &[&str]| v.iter().map(|c| c.to_string()).collect::<Vec<_>>();
        assert_eq!(
            History::parse("prev-command,prev-tip")
                .unwrap()
                .columns(&s(&["x_mm", "y_mm", "z_mm"]), &s(&["right", "left"])),
            s(&[
                "prev_right",
                "prev_left",
                "prev_x_mm",
                "prev_y_mm",
                "prev_z_mm"
            ])
        );
    }
}
