//! CSV in and out. Any CSV with a header of column names and numeric fields
//! reads; `-` is standard input. Errors name the file, the row as a spreadsheet
//! counts it (the header is row 1, the first data row is row 2) and the column.
//!
//! [`read_csv_columns`] parses only the columns asked for, so a text value, an
//! empty cell or a repeated header name in any other column does not reject the
//! file; [`read_csv`] parses every column.

use std::collections::HashMap;
use std::path::Path;

use super::{DatasetError, Table};
use crate::fsutil::{is_stdio, write_atomic_with};
use crate::matrix::RowMatrix;

/// How standard input is named in messages.
pub const STDIN_NAME: &str = "standard input";

/// Longest field echoed back in a message; a runaway field is cut.
const MAX_SHOWN_VALUE: usize = 40;
/// Most column names listed when one is missing.
const MAX_LISTED_COLUMNS: usize = 30;

/// Reads a headed CSV of finite numbers, every column; `-` is standard input.
pub fn read_csv(path: &Path) -> Result<Table, DatasetError> {
    read_path(path, None::<&[&str]>)
}

/// Reads only the columns `names`, in that order, from a headed CSV; `-` is
/// standard input. Other columns may hold anything; a used name that appears
/// twice in the header, or is missing, is refused naming it.
pub fn read_csv_columns<S: AsRef<str>>(path: &Path, names: &[S]) -> Result<Table, DatasetError> {
    read_path(path, Some(names))
}

fn read_path<S: AsRef<str>>(path: &Path, names: Option<&[S]>) -> Result<Table, DatasetError> {
    if is_stdio(path) {
        return read_from(std::io::stdin().lock(), STDIN_NAME, names);
    }
    let file = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|source| DatasetError::Io {
        file: file.clone(),
        source,
    })?;
    read_from(f, &file, names)
}

/// Reads a headed CSV from any reader, every column; `name` is used in messages.
pub fn read_csv_from(reader: impl std::io::Read, name: &str) -> Result<Table, DatasetError> {
    read_from(reader, name, None::<&[&str]>)
}

/// Reads the columns `names` of a headed CSV from any reader.
pub fn read_csv_columns_from<S: AsRef<str>>(
    reader: impl std::io::Read,
    name: &str,
    names: &[S],
) -> Result<Table, DatasetError> {
    read_from(reader, name, Some(names))
}

fn read_from<S: AsRef<str>>(
    reader: impl std::io::Read,
    name: &str,
    names: Option<&[S]>,
) -> Result<Table, DatasetError> {
    let file = || name.to_string();
    let csv_err = |source: csv::Error| DatasetError::Csv {
        file: file(),
        source,
    };
    let blanks = BlankLines::default();
    let reader = BlankLineReader {
        inner: reader,
        seen: &blanks,
    };
    let mut reader = std::io::BufReader::with_capacity(64 * 1024, reader);
    let delimiter = {
        use std::io::BufRead as _;
        let head = reader.fill_buf().map_err(|source| DatasetError::Io {
            file: file(),
            source,
        })?;
        sniff_delimiter(head)
    };
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .delimiter(delimiter)
        .trim(csv::Trim::All)
        .from_reader(reader);
    let header = rdr.byte_headers().map_err(csv_err)?.clone();
    if header.is_empty() {
        return Err(DatasetError::EmptyFile { file: file() });
    }
    let mut all = Vec::with_capacity(header.len());
    for (j, h) in header.iter().enumerate() {
        let h = std::str::from_utf8(h).map_err(|_| DatasetError::HeaderNotUtf8 {
            file: file(),
            position: j + 1,
        })?;
        all.push(h.to_string());
    }
    let (columns, idx) = match names {
        None => {
            let mut seen = std::collections::HashSet::with_capacity(all.len());
            if let Some(c) = all.iter().find(|c| !seen.insert(c.as_str())) {
                return Err(DatasetError::DuplicateColumn {
                    file: file(),
                    column: c.clone(),
                });
            }
            (all.clone(), (0..all.len()).collect::<Vec<_>>())
        }
        Some(names) => {
            // name -> (first position, seen more than once)
            let mut pos: HashMap<&str, (usize, bool)> = HashMap::with_capacity(all.len());
            for (j, c) in all.iter().enumerate() {
                pos.entry(c.as_str())
                    .and_modify(|e| e.1 = true)
                    .or_insert((j, false));
            }
            let mut idx = Vec::with_capacity(names.len());
            for n in names {
                let n = n.as_ref();
                match pos.get(n) {
                    Some(&(_, true)) => {
                        return Err(DatasetError::DuplicateColumn {
                            file: file(),
                            column: n.to_string(),
                        });
                    }
                    Some(&(j, false)) => idx.push(j),
                    None => {
                        return Err(DatasetError::MissingColumn {
                            file: file(),
                            column: n.to_string(),
                            available: list_columns(&all),
                        });
                    }
                }
            }
            (names.iter().map(|n| n.as_ref().to_string()).collect(), idx)
        }
    };
    let n_fields = all.len();
    let mut data = Vec::new();
    let mut n_rows = 0;
    let mut record = csv::ByteRecord::new();
    // Every message counts rows from the table's index (the header is row
    // 1), as a spreadsheet counts them; the csv reader skips empty lines,
    // so a blank row inside the data is refused rather than dropped, and
    // blank lines after the last row are let go. A record's position is
    // where the reader began reading it, before the empty lines it skipped,
    // so those lines are the ones `blanks` saw from there on.
    let blank_err = |row| DatasetError::BlankRow { file: file(), row };
    let blank_before = |at: Option<&csv::Position>| {
        let lines = blanks.lines.borrow();
        at.is_some_and(|p| lines.binary_search(&p.line()).is_ok())
    };
    if blank_before(header.position()) {
        return Err(blank_err(1));
    }
    let mut pending_blank = None;
    while rdr.read_byte_record(&mut record).map_err(csv_err)? {
        if blank_before(record.position()) {
            pending_blank.get_or_insert(n_rows + 2);
        }
        if record.len() == 1 && record[0].is_empty() && n_fields > 1 {
            pending_blank.get_or_insert(n_rows + 2);
            continue;
        }
        if let Some(row) = pending_blank {
            return Err(blank_err(row));
        }
        n_rows += 1;
        // The header is row 1 of the file, so data row i (1-based) is row i + 1.
        let row = n_rows + 1;
        if record.len() != n_fields {
            return Err(DatasetError::RaggedRow {
                file: file(),
                row,
                expected: n_fields,
                found: record.len(),
            });
        }
        for (k, &j) in idx.iter().enumerate() {
            let field = &record[j];
            match parse_finite(field) {
                Some(v) => data.push(v),
                None => {
                    return Err(DatasetError::BadValue {
                        file: file(),
                        row,
                        column: columns[k].clone(),
                        value: shown(field),
                    });
                }
            }
        }
    }
    if n_rows == 0 {
        return Err(DatasetError::Empty { file: file() });
    }
    let data = RowMatrix::from_vec(n_rows, columns.len(), data).expect("shape built row by row");
    Ok(Table::new(columns, data, name))
}

