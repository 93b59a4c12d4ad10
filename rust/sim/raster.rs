//! Swept-rectangle rasterisation: which cells a sweep touches, in which step and bin.
//!
//! The trailing edge (width w) moves its centre from `start` to `goal` in steps of ds.
//! A cell whose centre lies in the swept rectangle belongs to exactly one step (by its
//! projection s on the path: s ∈ [k·ds, (k+1)·ds)) and to one bin (by its lateral offset
//! t across the edge). The walk hands cells to a [`RunVisitor`] in step order, as *runs*
//! of consecutive cells along one grid line, so the cost is proportional to the swept
//! area and never to the size of the map.
//!
//! Lines are grid columns when the sweep runs mostly along x and rows otherwise; along
//! such a line s changes by at most ρ/√2 per cell, so a step's cells on a line form a
//! run, whose ends are found in O(1) per line. Each line keeps a cursor that only moves
//! forward, and the last step takes whatever is left on every line, which makes "every
//! cell exactly once" structural: no geometry round-off can visit a cell twice or drop
//! it.
//!
//! [`Raster::walk_active`] is the same walk for the cells off the target height alone
//! (kept by [`ActiveCells`]): a line is cut with the same arithmetic, and looked at in a
//! step only if that step's run reaches its next such cell, which it then hands to a
//! [`CellVisitor`]; so the cells come in the same order, each in the same step and bin.
//! The two walks share the steps, bands and lines (`Raster::each_step`) and the cuts
//! (`Span`); each says only what it does with a line in a step (a `LineStep`).

use crate::sim::active::{ActiveCells, LinesMut};
use crate::sim::grid::{ceil_i, first_at_or_above, floor_i, Geometry};

/// Below this, a direction component is treated as zero (s constant along a line).
const AXIS_EPS: f64 = 1e-12;

/// The rectangle swept by a trowel edge moving from `start` to `goal`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweptRect {
    start: [f64; 2],
    /// Unit direction of motion u.
    u: [f64; 2],
    /// Unit normal n = (−u_y, u_x); t is measured along it.
    n: [f64; 2],
    length: f64,
    half_width: f64,
    step: f64,
    n_steps: u64,
    bins: usize,
    bin_width: f64,
}

impl SweptRect {
    /// The rectangle, or `None` for a zero-length sweep. `width`, `step` > 0, `bins` ≥ 1.
    pub fn new(start: [f64; 2], goal: [f64; 2], width: f64, bins: usize, step: f64) -> Option<Self> {
        let d = [goal[0] - start[0], goal[1] - start[1]];
        let length = d[0].hypot(d[1]);
        if length.is_nan() || length <= 0.0 {
            return None;
        }
        let u = [d[0] / length, d[1] / length];
        Some(Self {
            start,
            u,
            n: [-u[1], u[0]],
            length,
            half_width: width / 2.0,
            step,
            // a length that is a multiple of ds up to round-off gets no sliver step
            n_steps: ((length / step - 1e-9).ceil() as u64).max(1),
            bins,
            bin_width: width / bins as f64,
        })
    }

    pub fn length(&self) -> f64 {
        self.length
    }

    pub fn n_steps(&self) -> u64 {
        self.n_steps
    }

    /// Path coordinate s and lateral coordinate t of a point.
    pub fn local(&self, p: [f64; 2]) -> (f64, f64) {
        let d = [p[0] - self.start[0], p[1] - self.start[1]];
        (d[0] * self.u[0] + d[1] * self.u[1], d[0] * self.n[0] + d[1] * self.n[1])
    }
}

/// Consecutive cells of one grid line that all belong to one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Run {
    pub step: u64,
    /// The grid line (a column when the sweep runs mostly along x, else a row) and the
    /// index along it of the run's first cell.
    pub line: usize,
    pub j0: usize,
    /// Flat index of the first cell and the flat-index stride between cells.
    pub first: usize,
    pub stride: usize,
    pub len: usize,
    /// The bin of cell j of the line is `floor(bin_origin + j·bin_step)`, clamped to
    /// the bins: a function of the cell alone, however the line is cut into runs.
    pub bin_origin: f64,
    pub bin_step: f64,
}

impl Run {
    /// Bin of the `i`-th cell of the run.
    #[inline(always)]
    pub fn bin(&self, i: usize, bins: usize) -> usize {
        bin_of(self.bin_origin, self.bin_step, self.j0 + i, bins)
    }
}

