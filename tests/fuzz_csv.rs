//! Bounded, seeded mutation of a valid collected CSV: byte flips, truncation,
//! field swaps, numeric extremes, shape changes, BOM, CRLF and quotes. Whatever
//! the bytes, `read_csv` returns and never panics: either an error naming the
//! file and a row or column, or a table whose every value is finite.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use tendon_ik::dataset::DatasetError;
use tendon_ik::dataset::collect::{CollectParams, collect};
use tendon_ik::dataset::io::{read_csv, read_csv_columns, read_csv_from, write_csv_to};
use tendon_ik::robot::{RobotModel, RobotParams};

const CASES: usize = 2_400;

fn valid_csv() -> Vec<u8> {
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let out = collect(
        &model,
        &CollectParams {
            samples: 650,
            ..CollectParams::default()
        },
    )
    .unwrap();
    let t = out.table;
    let keep: Vec<usize> = (0..t.n_rows()).step_by(t.n_rows() / 40).collect();
    let mut bytes = Vec::new();
    write_csv_to(&mut bytes, &t.columns, &t.data.select_rows(&keep)).unwrap();
    bytes
}

const EXTREMES: [&str; 16] = [
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "1e309",
    "-0",
    "0",
    "5e-324",
    "NaN",
    "inf",
    "-inf",
    "",
    " ",
    "\"1\"",
    "\"1,2\"",
    "1e",
    "0x10",
];

fn lines(b: &[u8]) -> Vec<Vec<u8>> {
    b.split(|&c| c == b'\n').map(<[u8]>::to_vec).collect()
}

fn join(ls: &[Vec<u8>]) -> Vec<u8> {
    ls.join(&b'\n')
}

fn mutate(rng: &mut ChaCha8Rng, base: &[u8]) -> Vec<u8> {
    let mut b = base.to_vec();
    for _ in 0..rng.random_range(1..=3) {
        if b.is_empty() {
            break;
        }
        match rng.random_range(0..12) {
            0 => {
                let i = rng.random_range(0..b.len());
                b[i] ^= 1 << rng.random_range(0..8);
            }
            1 => {
                let i = rng.random_range(0..b.len());
                b[i] = rng.random();
            }
            2 => b.truncate(rng.random_range(0..b.len())),
            3 | 4 => {
                // A field replaced by an extreme, a quote or nothing.
                let mut ls = lines(&b);
                let r = rng.random_range(0..ls.len());
                let mut fields: Vec<Vec<u8>> =
                    ls[r].split(|&c| c == b',').map(<[u8]>::to_vec).collect();
                let f = rng.random_range(0..fields.len());
                fields[f] = EXTREMES[rng.random_range(0..EXTREMES.len())]
                    .as_bytes()
                    .to_vec();
                ls[r] = fields.join(&b',');
                b = join(&ls);
            }
            5 => {
                // Two fields of a row swapped (header included).
                let mut ls = lines(&b);
                let r = rng.random_range(0..ls.len());
                let mut fields: Vec<Vec<u8>> =
                    ls[r].split(|&c| c == b',').map(<[u8]>::to_vec).collect();
                let (i, j) = (
                    rng.random_range(0..fields.len()),
                    rng.random_range(0..fields.len()),
                );
                fields.swap(i, j);
                ls[r] = fields.join(&b',');
                b = join(&ls);
            }
            6 => {
                // Shape: a field dropped or added, a line dropped or duplicated.
                let mut ls = lines(&b);
                let r = rng.random_range(0..ls.len());
                match rng.random_range(0..4) {
                    0 => {
                        if let Some(p) = ls[r].iter().rposition(|&c| c == b',') {
                            ls[r].truncate(p);
                        }
                    }
                    1 => ls[r].extend_from_slice(b",7"),
                    2 => {
                        ls.remove(r);
                    }
                    _ => {
                        let l = ls[r].clone();
                        ls.insert(r, l);
                    }
                }
                b = join(&ls);
            }
            7 => {
                let mut v = b"\xEF\xBB\xBF".to_vec();
                v.extend_from_slice(&b);
                b = v;
            }
            8 => {
                b = b
                    .iter()
                    .flat_map(|&c| {
                        if c == b'\n' {
                            vec![b'\r', b'\n']
                        } else {
                            vec![c]
                        }
                    })
                    .collect();
            }
            9 => {
                let i = rng.random_range(0..=b.len());
                b.insert(i, b'"');
            }
            10 => {
                // The header renamed to repeat a name.
                let mut ls = lines(&b);
                let mut fields: Vec<Vec<u8>> =
                    ls[0].split(|&c| c == b',').map(<[u8]>::to_vec).collect();
                let n = fields.len();
                fields[rng.random_range(0..n)] = fields[rng.random_range(0..n)].clone();
                ls[0] = fields.join(&b',');
                b = join(&ls);
            }
            _ => {
                let i = rng.random_range(0..=b.len());
                let junk: Vec<u8> = (0..rng.random_range(1..8)).map(|_| rng.random()).collect();
                b.splice(i..i, junk);
            }
        }
    }
    b
}

