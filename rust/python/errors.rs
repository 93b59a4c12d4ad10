//! Core errors become the exceptions of `plastr.errors` (defined in Python so that they
//! can derive from both `PlastrError` and `ValueError`/`TypeError`).

use pyo3::PyErr;

pyo3::import_exception!(plastr.errors, InvalidValueError);
pyo3::import_exception!(plastr.errors, InvalidTypeError);
pyo3::import_exception!(plastr.errors, SensingError);

impl From<crate::Error> for PyErr {
    /// Every core error is a bad value passed in by the caller; sensing's are
    /// SensingError (also a ValueError).
    fn from(e: crate::Error) -> Self {
        match e {
            crate::Error::Sensing(msg) => SensingError::new_err(msg),
            other => InvalidValueError::new_err(other.to_string()),
        }
    }
}

pub fn value_error(msg: impl Into<String>) -> PyErr {
    InvalidValueError::new_err(msg.into())
}

pub fn type_error(msg: impl Into<String>) -> PyErr {
    InvalidTypeError::new_err(msg.into())
}