/// Bin of cell j of a line whose bin position at j = 0 is `origin`: the bin position's
/// floor, clamped to the bins (NaN: bin 0).
#[inline(always)]
fn bin_of(origin: f64, step: f64, j: usize, bins: usize) -> usize {
    // j < 2³⁰: through i64 the conversion is one instruction, and the value the same
    let x = origin + j as i64 as f64 * step;
    // clamped as floats first (no NaN survives `x > 0.0`), the truncation toward zero
    // is the floor, and the conversion needs no saturation
    let top = (bins - 1) as f64;
    let x = if x > 0.0 { x } else { 0.0 };
    let x = if x < top { x } else { top };
    // SAFETY: x is finite and within [0, bins − 1] ⊂ [0, MAX_BINS), so it fits an i32
    unsafe { x.to_int_unchecked::<i32>() as usize }
}

/// Receives a sweep's cells off the plane, in the order of [`Raster::walk`].
pub trait CellVisitor {
    /// Cell `index`, in bin `bin`; returns whether the cell is now at the plane.
    fn cell(&mut self, index: usize, bin: usize) -> bool;
    /// As [`RunVisitor::end_steps`].
    fn end_steps(&mut self, count: u64);
}

/// Receives a sweep's cells in step order.
pub trait RunVisitor {
    fn run(&mut self, run: &Run);
    /// `count` consecutive steps have been completed (steps off the map come in batches).
    /// Over one walk the counts add up to the sweep's number of steps.
    fn end_steps(&mut self, count: u64);
}

/// The part of one grid line inside the rectangle, and how far the walk has got.
#[derive(Debug, Clone, Copy)]
struct Span {
    ja: usize,
    jb: usize,
    /// Cursor: cells below it are visited (moving up from `ja`), or, when s falls along
    /// the line, cells from it up (moving down from `jb`).
    cursor: usize,
    /// Cell coordinate of the cut at step k is `k·alpha + cut0`.
    cut0: f64,
    /// Step of every cell when s is constant along the line.
    fixed: Option<u64>,
    /// Bin position at j = 0.
    bin0: f64,
    /// For [`Raster::walk_active`]: the line's next cell off the plane (the lowest at or
    /// above the cursor when ascending, the highest below it when descending), `NONE`
    /// when none is left.
    next: usize,
}

// Where step k's run ends on a line (the last step takes the rest). Both walks cut with
// these, so every line is cut at the same cells to the last bit.
impl Span {
    /// Ascending line: the run ends below the first cell with s ≥ (k+1)·ds.
    #[inline(always)]
    fn ascending_end(&self, k: u64, last: bool, alpha: f64) -> usize {
        if last {
            return self.jb;
        }
        ceil_i((k + 1) as f64 * alpha + self.cut0).clamp(self.cursor as i64, self.jb as i64) as usize
    }

    /// Descending line: the run starts at the lowest cell with s < (k+1)·ds, which lies
    /// above the cut.
    #[inline(always)]
    fn descending_start(&self, k: u64, last: bool, alpha: f64) -> usize {
        if last {
            return self.ja;
        }
        floor_i((k + 1) as f64 * alpha + self.cut0)
            .saturating_add(1)
            .clamp(self.ja as i64, self.cursor as i64) as usize
    }

    /// Line with s constant along it: all of it belongs to one step, taken in step k.
    #[inline(always)]
    fn fixed_due(&self, k: u64, last: bool) -> bool {
        last || self.fixed.is_some_and(|kf| kf <= k)
    }
}

/// The sweep in the frame of its lines: λ across lines, μ along them.
#[derive(Debug, Clone, Copy)]
struct Frame {
    columns: bool,
    /// Flat-index strides from one line to the next and along a line.
    line_stride: usize,
    stride: usize,
    n_lines: usize,
    n_along: usize,
    o_l: f64,
    o_m: f64,
    p_l: f64,
    p_m: f64,
    u_l: f64,
    u_m: f64,
    n_l: f64,
    n_m: f64,
}

impl Frame {
    fn new(rect: &SweptRect, g: &Geometry) -> Self {
        let columns = rect.u[0].abs() >= rect.u[1].abs();
        let (l, m) = if columns { (0, 1) } else { (1, 0) };
        Self {
            columns,
            line_stride: if columns { 1 } else { g.cols },
            stride: if columns { g.cols } else { 1 },
            n_lines: if columns { g.cols } else { g.rows },
            n_along: if columns { g.rows } else { g.cols },
            o_l: g.origin[l],
            o_m: g.origin[m],
            p_l: rect.start[l],
            p_m: rect.start[m],
            u_l: rect.u[l],
            u_m: rect.u[m],
            n_l: rect.n[l],
            n_m: rect.n[m],
        }
    }

