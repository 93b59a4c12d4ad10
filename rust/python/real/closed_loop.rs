//! The closed loop's settings of [`crate::real::closed_loop`], the base of `plastr.Loop`.

use pyo3::prelude::*;

use crate::python::fields::field_methods;
use crate::real::closed_loop::LoopSettings;

/// How the closed loop uses its measurements (``plastr.Loop`` adds the parts' names);
/// each field's attribute says what it does (``rust/real/closed_loop.rs`` declares them).
#[pyclass(name = "Loop", module = "plastr", frozen, subclass)]
#[derive(Clone)]
pub struct PyLoop {
    pub inner: LoopSettings,
}

field_methods!(PyLoop(LoopSettings) as "Loop" {});
