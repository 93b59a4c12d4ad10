//! `plastr._core.Robot`: the kinematic chain of [`crate::robot`] for Python.

use nalgebra::Isometry3;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

use super::convert;
use crate::robot::{Chain, JointKind};

fn matrix<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    f: impl Fn(usize, usize) -> f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = (0..rows * cols).map(|i| f(i / cols, i % cols)).collect();
    PyArray1::from_vec(py, flat).reshape([rows, cols])
}

fn pose_array<'py>(py: Python<'py>, t: &Isometry3<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let m = t.to_homogeneous();
    matrix(py, 4, 4, |r, c| m[(r, c)])
}

/// A serial chain from a URDF: forward kinematics, Jacobian, inverse kinematics.
/// ``plastr.Robot`` adds ``ur10()`` and ``from_urdf(path)``.
#[pyclass(name = "Robot", module = "plastr", subclass, frozen)]
pub struct PyRobot {
    chain: Chain,
}

#[pymethods]
impl PyRobot {
    #[new]
    #[pyo3(signature = (urdf, base = "base_link".to_string(), tip = "tool0".to_string(), tool = None),
            text_signature = "(urdf, base='base_link', tip='tool0', tool=None)")]
    fn new(
        #[pyo3(from_py_with = convert::urdf)] urdf: String,
        #[pyo3(from_py_with = convert::base)] base: String,
        #[pyo3(from_py_with = convert::tip)] tip: String,
        tool: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let chain = Chain::from_urdf(&urdf, &base, &tip)?;
        let chain = match tool {
            Some(t) => chain.with_tool(convert::pose(t, "tool")?),
            None => chain,
        };
        Ok(Self { chain })
    }

    /// Base-from-tool pose (4×4) at joint values ``q``.
    fn fk<'py>(&self, py: Python<'py>, q: &Bound<'_, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = convert::vector(q, "q")?;
        pose_array(py, &self.chain.fk(&q)?)
    }

    /// The 6×n geometric Jacobian: rows linear (m/s) then angular (rad/s) velocity of
    /// the tool frame's origin, in the base frame.
    fn jacobian<'py>(&self, py: Python<'py>, q: &Bound<'_, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = convert::vector(q, "q")?;
        let j = self.chain.jacobian(&q)?;
        matrix(py, 6, self.chain.dof(), |r, c| j[(r, c)])
    }

    /// Every joint vector within the limits that puts the tool at ``pose`` (4×4),
    /// nearest to ``q_near`` (default: zeros) first; empty when unreachable.
    #[pyo3(signature = (pose, q_near = None))]
    fn ik<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'_, PyAny>,
        q_near: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Vec<Bound<'py, PyArray1<f64>>>> {
        let target = convert::pose(pose, "pose")?;
        let near = q_near.map(|q| convert::vector(q, "q_near")).transpose()?;
        let sols = py.detach(|| self.chain.ik(&target, near.as_deref()))?;
        Ok(sols.into_iter().map(|q| PyArray1::from_vec(py, q)).collect())
    }

    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.chain.joints().iter().map(|j| j.name.clone()).collect()
    }

    /// (n, 2) lower and upper position limits (rad or m; ±inf for continuous joints).
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let js = self.chain.joints();
        matrix(py, js.len(), 2, |r, c| if c == 0 { js[r].lower } else { js[r].upper })
    }

    /// (n,) speed limits (rad/s or m/s; inf where the URDF gives none).
    #[getter]
    fn velocity_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.chain.joints().iter().map(|j| j.velocity).collect())
    }

    /// 'revolute', 'continuous' or 'prismatic' per joint.
    #[getter]
    fn joint_types(&self) -> Vec<&'static str> {
        self.chain
            .joints()
            .iter()
            .map(|j| match j.kind {
                JointKind::Revolute => "revolute",
                JointKind::Continuous => "continuous",
                JointKind::Prismatic => "prismatic",
            })
            .collect()
    }

    #[getter]
    fn dof(&self) -> usize {
        self.chain.dof()
    }

    #[getter]
    fn base(&self) -> &str {
        self.chain.base()
    }

    #[getter]
    fn tip(&self) -> &str {
        self.chain.tip()
    }

    /// Tip-from-tool transform (4×4): the TCP after the URDF's tip link.
    #[getter]
    fn tool<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        pose_array(py, self.chain.tool())
    }

    /// Whether IK is closed-form (a UR arm's geometry was recognised) rather than
    /// damped least squares.
    #[getter]
    fn closed_form(&self) -> bool {
        self.chain.is_ur()
    }

    fn __repr__(&self) -> String {
        format!(
            "Robot({} joints, {:?} -> {:?}, {})",
            self.chain.dof(),
            self.chain.base(),
            self.chain.tip(),
            if self.chain.is_ur() {
                "closed-form IK"
            } else {
                "numerical IK"
            }
        )
    }
}

/// The rotation vector (axis × angle, rad) of a 3×3 rotation matrix, as URScript's
/// poses take it.
#[pyfunction]
pub fn rotation_vector<'py>(py: Python<'py>, matrix: &Bound<'_, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let a = convert::array2(matrix, "matrix")?;
    if a.shape() != [3, 3] {
        return Err(super::errors::value_error(format!(
            "matrix must be 3x3, got shape {:?}",
            a.shape()
        )));
    }
    let a = a.as_array();
    let m = nalgebra::Matrix3::from_fn(|r, c| a[(r, c)]);
    let v = crate::robot::rotation_vector(&m)?;
    Ok(PyArray1::from_vec(py, vec![v.x, v.y, v.z]))
}

/// The 3×3 rotation matrix of a rotation vector (axis × angle, rad): the inverse of
/// [`rotation_vector`], for URScript poses read back from an arm.
#[pyfunction]
pub fn rotation_matrix<'py>(py: Python<'py>, vector: &Bound<'_, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let a = convert::vector(vector, "vector")?;
    if a.len() != 3 {
        return Err(super::errors::value_error(format!(
            "vector must be 3 numbers, got {}",
            a.len()
        )));
    }
    let r = nalgebra::Rotation3::new(nalgebra::Vector3::new(a[0], a[1], a[2]));
    matrix(py, 3, 3, |i, j| r.matrix()[(i, j)])
}
