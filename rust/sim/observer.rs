//! The one way a sweep's changes leave the simulator cell by cell: the update, the
//! edge spill and the simulator itself report to a [`CellObserver`], which lives here so
//! that none of them depends back on another for it.

/// Told of every cell a sweep changes, in order, with its old and new elevation: the
/// planner keeps undo logs and incremental costs this way instead of copying or
/// rescanning the grid. (Under the default model a changed cell always ends at the
/// target height; under others a cell may change twice in one sweep.)
pub trait CellObserver {
    fn changed(&mut self, index: usize, old: f64, new: f64);
}

impl CellObserver for () {
    #[inline(always)]
    fn changed(&mut self, _: usize, _: f64, _: f64) {}
}
