//! The C ABI of tendon-ik, for control loops in C and C++ (ROS 2 nodes,
//! vendor SDKs): load a model file written by `tendon-ik train` (or by the
//! Python package), then predict from it at the loop's rate.
//!
//! - Opaque handles: a [`TikModel`] is immutable once loaded, so any number of
//!   threads may predict from one handle at once; a [`TikError`] owns its message.
//! - Every function returns a [`TikStatus`] (0 is success) and catches a Rust
//!   panic before it reaches C, returning [`TikStatus::Panic`].
//! - Null pointers and sizes that do not match the model are errors, never
//!   undefined behaviour. On any error the output buffer is filled with NaN,
//!   so a loop that ignores the status cannot drive a robot with stale values.
//! - [`tik_model_predict`], [`tik_model_variance`] and [`tik_model_novelty`]
//!   allocate nothing on success (the library's single-query path).
//!
//! The header `include/tendon_ik.h` is generated from this file by cbindgen;
//! the `header` test fails when the checked-in copy is stale.

use std::ffi::{CStr, CString, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use tendon_ik::learn::model::{IkModel, MAX_IO, ModelError};
use tendon_ik::learn::{Novelty, Regressor};

/// Bumped whenever a signature or a status value changes incompatibly.
pub const TIK_ABI_VERSION: u32 = 1;

/// What a call did. 0 is success; every other value is an error.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TikStatus {
    /// Success.
    Ok = 0,
    /// A required pointer argument was null.
    NullPointer = 1,
    /// The model file could not be read or is not a valid model (see the error message).
    Load = 2,
    /// `n_in` or `n_out` is not the model's input or output width.
    Size = 3,
    /// The query holds a non-finite value or lies impossibly far from the training inputs.
    BadInput = 4,
    /// The prediction is not a finite number.
    BadOutput = 5,
    /// The model has no predictive variance (only GMR has one today).
    NoVariance = 6,
    /// A bug inside tendon-ik: a Rust panic, caught at the boundary.
    Panic = 7,
}

/// What [`tik_model_novelty`] measured.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TikNoveltyKind {
    /// The model has no notion of its training data.
    None = 0,
    /// GMR: log density of the query under the input marginal (higher is more familiar).
    InputLogDensity = 1,
    /// KNN and ELM: distance to the nearest training input, in the model's scaled units.
    NearestInputDistance = 2,
}

/// A loaded model (opaque). Free it with [`tik_model_free`].
pub struct TikModel {
    model: IkModel,
    /// The names of a query's values (the inputs, then the history's) and
    /// of the outputs, NUL-terminated, for [`tik_model_input_name`] and
    /// [`tik_model_output_name`].
    input_names: Vec<CString>,
    output_names: Vec<CString>,
}

impl TikModel {
    fn new(model: IkModel) -> Self {
        let c = |names: &[String]| -> Vec<CString> {
            names
                .iter()
                .map(|n| CString::new(n.replace('\0', " ")).unwrap_or_default())
                .collect()
        };
        let query = [model.input_columns().to_vec(), model.history_columns()].concat();
        Self {
            input_names: c(&query),
            output_names: c(model.output_columns()),
            model,
        }
    }
}

/// An error message (opaque). Read it with [`tik_error_message`], free it
/// with [`tik_error_free`].
pub struct TikError {
    message: CString,
}

/// Runs `f`, turning a panic into [`TikStatus::Panic`].
fn guard(f: impl FnOnce() -> TikStatus) -> TikStatus {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(TikStatus::Panic)
}

/// Stores `message` in `*err` when `err` is not null.
///
/// # Safety
/// `err` is null or points to writable storage for a pointer.
unsafe fn set_error(err: *mut *mut TikError, message: String) {
    if err.is_null() {
        return;
    }
    // An interior NUL would cut the message; none of the library's has one.
    let message = CString::new(message.replace('\0', " ")).unwrap_or_default();
    // SAFETY: checked non-null; the caller passes writable storage.
    unsafe { *err = Box::into_raw(Box::new(TikError { message })) };
}

fn status_of(e: &ModelError) -> TikStatus {
    match e {
        ModelError::NonFiniteOutput { .. } => TikStatus::BadOutput,
        ModelError::WidthMismatch { .. } => TikStatus::Size,
        _ => TikStatus::BadInput,
    }
}

/// The query and output slices after the null and size checks.
///
/// # Safety
/// Non-null pointers point to `n_in` readable and `n_out` writable doubles.
unsafe fn io<'a>(
    model: *const TikModel,
    input: *const f64,
    n_in: usize,
    output: *mut f64,
    n_out: usize,
) -> Result<(&'a IkModel, &'a [f64], &'a mut [f64]), TikStatus> {
    if model.is_null() || input.is_null() || output.is_null() {
        return Err(TikStatus::NullPointer);
    }
    // SAFETY: checked non-null; the caller passes a handle from tik_model_load
    // and buffers of the sizes given.
    let (model, output) = unsafe {
        (
            &(*model).model,
            std::slice::from_raw_parts_mut(output, n_out),
        )
    };
    if n_out != model.n_outputs() || n_in != model.n_inputs() {
        output.fill(f64::NAN);
        return Err(TikStatus::Size);
    }
    // SAFETY: as above, `n_in` doubles readable.
    let input = unsafe { std::slice::from_raw_parts(input, n_in) };
    Ok((model, input, output))
}

