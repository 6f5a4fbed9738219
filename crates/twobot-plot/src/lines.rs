//! Line charts (Fig. 5.3, 5.6) and map panels, one or more side by side: series decimated to
//! what the eye can see, markers on short series, named points and outlines, equal axis
//! scales for maps, a clipped y range where one spike would flatten the rest.

use plotters::prelude::*;

use crate::PlotError;
use crate::style::{equal_scales, legend, line_colour, plot_err, svg_figure};

/// One named line of a line chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// Points `(x, y)`.
    pub points: Vec<(f64, f64)>,
}

/// A named point drawn as a marker (a robot, a target).
#[derive(Debug, Clone)]
pub struct Marker {
    /// Legend entry.
    pub name: String,
    /// Where, in the panel's units.
    pub at: (f64, f64),
}

/// A named closed outline (an obstacle), filled or not.
#[derive(Debug, Clone)]
pub struct Outline {
    /// Legend entry (the first outline of a name is labelled).
    pub name: String,
    /// Its points, in order.
    pub points: Vec<(f64, f64)>,
    /// Filled (grey) or drawn as a thin line.
    pub filled: bool,
}

/// One panel of a figure: lines, and optionally markers, outlines, equal axis scales and a
/// clipped y range.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Caption above the panel.
    pub caption: String,
    /// x axis label, with its unit.
    pub x_label: String,
    /// y axis label, with its unit.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Named points.
    pub markers: Vec<Marker>,
    /// Named outlines.
    pub outlines: Vec<Outline>,
    /// One metre is as long on both axes (maps, paths).
    pub equal_aspect: bool,
    /// A y range to show instead of the data's (values outside are clipped).
    pub y_limits: Option<(f64, f64)>,
}

impl Panel {
    /// A plain line panel.
    pub fn lines(caption: &str, x_label: &str, y_label: &str, series: Vec<Series>) -> Self {
        Self {
            caption: caption.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series,
            ..Self::default()
        }
    }
}

/// Most points drawn per series: more than the eye can tell apart on a 620 px panel.
pub const MAX_POINTS_PER_SERIES: usize = 2000;

/// Series with at most this many points get a marker at each point.
const MARKERS_UP_TO: usize = 60;

/// Every `k`-th point (first and last kept) so that at most `max` remain.
pub fn decimate(points: &[(f64, f64)], max: usize) -> Vec<(f64, f64)> {
    if points.len() <= max || max < 2 {
        return points.to_vec();
    }
    let stride = points.len().div_ceil(max - 1);
    let mut out: Vec<(f64, f64)> = points.iter().step_by(stride).copied().collect();
    if let Some(&last) = points.last()
        && out.last() != Some(&last)
    {
        out.push(last);
    }
    out
}

/// A line chart with markers, one or more panels side by side (`panels[i] = (caption, x label,
/// y label, series)`).
pub fn render_lines(
    title: &str,
    panels: &[(String, String, String, Vec<Series>)],
) -> Result<String, PlotError> {
    let panels: Vec<Panel> = panels
        .iter()
        .map(|(c, x, y, s)| Panel::lines(c, x, y, s.clone()))
        .collect();
    render_panels(title, &panels)
}

/// Marker glyphs, in the order markers are given.
fn marker_colour(i: usize) -> RGBColor {
    const MARKERS: [RGBColor; 4] = [
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
        RGBColor(23, 190, 207),
    ];
    MARKERS[i % MARKERS.len()]
}

/// Panels side by side, 620 × 480 px each.
pub fn render_panels(title: &str, panels: &[Panel]) -> Result<String, PlotError> {
    let n = panels.len().max(1) as u32;
    let size = (620 * n, 480);
    svg_figure(size, title, |root| {
        for (area, panel) in root
            .split_evenly((1, panels.len().max(1)))
            .iter()
            .zip(panels)
        {
            draw_panel(area, panel)?;
        }
        Ok(())
    })
}

/// Draws one panel into `area`.
pub(crate) fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    panel: &Panel,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let mut pts: Vec<(f64, f64)> = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .collect();
    pts.extend(panel.markers.iter().map(|m| m.at));
    pts.extend(panel.outlines.iter().flat_map(|o| o.points.iter().copied()));
    // Each axis padded by its own span; zero stays in view (σ's start there; errors
    // cross it), and no axis runs far beyond the data.
    let (mut x0, mut x1, mut y0, mut y1) = if panel.equal_aspect {
        map_ranges(&pts)
    } else {
        axis_ranges(&pts)
    };
    if let Some((lo, hi)) = panel.y_limits {
        (y0, y1) = (lo, hi + 6.0 * 0.05 * (hi - lo));
    }
    if panel.equal_aspect {
        let (w, h) = area.dim_in_pixel();
        (x0, x1, y0, y1) = equal_scales(
            (x0, x1, y0, y1),
            (w.saturating_sub(100), h.saturating_sub(90)),
        );
    }
    let mut chart = ChartBuilder::on(area)
        .margin(15)
        .caption(&panel.caption, ("sans-serif", 15))
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .draw()
        .map_err(plot_err)?;
    let mut labelled: Vec<&str> = Vec::new();
    for o in &panel.outlines {
        let first = !labelled.contains(&o.name.as_str());
        let style = if o.filled {
            RGBColor(120, 120, 120).mix(0.6).filled()
        } else {
            RGBColor(90, 90, 90).mix(0.8).stroke_width(1)
        };
        let drawn = if o.filled {
            chart
                .draw_series(std::iter::once(Polygon::new(o.points.clone(), style)))
                .map_err(plot_err)?
        } else {
            chart
                .draw_series(LineSeries::new(o.points.iter().copied(), style))
                .map_err(plot_err)?
        };
        if first {
            labelled.push(&o.name);
            drawn
                .label(o.name.clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], style));
        }
    }
    for (i, s) in panel.series.iter().enumerate() {
        let colour = line_colour(i);
        let points = decimate(&s.points, MAX_POINTS_PER_SERIES);
        // With a clipped y range, the points outside it are left out of the line.
        let inside = |p: &&(f64, f64)| panel.y_limits.is_none() || (p.1 >= y0 && p.1 <= y1);
        chart
            .draw_series(LineSeries::new(
                points.iter().filter(inside).copied(),
                colour.stroke_width(2),
            ))
            .map_err(plot_err)?
            .label(s.name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        if points.len() <= MARKERS_UP_TO {
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .map_err(plot_err)?;
        }
    }
    for (i, m) in panel.markers.iter().enumerate() {
        let colour = marker_colour(i);
        chart
            .draw_series(std::iter::once(TriangleMarker::new(
                m.at,
                8,
                colour.filled(),
            )))
            .map_err(plot_err)?
            .label(m.name.clone())
            .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 6, colour.filled()));
    }
    legend(&mut chart)
}

/// The ranges of a map: the data's, each axis padded by 5 % of the larger span, with room for
/// the legend above (the aspect is then made equal).
fn map_ranges(pts: &[(f64, f64)]) -> (f64, f64, f64, f64) {
    let finite = || pts.iter().filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in finite() {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if !x0.is_finite() {
        return (-1.0, 1.0, -1.0, 1.0);
    }
    let pad = 0.05 * (x1 - x0).max(y1 - y0).max(1e-9);
    (x0 - pad, x1 + pad, y0 - pad, y1 + 6.0 * pad)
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
