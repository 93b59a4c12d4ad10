//! Robot kinematics: a serial chain read from a URDF (urdf-rs) into nalgebra, forward
//! kinematics, the geometric Jacobian, closed-form inverse kinematics for UR-type arms
//! ([`ur`]) and damped least squares for any other chain.
//!
//! Conventions: poses are base-from-tip isometries; the Jacobian maps joint velocities
//! to the tip's linear velocity (rows 0–2, m/s) and angular velocity (rows 3–5, rad/s),
//! both in the base frame, the linear part taken at the tip's origin.

pub mod collision;
pub mod ur;

use std::collections::HashMap;

use nalgebra::{DMatrix, DVector, Isometry3, Translation3, Unit, UnitQuaternion, Vector3, Vector6};

use crate::error::{Error, Result};
use crate::rng::Rng;

/// Position and orientation tolerance of an accepted IK solution (m, rad).
pub const IK_TOLERANCE: f64 = 1e-6;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Continuous,
    Prismatic,
}

/// A movable joint of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// Unit axis in the joint's frame.
    pub axis: Unit<Vector3<f64>>,
    /// Position limits (rad or m); ±∞ where the URDF gives none (continuous joints).
    pub lower: f64,
    pub upper: f64,
    /// Speed limit (rad/s or m/s); ∞ where the URDF gives none or zero.
    pub velocity: f64,
}

impl Joint {
    fn motion(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Prismatic => Isometry3::from_parts(
                Translation3::from(self.axis.into_inner() * q),
                UnitQuaternion::identity(),
            ),
            _ => Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&self.axis, q)),
        }
    }

    fn is_revolute(&self) -> bool {
        self.kind != JointKind::Prismatic
    }
}

/// A joint axis in the base frame: (unit direction, a point on it).
type AxisLine = (Vector3<f64>, Vector3<f64>);

/// One URDF joint on the path from base to tip: its fixed origin, then its motion.
#[derive(Debug, Clone, PartialEq)]
struct Segment {
    origin: Isometry3<f64>,
    /// Index into [`Chain::joints`]; `None` for a fixed joint.
    joint: Option<usize>,
}

/// A serial chain from a base link to a tip link, with an optional tool transform
/// after the tip.
#[derive(Debug, Clone)]
pub struct Chain {
    base: String,
    tip: String,
    segments: Vec<Segment>,
    joints: Vec<Joint>,
    tool: Isometry3<f64>,
    /// The closed-form solver, when the chain has a UR arm's geometry.
    ur: Option<ur::UrGeometry>,
}

fn robot_error(msg: impl Into<String>) -> Error {
    Error::Robot(msg.into())
}

