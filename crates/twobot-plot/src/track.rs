//! Track figures: the robots' paths with error ellipses and sample clouds (like Fig. 5.4), with
//! an optional panel of σ, σ₁, σ₂ per step (Fig. 5.5), and grids of them (Fig. 5.7).

use plotters::prelude::*;
use twobot_mc::Ellipse;

use crate::PlotError;
use crate::lines::{Panel, draw_panel};
use crate::style::{equal_scales, legend, plot_err, robot_colour, svg_figure};

/// What to draw on the track panel.
#[derive(Debug, Clone, Default)]
pub struct TrackFigure {
    /// Title above the figure.
    pub title: String,
    /// Polylines of robot 1, 2, … (true or estimated positions).
    pub tracks: Vec<Vec<(f64, f64)>>,
    /// Per pose: centre and ellipse; drawn at 1σ and 2σ.
    pub ellipses: Vec<((f64, f64), Ellipse)>,
    /// Sample clouds (absolute positions).
    pub clouds: Vec<Vec<(f64, f64)>>,
    /// Optional σ, σ₁, σ₂ per step for a second panel.
    pub sigmas: Option<Vec<SigmaPoint>>,
    /// More panels right of the tracks (stacked), e.g. σ against step for several methods.
    pub side: Vec<Panel>,
    /// The ellipses are drawn this many times their size (1: true size); the legend says so.
    pub ellipse_scale: f64,
}

/// Standard deviations of one step, m.
#[derive(Debug, Clone, Copy)]
pub struct SigmaPoint {
    /// Step number.
    pub step: usize,
    /// Total σ (eq. 38).
    pub total: f64,
    /// Major-axis σ₁.
    pub major: f64,
    /// Minor-axis σ₂.
    pub minor: f64,
}

/// The ellipses' magnification (1 unless set to a positive finite factor).
fn scale(fig: &TrackFigure) -> f64 {
    if fig.ellipse_scale.is_finite() && fig.ellipse_scale > 0.0 {
        fig.ellipse_scale
    } else {
        1.0
    }
}

/// Renders the figure to an SVG string.
pub fn render(fig: &TrackFigure) -> Result<String, PlotError> {
    let beside = fig.sigmas.is_some() || !fig.side.is_empty();
    let size = if beside { (1500, 700) } else { (900, 760) };
    svg_figure(size, &fig.title, |root| {
        let (left, right) = if beside {
            let (l, r) = root.split_horizontally(size.0 * 55 / 100);
            (l, Some(r))
        } else {
            (root.clone(), None)
        };
        draw_tracks(&left, fig, None)?;
        if let Some(area) = right {
            let n = fig.side.len() + usize::from(fig.sigmas.is_some());
            let parts = area.split_evenly((n.max(1), 1));
            let mut parts = parts.iter();
            if let Some(sigmas) = &fig.sigmas
                && let Some(a) = parts.next()
            {
                draw_sigmas(a, sigmas)?;
            }
            for (panel, a) in fig.side.iter().zip(parts) {
                draw_panel(a, panel)?;
            }
        }
        Ok(())
    })
}

