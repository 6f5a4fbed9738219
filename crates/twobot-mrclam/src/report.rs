//! The report of a dataset's run, as Markdown: the configurations against the truth, per
//! robot, the thesis' single steps on the mutual pairs, and the sensors measured against the
//! truth.

use std::fmt::Write as _;

use crate::correlation::CLIP;

use twobot_geom::MeasurementNoise;

use crate::{
    Calibration, ConfigResult, Dataset, InflationFit, MrclamError, MutualPair, RangeCorrection,
    RunOptions, SensorStats, SingleStepStats, single_steps,
};

/// One row of the single-step table.
#[derive(Debug, Clone, PartialEq)]
pub struct SingleStepRow {
    /// Whether the range is the observer's or both robots' mean.
    pub averaged_range: bool,
    /// The sensor model's name.
    pub model: String,
    /// σ_d used (fraction of range; σ_d/√2 when averaged).
    pub sigma_d: f64,
    /// σ_α used, rad.
    pub sigma_alpha_rad: f64,
    /// The errors.
    pub stats: SingleStepStats,
}

/// The single steps for each sensor model `(name, σ_d, σ_α rad)`, with the observer's range
/// and with both robots' mean range (whose error has σ_d/√2).
pub fn single_step_table(
    pairs: &[MutualPair],
    models: &[(&str, f64, f64)],
) -> Result<Vec<SingleStepRow>, MrclamError> {
    let mut rows = Vec::new();
    for averaged_range in [false, true] {
        for &(name, sd, sa) in models {
            let sigma_d = if averaged_range { sd / 2f64.sqrt() } else { sd };
            let noise = MeasurementNoise::new(sigma_d, sa)
                .map_err(|e| MrclamError::invalid("sensor model", e.to_string()))?;
            rows.push(SingleStepRow {
                averaged_range,
                model: name.to_owned(),
                sigma_d,
                sigma_alpha_rad: sa,
                stats: single_steps(pairs, &noise, averaged_range)?,
            });
        }
    }
    Ok(rows)
}

/// Everything a report shows.
pub struct Report<'a> {
    /// The dataset.
    pub dataset: &'a Dataset,
    /// How it was run.
    pub options: &'a RunOptions,
    /// Window start and length, s from the log's start.
    pub window_s: (f64, f64),
    /// The configurations.
    pub results: &'a [ConfigResult],
    /// Mutual pairs found, and the time tolerance.
    pub pairs: (usize, f64),
    /// The single-step table.
    pub single: &'a [SingleStepRow],
    /// The sensors against the truth.
    pub calibration: Option<Calibration>,
    /// How the range readings were corrected before the runs.
    pub range: RangeCorrection,
    /// The σ inflation this log asks for, where it was fitted.
    pub inflation: Option<InflationFit>,
}

fn f(v: f64, d: usize) -> String {
    if v.is_finite() {
        format!("{v:.d$}")
    } else {
        "—".into()
    }
}

