//! Plaster the trowel cannot make or unmake: what a part of the wall lacks or holds
//! beyond its target plane ([`Balance`]), the plaster an operator adds where asked
//! ([`top_up`]), and the blade emptied into the bucket (`Simulator::empty_blade`). A
//! blade only moves plaster; where a region holds less than its target asks, no sweep
//! fills it, and where it holds more than it can spread, only scraping it off does.

use crate::error::{count_within, finite, within, Error, Result};
use crate::rng::Rng;
use crate::scenario::FAMILY_AREA;
use crate::sim::grid::{ElevationMap, MAX_ELEVATION};
use crate::sim::scene::DEFAULT_NU;

/// What trowelling may lose, m³ per m² of wall: eq. 3's ν over the paper's work area
/// (the default ν, 100 cm³, over 0.6 m²), which its target plane sets aside.
pub const LOSS_ALLOWANCE: f64 = DEFAULT_NU / FAMILY_AREA;

/// The least load worth a trip to the bucket, m³ (10 cm³: a few seconds of the arm's
/// time against plaster a sweep could still place).
pub const MIN_RECOVERY: f64 = 10e-6;

/// What trowelling `area` m² of wall may lose, m³ ([`LOSS_ALLOWANCE`] × the area).
pub fn loss_allowance(area: f64) -> Result<f64> {
    Ok(LOSS_ALLOWANCE * within("area", finite("area", area)?, 0.0, f64::MAX)?)
}

/// The one rule for emptying the blade into the bucket, on the robot and in the wall's
/// simulation alike: the blade holds `load` ≥ [`MIN_RECOVERY`], and the region whose
/// [`Balance`] is `balance` (against the plane) still holds its loss allowance over what
/// its low cells lack without the load (`spare ≥ allowance`). Below that, the load is
/// plaster the region may yet need.
pub fn empties_blade(load: f64, balance: Balance, allowance: f64) -> bool {
    load >= MIN_RECOVERY && balance.spare() >= allowance
}

/// How far an operator's top-up lands from the share asked of each cell, as a fraction
/// of it (each cell's share × max(0, 1 + spread·N(0, 1)), then scaled so the volume is
/// the one asked): plaster thrown from a hawk and laid with a trowel lands roughly where
/// a plasterer aims, not cell by cell. An assumption: the paper adds no plaster.
pub const TOP_UP_SPREAD: f64 = 0.5;

/// Largest top-up spread accepted: beyond it the operator throws plaster at random.
pub const MAX_TOP_UP_SPREAD: f64 = 5.0;

/// Plaster below and above a band about the target plane on a set of cells, m³:
/// `below` is what filling every cell under the band to its lower edge takes, `above`
/// what scraping every cell over it to its upper edge gives (a band of no width: to
/// the plane; of the completed tolerance: what the failing cells lack and hold).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Balance {
    pub below: f64,
    pub above: f64,
}

impl Balance {
    /// What the cells hold beyond filling their own low cells (negative: what they lack).
    pub fn spare(&self) -> f64 {
        self.above - self.below
    }
}

fn check_mask(map: &ElevationMap, mask: &[bool]) -> Result<()> {
    let cells = map.data().len();
    count_within("mask cells", mask.len(), cells, cells)?;
    Ok(())
}

/// The [`Balance`] of the cells of `mask` (row-major over the map) against the band
/// `tolerance` metres either side of the plane at `target` metres.
pub fn balance(map: &ElevationMap, mask: &[bool], target: f64, tolerance: f64) -> Result<Balance> {
    check_mask(map, mask)?;
    within("tolerance", finite("tolerance", tolerance)?, 0.0, MAX_ELEVATION)?;
    let area = map.geometry().cell_area();
    let (lo, hi) = (target - tolerance, target + tolerance);
    let (mut below, mut above) = (0.0, 0.0);
    for (&g, _) in map.data().iter().zip(mask).filter(|(_, &m)| m) {
        if g < lo {
            below += lo - g;
        } else if g > hi {
            above += g - hi;
        }
    }
    Ok(Balance {
        below: below * area,
        above: above * area,
    })
}

