//! Every TOML file tendon-ik writes (a results folder's `robot.toml`, a
//! robot state saved by a `.toml` name), under the number policy of its JSON
//! and CSV files (docs/MODEL_FORMAT.md, "Numbers"): each float is the
//! shortest text that reads back as the same `f64`, never a negative zero,
//! and never NaN or an infinity. TOML could spell those (`nan`, `inf`), and
//! the `toml` crate would write them; a file of ours refuses them instead,
//! naming the field, since no quantity of a robot is meant to be one.
//!
//! The layout (field order, tables) is the `toml` crate's, from the structs
//! themselves; its floats are Rust's shortest round-trip digits already, in
//! positional notation (TOML's writer uses no exponent), so only the sign of
//! zero is changed in its text.

use serde::Serialize;

/// Why a value could not be written as TOML.
#[derive(Debug, thiserror::Error)]
pub enum TomlTextError {
    #[error("field `{field}` is {value}: expected a finite number")]
    NotFinite { field: String, value: f64 },
    #[error("cannot be written as TOML")]
    Serialize(#[source] toml::ser::Error),
}

/// `value` as TOML text under the number policy.
///
/// ```
/// use tendon_ik::dataset::toml_text::to_string;
/// #[derive(serde::Serialize)]
/// struct S { a: f64, b: [f64; 2] }
/// assert_eq!(to_string(&S { a: -0.0, b: [0.1 + 0.2, 2.0] }).unwrap(),
///            "a = 0.0\nb = [0.30000000000000004, 2.0]\n");
/// let e = to_string(&S { a: 1.0, b: [0.5, f64::NAN] }).unwrap_err();
/// assert_eq!(e.to_string(), "field `b[1]` is NaN: expected a finite number");
/// ```
pub fn to_string<T: Serialize + ?Sized>(value: &T) -> Result<String, TomlTextError> {
    let tree = toml::Value::try_from(value).map_err(TomlTextError::Serialize)?;
    check_finite(&tree, &mut String::new())?;
    let text = toml::to_string(value).map_err(TomlTextError::Serialize)?;
    Ok(without_negative_zero(&text))
}

fn check_finite(v: &toml::Value, field: &mut String) -> Result<(), TomlTextError> {
    let len = field.len();
    match v {
        toml::Value::Float(x) if !x.is_finite() => {
            return Err(TomlTextError::NotFinite {
                field: field.clone(),
                value: *x,
            });
        }
        toml::Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                field.push_str(&format!("[{i}]"));
                check_finite(item, field)?;
                field.truncate(len);
            }
        }
        toml::Value::Table(t) => {
            for (k, item) in t {
                if !field.is_empty() {
                    field.push('.');
                }
                field.push_str(k);
                check_finite(item, field)?;
                field.truncate(len);
            }
        }
        _ => {}
    }
    Ok(())
}

/// The text with each value `-0.0` (outside strings and comments) as `0.0`.
fn without_negative_zero(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let (mut i, mut start) = (0, 0);
    let mut quote: Option<u8> = None;
    while i < b.len() {
        let c = b[i];
        match quote {
            Some(q) => {
                if c == b'\\' && q == b'"' {
                    i += 1;
                } else if c == q {
                    quote = None;
                }
            }
            None if c == b'"' || c == b'\'' => quote = Some(c),
            None if c == b'#' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            None if b[i..].starts_with(b"-0.0") => {
                let before = i.checked_sub(1).map(|j| b[j]);
                let after = b.get(i + 4).copied();
                let opens = matches!(before, Some(b' ' | b'[' | b'\t' | b'='));
                let closes = matches!(after, None | Some(b',' | b']' | b'\n' | b' ' | b'}'));
                if opens && closes {
                    out.push_str(&text[start..i]);
                    start = i + 1;
                }
            }
            None => {}
        }
        i += 1;
    }
    out.push_str(&text[start..]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize, serde::Deserialize)]
    struct Inner {
        direction: [f64; 3],
    }

    #[derive(Serialize, serde::Deserialize)]
    struct Outer {
        name: String,
        tolerance: f64,
        values: Vec<f64>,
        gravity: Inner,
    }

    #[test]
    fn a_non_finite_number_is_refused_naming_its_field() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let v = Outer {
                name: "x".into(),
                tolerance: 1e-10,
                values: vec![],
                gravity: Inner {
                    direction: [0.0, bad, 1.0],
                },
            };
            let e = to_string(&v).unwrap_err();
            assert!(
                e.to_string()
                    .starts_with("field `gravity.direction[1]` is "),
                "{e}"
            );
        }
    }

    #[test]
    fn negative_zero_goes_and_every_float_reads_back_as_the_same_bits() {
        let mut values = crate::dataset::arbitrary_finite_floats(5_000, 2);
        values.insert(0, -0.0);
        let v = Outer {
            name: "a \"-0.0\" # -0.0".into(),
            tolerance: -0.0,
            values: values.clone(),
            gravity: Inner {
                direction: [-0.0, -1.0, -0.0],
            },
        };
        let text = to_string(&v).unwrap();
        assert!(text.contains("tolerance = 0.0\n"), "{text:.300}");
        assert!(text.contains("direction = [0.0, -1.0, 0.0]"), "{text:.300}");
        let back: Outer = toml::from_str(&text).unwrap();
        assert_eq!(back.name, v.name, "strings are left as they were");
        assert!(back.tolerance.is_sign_positive());
        for (a, b) in values.iter().zip(&back.values) {
            let a = if *a == 0.0 { 0.0 } else { *a };
            assert_eq!(a.to_bits(), b.to_bits(), "{a:e} read back as {b:e}");
        }
    }
}
