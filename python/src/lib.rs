//! `depthmine._native`: the Rust half of the `depthmine` Python package. Arrays cross the
//! boundary as little-endian bytes plus a shape (the Python half wraps them in NumPy arrays
//! without a copy of its own), so the module needs no NumPy headers. Every error becomes a
//! `depthmine.DepthmineError` carrying the Rust message; nothing here panics on bad input.

use pyo3::prelude::*;

mod arrays;
mod datasets;
mod qanet;
mod two_view;

pub use qanet::QaNetModel;

pyo3::create_exception!(
    _native,
    DepthmineError,
    pyo3::exceptions::PyException,
    "An error of depthmine (bad input file, invalid arguments); the message names the cause."
);

/// A `DepthmineError` with `e`'s message.
pub(crate) fn error(e: impl std::fmt::Display) -> PyErr {
    DepthmineError::new_err(e.to_string())
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("DepthmineError", m.py().get_type::<DepthmineError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(arrays::read_npy_f32, m)?)?;
    m.add_function(wrap_pyfunction!(arrays::decode_rgb, m)?)?;
    m.add_function(wrap_pyfunction!(arrays::whdr, m)?)?;
    m.add_function(wrap_pyfunction!(datasets::youtube3d_entries, m)?)?;
    m.add_function(wrap_pyfunction!(datasets::diw_samples, m)?)?;
    m.add_function(wrap_pyfunction!(two_view::two_view, m)?)?;
    m.add_function(wrap_pyfunction!(two_view::read_matches, m)?)?;
    m.add_class::<qanet::QaNetModel>()?;
    Ok(())
}
