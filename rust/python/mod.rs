//! Python bindings (`plastr._core`), behind the `python` cargo feature: conversions,
//! error mapping and GIL handling only. All computation lives in the core modules.

mod calibration;
mod convert;
mod errors;
mod plan;
mod robot;
mod scenario;
mod sensing;
mod sim;
mod world;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<sim::PyElevationMap>()?;
    m.add_class::<sim::PyTrowel>()?;
    m.add_class::<sim::PyScene>()?;
    m.add_class::<sim::PyModel>()?;
    m.add_class::<sim::PySimulator>()?;
    m.add_class::<sim::PySweepResult>()?;
    m.add_class::<sim::PyMetrics>()?;
    m.add_class::<sim::PyLedger>()?;
    m.add_class::<plan::PySweep>()?;
    m.add_class::<plan::PyRandom>()?;
    m.add_class::<plan::PyHighToLow>()?;
    m.add_class::<plan::PyStrips>()?;
    m.add_class::<plan::PySampling>()?;
    m.add_class::<plan::PyPi2>()?;
    m.add_class::<plan::PyElites>()?;
    m.add_class::<plan::PyPlannerName>()?;
    m.add_function(wrap_pyfunction!(plan::by_name, m)?)?;
    m.add("PLANNER_NAMES", crate::plan::names())?;
    m.add_function(wrap_pyfunction!(calibration::table_i, m)?)?;
    m.add("TABLE_I_WITHIN", crate::calibration::WITHIN)?;
    m.add_class::<plan::PyPlanReport>()?;
    m.add_class::<robot::PyRobot>()?;
    m.add_class::<sensing::PyCameraModel>()?;
    m.add_class::<world::PyWorld>()?;
    m.add_class::<world::PyFusion>()?;
    m.add_function(wrap_pyfunction!(sensing::depth_to_points, m)?)?;
    m.add_function(wrap_pyfunction!(sensing::depth_to_elevation, m)?)?;
    m.add_function(wrap_pyfunction!(sensing::render_depth, m)?)?;
    m.add_function(wrap_pyfunction!(sensing::points_to_elevation, m)?)?;
    m.add_function(wrap_pyfunction!(robot::rotation_vector, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::generate_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::builtin_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::family_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::paper_family, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::suite_seed, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("BUILTIN_COUNT", crate::scenario::BUILTIN_COUNT)?;
    let [paper, margin] = crate::scenario::Suite::ALL.map(|s| s.name());
    m.add("SUITES", (paper, margin))?;
    m.add("PLASTR_PRESETS", crate::plan::PRESETS.map(|(name, _, _)| name).to_vec())?;
    m.add("ELITE_MECHANISMS", crate::plan::Mechanisms::NAMES.to_vec())?;
    m.add("COMPLETED_TOLERANCE", crate::COMPLETED_TOLERANCE)?;
    m.add("MAX_SWEEP_LENGTH", crate::MAX_SWEEP_LENGTH)?;
    m.add("DEFAULT_NU", crate::DEFAULT_NU)?;
    Ok(())
}
