//! `tendon_ik._native`: the extension module behind the Python package.
//!
//! Thin by design: every function here calls what the CLI calls
//! (`workflow::train_rows` for a fit, `IkModel` for files and predictions,
//! the robot's `step`, `dataset::collect`, `control::track`,
//! `experiment::reproduce`) and converts numpy arrays and errors. The
//! scikit-learn conventions (parameters, checks of array-likes, tags) live in
//! the Python package, `tendon_ik/`.

mod errors;
mod model;
mod robot;
mod workflows;

use pyo3::prelude::*;

/// The extension module.
#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_IO", tendon_ik::learn::model::MAX_IO)?;
    m.add("FORMAT_VERSION", tendon_ik::learn::model::FORMAT_VERSION)?;
    m.add_class::<model::Model>()?;
    m.add_class::<robot::VirtualRobot>()?;
    m.add_function(wrap_pyfunction!(workflows::collect, m)?)?;
    m.add_function(wrap_pyfunction!(workflows::track, m)?)?;
    m.add_function(wrap_pyfunction!(workflows::reproduce, m)?)?;
    m.add_function(wrap_pyfunction!(workflows::denoise, m)?)?;
    Ok(())
}
