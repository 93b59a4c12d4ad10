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

/// The default tile of a [`HeightField`], cells: 8 cells of 3 mm, 2.4 cm, a body's
/// footprint costs a few dozen lookups and counts at most a tile of plaster beside it.
pub const TILE: usize = 8;

/// A wall's plaster as a height field: heights (m, along the surface's normal) on a grid
/// of the surface frame, the bare wall (height 0) beyond it, kept as the maxima of square
/// tiles of `tile` cells so that the highest plaster under any rectangle is a few lookups.
#[derive(Debug, Clone)]
pub struct HeightField {
    /// surface-from-base: base-frame points into the surface frame.
    into_surface: Isometry3<f64>,
    origin: [f64; 2],
    /// the tiles' size, m
    size: f64,
    rows: usize,
    cols: usize,
    maxima: Vec<f64>,
}

impl HeightField {
    /// The plaster of `heights` (row-major, `rows` × `cols`, rows along y, finite) on the
    /// grid of cell size `resolution` with corner `origin`, on the surface whose pose in
    /// the base is `surface`; tiles of `tile` ≥ 1 cells.
    pub fn new(
        surface: &Isometry3<f64>,
        heights: &[f64],
        shape: [usize; 2],
        resolution: f64,
        origin: [f64; 2],
        tile: usize,
    ) -> Result<Self> {
        let [rows, cols] = shape;
        if rows == 0 || cols == 0 || heights.len() != rows * cols {
            return Err(robot_error(format!(
                "the height field needs rows x cols = {} heights, got {} for shape {shape:?}",
                rows * cols,
                heights.len()
            )));
        }
        if let Some((i, v)) = heights.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(robot_error(format!("height {i} is {v:?}; heights must be finite")));
        }
        if !(resolution.is_finite() && resolution > 0.0) || origin.iter().any(|v| !v.is_finite()) || tile == 0 {
            return Err(robot_error(format!(
                "the height field needs a finite resolution > 0, a finite origin and tile >= 1, got {resolution:?}, \
                 {origin:?}, {tile}"
            )));
        }
        let (trows, tcols) = (rows.div_ceil(tile), cols.div_ceil(tile));
        let mut maxima = vec![f64::NEG_INFINITY; trows * tcols];
        for r in 0..rows {
            for c in 0..cols {
                let m = &mut maxima[(r / tile) * tcols + c / tile];
                *m = m.max(heights[r * cols + c]);
            }
        }
        Ok(Self {
            into_surface: surface.inverse(),
            origin,
            size: resolution * tile as f64,
            rows: trows,
            cols: tcols,
            maxima,
        })
    }

    /// The highest plaster over the rectangle [x0, x1] × [y0, y1] of the surface frame: the
    /// tiles that meet it, and the bare wall (0) where it leaves the grid.
    fn highest(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> f64 {
        let to = |v: f64, o: f64| (v - o) / self.size;
        let (c0, c1) = (to(x0, self.origin[0]).floor(), to(x1, self.origin[0]).floor());
        let (r0, r1) = (to(y0, self.origin[1]).floor(), to(y1, self.origin[1]).floor());
        let (nc, nr) = (self.cols as f64, self.rows as f64);
        let outside = c0 < 0.0 || r0 < 0.0 || c1 >= nc || r1 >= nr;
        let mut h = if outside { 0.0 } else { f64::NEG_INFINITY };
        if c1 < 0.0 || r1 < 0.0 || c0 >= nc || r0 >= nr {
            return h;
        }
        let clamp = |v: f64, n: usize| v.clamp(0.0, (n - 1) as f64) as usize;
        for r in clamp(r0, self.rows)..=clamp(r1, self.rows) {
            for c in clamp(c0, self.cols)..=clamp(c1, self.cols) {
                h = h.max(self.maxima[r * self.cols + c]);
            }
        }
        h
    }

    /// A lower bound on the gap (m) between `body` at `pose` (base frame) and the plaster,
    /// certain within `reach`: the lowest point of the body above the highest plaster
    /// under it, the body's footprint on the wall grown by its radius and `reach`. Any
    /// plaster within `reach` of the body lies under that footprint, below that height,
    /// so a gap ≥ `reach` means the body is at least `reach` clear; over a flat plaster
    /// it is the exact distance to the plane.
    pub fn clearance(&self, body: &Body, pose: &Isometry3<f64>, reach: f64) -> f64 {
        let t = self.into_surface * pose;
        let (mut lo, mut x0, mut y0, mut x1, mut y1) = (
            f64::INFINITY,
            f64::INFINITY,
            f64::INFINITY,
            -f64::INFINITY,
            -f64::INFINITY,
        );
        for p in &body.points {
            let q = t * p;
            lo = lo.min(q.z);
            x0 = x0.min(q.x);
            x1 = x1.max(q.x);
            y0 = y0.min(q.y);
            y1 = y1.max(q.y);
        }
        let g = body.radius + reach.max(0.0);
        lo - body.radius - self.highest(x0 - g, y0 - g, x1 + g, y1 + g)
    }
}

