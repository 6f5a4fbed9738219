//! `twobot plan`: the minimum-time step planner (twobot-plan) on a scenario TOML.

use std::path::PathBuf;

use anyhow::Result;
use serde::Serialize;
use twobot_plan::{PlanError, PlanOptions, Scenario, plan};

use crate::io::{csv_bytes, input_err};
use crate::output::Outputs;
use twobot_plot::{self as plot, Series};

/// Arguments of `twobot plan`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario TOML (`[robot]`, `[stationary]`, `[visibility]`, `[bounds]`, `[target]`,
    /// `[[ellipse]]`, `[[rectangle]]`; see fixtures/plan/). Headings in degrees counter-clockwise from +x (REP-103).
    pub scenario: PathBuf,
    /// Transcription intervals N.
    #[arg(long, default_value_t = 100)]
    pub intervals: usize,
    /// Initial trajectories (homotopy classes) tried.
    #[arg(long, default_value_t = 4)]
    pub candidates: usize,
    /// Trajectory CSV `t_s,x_m,y_m,theta_deg,v_m_s,w_deg_s` (default: standard output): θ and
    /// ω counter-clockwise from +x (REP-103).
    #[arg(long, short, value_name = "TRAJ.csv")]
    pub out: Option<PathBuf>,
    /// Summary JSON.
    #[arg(long, value_name = "SUMMARY.json")]
    pub json: Option<PathBuf>,
    /// Figure: bounds, obstacles, ring, robots and path; states and controls over time (SVG).
    #[arg(long, value_name = "FIG.svg")]
    pub plot: Option<PathBuf>,
}

/// One TRAJ.csv row.
#[derive(Serialize)]
pub struct Row {
    t_s: f64,
    x_m: f64,
    y_m: f64,
    theta_deg: f64,
    v_m_s: f64,
    w_deg_s: f64,
}

#[derive(Serialize)]
struct Summary {
    status: &'static str,
    t_f_s: f64,
    path_length_m: f64,
    iterations: usize,
    max_violation: f64,
    min_clearance_m: f64,
    tightest_constraint: String,
    final_position_error_m: f64,
    solve_ms: f64,
    intervals: usize,
    candidate_t_f_s: Vec<Option<f64>>,
}

/// TRAJ.csv rows `t_s,x_m,y_m,theta_deg,v_m_s,w_deg_s` of a plan (also `twobot explore`'s
/// per-step files).
pub fn trajectory_rows(p: &twobot_plan::Plan) -> Vec<Row> {
    p.t.iter()
        .zip(&p.states)
        .zip(&p.controls)
        .map(|((t, x), u)| Row {
            t_s: *t,
            x_m: x[0],
            y_m: x[1],
            theta_deg: x[2].to_degrees(),
            v_m_s: u[0],
            w_deg_s: u[1].to_degrees(),
        })
        .collect()
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let shown = args.scenario.display().to_string();
    let mut out = Outputs::new(&[&args.scenario]);
    let csv_slot = out.declare("--out", args.out.as_deref())?;
    let json_slot = out.declare_opt("--json", args.json.as_deref())?;
    let plot_slot = out.declare_opt("--plot", args.plot.as_deref())?;
    let text = std::fs::read_to_string(&args.scenario)
        .map_err(|e| input_err(format!("{shown}: cannot read: {e}")))?;
    let s = Scenario::from_toml(&text).map_err(|e| input_err(format!("{shown}: {e}")))?;
    let opts = PlanOptions {
        intervals: args.intervals,
        candidates: args.candidates,
        ..PlanOptions::default()
    };
    if args.intervals < 4 || args.candidates == 0 {
        return Err(input_err("--intervals must be ≥ 4 and --candidates ≥ 1"));
    }
    opts.validate()
        .map_err(|e| input_err(format!("--intervals/--candidates: {e}")))?;
    let p = plan(&s, &opts).map_err(|e| match e {
        PlanError::Parse { .. }
        | PlanError::Invalid { .. }
        | PlanError::Infeasible(..)
        | PlanError::Limit { .. } => input_err(format!("{shown}: {e}")),
    })?;
    let rows = trajectory_rows(&p);
    eprintln!(
        "twobot plan: {}: t_f = {:.4} s, {}, violation {:.1e}, min clearance {:+.4} m ({}), {:.0} ms",
        if p.converged {
            "converged"
        } else {
            "NOT converged"
        },
        p.t_f,
        crate::wording::count(p.iterations, "iteration"),
        p.max_violation,
        p.min_clearance_m,
        p.tightest,
        p.solve_ms
    );
    out.set(csv_slot, csv_bytes(&rows)?);
    if let Some(slot) = json_slot {
        let sum = Summary {
            status: if p.converged {
                "converged"
            } else {
                "not_converged"
            },
            t_f_s: p.t_f,
            path_length_m: p.path_length_m,
            iterations: p.iterations,
            max_violation: p.max_violation,
            min_clearance_m: p.min_clearance_m,
            tightest_constraint: p.tightest.to_string(),
            final_position_error_m: p.final_position_error_m,
            solve_ms: p.solve_ms,
            intervals: args.intervals,
            candidate_t_f_s: p
                .candidate_t_f
                .iter()
                .map(|t| t.is_finite().then_some(*t))
                .collect(),
        };
        out.set(slot, serde_json::to_vec_pretty(&sum)?);
    }
    out.set_opt(plot_slot, || Ok(figure(&s, &p)?.into_bytes()))?;
    out.commit()?;
    if !p.converged {
        anyhow::bail!(
            "the solve did not converge (best violation {:.2e}, min clearance {:+.4} m): the written path is not verified",
            p.max_violation,
            p.min_clearance_m
        );
    }
    Ok(())
}

