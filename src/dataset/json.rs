//! Every JSON file and `--json` output tendon-ik writes, with the numbers of
//! its CSVs: a `serde_json` formatter whose floats are written by
//! [`format_number`], so a model file, a report and a CSV spell a value alike,
//! none holds a negative zero, and each reads back as the same `f64`.
//!
//! The formatter sits under the serializer rather than rewriting a
//! `serde_json::Value` afterwards: a model file is written straight from its
//! structs, never as a `Value` many times its size.

use std::io;

use serde::Serialize;
use serde_json::ser::{CompactFormatter, Formatter, PrettyFormatter};

use super::io::format_number;

/// The text of a float in JSON: [`format_number`]'s, with `.0` added where
/// it would read as an integer (`200.0`, `0.0`), so a reader that tells
/// integers from floats (`serde_json::Value`, Python's `json`) still sees a
/// float. Non-finite values never reach it: `serde_json` writes them as
/// `null`.
///
/// ```
/// use tendon_ik::dataset::json::json_number;
/// assert_eq!(json_number(-0.0), "0.0");
/// assert_eq!(json_number(200.0), "200.0");
/// assert_eq!(json_number(0.1 + 0.2), "0.30000000000000004");
/// assert_eq!(json_number(-7.105427357601002e-15), "-7.105427357601002e-15");
/// assert_eq!(json_number(1e21), "1e21");
/// ```
pub fn json_number(v: f64) -> String {
    let mut text = format_number(v);
    if !text.contains(['.', 'e', 'E']) {
        text.push_str(".0");
    }
    text
}

/// A `serde_json` formatter writing floats by [`json_number`] and everything
/// else as `F` does.
pub struct NumberFormatter<F>(F);

impl NumberFormatter<PrettyFormatter<'static>> {
    /// Two-space indentation, as `serde_json::to_vec_pretty`.
    pub fn pretty() -> Self {
        Self(PrettyFormatter::new())
    }
}

impl NumberFormatter<CompactFormatter> {
    /// No whitespace, as `serde_json::to_vec`.
    pub fn compact() -> Self {
        Self(CompactFormatter)
    }
}

impl<F: Formatter> Formatter for NumberFormatter<F> {
    fn write_f64<W: ?Sized + io::Write>(&mut self, w: &mut W, value: f64) -> io::Result<()> {
        w.write_all(json_number(value).as_bytes())
    }

    fn write_f32<W: ?Sized + io::Write>(&mut self, w: &mut W, value: f32) -> io::Result<()> {
        // Through the shortest f32 text, so 0.1f32 stays 0.1.
        let v: f64 = value.to_string().parse().unwrap_or(f64::from(value));
        self.write_f64(w, v)
    }

    fn begin_array<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.0.begin_array(w)
    }

    fn end_array<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.0.end_array(w)
    }

    fn begin_array_value<W: ?Sized + io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> io::Result<()> {
        self.0.begin_array_value(w, first)
    }

    fn end_array_value<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.0.end_array_value(w)
    }

    fn begin_object<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.0.begin_object(w)
    }

    fn end_object<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.0.end_object(w)
    }

    fn begin_object_key<W: ?Sized + io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> io::Result<()> {
        self.0.begin_object_key(w, first)
    }

    fn end_object_key<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.0.end_object_key(w)
    }

    fn begin_object_value<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.0.begin_object_value(w)
    }

    fn end_object_value<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.0.end_object_value(w)
    }
}

/// Pretty JSON (two-space indentation) with tendon-ik's numbers.
pub fn to_vec_pretty<T: ?Sized + Serialize>(value: &T) -> serde_json::Result<Vec<u8>> {
    let mut out = Vec::with_capacity(128);
    to_writer_pretty(&mut out, value)?;
    Ok(out)
}

/// [`to_vec_pretty`] as a `String`.
pub fn to_string_pretty<T: ?Sized + Serialize>(value: &T) -> serde_json::Result<String> {
    Ok(String::from_utf8(to_vec_pretty(value)?).expect("serde_json writes UTF-8"))
}

/// Compact JSON (one line) with tendon-ik's numbers.
pub fn to_string<T: ?Sized + Serialize>(value: &T) -> serde_json::Result<String> {
    let mut out = Vec::with_capacity(128);
    value.serialize(&mut serde_json::Serializer::with_formatter(
        &mut out,
        NumberFormatter::compact(),
    ))?;
    Ok(String::from_utf8(out).expect("serde_json writes UTF-8"))
}

/// Pretty JSON with tendon-ik's numbers into `w`.
pub fn to_writer_pretty<W: io::Write, T: ?Sized + Serialize>(
    w: W,
    value: &T,
) -> serde_json::Result<()> {
    value.serialize(&mut serde_json::Serializer::with_formatter(
        w,
        NumberFormatter::pretty(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_follow_the_csv_policy_and_stay_floats() {
        let v = serde_json::json!({
            "neg_zero": -0.0, "residue": -7.105427357601002e-15, "whole": 200.0,
            "tiny": 1.5e-7, "int": -2, "list": [-0.0, 0.1, f64::NAN]
        });
        assert_eq!(
            to_string(&v).unwrap(),
            r#"{"int":-2,"list":[0.0,0.1,null],"neg_zero":0.0,"residue":-7.105427357601002e-15,"tiny":0.00000015,"whole":200.0}"#
        );
        assert_eq!(to_string(&[0.1f32, -0.0f32]).unwrap(), "[0.1,0.0]");
        assert_eq!(
            to_string_pretty(&[1.0, -0.0]).unwrap(),
            "[\n  1.0,\n  0.0\n]"
        );
    }

    #[test]
    fn every_float_reads_back_as_the_same_bits() {
        let values = crate::dataset::arbitrary_finite_floats(20_000, 1);
        let text = to_string(&values).unwrap();
        let back: Vec<f64> = serde_json::from_str(&text).unwrap();
        for (a, b) in values.iter().zip(&back) {
            let a = if *a == 0.0 { 0.0 } else { *a };
            assert_eq!(a.to_bits(), b.to_bits(), "{a:e} read back as {b:e}");
        }
    }
}