fn pose(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    // URDF rpy: R = Rz(yaw)·Ry(pitch)·Rx(roll), which is nalgebra's from_euler_angles
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

impl Chain {
    /// The chain from link `base` to link `tip` of the URDF text `urdf`.
    pub fn from_urdf(urdf: &str, base: &str, tip: &str) -> Result<Self> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| robot_error(format!("not a valid URDF: {e}")))?;
        let links: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
        for (what, name) in [("base", base), ("tip", tip)] {
            if !links.contains(&name) {
                let mut known = links.clone();
                known.sort_unstable();
                return Err(robot_error(format!(
                    "{what} link {name:?} is not in the URDF; its links are {known:?}"
                )));
            }
        }
        let by_child: HashMap<&str, &urdf_rs::Joint> =
            robot.joints.iter().map(|j| (j.child.link.as_str(), j)).collect();
        let mut path = Vec::new();
        let mut link = tip;
        while link != base {
            let Some(j) = by_child.get(link) else {
                return Err(robot_error(format!(
                    "tip link {tip:?} is not below base link {base:?} in the URDF"
                )));
            };
            if path.len() > robot.joints.len() {
                return Err(robot_error("the URDF's joints form a loop"));
            }
            path.push(*j);
            link = j.parent.link.as_str();
        }
        path.reverse();
        let mut segments = Vec::with_capacity(path.len());
        let mut joints = Vec::new();
        for j in path {
            let o = &j.origin;
            if o.xyz.0.iter().chain(o.rpy.0.iter()).any(|v| !v.is_finite()) {
                return Err(robot_error(format!("joint {:?} has a non-finite origin", j.name)));
            }
            let origin = pose(o.xyz.0, o.rpy.0);
            if let Some(m) = &j.mimic {
                return Err(robot_error(format!(
                    "joint {:?} mimics {:?}: mimic joints are not supported",
                    j.name, m.joint
                )));
            }
            let kind = match j.joint_type {
                urdf_rs::JointType::Fixed => {
                    segments.push(Segment { origin, joint: None });
                    continue;
                }
                urdf_rs::JointType::Revolute => JointKind::Revolute,
                urdf_rs::JointType::Continuous => JointKind::Continuous,
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                ref other => {
                    return Err(robot_error(format!(
                        "joint {:?} is {other:?}: only fixed, revolute, continuous and prismatic joints are supported",
                        j.name
                    )))
                }
            };
            let axis = Vector3::from(j.axis.xyz.0);
            if !(axis.iter().all(|v| v.is_finite()) && axis.norm() > 1e-12) {
                return Err(robot_error(format!(
                    "joint {:?} has axis {:?}; it must be a non-zero finite vector",
                    j.name, j.axis.xyz.0
                )));
            }
            let (mut lower, mut upper) = (j.limit.lower, j.limit.upper);
            if kind == JointKind::Continuous {
                (lower, upper) = (f64::NEG_INFINITY, f64::INFINITY);
            } else if lower.is_nan() || upper.is_nan() || lower > upper {
                return Err(robot_error(format!(
                    "joint {:?} has limits [{lower:?}, {upper:?}]",
                    j.name
                )));
            }
            let velocity = if j.limit.velocity > 0.0 {
                j.limit.velocity
            } else {
                f64::INFINITY
            };
            segments.push(Segment {
                origin,
                joint: Some(joints.len()),
            });
            joints.push(Joint {
                name: j.name.clone(),
                kind,
                axis: Unit::new_normalize(axis),
                lower,
                upper,
                velocity,
            });
        }
        if joints.is_empty() {
            return Err(robot_error(format!("no movable joint between {base:?} and {tip:?}")));
        }
        let mut chain = Self {
            base: base.into(),
            tip: tip.into(),
            segments,
            joints,
            tool: Isometry3::identity(),
            ur: None,
        };
        chain.ur = ur::UrGeometry::recognise(&chain);
        Ok(chain)
    }

    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    pub fn base(&self) -> &str {
        &self.base
    }

    pub fn tip(&self) -> &str {
        &self.tip
    }

    pub fn tool(&self) -> &Isometry3<f64> {
        &self.tool
    }

    /// Whether inverse kinematics is closed-form (a UR arm's geometry was recognised).
    pub fn is_ur(&self) -> bool {
        self.ur.is_some()
    }

    /// The same chain with `tool` (tip-from-tool) appended.
    pub fn with_tool(&self, tool: Isometry3<f64>) -> Self {
        let mut c = Self {
            tool,
            ur: None,
            ..self.clone()
        };
        c.ur = ur::UrGeometry::recognise(&c);
        c
    }

    fn check(&self, q: &[f64]) -> Result<()> {
        if q.len() != self.dof() {
            return Err(robot_error(format!(
                "joint vector has {} values; the chain has {} joints",
                q.len(),
                self.dof()
            )));
        }
        if let Some((i, v)) = q.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(robot_error(format!(
                "joint {:?} value is {v:?}; joint values must be finite",
                self.joints[i].name
            )));
        }
        Ok(())
    }

    /// Base-from-tool pose at joint values `q`.
    pub fn fk(&self, q: &[f64]) -> Result<Isometry3<f64>> {
        self.check(q)?;
        Ok(self.fk_unchecked(q))
    }

    fn fk_unchecked(&self, q: &[f64]) -> Isometry3<f64> {
        let mut t = Isometry3::identity();
        for s in &self.segments {
            t *= s.origin;
            if let Some(j) = s.joint {
                t *= self.joints[j].motion(q[j]);
            }
        }
        t * self.tool
    }

    /// The chain's frames in the base frame at `q`: the base (identity), the frame after
    /// each movable joint (its child link's frame, before any fixed joint that follows),
    /// and the tool (TCP): [`Chain::frame_count`] of them. Collision bodies are fixed in
    /// these frames ([`collision`]).
    pub fn frames(&self, q: &[f64]) -> Result<Vec<Isometry3<f64>>> {
        self.check(q)?;
        Ok(self.frames_unchecked(q))
    }

    /// dof + 2: the base, one per movable joint, the tool.
    pub fn frame_count(&self) -> usize {
        self.dof() + 2
    }

    fn frames_unchecked(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut t = Isometry3::identity();
        let mut out = Vec::with_capacity(self.frame_count());
        out.push(t);
        for s in &self.segments {
            t *= s.origin;
            if let Some(j) = s.joint {
                t *= self.joints[j].motion(q[j]);
                out.push(t);
            }
        }
        out.push(t * self.tool);
        out
    }

    /// Each movable joint's axis and origin in the base frame at `q`, and the tool pose.
    fn axes(&self, q: &[f64]) -> (Vec<AxisLine>, Isometry3<f64>) {
        let mut t = Isometry3::identity();
        let mut axes = Vec::with_capacity(self.dof());
        for s in &self.segments {
            t *= s.origin;
            if let Some(j) = s.joint {
                axes.push((t.rotation * self.joints[j].axis.into_inner(), t.translation.vector));
                t *= self.joints[j].motion(q[j]);
            }
        }
        (axes, t * self.tool)
    }

    /// The 6×n geometric Jacobian at `q` (see the module's conventions).
    pub fn jacobian(&self, q: &[f64]) -> Result<DMatrix<f64>> {
        self.check(q)?;
        Ok(self.jacobian_unchecked(q))
    }

    fn jacobian_unchecked(&self, q: &[f64]) -> DMatrix<f64> {
        let (axes, tip) = self.axes(q);
        let p = tip.translation.vector;
        let mut jac = DMatrix::zeros(6, self.dof());
        for (i, (z, o)) in axes.iter().enumerate() {
            let col = if self.joints[i].is_revolute() {
                let v = z.cross(&(p - o));
                Vector6::new(v.x, v.y, v.z, z.x, z.y, z.z)
            } else {
                Vector6::new(z.x, z.y, z.z, 0.0, 0.0, 0.0)
            };
            jac.set_column(i, &col);
        }
        jac
    }

    /// Every solution within the joint limits that reaches `target`, nearest to
    /// `near` first (Euclidean in joint space); empty when unreachable. Closed-form for
    /// UR arms (up to 8: each analytic branch, each angle unwrapped into its limits
    /// as near `near` as it can be); damped least squares otherwise (at most one).
    pub fn ik(&self, target: &Isometry3<f64>, near: Option<&[f64]>) -> Result<Vec<Vec<f64>>> {
        let m = target.to_homogeneous();
        if m.iter().any(|v| !v.is_finite()) {
            return Err(robot_error("target pose must be finite"));
        }
        let near: Vec<f64> = match near {
            Some(q) => {
                self.check(q)?;
                q.to_vec()
            }
            None => self.joints.iter().map(|j| 0f64.clamp(j.lower, j.upper)).collect(),
        };
        let mut found: Vec<Vec<f64>> = Vec::new();
        let candidates = match &self.ur {
            Some(ur) => ur.solve(target, &near),
            None => self.dls(target, &near).into_iter().collect(),
        };
        for raw in candidates {
            let Some(q) = self.unwrap_into_limits(&raw, &near) else {
                continue;
            };
            if !self.reaches(&q, target) {
                continue;
            }
            if !found
                .iter()
                .any(|f| f.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-9))
            {
                found.push(q);
            }
        }
        let dist = |q: &[f64]| q.iter().zip(&near).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
        found.sort_by(|a, b| dist(a).total_cmp(&dist(b)));
        Ok(found)
    }

    fn reaches(&self, q: &[f64], target: &Isometry3<f64>) -> bool {
        let (dp, dr) = pose_error(target, &self.fk_unchecked(q));
        dp.norm() <= IK_TOLERANCE && dr.norm() <= IK_TOLERANCE
    }

    /// Revolute angles moved by whole turns into the limits, as near `near` as they can
    /// be; `None` when a joint cannot be brought inside.
    fn unwrap_into_limits(&self, q: &[f64], near: &[f64]) -> Option<Vec<f64>> {
        use std::f64::consts::TAU;
        q.iter()
            .zip(&self.joints)
            .zip(near)
            .map(|((&v, j), &n)| {
                if !j.is_revolute() {
                    return (j.lower..=j.upper).contains(&v).then_some(v);
                }
                let best = v + ((n - v) / TAU).round() * TAU;
                // the nearest representative, or the nearest one inside the limits
                [best, best - TAU, best + TAU, best - 2.0 * TAU, best + 2.0 * TAU]
                    .into_iter()
                    .filter(|c| (j.lower - 1e-12..=j.upper + 1e-12).contains(c))
                    .min_by(|a, b| (a - n).abs().total_cmp(&(b - n).abs()))
                    .map(|c| c.clamp(j.lower, j.upper))
                    .or_else(|| {
                        // limits wider than 2 turns are rare; search by turns from the lower limit
                        let k = ((j.lower - v) / TAU).ceil();
                        let c = v + k * TAU;
                        (c <= j.upper).then_some(c)
                    })
            })
            .collect()
    }

    /// Damped least squares from `near`, then from a few seeded starts within the limits.
    fn dls(&self, target: &Isometry3<f64>, near: &[f64]) -> Option<Vec<f64>> {
        let starts = std::iter::once(near.to_vec()).chain((0..16u64).map(|k| {
            let mut rng = Rng::keyed(&[0x1c, k]);
            self.joints
                .iter()
                .map(|j| {
                    let (lo, hi) = (j.lower.max(-std::f64::consts::PI), j.upper.min(std::f64::consts::PI));
                    lo + (hi - lo) * rng.uniform()
                })
                .collect()
        }));
        for start in starts {
            if let Some(q) = self.dls_from(target, start) {
                return Some(q);
            }
        }
        None
    }

    fn dls_from(&self, target: &Isometry3<f64>, mut q: Vec<f64>) -> Option<Vec<f64>> {
        const LAMBDA: f64 = 0.05;
        const MAX_STEP: f64 = 0.3;
        for _ in 0..300 {
            let (dp, dr) = pose_error(target, &self.fk_unchecked(&q));
            if dp.norm() < 1e-10 && dr.norm() < 1e-10 {
                break;
            }
            let e = DVector::from_column_slice(&[dp.x, dp.y, dp.z, dr.x, dr.y, dr.z]);
            let jac = self.jacobian_unchecked(&q);
            let damped = &jac * jac.transpose() + DMatrix::identity(6, 6) * LAMBDA * LAMBDA;
            let step = jac.transpose() * damped.lu().solve(&e)?;
            let scale = (MAX_STEP / step.amax().max(1e-300)).min(1.0);
            for (i, j) in self.joints.iter().enumerate() {
                q[i] = (q[i] + scale * step[i]).clamp(j.lower, j.upper);
            }
        }
        self.reaches(&q, target).then_some(q)
    }
}