    #[inline(always)]
    fn index(&self, line: usize, j: usize) -> usize {
        line * self.line_stride + j * self.stride
    }

    /// How the walk moves along this sweep's lines: up them while s grows along them,
    /// down them while it falls, or not at all when s is constant along each line.
    fn kind(&self) -> u8 {
        if self.u_m.abs() <= AXIS_EPS {
            FIXED
        } else if self.u_m > 0.0 {
            ASCENDING
        } else {
            DESCENDING
        }
    }

    fn stride(&self) -> usize {
        self.stride
    }
}

/// Reusable buffers for rasterising many sweeps without allocating.
#[derive(Debug, Clone, Default)]
pub struct Rasterizer {
    spans: Vec<Span>,
}

/// A sweep rasterised onto one grid, ready to be walked once.
pub struct Raster<'a> {
    rect: SweptRect,
    frame: Frame,
    resolution: f64,
    /// Line index of `spans[0]`.
    line0: usize,
    spans: &'a mut [Span],
    /// Lines [live0, live1) hold every non-empty span (all of them until
    /// [`Raster::scan_footprint`] trims the flat ends).
    live: (usize, usize),
    /// Steps that may hold cells; outside them the sweep is off the map.
    k_lo: u64,
    k_hi: u64,
    cells: usize,
    /// Cells off the plane, as [`Raster::scan_active`] counted them.
    active: usize,
}

impl Rasterizer {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn prepare<'a>(&'a mut self, rect: &SweptRect, g: &Geometry) -> Raster<'a> {
        let f = Frame::new(rect, g);
        let rho = g.resolution;
        let inv_rho = 1.0 / rho;
        let hw = rect.half_width;
        let len = rect.length;

        // lines that can meet the rectangle: its λ-extent, one line of slack each side
        let lam_lo = f.p_l + (len * f.u_l).min(0.0) - hw * f.n_l.abs();
        let lam_hi = f.p_l + (len * f.u_l).max(0.0) + hw * f.n_l.abs();
        let line0 = first_at_or_above(lam_lo, f.o_l, inv_rho, -1.0, f.n_lines);
        let line1 = first_at_or_above(lam_hi, f.o_l, inv_rho, 1.0, f.n_lines).max(line0);

        let last_step = (rect.n_steps - 1) as usize;
        let inv_step = 1.0 / rect.step;
        let step_of = |s: f64| floor_i(s * inv_step).clamp(0, last_step as i64) as u64;
        let bin_scale = 1.0 / rect.bin_width;
        // |n_m| >= 1/sqrt(2): the lateral limits always bound the line
        let inv_n_m = 1.0 / f.n_m;
        let along_s = f.kind() != FIXED;
        let inv_u_m = if along_s { 1.0 / f.u_m } else { 0.0 };
        let descending = f.kind() == DESCENDING;
        let (mut k_lo, mut k_hi, mut cells) = (u64::MAX, 0u64, 0usize);

        self.spans.clear();
        for line in line0..line1 {
            let dl = f.o_l + (line as f64 + 0.5) * rho - f.p_l;
            let (sl, tl) = (dl * f.u_l, dl * f.n_l);
            let (a, b) = ((-hw - tl) * inv_n_m, (hw - tl) * inv_n_m);
            let (mut m_lo, mut m_hi) = (a.min(b), a.max(b));
            let mut fixed = None;
            let mut cut0 = 0.0;
            if along_s {
                let (a, b) = (-sl * inv_u_m, (len - sl) * inv_u_m);
                m_lo = m_lo.max(a.min(b));
                m_hi = m_hi.min(a.max(b));
                cut0 = ((-sl * inv_u_m) + f.p_m - f.o_m) * inv_rho - 0.5;
            } else if (0.0..len).contains(&sl) {
                fixed = Some(step_of(sl));
            } else {
                m_hi = m_lo; // s is outside [0, L) along the whole line
            }
            let ja = first_at_or_above(m_lo + f.p_m, f.o_m, inv_rho, 0.0, f.n_along);
            let jb = first_at_or_above(m_hi + f.p_m, f.o_m, inv_rho, 0.0, f.n_along).max(ja);
            let bin0 = (tl + (f.o_m + 0.5 * rho - f.p_m) * f.n_m + hw) * bin_scale;
            self.spans.push(Span {
                ja,
                jb,
                cursor: if descending { jb } else { ja },
                cut0,
                fixed,
                bin0,
                next: NONE,
            });
            if jb > ja {
                cells += jb - ja;
                let s_at = |j: usize| sl + (f.o_m + (j as f64 + 0.5) * rho - f.p_m) * f.u_m;
                let (k0, k1) = match fixed {
                    Some(k) => (k, k),
                    None => (step_of(s_at(ja)), step_of(s_at(jb - 1))),
                };
                k_lo = k_lo.min(k0.min(k1));
                k_hi = k_hi.max(k0.max(k1));
            }
        }
        if cells > 0 {
            // round-off in the end-cell steps is at most one step: widen by one
            k_lo = k_lo.saturating_sub(1);
            k_hi = (k_hi + 1).min(rect.n_steps - 1);
        }
        let live = (line0, line1);
        Raster {
            rect: *rect,
            frame: f,
            resolution: rho,
            line0,
            spans: &mut self.spans,
            live,
            k_lo,
            k_hi,
            cells,
            active: cells,
        }
    }
}