fn circle(c: [f64; 2], r: f64) -> Vec<(f64, f64)> {
    (0..=120)
        .map(|i| {
            let a = 2.0 * std::f64::consts::PI * f64::from(i) / 120.0;
            (c[0] + r * a.cos(), c[1] + r * a.sin())
        })
        .collect()
}

/// A planner ellipse as the figures draw it.
pub fn obstacle(e: &twobot_plan::Ellipse) -> twobot_plot::EllipseObstacle {
    twobot_plot::EllipseObstacle {
        cx_m: e.cx,
        cy_m: e.cy,
        a_m: e.a,
        b_m: e.b,
        rho_rad: e.rho,
    }
}

fn figure(s: &Scenario, p: &twobot_plan::Plan) -> Result<String> {
    let mut geo = vec![
        Series {
            name: "path".into(),
            points: p.states.iter().map(|x| (x[0], x[1])).collect(),
        },
        Series {
            name: "visibility ring r_max".into(),
            points: circle(s.stationary, s.r_max),
        },
    ];
    // Tunnel walls (finite ones), drawn across the ring's extent.
    let (xr, yr) = (
        [s.stationary[0] - s.r_max, s.stationary[0] + s.r_max],
        [s.stationary[1] - s.r_max, s.stationary[1] + s.r_max],
    );
    for (k, x) in s.x_bounds.iter().enumerate().filter(|(_, x)| x.is_finite()) {
        geo.push(Series {
            name: format!("x {} bound", ["lower", "upper"][k]),
            points: vec![(*x, yr[0]), (*x, yr[1])],
        });
    }
    for (k, y) in s.y_bounds.iter().enumerate().filter(|(_, y)| y.is_finite()) {
        geo.push(Series {
            name: format!("y {} bound", ["lower", "upper"][k]),
            points: vec![(xr[0], *y), (xr[1], *y)],
        });
    }
    // Obstacles filled, their ε margin outlined; the stationary robot's ε circle outlined.
    let ellipse = |e: &twobot_plan::Ellipse, grow: f64| obstacle(e).outline(grow);
    let rect = |r: &twobot_plan::Rectangle, grow: f64| {
        let (a, b) = (r.p + grow, r.q + grow);
        vec![
            (r.cx - a, r.cy - b),
            (r.cx + a, r.cy - b),
            (r.cx + a, r.cy + b),
            (r.cx - a, r.cy + b),
            (r.cx - a, r.cy - b),
        ]
    };
    let mut outlines = Vec::new();
    for e in &s.ellipses {
        outlines.push(plot::Outline {
            name: "obstacle".into(),
            points: ellipse(e, 0.0),
            filled: true,
        });
    }
    for r in &s.rectangles {
        outlines.push(plot::Outline {
            name: "obstacle".into(),
            points: rect(r, 0.0),
            filled: true,
        });
    }
    let margin = format!("ε = {} m margin", s.eps);
    for e in &s.ellipses {
        outlines.push(plot::Outline {
            name: margin.clone(),
            points: ellipse(e, s.eps),
            filled: false,
        });
    }
    for r in &s.rectangles {
        outlines.push(plot::Outline {
            name: margin.clone(),
            points: rect(r, s.eps),
            filled: false,
        });
    }
    outlines.push(plot::Outline {
        name: margin,
        points: circle(s.stationary, s.eps),
        filled: false,
    });
    let t = &p.t;
    let time = |f: &dyn Fn(usize) -> f64| {
        t.iter()
            .enumerate()
            .map(|(k, tk)| (*tk, f(k)))
            .collect::<Vec<_>>()
    };
    let series = |name: &str, points| Series {
        name: name.into(),
        points,
    };
    plot::render_panels(
        &format!(
            "twobot plan: t_f = {:.3} s ({}), N = {}, {} obstacles",
            p.t_f,
            if p.converged {
                "converged"
            } else {
                "NOT converged"
            },
            p.t.len().saturating_sub(1),
            s.ellipses.len() + s.rectangles.len()
        ),
        &[
            plot::Panel {
                caption: "trajectory and constraints (equal axes)".into(),
                x_label: "x [m]".into(),
                y_label: "y [m]".into(),
                series: geo,
                markers: vec![
                    plot::Marker {
                        name: "start".into(),
                        at: (s.start[0], s.start[1]),
                    },
                    plot::Marker {
                        name: "target".into(),
                        at: (s.target[0], s.target[1]),
                    },
                    plot::Marker {
                        name: "stationary robot".into(),
                        at: (s.stationary[0], s.stationary[1]),
                    },
                ],
                outlines,
                equal_aspect: true,
                ..plot::Panel::default()
            },
            plot::Panel::lines(
                "heading",
                "t [s]",
                "θ [°] (counter-clockwise from +x)",
                vec![series("θ", time(&|k| p.states[k][2].to_degrees()))],
            ),
            plot::Panel::lines(
                "speed",
                "t [s]",
                "v [m/s]",
                vec![series("v", time(&|k| p.controls[k][0]))],
            ),
            plot::Panel::lines(
                "turn rate",
                "t [s]",
                "ω [°/s] (counter-clockwise)",
                vec![series("ω", time(&|k| p.controls[k][1].to_degrees()))],
            ),
        ],
    )
    .map_err(Into::into)
}
