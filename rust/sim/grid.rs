//! Elevation map storage and geometry: cells <-> metres.
//!
//! A grid is row-major: row r runs along y, column c along x, and cell (r, c) has its
//! centre at `origin + ((c + 0.5)·ρ, (r + 0.5)·ρ)` with ρ the resolution.

use crate::error::{finite, positive, Error, Result};

/// Largest number of rows or columns; keeps every flat index and run bound in `u32`.
pub const MAX_SIDE: usize = 1 << 30;
/// Cells a map may hold: 2²⁸ (2 GiB of elevations), far beyond any wall at mm cells,
/// and refused before anything is allocated.
pub const MAX_CELLS: usize = 1 << 28;

/// Allowed cell sizes, metres: a micrometre to a kilometre. Outside them cell areas and
/// step counts leave floating-point range; no depth camera comes near either end.
pub const RESOLUTION_RANGE: (f64, f64) = (1e-6, 1e3);

/// Shape and placement of a grid, without its data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    pub rows: usize,
    pub cols: usize,
    /// Cell side ρ, metres.
    pub resolution: f64,
    /// Corner of cell (0, 0) (its lower-left edge, not its centre), metres.
    pub origin: [f64; 2],
}

impl Geometry {
    pub fn new(rows: usize, cols: usize, resolution: f64, origin: [f64; 2]) -> Result<Self> {
        if rows == 0 || cols == 0 {
            return Err(Error::EmptyMap { rows, cols });
        }
        if rows > MAX_SIDE || cols > MAX_SIDE || rows.saturating_mul(cols) > MAX_CELLS {
            return Err(Error::MapTooLarge {
                rows,
                cols,
                max: MAX_SIDE,
                max_cells: MAX_CELLS,
            });
        }
        positive("resolution", resolution)?;
        let (lo, hi) = RESOLUTION_RANGE;
        if !(lo..=hi).contains(&resolution) {
            return Err(Error::OutOfRange {
                name: "resolution",
                value: resolution,
                min: lo,
                max: hi,
            });
        }
        finite("origin x", origin[0])?;
        finite("origin y", origin[1])?;
        Ok(Self {
            rows,
            cols,
            resolution,
            origin,
        })
    }

    /// Number of cells.
    pub fn cell_count(&self) -> usize {
        self.rows * self.cols
    }

    pub fn index(&self, row: usize, col: usize) -> usize {
        debug_assert!(row < self.rows && col < self.cols);
        row * self.cols + col
    }

    pub fn cell_area(&self) -> f64 {
        self.resolution * self.resolution
    }

    pub fn cell_center(&self, row: usize, col: usize) -> [f64; 2] {
        [
            self.origin[0] + (col as f64 + 0.5) * self.resolution,
            self.origin[1] + (row as f64 + 0.5) * self.resolution,
        ]
    }

    /// (row, col) of the cell at flat (row-major) `index`.
    pub fn cell_of(&self, index: usize) -> (usize, usize) {
        (index / self.cols, index % self.cols)
    }

    /// The centre of the cell at flat (row-major) `index`.
    pub fn centre_of(&self, index: usize) -> [f64; 2] {
        let (row, col) = self.cell_of(index);
        self.cell_center(row, col)
    }

    /// The cell containing point (x, y), if it lies on the map.
    pub fn cell_at(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let c = ((x - self.origin[0]) / self.resolution).floor();
        let r = ((y - self.origin[1]) / self.resolution).floor();
        (c >= 0.0 && r >= 0.0 && (c as usize) < self.cols && (r as usize) < self.rows)
            .then_some((r as usize, c as usize))
    }

    /// (x0, y0, x1, y1) of the area the cells cover.
    pub fn extent(&self) -> [f64; 4] {
        [
            self.origin[0],
            self.origin[1],
            self.origin[0] + self.cols as f64 * self.resolution,
            self.origin[1] + self.rows as f64 * self.resolution,
        ]
    }
}

