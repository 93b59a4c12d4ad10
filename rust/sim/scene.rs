//! A scene: the initial elevation map, the work area, the trowel and ν, and the target
//! height they imply (eq. 3).

use crate::error::{finite, Result};
use crate::sim::grid::{ElevationMap, WorkArea};
use crate::sim::trowel::Trowel;

/// ν of eq. 3 by default: 100 cm³ of plaster kept in reserve above the target plane.
pub const DEFAULT_NU: f64 = 100e-6;

#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub map: ElevationMap,
    pub work_area: WorkArea,
    pub trowel: Trowel,
    /// Excess volume ν of eq. 3, m³.
    pub nu: f64,
}

impl Scene {
    /// Validates everything; `work_area` `None` means the whole map.
    pub fn new(map: ElevationMap, work_area: Option<[f64; 4]>, trowel: Trowel, nu: f64) -> Result<Self> {
        trowel.validate()?;
        finite("nu", nu)?;
        let work_area = match work_area {
            Some(b) => WorkArea::new(map.geometry(), b)?,
            None => WorkArea::whole(map.geometry()),
        };
        Ok(Self {
            map,
            work_area,
            trowel,
            nu,
        })
    }

    /// z_target = mean elevation over the work area − ν / A (eq. 3), metres.
    pub fn target_height(&self) -> f64 {
        let w = &self.work_area;
        let area = w.area(self.map.geometry());
        self.map.volume_in(&w.cells) / area - self.nu / area
    }
}
