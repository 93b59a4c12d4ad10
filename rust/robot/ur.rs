//! Closed-form inverse kinematics of UR-type arms.
//!
//! A chain is UR-type when it is six revolute joints whose axes, at zero, have a UR
//! arm's geometry: axis 1 ⟂ axis 2 and intersecting it, axes 2, 3, 4 parallel, axis 5 ⟂
//! axis 4 and intersecting it, axis 6 ⟂ axis 5 and intersecting it. Its standard DH
//! parameters (d1, a2, a3, d4, d5, d6 with α = π/2, 0, 0, π/2, −π/2, 0) are then read off
//! the axis lines, together with the fixed transforms between the URDF's base and tip
//! and the DH frames 0 and 6, and each joint's sign and zero offset; the result is
//! accepted only if the DH model reproduces the chain's forward kinematics at several
//! joint vectors. The solver gives the 8 analytic branches: shoulder (θ1), wrist (θ5)
//! and elbow (θ3), each sign of the two square roots.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::Chain;
use crate::rng::Rng;

/// Relative tolerance of the geometry tests (directions, intersections).
const GEOMETRY_TOLERANCE: f64 = 1e-9;
/// Below this |sin θ5| the wrist is singular: θ6 is taken from the nearby joints.
const WRIST_SINGULAR: f64 = 1e-9;

#[derive(Debug, Clone, PartialEq)]
pub struct UrGeometry {
    pub d1: f64,
    pub a2: f64,
    pub a3: f64,
    pub d4: f64,
    pub d5: f64,
    pub d6: f64,
    /// Chain base from DH frame 0, and DH frame 6 from the chain's tip (tool included).
    base: Isometry3<f64>,
    tip: Isometry3<f64>,
    /// θ_dh = sign·q + offset per joint.
    sign: [f64; 6],
    offset: [f64; 6],
}

const ALPHA: [f64; 6] = [FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, -FRAC_PI_2, 0.0];

fn dh(theta: f64, d: f64, a: f64, alpha: f64) -> Isometry3<f64> {
    Isometry3::rotation(Vector3::z() * theta)
        * Isometry3::translation(a, 0.0, d)
        * Isometry3::rotation(Vector3::x() * alpha)
}

/// Closest points of two lines (p + s·u, q + t·v) and their distance; `None` when parallel.
fn closest(p: &Vector3<f64>, u: &Vector3<f64>, q: &Vector3<f64>, v: &Vector3<f64>) -> Option<(Vector3<f64>, f64)> {
    let w = p - q;
    let (b, d, e) = (u.dot(v), u.dot(&w), v.dot(&w));
    let den = 1.0 - b * b;
    if den < 1e-12 {
        return None;
    }
    let s = (b * e - d) / den;
    let t = (e - b * d) / den;
    let (a, c) = (p + u * s, q + v * t);
    Some(((a + c) / 2.0, (a - c).norm()))
}

/// Angle from `a` to `b` about unit `z` (both ⟂ z).
fn angle(a: &Vector3<f64>, b: &Vector3<f64>, z: &Vector3<f64>) -> f64 {
    a.cross(b).dot(z).atan2(a.dot(b))
}

fn frame(x: &Vector3<f64>, z: &Vector3<f64>, origin: &Vector3<f64>) -> Isometry3<f64> {
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[*x, z.cross(x), *z]));
    Isometry3::from_parts(Translation3::from(*origin), UnitQuaternion::from_rotation_matrix(&rot))
}

impl UrGeometry {
    fn params(&self) -> [(f64, f64); 6] {
        [
            (self.d1, 0.0),
            (0.0, self.a2),
            (0.0, self.a3),
            (self.d4, 0.0),
            (self.d5, 0.0),
            (self.d6, 0.0),
        ]
    }

    /// DH frame 6 in DH frame 0 for DH angles `theta`.
    fn dh_fk(&self, theta: &[f64; 6]) -> Isometry3<f64> {
        let p = self.params();
        (0..6).fold(Isometry3::identity(), |t, i| t * dh(theta[i], p[i].0, p[i].1, ALPHA[i]))
    }