/// The report as Markdown; with `timings`, the seconds each configuration took.
pub fn markdown(r: &Report<'_>, timings: bool) -> String {
    let ds = r.dataset;
    let o = r.options;
    let s = &o.build.sensors;
    let mut md = String::new();
    let name = ds
        .dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let readings = r.results.iter().map(|c| c.readings).max().unwrap_or(0);
    let _ = writeln!(
        md,
        "Dataset `{name}`: robots {}, window {:.1}-{:.1} s of the log ({:.1} s), {} readings used at most; {} readings of unknown barcodes set aside. Sensor model: ranges {}, range σ {:.2} % of range (at least {} m), bearing σ {:.2}°, velocity noise {} m/√s and {:.2}°/√s{}, time-stamp lag {} s; readings {}, gate {}; the filter keeps {} steps; the truth is Vicon, interpolated at the {} s nodes where it has samples within {} s.\n",
        ds.robots
            .iter()
            .map(|x| x.id.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        r.window_s.0,
        r.window_s.0 + r.window_s.1,
        r.window_s.1,
        readings,
        ds.unknown_barcodes.values().sum::<usize>(),
        if r.range.is_identity() {
            "as logged".to_owned()
        } else {
            format!(
                "the readings{} divided by {} (robots) and {} (landmarks)",
                if r.range.depth { " over cos β" } else { "" },
                r.range.robot_scale,
                r.range.landmark_scale
            )
        },
        100.0 * s.range_fraction,
        s.range_floor_m,
        s.bearing_rad.to_degrees(),
        s.velocity.sigma_v,
        s.velocity.sigma_w.to_degrees(),
        if o.build.sigma_inflation == 1.0 {
            String::new()
        } else {
            format!(
                ", the lasting σ's of the fusion (range, speed, slip) × {} (not the single steps')",
                o.build.sigma_inflation
            )
        },
        o.build.reading_lag_s,
        match o.kernel {
            twobot_fuse::Kernel::None => "without robust kernel".to_owned(),
            twobot_fuse::Kernel::Huber(k) => format!("Huber k = {k}"),
            twobot_fuse::Kernel::Cauchy(k) => format!("Cauchy k = {k}"),
        },
        o.gate.map_or("none".to_owned(), |p| format!("χ² {p}")),
        o.lag_steps,
        o.build.node_period_s,
        o.truth_max_dt_s,
    );
    for w in &ds.warnings {
        let _ = writeln!(md, "**Warning:** {w}\n");
    }
    let _ = writeln!(md, "### Configurations against the truth (team)\n");
    let _ = write!(
        md,
        "| configuration | mode | readings | gated | poses | position RMSE (m) | mean | median | max | heading RMSE (°) | NEES mean (ideal 3) | its 95 % bounds | poses inside χ²(3) 95 % | verdict | position NEES (ideal 2) | heading NEES (ideal 1) |"
    );
    if timings {
        let _ = write!(md, " time (s) |");
    }
    let _ = writeln!(md);
    let _ = writeln!(
        md,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|{}",
        if timings { "---|" } else { "" }
    );
    for c in r.results {
        let t = &c.evaluation.team;
        let p = &t.position_m;
        let (nees, bounds, inside, verdict) = match &t.nees {
            Some(n) => (
                f(n.mean, 2),
                format!("{:.2}-{:.2}", n.mean_bounds.0, n.mean_bounds.1),
                format!("{:.0} %", 100.0 * n.fraction_inside),
                n.verdict.to_string(),
            ),
            None => ("—".into(), "—".into(), "—".into(), "—".into()),
        };
        let part = |n: &Option<twobot_eval::NeesStats>| {
            n.map_or("—".into(), |n| {
                format!("{} ({})", f(n.mean, 2), n.verdict)
            })
        };
        let (nees_position, nees_heading) = (part(&t.nees_position), part(&t.nees_heading));
        let _ = write!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {nees} | {bounds} | {inside} | {verdict} | {nees_position} | {nees_heading} |",
            c.sources.describe(),
            c.mode.name(),
            c.readings,
            c.gated,
            t.matched,
            f(p.rmse, 3),
            f(p.mean, 3),
            f(p.median, 3),
            f(p.max, 3),
            f(t.heading_rad.rmse.to_degrees(), 2),
        );
        if timings {
            let tm = &c.timings;
            let _ = write!(
                md,
                " {:.2} |",
                tm.build_s + tm.filter_s + tm.smoother_s + tm.evaluate_s
            );
        }
        let _ = writeln!(md);
    }
    if let Some(fit) = &r.inflation {
        let _ = writeln!(
            md,
            "\nThe σ inflation this log asks for: {:.3} (`--sigma-inflation`; the factor on the range, speed and slip σ's at which the landmark smoother's position NEES is {:.3}, ideal 2, found in {} runs): the value to give logs of these robots that have no truth.",
            fit.factor, fit.position_nees, fit.runs
        );
    }
    let robots: Vec<u32> = ds.robots.iter().map(|x| x.id).collect();
    let _ = writeln!(md, "\n### Position RMSE per robot (m)\n");
    let _ = writeln!(
        md,
        "| configuration | mode | {} |",
        robots
            .iter()
            .map(|r| format!("robot {r}"))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(md, "|---|---|{}", "---|".repeat(robots.len()));
    for c in r.results {
        let cells: Vec<String> = robots
            .iter()
            .map(|id| {
                c.evaluation
                    .robots
                    .iter()
                    .find(|x| x.robot == *id)
                    .map_or("—".into(), |x| f(x.summary.position_m.rmse, 3))
            })
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} |",
            c.sources.describe(),
            c.mode.name(),
            cells.join(" | ")
        );
    }
    fit_table(&mut md, r);
    speed_table(&mut md, r);
    correlation_table(&mut md, r);
    let _ = writeln!(
        md,
        "\n### The thesis' method: mutual pairs as single steps\n\n{} ordered pairs (robot A read B and B read A within {} s): A stands at its true pose, `(r, α_s, α_t)` = (A's range, A's bearing to B, B's bearing to A) gives B's pose by eq. 23-24 with the covariance of eq. 35, against B's true pose at A's reading. NEES over position (2-D, ideal 2); ellipse fractions at χ²₂ 2.279 (68.27 %) and 6.180 (95.45 %); median and p95 are R type-8 quantiles.\n",
        r.pairs.0, r.pairs.1
    );
    let _ = writeln!(
        md,
        "| range | sensor model | σ_d | σ_α (°) | n | mean pos. error (m) | median | RMS | p95 | σ heading (°) | NEES (ideal 2) | in 68 % ellipse | in 95 % ellipse | \\|e_θ\\| ≤ 1σ | ≤ 2σ |"
    );
    let _ = writeln!(
        md,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for row in r.single {
        let st = &row.stats;
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} % | {:.3} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |",
            if row.averaged_range {
                "both robots' mean"
            } else {
                "observer's"
            },
            row.model,
            100.0 * row.sigma_d,
            row.sigma_alpha_rad.to_degrees(),
            st.n,
            st.position_mean_m,
            st.position_median_m,
            st.position_rms_m,
            st.position_p95_m,
            st.heading_std_rad.to_degrees(),
            st.nees_position,
            st.inside_68,
            st.inside_95,
            st.heading_1sigma,
            st.heading_2sigma,
        );
    }
    if let Some(c) = &r.calibration {
        let _ = writeln!(
            md,
            "\n### The sensors measured against the truth\n\nEach reading against the truth interpolated at its time, shifted by the time-stamp lag that makes the robot-to-robot bearing errors tightest ({:.3} s, searched ±0.2 s in 5 ms steps). Gross: beyond 5 robust σ of the median in range or bearing. This calibration uses the truth; the runs above use only the flags' sensor model.\n",
            c.lag_s
        );
        let _ = writeln!(
            md,
            "| readings | n | range bias | range σ (no gross) | range robust σ | bearing bias (°) | bearing σ (no gross, °) | bearing robust σ (°) | gross |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
        let per_robot: Vec<(String, &SensorStats)> = c
            .landmarks_per_robot
            .iter()
            .map(|(id, st)| (format!("landmark, robot {id}"), st))
            .collect();
        let rows = [
            ("robot-to-robot".to_owned(), &c.robots),
            ("landmark".to_owned(), &c.landmarks),
        ];
        for (name, st) in rows.into_iter().chain(per_robot) {
            let _ = writeln!(
                md,
                "| {name} | {} | {} % | {} % | {} % | {} | {} | {} | {} % |",
                st.n,
                f(100.0 * st.range_bias, 2),
                f(100.0 * st.range_sigma, 2),
                f(100.0 * st.range_mad, 2),
                f(st.bearing_bias_rad.to_degrees(), 3),
                f(st.bearing_sigma_rad.to_degrees(), 3),
                f(st.bearing_mad_rad.to_degrees(), 3),
                f(100.0 * st.gross, 1),
            );
        }
        let depth = [
            ("robot-to-robot", c.robots_depth),
            ("landmark", c.landmarks_depth),
        ];
        if depth.iter().any(|(_, d)| d.is_some()) {
            let _ = writeln!(
                md,
                "\nThe range readings as depths (`--range-depth`): the relative range error fitted as `e₀ + e₂ β²` in the bearing β as read (a depth along the optical axis reads `cos β ≈ 1 − β²/2` of the range: `e₂ ≈ −(1 + e₀)/2`), and the readings divided by `cos β`: their median scale against the truth (`--range-scale ROBOTS,LANDMARKS`) and the spread left about it.\n\n| readings | e₀ | e₂ (per rad²) | −(1 + e₀)/2 | scale | range σ (no gross) | range robust σ |\n|---|---|---|---|---|---|---|"
            );
            for (name, d) in depth {
                if let Some(d) = d {
                    let _ = writeln!(
                        md,
                        "| {name} | {} % | {} | {} | {} | {} % | {} % |",
                        f(100.0 * d.offset, 2),
                        f(d.curvature, 3),
                        f(-0.5 * (1.0 + d.offset), 3),
                        f(d.scale, 4),
                        f(100.0 * d.sigma, 2),
                        f(100.0 * d.mad, 2),
                    );
                }
            }
        }
    }
    if let Some(c) = &r.calibration {
        let od = &c.odometry;
        let _ = writeln!(
            md,
            "\nThe velocity commands over {} one-second windows (all robots), integrated and set against the motion the truth shows: forward error (true − commanded) {:+.4} m/s on average, σ {:.4} m/√s; turn error {:+.3}°/s on average, σ {:.2}°/√s; the speed that fits the truth best (least squares) is {:.3} times the commanded; its speed error lasts (the truth's path length less the scale times the commanded distance: {}, where white noise would keep one figure), and so does its turn error with the commands followed late as the fusion follows them ({}); the truth's slip (its sideways motion beyond what a unicycle turning as it turned makes) is {}; the robots follow their commands {:.2} s late (the shift that brings the commanded turn rate nearest the truth's; per robot {}) (the run's model: white noise of {} m/√s, {:.2}°/√s, slip {} m/√s, command lag {} s, speed scale {}, turn offset {:+.3}°/s).",
            od.n,
            od.forward_bias_m_s,
            od.forward_sigma_m_sqrt_s,
            od.turn_bias_rad_s.to_degrees(),
            od.turn_sigma_rad_sqrt_s.to_degrees(),
            od.speed_scale,
            if od.speed_drift.is_empty() {
                "the log is too short for two windows of any length".to_owned()
            } else {
                od.speed_drift
                    .iter()
                    .map(|(w, d)| format!("{:.1} mm/√s over {w} s", 1e3 * d))
                    .collect::<Vec<_>>()
                    .join(", ")
            },
            if od.turn_drift.is_empty() {
                "the log is too short for two windows of any length".to_owned()
            } else {
                od.turn_drift
                    .iter()
                    .map(|(w, d)| format!("{:.2}°/√s over {w} s", d.to_degrees()))
                    .collect::<Vec<_>>()
                    .join(", ")
            },
            od.slip
                .iter()
                .map(|(w, d)| format!("{:.1} mm/√s over {w} s", 1e3 * d))
                .collect::<Vec<_>>()
                .join(", "),
            od.command_lag_s,
            od.command_lags
                .iter()
                .map(|(id, l)| format!("{id}: {l:.2} s"))
                .collect::<Vec<_>>()
                .join(", "),
            s.velocity.sigma_v,
            s.velocity.sigma_w.to_degrees(),
            s.velocity.sigma_slip,
            o.build.command_lag_s,
            o.build.speed_scale,
            o.build.turn_offset_rad_s.to_degrees(),
        );
    }
    if timings {
        let _ = writeln!(
            md,
            "\n### Where the time goes (s)\n\n| configuration | mode | build (odometry integration) | filter | smoother | evaluation | smoother iterations |\n|---|---|---|---|---|---|---|"
        );
        for c in r.results {
            let t = &c.timings;
            let _ = writeln!(
                md,
                "| {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {} |",
                c.sources.describe(),
                c.mode.name(),
                t.build_s,
                t.filter_s,
                t.smoother_s,
                t.evaluate_s,
                if c.mode == crate::Mode::Smoother {
                    c.iterations.to_string()
                } else {
                    "—".into()
                }
            );
        }
    }
    md
}