impl Raster<'_> {
    /// Number of cells the sweep touches on the map.
    pub fn cell_count(&self) -> usize {
        self.cells
    }

    /// How many of them lie off the plane, once [`Raster::scan_active`] has counted.
    pub fn active_count(&self) -> usize {
        self.active
    }

    /// Whether the walk's lines are grid columns (else rows), as in [`Run::line`].
    pub fn columns(&self) -> bool {
        self.frame.columns
    }

    /// Highest value of `data` (the map's cells) in the footprint, if any cell is on it.
    ///
    /// As it reads the cells anyway, it also drops from the walk each line's leading and
    /// trailing cells that lie exactly at `plane`, the target height: Algorithm 1 does
    /// nothing to them (d = 0), and on a trowelled wall they are most of the footprint.
    /// [`Raster::cell_count`] still counts them.
    pub fn scan_footprint(&mut self, data: &[f64], plane: f64) -> Option<f64> {
        let f = self.frame;
        let stride = f.stride();
        let descending = f.kind() == DESCENDING;
        // four running maxima: one would make this a chain of dependent max latencies
        let mut best = [f64::NEG_INFINITY; 4];
        let mut flat = false;
        for (k, s) in self.spans.iter_mut().enumerate() {
            let at = |j: usize| data[f.index(self.line0 + k, j)];
            let (mut ja, mut jb) = (s.ja, s.jb);
            while ja < jb && at(ja) == plane {
                ja += 1;
            }
            while jb > ja && at(jb - 1) == plane {
                jb -= 1;
            }
            flat |= (ja, jb) != (s.ja, s.jb);
            (s.ja, s.jb) = (ja, jb);
            s.cursor = if descending { jb } else { ja };
            if jb > ja {
                let line = &data[f.index(self.line0 + k, ja)..];
                let n = jb - ja;
                let mut j = 0;
                while j + 4 <= n {
                    for (q, b) in best.iter_mut().enumerate() {
                        let v = line[(j + q) * stride];
                        *b = if v > *b { v } else { *b };
                    }
                    j += 4;
                }
                for j in j..n {
                    let v = line[j * stride];
                    best[0] = if v > best[0] { v } else { best[0] };
                }
            }
        }
        if flat {
            best[0] = best[0].max(plane);
        }
        self.trim_to_live_lines();
        (self.cells > 0).then(|| best.iter().fold(f64::NEG_INFINITY, |m, &v| if v > m { v } else { m }))
    }

    /// After a scan: the walks look only at the lines from the first to the last that
    /// still hold cells.
    fn trim_to_live_lines(&mut self) {
        let live = |s: &Span| s.jb > s.ja;
        let first = self.spans.iter().position(live).unwrap_or(self.spans.len());
        let last = self.spans.iter().rposition(live).map_or(first, |i| i + 1);
        self.live = (self.line0 + first, self.line0 + last);
    }

    /// Hands every cell to `v` once, in step order; see the module docs.
    pub fn walk<V: RunVisitor>(&mut self, v: &mut V) {
        let (alpha, bin_step) = self.line_steps();
        let f = self.frame;
        // one loop per kind of line, so the per-line work has no direction branches
        match f.kind() {
            ASCENDING => self.each_step(&mut Runs::<V, ASCENDING> { v, f, alpha, bin_step }),
            DESCENDING => self.each_step(&mut Runs::<V, DESCENDING> { v, f, alpha, bin_step }),
            _ => self.each_step(&mut Runs::<V, FIXED> { v, f, alpha, bin_step }),
        }
    }

    /// The steps of both walks: each step's band of lines in turn, then the step's end,
    /// with the steps off the map in batches; `l` does what a walk does on a line.
    #[inline(always)]
    fn each_step<L: LineStep>(&mut self, l: &mut L) {
        let n = self.rect.n_steps;
        if self.cells == 0 {
            l.end_steps(n);
            return;
        }
        let (k_lo, k_hi, line0) = (self.k_lo, self.k_hi, self.line0);
        if k_lo > 0 {
            l.end_steps(k_lo);
        }
        for k in k_lo..=k_hi {
            let last = k == k_hi;
            let (a, b) = self.band(k);
            for line in a..b {
                l.line(k, last, line, &mut self.spans[line - line0]);
            }
            l.end_steps(1);
        }
        if k_hi + 1 < n {
            l.end_steps(n - 1 - k_hi);
        }
    }

    /// The lines the band of step k can reach, one line of slack each side; the last
    /// step takes every line's remainder.
    #[inline(always)]
    fn band(&self, k: u64) -> (usize, usize) {
        let (f, r) = (self.frame, self.rect);
        let (live0, live1) = self.live;
        if k == self.k_hi {
            return (live0, live1);
        }
        let inv_rho = 1.0 / self.resolution;
        let hw_l = r.half_width * f.n_l.abs();
        let (s0, s1) = (k as f64 * r.step * f.u_l, (k + 1) as f64 * r.step * f.u_l);
        let lo = f.p_l + s0.min(s1) - hw_l;
        let hi = f.p_l + s0.max(s1) + hw_l;
        let a = first_at_or_above(lo, f.o_l, inv_rho, -1.0, f.n_lines).clamp(live0, live1);
        (a, first_at_or_above(hi, f.o_l, inv_rho, 1.0, f.n_lines).clamp(a, live1))
    }

    /// Cells per step along a line (`alpha`, 0 when s is constant along it) and the
    /// bin step per cell along a line.
    fn line_steps(&self) -> (f64, f64) {
        let (f, r, rho) = (self.frame, self.rect, self.resolution);
        let alpha = if f.kind() == FIXED { 0.0 } else { r.step / (f.u_m * rho) };
        (alpha, rho * f.n_m / r.bin_width)
    }

    /// [`Raster::scan_footprint`] for [`Raster::walk_active`]: the highest value of
    /// `data` in the footprint, if any cell is on it, read from the cells off `plane`
    /// alone (`active`). Trims each line to its first and last of them, the first one
    /// the walk will meet.
    pub(crate) fn scan_active(&mut self, active: &ActiveCells, data: &[f64], plane: f64) -> Option<f64> {
        let f = self.frame;
        let kind = f.kind();
        // two running maxima, so consecutive cells do not wait on each other
        let (mut best0, mut best1) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        let mut flat = false;
        self.active = 0;
        for (n, s) in self.spans.iter_mut().enumerate() {
            let line = self.line0 + n;
            s.next = NONE;
            if s.jb <= s.ja {
                continue;
            }
            let (mut count, mut first, mut last) = (0, usize::MAX, 0);
            let words = active.line(f.columns, line);
            for w in s.ja / 64..=(s.jb - 1) / 64 {
                let mut bits = words[w];
                if w == s.ja / 64 {
                    bits &= !0u64 << (s.ja % 64);
                }
                if w == (s.jb - 1) / 64 {
                    bits &= !0u64 >> (63 - (s.jb - 1) % 64);
                }
                if bits == 0 {
                    continue;
                }
                count += bits.count_ones() as usize;
                first = first.min(w * 64 + bits.trailing_zeros() as usize);
                last = w * 64 + 63 - bits.leading_zeros() as usize;
                let at = f.index(line, w * 64);
                while bits != 0 {
                    let v = data[at + bits.trailing_zeros() as usize * f.stride];
                    bits &= bits - 1;
                    best0 = if v > best0 { v } else { best0 };
                    if bits == 0 {
                        break;
                    }
                    let v = data[at + bits.trailing_zeros() as usize * f.stride];
                    bits &= bits - 1;
                    best1 = if v > best1 { v } else { best1 };
                }
            }
            flat |= count < s.jb - s.ja;
            self.active += count;
            if count == 0 {
                s.jb = s.ja;
                continue;
            }
            (s.ja, s.jb) = (first, last + 1);
            (s.cursor, s.next) = if kind == DESCENDING {
                (last + 1, last)
            } else {
                (first, first)
            };
        }
        if flat {
            best0 = best0.max(plane);
        }
        self.trim_to_live_lines();
        (self.cells > 0).then(|| if best1 > best0 { best1 } else { best0 })
    }

    /// [`Raster::walk`] after [`Raster::scan_active`]: hands `v` the cells off the
    /// plane alone, in the same order, and clears in `active` those `v` leaves on the
    /// plane. A line is looked at only in the steps that hold one of its cells off it.
    pub(crate) fn walk_active<V: CellVisitor>(&mut self, active: &mut ActiveCells, v: &mut V) {
        let lines = active.lines_mut(self.frame.columns);
        match self.frame.kind() {
            ASCENDING => self.walk_active_lines::<V, ASCENDING>(lines, v),
            DESCENDING => self.walk_active_lines::<V, DESCENDING>(lines, v),
            _ => self.walk_active_lines::<V, FIXED>(lines, v),
        }
    }

    fn walk_active_lines<V: CellVisitor, const KIND: u8>(&mut self, lines: LinesMut, v: &mut V) {
        let (alpha, bin_step) = self.line_steps();
        let (f, bins) = (self.frame, self.rect.bins);
        self.each_step(&mut ActiveRuns::<V, KIND> {
            v,
            lines,
            f,
            alpha,
            bin_step,
            bins,
        });
    }
}

