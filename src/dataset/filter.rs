//! De-noising of the measured tip track before learning (the paper's preprocessing).
//!
//! The filter is a Savitzky-Golay smoother (least-squares polynomial of order
//! `order` over a sliding window of `window` samples), applied to the measured
//! tip columns `x_mm, y_mm, z_mm` within each contiguous sweep of the protocol.
//! Why this one: the tracker's jitter is white while the tip moves along smooth
//! arcs; a local polynomial removes the jitter but keeps the arcs' curvature
//! (a moving average would pull every circle inward), and its symmetric window
//! is zero-phase, so the smoothed tip is not delayed against the commands, which
//! would bias the learned inverse map. Sweeps are filtered separately because
//! the tip jumps between them. The first and last `window / 2` samples of a
//! sweep use the same polynomial fit evaluated off-centre; a sweep shorter than
//! the window is left as it is. The per-session tracker bias is not noise a
//! filter can see and stays in the data.
//!
//! ```
//! use tendon_ik::dataset::collect::{collect, CollectParams};
//! use tendon_ik::dataset::filter::{denoise, SavitzkyGolay};
//! use tendon_ik::robot::{RobotModel, RobotParams};
//! let model = RobotModel::new(RobotParams::default()).unwrap();
//! let raw = collect(&model, &CollectParams { samples: 3000, ..Default::default() }).unwrap().table;
//! let smooth = denoise(&raw, &SavitzkyGolay::default()).unwrap();
//! let err = |t: &tendon_ik::dataset::Table| {
//!     let (m, g) = (t.column("y_mm").unwrap(), t.column("y_true_mm").unwrap());
//!     m.iter().zip(&g).map(|(a, b)| (a - b).powi(2)).sum::<f64>()
//! };
//! assert!(err(&smooth) < err(&raw));
//! ```

use std::ops::Range;

use nalgebra::{DMatrix, DVector};

use super::{DatasetError, Table};

/// The measured columns the filter smooths.
pub const MEASURED_COLUMNS: [&str; 3] = ["x_mm", "y_mm", "z_mm"];

/// Savitzky-Golay parameters: an odd window longer than the polynomial order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SavitzkyGolay {
    pub window: usize,
    pub order: usize,
}

impl Default for SavitzkyGolay {
    /// 11 samples (0.36 s at the collection's rate, 0.2 rad of phi) and a
    /// quadratic: the arc's curvature is kept, the jitter's variance drops to about a quarter.
    fn default() -> Self {
        Self {
            window: 11,
            order: 2,
        }
    }
}

