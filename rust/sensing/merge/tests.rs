use super::*;
use crate::rng::Rng;
use crate::sensing::{render_depth, CameraModel};
use nalgebra::{Translation3, UnitQuaternion};
use proptest::prelude::*;

/// A wall of gentle bumps, metres.
fn truth(x: f64, y: f64) -> f64 {
    0.004 + 0.002 * (7.0 * x).sin() * (5.0 * y).cos() + 0.001 * (13.0 * x + 3.0 * y).sin()
}

/// A scan over `window` of `grid` seeing `truth` plus `plane` with noise `sd`.
fn scan(grid: &Geometry, window: CellRect, plane: [f64; 3], sd: f64, rng: &mut Rng) -> ScanCells {
    let mut height = Vec::new();
    for (r, cells) in window.rows(grid) {
        for i in cells {
            let [x, y] = grid.cell_center(r, i % grid.cols);
            height.push(truth(x, y) + plane_at(&plane, x, y) + sd * rng.normal());
        }
    }
    let n = height.len();
    ScanCells::new(grid, window, height, vec![sd.max(1e-4); n]).unwrap()
}

fn rect(r0: usize, r1: usize, c0: usize, c1: usize) -> CellRect {
    CellRect { r0, r1, c0, c1 }
}

fn grid() -> Geometry {
    Geometry::new(60, 90, 0.01, [0.0, 0.0]).unwrap()
}

fn rms_error(g: &Geometry, m: &Merged) -> f64 {
    let (mut s, mut n) = (0.0, 0);
    for (i, h) in m.height.iter().enumerate() {
        if h.is_finite() {
            let [x, y] = g.cell_center(i / g.cols, i % g.cols);
            s += (h - truth(x, y)).powi(2);
            n += 1;
        }
    }
    (s / n as f64).sqrt()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Fusing copies of one scan gives that scan back, each cell seen by every copy,
    /// nothing removed and nothing spread; cells it did not see stay NaN.
    #[test]
    fn identical_scans_fuse_to_that_scan(
        rows in 3usize..20, cols in 3usize..20, copies in 1usize..5, seed in 0u64..1000,
        holes in 0.0f64..0.5,
    ) {
        let g = Geometry::new(rows + 2, cols + 3, 0.01, [0.1, -0.2]).unwrap();
        let w = rect(1, rows + 1, 2, cols + 2);
        let mut rng = Rng::new(seed);
        let height: Vec<f64> = (0..w.count())
            .map(|_| if rng.uniform() < holes { f64::NAN } else { 0.003 + 0.002 * rng.normal() })
            .collect();
        prop_assume!(height.iter().any(|h| h.is_finite()));
        let sigma: Vec<f64> = (0..w.count()).map(|_| 1e-4 + 1e-3 * rng.uniform()).collect();
        let one = ScanCells::new(&g, w, height.clone(), sigma).unwrap();
        let merged = fuse(&g, &vec![one; copies], &MergeParams::default()).unwrap();
        for p in &merged.planes {
            prop_assert!(p.iter().all(|v| v.abs() < 1e-12), "{p:?}");
        }
        let mut k = 0;
        for r in 0..g.rows {
            for c in 0..g.cols {
                let i = g.index(r, c);
                let given = if w.contains(r, c) { k += 1; height[k - 1] } else { f64::NAN };
                if given.is_finite() {
                    prop_assert!((merged.height[i] - given).abs() < 1e-12);
                    prop_assert_eq!(merged.count[i] as usize, copies);
                    prop_assert!(merged.spread[i] < 1e-12);
                } else {
                    prop_assert!(merged.height[i].is_nan() && merged.spread[i].is_nan());
                    prop_assert_eq!(merged.count[i], 0);
                }
            }
        }
    }
}