/// What a walk does with a line in a step, the one part in which the two walks differ;
/// [`Raster::each_step`] does the rest for both.
trait LineStep {
    /// Step `k` (`last`: the last that holds cells) on `line`, whose span is `s`.
    fn line(&mut self, k: u64, last: bool, line: usize, s: &mut Span);
    fn end_steps(&mut self, count: u64);
}

/// [`Raster::walk`] on lines of kind `KIND`: each step's run of a line to a [`RunVisitor`].
struct Runs<'v, V, const KIND: u8> {
    v: &'v mut V,
    f: Frame,
    alpha: f64,
    bin_step: f64,
}

impl<V: RunVisitor, const KIND: u8> LineStep for Runs<'_, V, KIND> {
    #[inline(always)]
    fn line(&mut self, k: u64, last: bool, line: usize, s: &mut Span) {
        let (j0, j1) = match KIND {
            ASCENDING => {
                let end = s.ascending_end(k, last, self.alpha);
                (std::mem::replace(&mut s.cursor, end), end)
            }
            DESCENDING => {
                let start = s.descending_start(k, last, self.alpha);
                (start, std::mem::replace(&mut s.cursor, start))
            }
            _ if s.fixed_due(k, last) => (std::mem::replace(&mut s.cursor, s.jb), s.jb),
            _ => return,
        };
        if j1 > j0 {
            self.v.run(&Run {
                step: k,
                line,
                j0,
                first: self.f.index(line, j0),
                stride: self.f.stride,
                len: j1 - j0,
                bin_origin: s.bin0,
                bin_step: self.bin_step,
            });
        }
    }

    #[inline(always)]
    fn end_steps(&mut self, count: u64) {
        self.v.end_steps(count);
    }
}