/// The speed scales the smoothers estimated, beside the ones the truth shows.
fn speed_table(md: &mut String, r: &Report<'_>) {
    let estimated: Vec<&ConfigResult> = r
        .results
        .iter()
        .filter(|c| !c.speed_scales.0.is_empty())
        .collect();
    if estimated.is_empty() {
        return;
    }
    let robots: Vec<u32> = r.dataset.robots.iter().map(|x| x.id).collect();
    let _ = writeln!(
        md,
        "\n### The commands' speed scale\n\nThe smoothers estimate {} with the poses (`--estimate-speed {}`; the speed the robots drive at is the scale times the commanded, the filters use the commands as given); the last row is the least-squares scale against the truth over 1 s windows (the calibration below).\n",
        if r.options.speed == crate::SpeedEstimate::PerRobot {
            "one scale per robot"
        } else {
            "one scale for the team"
        },
        r.options.speed.name()
    );
    let _ = writeln!(
        md,
        "| configuration | rounds | {} |\n|---|---|{}",
        robots
            .iter()
            .map(|id| format!("robot {id}"))
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(robots.len())
    );
    let cell = |list: &[(u32, f64)], id: u32| {
        list.iter()
            .find(|(r, _)| *r == id)
            .map_or("—".to_owned(), |(_, s)| format!("{s:.3}"))
    };
    for c in estimated {
        let _ = writeln!(
            md,
            "| {} | {} | {} |",
            c.sources.describe(),
            c.speed_scales.1,
            robots
                .iter()
                .map(|&id| cell(&c.speed_scales.0, id))
                .collect::<Vec<_>>()
                .join(" | ")
        );
    }
    if let Some(cal) = &r.calibration {
        let _ = writeln!(
            md,
            "| the truth (team {:.3}) | — | {} |",
            cal.odometry.speed_scale,
            robots
                .iter()
                .map(|&id| cell(&cal.odometry.speed_scales, id))
                .collect::<Vec<_>>()
                .join(" | ")
        );
    }
}

