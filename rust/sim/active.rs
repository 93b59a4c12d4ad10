//! The cells off the target plane, kept as bit sets along both grid axes.
//!
//! Algorithm 1 does nothing to a cell at the target height (d = 0), and late in an
//! episode most of the wall is there. The simulator keeps one bit per cell, once in row
//! order and once in column order, so that a walk along either kind of grid line reads
//! 64 cells a word and visits only the cells a sweep can change: its cost follows the
//! work left.
//!
//! Every change to the grid goes through [`ActiveCells::set`] or, from the walk that
//! knows a cell's line, [`LinesMut::visit`], so a set bit means exactly a cell off the
//! plane.

use crate::sim::grid::Geometry;

#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ActiveCells {
    rows: usize,
    cols: usize,
    /// Words per grid row in `by_row`, per grid column in `by_col`.
    row_words: usize,
    col_words: usize,
    by_row: Vec<u64>,
    by_col: Vec<u64>,
    /// ⌈2⁶⁴ / cols⌉: a flat index's row as a multiply and a shift, exact for indices
    /// and column counts below 2³² (Lemire, Kaser & Kurz 2019), which `MAX_CELLS` keeps.
    inv_cols: u64,
    /// Set when the grid was changed behind the simulator's back; rebuilt before use.
    stale: bool,
}

impl ActiveCells {
    /// Bits for a grid of `g`, not yet known: [`ActiveCells::rebuild`] computes them
    /// when a walk first needs them.
    pub fn new(g: &Geometry) -> Self {
        let (row_words, col_words) = (g.cols.div_ceil(64), g.rows.div_ceil(64));
        Self {
            rows: g.rows,
            cols: g.cols,
            row_words,
            col_words,
            by_row: vec![0; g.rows * row_words],
            by_col: vec![0; g.cols * col_words],
            inv_cols: reciprocal(g.cols),
            stale: true,
        }
    }

    /// Computes every bit from `data` (the cells off `plane`).
    pub fn rebuild(&mut self, data: &[f64], plane: f64) {
        self.by_col.fill(0);
        for (r, row) in data.chunks_exact(self.cols).enumerate() {
            for (w, cells) in row.chunks(64).enumerate() {
                let mut bits = 0u64;
                for (b, &v) in cells.iter().enumerate() {
                    bits |= u64::from(v != plane) << b;
                }
                self.by_row[r * self.row_words + w] = bits;
                while bits != 0 {
                    let c = w * 64 + bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    self.by_col[c * self.col_words + r / 64] |= 1 << (r % 64);
                }
            }
        }
        self.stale = false;
    }

    /// The bits of `data` against `plane`, computed now.
    #[cfg(test)]
    pub fn of(g: &Geometry, data: &[f64], plane: f64) -> Self {
        let mut cells = Self::new(g);
        cells.rebuild(data, plane);
        cells
    }

    pub fn mark_stale(&mut self) {
        self.stale = true;
    }

    pub fn is_stale(&self) -> bool {
        self.stale
    }

    /// Row and column of a flat index.
    #[inline(always)]
    fn cell_of(&self, index: usize) -> (usize, usize) {
        cell_of(index, self.cols, self.inv_cols)
    }

    /// Sets the bits of the cell at flat `index` to `active` (nothing while the bits
    /// are stale: they are rebuilt before use).
    #[inline]
    pub fn set(&mut self, index: usize, active: bool) {
        if !self.stale {
            let (r, c) = self.cell_of(index);
            self.set_at(r, c, active);
        }
    }

    #[inline(always)]
    fn set_at(&mut self, r: usize, c: usize, active: bool) {
        let (w, b) = (r * self.row_words + c / 64, c % 64);
        self.by_row[w] = self.by_row[w] & !(1 << b) | (active as u64) << b;
        let (w, b) = (c * self.col_words + r / 64, r % 64);
        self.by_col[w] = self.by_col[w] & !(1 << b) | (active as u64) << b;
    }

    /// The bits of the lines of one kind (columns when `columns`, else rows) for a walk
    /// along them that clears cells: those lines' words, words per line, and the other
    /// kind's words and words per line.
    #[inline]
    pub fn lines_mut(&mut self, columns: bool) -> LinesMut<'_> {
        if columns {
            LinesMut {
                words: &mut self.by_col,
                per_line: self.col_words,
                cross: &mut self.by_row,
                per_cross: self.row_words,
            }
        } else {
            LinesMut {
                words: &mut self.by_row,
                per_line: self.row_words,
                cross: &mut self.by_col,
                per_cross: self.col_words,
            }
        }
    }

    /// The bits of one grid line, cell j at bit j % 64 of word j / 64.
    #[inline(always)]
    pub fn line(&self, columns: bool, line: usize) -> &[u64] {
        if columns {
            &self.by_col[line * self.col_words..(line + 1) * self.col_words]
        } else {
            &self.by_row[line * self.row_words..(line + 1) * self.row_words]
        }
    }
}

/// [`ActiveCells::lines_mut`].
pub(crate) struct LinesMut<'a> {
    words: &'a mut [u64],
    per_line: usize,
    cross: &'a mut [u64],
    per_cross: usize,
}

