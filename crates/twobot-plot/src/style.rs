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

/// One SVG figure of `size` px: a white page titled `title`; `draw` fills the area below the
/// title.
pub(crate) fn svg_figure(
    size: (u32, u32),
    title: &str,
    draw: impl for<'b> FnOnce(
        &DrawingArea<SVGBackend<'b>, plotters::coord::Shift>,
    ) -> Result<(), PlotError>,
) -> Result<String, PlotError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let root = root
            .titled(title, ("sans-serif", title_font(title, size.0)))
            .map_err(plot_err)?;
        draw(&root)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// `(x0, x1, y0, y1)` with the shorter span grown (about its centre) so that one unit is as
/// long on both axes of a plot area of `plot_px` pixels.
pub(crate) fn equal_scales(
    (mut x0, mut x1, mut y0, mut y1): (f64, f64, f64, f64),
    (w, h): (u32, u32),
) -> (f64, f64, f64, f64) {
    let aspect = f64::from(w.max(1)) / f64::from(h.max(1));
    let (sx, sy) = (x1 - x0, y1 - y0);
    if sx / sy < aspect {
        let grow = 0.5 * (sy * aspect - sx);
        (x0, x1) = (x0 - grow, x1 + grow);
    } else {
        let grow = 0.5 * (sx / aspect - sy);
        (y0, y1) = (y0 - grow, y1 + grow);
    }
    (x0, x1, y0, y1)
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