/// How long the landmark readings' errors last, against the landmark smoother's estimate.
fn correlation_table(md: &mut String, r: &Report<'_>) {
    let Some(c) =
        crate::ConfigResult::find(r.results, crate::Sources::Landmarks, crate::Mode::Smoother)
    else {
        return;
    };
    let rows = crate::residual_correlation(r.dataset, &c.estimates, 0.5);
    let _ = writeln!(
        md,
        "\n### How long a reading's error lasts\n\nThe landmark readings' residuals against the landmark smoother's poses (interpolated between its nodes; no truth), correlated between two readings of the same landmark by the same robot, by the time between them (residuals clipped at {CLIP} robust σ). Range errors that last for seconds are what `--burst` models: range readings of one subject within that window ({} s in this run) share one reading's information.\n",
        r.options.build.burst_s
    );
    let _ = writeln!(
        md,
        "| time apart (s) | pairs | range residuals' correlation | bearing residuals' correlation |\n|---|---|---|---|"
    );
    for row in rows {
        let _ = writeln!(
            md,
            "| {}-{} | {} | {} | {} |",
            row.lo_s,
            row.hi_s,
            row.pairs,
            f(row.range, 2),
            f(row.bearing, 2)
        );
    }
    if let Some(l) = crate::lag_from_residuals(r.dataset, &c.estimates, 0.5) {
        let _ = writeln!(
            md,
            "\nThe same residuals give the camera's time-stamp lag: a reading taken `lag` before its stamp saw a landmark from the heading of `lag` earlier, so its bearing residual is `ω·lag`; the landmark bearings' residuals regress on the observer's commanded turn rate with slope {:.1} ± {:.1} ms ({} readings){}.\n",
            1e3 * l.lag_s,
            1e3 * l.sigma_s,
            l.n,
            r.calibration.as_ref().map_or(String::new(), |c| format!(
                "; the calibration against the truth below finds {:.0} ms",
                1e3 * c.lag_s
            ))
        );
    }
}

