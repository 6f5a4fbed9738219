//! The tunnel of a multi-step exploration (sec. 7.1.4): walls, obstacles with their ε margin,
//! every step's path in its robot's colour, the last stationary robot's visibility ring and the
//! robots where they stand.

use plotters::prelude::*;

use crate::PlotError;
use crate::style::{legend_at, plot_err, robot_colour, title_font};

/// An ellipse obstacle: centre, semi-axes and the direction of `a_m` counter-clockwise from +x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EllipseObstacle {
    /// Centre x, m.
    pub cx_m: f64,
    /// Centre y, m.
    pub cy_m: f64,
    /// Semi-axis along `rho_rad`, m.
    pub a_m: f64,
    /// The other semi-axis, m.
    pub b_m: f64,
    /// Orientation, rad.
    pub rho_rad: f64,
}

/// What to draw.
#[derive(Debug, Clone, Default)]
pub struct TunnelFigure {
    /// Title above the figure.
    pub title: String,
    /// The walls' x, m.
    pub walls_x_m: [f64; 2],
    /// The tunnel's start and end y, m.
    pub y_m: [f64; 2],
    /// The clearance margin ε around every obstacle, m.
    pub eps_m: f64,
    /// Obstacles.
    pub obstacles: Vec<EllipseObstacle>,
    /// Each step's path: the robot that drove it (from 1) and its positions, m.
    pub paths: Vec<(usize, Vec<(f64, f64)>)>,
    /// A visibility ring to draw: centre and radius, m.
    pub ring: Option<((f64, f64), f64)>,
    /// Where each robot stands: robot (from 1) and position, m.
    pub robots: Vec<(usize, (f64, f64))>,
    /// Where the run stopped, and a short label (drawn as a cross, "stopped: LABEL").
    pub stop: Option<((f64, f64), String)>,
}

impl EllipseObstacle {
    /// Points on its outline grown by `grow_m` metres (145, closed).
    pub fn outline(&self, grow_m: f64) -> Vec<(f64, f64)> {
        let (sr, cr) = self.rho_rad.sin_cos();
        (0..=144)
            .map(|k| {
                let a = std::f64::consts::TAU * f64::from(k) / 144.0;
                let (u, v) = ((self.a_m + grow_m) * a.cos(), (self.b_m + grow_m) * a.sin());
                (self.cx_m + u * cr - v * sr, self.cy_m + u * sr + v * cr)
            })
            .collect()
    }
}

/// Room right of the tunnel for the legend, m.
const LEGEND_M: f64 = 8.0;

/// Renders the tunnel to an SVG string, 24 px per metre, the legend right of the tunnel.
pub fn render_tunnel(fig: &TunnelFigure) -> Result<String, PlotError> {
    let (x, y) = (fig.walls_x_m, fig.y_m);
    if !(x[0] < x[1] && y[0] < y[1] && x.iter().chain(&y).all(|v| v.is_finite())) {
        return Err(PlotError(format!(
            "a tunnel needs finite increasing bounds, got x {x:?}, y {y:?}"
        )));
    }
    let scale = 24.0;
    let w = ((x[1] - x[0] + 2.0 + LEGEND_M) * scale) as u32 + 100;
    let h = ((y[1] - y[0] + 4.0) * scale) as u32 + 60;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                &fig.title,
                ("sans-serif", title_font(&fig.title, w).min(14.0)),
            )
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(48)
            .build_cartesian_2d(x[0] - 1.0..x[1] + 1.0 + LEGEND_M, y[0] - 2.0..y[1] + 2.0)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .draw()
            .map_err(plot_err)?;
        for wx in x {
            chart
                .draw_series(LineSeries::new(
                    [(wx, y[0]), (wx, y[1])],
                    BLACK.stroke_width(3),
                ))
                .map_err(plot_err)?;
        }
        chart
            .draw_series(LineSeries::new(
                [(x[0], y[1]), (x[1], y[1])],
                BLACK.mix(0.4).stroke_width(1),
            ))
            .map_err(plot_err)?;
        for (i, e) in fig.obstacles.iter().enumerate() {
            let body = chart
                .draw_series(std::iter::once(Polygon::new(
                    e.outline(0.0),
                    BLACK.mix(0.75).filled(),
                )))
                .map_err(plot_err)?;
            if i == 0 {
                body.label("obstacle").legend(|(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 20, y + 5)], BLACK.mix(0.75).filled())
                });
            }
            let margin = chart
                .draw_series(LineSeries::new(e.outline(fig.eps_m), BLACK.mix(0.35)))
                .map_err(plot_err)?;
            if i == 0 {
                margin
                    .label(format!("ε = {} m margin", fig.eps_m))
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.35)));
            }
        }
        let mut labelled = Vec::new();
        for (robot, path) in &fig.paths {
            let c = robot_colour(*robot);
            let s = chart
                .draw_series(LineSeries::new(path.iter().copied(), c.stroke_width(2)))
                .map_err(plot_err)?;
            if !labelled.contains(robot) {
                labelled.push(*robot);
                s.label(format!("robot {robot}")).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            }
        }
        if let Some(((sx, sy), r)) = fig.ring {
            let pts: Vec<(f64, f64)> = (0..=120)
                .map(|i| {
                    let a = std::f64::consts::TAU * f64::from(i) / 120.0;
                    (sx + r * a.cos(), sy + r * a.sin())
                })
                .filter(|p| p.0 >= x[0] - 1.0 && p.0 <= x[1] + 1.0)
                .collect();
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 1, BLACK.filled())))
                .map_err(plot_err)?
                .label("visibility ring")
                .legend(|(x, y)| Circle::new((x + 10, y), 2, BLACK.filled()));
        }
        for &(robot, p) in &fig.robots {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(p.0 - 0.4, p.1 - 0.4), (p.0 + 0.4, p.1 + 0.4)],
                    robot_colour(robot).filled(),
                )))
                .map_err(plot_err)?;
        }
        if let Some((at, why)) = &fig.stop {
            let red = RGBColor(214, 39, 40);
            chart
                .draw_series(std::iter::once(Cross::new(*at, 9, red.stroke_width(3))))
                .map_err(plot_err)?
                .label(format!("stopped: {why}"))
                .legend(move |(x, y)| Cross::new((x + 10, y), 5, red.stroke_width(2)));
        }
        legend_at(&mut chart, SeriesLabelPosition::UpperRight)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}