#[test]
fn a_known_offset_and_tilt_is_recovered_within_the_noise() {
    let g = grid();
    let mut rng = Rng::new(7);
    let sd = 1e-4;
    // three scans in a row, each overlapping the next by 0.2 m: the tilt across the
    // overlap (along x, 0.2 m wide) is known to ~7e-5, the one along it (0.6 m) to ~2e-5
    let windows = [rect(0, 60, 0, 40), rect(0, 60, 20, 70), rect(0, 60, 50, 90)];
    let added = [0.0012, 0.0009, -0.0007]; // 1.2 mm, and tilts of ~0.05°
    let planes = [[0.0; 3], added, [0.0; 3]];
    let scans: Vec<ScanCells> = windows
        .iter()
        .zip(planes)
        .map(|(w, p)| scan(&g, *w, p, sd, &mut rng))
        .collect();
    let first = MergeParams {
        reference: Some(0),
        ..MergeParams::default()
    };
    let m = fuse(&g, &scans, &first).unwrap();
    assert_eq!(m.planes[0], [0.0; 3]);
    // the middle scan's plane, seen over its overlaps: within a few noise-widths
    let [cx, cy] = scans[1].centre(&g);
    let err = plane_at(&m.planes[1], cx, cy) - plane_at(&added, cx, cy);
    assert!(err.abs() < 6e-5, "offset off by {err}");
    assert!(
        (m.planes[1][1] - added[1]).abs() < 3e-4 && (m.planes[1][2] - added[2]).abs() < 1e-4,
        "{:?}",
        m.planes
    );
    assert!(
        m.planes[2][1].abs() < 4e-4 && m.planes[2][2].abs() < 1.5e-4,
        "{:?}",
        m.planes[2]
    );
    // the mean gauge: the same planes, less their mean
    let mean = fuse(&g, &scans, &MergeParams::default()).unwrap();
    for k in 0..3 {
        let all: f64 = m.planes.iter().map(|p| plane_at(p, cx, cy)).sum();
        let d = plane_at(&mean.planes[k], cx, cy) - (plane_at(&m.planes[k], cx, cy) - all / 3.0);
        assert!(d.abs() < 1e-6, "{k}: {d}");
    }
    let sum: f64 = (0..3).map(|k| plane_at(&mean.planes[k], 0.3, 0.2)).sum();
    assert!(sum.abs() < 1e-12);
    // aligned, the map is as good as its noise; as registered it is not
    let plain = fuse(&g, &scans, &MergeParams { align: false, ..first }).unwrap();
    let (aligned, registered) = (rms_error(&g, &m), rms_error(&g, &plain));
    assert!(
        aligned < 2.0 * sd && registered > 3.0 * aligned,
        "{aligned} {registered}"
    );
}

#[test]
fn an_outlier_patch_is_rejected() {
    let g = grid();
    let mut rng = Rng::new(11);
    let sd = 2e-4;
    let w = rect(5, 55, 10, 80);
    let mut scans: Vec<ScanCells> = (0..3).map(|_| scan(&g, w, [0.0; 3], sd, &mut rng)).collect();
    // something in front of the wall in one scan: 8 mm proud over 10 x 10 cells
    let wcols = w.c1 - w.c0;
    for r in 20..30 {
        for c in 30..40 {
            scans[2].height[(r - w.r0) * wcols + c - w.c0] += 0.008;
        }
    }
    let m = fuse(&g, &scans, &MergeParams::default()).unwrap();
    let mut twos = 0;
    for r in 20..30 {
        for c in 30..40 {
            let i = g.index(r, c);
            let [x, y] = g.cell_center(r, c);
            // the patch never; a good one now and then (3σ of a difference)
            assert!(m.count[i] <= 2);
            twos += (m.count[i] == 2) as usize;
            assert!((m.height[i] - truth(x, y)).abs() < 5.0 * sd);
        }
    }
    assert!(twos >= 95, "{twos}");
    assert!(m.planes.iter().flatten().all(|v| v.abs() < 1e-4), "{:?}", m.planes);
    assert!(rms_error(&g, &m) < sd);
    // without rejection the patch is averaged in
    let all = fuse(
        &g,
        &scans,
        &MergeParams {
            k: f64::INFINITY,
            ..MergeParams::default()
        },
    )
    .unwrap();
    assert_eq!(all.count[g.index(25, 35)], 3);
    assert!(all.spread[g.index(25, 35)] > 0.003);
}

