//! The clearance of an arm's bodies to half-spaces (a wall, a floor, the faces of a
//! box), the collision model of `plastr.safety`.
//!
//! A body is a *sphere-swept point set*: points fixed in one of the chain's frames
//! ([`Chain::frames`]: 0 the base, `i` the frame after joint `i`, `dof + 1` the tool),
//! swept by a sphere of `radius`. It stands for the convex hull of its points grown by
//! the radius: a link's collision mesh is its hull's vertices with radius 0, a capsule
//! its two end points with its radius, a box its eight corners. A half-space is the set
//! {x : n·x ≤ d} (the solid: a wall, with n its outward normal, towards the robot).
//!
//! The signed distance of such a body to a half-space is exact and cheap: a linear
//! function is least over a convex hull at one of its vertices, so it is
//! min_i (n·p_i − d) − r, positive when clear (the gap), negative when they overlap (the
//! depth of the deepest point). Each sample costs one forward kinematics and, per body
//! and plane, one dot product per point, with the plane taken into the body's frame.

use nalgebra::{Isometry3, Point3, Unit, Vector3};

use super::Chain;
use crate::error::{Error, Result};

fn robot_error(msg: impl Into<String>) -> Error {
    Error::Robot(msg.into())
}

/// Points fixed in one frame of a chain, swept by a sphere (see the module).
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    name: String,
    frame: usize,
    points: Vec<Point3<f64>>,
    radius: f64,
}

impl Body {
    /// A body named `name` in frame `frame` of a chain (checked against the chain when
    /// it is used), with at least one point, all finite, and a finite `radius` ≥ 0 (m).
    pub fn new(name: impl Into<String>, frame: usize, points: &[[f64; 3]], radius: f64) -> Result<Self> {
        let name = name.into();
        if points.is_empty() {
            return Err(robot_error(format!("body {name:?} has no points")));
        }
        if let Some((i, p)) = points
            .iter()
            .enumerate()
            .find(|(_, p)| p.iter().any(|v| !v.is_finite()))
        {
            return Err(robot_error(format!(
                "body {name:?} point {i} is {p:?}; points must be finite"
            )));
        }
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(robot_error(format!(
                "body {name:?} radius must be a finite length >= 0, got {radius:?}"
            )));
        }
        Ok(Self {
            name,
            frame,
            points: points.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect(),
            radius,
        })
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn frame(&self) -> usize {
        self.frame
    }

    pub fn points(&self) -> &[Point3<f64>] {
        &self.points
    }

    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Signed distance to `plane` (m; negative: the depth of overlap) with the body's
    /// frame at `pose` in the plane's frame.
    pub fn clearance(&self, pose: &Isometry3<f64>, plane: &HalfSpace) -> f64 {
        // the plane in the body's frame: one dot product per point, none transformed
        let n = pose.rotation.inverse() * plane.normal.into_inner();
        let d = plane.offset - plane.normal.dot(&pose.translation.vector);
        let least = self
            .points
            .iter()
            .map(|p| n.dot(&p.coords))
            .fold(f64::INFINITY, f64::min);
        least - d - self.radius
    }
}

/// The half-space {x : n·x ≤ d}, n a unit vector (the outward normal of the solid).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfSpace {
    normal: Unit<Vector3<f64>>,
    offset: f64,
}

impl HalfSpace {
    /// {x : normal·x ≤ offset}; a normal that is not unit is normalised, `offset` with it
    /// (the same set). Both must be finite, the normal non-zero.
    pub fn new(normal: [f64; 3], offset: f64) -> Result<Self> {
        let n = Vector3::from(normal);
        let norm = n.norm();
        if !(n.iter().all(|v| v.is_finite()) && norm > 1e-12 && norm.is_finite() && offset.is_finite()) {
            return Err(robot_error(format!(
                "a half-space needs a finite non-zero normal and a finite offset, got normal {normal:?}, offset {offset:?}"
            )));
        }
        Ok(Self {
            normal: Unit::new_unchecked(n / norm),
            offset: offset / norm,
        })
    }

    pub fn normal(&self) -> Vector3<f64> {
        self.normal.into_inner()
    }

    pub fn offset(&self) -> f64 {
        self.offset
    }
}