/// Base-from-TCP pose with the blade's trailing edge's middle at `point` (x, y, z in
/// the frame of `surface`, base-from-surface), moving along `direction` (x, y), the
/// blade pitched by `pitch` rad, `lift` m further out along the normal: the TCP's y is
/// the stroke tipped up by the pitch, its z the normal tipped back by it.
pub fn contact_pose(
    surface: &Isometry3<f64>,
    point: [f64; 3],
    direction: [f64; 2],
    pitch: f64,
    lift: f64,
) -> Result<Isometry3<f64>> {
    let norm = direction[0].hypot(direction[1]);
    if !(norm.is_finite() && norm > 0.0) {
        return Err(robot_error(format!(
            "direction must be a non-zero finite vector, got ({:?}, {:?})",
            direction[0], direction[1]
        )));
    }
    crate::error::finite("pitch", pitch)?;
    crate::error::finite("lift", lift)?;
    for (v, name) in point.iter().zip(["point x", "point y", "point z"]) {
        crate::error::finite(name, *v)?;
    }
    let u = Vector3::new(direction[0] / norm, direction[1] / norm, 0.0);
    let n = Vector3::z();
    let y = pitch.cos() * u + pitch.sin() * n;
    let z = -pitch.sin() * u + pitch.cos() * n;
    let r = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[y.cross(&z), y, z]));
    let local = Isometry3::from_parts(
        Translation3::new(point[0], point[1], point[2] + lift),
        UnitQuaternion::from_rotation_matrix(&r),
    );
    Ok(surface * local)
}