/// Loads the model file at `path` (a NUL-terminated path) into `*model`.
///
/// On success `*model` is a handle to free with [`tik_model_free`] and `*err`
/// (when `err` is not null) is set to null; on failure `*model` is null and
/// `*err` holds the reason, naming the file and the field at fault.
///
/// # Safety
/// `path` is null or a NUL-terminated string; `model` and `err` are null or
/// point to writable storage for a pointer.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tik_model_load(
    path: *const c_char,
    model: *mut *mut TikModel,
    err: *mut *mut TikError,
) -> TikStatus {
    guard(|| {
        if !err.is_null() {
            // SAFETY: checked non-null.
            unsafe { *err = std::ptr::null_mut() };
        }
        if model.is_null() {
            // SAFETY: `err` is null or writable.
            unsafe { set_error(err, "tik_model_load: `model` is a null pointer".into()) };
            return TikStatus::NullPointer;
        }
        // SAFETY: checked non-null.
        unsafe { *model = std::ptr::null_mut() };
        if path.is_null() {
            // SAFETY: `err` is null or writable.
            unsafe { set_error(err, "tik_model_load: `path` is a null pointer".into()) };
            return TikStatus::NullPointer;
        }
        // SAFETY: checked non-null; the caller passes a NUL-terminated string.
        let bytes = unsafe { CStr::from_ptr(path) }.to_bytes();
        #[cfg(unix)]
        let path = Path::new(<std::ffi::OsStr as std::os::unix::ffi::OsStrExt>::from_bytes(bytes));
        #[cfg(not(unix))]
        let owned = String::from_utf8_lossy(bytes).into_owned();
        #[cfg(not(unix))]
        let path = Path::new(&owned);
        match IkModel::load(path) {
            Ok(m) => {
                // SAFETY: checked non-null.
                unsafe { *model = Box::into_raw(Box::new(TikModel::new(m))) };
                TikStatus::Ok
            }
            Err(e) => {
                // SAFETY: `err` is null or writable.
                unsafe { set_error(err, tendon_ik::message::chain(&e)) };
                TikStatus::Load
            }
        }
    })
}

/// Predicts the `n_out` outputs (raw units, clamped to the training range)
/// for the `n_in` inputs of one query. Allocates nothing; safe to call from
/// many threads on one handle.
///
/// # Safety
/// `model` is null or a live handle; `input` is null or holds `n_in`
/// doubles; `output` is null or has room for `n_out` doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tik_model_predict(
    model: *const TikModel,
    input: *const f64,
    n_in: usize,
    output: *mut f64,
    n_out: usize,
) -> TikStatus {
    guard(|| {
        // SAFETY: forwarded from the caller's contract.
        let (model, input, output) = match unsafe { io(model, input, n_in, output, n_out) } {
            Ok(v) => v,
            Err(s) => return s,
        };
        match model.predict_clamped(input, output) {
            Ok(_) => TikStatus::Ok,
            Err(e) => {
                output.fill(f64::NAN);
                status_of(&e)
            }
        }
    })
}

/// The per-output predictive variance (raw units squared) of one query, for
/// a model that has one; [`TikStatus::NoVariance`] otherwise. Allocates nothing.
///
/// # Safety
/// As [`tik_model_predict`], with `variance` in place of `output`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tik_model_variance(
    model: *const TikModel,
    input: *const f64,
    n_in: usize,
    variance: *mut f64,
    n_out: usize,
) -> TikStatus {
    guard(|| {
        // SAFETY: forwarded from the caller's contract.
        let (model, input, variance) = match unsafe { io(model, input, n_in, variance, n_out) } {
            Ok(v) => v,
            Err(s) => return s,
        };
        match model.predict_std(input, variance) {
            Ok(true) => {
                variance.iter_mut().for_each(|s| *s *= *s);
                TikStatus::Ok
            }
            Ok(false) => {
                variance.fill(f64::NAN);
                TikStatus::NoVariance
            }
            Err(e) => {
                variance.fill(f64::NAN);
                status_of(&e)
            }
        }
    })
}