    fn to_dh(&self, q: &[f64]) -> [f64; 6] {
        std::array::from_fn(|i| self.sign[i] * q[i] + self.offset[i])
    }

    /// The UR geometry of `chain`, or `None` when it has another one.
    pub fn recognise(chain: &Chain) -> Option<Self> {
        if chain.dof() != 6 || chain.joints.iter().any(|j| !j.is_revolute()) {
            return None;
        }
        let zero = [0.0; 6];
        let (axes, tip) = chain.axes(&zero);
        let scale = 1.0 + axes.iter().map(|(_, o)| o.norm()).sum::<f64>() + tip.translation.vector.norm();
        let tol = GEOMETRY_TOLERANCE * scale;
        let mut sign = [1.0; 6];
        let (p, mut z): (Vec<Vector3<f64>>, Vec<Vector3<f64>>) = axes.iter().map(|(z, o)| (*o, z.normalize())).unzip();
        for i in [2, 3] {
            // the parallel axes must point the same way as axis 2
            if z[i].dot(&z[1]) < 0.0 {
                sign[i] = -1.0;
                z[i] = -z[i];
            }
        }
        let perpendicular = |a: usize, b: usize| z[a].dot(&z[b]).abs() < GEOMETRY_TOLERANCE;
        let parallel = |a: usize, b: usize| z[a].cross(&z[b]).norm() < GEOMETRY_TOLERANCE;
        if !(perpendicular(0, 1) && parallel(1, 2) && parallel(1, 3) && perpendicular(3, 4) && perpendicular(4, 5)) {
            return None;
        }
        let meet = |a: usize, b: usize| {
            closest(&p[a], &z[a], &p[b], &z[b])
                .filter(|(_, d)| *d < tol)
                .map(|(m, _)| m)
        };
        let o1 = meet(0, 1)?;
        let o4 = meet(3, 4)?;
        let o5 = meet(4, 5)?;
        // frame 0 on axis 1, level with the chain's base origin; frame 1 at the shoulder
        let o0 = p[0] - z[0] * p[0].dot(&z[0]);
        let d1 = (o1 - o0).dot(&z[0]);
        let x1 = z[0].cross(&z[1]).normalize();
        let x0 = x1;
        // parallel axes: the common normal through the previous origin
        let foot = |o: &Vector3<f64>, i: usize| p[i] + z[i] * (o - p[i]).dot(&z[i]);
        let o2 = foot(&o1, 2);
        let a2 = (o2 - o1).norm();
        let o3 = foot(&o2, 3);
        let a3 = (o3 - o2).norm();
        if a2 < tol || a3 < tol {
            return None;
        }
        let x2 = (o2 - o1) / a2;
        let x3 = (o3 - o2) / a3;
        let x4 = z[3].cross(&z[4]).normalize();
        let x5 = z[5].cross(&z[4]).normalize();
        let d4 = (o4 - o3).dot(&z[3]);
        let d5 = (o5 - o4).dot(&z[4]);
        let d6 = (tip.translation.vector - o5).dot(&z[5]);
        let offset = [
            0.0,
            angle(&x1, &x2, &z[1]),
            angle(&x2, &x3, &z[2]),
            angle(&x3, &x4, &z[3]),
            angle(&x4, &x5, &z[4]),
            0.0,
        ];
        let base = frame(&x0, &z[0], &o0);
        let f6 = frame(&x5, &z[5], &(o5 + z[5] * d6));
        let geometry = Self {
            d1,
            a2,
            a3,
            d4,
            d5,
            d6,
            base,
            tip: f6.inverse() * tip,
            sign,
            offset,
        };
        // accept only what reproduces the chain's kinematics
        let mut rng = Rng::keyed(&[0x07]);
        for _ in 0..8 {
            let q: Vec<f64> = (0..6).map(|_| rng.range(-PI, PI)).collect();
            let (dp, dr) = super::pose_error(&chain.fk_unchecked(&q), &geometry.fk(&q));
            if dp.norm() > tol || dr.norm() > GEOMETRY_TOLERANCE * 10.0 {
                return None;
            }
        }
        Some(geometry)
    }

