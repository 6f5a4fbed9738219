//! Line charts with markers (Fig. 5.3, 5.6), one or more panels side by side.

use plotters::prelude::*;

use crate::PlotError;
use crate::style::{legend, line_colour, plot_err};

/// One named line of a line chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// Points `(x, y)`.
    pub points: Vec<(f64, f64)>,
}

/// A line chart with markers, one or more panels side by side (`panels[i] = (caption, x label,
/// y label, series)`).
pub fn render_lines(
    title: &str,
    panels: &[(String, String, String, Vec<Series>)],
) -> Result<String, PlotError> {
    let n = panels.len().max(1) as u32;
    let size = (620 * n, 480);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let root = root.titled(title, ("sans-serif", 20)).map_err(plot_err)?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        for (area, (caption, xd, yd, series)) in areas.iter().zip(panels) {
            let pts: Vec<(f64, f64)> = series
                .iter()
                .flat_map(|s| s.points.iter().copied())
                .collect();
            // Each axis padded by its own span; zero stays in view (σ's start there; errors
            // cross it), and no axis runs far beyond the data.
            let (x0, x1, y0, y1) = axis_ranges(&pts);
            let mut chart = ChartBuilder::on(area)
                .margin(15)
                .caption(caption, ("sans-serif", 15))
                .x_label_area_size(35)
                .y_label_area_size(70)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .x_desc(xd.as_str())
                .y_desc(yd.as_str())
                .draw()
                .map_err(plot_err)?;
            for (i, s) in series.iter().enumerate() {
                let colour = line_colour(i);
                chart
                    .draw_series(LineSeries::new(
                        s.points.iter().copied(),
                        colour.stroke_width(2),
                    ))
                    .map_err(plot_err)?
                    .label(s.name.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                    });
                chart
                    .draw_series(s.points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                    .map_err(plot_err)?;
            }
            legend(&mut chart)?;
        }
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// The x and y ranges of a line chart: the data's, with zero included in y, each padded by 5 %
/// of its own span (30 % above the data, where the legend sits).
fn axis_ranges(pts: &[(f64, f64)]) -> (f64, f64, f64, f64) {
    let finite = || pts.iter().filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 0.0f64);
    for &(x, y) in finite() {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if !x0.is_finite() {
        return (-1.0, 1.0, -1.0, 1.0);
    }
    let pad = |a: f64, b: f64| 0.05 * (b - a).max(1e-12 * a.abs().max(b.abs()).max(1.0));
    let (px, py) = (pad(x0, x1), pad(y0, y1));
    // Six times the pad on top: the legend's room above the data, so it covers no line.
    (x0 - px, x1 + px, y0 - py, y1 + 6.0 * py)
}
