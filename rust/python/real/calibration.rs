//! The one-step accuracy of [`crate::real::calibration`], for `plastr.calibration`.

use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::python::convert;
use crate::python::errors::type_error;
use crate::python::sim::{self, PyElevationMap, PyModel, PyScene};
use crate::real::calibration::{self, Errors, Pair};
use crate::Model;

type Sums = (u64, f64, f64, u64);

fn sums(e: Errors) -> Sums {
    (e.cells, e.sum, e.sum_sq, e.within)
}

/// Table I sums of ``pairs``, each a tuple ``(scene, before, start, goal, after,
/// buffer)`` (``buffer`` None: empty), under ``model`` (None: Algorithm 1): for the
/// swept cells and for the rest, each ``(cells, Σ error, Σ error², cells within ±2
/// mm)``, errors predicted − measured in metres; then the same over the swept cells
/// the model worked, measured − predicted, and ``(fills, failed)``: the swept cells it
/// filled from 2 mm or more below the plane and those of them measured to have risen
/// by less than half their deficit (what the model's spreads are fitted from).
#[pyfunction]
#[pyo3(signature = (pairs, model = None))]
pub fn table_i(
    py: Python<'_>,
    pairs: &Bound<'_, PyAny>,
    #[pyo3(from_py_with = sim::model)] model: Option<PyRef<'_, PyModel>>,
) -> PyResult<(Sums, Sums, Sums, (u64, u64))> {
    let model = model.map_or_else(Model::default, |m| m.inner);
    type Held<'py> = (
        PyRef<'py, PyScene>,
        PyRef<'py, PyElevationMap>,
        [f64; 2],
        [f64; 2],
        PyRef<'py, PyElevationMap>,
        Option<Vec<f64>>,
    );
    let mut held: Vec<Held<'_>> = vec![];
    for (i, item) in pairs.try_iter()?.enumerate() {
        let item = item?;
        let t = item.cast::<PyTuple>().ok().filter(|t| t.len() == 6).ok_or_else(|| {
            type_error(format!(
                "pairs[{i}] must be a tuple of 6, got {}",
                convert::type_name(&item)
            ))
        })?;
        held.push((
            sim::scene(&t.get_item(0)?)?,
            sim::elevation_map(&t.get_item(1)?)?,
            convert::start(&t.get_item(2)?)?,
            convert::goal(&t.get_item(3)?)?,
            sim::elevation_map(&t.get_item(4)?)?,
            convert::opt_buffer(&t.get_item(5)?)?,
        ));
    }
    let core: Vec<Pair<'_>> = held
        .iter()
        .map(|(scene, before, start, goal, after, buffer)| Pair {
            scene: &scene.inner,
            before: &before.inner,
            start: *start,
            goal: *goal,
            after: &after.inner,
            buffer: buffer.as_deref(),
        })
        .collect();
    let t = py.detach(|| calibration::table_i(&core, &model))?;
    Ok((sums(t.swept), sums(t.noise), sums(t.worked), (t.fills, t.failed)))
}