#[test]
fn unseen_cells_stay_nan_and_the_map_fills_them() {
    let g = grid();
    let mut rng = Rng::new(3);
    let scans = [
        scan(&g, rect(0, 30, 0, 40), [0.0; 3], 1e-4, &mut rng),
        scan(&g, rect(30, 60, 50, 90), [0.0; 3], 1e-4, &mut rng),
    ];
    let m = fuse(&g, &scans, &MergeParams::default()).unwrap();
    let unseen = m.count.iter().filter(|&&c| c == 0).count();
    assert_eq!(unseen, g.rows * g.cols - 30 * 40 - 30 * 40);
    assert!(m.count.iter().zip(&m.height).all(|(&c, h)| (c == 0) == h.is_nan()));
    // two scans that share no cell: each is its own group, nothing to remove
    assert_eq!(m.planes, vec![[0.0; 3]; 2]);
    let map = m.elevation_map(&g).unwrap();
    assert!(map.data().iter().all(|v| v.is_finite()));
    assert_eq!(map.data()[g.index(5, 5)], m.height[g.index(5, 5)]);
}

#[test]
fn two_disagreeing_scans_keep_both_but_a_better_one_wins() {
    let g = Geometry::new(1, 1, 0.01, [0.0, 0.0]).unwrap();
    let cell = |h: f64, s: f64| ScanCells::new(&g, rect(0, 1, 0, 1), vec![h], vec![s]).unwrap();
    let p = MergeParams {
        align: false,
        ..MergeParams::default()
    };
    let m = fuse(&g, &[cell(0.0, 1e-4), cell(0.01, 1e-4)], &p).unwrap();
    assert_eq!((m.count[0], m.height[0]), (2, 0.005));
    assert!((m.spread[0] - 0.005).abs() < 1e-12);
    // three times the weight: its value is the weighted median, the other is rejected
    let m = fuse(&g, &[cell(0.0, 1e-4), cell(0.01, 1.7e-4)], &p).unwrap();
    assert_eq!((m.count[0], m.height[0], m.spread[0]), (1, 0.0, 0.0));
    assert!((m.sigma[0] - 1e-4).abs() < 1e-15);
}

