//! The one-step accuracy of [`crate::real::calibration`], for `plastr.calibration`.

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::python::convert;
use crate::python::errors::type_error;
use crate::python::sim::{self, PyElevationMap, PyModel, PyScene};
use crate::real::calibration::{self, Errors, Pair, Twice};
use crate::Model;

type Sums = (u64, f64, f64, u64);

fn sums(e: Errors) -> Sums {
    (e.cells, e.sum, e.sum_sq, e.within)
}

type Held<'py> = (
    PyRef<'py, PyScene>,
    PyRef<'py, PyElevationMap>,
    [f64; 2],
    [f64; 2],
    PyRef<'py, PyElevationMap>,
    Option<Vec<f64>>,
);

/// The pairs as the core takes them, each a tuple ``(scene, before, start, goal,
/// after, buffer)``.
fn held<'py>(pairs: &Bound<'py, PyAny>) -> PyResult<Vec<Held<'py>>> {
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
    Ok(held)
}

fn core<'a>(held: &'a [Held<'_>]) -> Vec<Pair<'a>> {
    held.iter()
        .map(|(scene, before, start, goal, after, buffer)| Pair {
            scene: &scene.inner,
            before: &before.inner,
            start: *start,
            goal: *goal,
            after: &after.inner,
            buffer: buffer.as_deref(),
        })
        .collect()
}

/// Table I sums of ``pairs``, each a tuple ``(scene, before, start, goal, after,
/// buffer)`` (``buffer`` None: empty; a pair that carries on from the one before, on
/// the same scene from its after map, starts from the model's own buffer instead),
/// under ``model`` (None: Algorithm 1): for the swept cells and for the rest, each
/// ``(cells, Σ error, Σ error², cells within ±2 mm)``, errors predicted − measured in
/// metres; then the same over the swept cells the model worked, measured − predicted.
#[pyfunction]
#[pyo3(signature = (pairs, model = None))]
pub fn table_i(
    py: Python<'_>,
    pairs: &Bound<'_, PyAny>,
    #[pyo3(from_py_with = sim::model)] model: Option<PyRef<'_, PyModel>>,
) -> PyResult<(Sums, Sums, Sums)> {
    let model = model.map_or_else(Model::default, |m| m.inner);
    let held = held(pairs)?;
    let core = core(&held);
    let t = py.detach(|| calibration::table_i(&core, &model))?;
    Ok((sums(t.swept), sums(t.noise), sums(t.worked)))
}

/// What a calibration reads off ``pairs`` (as :func:`table_i` takes them) under
/// ``model`` (``rust/real/calibration.rs``, ``PairData``), as a dict of arrays, one row
/// per pair where not said: ``swept``, ``noise``, ``worked``, ``scraped`` (cells, Σ,
/// Σ², within), ``twice`` (cells, Σ then, Σ now, Σ then·now), ``lands``; ``blocks``
/// (every pair's block residuals, in order) with ``block_counts`` (how many each);
/// ``fills`` (pair, deficit, rise, edge weight), one row per fill.
#[pyfunction]
#[pyo3(signature = (pairs, model, block))]
pub fn fit_data<'py>(
    py: Python<'py>,
    pairs: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = sim::model)] model: Option<PyRef<'py, PyModel>>,
    block: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let model = model.map_or_else(Model::default, |m| m.inner);
    let held = held(pairs)?;
    let core = core(&held);
    let data = py.detach(|| calibration::fit_data(&core, &model, block))?;
    let n = data.len();
    let out = PyDict::new(py);
    let rows = |f: &dyn Fn(&calibration::PairData) -> Vec<f64>, cols: usize| -> PyResult<Bound<'py, PyArray2<f64>>> {
        let flat: Vec<f64> = data.iter().flat_map(f).collect();
        PyArray1::from_vec(py, flat).reshape([n, cols])
    };
    let errors = |e: &Errors| vec![e.cells as f64, e.sum, e.sum_sq, e.within as f64];
    out.set_item("swept", rows(&|d| errors(&d.table.swept), 4)?)?;
    out.set_item("noise", rows(&|d| errors(&d.table.noise), 4)?)?;
    out.set_item("worked", rows(&|d| errors(&d.table.worked), 4)?)?;
    out.set_item("scraped", rows(&|d| errors(&d.scraped), 4)?)?;
    let twice = |t: &Twice| vec![t.cells as f64, t.sum_then, t.sum_now, t.sum_product];
    out.set_item("twice", rows(&|d| twice(&d.twice), 4)?)?;
    out.set_item("lands", PyArray1::from_vec(py, data.iter().map(|d| d.lands).collect()))?;
    let counts: Vec<u64> = data.iter().map(|d| d.blocks.len() as u64).collect();
    out.set_item("block_counts", PyArray1::from_vec(py, counts))?;
    let blocks: Vec<f64> = data.iter().flat_map(|d| d.blocks.iter().copied()).collect();
    out.set_item("blocks", PyArray1::from_vec(py, blocks))?;
    let fills: Vec<f64> = data
        .iter()
        .enumerate()
        .flat_map(|(k, d)| d.fills.iter().flat_map(move |f| [k as f64, f[0], f[1], f[2]]))
        .collect();
    let count = fills.len() / 4;
    out.set_item("fills", PyArray1::from_vec(py, fills).reshape([count, 4])?)?;
    Ok(out)
}
