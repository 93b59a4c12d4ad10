//! Python bindings (`plastr._core`), behind the `python` cargo feature: conversions,
//! error mapping and GIL handling only. All computation lives in the core modules.

mod convert;
mod errors;
pub(crate) mod fields;
mod plan;
mod real;
mod robot;
mod scenario;
pub(crate) mod sensing;
mod sim;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<sim::PyElevationMap>()?;
    fields::add_class::<sim::PyTrowel>(m)?;
    m.add_class::<sim::PyScene>()?;
    fields::add_class::<sim::PyModel>(m)?;
    fields::add_class::<real::closed_loop::PyLoop>(m)?;
    m.add_function(wrap_pyfunction!(field_tables, m)?)?;
    m.add_function(wrap_pyfunction!(sim::loss_allowance, m)?)?;
    m.add_class::<sim::PySimulator>()?;
    m.add_class::<sim::PySweepResult>()?;
    m.add_class::<sim::PyMetrics>()?;
    m.add_class::<sim::PyLedger>()?;
    m.add_class::<plan::PySweep>()?;
    m.add_class::<plan::PyRandom>()?;
    m.add_class::<plan::PyHighToLow>()?;
    m.add_class::<plan::PyStrips>()?;
    m.add_class::<plan::PySampling>()?;
    plan::add_sampling(m)?;
    m.add_class::<plan::PyPlannerName>()?;
    m.add_function(wrap_pyfunction!(plan::by_name, m)?)?;
    m.add("PLANNER_NAMES", crate::plan::names())?;
    m.add_function(wrap_pyfunction!(real::calibration::table_i, m)?)?;
    m.add_function(wrap_pyfunction!(real::calibration::fit_data, m)?)?;
    m.add_function(wrap_pyfunction!(real::closed_loop::measured_buffer, m)?)?;
    m.add("TABLE_I_WITHIN", crate::real::calibration::WITHIN)?;
    m.add("WORLD_SURFACES", crate::real::world::SURFACES.to_vec())?;
    m.add("WORLD_PRESETS", crate::real::world::PRESETS.to_vec())?;
    m.add_class::<plan::PyPlanReport>()?;
    m.add_class::<robot::PyRobot>()?;
    m.add_class::<robot::PyCollisionBodies>()?;
    m.add_class::<robot::PyHeightField>()?;
    m.add_class::<sensing::PyCameraModel>()?;
    m.add_class::<sensing::camera_error::PyCameraPlane>()?;
    m.add_class::<sensing::camera_error::PyCameraError>()?;
    real::world::add_world(m)?;
    m.add_class::<real::world::PyFusion>()?;
    m.add_function(wrap_pyfunction!(sensing::depth_to_points, m)?)?;
    m.add_function(wrap_pyfunction!(sensing::depth_to_elevation, m)?)?;
    m.add_function(wrap_pyfunction!(sensing::render_depth, m)?)?;
    m.add_function(wrap_pyfunction!(sensing::points_to_elevation, m)?)?;
    m.add_function(wrap_pyfunction!(sensing::merge_scans, m)?)?;
    m.add_function(wrap_pyfunction!(robot::rotation_vector, m)?)?;
    m.add_function(wrap_pyfunction!(robot::contact_pose, m)?)?;
    m.add_function(wrap_pyfunction!(robot::rotation_matrix, m)?)?;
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
    m.add("TOP_UP_SPREAD", crate::sim::TOP_UP_SPREAD)?;
    m.add("LOSS_ALLOWANCE", crate::sim::LOSS_ALLOWANCE)?;
    m.add("MIN_RECOVERY", crate::sim::MIN_RECOVERY)?;
    m.add("MAX_SWEEP_LENGTH", crate::MAX_SWEEP_LENGTH)?;
    m.add("DEFAULT_NU", crate::DEFAULT_NU)?;
    m.add("FAMILY_AREA", crate::scenario::FAMILY_AREA)?;
    Ok(())
}

/// `field_tables()`: every field table of the core by its Python name, each a list of
/// `{name, kind, default, min, max, error_name, doc, search}` (the tests check the
/// classes and the stub against them).
#[pyfunction]
fn field_tables(py: Python<'_>) -> PyResult<Bound<'_, pyo3::types::PyDict>> {
    let d = pyo3::types::PyDict::new(py);
    d.set_item("Trowel", fields::table::<crate::Trowel>(py)?)?;
    d.set_item("Model", fields::table::<crate::Model>(py)?)?;
    d.set_item("CameraErrors", fields::table::<crate::real::world::CameraErrors>(py)?)?;
    d.set_item("ScenarioSpec", fields::table::<crate::scenario::ScenarioSpec>(py)?)?;
    d.set_item("Family", fields::table::<crate::scenario::Family>(py)?)?;
    d.set_item("Loop", fields::table::<crate::real::closed_loop::LoopSettings>(py)?)?;
    d.set_item("Pi2", fields::table::<crate::plan::Pi2Config>(py)?)?;
    d.set_item("Elites", fields::table::<crate::plan::ElitesConfig>(py)?)?;
    Ok(d)
}