impl Chain {
    /// The reachability map of a grid: for each point (x, y) of `xs` × `ys` (row-major,
    /// a row per y) at `height` on `surface`, the fraction of the stroke directions
    /// `angles` (rad) at which the arm has an IK solution for the blade at every pitch
    /// of `pitches` (tried in their order), each from `near`. Points in parallel.
    #[allow(clippy::too_many_arguments)]
    pub fn reachability(
        &self,
        surface: &Isometry3<f64>,
        xs: &[f64],
        ys: &[f64],
        height: f64,
        angles: &[f64],
        pitches: &[f64],
        near: Option<&[f64]>,
    ) -> Result<Vec<f64>> {
        use rayon::prelude::*;
        if angles.is_empty() || pitches.is_empty() {
            return Err(robot_error("reachability needs at least one direction and one pitch"));
        }
        (0..xs.len() * ys.len())
            .into_par_iter()
            .map(|k| {
                let point = [xs[k % xs.len()], ys[k / xs.len()], height];
                let mut reached = 0usize;
                for &a in angles {
                    let mut all = true;
                    for &p in pitches {
                        let pose = contact_pose(surface, point, [a.cos(), a.sin()], p, 0.0)?;
                        if self.ik(&pose, near)?.is_empty() {
                            all = false;
                            break;
                        }
                    }
                    reached += usize::from(all);
                }
                Ok(reached as f64 / angles.len() as f64)
            })
            .collect()
    }
}