impl LinesMut<'_> {
    /// Hands `f` the cells in [lo, hi) of `line` that are off the plane, in ascending
    /// order, clearing those for which it returns true (now on it); returns the first
    /// such cell in [hi, limit), the one the walk meets next.
    #[inline(always)]
    pub fn visit(
        &mut self,
        line: usize,
        lo: usize,
        hi: usize,
        limit: usize,
        mut f: impl FnMut(usize) -> bool,
    ) -> Option<usize> {
        if lo >= limit {
            return None;
        }
        let (first, n) = (line * self.per_line, self.per_line);
        let words = &mut self.words[first..first + n];
        let (cw, cb) = (line / 64, 1u64 << (line % 64));
        let last = (limit - 1) / 64;
        let mut w = lo / 64;
        let mut bits = words[w] & (!0u64 << (lo % 64));
        loop {
            while bits != 0 {
                let j = w * 64 + bits.trailing_zeros() as usize;
                if j >= hi {
                    return (j < limit).then_some(j);
                }
                bits &= bits - 1;
                if f(j) {
                    words[w] &= !(1u64 << (j % 64));
                    self.cross[j * self.per_cross + cw] &= !cb;
                }
            }
            if w >= last {
                return None;
            }
            w += 1;
            bits = words[w];
        }
    }

    /// Clears the bits of cell `j` of `line`, now on the plane.
    #[inline(always)]
    pub fn clear(&mut self, line: usize, j: usize) {
        self.words[line * self.per_line + j / 64] &= !(1u64 << (j % 64));
        self.cross[j * self.per_cross + line / 64] &= !(1u64 << (line % 64));
    }

    /// The last cell off the plane in [lo, hi) of `line`.
    #[inline(always)]
    pub fn last_in(&self, line: usize, lo: usize, hi: usize) -> Option<usize> {
        last_set(&self.words[line * self.per_line..(line + 1) * self.per_line], lo, hi)
    }
}

/// ⌈2⁶⁴ / cols⌉ for `cell_of` (unused for one column).
fn reciprocal(cols: usize) -> u64 {
    if cols > 1 {
        (u64::MAX / cols as u64).wrapping_add(1)
    } else {
        0
    }
}

#[inline(always)]
fn cell_of(index: usize, cols: usize, inv_cols: u64) -> (usize, usize) {
    let row = if cols > 1 {
        ((index as u128 * inv_cols as u128) >> 64) as usize
    } else {
        index
    };
    (row, index - row * cols)
}

/// Bits [lo, hi) of a line's words: the last set one, if any.
#[inline]
pub(crate) fn last_set(words: &[u64], lo: usize, hi: usize) -> Option<usize> {
    if lo >= hi {
        return None;
    }
    let top = hi - 1;
    let mut w = top / 64;
    let mut bits = words[w] & (!0u64 >> (63 - top % 64));
    loop {
        if bits != 0 {
            let j = w * 64 + 63 - bits.leading_zeros() as usize;
            return (j >= lo).then_some(j);
        }
        if w * 64 <= lo {
            return None;
        }
        w -= 1;
        bits = words[w];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn rows_come_from_a_multiply_exactly() {
        let mut rng = Rng::new(5);
        for cols in [1usize, 2, 3, 7, 64, 433, 1000, 65_535, 1 << 20, (1 << 28) - 1] {
            let rows = ((1usize << 28) / cols).max(1);
            let inv = reciprocal(cols);
            for n in 0..2000 {
                let index = match n {
                    0 => 0,
                    1 => rows * cols - 1,
                    _ => (rng.uniform() * (rows * cols) as f64) as usize,
                };
                assert_eq!(cell_of(index, cols, inv), (index / cols, index % cols), "cols {cols}");
            }
        }
    }

    #[test]
    fn both_orders_hold_the_cells_off_the_plane_and_follow_changes() {
        let g = Geometry::new(70, 130, 0.01, [0.0, 0.0]).unwrap();
        let mut rng = Rng::new(9);
        let mut data: Vec<f64> = (0..g.cell_count())
            .map(|_| if rng.uniform() < 0.5 { 1.0 } else { rng.uniform() })
            .collect();
        let mut a = ActiveCells::of(&g, &data, 1.0);
        for _ in 0..3000 {
            let i = (rng.uniform() * g.cell_count() as f64) as usize;
            data[i] = if rng.uniform() < 0.5 { 1.0 } else { 2.0 };
            let (r, c) = (i / g.cols, i % g.cols);
            let off = data[i] != 1.0;
            match (off, rng.uniform() < 0.5) {
                // clearing as a walk does: along a row or along a column
                (false, true) => assert_eq!(a.lines_mut(false).visit(r, c, c + 1, c + 1, |j| j == c), None),
                (false, false) => assert_eq!(a.lines_mut(true).visit(c, r, r + 1, r + 1, |j| j == r), None),
                (true, _) => a.set(i, true),
            }
        }
        assert_eq!(a, ActiveCells::of(&g, &data, 1.0));
        for r in 0..g.rows {
            for c in 0..g.cols {
                let on = data[g.index(r, c)] != 1.0;
                assert_eq!(a.line(false, r)[c / 64] >> (c % 64) & 1 == 1, on);
                assert_eq!(a.line(true, c)[r / 64] >> (r % 64) & 1 == 1, on);
            }
        }
    }

    #[test]
    fn the_last_set_bit_of_a_range() {
        let mut rng = Rng::new(2);
        let words: Vec<u64> = (0..4)
            .map(|_| (rng.uniform() * 2f64.powi(63)) as u64 & rng.uniform().to_bits())
            .collect();
        let on = |j: usize| words[j / 64] >> (j % 64) & 1 == 1;
        for lo in 0..256 {
            for hi in lo..=256 {
                assert_eq!(
                    last_set(&words, lo, hi),
                    (lo..hi).rev().find(|&j| on(j)),
                    "[{lo}, {hi})"
                );
            }
        }
        assert_eq!(last_set(&[0, 0], 3, 128), None);
    }
}
