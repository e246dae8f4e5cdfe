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
//! Any time-ordered CSV can be smoothed the same way ([`denoise_with`]): the
//! columns are named ([`DenoiseSpec::columns`]), and the runs smoothed apart
//! are `collect`'s sweeps, the runs of equal values of a named segment
//! column (a sweep number, a pattern label, read as text by [`read_labels`]),
//! or the whole file.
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
    #[error("{labels} segment labels for {rows} rows: give one label per row")]
    LabelCount { labels: usize, rows: usize },
}

/// Coefficients that evaluate the window's least-squares polynomial at each
/// position `s` of the window: `coeffs[s][j]` weighs sample `j`.
///
/// The fit is the projection onto the polynomials of degree at most `order`
/// on the window's points, `coeffs = Q Q'` for an orthonormal basis `Q` of
/// them. `Q` comes from "Vandermonde with Arnoldi" (Brubeck, Nakatsukasa and
/// Trefethen 2021): each column is the last one times the abscissa, made
/// orthogonal to every earlier column twice over. The normal equations of
/// the monomials lose every digit from an order of about a dozen (their
/// condition number grows exponentially with it), which made a straight
/// line come back 80 mm off at order 20 and NaN at 150.
fn coefficients(sg: &SavitzkyGolay) -> Vec<Vec<f64>> {
    let m = sg.window;
    let half = (m / 2).max(1) as f64;
    let x: Vec<f64> = (0..m).map(|j| (j as f64 - (m / 2) as f64) / half).collect();
    let mut q: Vec<Vec<f64>> = vec![vec![1.0 / (m as f64).sqrt(); m]];
    for k in 1..=sg.order {
        let mut v: Vec<f64> = q[k - 1].iter().zip(&x).map(|(a, b)| a * b).collect();
        for _ in 0..2 {
            for c in &q {
                let dot: f64 = c.iter().zip(&v).map(|(a, b)| a * b).sum();
                v.iter_mut().zip(c).for_each(|(v, c)| *v -= dot * c);
            }
        }
        let norm = v.iter().map(|v| v * v).sum::<f64>().sqrt();
        v.iter_mut().for_each(|v| *v /= norm);
        q.push(v);
    }
    (0..m)
        .map(|s| {
            (0..m)
                .map(|j| q.iter().map(|c| c[s] * c[j]).sum())
                .collect()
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

/// The runs of rows that share a label, in order: a new run starts at
/// every row whose label differs from the row before (a label that comes
/// back later starts a new run, as the samples between broke it).
pub fn label_segments<S: AsRef<str>>(labels: &[S]) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..labels.len() {
        if labels[i].as_ref() != labels[i - 1].as_ref() {
            out.push(start..i);
            start = i;
        }
    }
    if !labels.is_empty() {
        out.push(start..labels.len());
    }
    out
}

/// Which rows of a time-ordered table are smoothed together.
#[derive(Debug, Clone, PartialEq)]
pub enum Segments {
    /// `collect`'s sweeps ([`protocol_segments`]), from its `right`, `left`
    /// and `insertion_mm` columns.
    Protocol,
    /// A run per stretch of equal labels ([`label_segments`]), one label per
    /// row: a segment column read by [`read_labels`].
    Labels(Vec<String>),
    /// The whole table is one run.
    Whole,
}

/// What [`denoise_with`] smooths, and where the runs split.
#[derive(Debug, Clone, PartialEq)]
pub struct DenoiseSpec {
    /// The measured columns to smooth, by name; the rest are copied.
    pub columns: Vec<String>,
    pub segments: Segments,
    pub filter: SavitzkyGolay,
}

impl Default for DenoiseSpec {
    /// `collect`'s measured tip within its sweeps, as [`denoise`].
    fn default() -> Self {
        Self {
            columns: MEASURED_COLUMNS.iter().map(|c| c.to_string()).collect(),
            segments: Segments::Protocol,
            filter: SavitzkyGolay::default(),
        }
    }
}

/// Smooths `x_mm, y_mm, z_mm` of a collected table within each protocol sweep;
/// every other column is copied unchanged.
pub fn denoise(table: &Table, sg: &SavitzkyGolay) -> Result<Table, FilterError> {
    denoise_with(
        table,
        &DenoiseSpec {
            filter: *sg,
            ..DenoiseSpec::default()
        },
    )
}

/// Smooths the columns `spec` names within each of its runs; every other
/// column is copied unchanged. A run shorter than the window is left as it is.
pub fn denoise_with(table: &Table, spec: &DenoiseSpec) -> Result<Table, FilterError> {
    let sg = &spec.filter;
    if sg.window.is_multiple_of(2) || sg.window <= sg.order {
        return Err(FilterError::BadWindow {
            window: sg.window,
            order: sg.order,
        });
    }
    let cols = spec
        .columns
        .iter()
        .map(|c| table.column_index(c))
        .collect::<Result<Vec<_>, _>>()?;
    let segments = match &spec.segments {
        Segments::Protocol => protocol_segments(table)?,
        Segments::Labels(labels) => {
            if labels.len() != table.n_rows() {
                return Err(FilterError::LabelCount {
                    labels: labels.len(),
                    rows: table.n_rows(),
                });
            }
            label_segments(labels)
        }
        Segments::Whole => std::iter::once(0..table.n_rows()).collect(),
    };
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

/// The text of the column `column` of a headed CSV, one label per data row,
/// in order; `file` names the source in messages. The rows are the ones a
/// numeric reader of the same bytes sees, so the labels pair with them.
pub fn read_labels(
    reader: impl std::io::Read,
    file: &str,
    column: &str,
) -> Result<Vec<String>, DatasetError> {
    let csv_err = |source: csv::Error| DatasetError::Csv {
        file: file.to_string(),
        source,
    };
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(reader);
    let header = rdr.headers().map_err(csv_err)?.clone();
    let positions: Vec<usize> = header
        .iter()
        .enumerate()
        .filter(|(_, h)| *h == column)
        .map(|(j, _)| j)
        .collect();
    let j = match positions.as_slice() {
        [j] => *j,
        [] => {
            return Err(DatasetError::MissingColumn {
                file: file.to_string(),
                column: column.to_string(),
                available: header.iter().collect::<Vec<_>>().join(", "),
            });
        }
        _ => {
            return Err(DatasetError::DuplicateColumn {
                file: file.to_string(),
                column: column.to_string(),
            });
        }
    };
    let mut labels = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(csv_err)?;
        let label = rec.get(j).ok_or(DatasetError::RaggedRow {
            file: file.to_string(),
            // Spreadsheet rows: the header is row 1.
            row: i + 2,
            expected: header.len(),
            found: rec.len(),
        })?;
        labels.push(label.to_string());
    }
    Ok(labels)
}

/// Reads the numeric columns `names` of the CSV at `path` (`-`: standard
/// input) and the text of its `segment_column`, from one read of the input,
/// so a pipe works too.
pub fn read_with_labels<S: AsRef<str>>(
    path: &std::path::Path,
    names: &[S],
    segment_column: &str,
) -> Result<(Table, Vec<String>), DatasetError> {
    let mut bytes = Vec::new();
    let file = if crate::fsutil::is_stdio(path) {
        std::io::Read::read_to_end(&mut std::io::stdin().lock(), &mut bytes).map_err(|source| {
            DatasetError::Io {
                file: super::io::STDIN_NAME.to_string(),
                source,
            }
        })?;
        super::io::STDIN_NAME.to_string()
    } else {
        let file = path.display().to_string();
        bytes = std::fs::read(path).map_err(|source| DatasetError::Io {
            file: file.clone(),
            source,
        })?;
        file
    };
    let table = super::io::read_csv_columns_from(&bytes[..], &file, names)?;
    let labels = read_labels(&bytes[..], &file, segment_column)?;
    Ok((table, labels))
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
    fn any_named_columns_are_smoothed_within_their_labelled_runs() {
        // Two labelled runs of alternating noise on `tip_x`, a third run too
        // short for the window, and a column left alone.
        let n = 60;
        let rows: Vec<[f64; 2]> = (0..n)
            .map(|i| [if i % 2 == 0 { 1.0 } else { -1.0 }, i as f64])
            .collect();
        let t = Table::new(
            vec!["tip_x".into(), "other".into()],
            RowMatrix::from_rows(2, &rows).unwrap(),
            "t",
        );
        let labels: Vec<String> = (0..n)
            .map(|i| match i {
                0..25 => "a",
                25..55 => "b",
                _ => "c",
            })
            .map(String::from)
            .collect();
        assert_eq!(label_segments(&labels), vec![0..25, 25..55, 55..60]);
        let spec = DenoiseSpec {
            columns: vec!["tip_x".into()],
            segments: Segments::Labels(labels),
            filter: SavitzkyGolay::default(),
        };
        let out = denoise_with(&t, &spec).unwrap();
        for i in 5..50 {
            assert!(
                out.data.get(i, 0).abs() < 0.5,
                "row {i}: {}",
                out.data.get(i, 0)
            );
        }
        for i in 55..60 {
            assert_eq!(out.data.get(i, 0), t.data.get(i, 0), "short run, row {i}");
        }
        assert_eq!(out.data.column(1), t.data.column(1));
        // A missing column is named; a wrong label count is refused.
        let e = denoise_with(
            &t,
            &DenoiseSpec {
                columns: vec!["tip_y".into()],
                ..spec.clone()
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("tip_y"), "{e}");
        let e = denoise_with(
            &t,
            &DenoiseSpec {
                segments: Segments::Labels(vec!["a".into()]),
                ..spec
            },
        )
        .unwrap_err();
        assert!(matches!(
            e,
            FilterError::LabelCount {
                labels: 1,
                rows: 60
            }
        ));
    }

    #[test]
    fn labels_are_read_by_name_as_text() {
        let csv = "t,label,v\n1,rep1_pull,0.5\n2,rep1_pull,0.7\n3,rep1_hold,0.7\n";
        let labels = read_labels(csv.as_bytes(), "f.csv", "label").unwrap();
        assert_eq!(labels, vec!["rep1_pull", "rep1_pull", "rep1_hold"]);
        let e = read_labels(csv.as_bytes(), "f.csv", "phase")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("f.csv") && e.contains("'phase'") && e.contains("t, label, v"),
            "{e}"
        );
        let ragged = "a,b\n1,x\n2\n";
        let e = read_labels(ragged.as_bytes(), "g.csv", "b")
            .unwrap_err()
            .to_string();
        assert!(e.contains("g.csv: row 3"), "{e}");
    }

    #[test]
    fn polynomials_up_to_the_order_pass_unchanged_at_high_orders() {
        // The least-squares fit of a polynomial of the filter's own order
        // is the polynomial: every window position, on and off centre.
        for (window, order) in [(11, 2), (21, 12), (21, 20), (61, 30), (201, 150)] {
            let sg = SavitzkyGolay { window, order };
            let rows: Vec<[f64; 6]> = (0..2 * window)
                .map(|i| {
                    let t = i as f64 / window as f64;
                    [50.0 * t, 1.0 + t - 0.5 * t * t, 3.0, 1.0, 0.0, 0.0]
                })
                .collect();
            let t = table(&rows);
            let out = denoise(&t, &sg).unwrap();
            for i in 0..rows.len() {
                for j in 0..2 {
                    let (got, want) = (out.data.get(i, j), t.data.get(i, j));
                    assert!(
                        (got - want).abs() <= 1e-9 * (1.0 + want.abs()),
                        "window {window}, order {order}, row {i}, column {j}: {got} against {want}"
                    );
                }
            }
        }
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
