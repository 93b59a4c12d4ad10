//! `plastr._core.Robot`: the kinematic chain of [`crate::robot`] for Python.

use nalgebra::Isometry3;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

use super::convert;
use super::errors::{type_error, value_error};
use crate::robot::collision::HeightField;
use crate::robot::collision::{Body, HalfSpace};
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

pub(crate) fn pose_array<'py>(py: Python<'py>, t: &Isometry3<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let m = t.to_homogeneous();
    matrix(py, 4, 4, |r, c| m[(r, c)])
}

/// A serial chain from a URDF: forward kinematics, Jacobian, inverse kinematics.
/// ``plastr.Robot`` adds ``ur10()`` and ``from_urdf(path)``.
#[pyclass(name = "Robot", module = "plastr", subclass, frozen)]
pub struct PyRobot {
    chain: Chain,
}

impl PyRobot {
    /// A joint trajectory (samples × dof) as (samples, row-major values).
    fn trajectory(&self, q: &Bound<'_, PyAny>) -> PyResult<(usize, Vec<f64>)> {
        let qa = convert::array2(q, "q")?;
        let dof = self.chain.dof();
        if qa.shape()[1] != dof {
            return Err(value_error(format!(
                "q must have shape (samples, {dof}), got {:?}",
                qa.shape()
            )));
        }
        Ok((qa.shape()[0], qa.as_array().iter().copied().collect()))
    }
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

    /// The chain's frames at ``q`` as a (dof + 2, 4, 4) array: the base (identity), the
    /// frame after each joint, the tool (TCP).
    fn frames<'py>(&self, py: Python<'py>, q: &Bound<'_, PyAny>) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
        let q = convert::vector(q, "q")?;
        let frames = self.chain.frames(&q)?;
        let flat: Vec<f64> = frames
            .iter()
            .flat_map(|t| {
                let m = t.to_homogeneous();
                (0..16).map(move |i| m[(i / 4, i % 4)])
            })
            .collect();
        PyArray1::from_vec(py, flat).reshape([frames.len(), 4, 4])
    }

    /// The signed clearance (m; negative: overlap) of every body to every half-space
    /// at every sample of the trajectory ``q`` (samples × dof): an (samples, bodies,
    /// planes) array. ``planes`` is (planes, 4), rows (nx, ny, nz, d) of the solids
    /// {x : n·x ≤ d} in the base frame.
    fn clearances<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        bodies: &Bound<'_, PyAny>,
        planes: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
        let bodies = convert::instance::<PyCollisionBodies>(bodies, "bodies", "CollisionBodies")?;
        let (samples, q) = self.trajectory(q)?;
        let pa = convert::array2(planes, "planes")?;
        if pa.shape()[1] != 4 {
            return Err(value_error(format!(
                "planes must have shape (planes, 4) with rows (nx, ny, nz, d), got {:?}",
                pa.shape()
            )));
        }
        let planes = pa
            .as_array()
            .rows()
            .into_iter()
            .map(|r| HalfSpace::new([r[0], r[1], r[2]], r[3]))
            .collect::<crate::Result<Vec<_>>>()?;
        let bodies: &[Body] = &bodies.bodies;
        let (b, h) = (bodies.len(), planes.len());
        let out = py.detach(|| self.chain.clearances(&q, bodies, &planes))?;
        PyArray1::from_vec(py, out).reshape([samples, b, h])
    }

    /// The gap (m) of every body to the plaster of ``field`` (a :class:`HeightField`) at
    /// every sample of ``q`` (samples × dof): (samples, bodies), a lower bound certain
    /// within ``reach`` m (see ``HeightField``); over flat plaster the exact distance.
    fn field_clearances<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        bodies: &Bound<'_, PyAny>,
        field: &Bound<'_, PyAny>,
        reach: f64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let bodies = convert::instance::<PyCollisionBodies>(bodies, "bodies", "CollisionBodies")?;
        let field = convert::instance::<PyHeightField>(field, "field", "HeightField")?;
        if !reach.is_finite() || reach < 0.0 {
            return Err(value_error(format!("reach must be a finite length >= 0, got {reach}")));
        }
        let (samples, q) = self.trajectory(q)?;
        let list: &[Body] = &bodies.bodies;
        let field: &HeightField = &field.inner;
        let out = py.detach(|| self.chain.field_clearances(&q, list, field, reach))?;
        PyArray1::from_vec(py, out).reshape([samples, list.len()])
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

    /// The reachability map's fractions, (len(ys), len(xs)): at each point (x, y, ``height``)
    /// of ``surface`` (base-from-surface, 4×4), the fraction of the stroke directions
    /// ``angles`` (rad) at which :meth:`ik` from ``q_near`` reaches the blade's
    /// :func:`contact_pose` at every pitch of ``pitches``.
    #[pyo3(signature = (surface, xs, ys, height, angles, pitches, q_near = None))]
    #[allow(clippy::too_many_arguments)]
    fn reachability<'py>(
        &self,
        py: Python<'py>,
        surface: &Bound<'_, PyAny>,
        xs: &Bound<'_, PyAny>,
        ys: &Bound<'_, PyAny>,
        height: &Bound<'_, PyAny>,
        angles: &Bound<'_, PyAny>,
        pitches: &Bound<'_, PyAny>,
        q_near: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let surface = convert::pose(surface, "surface")?;
        let (xs, ys) = (convert::vector(xs, "xs")?, convert::vector(ys, "ys")?);
        let height = convert::real(height, "height")?;
        let (angles, pitches) = (convert::vector(angles, "angles")?, convert::vector(pitches, "pitches")?);
        let near = q_near.map(|q| convert::vector(q, "q_near")).transpose()?;
        let frac = py.detach(|| {
            self.chain
                .reachability(&surface, &xs, &ys, height, &angles, &pitches, near.as_deref())
        })?;
        matrix(py, ys.len(), xs.len(), |r, c| frac[r * xs.len() + c])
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