/// [`Raster::walk_active`] on lines of kind `KIND`: of each step's run of a line, the
/// cells off the plane to a [`CellVisitor`].
struct ActiveRuns<'v, 'a, V, const KIND: u8> {
    v: &'v mut V,
    lines: LinesMut<'a>,
    f: Frame,
    alpha: f64,
    bin_step: f64,
    bins: usize,
}

impl<V: CellVisitor, const KIND: u8> LineStep for ActiveRuns<'_, '_, V, KIND> {
    #[inline(always)]
    fn line(&mut self, k: u64, last: bool, line: usize, s: &mut Span) {
        if s.next == NONE {
            return;
        }
        // the run `Runs` takes in this step; it reaches the next cell off the plane or
        // the line waits for a later step
        let (lo, hi) = match KIND {
            ASCENDING => {
                let end = s.ascending_end(k, last, self.alpha);
                if end <= s.next {
                    return;
                }
                (s.next, end)
            }
            DESCENDING => {
                let start = s.descending_start(k, last, self.alpha);
                if start > s.next {
                    return;
                }
                (start, s.cursor)
            }
            _ => {
                if !s.fixed_due(k, last) {
                    return;
                }
                (s.next, s.jb)
            }
        };
        let (f, bins, bin_step) = (self.f, self.bins, self.bin_step);
        let (base, bin0) = (f.index(line, 0), s.bin0);
        let v = &mut *self.v;
        let cell = |j: usize| v.cell(base + j * f.stride, bin_of(bin0, bin_step, j, bins));
        let next = if KIND == DESCENDING {
            self.lines.visit(line, lo, hi, hi, cell);
            s.cursor = lo;
            self.lines.last_in(line, s.ja, lo)
        } else {
            s.cursor = hi;
            self.lines.visit(line, lo, hi, s.jb, cell)
        };
        s.next = next.unwrap_or(NONE);
    }