    /// Chain-base-from-tip pose through the DH model (for the recognition check).
    fn fk(&self, q: &[f64]) -> Isometry3<f64> {
        self.base * self.dh_fk(&self.to_dh(q)) * self.tip
    }

    /// The analytic solutions for `target` (chain base from tip), as joint vectors of the
    /// chain, not yet unwrapped into the limits or checked; `near` fixes θ6 at a wrist
    /// singularity.
    pub fn solve(&self, target: &Isometry3<f64>, near: &[f64]) -> Vec<Vec<f64>> {
        let t06 = self.base.inverse() * target * self.tip.inverse();
        let r06 = t06.rotation.to_rotation_matrix();
        let z6 = r06.matrix().column(2).into_owned();
        let p06 = t06.translation.vector;
        let p05 = p06 - z6 * self.d6;
        let near_dh = self.to_dh(near);
        let mut out = Vec::new();
        // θ1: the shoulder plane is offset by d4 from axis 1
        let r = p05.x.hypot(p05.y);
        if r < self.d4.abs() * (1.0 - 1e-9) || r == 0.0 {
            return out;
        }
        let psi = p05.y.atan2(p05.x);
        let delta = (self.d4 / r).clamp(-1.0, 1.0).asin();
        for theta1 in [psi + delta, psi + PI - delta] {
            let (s1, c1) = theta1.sin_cos();
            let z1 = Vector3::new(s1, -c1, 0.0);
            // θ5: the angle between axis 6 and the parallel axes; atan2 of the cross
            // product's length keeps it accurate near the wrist singularity, where
            // acos would turn rounding into 1e-8 rad and θ6 into noise
            let theta5 = z6.cross(&z1).norm().atan2(z6.dot(&z1));
            for theta5 in [theta5, -theta5] {
                let s5 = theta5.sin();
                let w = r06.inverse() * z1; // the parallel axes' direction in frame 6
                let theta6 = if s5.abs() < WRIST_SINGULAR {
                    near_dh[5]
                } else {
                    (-w.y / s5).atan2(w.x / s5)
                };
                let t01 = dh(theta1, self.d1, 0.0, ALPHA[0]);
                let t45 = dh(theta5, self.d5, 0.0, ALPHA[4]);
                let t56 = dh(theta6, self.d6, 0.0, ALPHA[5]);
                let t14 = t01.inverse() * t06 * t56.inverse() * t45.inverse();
                let p14 = t14.translation.vector;
                // the planar elbow: frame 3's origin is d4 below frame 4's along the axes
                let (px, py) = (p14.x, p14.y);
                let c3 = (px * px + py * py - self.a2 * self.a2 - self.a3 * self.a3) / (2.0 * self.a2 * self.a3);
                // beyond reach; a little past ±1 is rounding at the straight elbow (the
                // forward check after unwrapping rejects what is really out of reach)
                if c3.abs() > 1.0 + 1e-6 {
                    continue;
                }
                let c3 = c3.clamp(-1.0, 1.0);
                let r14 = t14.rotation.to_rotation_matrix();
                let phi = r14[(1, 0)].atan2(r14[(0, 0)]);
                for theta3 in [c3.acos(), -c3.acos()] {
                    let theta2 = py.atan2(px) - (self.a3 * theta3.sin()).atan2(self.a2 + self.a3 * theta3.cos());
                    let theta4 = phi - theta2 - theta3;
                    let theta = [theta1, theta2, theta3, theta4, theta5, theta6];
                    out.push((0..6).map(|i| (theta[i] - self.offset[i]) * self.sign[i]).collect());
                }
            }
        }
        out
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The UR10 description shipped with the Python package.
    pub const UR10: &str = include_str!("../../python/plastr/data/ur10.urdf");

    fn ur10() -> Chain {
        Chain::from_urdf(UR10, "base_link", "tool0").unwrap()
    }

    #[test]
    fn the_ur10_geometry_is_recognised_with_its_dh_parameters() {
        let c = ur10();
        let g = c.ur.as_ref().expect("UR geometry");
        let got = [g.d1, g.a2.abs(), g.a3.abs(), g.d4, g.d5, g.d6];
        let want = [0.1273, 0.612, 0.5723, 0.163941, 0.1157, 0.0922];
        for (a, b) in got.iter().zip(want) {
            assert!((a - b).abs() < 1e-9, "{got:?}");
        }
        // base_link is DH frame 0 and tool0 DH frame 6, with no joint offsets
        assert!(g.base.translation.vector.norm() < 1e-12 && g.base.rotation.angle() < 1e-12);
        assert!(g.tip.translation.vector.norm() < 1e-12 && g.tip.rotation.angle() < 1e-9);
    }

    #[test]
    fn ik_round_trips_on_all_branches() {
        let c = ur10();
        let mut rng = Rng::keyed(&[42]);
        for _ in 0..300 {
            let q: Vec<f64> = (0..6).map(|_| rng.range(-PI, PI)).collect();
            let target = c.fk(&q).unwrap();
            let sols = c.ik(&target, Some(&q)).unwrap();
            assert!(!sols.is_empty());
            // the nearest solution is the joint vector itself
            let err: f64 = sols[0].iter().zip(&q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(err < 1e-6, "{q:?} -> {:?}", sols[0]);
            for s in &sols {
                let (dp, dr) = crate::robot::pose_error(&target, &c.fk(s).unwrap());
                assert!(dp.norm() < 1e-6 && dr.norm() < 1e-6);
            }
        }
    }

    #[test]
    fn a_generic_pose_has_eight_solutions_and_singular_ones_are_solved() {
        let c = ur10();
        let q = [0.3, -1.2, 1.4, -0.8, 1.1, 0.4];
        assert_eq!(c.ik(&c.fk(&q).unwrap(), Some(&q)).unwrap().len(), 8);
        // wrist singular (θ5 = 0), elbow straight (θ3 = 0), and both
        for q in [
            [0.3, -1.2, 1.4, -0.8, 0.0, 0.4],
            [0.3, -1.2, 0.0, -0.8, 1.1, 0.4],
            [0.0, -FRAC_PI_2, 0.0, -FRAC_PI_2, 0.0, 0.0],
        ] {
            let target = c.fk(&q).unwrap();
            let sols = c.ik(&target, Some(&q)).unwrap();
            assert!(!sols.is_empty(), "{q:?}");
            let (dp, dr) = crate::robot::pose_error(&target, &c.fk(&sols[0]).unwrap());
            assert!(dp.norm() < 1e-6 && dr.norm() < 1e-6);
        }
    }

    #[test]
    fn a_tool_and_a_reversed_axis_keep_the_closed_form() {
        let urdf = UR10.to_string();
        // flip the elbow's axis: the solver must take the sign into account
        let flipped = {
            let i = urdf.find("elbow_joint").unwrap();
            let j = i + urdf[i..].find(r#"<axis xyz="0 0 1"/>"#).unwrap();
            format!(
                "{}{}{}",
                &urdf[..j],
                r#"<axis xyz="0 0 -1"/>"#,
                &urdf[j + r#"<axis xyz="0 0 1"/>"#.len()..]
            )
        };
        let c = Chain::from_urdf(&flipped, "base_link", "tool0").unwrap();
        let tool = Isometry3::from_parts(
            Translation3::new(0.0, -0.06, 0.15),
            UnitQuaternion::from_euler_angles(0.0, PI, 0.0),
        );
        let c = c.with_tool(tool);
        assert!(c.is_ur());
        let q = [0.2, -1.0, 1.2, -1.4, -1.3, 0.5];
        let sols = c.ik(&c.fk(&q).unwrap(), Some(&q)).unwrap();
        assert!(sols[0].iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-6));
    }

    #[test]
    fn unreachable_poses_have_no_solution() {
        let c = ur10();
        assert!(c.ik(&Isometry3::translation(3.0, 0.0, 0.0), None).unwrap().is_empty());
    }
}