/// Why the filter could not run.
#[derive(Debug, thiserror::Error)]
pub enum FilterError {
    #[error("Savitzky-Golay window {window} must be odd and larger than the order {order}")]
    BadWindow { window: usize, order: usize },
    #[error(transparent)]
    Dataset(#[from] DatasetError),
}

/// Coefficients that evaluate the window's least-squares polynomial at each
/// position `s` of the window: `coeffs[s][j]` weighs sample `j`.
fn coefficients(sg: &SavitzkyGolay) -> Vec<Vec<f64>> {
    let m = sg.window;
    let half = (m / 2) as f64;
    let a = DMatrix::from_fn(m, sg.order + 1, |j, i| (j as f64 - half).powi(i as i32));
    let ata = a.transpose() * &a;
    let inv = ata
        .try_inverse()
        .expect("Vandermonde normal matrix of distinct nodes is invertible");
    let proj = inv * a.transpose();
    (0..m)
        .map(|s| {
            let x = s as f64 - half;
            let basis = DVector::from_fn(sg.order + 1, |i, _| x.powi(i as i32));
            (basis.transpose() * &proj).iter().copied().collect()
        })
        .collect()
}

/// Contiguous sweeps of the collection protocol: a new sweep starts where the
/// stage position or the commanded bend magnitude `hypot(right, left)` changes.
pub fn protocol_segments(table: &Table) -> Result<Vec<Range<usize>>, DatasetError> {
    let r = table.column("right")?;
    let l = table.column("left")?;
    let ins = table.column("insertion_mm")?;
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..table.n_rows() {
        let (m0, m1) = (r[i - 1].hypot(l[i - 1]), r[i].hypot(l[i]));
        if (m1 - m0).abs() > 1e-6 * (1.0 + m0.abs()) || ins[i] != ins[i - 1] {
            out.push(start..i);
            start = i;
        }
    }
    out.push(start..table.n_rows());
    Ok(out)
}

/// Smooths `x_mm, y_mm, z_mm` of a collected table within each protocol sweep;
/// every other column is copied unchanged.
pub fn denoise(table: &Table, sg: &SavitzkyGolay) -> Result<Table, FilterError> {
    if sg.window.is_multiple_of(2) || sg.window <= sg.order {
        return Err(FilterError::BadWindow {
            window: sg.window,
            order: sg.order,
        });
    }
    let cols = MEASURED_COLUMNS
        .iter()
        .map(|c| table.column_index(c))
        .collect::<Result<Vec<_>, _>>()?;
    let segments = protocol_segments(table)?;
    let coeffs = coefficients(sg);
    let half = sg.window / 2;
    let mut out = table.clone();
    for seg in segments {
        let len = seg.len();
        if len < sg.window {
            continue;
        }
        for &c in &cols {
            for i in 0..len {
                // Window start and position inside it: centred, or pinned at the ends.
                let w0 = i.saturating_sub(half).min(len - sg.window);
                let s = i - w0;
                let v: f64 = coeffs[s]
                    .iter()
                    .enumerate()
                    .map(|(j, k)| k * table.data.get(seg.start + w0 + j, c))
                    .sum();
                out.data.set(seg.start + i, c, v);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matrix::RowMatrix;

    fn table(rows: &[[f64; 6]]) -> Table {
        let names = ["x_mm", "y_mm", "z_mm", "right", "left", "insertion_mm"];
        Table::new(
            names.iter().map(|s| s.to_string()).collect(),
            RowMatrix::from_rows(6, rows).unwrap(),
            "t",
        )
    }

    #[test]
    fn a_quadratic_passes_unchanged_and_sweeps_are_kept_apart() {
        // Two sweeps: a parabola, then a jump to a different parabola.
        let rows: Vec<[f64; 6]> = (0..40)
            .map(|i| {
                let t = i as f64;
                let (y, mag) = if i < 20 {
                    (0.3 * t * t - t, 10.0)
                } else {
                    (500.0 - 2.0 * t * t, 20.0)
                };
                [t, y, 1.0, mag, 0.0, 5.0]
            })
            .collect();
        let t = table(&rows);
        let out = denoise(&t, &SavitzkyGolay::default()).unwrap();
        for i in 0..40 {
            assert!(
                (out.data.get(i, 1) - t.data.get(i, 1)).abs() < 1e-9,
                "row {i}"
            );
            assert_eq!(out.data.get(i, 3), t.data.get(i, 3));
        }
        assert_eq!(protocol_segments(&t).unwrap(), vec![0..20, 20..40]);
    }

    #[test]
    fn white_noise_variance_drops() {
        let rows: Vec<[f64; 6]> = (0..200)
            .map(|i| [if i % 2 == 0 { 1.0 } else { -1.0 }, 0.0, 0.0, 1.0, 0.0, 0.0])
            .collect();
        let out = denoise(&table(&rows), &SavitzkyGolay::default()).unwrap();
        let var: f64 = (20..180).map(|i| out.data.get(i, 0).powi(2)).sum::<f64>() / 160.0;
        assert!(var < 0.1, "{var}");
        assert!(matches!(
            denoise(
                &table(&rows),
                &SavitzkyGolay {
                    window: 4,
                    order: 2
                }
            ),
            Err(FilterError::BadWindow { .. })
        ));
    }
}
