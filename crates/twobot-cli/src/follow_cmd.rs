//! `twobot follow`: closed-loop polar path following (twobot-follow) on a straight line to a
//! target or on a polynomial fitted to a planner trajectory.

use std::path::PathBuf;

use anyhow::Result;
use serde::Serialize;
use twobot_follow::{
    Controller, DesiredPath, Gains, PolarFrame, PolyPath, Se2, SimConfig, StraightLine, simulate,
};

use crate::common::numbers;
use crate::io::{Table, csv_bytes, input_err};
use crate::output::Outputs;
use twobot_plot::{self as plot, Series};

/// The thesis' control rate, loops per metre.
const DEFAULT_RATE_PER_M: f64 = 1e4;

/// A peak turn rate above this is reported (without --w-max-deg-s), °/s.
const WARN_PEAK_W_DEG_S: f64 = 90.0;

/// Arguments of `twobot follow`. Defaults are the thesis' Table 7.8 scenario. Headings in
/// degrees counter-clockwise from +x (REP-103), as in every file of the workspace.
#[derive(clap::Args)]
pub struct Args {
    /// Stationary robot position `X,Y` (m).
    #[arg(
        long,
        value_name = "X,Y",
        default_value = "0,0",
        allow_hyphen_values = true
    )]
    pub stationary: String,
    /// Start pose `X,Y,THETA_DEG` (m, m, degrees counter-clockwise from +x, REP-103); default
    /// (−15, 0) heading along the path (or the trajectory's first pose with --path).
    #[arg(long, value_name = "X,Y,THETA_DEG", allow_hyphen_values = true)]
    pub start: Option<String>,
    /// Target `X,Y` (m) for a straight path; default as in Table 7.8: 21.2 m from the
    /// stationary robot, 45° clockwise from the start.
    #[arg(
        long,
        value_name = "X,Y",
        conflicts_with = "path",
        allow_hyphen_values = true
    )]
    pub target: Option<String>,
    /// A trajectory CSV (`x_m`, `y_m`, optionally `theta_deg` counter-clockwise from +x, as
    /// `twobot plan` writes) to follow through a least-squares polynomial r_d(α).
    #[arg(long, value_name = "TRAJ.csv")]
    pub path: Option<PathBuf>,
    /// Order of the polynomial fitted to --path.
    #[arg(long, default_value_t = 5)]
    pub poly_order: usize,
    /// Speed, m/s.
    #[arg(
        long = "speed",
        visible_alias = "v",
        value_name = "M_S",
        default_value_t = 1.0
    )]
    pub v: f64,
    /// Damping ratio of the error dynamics (0.6 → 9.5 % overshoot, eq. 83).
    #[arg(long, default_value_t = 0.6)]
    pub zeta: f64,
    /// Settle (5 % heading error) after this fraction of the path length (eq. 84).
    #[arg(long, default_value_t = 0.5)]
    pub settle_frac: f64,
    /// Largest angular rate, °/s; above it the speed is lowered at constant curvature. Default:
    /// none, with a warning when the run's peak exceeds 90 °/s (a fast indoor robot's limit).
    #[arg(long)]
    pub w_max_deg_s: Option<f64>,
    /// Control loops per metre of travel [default: 10000, the thesis' rate, when --rate-hz is
    /// not given].
    #[arg(long, value_name = "PER_M", conflicts_with = "rate_hz")]
    pub rate: Option<f64>,
    /// Control loops per second (the rate per metre is this over --speed).
    #[arg(long, value_name = "HZ")]
    pub rate_hz: Option<f64>,
    /// Measurement noise on r (fraction of range), as in `twobot simulate`; off by default.
    #[arg(long, value_name = "F")]
    pub sigma_d: Option<f64>,
    /// Measurement noise on the bearings (α and φ), degrees; off by default.
    #[arg(long, value_name = "F")]
    pub sigma_alpha_deg: Option<f64>,
    /// Seed of the measurement noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Time series CSV (default: standard output).
    #[arg(long, short, value_name = "SERIES.csv")]
    pub out: Option<PathBuf>,
    /// Summary JSON.
    #[arg(long, value_name = "SUMMARY.json")]
    pub json: Option<PathBuf>,
    /// Figure: path vs desired path, e_r and e_φ over distance, ω over time (SVG).
    #[arg(long, value_name = "FIG.svg")]
    pub plot: Option<PathBuf>,
}

#[derive(Serialize)]
struct SeriesRow {
    t_s: f64,
    s_m: f64,
    x_m: f64,
    y_m: f64,
    theta_deg: f64,
    r_m: f64,
    alpha_deg: f64,
    phi_deg: f64,
    e_r_m: f64,
    e_phi: f64,
    v_m_s: f64,
    w_deg_s: f64,
}