// ⌈x⌉ and ⌊x⌋ in integer arithmetic, clamped: x86-64's baseline has no rounding
// instruction, so `f64::ceil` is a libm call, and a float clamp plus a saturating cast
// sat on the rasteriser's critical path. `as i64` saturates for huge or infinite x,
// which the clamps make harmless.

#[inline(always)]
pub(crate) fn ceil_i(x: f64) -> i64 {
    let t = x as i64;
    t.saturating_add(i64::from((t as f64) < x))
}

#[inline(always)]
pub(crate) fn floor_i(x: f64) -> i64 {
    let t = x as i64;
    t.saturating_sub(i64::from((t as f64) > x))
}

/// ⌈x⌉ clamped into [lo, hi] (lo ≤ hi).
#[inline(always)]
pub(crate) fn ceil_in(x: f64, lo: usize, hi: usize) -> usize {
    ceil_i(x).clamp(lo as i64, hi as i64) as usize
}

/// The first cell whose centre lies at or above coordinate `v`, on an axis of `n` cells
/// of size 1 / `inv_rho` starting at `o`, plus `shift` cells, clamped to [0, n].
#[inline(always)]
pub(crate) fn first_at_or_above(v: f64, o: f64, inv_rho: f64, shift: f64, n: usize) -> usize {
    ceil_in((v - o) * inv_rho - 0.5 + shift, 0, n)
}

/// A half-open block of cells `[r0, r1) × [c0, c1)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CellRect {
    pub r0: usize,
    pub r1: usize,
    pub c0: usize,
    pub c1: usize,
}

impl CellRect {
    pub fn count(&self) -> usize {
        (self.r1 - self.r0) * (self.c1 - self.c0)
    }

    pub fn contains(&self, row: usize, col: usize) -> bool {
        (self.r0..self.r1).contains(&row) && (self.c0..self.c1).contains(&col)
    }

    /// The block row by row, top to bottom: each row's number and the flat (row-major)
    /// indices of its cells on `grid`, a contiguous range of the data.
    pub fn rows(&self, grid: &Geometry) -> impl Iterator<Item = (usize, std::ops::Range<usize>)> {
        let (c0, c1, cols) = (self.c0, self.c1, grid.cols);
        (self.r0..self.r1).map(move |r| (r, r * cols + c0..r * cols + c1))
    }
}

/// The work area: the rectangle the metrics and the planners care about, in metres, and
/// the cells whose centres lie in it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkArea {
    /// (x0, y0, x1, y1), metres, map frame.
    pub bounds: [f64; 4],
    pub cells: CellRect,
}

impl WorkArea {
    /// Validates `bounds` against the map: finite, x0 < x1, y0 < y1, inside the map's
    /// extent (to a millionth of a cell) and holding at least one cell centre.
    pub fn new(geometry: &Geometry, bounds: [f64; 4]) -> Result<Self> {
        let extent = geometry.extent();
        let bad = |reason| Error::InvalidWorkArea {
            area: bounds,
            extent,
            reason,
        };
        if bounds.iter().any(|v| !v.is_finite()) {
            return Err(bad("must be finite"));
        }
        let [x0, y0, x1, y1] = bounds;
        if !(x0 < x1 && y0 < y1) {
            return Err(bad("must have x0 < x1 and y0 < y1"));
        }
        let tol = 1e-6 * geometry.resolution;
        if x0 < extent[0] - tol || y0 < extent[1] - tol || x1 > extent[2] + tol || y1 > extent[3] + tol {
            return Err(bad("must lie inside the map"));
        }
        let [ox, oy] = geometry.origin;
        let inv = 1.0 / geometry.resolution;
        let cells = CellRect {
            c0: first_at_or_above(x0, ox, inv, 0.0, geometry.cols),
            c1: first_at_or_above(x1, ox, inv, 0.0, geometry.cols),
            r0: first_at_or_above(y0, oy, inv, 0.0, geometry.rows),
            r1: first_at_or_above(y1, oy, inv, 0.0, geometry.rows),
        };
        if cells.r0 >= cells.r1 || cells.c0 >= cells.c1 {
            return Err(bad("contains no cell centre"));
        }
        Ok(Self { bounds, cells })
    }