/// Collision bodies for :meth:`Robot.clearances`: each a sphere-swept point set, the
/// convex hull of ``points`` (k × 3, m) fixed in frame ``frame`` of the chain (0 the
/// base, i after joint i, dof + 1 the tool), grown by ``radius`` (m). Built from a
/// sequence of ``(name, frame, points, radius)``.
#[pyclass(name = "CollisionBodies", module = "plastr", frozen)]
pub struct PyCollisionBodies {
    bodies: Vec<Body>,
}

#[pymethods]
impl PyCollisionBodies {
    #[new]
    fn new(bodies: &Bound<'_, PyAny>) -> PyResult<Self> {
        let refuse = || {
            type_error(format!(
                "bodies must be a sequence of (name, frame, points, radius), got {}",
                convert::type_name(bodies)
            ))
        };
        if bodies.is_instance_of::<pyo3::types::PyString>() {
            return Err(refuse());
        }
        let mut out = Vec::new();
        for item in bodies.try_iter().map_err(|_| refuse())? {
            let item = item?;
            let len = item
                .len()
                .ok()
                .filter(|_| !item.is_instance_of::<pyo3::types::PyString>());
            if len != Some(4) {
                return Err(type_error(format!(
                    "body {} must be (name, frame, points, radius), got {}",
                    out.len(),
                    convert::type_name(&item)
                )));
            }
            let name: String = item.get_item(0)?.extract().map_err(|_| {
                type_error(format!(
                    "body {} name must be a str, got {}",
                    out.len(),
                    convert::type_name(&item.get_item(0).unwrap_or_else(|_| item.clone()))
                ))
            })?;
            let frame = convert::count(&item.get_item(1)?, &format!("body {name:?} frame"))?;
            let what = format!("body {name:?} points");
            let pts = convert::array2(&item.get_item(2)?, &what)?;
            if pts.shape()[1] != 3 {
                return Err(value_error(format!(
                    "{what} must have shape (k, 3), got {:?}",
                    pts.shape()
                )));
            }
            let points: Vec<[f64; 3]> = pts.as_array().rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
            let radius = convert::real(&item.get_item(3)?, &format!("body {name:?} radius"))?;
            out.push(Body::new(name, frame, &points, radius)?);
        }
        Ok(Self { bodies: out })
    }

    #[getter]
    fn names(&self) -> Vec<String> {
        self.bodies.iter().map(|b| b.name().to_string()).collect()
    }

    #[getter]
    fn frames(&self) -> Vec<usize> {
        self.bodies.iter().map(|b| b.frame()).collect()
    }

    #[getter]
    fn radii(&self) -> Vec<f64> {
        self.bodies.iter().map(|b| b.radius()).collect()
    }

    /// Body ``i``'s points (k × 3) in its frame.
    fn points<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let b = self
            .bodies
            .get(i)
            .ok_or_else(|| value_error(format!("body index {i} is outside 0..{}", self.bodies.len())))?;
        let p = b.points();
        matrix(py, p.len(), 3, |r, c| p[r][c])
    }

    fn __len__(&self) -> usize {
        self.bodies.len()
    }

    fn __repr__(&self) -> String {
        format!("CollisionBodies({:?})", self.names())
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

/// Base-from-TCP pose (4×4) with the blade's trailing edge's middle at ``point``
/// (x, y, z in the surface frame), moving along ``direction`` (x, y), the blade pitched
/// by ``pitch`` rad, ``lift`` m (default 0) further out along the normal; ``surface``
/// is base-from-surface.
#[pyfunction]
#[pyo3(signature = (surface, point, direction, pitch, lift = None))]
pub fn contact_pose<'py>(
    py: Python<'py>,
    surface: &Bound<'_, PyAny>,
    point: &Bound<'_, PyAny>,
    direction: &Bound<'_, PyAny>,
    pitch: &Bound<'_, PyAny>,
    lift: Option<&Bound<'_, PyAny>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let surface = convert::pose(surface, "surface")?;
    let point = convert::reals::<3>(point, "point", "3 numbers (x, y, z)")?;
    let direction = convert::reals::<2>(direction, "direction", "2 numbers (x, y)")?;
    let pitch = convert::real(pitch, "pitch")?;
    let lift = lift.map(|v| convert::real(v, "lift")).transpose()?.unwrap_or(0.0);
    pose_array(
        py,
        &crate::robot::contact_pose(&surface, point, direction, pitch, lift)?,
    )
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

/// A wall's plaster for :meth:`Robot.field_clearances`: the heights of ``elevation_map``
/// (m along the normal of the surface whose base-from-surface pose is ``surface``), the
/// bare wall (0) beyond the map, kept as the maxima of tiles of ``tile`` cells (default
/// 8, 2.4 cm of 3 mm cells).
#[pyclass(name = "HeightField", module = "plastr", frozen)]
pub struct PyHeightField {
    inner: HeightField,
}

#[pymethods]
impl PyHeightField {
    #[new]
    #[pyo3(signature = (surface, elevation_map, tile = None))]
    fn new(
        surface: &Bound<'_, PyAny>,
        elevation_map: &Bound<'_, PyAny>,
        tile: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let pose = convert::pose(surface, "surface")?;
        let map = super::sim::elevation_map(elevation_map)?;
        let tile = match tile {
            Some(t) => convert::count(t, "tile")?,
            None => crate::robot::collision::TILE,
        };
        let m = &map.inner;
        let inner = HeightField::new(&pose, m.data(), [m.rows(), m.cols()], m.resolution(), m.origin(), tile)?;
        Ok(Self { inner })
    }
}
