//! What every figure shares: colours, the legend box, error conversion.

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::PlotError;

/// Robot k's colour (k from 1) in every figure: blue, green, orange, purple, brown, repeating.
pub fn robot_colour(k: usize) -> RGBColor {
    const ROBOT_COLOURS: [RGBColor; 5] = [
        RGBColor(31, 119, 180),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
    ];
    ROBOT_COLOURS[k.saturating_sub(1) % ROBOT_COLOURS.len()]
}

/// The colour of a line chart's `i`-th series (from 0): black, red, blue, green, purple,
/// orange, repeating.
pub fn line_colour(i: usize) -> RGBColor {
    const LINE_COLOURS: [RGBColor; 6] = [
        RGBColor(0, 0, 0),
        RGBColor(214, 39, 40),
        RGBColor(31, 119, 180),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
    ];
    LINE_COLOURS[i % LINE_COLOURS.len()]
}

/// The title's font size: 20 px, smaller for a long title so that it fits `width_px` (a
/// character of sans-serif is about half its size wide).
pub(crate) fn title_font(title: &str, width_px: u32) -> f64 {
    let chars = title.chars().count().max(1) as f64;
    (1.9 * f64::from(width_px) / chars).clamp(11.0, 20.0)
}

pub(crate) fn plot_err<E: std::fmt::Debug>(e: E) -> PlotError {
    PlotError(format!("{e:?}"))
}

pub(crate) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The legend box, upper left, as every figure here draws it.
pub(crate) fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    legend_at(chart, SeriesLabelPosition::UpperLeft)
}

/// The legend box at `position`.
pub(crate) fn legend_at<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    position: SeriesLabelPosition,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(position)
        .draw()
        .map_err(plot_err)
}