    /// The whole map as work area.
    pub fn whole(geometry: &Geometry) -> Self {
        Self {
            bounds: geometry.extent(),
            cells: CellRect {
                r0: 0,
                r1: geometry.rows,
                c0: 0,
                c1: geometry.cols,
            },
        }
    }

    /// Area A of the work area's cells, m².
    pub fn area(&self, geometry: &Geometry) -> f64 {
        self.cells.count() as f64 * geometry.cell_area()
    }
}

/// Plaster thickness above the bare surface (metres) on a regular grid.
///
/// Negative thickness is allowed (a measured map can dip below the surface fit); NaN and
/// infinities are not.
#[derive(Debug, Clone, PartialEq)]
pub struct ElevationMap {
    geometry: Geometry,
    data: Vec<f64>,
}

/// Largest elevation magnitude a map accepts, metres.
pub const MAX_ELEVATION: f64 = 1e3;

impl ElevationMap {
    /// A map from row-major `data` of `rows × cols` values.
    pub fn new(rows: usize, cols: usize, data: Vec<f64>, resolution: f64, origin: [f64; 2]) -> Result<Self> {
        let geometry = Geometry::new(rows, cols, resolution, origin)?;
        if data.len() != geometry.cell_count() {
            return Err(Error::ShapeMismatch {
                rows,
                cols,
                len: data.len(),
            });
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            let (row, col) = geometry.cell_of(i);
            return Err(Error::NonFiniteElevation {
                row,
                col,
                value: data[i],
            });
        }
        // plaster is mm to cm thick; beyond a kilometre it is a unit mistake, and sums of
        // such values would overflow the volume ledger
        if let Some(i) = data.iter().position(|v| v.abs() > MAX_ELEVATION) {
            let (row, col) = geometry.cell_of(i);
            return Err(Error::ElevationTooLarge {
                row,
                col,
                value: data[i],
                max: MAX_ELEVATION,
            });
        }
        Ok(Self { geometry, data })
    }

    /// A bare surface.
    pub fn zeros(rows: usize, cols: usize, resolution: f64, origin: [f64; 2]) -> Result<Self> {
        let geometry = Geometry::new(rows, cols, resolution, origin)?;
        Ok(Self {
            data: vec![0.0; geometry.cell_count()],
            geometry,
        })
    }

    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    pub fn rows(&self) -> usize {
        self.geometry.rows
    }

    pub fn cols(&self) -> usize {
        self.geometry.cols
    }

    pub fn resolution(&self) -> f64 {
        self.geometry.resolution
    }

    pub fn origin(&self) -> [f64; 2] {
        self.geometry.origin
    }

    /// Row-major thickness values, metres.
    pub fn data(&self) -> &[f64] {
        &self.data
    }

    /// Mutable access for the simulator; callers keep every value finite.
    pub(crate) fn data_mut(&mut self) -> &mut [f64] {
        &mut self.data
    }

    pub fn get(&self, row: usize, col: usize) -> Option<f64> {
        (row < self.rows() && col < self.cols()).then(|| self.data[self.geometry.index(row, col)])
    }

    /// Plaster volume over the whole map, m³.
    pub fn volume(&self) -> f64 {
        self.data.iter().sum::<f64>() * self.geometry.cell_area()
    }

