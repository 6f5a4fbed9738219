//! Writes one figure of each kind into `figures-demo/` (a folder of the current directory):
//! a track with ellipses and σ per step, a line chart and a tunnel.
//!
//! `cargo run -p twobot-plot --example figures`

use twobot_plot::{
    Ellipse, EllipseObstacle, Series, SigmaPoint, TrackFigure, TunnelFigure, render, render_lines,
    render_tunnel,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::path::Path::new("figures-demo");
    std::fs::create_dir_all(dir)?;
    // Robot 1 drives 10 m in steps of 1 m while its 1σ ellipse grows linearly.
    let track: Vec<(f64, f64)> = (0..=10).map(|k| (f64::from(k), 0.0)).collect();
    let ellipses = track
        .iter()
        .skip(1)
        .enumerate()
        .map(|(k, &c)| {
            let s = 0.02 * (k + 1) as f64;
            (
                c,
                Ellipse {
                    sigma_1: s,
                    sigma_2: 0.5 * s,
                    beta: 0.3,
                },
            )
        })
        .collect();
    let sigmas = (1..=10)
        .map(|step| {
            let s = 0.02 * step as f64;
            SigmaPoint {
                step,
                total: s * 1.25f64.sqrt(),
                major: s,
                minor: 0.5 * s,
            }
        })
        .collect();
    let fig = TrackFigure {
        title: "demo: a straight drive with growing ellipses".into(),
        tracks: vec![track],
        ellipses,
        clouds: vec![],
        sigmas: Some(sigmas),
        ..Default::default()
    };
    std::fs::write(dir.join("track.svg"), render(&fig)?)?;
    let line = Series {
        name: "σ = 0.02 m × step".into(),
        points: (1..=10)
            .map(|k| (f64::from(k), 0.02 * f64::from(k)))
            .collect(),
    };
    std::fs::write(
        dir.join("lines.svg"),
        render_lines(
            "demo: σ against step",
            &[("growth".into(), "step".into(), "σ [m]".into(), vec![line])],
        )?,
    )?;
    let tunnel = TunnelFigure {
        title: "demo: a 9 m × 12 m tunnel".into(),
        walls_x_m: [-4.5, 4.5],
        y_m: [0.0, 12.0],
        eps_m: 0.5,
        obstacles: vec![EllipseObstacle {
            cx_m: 1.0,
            cy_m: 5.0,
            a_m: 1.5,
            b_m: 0.6,
            rho_rad: 0.4,
        }],
        paths: vec![
            (2, vec![(1.0, 0.0), (-2.0, 4.0), (-1.0, 8.0)]),
            (1, vec![(-1.0, 0.0), (2.0, 6.0)]),
        ],
        ring: Some(((-1.0, 8.0), 5.0)),
        robots: vec![(1, (2.0, 6.0)), (2, (-1.0, 8.0))],
        stop: None,
    };
    std::fs::write(dir.join("tunnel.svg"), render_tunnel(&tunnel)?)?;
    println!("wrote {}/track.svg, lines.svg, tunnel.svg", dir.display());
    Ok(())
}