fn check(result: Result<tendon_ik::dataset::Table, DatasetError>, case: usize, name: &str) {
    match result {
        Ok(t) => {
            assert!(t.n_rows() > 0, "case {case}: an empty table was accepted");
            assert_eq!(t.data.n_cols(), t.columns.len(), "case {case}");
            assert!(
                t.data.rows().flatten().all(|v| v.is_finite()),
                "case {case}: a non-finite value was accepted"
            );
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains(name),
                "case {case}: the file is not named: {msg}"
            );
            let placed = match &e {
                DatasetError::BadValue { row, .. } => *row >= 2,
                DatasetError::RaggedRow { row, .. } => *row >= 2,
                DatasetError::BlankRow { row, .. } => *row >= 1,
                DatasetError::DuplicateColumn { .. }
                | DatasetError::EmptyFile { .. }
                | DatasetError::MissingColumn { .. }
                | DatasetError::HeaderNotUtf8 { .. }
                | DatasetError::Empty { .. } => true,
                DatasetError::Csv { .. } | DatasetError::Io { .. } => true,
                _ => false,
            };
            assert!(placed, "case {case}: the error says not where: {msg}");
        }
    }
}

#[test]
fn mutated_csvs_never_panic_and_never_yield_non_finite_values() {
    let base = valid_csv();
    assert!(read_csv_from(&base[..], "base.csv").is_ok());
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let mut outcomes = [0usize; 2];
    for case in 0..CASES {
        let bytes = mutate(&mut rng, &base);
        let r = read_csv_from(&bytes[..], "fuzz.csv");
        outcomes[usize::from(r.is_ok())] += 1;
        check(r, case, "fuzz.csv");
        check(
            read_csv_columns_from_bytes(&bytes, &["x_mm", "right"]),
            case,
            "fuzz.csv",
        );
    }
    // Both branches are exercised: the mutations are neither all fatal nor all benign.
    assert!(
        outcomes[0] > CASES / 10 && outcomes[1] > CASES / 20,
        "{outcomes:?}"
    );
}

fn read_csv_columns_from_bytes(
    bytes: &[u8],
    names: &[&str],
) -> Result<tendon_ik::dataset::Table, DatasetError> {
    tendon_ik::dataset::io::read_csv_columns_from(bytes, "fuzz.csv", names)
}

#[test]
fn mutated_files_on_disk_read_the_same_as_from_memory() {
    let base = valid_csv();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("f.csv");
    let mut rng = ChaCha8Rng::seed_from_u64(61);
    for case in 0..200 {
        let bytes = mutate(&mut rng, &base);
        std::fs::write(&p, &bytes).unwrap();
        let name = p.display().to_string();
        let a = read_csv(&p);
        let b = read_csv_from(&bytes[..], &name);
        assert_eq!(a.is_ok(), b.is_ok(), "case {case}");
        if let (Ok(a), Ok(b)) = (&a, &b) {
            assert_eq!(a, b, "case {case}");
        }
        check(a, case, &name);
        check(read_csv_columns(&p, &["t_s", "left"]), case, &name);
    }
}
