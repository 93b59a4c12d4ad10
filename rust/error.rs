//! The one error type of the core. Every variant is a caller mistake (bad input), so the
//! Python layer maps all of them to `plastr.InvalidValueError`; each message names the value
//! (numbers in Rust's `Debug` form, which keeps 1e-300 short and writes NaN and inf).

/// Result with the core's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A scalar parameter is NaN or infinite.
    #[error("{name} must be finite, got {value:?}")]
    NotFinite { name: &'static str, value: f64 },
    /// A size, length or count that must be strictly positive is not.
    #[error("{name} must be positive, got {value:?}")]
    NotPositive { name: &'static str, value: f64 },
    /// A parameter lies outside its allowed interval.
    #[error("{name} must lie in [{min:?}, {max:?}], got {value:?}")]
    OutOfRange {
        name: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    /// A count (sections, samples, iterations, threads…) below its least value.
    #[error("{name} must be at least {min}, got {value}")]
    TooFew {
        name: &'static str,
        value: usize,
        min: usize,
    },
    /// A count outside its allowed range.
    #[error("{name} must lie in {min}..={max}, got {value}")]
    CountOutOfRange {
        name: &'static str,
        value: usize,
        min: usize,
        max: usize,
    },
    /// A length that must be finite and not negative (an extension, a margin).
    #[error("{name} must be a finite length >= 0, got {value:?}")]
    NegativeLength { name: &'static str, value: f64 },
    /// An elevation map needs at least one row and one column.
    #[error("elevation map must not be empty, got shape ({rows}, {cols})")]
    EmptyMap { rows: usize, cols: usize },
    /// The flat data does not fill the stated shape.
    #[error("elevation data has {len} values but shape ({rows}, {cols}) needs {}", rows * cols)]
    ShapeMismatch { rows: usize, cols: usize, len: usize },
    /// The map is larger than the core can index. The limits travel in the variant so
    /// this module names nothing of the simulator (`sim::grid` imports it).
    #[error(
        "elevation map shape ({rows}, {cols}) is too large (at most {max:?} cells per side and {max_cells} cells in all)"
    )]
    MapTooLarge {
        rows: usize,
        cols: usize,
        /// Most rows or columns (`sim::grid::MAX_SIDE`).
        max: usize,
        /// Most cells in all (`sim::grid::MAX_CELLS`).
        max_cells: usize,
    },
    /// A NaN or infinite elevation; the position helps find it in the caller's array.
    #[error("elevation at row {row}, column {col} is {value:?}; elevations must be finite")]
    NonFiniteElevation { row: usize, col: usize, value: f64 },
    /// An elevation beyond any physical wall (a unit mistake).
    #[error("elevation at row {row}, column {col} is {value:?}; elevations must lie within ±{max:?} m")]
    ElevationTooLarge {
        row: usize,
        col: usize,
        value: f64,
        max: f64,
    },
    /// The work area is malformed or does not lie inside the map.
    #[error("work area ({:?}, {:?}, {:?}, {:?}) {reason}; the map covers ({:?}, {:?}, {:?}, {:?})",
        area[0], area[1], area[2], area[3], extent[0], extent[1], extent[2], extent[3])]
    InvalidWorkArea {
        area: [f64; 4],
        extent: [f64; 4],
        reason: &'static str,
    },
    /// A sweep end point is NaN or infinite.
    #[error("sweep {name} ({:?}, {:?}) must be finite", point[0], point[1])]
    NonFinitePoint { name: &'static str, point: [f64; 2] },
    /// A sweep so long it can only be a unit mistake (and would take forever to simulate).
    #[error("sweep length {length:?} m exceeds the limit of {limit:?} m")]
    SweepTooLong { length: f64, limit: f64 },
    /// A robot description that cannot be used, or a joint vector that does not fit it.
    #[error("{0}")]
    Robot(String),
    /// A camera, depth image or point set that cannot be used.
    #[error("{0}")]
    Sensing(String),
    /// A text parameter that is none of its choices.
    #[error("{name} must be {choices}, got {value:?}")]
    NotOneOf {
        name: &'static str,
        value: String,
        choices: &'static str,
    },
    /// A name that names nothing (a preset, a suite, a range).
    #[error("unknown {what} '{name}'; known: {known}")]
    Unknown {
        what: &'static str,
        name: String,
        known: String,
    },
    /// An environment variable that does not hold what it must.
    #[error("{name} must be {expected}, got {value:?}")]
    BadEnvironment {
        name: &'static str,
        value: String,
        expected: &'static str,
    },
    /// Index of a built-in scenario outside the suite.
    #[error("built-in scenario index {index} is outside 0..{count}")]
    NoSuchScenario { index: usize, count: usize },
    /// A count that must not exceed another setting's.
    #[error("{name} ({value}) must not exceed {limit_name} ({limit}): {why}")]
    Exceeds {
        name: &'static str,
        value: usize,
        limit_name: &'static str,
        limit: usize,
        why: &'static str,
    },
}

/// `value` if it is finite, else [`Error::NotFinite`].
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::NotFinite { name, value })
    }
}

/// `value` if it is finite and > 0, else the matching error.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64> {
    finite(name, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(Error::NotPositive { name, value })
    }
}

/// `value` if it is at least `min`, else [`Error::TooFew`].
pub(crate) fn at_least(name: &'static str, value: usize, min: usize) -> Result<usize> {
    if value >= min {
        Ok(value)
    } else {
        Err(Error::TooFew { name, value, min })
    }
}

/// `value` if it lies in `min..=max`, else [`Error::CountOutOfRange`].
pub(crate) fn count_within(name: &'static str, value: usize, min: usize, max: usize) -> Result<usize> {
    if (min..=max).contains(&value) {
        Ok(value)
    } else {
        Err(Error::CountOutOfRange { name, value, min, max })
    }
}

/// `value` if it is a finite length ≥ 0, else [`Error::NegativeLength`].
pub(crate) fn length(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::NegativeLength { name, value })
    }
}

/// `value` if it lies in [`min`, `max`], else [`Error::OutOfRange`] (NaN lies nowhere).
pub(crate) fn within(name: &'static str, value: f64, min: f64, max: f64) -> Result<f64> {
    if (min..=max).contains(&value) {
        Ok(value)
    } else {
        Err(Error::OutOfRange { name, value, min, max })
    }
}