/// An operator's top-up of `volume` m³ on the cells of `mask` below the plane at
/// `target`: each cell's share is its deficit's, off by `spread` (see
/// [`TOP_UP_SPREAD`]), drawn from `rng`; the heights added, per cell index. Every
/// cell asked is low, so the plaster lands where the wall lacks it; an error where
/// no cell of the mask is below the plane.
pub fn top_up(
    map: &ElevationMap,
    mask: &[bool],
    target: f64,
    volume: f64,
    spread: f64,
    rng: &mut Rng,
) -> Result<Vec<(usize, f64)>> {
    check_mask(map, mask)?;
    within("top-up volume", finite("top-up volume", volume)?, 0.0, f64::MAX)?;
    within(
        "top-up spread",
        finite("top-up spread", spread)?,
        0.0,
        MAX_TOP_UP_SPREAD,
    )?;
    let low: Vec<(usize, f64)> = map
        .data()
        .iter()
        .zip(mask)
        .enumerate()
        .filter(|(_, (&g, &m))| m && g < target)
        .map(|(i, (&g, _))| (i, target - g))
        .collect();
    if volume == 0.0 {
        return Ok(Vec::new());
    }
    // one draw per low cell, in index order, whatever the spread: the same key gives
    // the same cells the same luck
    let weights: Vec<f64> = low
        .iter()
        .map(|&(_, d)| d * (1.0 + spread * rng.normal()).max(0.0))
        .collect();
    let mut sum: f64 = weights.iter().sum();
    let weights = if sum > 0.0 {
        weights
    } else {
        // every draw fell below zero (a tiny mask, a wide spread): the deficits themselves
        sum = low.iter().map(|&(_, d)| d).sum();
        low.iter().map(|&(_, d)| d).collect()
    };
    if !(sum > 0.0) {
        return Err(Error::TooFew {
            name: "cells of the top-up's mask below the target",
            value: 0,
            min: 1,
        });
    }
    let area = map.geometry().cell_area();
    let added: Vec<(usize, f64)> = low
        .iter()
        .zip(weights)
        .map(|(&(i, _), w)| (i, volume * w / sum / area))
        .collect();
    // the grid's own bound on a height, which keeps the ledger finite
    let data = map.data();
    if let Some(&(i, h)) = added.iter().find(|&&(i, h)| !(data[i] + h <= MAX_ELEVATION)) {
        return Err(Error::OutOfRange {
            name: "a cell's height after the top-up",
            value: data[i] + h,
            min: -MAX_ELEVATION,
            max: MAX_ELEVATION,
        });
    }
    Ok(added)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map() -> ElevationMap {
        // 0.01 m cells; heights 0, 1, ..., 11 mm
        let data: Vec<f64> = (0..12).map(|i| i as f64 * 1e-3).collect();
        ElevationMap::new(3, 4, data, 0.01, [0.0, 0.0]).unwrap()
    }

    #[test]
    fn the_balance_counts_each_side_of_the_plane() {
        let m = map();
        let all = vec![true; 12];
        let b = balance(&m, &all, 5.5e-3, 0.0).unwrap();
        // below: 5.5 + 4.5 + ... + 0.5 = 18 mm; above the same, by symmetry
        assert!((b.below - 18e-3 * 1e-4).abs() < 1e-15);
        assert!((b.above - 18e-3 * 1e-4).abs() < 1e-15);
        assert!(b.spare().abs() < 1e-15);
        let mut first = vec![false; 12];
        first[0] = true;
        assert_eq!(balance(&m, &first, 5.5e-3, 0.0).unwrap().above, 0.0);
        // beyond a 2 mm band: below 3.5 + 2.5 + 1.5 + 0.5 mm, above the same
        let t = balance(&m, &all, 5.5e-3, 2e-3).unwrap();
        assert!((t.below - 8e-3 * 1e-4).abs() < 1e-15 && (t.above - 8e-3 * 1e-4).abs() < 1e-15);
        assert!(balance(&m, &[true; 3], 0.0, 0.0).is_err(), "a mask of the wrong size");
        assert!(balance(&m, &all, 0.0, -1e-3).is_err(), "a negative band");
    }

    #[test]
    fn the_blade_is_emptied_only_with_a_load_worth_it_where_the_region_can_spare_it() {
        let b = Balance {
            below: 1e-6,
            above: 31e-6,
        };
        // spare 30 cm³ against an allowance of 20: a 10 cm³ load goes, a smaller one not
        assert!(empties_blade(MIN_RECOVERY, b, 20e-6));
        assert!(!empties_blade(MIN_RECOVERY * 0.999, b, 20e-6));
        // a region that needs what it holds keeps the load, at the edge it is emptied
        assert!(!empties_blade(1.0, b, 30.001e-6));
        assert!(empties_blade(1.0, b, b.spare()));
        assert!(!empties_blade(f64::NAN, b, 0.0), "no load that is not a number");
        // the paper's work area: its 0.6 m² may lose the default ν
        assert!((loss_allowance(FAMILY_AREA).unwrap() - DEFAULT_NU).abs() < 1e-18);
        for bad in [-1.0, f64::NAN, f64::INFINITY] {
            assert!(loss_allowance(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_top_up_adds_the_volume_asked_on_low_cells_only() {
        let m = map();
        let mut mask = vec![true; 12];
        mask[1] = false;
        for spread in [0.0, TOP_UP_SPREAD, MAX_TOP_UP_SPREAD] {
            let added = top_up(&m, &mask, 5.5e-3, 2e-7, spread, &mut Rng::new(3)).unwrap();
            let total: f64 = added.iter().map(|&(_, h)| h * 1e-4).sum();
            assert!((total - 2e-7).abs() < 1e-20, "{spread}: {total}");
            assert!(added.iter().all(|&(i, h)| i != 1 && i <= 5 && h >= 0.0), "{added:?}");
        }
        // without spread, each cell's share is its deficit's
        let exact = top_up(&m, &mask, 5.5e-3, 2e-7, 0.0, &mut Rng::new(3)).unwrap();
        let (h0, h5) = (exact[0].1, exact.last().unwrap().1);
        assert!((h0 / h5 - 5.5 / 0.5).abs() < 1e-9);
        // the same key, the same top-up; another key, another
        let a = top_up(&m, &mask, 5.5e-3, 2e-7, 0.5, &mut Rng::new(3)).unwrap();
        assert_eq!(a, top_up(&m, &mask, 5.5e-3, 2e-7, 0.5, &mut Rng::new(3)).unwrap());
        assert_ne!(a, top_up(&m, &mask, 5.5e-3, 2e-7, 0.5, &mut Rng::new(4)).unwrap());
    }

    #[test]
    fn a_top_up_needs_a_low_cell_and_a_sane_volume() {
        let m = map();
        let high = vec![true; 12];
        assert!(top_up(&m, &high, -1.0, 1e-7, 0.5, &mut Rng::new(0)).is_err());
        assert!(top_up(&m, &high, -1.0, 0.0, 0.5, &mut Rng::new(0)).unwrap().is_empty());
        for bad in [-1e-7, f64::NAN, f64::INFINITY] {
            assert!(top_up(&m, &high, 1.0, bad, 0.5, &mut Rng::new(0)).is_err(), "{bad}");
        }
        assert!(top_up(&m, &high, 1.0, 1e-7, -0.1, &mut Rng::new(0)).is_err());
        assert!(top_up(&m, &high, 1.0, 1e-7, 6.0, &mut Rng::new(0)).is_err());
        assert!(
            top_up(&m, &high, 1.0, 1e3, 0.5, &mut Rng::new(0)).is_err(),
            "heights past the grid's bound"
        );
    }
}