impl Chain {
    /// The signed clearance (m) of every body to every plane (in the base frame) at every
    /// sample of the joint trajectory `q` (row-major, `dof` values per sample): a flat
    /// vector indexed `[sample][body][plane]`.
    pub fn clearances(&self, q: &[f64], bodies: &[Body], planes: &[HalfSpace]) -> Result<Vec<f64>> {
        let dof = self.dof();
        if q.len() % dof != 0 {
            return Err(robot_error(format!(
                "the trajectory has {} values, not a whole number of samples of {dof} joints",
                q.len()
            )));
        }
        if let Some(b) = bodies.iter().find(|b| b.frame >= self.frame_count()) {
            return Err(robot_error(format!(
                "body {:?} is fixed in frame {}; the chain's frames are 0..={} (0 the base, i after joint i, {} the tool)",
                b.name,
                b.frame,
                self.frame_count() - 1,
                self.frame_count() - 1
            )));
        }
        for (k, sample) in q.chunks_exact(dof).enumerate() {
            if let Some((i, v)) = sample.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(robot_error(format!(
                    "sample {k}: joint {:?} value is {v:?}; joint values must be finite",
                    self.joints[i].name
                )));
            }
        }
        let mut out = Vec::with_capacity(q.len() / dof * bodies.len() * planes.len());
        for sample in q.chunks_exact(dof) {
            let frames = self.frames_unchecked(sample);
            for b in bodies {
                out.extend(planes.iter().map(|h| b.clearance(&frames[b.frame], h)));
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::robot::tests::TWO_LINK;

    const UR10: &str = include_str!("../../python/plastr/data/ur10.urdf");

    fn cube(half: f64) -> Vec<[f64; 3]> {
        (0..8)
            .map(|k| {
                let s = |bit: i32| if k & (1 << bit) == 0 { -half } else { half };
                [s(0), s(1), s(2)]
            })
            .collect()
    }

    #[test]
    fn a_body_on_the_plane_is_zero_and_one_through_it_is_its_depth() {
        let floor = HalfSpace::new([0.0, 0.0, 1.0], 0.0).unwrap();
        let b = Body::new("cube", 0, &cube(0.1), 0.0).unwrap();
        let at = |z: f64| b.clearance(&Isometry3::translation(0.3, -2.0, z), &floor);
        assert!(at(0.1).abs() < 1e-15);
        assert!((at(0.35) - 0.25).abs() < 1e-15);
        assert!((at(0.04) + 0.06).abs() < 1e-15);
        // a capsule: its end points less its radius
        let cap = Body::new("capsule", 0, &[[0.0, 0.0, 0.0], [0.0, 0.0, 0.5]], 0.05).unwrap();
        let tilted = Isometry3::new(
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
        );
        // the axis turned into -y: both ends at height 1, less the radius
        assert!((cap.clearance(&tilted, &floor) - 0.95).abs() < 1e-12);
    }

    #[test]
    fn a_half_space_is_normalised_and_bad_ones_are_refused() {
        let h = HalfSpace::new([0.0, 3.0, 4.0], 10.0).unwrap();
        assert!((h.normal() - Vector3::new(0.0, 0.6, 0.8)).norm() < 1e-15 && (h.offset() - 2.0).abs() < 1e-15);
        for (n, d) in [
            ([0.0; 3], 0.0),
            ([f64::NAN, 0.0, 1.0], 0.0),
            ([0.0, 0.0, 1.0], f64::INFINITY),
        ] {
            assert!(HalfSpace::new(n, d)
                .unwrap_err()
                .to_string()
                .contains("finite non-zero normal"));
        }
    }

    #[test]
    fn bad_bodies_and_trajectories_are_refused() {
        assert!(Body::new("b", 0, &[], 0.0)
            .unwrap_err()
            .to_string()
            .contains("\"b\" has no points"));
        let e = Body::new("b", 0, &[[0.0, f64::NAN, 0.0]], 0.0).unwrap_err().to_string();
        assert!(e.contains("point 0 is [0.0, NaN, 0.0]"), "{e}");
        assert!(Body::new("b", 0, &[[0.0; 3]], -0.1)
            .unwrap_err()
            .to_string()
            .contains("radius"));
        let c = Chain::from_urdf(TWO_LINK, "a", "d").unwrap();
        let plane = [HalfSpace::new([1.0, 0.0, 0.0], 0.0).unwrap()];
        let b = [Body::new("tip", 3, &[[0.0; 3]], 0.0).unwrap()];
        assert!(c
            .clearances(&[0.0, 0.1, 0.2], &b, &plane)
            .unwrap_err()
            .to_string()
            .contains("whole number"));
        let far = [Body::new("far", 4, &[[0.0; 3]], 0.0).unwrap()];
        let e = c.clearances(&[0.0, 0.1], &far, &plane).unwrap_err().to_string();
        assert!(
            e.contains("\"far\" is fixed in frame 4; the chain's frames are 0..=3"),
            "{e}"
        );
        let e = c
            .clearances(&[0.0, 0.1, f64::INFINITY, 0.1], &b, &plane)
            .unwrap_err()
            .to_string();
        assert!(e.contains("sample 1: joint \"j1\" value is inf"), "{e}");
        assert!(c.clearances(&[], &b, &plane).unwrap().is_empty());
    }

    #[test]
    fn the_frames_are_the_base_each_joint_and_the_tool() {
        let c = Chain::from_urdf(UR10, "base_link", "tool0").unwrap();
        let q = [0.3, -1.1, 1.2, -0.4, 0.9, 2.0];
        let frames = c.frames(&q).unwrap();
        assert_eq!(frames.len(), 8);
        assert_eq!(frames[0], Isometry3::identity());
        let tool = frames[7].inverse() * c.fk(&q).unwrap();
        assert!(tool.translation.vector.norm() < 1e-12 && tool.rotation.angle() < 1e-12);
        // the frame after joint i is the sub-chain's tip, and joint i turns it about its z
        for (i, link) in ["shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link"]
            .iter()
            .enumerate()
        {
            let sub = Chain::from_urdf(UR10, "base_link", link).unwrap();
            let d = frames[i + 1].inverse() * sub.fk(&q[..=i]).unwrap();
            assert!(
                d.translation.vector.norm() < 1e-12 && d.rotation.angle() < 1e-12,
                "{link}"
            );
        }
        assert!(c.frames(&q[..5]).is_err());
    }

    #[test]
    fn the_trajectory_clearances_are_laid_out_sample_body_plane() {
        let c = Chain::from_urdf(UR10, "base_link", "tool0").unwrap();
        let bodies = [
            Body::new("tcp", 7, &[[0.0; 3]], 0.0).unwrap(),
            Body::new("base", 0, &cube(0.05), 0.01).unwrap(),
        ];
        let planes = [
            HalfSpace::new([-1.0, 0.0, 0.0], -1.0).unwrap(),
            HalfSpace::new([0.0, 0.0, 1.0], -0.3).unwrap(),
        ];
        let q = [[0.0, -1.5, 1.5, -1.5, -1.5, 0.0], [0.4, -1.2, 1.3, -1.6, -1.5, 0.2]];
        let flat: Vec<f64> = q.iter().flatten().copied().collect();
        let got = c.clearances(&flat, &bodies, &planes).unwrap();
        assert_eq!(got.len(), 2 * 2 * 2);
        for (k, qk) in q.iter().enumerate() {
            let p = c.fk(qk).unwrap().translation.vector;
            assert!((got[k * 4] - (1.0 - p.x)).abs() < 1e-12);
            assert!((got[k * 4 + 1] - (p.z + 0.3)).abs() < 1e-12);
            assert!((got[k * 4 + 2] - (1.0 - 0.05 - 0.01)).abs() < 1e-12);
            assert!((got[k * 4 + 3] - (0.3 - 0.05 - 0.01)).abs() < 1e-12);
        }
    }

    fn point() -> impl Strategy<Value = [f64; 3]> {
        [-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0]
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 256,
            failure_persistence: crate::sim::proptest_corpus(),
            ..ProptestConfig::default()
        })]
        /// The clearance is the least signed distance of the body's points, placed by the
        /// pose, less the radius; moving the body by t along the normal adds n·t.
        #[test]
        fn the_clearance_is_the_nearest_point_and_moves_with_the_body(
            points in proptest::collection::vec(point(), 1..20),
            radius in 0.0f64..0.2,
            normal in point(), offset in -1.0f64..1.0,
            shift in point(), axis in point(), angle in -3.0f64..3.0, lift in point(),
        ) {
            prop_assume!(Vector3::from(normal).norm() > 1e-3);
            let plane = HalfSpace::new(normal, offset).unwrap();
            let body = Body::new("b", 0, &points, radius).unwrap();
            let pose = Isometry3::new(Vector3::from(shift), Vector3::from(axis).normalize() * angle);
            let brute = points
                .iter()
                .map(|p| plane.normal().dot(&(pose * Point3::from(*p)).coords) - plane.offset())
                .fold(f64::INFINITY, f64::min) - radius;
            let got = body.clearance(&pose, &plane);
            prop_assert!((got - brute).abs() < 1e-12, "{got} vs {brute}");
            let moved = Isometry3::translation(lift[0], lift[1], lift[2]) * pose;
            let want = got + plane.normal().dot(&Vector3::from(lift));
            prop_assert!((body.clearance(&moved, &plane) - want).abs() < 1e-12);
        }
    }
}