#[derive(Serialize)]
struct SummaryJson {
    max_cross_track_m: f64,
    final_position_error_m: f64,
    settling_distance_m: f64,
    overshoot_pct: f64,
    peak_w_deg_s: f64,
    path_length_m: f64,
    saturated: bool,
    reached: bool,
    time_s: f64,
    min_v_m_s: f64,
    near_singular_ticks: usize,
    desired_path: &'static str,
    desired_length_m: f64,
    k1: f64,
    k2: f64,
    zeta: f64,
    poly_order: Option<usize>,
    poly_residual_rms_m: Option<f64>,
    poly_residual_max_m: Option<f64>,
}

fn read_trajectory(file: &std::path::Path) -> Result<Vec<(f64, f64, Option<f64>)>> {
    let t = Table::read(file)?;
    let cx = t.column("x_m")?;
    let cy = t.column("y_m")?;
    let ch = t.column("theta_deg").ok();
    if ch.is_none() && t.column("heading_deg").is_ok() {
        return Err(input_err(format!(
            "{}: column 'heading_deg' (clockwise from +y) is no longer read: trajectories carry \
             'theta_deg', counter-clockwise from +x (REP-103): theta_deg = 90 − heading_deg",
            file.display()
        )));
    }
    if t.rows().len() < 2 {
        return Err(input_err(format!(
            "{}: a trajectory needs at least two points, the file has {}",
            file.display(),
            t.rows().len()
        )));
    }
    t.rows()
        .iter()
        .map(|row| {
            let x = t.number(row, cx, "x_m")?;
            let y = t.number(row, cy, "y_m")?;
            let h = match ch {
                Some(c) => Some(t.number(row, c, "theta_deg")?),
                None => None,
            };
            Ok((x, y, h))
        })
        .collect()
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let st = numbers("--stationary", &args.stationary, 2)?;
    // With --path every later failure (the fit, the gains from its length, the run's size)
    // comes from the trajectory: the message names its file.
    let bad = |e: twobot_follow::FollowError| match &args.path {
        Some(file) => input_err(format!("{}: {e}", file.display())),
        None => input_err(e.to_string()),
    };
    let rate = match (args.rate, args.rate_hz) {
        (Some(r), _) => r,
        (None, Some(hz)) => hz / args.v,
        (None, None) => DEFAULT_RATE_PER_M,
    };
    for (flag, v, ok) in [
        ("--speed", args.v, args.v > 0.0),
        ("--zeta", args.zeta, args.zeta > 0.0 && args.zeta < 1.0),
        ("--settle-frac", args.settle_frac, args.settle_frac > 0.0),
        (
            if args.rate_hz.is_some() {
                "--rate-hz"
            } else {
                "--rate"
            },
            rate,
            rate > 0.0,
        ),
    ] {
        if !(v.is_finite() && ok) {
            return Err(input_err(format!("{flag} {v}: out of range (see --help)")));
        }
    }
    let w_max = match args.w_max_deg_s {
        Some(w) if w.is_finite() && w > 0.0 => w.to_radians(),
        Some(w) => return Err(input_err(format!("--w-max-deg-s {w}: must be positive"))),
        None => f64::INFINITY,
    };

    // Start, target and the desired path.
    let mut out = Outputs::new(args.path.as_slice());
    let series_slot = out.declare("--out", args.out.as_deref())?;
    let json_slot = out.declare_opt("--json", args.json.as_deref())?;
    let plot_slot = out.declare_opt("--plot", args.plot.as_deref())?;
    let traj = args.path.as_deref().map(read_trajectory).transpose()?;
    let start_given = args
        .start
        .as_deref()
        .map(|s| numbers("--start", s, 3))
        .transpose()?;
    let (x0, y0) = match (&start_given, &traj) {
        (Some(s), _) => (s[0], s[1]),
        (None, Some(t)) => (t[0].0, t[0].1),
        (None, None) => (-15.0, 0.0),
    };
    let r0 = (x0 - st[0]).hypot(y0 - st[1]);
    if r0 < 1e-3 {
        return Err(input_err(format!(
            "the start ({x0}, {y0}) is on the stationary robot ({}, {}): r = {r0} m, no polar frame",
            st[0], st[1]
        )));
    }
    // α runs from the start towards the target (clockwise as in the thesis, or mirrored).
    let frame = match (&traj, &args.target) {
        (Some(t), _) => {
            let mut xy: Vec<(f64, f64)> = t.iter().map(|p| (p.0, p.1)).collect();
            xy[0] = (x0, y0);
            PolarFrame::along(st[0], st[1], &xy)
        }
        (None, Some(s)) => {
            let v = numbers("--target", s, 2)?;
            PolarFrame::towards(st[0], st[1], x0, y0, v[0], v[1])
        }
        (None, None) => PolarFrame::new(st[0], st[1], x0, y0),
    };
    let (path, kind, poly): (Box<dyn DesiredPath>, &str, Option<PolyPath>) = match &traj {
        Some(t) => {
            let pts: Vec<Se2> = t
                .iter()
                .map(|&(x, y, _)| Se2 { x, y, theta: 0.0 })
                .collect();
            let p = PolyPath::fit(&frame, &pts, args.poly_order).map_err(bad)?;
            (Box::new(p.clone()), "polynomial", Some(p))
        }
        None => {
            let (xe, ye) = match &args.target {
                Some(s) => {
                    let v = numbers("--target", s, 2)?;
                    (v[0], v[1])
                }
                None => frame.point(45f64.to_radians(), 21.2),
            };
            if (xe - x0).hypot(ye - y0) < 1e-9 {
                return Err(input_err("--target equals the start: nothing to follow"));
            }
            let target = frame.to_polar(
                &Se2 {
                    x: xe,
                    y: ye,
                    theta: 0.0,
                },
                0.0,
            );
            let line = StraightLine::new(r0, target.r, target.alpha).map_err(bad)?;
            (Box::new(line), "straight", None)
        }
    };
    let length = desired_length(&frame, path.as_ref());
    let psi0 = match (&start_given, &traj) {
        (Some(s), _) => s[2].to_radians(),
        (None, Some(t)) if t[0].2.is_some() => t[0].2.unwrap_or(0.0).to_radians(),
        _ => {
            // Along the desired path at its start.
            let (a, b) = (
                frame.point(0.0, path.eval(0.0).0),
                frame.point(1e-4, path.eval(1e-4).0),
            );
            (b.1 - a.1).atan2(b.0 - a.0)
        }
    };
    let gains = Gains::pole_placement(args.zeta, args.settle_frac * length).map_err(bad)?;
    let ctl = Controller {
        gains,
        v: args.v,
        w_max,
        min_denominator: 1e-3,
    };
    let noise = match (args.sigma_d, args.sigma_alpha_deg) {
        (None, None) => None,
        (sd, sa) => Some(twobot_follow::SeededNoise {
            model: crate::common::noise(sd.unwrap_or(0.0), sa.unwrap_or(0.0))?,
            seed: args.seed,
        }),
    };
    let cfg = SimConfig {
        noise,
        rate_per_m: rate,
        record_every: ((rate * length) / 5000.0).ceil().max(1.0) as usize,
        ..SimConfig::default()
    };
    let start = Se2 {
        x: x0,
        y: y0,
        theta: psi0,
    };
    let res = simulate(&frame, &start, path.as_ref(), &ctl, &cfg).map_err(bad)?;
    let s = res.summary;
    eprintln!(
        "twobot follow: {kind} path of {length:.3} m, k1 = {:.5}, k2 = {:.5}; {} after {:.3} m: \
         max cross-track {:.3e} m, final error {:.3e} m, overshoot {:.2} %, settled after {:.3} m, peak ω {:.1} °/s{}",
        gains.k1,
        gains.k2,
        if s.reached {
            "reached the target"
        } else {
            "gave up"
        },
        s.path_length_m,
        s.max_cross_track_m,
        s.final_position_error_m,
        s.overshoot_pct,
        s.settling_distance_m,
        s.peak_w.to_degrees(),
        if s.saturated {
            format!(", saturated (v down to {:.3} m/s)", s.min_v)
        } else {
            String::new()
        }
    );
    if args.w_max_deg_s.is_none() && s.peak_w.to_degrees() > WARN_PEAK_W_DEG_S {
        eprintln!(
            "twobot follow: warning: the peak turn rate {:.1} °/s exceeds {WARN_PEAK_W_DEG_S} °/s, \
             more than most robots can turn: --w-max-deg-s W keeps ω ≤ W by slowing down",
            s.peak_w.to_degrees()
        );
    }
    let rows: Vec<SeriesRow> = res
        .series
        .iter()
        .map(|m| SeriesRow {
            t_s: m.t,
            s_m: m.s,
            x_m: m.pose.x,
            y_m: m.pose.y,
            theta_deg: m.pose.theta.to_degrees(),
            r_m: m.polar.r,
            alpha_deg: m.polar.alpha.to_degrees(),
            phi_deg: m.polar.phi.to_degrees(),
            e_r_m: m.errors.e_r,
            e_phi: m.errors.e_phi,
            v_m_s: m.command.v,
            // Counter-clockwise positive (REP-103).
            w_deg_s: frame.world_rate(m.command.w).to_degrees(),
        })
        .collect();
    out.set(series_slot, csv_bytes(&rows)?);
    if let Some(slot) = json_slot {
        let j = SummaryJson {
            max_cross_track_m: s.max_cross_track_m,
            final_position_error_m: s.final_position_error_m,
            settling_distance_m: s.settling_distance_m,
            overshoot_pct: s.overshoot_pct,
            peak_w_deg_s: s.peak_w.to_degrees(),
            path_length_m: s.path_length_m,
            saturated: s.saturated,
            reached: s.reached,
            time_s: s.time_s,
            min_v_m_s: s.min_v,
            near_singular_ticks: s.near_singular_ticks,
            desired_path: kind,
            desired_length_m: length,
            k1: gains.k1,
            k2: gains.k2,
            zeta: args.zeta,
            poly_order: poly.as_ref().map(|_| args.poly_order),
            poly_residual_rms_m: poly.as_ref().map(|p| p.residual_rms),
            poly_residual_max_m: poly.as_ref().map(|p| p.residual_max),
        };
        out.set(slot, serde_json::to_vec_pretty(&j)?);
    }
    if let Some(slot) = plot_slot {
        let n = 400;
        let desired: Vec<(f64, f64)> = (0..=n)
            .map(|i| {
                let a = path.alpha_end() * f64::from(i) / f64::from(n);
                frame.point(a, path.eval(a).0)
            })
            .collect();
        let w: Vec<(f64, f64)> = res
            .series
            .iter()
            .map(|m| (m.t, frame.world_rate(m.command.w).to_degrees()))
            .collect();
        // One first-tick correction can dwarf the rest of the run: the axis then shows the
        // run after its first 2 % and the caption names the peak.
        let t_end = w.last().map_or(0.0, |p| p.0);
        let later: Vec<f64> = w
            .iter()
            .filter(|p| p.0 > 0.02 * t_end)
            .map(|p| p.1)
            .collect();
        let (lo, hi) = later
            .iter()
            .fold((0.0f64, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        let span = (hi - lo).max(1.0);
        let (peak_t, peak) =
            w.iter().copied().fold(
                (0.0, 0.0f64),
                |a, p| if p.1.abs() > a.1.abs() { p } else { a },
            );
        let clip = peak < lo - 0.5 * span || peak > hi + 0.5 * span;
        let target = desired.last().copied().unwrap_or((x0, y0));
        let svg = plot::render_panels(
            &format!(
                "twobot follow: {kind} path of {length:.2} m, v = {} m/s, ζ = {}, start ({x0}, {y0}, {:.1}°)",
                args.v,
                args.zeta,
                psi0.to_degrees()
            ),
            &[
                plot::Panel {
                    caption: "path (equal axes)".into(),
                    x_label: "x [m]".into(),
                    y_label: "y [m]".into(),
                    series: vec![
                        Series {
                            name: "desired".into(),
                            points: desired,
                        },
                        Series {
                            name: "travelled".into(),
                            points: res.series.iter().map(|m| (m.pose.x, m.pose.y)).collect(),
                        },
                    ],
                    markers: vec![
                        plot::Marker {
                            name: "stationary robot".into(),
                            at: (st[0], st[1]),
                        },
                        plot::Marker {
                            name: "target".into(),
                            at: target,
                        },
                    ],
                    equal_aspect: true,
                    ..plot::Panel::default()
                },
                plot::Panel::lines(
                    "errors over distance",
                    "s [m]",
                    "e_r [m], e_φ [1]",
                    vec![
                        Series {
                            name: "e_r".into(),
                            points: res.series.iter().map(|m| (m.s, m.errors.e_r)).collect(),
                        },
                        Series {
                            name: "e_φ".into(),
                            points: res.series.iter().map(|m| (m.s, m.errors.e_phi)).collect(),
                        },
                    ],
                ),
                plot::Panel {
                    y_limits: clip.then_some((lo - 0.1 * span, hi + 0.1 * span)),
                    ..plot::Panel::lines(
                        &if clip {
                            format!(
                                "turn rate (axis clipped: peak {peak:.0} °/s at t = {peak_t:.2} s)"
                            )
                        } else {
                            "turn rate".to_owned()
                        },
                        "t [s]",
                        "ω [°/s] (counter-clockwise)",
                        vec![Series {
                            name: "ω".into(),
                            points: w,
                        }],
                    )
                },
            ],
        )?;
        out.set(slot, svg.into_bytes());
    }
    out.commit()
}

/// Length of the desired path (polyline of 2000 pieces), m.
fn desired_length(frame: &PolarFrame, path: &dyn DesiredPath) -> f64 {
    let n = 2000;
    let mut prev = frame.point(0.0, path.eval(0.0).0);
    let mut l = 0.0;
    for i in 1..=n {
        let a = path.alpha_end() * f64::from(i) / f64::from(n);
        let p = frame.point(a, path.eval(a).0);
        l += (p.0 - prev.0).hypot(p.1 - prev.1);
        prev = p;
    }
    l
}