fn draw_tracks<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    fig: &TrackFigure,
    caption: Option<&str>,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let mut pts: Vec<(f64, f64)> = fig.tracks.iter().flatten().copied().collect();
    for (c, e) in &fig.ellipses {
        pts.extend(e.outline(*c, 2.0 * scale(fig), 16));
    }
    pts.extend(fig.clouds.iter().flatten().copied());
    // Equal axis scales on the plot area (the panel less its label areas).
    let (w, h) = area.dim_in_pixel();
    let (x0, x1, y0, y1) = equal_scales(bounds(&pts), (w.saturating_sub(90), h.saturating_sub(70)));
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55);
    if let Some(c) = caption {
        builder.caption(c, ("sans-serif", 15));
    }
    let mut chart = builder
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(plot_err)?;
    for cloud in &fig.clouds {
        chart
            .draw_series(
                cloud
                    .iter()
                    .map(|&p| Circle::new(p, 1, RGBColor(150, 150, 150).mix(0.5).filled())),
            )
            .map_err(plot_err)?;
    }
    for (i, track) in fig.tracks.iter().enumerate() {
        let colour = robot_colour(i + 1);
        chart
            .draw_series(LineSeries::new(
                track.iter().copied(),
                colour.stroke_width(2),
            ))
            .map_err(plot_err)?
            .label(format!("robot {}", i + 1))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        chart
            .draw_series(track.iter().map(|&p| Circle::new(p, 3, colour.filled())))
            .map_err(plot_err)?;
    }
    let mut labelled = false;
    let k_scale = scale(fig);
    let magnified = if k_scale == 1.0 {
        String::new()
    } else {
        format!(" ×{k_scale}")
    };
    for (c, e) in &fig.ellipses {
        // A 2-D Gaussian puts 1 − exp(−k²/2) of its mass inside the kσ ellipse.
        for (k, inside, style) in [
            (1.0, "39.3 %", RED.stroke_width(2)),
            (2.0, "86.5 %", RED.mix(0.6).stroke_width(1)),
        ] {
            let s = chart
                .draw_series(LineSeries::new(e.outline(*c, k * k_scale, 72), style))
                .map_err(plot_err)?;
            if !labelled {
                s.label(format!("{k}σ ellipse{magnified} ({inside} inside)"))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            }
        }
        labelled = true;
    }
    legend(&mut chart)?;
    Ok(())
}

fn draw_sigmas<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    sigmas: &[SigmaPoint],
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let n = sigmas.len().max(1) as f64;
    let top = sigmas
        .iter()
        .map(|s| s.total)
        .fold(0.0, f64::max)
        .max(1e-12)
        * 1.08;
    let mut chart = ChartBuilder::on(area)
        .margin(15)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .caption("standard deviations per step", ("sans-serif", 16))
        .build_cartesian_2d(0.0..n + 1.0, 0.0..top)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("step")
        .y_desc("σ [m]")
        .draw()
        .map_err(plot_err)?;
    type Getter = fn(&SigmaPoint) -> f64;
    let series: [(&str, RGBColor, Getter); 3] = [
        ("σ (total)", BLACK, |s| s.total),
        ("σ₁ (major)", RGBColor(214, 39, 40), |s| s.major),
        ("σ₂ (minor)", RGBColor(31, 119, 180), |s| s.minor),
    ];
    for (name, colour, get) in series {
        let pts: Vec<(f64, f64)> = sigmas.iter().map(|s| (s.step as f64, get(s))).collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
            .map_err(plot_err)?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        chart
            .draw_series(pts.into_iter().map(|p| Circle::new(p, 3, colour.filled())))
            .map_err(plot_err)?;
    }
    legend(&mut chart)?;
    Ok(())
}

fn bounds(pts: &[(f64, f64)]) -> (f64, f64, f64, f64) {
    let mut b = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in pts.iter().filter(|p| p.0.is_finite() && p.1.is_finite()) {
        b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
    }
    if !b.0.is_finite() {
        return (-1.0, 1.0, -1.0, 1.0);
    }
    let pad = 0.05 * (b.1 - b.0).max(b.3 - b.2).max(1.0);
    (b.0 - pad, b.1 + pad, b.2 - pad, b.3 + pad)
}

/// A grid of path panels (each panel's `title` is its caption), e.g. Fig. 5.7's nine scenarios.
pub fn render_grid(title: &str, panels: &[TrackFigure], cols: usize) -> Result<String, PlotError> {
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols).max(1);
    let size = (420 * cols as u32, 420 * rows as u32 + 40);
    svg_figure(size, title, |root| {
        for (area, fig) in root.split_evenly((rows, cols)).iter().zip(panels) {
            draw_tracks(area, fig, Some(&fig.title))?;
        }
        Ok(())
    })
}
