#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod error;
mod lines;
mod style;
mod track;
mod tunnel;

pub use error::PlotError;
pub use lines::{
    MAX_POINTS_PER_SERIES, Marker, Outline, Panel, Series, decimate, render_lines, render_panels,
};
pub use style::{line_colour, robot_colour};
pub use track::{SigmaPoint, TrackFigure, render, render_grid};
pub use tunnel::{EllipseObstacle, TunnelFigure, render_tunnel};
pub use twobot_mc::Ellipse;
