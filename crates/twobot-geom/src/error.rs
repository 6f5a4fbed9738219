use thiserror::Error;

/// Errors of the geometry layer. Every constructor that takes user data validates it and returns
/// one of these instead of panicking.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GeomError {
    /// A value that must be finite is NaN or infinite.
    #[error("{what} must be finite, got {value}")]
    NonFinite {
        /// Which quantity.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A range measurement is zero or negative.
    #[error("range r must be positive, got {0} m")]
    NonPositiveRange(f64),
    /// A standard deviation or length that must be non-negative is negative.
    #[error("{what} must be non-negative, got {value}")]
    Negative {
        /// Which quantity.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A robot number other than 1 or 2.
    #[error("robot must be 1 or 2, got {0}")]
    InvalidRobot(i64),
    /// Two positions coincide, so no bearing between them is defined.
    #[error("the two positions coincide ({x} m, {y} m): range is zero and no bearing is defined")]
    CoincidentPositions {
        /// x of the common position, m.
        x: f64,
        /// y of the common position, m.
        y: f64,
    },
    /// A 3×3 matrix is not a homogeneous rigid transform.
    #[error("matrix is not a rigid SE(2) transform: {0}")]
    NotRigid(&'static str),
}