impl Chain {
    /// [`HeightField::clearance`] of every body at every sample of the joint trajectory
    /// `q` (as [`Chain::clearances`]), certain within `reach`: `[sample][body]`.
    pub fn field_clearances(&self, q: &[f64], bodies: &[Body], field: &HeightField, reach: f64) -> Result<Vec<f64>> {
        self.check_trajectory(q, bodies)?;
        let mut out = Vec::with_capacity(q.len() / self.dof() * bodies.len());
        for sample in q.chunks_exact(self.dof()) {
            let frames = self.frames_unchecked(sample);
            out.extend(bodies.iter().map(|b| field.clearance(b, &frames[b.frame], reach)));
        }
        Ok(out)
    }

    fn check_trajectory(&self, q: &[f64], bodies: &[Body]) -> Result<()> {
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
        Ok(())
    }

    /// The signed clearance (m) of every body to every plane (in the base frame) at every
    /// sample of the joint trajectory `q` (row-major, `dof` values per sample): a flat
    /// vector indexed `[sample][body][plane]`.
    pub fn clearances(&self, q: &[f64], bodies: &[Body], planes: &[HalfSpace]) -> Result<Vec<f64>> {
        self.check_trajectory(q, bodies)?;
        let dof = self.dof();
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
    fn a_height_field_is_the_plane_where_flat_and_sees_the_plaster_under_a_body() {
        // the surface: the base's xy plane; a 1 m x 1 m grid of 1 cm cells, 2 mm of plaster
        let surface = Isometry3::identity();
        let (rows, cols) = (100, 100);
        let mut heights = vec![0.002; rows * cols];
        let flat = HeightField::new(&surface, &heights, [rows, cols], 0.01, [0.0, 0.0], 8).unwrap();
        let b = Body::new("cube", 0, &cube(0.05), 0.01).unwrap();
        let at = Isometry3::translation(0.5, 0.5, 0.2);
        let plane = HalfSpace::new([0.0, 0.0, 1.0], 0.002).unwrap();
        assert!((flat.clearance(&b, &at, 0.01) - b.clearance(&at, &plane)).abs() < 1e-15);
        // a pile 5 cm high right under the body lowers the gap by its height ...
        heights[50 * cols + 52] = 0.05;
        let piled = HeightField::new(&surface, &heights, [rows, cols], 0.01, [0.0, 0.0], 8).unwrap();
        assert!((piled.clearance(&b, &at, 0.01) - (0.2 - 0.05 - 0.01 - 0.05)).abs() < 1e-12);
        // ... and one far beyond the body's footprint and reach does not count
        let far = Isometry3::translation(0.1, 0.1, 0.2);
        assert!((piled.clearance(&b, &far, 0.01) - flat.clearance(&b, &far, 0.01)).abs() < 1e-15);
        // off the grid the wall is bare: its plane at 0
        let off = Isometry3::translation(3.0, 3.0, 0.2);
        assert!((piled.clearance(&b, &off, 0.01) - (0.2 - 0.05 - 0.01)).abs() < 1e-12);
        // the chain's trajectories: one value per sample and body
        let chain = Chain::from_urdf(TWO_LINK, "a", "d").unwrap();
        let got = chain
            .field_clearances(&[0.0, 0.0, 0.3, 0.1], &[b.clone()], &flat, 0.01)
            .unwrap();
        assert_eq!(got.len(), 2);
        for bad in [
            HeightField::new(&surface, &heights[1..], [rows, cols], 0.01, [0.0, 0.0], 8),
            HeightField::new(&surface, &[f64::NAN], [1, 1], 0.01, [0.0, 0.0], 8),
            HeightField::new(&surface, &heights, [rows, cols], 0.0, [0.0, 0.0], 8),
            HeightField::new(&surface, &heights, [rows, cols], 0.01, [0.0, 0.0], 0),
        ] {
            assert!(matches!(bad, Err(Error::Robot(_))));
        }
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
