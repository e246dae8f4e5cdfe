//! A trajectory read from a CSV file `t_s,x_mm,y_mm,z_mm`, followed by linear
//! interpolation between its rows.

use std::path::Path;

use super::errors::TrajectoryError;
use super::trajectory::Reference;
use crate::dataset::DatasetError;
use crate::dataset::io::{STDIN_NAME, read_csv_columns};
use crate::fsutil::is_stdio;

/// The columns a trajectory file must have (others are ignored).
pub const TRAJECTORY_COLUMNS: [&str; 4] = ["t_s", "x_mm", "y_mm", "z_mm"];

/// Reference points at given times. One lap runs from the first row's time to
/// the last's; the tracker's time 0 is the first row, and a lap after the first
/// starts over from it (a file whose last point is not its first jumps there).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Sampled {
    /// Where the points came from (the file, or "standard input").
    pub source: String,
    /// Times relative to the first row, s, strictly increasing from 0.
    pub t_s: Vec<f64>,
    pub points_mm: Vec<[f64; 3]>,
}

impl Sampled {
    /// Reads `path` (`-`: standard input). Bad values, missing columns and rows
    /// out of time order are refused naming the file, the row as a spreadsheet
    /// counts it (the header is row 1) and the column.
    pub fn from_csv(path: &Path) -> Result<Self, TrajectoryError> {
        let file = if is_stdio(path) {
            STDIN_NAME.to_string()
        } else {
            path.display().to_string()
        };
        let table = read_csv_columns(path, &TRAJECTORY_COLUMNS).map_err(|source| match source {
            DatasetError::MissingColumn {
                column, available, ..
            } => TrajectoryError::MissingColumn {
                file: file.clone(),
                column,
                found: available,
            },
            source => TrajectoryError::Read {
                file: file.clone(),
                source,
            },
        })?;
        let rows: Vec<[f64; 4]> = table
            .data
            .rows()
            .map(|r| [r[0], r[1], r[2], r[3]])
            .collect();
        Self::from_rows(file, &rows)
    }

    /// Builds from rows `[t_s, x_mm, y_mm, z_mm]`, as read from `source`;
    /// a value that is not finite is refused as the CSV reader refuses it,
    /// with the row a spreadsheet would give it (data row 0 is row 2).
    pub fn from_rows(source: String, rows: &[[f64; 4]]) -> Result<Self, TrajectoryError> {
        if rows.len() < 2 {
            return Err(TrajectoryError::TooShort {
                file: source,
                rows: rows.len(),
            });
        }
        for (i, r) in rows.iter().enumerate() {
            if let Some(j) = r.iter().position(|v| !v.is_finite()) {
                return Err(TrajectoryError::NonFinite {
                    file: source,
                    row: i + 2,
                    column: TRAJECTORY_COLUMNS[j],
                    value: r[j],
                });
            }
        }
        for (i, w) in rows.windows(2).enumerate() {
            if w[1][0] <= w[0][0] {
                return Err(TrajectoryError::OutOfOrder {
                    file: source,
                    // Data row i + 1 (0-based) is spreadsheet row i + 3.
                    row: i + 3,
                    t_s: w[1][0],
                    previous_t_s: w[0][0],
                });
            }
        }
        let t0 = rows[0][0];
        Ok(Self {
            source,
            t_s: rows.iter().map(|r| r[0] - t0).collect(),
            points_mm: rows.iter().map(|r| [r[1], r[2], r[3]]).collect(),
        })
    }
}

impl Reference for Sampled {
    fn period_s(&self) -> f64 {
        self.t_s[self.t_s.len() - 1]
    }

    fn target(&self, t_s: f64) -> [f64; 3] {
        let t = t_s.rem_euclid(self.period_s());
        // The segment [t_s[i], t_s[i + 1]] holding t.
        let i = self
            .t_s
            .partition_point(|&s| s <= t)
            .clamp(1, self.t_s.len() - 1)
            - 1;
        let (a, b) = (self.t_s[i], self.t_s[i + 1]);
        let w = ((t - a) / (b - a)).clamp(0.0, 1.0);
        let (p, q) = (self.points_mm[i], self.points_mm[i + 1]);
        [0, 1, 2].map(|k| p[k] + w * (q[k] - p[k]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_between_rows_relative_to_the_first_time() {
        let s = Sampled::from_rows(
            "mem".into(),
            &[
                [1.0, 40.0, 0.0, 0.0],
                [3.0, 50.0, 10.0, -10.0],
                [5.0, 40.0, 0.0, 0.0],
            ],
        )
        .unwrap();
        assert_eq!(s.period_s(), 4.0);
        assert_eq!(s.target(0.0), [40.0, 0.0, 0.0]);
        assert_eq!(s.target(1.0), [45.0, 5.0, -5.0]);
        assert_eq!(s.target(2.0), [50.0, 10.0, -10.0]);
        assert_eq!(s.target(3.0), [45.0, 5.0, -5.0]);
        // The second lap starts over.
        assert_eq!(s.target(5.0), [45.0, 5.0, -5.0]);
    }

    #[test]
    fn rows_out_of_time_order_are_refused_naming_the_row() {
        let e = Sampled::from_rows(
            "f.csv".into(),
            &[
                [0.0, 0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0, 0.0],
            ],
        )
        .unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("f.csv") && msg.contains("row 4") && msg.contains("t_s"),
            "{msg}"
        );
        assert!(Sampled::from_rows("f".into(), &[[0.0; 4]]).is_err());
    }

    /// A caller's rows (Python's array) reach here unread by the CSV
    /// reader, which refuses a NaN: a NaN point was tracked, and the run
    /// then failed on the model's commands, naming neither row nor column.
    #[test]
    fn values_that_are_not_finite_are_refused_naming_the_row_and_column() {
        let mut rows = [
            [0.0, 40.0, 0.0, 0.0],
            [1.0, 40.0, 5.0, 0.0],
            [2.0, 40.0, 0.0, 0.0],
        ];
        for (j, column) in TRAJECTORY_COLUMNS.iter().enumerate().skip(1) {
            rows[1][j] = f64::NAN;
            let e = Sampled::from_rows("f.csv".into(), &rows).unwrap_err();
            assert!(
                matches!(&e, TrajectoryError::NonFinite { row: 3, column: c, .. } if c == column),
                "{e:?}"
            );
            assert_eq!(
                e.to_string(),
                format!(
                    "trajectory file f.csv, row 3, column {column}: NaN is not a finite number"
                )
            );
            rows[1][j] = f64::INFINITY;
            assert!(Sampled::from_rows("f.csv".into(), &rows).is_err());
            rows[1][j] = 0.0;
        }
    }
}