/// The empty lines of a CSV (1-based line numbers, in order), outside
/// quoted fields, as the bytes pass to the csv reader: it skips them
/// without a trace.
#[derive(Default)]
struct BlankLines {
    lines: std::cell::RefCell<Vec<u64>>,
    state: std::cell::Cell<(u64, bool, bool)>,
}

/// A reader that tells `seen` of every empty line it passes on.
struct BlankLineReader<'a, R> {
    inner: R,
    seen: &'a BlankLines,
}

impl<R: std::io::Read> std::io::Read for BlankLineReader<'_, R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        // (line, at the start of a line, inside quotes)
        let (mut line, mut at_start, mut quoted) = self.seen.state.get();
        if line == 0 {
            (line, at_start) = (1, true);
        }
        for &b in &buf[..n] {
            match b {
                b'\n' => {
                    if at_start && !quoted {
                        self.seen.lines.borrow_mut().push(line);
                    }
                    line += 1;
                    at_start = true;
                }
                b'\r' => {}
                b'"' => {
                    quoted = !quoted;
                    at_start = false;
                }
                _ => at_start = false,
            }
        }
        self.seen.state.set((line, at_start, quoted));
        Ok(n)
    }
}

fn parse_finite(field: &[u8]) -> Option<f64> {
    let v: f64 = std::str::from_utf8(field).ok()?.parse().ok()?;
    v.is_finite().then_some(v)
}

fn shown(field: &[u8]) -> String {
    let s = String::from_utf8_lossy(field);
    match s.char_indices().nth(MAX_SHOWN_VALUE) {
        Some((cut, _)) => format!("{}...", &s[..cut]),
        None => s.into_owned(),
    }
}

fn list_columns(all: &[String]) -> String {
    if all.len() <= MAX_LISTED_COLUMNS {
        return all.join(", ");
    }
    format!(
        "{}, ... and {} more",
        all[..MAX_LISTED_COLUMNS].join(", "),
        all.len() - MAX_LISTED_COLUMNS
    )
}

/// Writes `table` to `path` whole or not at all (`-` is standard output).
/// Numbers are written by [`format_number`], so reading the file back gives
/// the same values (negative zero reads back as zero).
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
            line.push_str(&format_number(*v));
        }
        line.push('\n');
        w.write_all(line.as_bytes())?;
    }
    Ok(())
}

