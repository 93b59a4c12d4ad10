//! The closed loop's settings of [`crate::real::closed_loop`], the base of `plastr.Loop`.

use numpy::PyArray1;
use pyo3::prelude::*;

use crate::python::convert;
use crate::python::fields::field_methods;
use crate::python::sim::{self, PyElevationMap, PySimulator, PySweepResult};
use crate::real::closed_loop::{self, LoopSettings};

/// How the closed loop uses its measurements (``plastr.Loop`` adds the parts' names);
/// each field's attribute says what it does (``rust/real/closed_loop.rs`` declares them).
#[pyclass(name = "Loop", module = "plastr", frozen, subclass)]
#[derive(Clone)]
pub struct PyLoop {
    pub inner: LoopSettings,
}

field_methods!(PyLoop(LoopSettings) as "Loop" {});

/// The trowel buffer's bins (m³) after the sweep ``sim`` has just predicted (``result``,
/// on the map ``planned``, from a buffer that held ``held`` m³ in all), as the
/// measurements ``before`` and ``after`` it say: what the wall lost around the sweep
/// came onto the blade; the fill the model predicted that did not arrive, and what it
/// says was spilled, left it (``rust/real/closed_loop.rs``, ``measured_buffer``).
#[pyfunction]
pub fn measured_buffer<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = sim::simulator)] sim: PyRef<'py, PySimulator>,
    #[pyo3(from_py_with = sim::sweep_result)] result: PyRef<'py, PySweepResult>,
    #[pyo3(from_py_with = sim::elevation_map)] planned: PyRef<'py, PyElevationMap>,
    #[pyo3(from_py_with = sim::elevation_map)] before: PyRef<'py, PyElevationMap>,
    #[pyo3(from_py_with = sim::elevation_map)] after: PyRef<'py, PyElevationMap>,
    held: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let held = convert::real(held, "held")?;
    let bins = closed_loop::measured_buffer(
        sim.core(),
        &result.core(),
        &planned.inner,
        &before.inner,
        &after.inner,
        held,
    )?;
    Ok(PyArray1::from_vec(py, bins))
}
