//! The one error of this crate.

/// A figure could not be drawn (plotters' message), or its data cannot be drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("plot: {0}")]
pub struct PlotError(pub String);