/// How far one query lies from the training data: `*novelty` and, when
/// `kind` is not null, what it measures. Allocates nothing.
///
/// # Safety
/// `model` is null or a live handle; `input` is null or holds `n_in`
/// doubles; `novelty` is null or writable; `kind` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tik_model_novelty(
    model: *const TikModel,
    input: *const f64,
    n_in: usize,
    novelty: *mut f64,
    kind: *mut TikNoveltyKind,
) -> TikStatus {
    guard(|| {
        if novelty.is_null() {
            return TikStatus::NullPointer;
        }
        // SAFETY: checked non-null.
        unsafe { *novelty = f64::NAN };
        if model.is_null() || input.is_null() {
            return TikStatus::NullPointer;
        }
        // SAFETY: checked non-null; a live handle.
        let m = unsafe { &(*model).model };
        if n_in != m.n_inputs() {
            return TikStatus::Size;
        }
        // SAFETY: `n_in` readable doubles.
        let input = unsafe { std::slice::from_raw_parts(input, n_in) };
        // The prediction's own checks refuse a bad query; its outputs go
        // to the stack and are dropped.
        let mut out = [0.0; MAX_IO];
        let info = match m.predict(input, &mut out[..m.n_outputs()]) {
            Ok(info) => info,
            Err(e) => return status_of(&e),
        };
        let (k, v) = match info.novelty {
            Novelty::InputLogDensity(v) => (TikNoveltyKind::InputLogDensity, v),
            Novelty::NearestInputDistance(v) => (TikNoveltyKind::NearestInputDistance, v),
            Novelty::NotApplicable => (TikNoveltyKind::None, f64::NAN),
        };
        // SAFETY: checked non-null above; `kind` is null or writable.
        unsafe {
            *novelty = v;
            if !kind.is_null() {
                *kind = k;
            }
        }
        TikStatus::Ok
    })
}

/// The model's input width (0 for a null handle).
///
/// # Safety
/// `model` is null or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tik_model_n_inputs(model: *const TikModel) -> usize {
    // SAFETY: null or a live handle.
    unsafe { model.as_ref() }.map_or(0, |m| m.model.n_inputs())
}

/// The model's output width (0 for a null handle).
///
/// # Safety
/// `model` is null or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tik_model_n_outputs(model: *const TikModel) -> usize {
    // SAFETY: null or a live handle.
    unsafe { model.as_ref() }.map_or(0, |m| m.model.n_outputs())
}

/// The name of query value `i` (`0 <= i < tik_model_n_inputs`): the model's
/// input columns, then its history inputs (`prev_right`, `dir_x_mm`, ...) in
/// the order a query gives them. NUL-terminated, valid while the handle
/// lives; null for a null handle or an `i` out of range.
///
/// # Safety
/// `model` is null or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tik_model_input_name(model: *const TikModel, i: usize) -> *const c_char {
    // SAFETY: null or a live handle.
    unsafe { model.as_ref() }
        .and_then(|m| m.input_names.get(i))
        .map_or(std::ptr::null(), |n| n.as_ptr())
}

/// The name of output `j` (`0 <= j < tik_model_n_outputs`), as
/// [`tik_model_input_name`].
///
/// # Safety
/// `model` is null or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tik_model_output_name(model: *const TikModel, j: usize) -> *const c_char {
    // SAFETY: null or a live handle.
    unsafe { model.as_ref() }
        .and_then(|m| m.output_names.get(j))
        .map_or(std::ptr::null(), |n| n.as_ptr())
}

/// How many control steps back a history-aware model's history inputs
/// reach (`train --history ...,lag=N`); 0 for a static model (and a null
/// handle). A loop keeps its last `lag` commands and targets to fill them.
///
/// # Safety
/// `model` is null or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tik_model_history_lag(model: *const TikModel) -> usize {
    // SAFETY: null or a live handle.
    unsafe { model.as_ref() }.map_or(0, |m| {
        let h = m.model.history();
        if h.is_none() { 0 } else { h.lag }
    })
}

/// Frees a handle from [`tik_model_load`]; null is ignored.
///
/// # Safety
/// `model` is null or a live handle no other thread is using; it is invalid after.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tik_model_free(model: *mut TikModel) {
    if !model.is_null() {
        // SAFETY: a handle from Box::into_raw, freed once.
        let _ = catch_unwind(AssertUnwindSafe(|| drop(unsafe { Box::from_raw(model) })));
    }
}

/// The error's message, NUL-terminated, valid until [`tik_error_free`];
/// null for a null error.
///
/// # Safety
/// `err` is null or a live error.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tik_error_message(err: *const TikError) -> *const c_char {
    // SAFETY: null or a live error.
    unsafe { err.as_ref() }.map_or(std::ptr::null(), |e| e.message.as_ptr())
}

/// Frees an error; null is ignored.
///
/// # Safety
/// `err` is null or a live error; it is invalid after.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tik_error_free(err: *mut TikError) {
    if !err.is_null() {
        // SAFETY: an error from Box::into_raw, freed once.
        let _ = catch_unwind(AssertUnwindSafe(|| drop(unsafe { Box::from_raw(err) })));
    }
}

/// The tendon-ik version, e.g. "0.1.0" (static, never freed).
#[unsafe(no_mangle)]
pub extern "C" fn tik_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}

#[cfg(test)]
mod tests;