/// The smoothers' fit to their own measurements.
fn fit_table(md: &mut String, r: &Report) {
    let fits: Vec<(&ConfigResult, &crate::Fit)> = r
        .results
        .iter()
        .filter_map(|c| c.fit.as_ref().map(|f| (c, f)))
        .collect();
    if fits.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "\n### The smoothers' fit to their measurements (no truth)\n\nThe whitened squared residuals at each smoother's optimum, by kind (gated readings left out): their mean per scalar (a little under 1 when the σ's fit: the estimate takes a share of the information) and their median over χ²(dim)'s (1 when the σ's fit, whatever the tails), and χ² over its degrees of freedom for all. A user without a truth has these: they say whether the σ's are too narrow for the residuals (above 1) or too wide (below); errors that the estimate follows, correlated in time, they cannot show, and only a truth reveals those.\n\n| configuration | odometry: mean / median | robot-to-robot: mean / median | landmarks: mean / median | χ²/dof |\n|---|---|---|---|---|"
    );
    let cell = |k: Option<crate::KindFit>| {
        k.map_or("—".to_owned(), |k| {
            format!("{} / {}", f(k.mean_per_dim, 2), f(k.median_ratio, 2))
        })
    };
    for (c, fit) in fits {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} |",
            c.sources.describe(),
            cell(fit.odometry),
            cell(fit.robots),
            cell(fit.landmarks),
            f(fit.chi2_per_dof, 2)
        );
    }
}