/// Negative zero as zero: a computed `-0.0` (a product or difference that
/// rounded to nothing) means no more than `0` and is written as `0`.
pub fn tidy(v: f64) -> f64 {
    if v == 0.0 { 0.0 } else { v }
}

/// The text of a number in every CSV tendon-ik writes: the fewest digits
/// that read back as the same `f64` (Rust's shortest round-trip), `0` for
/// negative zero, and, as JavaScript writes numbers, in plain notation from
/// 1e-7 up to 1e21 and in exponent notation beyond, so that a rounding
/// residue reads `-7.105427357601002e-15` rather than fourteen zeros and its
/// digits.
///
/// ```
/// use tendon_ik::dataset::io::format_number;
/// assert_eq!(format_number(-0.0), "0");
/// assert_eq!(format_number(0.1 + 0.2), "0.30000000000000004");
/// assert_eq!(format_number(-7.105427357601002e-15), "-7.105427357601002e-15");
/// assert_eq!(format_number(5000.0), "5000");
/// assert_eq!(format_number(1.5e-7), "0.00000015");
/// assert_eq!(format_number(1e21), "1e21");
/// ```
pub fn format_number(v: f64) -> String {
    let v = tidy(v);
    if v == 0.0 || (1e-7..1e21).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Writes every negative zero in a JSON value as zero, so a JSON object
/// reads as its CSV twin ([`format_number`]); serde_json already writes the
/// shortest round-trip digits of every other number.
pub fn tidy_json(value: &mut serde_json::Value) {
    match value {
        serde_json::Value::Number(n) if n.is_f64() && n.as_f64() == Some(0.0) => {
            *n = serde_json::Number::from_f64(0.0).expect("zero is finite");
        }
        serde_json::Value::Array(items) => items.iter_mut().for_each(tidy_json),
        serde_json::Value::Object(map) => map.values_mut().for_each(tidy_json),
        _ => {}
    }
}

/// The field separator of a CSV: the one of `,`, `;` and tab that the header
/// line holds most often, comma on a tie. A spreadsheet in a locale whose
/// decimal mark is a comma saves `;`-separated files, and a copy from a table
/// gives tabs; either reads as well as a comma-separated file.
fn sniff_delimiter(head: &[u8]) -> u8 {
    let line = head.split(|&b| b == b'\n').next().unwrap_or(head);
    let count = |d: u8| line.iter().filter(|&&b| b == d).count();
    [b';', b'\t']
        .into_iter()
        .filter(|&d| count(d) > count(b','))
        .max_by_key(|&d| count(d))
        .unwrap_or(b',')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn semicolon_and_tab_separated_files_read_like_comma_separated_ones() {
        for text in [
            "x;y\n1.5;2\n3;-4\n",
            "x\ty\n1.5\t2\n3\t-4\n",
            "x,y\n1.5,2\n3,-4\n",
        ] {
            let t = read_csv_from(text.as_bytes(), "f").unwrap();
            assert_eq!(t.columns, ["x", "y"], "{text:?}");
            assert_eq!(t.data.row(1), [3.0, -4.0], "{text:?}");
        }
        // A comma in a header name of a semicolon file does not win.
        let t = read_csv_from("a,b;c;d\n1;2;3\n".as_bytes(), "f").unwrap();
        assert_eq!(t.columns, ["a,b", "c", "d"]);
    }

    #[test]
    fn a_blank_row_inside_the_data_is_refused_by_its_row() {
        // Skipped, it shifted every later row's number in every message
        // (row 4 for the bad value on the file's row 5).
        for (text, row) in [
            ("x,y\n1,2\n\n2,3\n3,abc\n", 3),
            ("x,y\n\n1,2\n", 2),
            ("x,y\n1,2\n \n2,3\n", 3),
        ] {
            let e = read_csv_from(text.as_bytes(), "b.csv")
                .unwrap_err()
                .to_string();
            assert_eq!(
                e,
                format!(
                    "b.csv: row {row} is blank: a blank row inside the data would shift the numbers of the rows after it; remove it"
                ),
                "{text:?}"
            );
        }
        // Blank lines after the last row are an editor's, not a row.
        let t = read_csv_from("x,y\n1,2\n3,4\n\n\n".as_bytes(), "b.csv").unwrap();
        assert_eq!(t.data.n_rows(), 2);
        // A quoted field over two lines is one row, as a spreadsheet shows it.
        let e = read_csv_columns_from("note,x\n\"a\nb\",1\nc,z\n".as_bytes(), "q.csv", &["x"])
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("q.csv: row 3, column 'x'"), "{e}");
        // Spaces after the last row are as blank.
        assert_eq!(
            read_csv_from("x,y\n1,2\n  \n".as_bytes(), "b.csv")
                .unwrap()
                .data
                .n_rows(),
            1
        );
    }

    #[test]
    fn an_empty_file_is_called_empty() {
        // It was "no column named 'x_mm' (columns are: )".
        for text in ["", "\n\n"] {
            let e = read_csv_columns_from(text.as_bytes(), "e.csv", &["x_mm"]).unwrap_err();
            assert_eq!(
                e.to_string(),
                "e.csv: the file is empty: expected a header row naming its columns"
            );
        }
    }

    #[test]
    fn numbers_are_written_short_and_without_negative_zero() {
        let data =
            RowMatrix::from_vec(1, 4, vec![-0.0, -7.105427357601002e-15, 200.0, 0.032515]).unwrap();
        let mut out = Vec::new();
        write_csv_to(&mut out, &["a", "b", "c", "d"], &data).unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "a,b,c,d\n0,-7.105427357601002e-15,200,0.032515\n"
        );
        let mut v = serde_json::json!({"a": -0.0, "b": [1.5, -0.0], "c": -2});
        tidy_json(&mut v);
        assert_eq!(v.to_string(), r#"{"a":0.0,"b":[1.5,0.0],"c":-2}"#);
    }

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
    fn bad_value_names_file_spreadsheet_row_and_column() {
        // "3,abc" is the third line of the file: row 3 as a spreadsheet counts.
        let e = read_csv_from("x,y\n1,2\n3,abc\n".as_bytes(), "d.csv").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("d.csv") && msg.contains("row 3,") && msg.contains("'y'"),
            "{msg}"
        );
    }

    #[test]
    fn nan_and_inf_are_refused() {
        for bad in ["NaN", "inf", "-inf", "1e309", "infinity"] {
            let text = format!("x\n{bad}\n");
            assert!(
                matches!(
                    read_csv_from(text.as_bytes(), "f"),
                    Err(DatasetError::BadValue { row: 2, .. })
                ),
                "{bad}"
            );
        }
        let t = read_csv_from("x\n1e308\n-0\n".as_bytes(), "f").unwrap();
        assert_eq!(t.data.column(0), [1e308, -0.0]);
    }

    #[test]
    fn ragged_rows_and_missing_columns_are_named() {
        let e = read_csv_from("x,y\n1\n".as_bytes(), "f").unwrap_err();
        assert!(matches!(
            e,
            DatasetError::RaggedRow {
                row: 2,
                expected: 2,
                found: 1,
                ..
            }
        ));
        let t = read_csv_from("x,y\n1,2\n".as_bytes(), "f").unwrap();
        let e = t.select(&["z"]).unwrap_err().to_string();
        assert!(e.contains("'z'") && e.contains("x, y"), "{e}");
        let e = read_csv_columns_from("x,y\n1,2\n".as_bytes(), "f", &["z"])
            .unwrap_err()
            .to_string();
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

    #[test]
    fn unused_columns_may_hold_anything() {
        let text = "note,x,dup,y,dup\nhello,1,a,2,\n,3,b,4,c\n";
        let t = read_csv_columns_from(text.as_bytes(), "f", &["y", "x"]).unwrap();
        assert_eq!(t.columns, ["y", "x"]);
        assert_eq!(t.data.row(0), [2.0, 1.0]);
        assert_eq!(t.data.row(1), [4.0, 3.0]);
        assert!(
            read_csv_from(text.as_bytes(), "f").is_err(),
            "all columns are parsed"
        );
        // Non-UTF-8 bytes in an unused column are fine too.
        let bytes = b"x,junk\n1,\xff\xfe\n";
        assert_eq!(
            read_csv_columns_from(&bytes[..], "f", &["x"])
                .unwrap()
                .data
                .row(0),
            [1.0]
        );
    }

    #[test]
    fn a_repeated_used_name_is_refused_naming_it() {
        let e =
            read_csv_columns_from("x,y,x\n1,2,3\n".as_bytes(), "f.csv", &["y", "x"]).unwrap_err();
        assert!(
            matches!(&e, DatasetError::DuplicateColumn { column, .. } if column == "x"),
            "{e}"
        );
        assert!(e.to_string().contains("f.csv"), "{e}");
    }

    #[test]
    fn a_bad_value_in_a_used_column_names_the_column() {
        let e = read_csv_columns_from("a,b\n1,2\nz,\n".as_bytes(), "f", &["b"]).unwrap_err();
        assert!(
            matches!(&e, DatasetError::BadValue { row: 3, column, value, .. } if column == "b" && value.is_empty()),
            "{e}"
        );
    }

    #[test]
    fn a_long_bad_value_is_cut_in_the_message() {
        let long = "q".repeat(10_000);
        let e = read_csv_from(format!("x\n{long}\n").as_bytes(), "f").unwrap_err();
        assert!(e.to_string().len() < 200, "{e}");
    }
}
