//! Python bindings (`plastr._core`), behind the `python` cargo feature: conversions,
//! error mapping and GIL handling only. All computation lives in the core modules.

mod classes;
mod convert;
mod errors;
mod planners;
mod robot;
mod sensing;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<classes::PyElevationMap>()?;
    m.add_class::<classes::PyTrowel>()?;
    m.add_class::<classes::PyScene>()?;
    m.add_class::<classes::PySimulator>()?;
    m.add_class::<classes::PySweepResult>()?;
    m.add_class::<classes::PyMetrics>()?;
    m.add_class::<classes::PyLedger>()?;
    m.add_class::<planners::PySweep>()?;
    m.add_class::<planners::PyPlastr>()?;
    m.add_class::<planners::PyPlanReport>()?;
    m.add_class::<robot::PyRobot>()?;
    m.add_class::<sensing::PyCameraModel>()?;
    m.add_class::<sensing::PyWorld>()?;
    m.add_function(wrap_pyfunction!(sensing::depth_to_points, m)?)?;
    m.add_function(wrap_pyfunction!(sensing::depth_to_elevation, m)?)?;
    m.add_function(wrap_pyfunction!(sensing::render_depth, m)?)?;
    m.add_function(wrap_pyfunction!(sensing::points_to_elevation, m)?)?;
    m.add_function(wrap_pyfunction!(planners::random_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(planners::high_to_low, m)?)?;
    m.add_function(wrap_pyfunction!(planners::strips, m)?)?;
    m.add_function(wrap_pyfunction!(classes::generate_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(classes::builtin_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(classes::family_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(classes::paper_family, m)?)?;
    m.add_function(wrap_pyfunction!(classes::suite_seed, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("BUILTIN_COUNT", crate::scenario::BUILTIN_COUNT)?;
    let [paper, margin] = crate::scenario::Suite::ALL.map(|s| s.name());
    m.add("SUITES", (paper, margin))?;
    m.add("COMPLETED_TOLERANCE", crate::COMPLETED_TOLERANCE)?;
    m.add("MAX_SWEEP_LENGTH", crate::MAX_SWEEP_LENGTH)?;
    m.add("DEFAULT_NU", crate::DEFAULT_NU)?;
    Ok(())
}