#[test]
fn a_flat_wall_seen_by_two_cameras_is_ingested_with_its_noise() {
    let c = CameraModel::new(250.0, 250.0, 79.5, 59.5, 160, 120, &[]).unwrap();
    let g = Geometry::new(80, 120, 0.01, [0.0, 0.0]).unwrap();
    let wall = ElevationMap::new(80, 120, vec![0.005; 80 * 120], 0.01, [0.0, 0.0]).unwrap();
    let looking = |x: f64, distance: f64, tilt: f64| {
        Isometry3::from_parts(
            Translation3::new(x, 0.4, distance),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, tilt, 0.0),
        )
    };
    let noise = DepthNoise {
        sigma: 6.5e-4,
        quantum: 1e-3,
        ..DepthNoise::NONE
    };
    let mut scans = Vec::new();
    for (k, pose) in [looking(0.4, 0.9, 0.0), looking(0.8, 1.3, 0.2)].iter().enumerate() {
        let depth = render_depth(
            &c,
            pose,
            &wall,
            &DepthNoise {
                seed: k as u64,
                ..noise
            },
        )
        .unwrap();
        scans.push(Scan {
            seen: Seen::Depth(depth, c.clone()),
            wall_from_camera: *pose,
        });
    }
    let points = |s: &Scan| match &s.seen {
        Seen::Depth(d, c) => crate::sensing::depth_to_points(d, c, &Isometry3::identity()).unwrap(),
        Seen::Points(p) => p.clone(),
    };
    let square = ingest(&points(&scans[0]), &scans[0].wall_from_camera, &g, &noise).unwrap();
    // square to the wall: |d_z| = 1, so σ² = (σ_d² + q²/12)/n, n ≈ 7.8 pixels a cell at 0.9 m
    let mid = square.height.len() / 2 + (square.window.c1 - square.window.c0) / 2;
    let n = (0.01f64 * 250.0 / 0.895).powi(2);
    let expected = (noise.pixel_variance() / n).sqrt();
    assert!(
        (square.sigma[mid] / expected - 1.0).abs() < 0.35,
        "{} vs {expected}",
        square.sigma[mid]
    );
    assert!((square.height[mid] - 0.005).abs() < 5.0 * expected);
    // 1.3 m away and tilted 0.2 rad: fewer pixels a cell, σ ∝ range·√(cos incidence / cos off-axis)
    let far = ingest(&points(&scans[1]), &scans[1].wall_from_camera, &g, &noise).unwrap();
    let median_sigma = |s: &ScanCells| {
        let mut v: Vec<f64> = s.sigma.iter().cloned().filter(|v| v.is_finite()).collect();
        median(&mut v)
    };
    let ratio = median_sigma(&far) / median_sigma(&square);
    assert!(ratio > 1.25 && ratio < 1.7, "{ratio}");
    let m = merge(&scans, &g, &noise, &MergeParams::default()).unwrap();
    let covered: Vec<f64> = m.height.iter().cloned().filter(|v| v.is_finite()).collect();
    let rms = (covered.iter().map(|h| (h - 0.005).powi(2)).sum::<f64>() / covered.len() as f64).sqrt();
    assert!(rms < 1.5 * expected, "{rms}");
    // what the merge refuses, by name
    let e = |r: Result<Merged>| r.unwrap_err().to_string();
    assert!(e(merge(&[], &g, &noise, &MergeParams::default())).contains("scans"));
    for (p, name) in [
        (
            MergeParams {
                k: 0.0,
                ..MergeParams::default()
            },
            "k",
        ),
        (
            MergeParams {
                k: f64::NAN,
                ..MergeParams::default()
            },
            "k",
        ),
        (
            MergeParams {
                iterations: 0,
                ..MergeParams::default()
            },
            "iterations",
        ),
        (
            MergeParams {
                reference: Some(2),
                ..MergeParams::default()
            },
            "reference",
        ),
    ] {
        assert!(e(merge(&scans, &g, &noise, &p)).starts_with(name), "{name}");
    }
    let off = Scan {
        wall_from_camera: Isometry3::translation(5.0, 0.0, 0.9),
        ..scans[1].clone()
    };
    let bad = vec![scans[0].clone(), off];
    assert!(e(merge(&bad, &g, &noise, &MergeParams::default())).starts_with("scan 1: no point"));
    // points give the same as their depth image
    let as_points: Vec<Scan> = scans
        .iter()
        .map(|s| Scan {
            seen: Seen::Points(points(s)),
            ..s.clone()
        })
        .collect();
    let again = merge(&as_points, &g, &noise, &MergeParams::default()).unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert!(bits(&again.height) == bits(&m.height) && again.count == m.count && again.planes == m.planes);
    let short = Scan {
        seen: Seen::Depth(vec![0.9; 5], c.clone()),
        ..scans[0].clone()
    };
    assert!(e(merge(&[short], &g, &noise, &MergeParams::default())).starts_with("scan 0: depth image has 5 pixels"));
    assert!(e(merge(&scans, &g, &DepthNoise::NONE, &MergeParams::default())).contains("noise"));
    let small = Geometry::new(10, 10, 0.01, [0.0, 0.0]).unwrap();
    assert!(fuse(&small, std::slice::from_ref(&square), &MergeParams::default()).is_err());
    assert!(ScanCells::new(&g, rect(0, 1, 0, 2), vec![0.0, f64::INFINITY], vec![1e-3; 2]).is_err());
    assert!(ScanCells::new(&g, rect(0, 1, 0, 2), vec![0.0, 0.0], vec![1e-3, 0.0]).is_err());
    assert!(ScanCells::new(&g, rect(0, 1, 0, 2), vec![0.0], vec![1e-3]).is_err());
    assert!(ScanCells::new(&g, rect(0, 81, 0, 2), vec![0.0; 162], vec![1e-3; 162]).is_err());
}
