//! CSV in and out. Any CSV with a header of column names and numeric fields reads;
//! errors name the file, the 1-based data row and the column.

use std::path::Path;

use super::{DatasetError, Table};
use crate::fsutil::write_atomic_with;
use crate::matrix::RowMatrix;

/// Reads a headed CSV of finite numbers.
pub fn read_csv(path: &Path) -> Result<Table, DatasetError> {
    let file = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|source| DatasetError::Io {
        file: file.clone(),
        source,
    })?;
    read_csv_from(f, &file)
}

/// Reads a headed CSV from any reader; `name` is used in error messages.
pub fn read_csv_from(reader: impl std::io::Read, name: &str) -> Result<Table, DatasetError> {
    let csv_err = |e: csv::Error| DatasetError::Csv {
        file: name.to_string(),
        message: e.to_string(),
    };
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(reader);
    let columns: Vec<String> = rdr
        .headers()
        .map_err(csv_err)?
        .iter()
        .map(str::to_string)
        .collect();
    for (i, c) in columns.iter().enumerate() {
        if columns[..i].contains(c) {
            return Err(DatasetError::DuplicateColumn {
                file: name.to_string(),
                column: c.clone(),
            });
        }
    }
    let n_cols = columns.len();
    let mut data = Vec::new();
    let mut n_rows = 0;
    let mut record = csv::StringRecord::new();
    while rdr.read_record(&mut record).map_err(csv_err)? {
        n_rows += 1;
        if record.len() != n_cols {
            return Err(DatasetError::RaggedRow {
                file: name.to_string(),
                row: n_rows,
                expected: n_cols,
                found: record.len(),
            });
        }
        for (j, field) in record.iter().enumerate() {
            match field.parse::<f64>() {
                Ok(v) if v.is_finite() => data.push(v),
                _ => {
                    return Err(DatasetError::BadValue {
                        file: name.to_string(),
                        row: n_rows,
                        column: columns[j].clone(),
                        value: field.to_string(),
                    });
                }
            }
        }
    }
    if n_rows == 0 {
        return Err(DatasetError::Empty {
            file: name.to_string(),
        });
    }
    let data = RowMatrix::from_vec(n_rows, n_cols, data).expect("shape built row by row");
    Ok(Table::new(columns, data, name))
}

/// Writes `table` to `path` whole or not at all. Numbers use Rust's shortest
/// round-trip formatting, so reading the file back gives the same bits.
pub fn write_csv(path: &Path, table: &Table) -> Result<(), DatasetError> {
    write_atomic_with(path, |w| write_csv_to(w, &table.columns, &table.data))?;
    Ok(())
}

/// Writes a header and rows to `w`.
pub fn write_csv_to<S: AsRef<str>>(
    w: &mut dyn std::io::Write,
    columns: &[S],
    data: &RowMatrix,
) -> std::io::Result<()> {
    let header: Vec<&str> = columns.iter().map(|c| c.as_ref()).collect();
    writeln!(w, "{}", header.join(","))?;
    let mut line = String::new();
    for row in data.rows() {
        line.clear();
        for (j, v) in row.iter().enumerate() {
            if j > 0 {
                line.push(',');
            }
            use std::fmt::Write as _;
            write!(line, "{v}").expect("write to String");
        }
        line.push('\n');
        w.write_all(line.as_bytes())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_keeps_every_bit() {
        let data = RowMatrix::from_vec(2, 2, vec![0.1 + 0.2, -1e-300, 3.0, 1.0 / 3.0]).unwrap();
        let t = Table::new(vec!["a".into(), "b".into()], data.clone(), "mem");
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.csv");
        write_csv(&p, &t).unwrap();
        let back = read_csv(&p).unwrap();
        assert_eq!(back.columns, t.columns);
        assert_eq!(back.data, data);
    }

    #[test]
    fn bad_value_names_file_row_and_column() {
        let e = read_csv_from("x,y\n1,2\n3,abc\n".as_bytes(), "d.csv").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("d.csv") && msg.contains("row 2") && msg.contains("'y'"),
            "{msg}"
        );
    }

    #[test]
    fn nan_and_inf_are_refused() {
        for bad in ["NaN", "inf", "-inf"] {
            let text = format!("x\n{bad}\n");
            assert!(matches!(
                read_csv_from(text.as_bytes(), "f"),
                Err(DatasetError::BadValue { row: 1, .. })
            ));
        }
    }

    #[test]
    fn ragged_rows_and_missing_columns_are_named() {
        let e = read_csv_from("x,y\n1\n".as_bytes(), "f").unwrap_err();
        assert!(matches!(
            e,
            DatasetError::RaggedRow {
                row: 1,
                expected: 2,
                found: 1,
                ..
            }
        ));
        let t = read_csv_from("x,y\n1,2\n".as_bytes(), "f").unwrap();
        let e = t.select(&["z"]).unwrap_err().to_string();
        assert!(e.contains("'z'") && e.contains("x, y"), "{e}");
    }

    #[test]
    fn header_only_and_duplicate_columns_are_refused() {
        assert!(matches!(
            read_csv_from("x,y\n".as_bytes(), "f"),
            Err(DatasetError::Empty { .. })
        ));
        assert!(matches!(
            read_csv_from("x,x\n1,2\n".as_bytes(), "f"),
            Err(DatasetError::DuplicateColumn { .. })
        ));
    }
}