/// Position and rotation (axis × angle) error from `actual` to `target`, base frame.
fn pose_error(target: &Isometry3<f64>, actual: &Isometry3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let dp = target.translation.vector - actual.translation.vector;
    let dr = (target.rotation * actual.rotation.inverse()).scaled_axis();
    (dp, dr)
}

/// The rotation vector (axis × angle, rad; URScript's pose orientation) of a rotation
/// matrix: through nalgebra's unit quaternion (Shepperd's method), the angle from
/// atan2 of its vector and scalar parts, which stays accurate at every angle, 0 and π
/// included. `m` must be a rotation (orthonormal to 1e-6, determinant +1).
pub fn rotation_vector(m: &nalgebra::Matrix3<f64>) -> Result<Vector3<f64>> {
    let orthonormal = (m.transpose() * m - nalgebra::Matrix3::identity()).amax() < 1e-6;
    if !(m.iter().all(|v| v.is_finite()) && orthonormal && m.determinant() > 0.0) {
        return Err(Error::Robot(format!("not a rotation matrix: {m:?}")));
    }
    let q = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(*m));
    let (w, v) = (q.w, q.imag());
    let (w, v) = if w < 0.0 { (-w, -v) } else { (w, v) };
    let s = v.norm();
    if s < 1e-15 {
        return Ok(Vector3::zeros());
    }
    Ok(v / s * (2.0 * s.atan2(w)))
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) const TWO_LINK: &str = r#"<robot name="two">
      <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
      <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
        <origin xyz="0 0 0.5"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1"/></joint>
      <joint name="j2" type="prismatic"><parent link="b"/><child link="c"/>
        <origin xyz="0.3 0 0" rpy="0 1.5707963267948966 0"/><axis xyz="0 0 1"/><limit lower="0" upper="0.4" velocity="0.2"/></joint>
      <joint name="f" type="fixed"><parent link="c"/><child link="d"/><origin xyz="0 0 0.1"/></joint>
    </robot>"#;

    #[test]
    fn the_contact_pose_puts_the_blade_on_the_point_pitched_along_the_stroke() {
        let surface = pose([0.8, 0.1, 0.3], [0.2, -0.4, 1.1]);
        let (point, pitch) = ([0.3, 0.2, 0.004], 0.25);
        let t = contact_pose(&surface, point, [3.0, 4.0], pitch, 0.01).unwrap();
        let local = surface.inverse() * t;
        let p = local.translation.vector;
        assert!(
            (p - Vector3::new(0.3, 0.2, 0.014)).norm() < 1e-12,
            "lifted 1 cm along the normal: {p}"
        );
        let (y, z) = (local.rotation * Vector3::y(), local.rotation * Vector3::z());
        let u = Vector3::new(0.6, 0.8, 0.0);
        assert!(
            (y - (pitch.cos() * u + pitch.sin() * Vector3::z())).norm() < 1e-12,
            "{y}"
        );
        assert!(
            (z - (-pitch.sin() * u + pitch.cos() * Vector3::z())).norm() < 1e-12,
            "{z}"
        );
        for bad in [[0.0, 0.0], [f64::NAN, 1.0], [f64::INFINITY, 0.0]] {
            let e = contact_pose(&surface, point, bad, pitch, 0.0).unwrap_err().to_string();
            assert!(e.contains("direction must be a non-zero finite vector"), "{e}");
        }
        assert!(contact_pose(&surface, point, [1.0, 0.0], f64::NAN, 0.0).is_err());
        assert!(contact_pose(&surface, [0.0, f64::INFINITY, 0.0], [1.0, 0.0], 0.0, 0.0).is_err());
    }

    #[test]
    fn a_reachability_map_counts_the_directions_each_point_reaches() {
        let arm = Chain::from_urdf(ur::tests::UR10, "base_link", "tool0").unwrap();
        // a wall 0.75 m ahead, map x to the robot's right, y up, the normal towards it
        let surface = Isometry3::from_parts(
            Translation3::new(0.75, 0.65, -0.25),
            UnitQuaternion::from_basis_unchecked(&[-Vector3::y(), Vector3::z(), -Vector3::x()]),
        );
        let (xs, ys) = ([0.2, 0.65, 3.0], [0.45, 0.6]);
        let angles: Vec<f64> = (0..4).map(|k| k as f64 * std::f64::consts::FRAC_PI_2).collect();
        let pitches = [0.17, 0.05];
        let near = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];
        let frac = arm
            .reachability(&surface, &xs, &ys, 0.0, &angles, &pitches, Some(&near))
            .unwrap();
        assert_eq!(frac.len(), 6);
        for (k, f) in frac.iter().enumerate() {
            let (x, y) = (xs[k % 3], ys[k / 3]);
            let reached = angles
                .iter()
                .filter(|a| {
                    pitches.iter().all(|&p| {
                        let t = contact_pose(&surface, [x, y, 0.0], [a.cos(), a.sin()], p, 0.0).unwrap();
                        !arm.ik(&t, Some(&near)).unwrap().is_empty()
                    })
                })
                .count();
            assert_eq!(*f, reached as f64 / 4.0, "point ({x}, {y})");
        }
        assert!(
            frac[1] > 0.0 && frac[2] == 0.0,
            "ahead reached, 2.4 m aside not: {frac:?}"
        );
        assert!(arm.reachability(&surface, &xs, &ys, 0.0, &[], &pitches, None).is_err());
    }

    #[test]
    fn fk_and_jacobian_of_a_small_chain() {
        let c = Chain::from_urdf(TWO_LINK, "a", "d").unwrap();
        assert_eq!(c.dof(), 2);
        assert!(!c.is_ur());
        let t = c.fk(&[std::f64::consts::FRAC_PI_2, 0.2]).unwrap();
        // j2 slides along x of b (its z after the pitch), rotated by j1 to +y
        let p = t.translation.vector;
        assert!((p - Vector3::new(0.0, 0.3 + 0.2 + 0.1, 0.5)).norm() < 1e-12, "{p}");
        let q = [0.4, 0.1];
        let jac = c.jacobian(&q).unwrap();
        for i in 0..2 {
            let h = 1e-7;
            let mut qp = q;
            qp[i] += h;
            let d = (c.fk(&qp).unwrap().translation.vector - c.fk(&q).unwrap().translation.vector) / h;
            assert!((d - jac.fixed_view::<3, 1>(0, i)).norm() < 1e-6);
        }
    }

    #[test]
    fn bad_urdfs_and_vectors_are_refused() {
        let err = |text: &str, base: &str, tip: &str| Chain::from_urdf(text, base, tip).unwrap_err().to_string();
        assert!(err("<robot", "a", "b").contains("not a valid URDF"));
        assert!(err(TWO_LINK, "a", "zz").contains("tip link \"zz\" is not in the URDF"));
        assert!(err(TWO_LINK, "d", "a").contains("is not below"));
        let mimic = TWO_LINK.replace(
            r#"<limit lower="0" upper="0.4" velocity="0.2"/>"#,
            r#"<limit lower="0" upper="0.4" velocity="0.2"/><mimic joint="j1"/>"#,
        );
        assert!(err(&mimic, "a", "d").contains("mimic joints are not supported"));
        let floating = TWO_LINK.replace(r#"type="prismatic""#, r#"type="floating""#);
        assert!(err(&floating, "a", "d").contains("only fixed, revolute"));
        let c = Chain::from_urdf(TWO_LINK, "a", "d").unwrap();
        assert!(c
            .fk(&[0.0])
            .unwrap_err()
            .to_string()
            .contains("has 1 values; the chain has 2"));
        assert!(c
            .fk(&[0.0, f64::NAN])
            .unwrap_err()
            .to_string()
            .contains("\"j2\" value is NaN"));
    }

    #[test]
    fn dls_solves_a_reachable_pose_and_respects_limits() {
        let c = Chain::from_urdf(TWO_LINK, "a", "d").unwrap();
        let target = c.fk(&[1.0, 0.3]).unwrap();
        let sols = c.ik(&target, Some(&[0.0, 0.0])).unwrap();
        assert_eq!(sols.len(), 1);
        assert!((sols[0][0] - 1.0).abs() < 1e-6 && (sols[0][1] - 0.3).abs() < 1e-6);
        let far = Isometry3::translation(5.0, 0.0, 0.0);
        assert!(c.ik(&far, None).unwrap().is_empty());
    }
}