    #[inline(always)]
    fn end_steps(&mut self, count: u64) {
        self.v.end_steps(count);
    }
}

/// [`Span::next`] when a line has no cell left off the plane.
const NONE: usize = usize::MAX;

const ASCENDING: u8 = 0;
const DESCENDING: u8 = 1;
const FIXED: u8 = 2;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Records what a walk hands out.
    struct Collect {
        bins: usize,
        cells: Vec<(u64, usize, usize)>,
        steps_done: u64,
    }

    impl Default for Collect {
        fn default() -> Self {
            Self {
                bins: BINS,
                cells: vec![],
                steps_done: 0,
            }
        }
    }

    impl RunVisitor for Collect {
        fn run(&mut self, run: &Run) {
            for i in 0..run.len {
                self.cells
                    .push((run.step, run.first + i * run.stride, run.bin(i, self.bins)));
            }
        }
        fn end_steps(&mut self, count: u64) {
            self.steps_done += count;
        }
    }

    const W: f64 = 0.23;
    const BINS: usize = 5;

    fn check(g: &Geometry, start: [f64; 2], goal: [f64; 2], ds: f64) {
        let rect = SweptRect::new(start, goal, W, BINS, ds).unwrap();
        let mut rz = Rasterizer::new();
        let mut raster = rz.prepare(&rect, g);
        let count = raster.cell_count();
        let mut c = Collect::default();
        raster.walk(&mut c);
        let ctx = format!("sweep {start:?} -> {goal:?}, ds {ds}");
        assert_eq!(c.steps_done, rect.n_steps(), "{ctx}");
        assert_eq!(c.cells.len(), count, "{ctx}");
        let mut seen = vec![false; g.cell_count()];
        let eps = 1e-9;
        let (hw, bw) = (W / 2.0, W / BINS as f64);
        let mut last_step = 0;
        for &(k, idx, bin) in &c.cells {
            assert!(!seen[idx], "{ctx}: cell {idx} visited twice");
            seen[idx] = true;
            assert!(k >= last_step, "{ctx}: step {k} after step {last_step}");
            last_step = k;
            let (s, t) = rect.local(g.centre_of(idx));
            assert!(
                s >= -eps && s < rect.length() + eps && t.abs() <= hw + eps,
                "{ctx}: cell outside, s {s} t {t}"
            );
            let (kk, bb) = (k as f64, bin as f64);
            let last = k + 1 == rect.n_steps();
            assert!(
                s >= kk * ds - eps && (last || s < (kk + 1.0) * ds + eps),
                "{ctx}: s {s} in step {k}"
            );
            assert!(
                t + hw >= bb * bw - eps && t + hw < (bb + 1.0) * bw + eps,
                "{ctx}: t {t} in bin {bin}"
            );
        }
        // completeness: every cell clearly inside is visited
        for r in 0..g.rows {
            for col in 0..g.cols {
                let (s, t) = rect.local(g.cell_center(r, col));
                if s > eps && s < rect.length() - eps && t.abs() < hw - eps {
                    assert!(
                        seen[g.index(r, col)],
                        "{ctx}: cell ({r}, {col}) inside but not visited, s {s} t {t}"
                    );
                }
            }
        }
    }

    #[test]
    fn every_swept_cell_once_in_step_order() {
        let g = Geometry::new(70, 90, 0.01, [-0.2, 0.3]).unwrap();
        let mut rng = Rng::new(11);
        let [x0, y0, x1, y1] = g.extent();
        for n in 0..400 {
            // inside, partly off the map, and exactly along the axes and diagonals
            let p = |rng: &mut Rng| [rng.range(x0 - 0.2, x1 + 0.2), rng.range(y0 - 0.2, y1 + 0.2)];
            let start = p(&mut rng);
            let goal = match n % 5 {
                0 => [start[0] + rng.range(-0.5, 0.5), start[1]],
                1 => [start[0], start[1] + rng.range(-0.5, 0.5)],
                2 => {
                    let d = rng.range(-0.5, 0.5);
                    [start[0] + d, start[1] + d]
                }
                3 => [start[0] + rng.range(-0.02, 0.02), start[1] + rng.range(-0.02, 0.02)],
                _ => p(&mut rng),
            };
            if goal == start {
                continue;
            }
            let ds = [0.01, 0.004, 0.023][n % 3];
            check(&g, start, goal, ds);
        }
    }

    #[test]
    fn axis_aligned_sweep_visits_the_expected_block() {
        // edge 0.23 m wide centred on y = 0.503 moving +x from x = 0.1 to 0.4 on 1 cm cells
        let g = Geometry::new(100, 100, 0.01, [0.0, 0.0]).unwrap();
        let rect = SweptRect::new([0.1, 0.503], [0.4, 0.503], W, BINS, 0.01).unwrap();
        let mut rz = Rasterizer::new();
        let mut raster = rz.prepare(&rect, &g);
        let mut c = Collect::default();
        raster.walk(&mut c);
        // columns 10..40 (centres 0.105..0.395), rows 39..62 (centres 0.395..0.615)
        assert_eq!(c.cells.len(), 30 * 23);
        for &(k, idx, bin) in &c.cells {
            let (r, col) = (idx / 100, idx % 100);
            assert!((10..40).contains(&col) && (39..62).contains(&r), "({r}, {col})");
            assert_eq!(k as usize, col - 10);
            // t = y - 0.503 (normal is +y for motion along +x)
            let t = g.cell_center(r, col)[1] - 0.503;
            assert_eq!(bin, ((t + W / 2.0) / (W / 5.0)).floor() as usize);
        }
    }

    #[test]
    fn trimming_flat_ends_keeps_every_other_cell_in_its_step_and_bin() {
        // the default scene's grid and trowel, many cells exactly on the plane, and
        // sweeps along round coordinates (work-area edges, as PLASTR's projection makes
        // them), where a cell can sit on a bin boundary to the last bit
        let g = Geometry::new(300, 433, 0.003, [0.0, 0.0]).unwrap();
        let (w, bins) = (0.28, 16);
        let mut rng = Rng::new(21);
        let plane = 0.5;
        let data: Vec<f64> = (0..g.cell_count())
            .map(|_| if rng.uniform() < 0.6 { plane } else { rng.uniform() })
            .collect();
        let mut rz = Rasterizer::new();
        let round = |v: f64| (v * 20.0).round() / 20.0;
        for n in 0..400 {
            let start = [rng.range(0.1, 1.2), rng.range(0.1, 0.8)];
            let goal = match n % 4 {
                0 => [round(start[0]), 0.75],
                1 => [1.15, round(start[1])],
                2 => [start[0], rng.range(0.1, 0.8)],
                _ => [rng.range(0.1, 1.2), start[1]],
            };
            let start = if n % 4 == 0 {
                [goal[0], start[1]]
            } else if n % 4 == 1 {
                [start[0], goal[1]]
            } else {
                start
            };
            let Some(rect) = SweptRect::new(start, goal, w, bins, 0.003) else {
                continue;
            };
            let mut whole = Collect {
                bins,
                ..Collect::default()
            };
            rz.prepare(&rect, &g).walk(&mut whole);
            let mut trimmed = Collect {
                bins,
                ..Collect::default()
            };
            let mut r = rz.prepare(&rect, &g);
            let max = r.scan_footprint(&data, plane);
            r.walk(&mut trimmed);
            let want: Vec<_> = whole.cells.iter().filter(|c| data[c.1] != plane).cloned().collect();
            let got: Vec<_> = trimmed.cells.iter().filter(|c| data[c.1] != plane).cloned().collect();
            assert_eq!(got, want, "sweep {start:?} -> {goal:?}");
            assert_eq!(trimmed.steps_done, rect.n_steps());
            let true_max = whole.cells.iter().map(|c| data[c.1]).fold(f64::NEG_INFINITY, f64::max);
            assert_eq!(max, (!whole.cells.is_empty()).then_some(true_max));
        }
    }

    #[test]
    fn a_sweep_off_the_map_visits_nothing_but_counts_its_steps() {
        let g = Geometry::new(10, 10, 0.01, [0.0, 0.0]).unwrap();
        let rect = SweptRect::new([5.0, 5.0], [6.0, 5.5], W, BINS, 0.01).unwrap();
        let mut rz = Rasterizer::new();
        let mut raster = rz.prepare(&rect, &g);
        let mut c = Collect::default();
        raster.walk(&mut c);
        assert!(c.cells.is_empty());
        assert_eq!(c.steps_done, rect.n_steps());
        assert!(SweptRect::new([1.0, 1.0], [1.0, 1.0], W, BINS, 0.01).is_none());
    }
}
