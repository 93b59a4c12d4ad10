//! The built-in scenarios of [`crate::scenario`]: generated walls, the two suites and the
//! hand-applied family.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use super::convert;
use super::errors::value_error;
use super::fields;
use super::sim::PyElevationMap;
use crate::scenario::{self, ScenarioSpec};

type ScenarioParts = (PyElevationMap, (f64, f64, f64, f64));

fn parts(s: scenario::Scenario) -> ScenarioParts {
    let [a, b, c, d] = s.work_area;
    (PyElevationMap { inner: s.map }, (a, b, c, d))
}

/// A generated pre-applied-plaster map and its work area; ``spec`` are the fields of
/// ``ScenarioSpec`` (``rust/scenario.rs``), by position or name.
#[pyfunction]
#[pyo3(signature = (seed, *args, **spec))]
pub fn generate_scenario(
    seed: &Bound<'_, PyAny>,
    args: &Bound<'_, PyTuple>,
    spec: Option<&Bound<'_, PyDict>>,
) -> PyResult<ScenarioParts> {
    let seed = convert::index(seed, "seed")?;
    let spec = fields::with::<ScenarioSpec>("generate_scenario", ScenarioSpec::default(), args, spec)?;
    Ok(parts(scenario::generate(&spec, seed)?))
}

/// Built-in wall ``index`` (0 ≤ index < BUILTIN_COUNT) of the suite named ``suite``.
#[pyfunction]
pub fn builtin_scenario(index: &Bound<'_, PyAny>, suite: &Bound<'_, PyAny>) -> PyResult<ScenarioParts> {
    let i = convert::index(index, "index")?;
    let i = usize::try_from(i).unwrap_or(usize::MAX);
    Ok(parts(scenario::builtin(convert::suite(suite)?, i)?))
}

/// The generator seed of built-in wall ``index`` of ``suite``.
#[pyfunction]
pub fn suite_seed(index: &Bound<'_, PyAny>, suite: &Bound<'_, PyAny>) -> PyResult<u64> {
    let i = convert::index(index, "index")?;
    Ok(convert::suite(suite)?.seed(usize::try_from(i).unwrap_or(usize::MAX))?)
}

/// A hand-applied wall whose map is the work area: the paper suite's family with the
/// ranges named in ``family`` replaced (each a pair ``(lo, hi)``).
#[pyfunction]
#[pyo3(signature = (seed, work_width = scenario::PAPER_WIDTH, work_height = scenario::PAPER_HEIGHT, resolution = scenario::PAPER_RESOLUTION, **family))]
pub fn family_scenario(
    seed: &Bound<'_, PyAny>,
    #[pyo3(from_py_with = convert::work_width)] work_width: f64,
    #[pyo3(from_py_with = convert::work_height)] work_height: f64,
    #[pyo3(from_py_with = convert::resolution)] resolution: f64,
    family: Option<&Bound<'_, PyDict>>,
) -> PyResult<ScenarioParts> {
    let seed = convert::index(seed, "seed")?;
    let family = family_of(family)?;
    Ok(parts(scenario::generate_family(
        &family,
        work_width,
        work_height,
        resolution,
        seed,
    )?))
}

/// A plaster family: the paper's, with the ranges named in `overrides` replaced.
fn family_of(overrides: Option<&Bound<'_, PyDict>>) -> PyResult<crate::scenario::Family> {
    let mut family = crate::scenario::Family::default();
    let fields = crate::scenario::Family::FIELDS;
    for (key, value) in overrides.into_iter().flatten() {
        let name: String = key.extract()?;
        let Some(field) = fields.iter().find(|f| f.name == name) else {
            let known: Vec<&str> = fields.iter().map(|f| f.name).collect();
            return Err(value_error(format!(
                "unknown plaster family range '{name}'; the ranges are {}",
                known.join(", ")
            )));
        };
        fields::set(&mut family, field, &value)?;
    }
    family.validate()?;
    Ok(family)
}

/// The paper suite's family: every range by name, ``{name: (lo, hi)}``.
#[pyfunction]
pub fn paper_family(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    fields::as_dict(py, &scenario::Family::default())
}