    /// Plaster volume over a block of cells, m³.
    pub fn volume_in(&self, cells: &CellRect) -> f64 {
        let sum: f64 = cells
            .rows(&self.geometry)
            .map(|(_, row)| self.data[row].iter().sum::<f64>())
            .sum();
        sum * self.geometry.cell_area()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_map_too_large_error_names_both_limits() {
        let e = Geometry::new(1 << 15, 1 << 14, 0.003, [0.0, 0.0]).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "elevation map shape (32768, 16384) is too large (at most {MAX_SIDE} cells per side and {MAX_CELLS} cells in all)"
            )
        );
    }

    #[test]
    fn a_block_is_walked_row_by_row_over_contiguous_indices() {
        let g = Geometry::new(5, 7, 0.1, [0.0, 0.0]).unwrap();
        let block = CellRect {
            r0: 1,
            r1: 4,
            c0: 2,
            c1: 5,
        };
        let mut seen = vec![];
        for (r, row) in block.rows(&g) {
            for i in row {
                let (rr, c) = g.cell_of(i);
                assert_eq!((rr, g.index(rr, c)), (r, i));
                seen.push((rr, c));
            }
        }
        let expected: Vec<_> = (1..4).flat_map(|r| (2..5).map(move |c| (r, c))).collect();
        assert_eq!(seen, expected);
        assert_eq!(seen.len(), block.count());
        assert_eq!(g.centre_of(g.index(3, 4)), g.cell_center(3, 4));
    }

    #[test]
    fn cell_centres_follow_the_design_convention() {
        let g = Geometry::new(3, 4, 0.5, [1.0, 2.0]).unwrap();
        assert_eq!(g.cell_center(0, 0), [1.25, 2.25]);
        assert_eq!(g.cell_center(2, 3), [2.75, 3.25]);
        assert_eq!(g.cell_at(2.74, 3.26), Some((2, 3)));
        assert_eq!(g.cell_at(0.99, 2.5), None);
        assert_eq!(g.extent(), [1.0, 2.0, 3.0, 3.5]);
    }

    #[test]
    fn bad_maps_are_refused_with_the_value() {
        assert_eq!(
            ElevationMap::zeros(0, 3, 0.003, [0.0; 2]).unwrap_err(),
            Error::EmptyMap { rows: 0, cols: 3 }
        );
        let e = ElevationMap::new(2, 2, vec![0.0, 0.0, f64::NAN, 0.0], 0.003, [0.0; 2]).unwrap_err();
        assert!(matches!(e, Error::NonFiniteElevation { row: 1, col: 0, .. }), "{e}");
        assert!(ElevationMap::zeros(2, 2, -1.0, [0.0; 2])
            .unwrap_err()
            .to_string()
            .contains("-1"));
        assert!(ElevationMap::zeros(2, 2, f64::INFINITY, [0.0; 2]).is_err());
        assert!(ElevationMap::zeros(2, 2, 1e-300, [0.0; 2])
            .unwrap_err()
            .to_string()
            .contains("1e-300"));
        assert!(ElevationMap::zeros(2, 2, 1e4, [0.0; 2]).is_err());
        assert!(matches!(
            ElevationMap::new(2, 2, vec![0.0; 3], 0.003, [0.0; 2]),
            Err(Error::ShapeMismatch { .. })
        ));
    }

    #[test]
    fn work_area_cells_are_those_with_centres_inside() {
        // the default scene: 1.3 m x 0.9 m at 3 mm, work area inside a 0.15 m margin
        let g = Geometry::new(300, 433, 0.003, [0.0, 0.0]).unwrap();
        let w = WorkArea::new(&g, [0.15, 0.15, 1.15, 0.75]).unwrap();
        assert_eq!(
            w.cells,
            CellRect {
                r0: 50,
                r1: 250,
                c0: 50,
                c1: 383
            }
        );
        for (r, c) in [(50, 50), (249, 382)] {
            let [x, y] = g.cell_center(r, c);
            assert!((0.15..1.15).contains(&x) && (0.15..0.75).contains(&y));
        }
        let [x, _] = g.cell_center(50, 49);
        assert!(x < 0.15);
        assert!(WorkArea::new(&g, [0.15, 0.15, 1.35, 0.75])
            .unwrap_err()
            .to_string()
            .contains("inside the map"));
        assert!(WorkArea::new(&g, [0.5, 0.15, 0.4, 0.75]).is_err());
        assert!(WorkArea::new(&g, [0.1, 0.1, 0.1005, 0.2])
            .unwrap_err()
            .to_string()
            .contains("no cell"));
        assert!(WorkArea::new(&g, [f64::NAN, 0.1, 0.2, 0.2]).is_err());
    }
}
