//! `cargo xtask mrclam [DATASET_DIR] [--check]`: real robots. Reads the raw UTIAS MRCLAM
//! dataset 6 (Leung et al., IJRR 2011; beside the project in
//! `shared/data/mrclam/MRCLAM_Dataset6`, not part of its source) with twobot-mrclam, runs
//! every configuration of `twobot mrclam --landmarks` with its defaults, and writes
//! `docs/mrclam.md` and its figures (`docs/figures/mrclam_*.svg`); with `--check`, fails
//! instead when a committed file differs from what the data gives.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use twobot_eval::Trajectory;
use twobot_mrclam::{
    Calibration, ConfigResult, Dataset, RangeCorrection, Report, RunOptions, Sources, SpeedEstimate,
};

/// The sensor models of the single-step table: `(name, σ_d, σ_α in degrees)`.
const MODELS: [(&str, f64, f64); 3] = [
    ("thesis experiment (sec. 6.3)", 0.01, 0.3),
    ("thesis Monte Carlo (sec. 5)", 0.02, 0.5),
    ("measured on MRCLAM 6-7 (the default)", 0.043, 0.79),
];

/// The team's position RMSE of the smoother fusing `s`.
pub(crate) fn smoother_rmse(results: &[twobot_mrclam::ConfigResult], s: Sources) -> f64 {
    smoother(results, s).map_or(f64::NAN, |c| c.evaluation.team.position_m.rmse)
}

/// The team's mean NEES of the smoother fusing `s`.
fn smoother_nees(results: &[twobot_mrclam::ConfigResult], s: Sources) -> f64 {
    smoother(results, s)
        .and_then(|c| c.evaluation.team.nees)
        .map_or(f64::NAN, |n| n.mean)
}

/// Configuration `s`'s smoother run.
fn smoother(
    results: &[twobot_mrclam::ConfigResult],
    s: Sources,
) -> Option<&twobot_mrclam::ConfigResult> {
    ConfigResult::find(results, s, twobot_mrclam::Mode::Smoother)
}

/// The position and heading parts of the team NEES of configuration `s`'s smoother.
pub(crate) fn smoother_nees_parts(
    results: &[twobot_mrclam::ConfigResult],
    s: Sources,
) -> (f64, f64) {
    let team = smoother(results, s).map(|c| &c.evaluation.team);
    let mean = |n: Option<twobot_eval::NeesStats>| n.map_or(f64::NAN, |n| n.mean);
    (
        mean(team.and_then(|t| t.nees_position)),
        mean(team.and_then(|t| t.nees_heading)),
    )
}

/// The header of a table with one row per variant and a column per configuration of `results`.
pub(crate) fn variant_header(results: &[ConfigResult]) -> String {
    format!(
        "| variant | {} |\n|---|{}\n",
        results
            .iter()
            .map(|c| format!("{} ({})", c.sources.describe(), c.mode.name()))
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(results.len())
    )
}

/// `ds` with each robot's landmark readings freed of the range and bearing bias the
/// calibration finds for that robot (range over `1 + bias`, bearing less its bias): a
/// correction with the truth.
fn unbiased_landmarks(ds: &Dataset, calibration: Option<&Calibration>) -> Dataset {
    let mut out = ds.clone();
    let per_robot = calibration.map_or(&[][..], |c| &c.landmarks_per_robot[..]);
    for r in &mut out.robots {
        let Some((_, st)) = per_robot.iter().find(|(id, _)| *id == r.id) else {
            continue;
        };
        for m in &mut r.readings {
            if matches!(
                ds.subject(m.barcode),
                Some(twobot_mrclam::Subject::Landmark(_))
            ) {
                m.range_m /= 1.0 + st.range_bias;
                m.bearing_rad = twobot_geom::wrap_angle(m.bearing_rad - st.bearing_bias_rad);
            }
        }
    }
    out
}

/// `ours` against `theirs` in words: "12 % below", "3 % above".
fn versus(ours: f64, theirs: f64) -> String {
    let pct = 100.0 * (ours / theirs - 1.0);
    if pct < 0.0 {
        format!("{:.0} % below", -pct)
    } else {
        format!("{pct:.0} % above")
    }
}

/// Generates (or checks) the document and figures.
pub fn run(root: &Path, dir: Option<&str>, check: bool) -> Result<()> {
    let dir: PathBuf = dir.map_or_else(
        || root.join("../shared/data/mrclam/MRCLAM_Dataset6"),
        PathBuf::from,
    );
    let ds = Dataset::load(&dir)
        .with_context(|| format!("{} (pass the dataset folder as an argument)", dir.display()))?;
    let o = RunOptions::recommended();
    let results = twobot_mrclam::run(&ds, &o, |_| {})?;
    let pair_dt = 0.05;
    let pairs = twobot_mrclam::mutual_pairs(&ds, pair_dt, 0.05)?;
    let models: Vec<(&str, f64, f64)> = MODELS
        .iter()
        .map(|&(n, sd, sa)| (n, sd, sa.to_radians()))
        .collect();
    let single = twobot_mrclam::single_step_table(&pairs, &models)?;
    let calibration = twobot_mrclam::calibrate(&ds);
    let window = twobot_mrclam::build(&ds, &o.build)?.window;
    let report = Report {
        dataset: &ds,
        options: &o,
        window_s: (window.0 - ds.span().0, window.1 - window.0),
        results: &results,
        pairs: (pairs.len(), pair_dt),
        single: &single,
        calibration: calibration.clone(),
        range: RangeCorrection::default(),
        inflation: None,
    };
    let mut md = String::new();
    let _ = writeln!(md, "# Real robots: MRCLAM dataset 6\n");
    let _ = writeln!(
        md,
        "Generated by `cargo xtask mrclam` (the same runs as `twobot mrclam DATASET_DIR --landmarks` with its defaults) from the raw files of the UTIAS Multi-Robot Cooperative Localization and Mapping dataset, dataset 6: K. Y. K. Leung, Y. Halpern, T. D. Barfoot, H. H. T. Liu, \"The UTIAS multi-robot cooperative localization and mapping dataset\", *International Journal of Robotics Research* 30(8):969-974, 2011. Five robots drive about a room for 15 minutes; each logs its velocity commands and monocular range and bearing to the barcodes on the other robots and on 15 landmarks; Vicon gives the truth. The files sit beside the project in `shared/data/mrclam/MRCLAM_Dataset6`; they are not part of its source (a one-minute excerpt, `fixtures/mrclam/excerpt`, is, for the tests).\n"
    );
    let _ = writeln!(
        md,
        "Every robot's pose at the window's start is taken from the truth (its only use before evaluation); the estimates at the nodes are compared with the truth there. Position errors are of the robots' absolute positions (no alignment); NEES is of `(x, y, θ)` against the marginal covariance (and, in the last two columns, of `(x, y)` against its position block and of `θ` alone, ideal 2 and 1), with the two-sided 95 % bounds of its mean for the number of poses (which assume independent errors: along a trajectory they are correlated, so the bounds are narrow and the fraction of poses inside χ²(3)'s 95 % interval says as much; the range one log's mean NEES takes when the model is right is in the section on the model worlds below).\n"
    );
    md.push_str(&twobot_mrclam::markdown(&report, false));
    let dr = smoother_rmse(&results, Sources::Odometry);
    let rr = smoother_rmse(&results, Sources::RobotToRobot);
    let lm = smoother_rmse(&results, Sources::Landmarks);
    let given = single
        .iter()
        .find(|r| !r.averaged_range && r.model.starts_with("measured"));
    let thesis = single
        .iter()
        .find(|r| !r.averaged_range && r.model.starts_with("thesis experiment"));
    let _ = writeln!(md, "\n### Figures\n");
    let _ = writeln!(
        md,
        "![team position error against time](figures/mrclam_team_error.svg)\n\n![NEES against time](figures/mrclam_nees.svg)\n\n![robot 1's path](figures/mrclam_path_robot1.svg)\n"
    );
    let speed_scale = calibration.as_ref().map_or(1.0, |c| c.odometry.speed_scale);
    // The slip twobot-fuse assumes without a measurement (a tenth of the speed noise), and
    // twice the measured.
    let slip_low = twobot_fuse::odometry::DEFAULT_SLIP_FRACTION * o.build.sensors.velocity.sigma_v;
    let slip_high = 2.0 * o.build.sensors.velocity.sigma_slip;
    let cmd_lag = o.build.command_lag_s;
    let all_sigmas = twobot_mrclam::SIGMA_INFLATION;
    // The turn error's 1 s density with the commands followed late (the calibration).
    let turn_1s_deg = calibration
        .as_ref()
        .and_then(|c| c.odometry.turn_drift.first())
        .map_or(f64::NAN, |(_, d)| d.to_degrees());
    let (sv, sw) = (
        1.5 * o.build.sensors.velocity.sigma_v,
        1.5 * o.build.sensors.velocity.sigma_w.to_degrees(),
    );
    // What the sensor model's knobs do: the same runs with the lag the calibration finds, with
    // other velocity noise, and with the speed scale left alone, estimated per robot, or taken
    // from the truth.
    let _ = writeln!(md, "### The sensor model's knobs\n");
    let _ = writeln!(
        md,
        "The same runs with a 40 ms time-stamp lag (`--lag 0.04`, about what the calibration finds), with other velocity noise (`--velocity-sigma 0.02,2`, and 1.5 times the measured: `--velocity-sigma {sv:.4},{sw:.2}`), without the speed-scale estimate (`--estimate-speed none`), with a scale per robot (`--estimate-speed robot`), with the commands' speeds multiplied by the scale the truth shows instead (`--speed-scale {speed_scale:.3} --estimate-speed none`, a calibration with the truth), with every range reading independent (`--burst 0`) or only those within 1 s or 10 s sharing one reading's information (`--burst 1`, `--burst 10`; the default is 3 s: each range σ times √n for the n readings of one subject by one robot within the window), with the commands followed at their stamps (`--command-lag 0`; the default follows them {cmd_lag:.2} s late, what the calibration finds), and with the slip twobot-fuse assumes without a measurement (a tenth of the speed noise: `--slip-sigma {slip_low:.4}`) or twice the measured (`--slip-sigma {slip_high:.4}`), with the turn-rate noise the calibration measures over 1 s with the commands followed late (`--velocity-sigma {:.3},{turn_1s_deg:.2}`), with each robot's landmark readings freed of the range and bearing bias the calibration finds for that robot (range over `1 + bias`, bearing less its bias; a calibration with the truth, made on a copy of the dataset), with each range σ the fraction of the measured range instead of the predicted one (`--range-sigma-of-measured`), with the σ's of the errors that last (range, speed, slip) times {all_sigmas:.2} (`--sigma-inflation {all_sigmas:.2}`, what the log's first half asks for: the section on inflation below), and with every σ of the fusion times {all_sigmas:.2} (the bearing's and the turn rate's too: `--sigma-inflation {all_sigmas:.2} --sigma-alpha-deg {:.3} --velocity-sigma {:.3},{:.3}`): team position RMSE in metres and mean NEES (ideal 3) of each configuration.\n",
        o.build.sensors.velocity.sigma_v,
        all_sigmas * o.build.sensors.bearing_rad.to_degrees(),
        o.build.sensors.velocity.sigma_v,
        all_sigmas * o.build.sensors.velocity.sigma_w.to_degrees(),
    );
    struct Variant {
        /// What the prose below looks the row up by ("" for rows it does not quote).
        key: &'static str,
        name: String,
        burst_s: f64,
        lag_s: f64,
        velocity: Option<(f64, f64)>,
        speed: SpeedEstimate,
        speed_scale: f64,
        slip_m: f64,
        command_lag_s: f64,
        /// `--sigma-inflation`.
        sigma_inflation: f64,
        /// On the readings with each robot's landmark range and bearing bias removed.
        unbiased: bool,
        /// The bearing and turn-rate σ's times `sigma_inflation` too.
        every_sigma: bool,
        /// `--range-sigma-of-measured`.
        range_measured: bool,
    }
    let variant = |name: &str, lag_s, velocity, speed, speed_scale| Variant {
        key: "",
        name: name.to_owned(),
        burst_s: o.build.burst_s,
        slip_m: o.build.sensors.velocity.sigma_slip,
        command_lag_s: o.build.command_lag_s,
        sigma_inflation: 1.0,
        unbiased: false,
        every_sigma: false,
        range_measured: false,
        lag_s,
        velocity,
        speed,
        speed_scale,
    };
    let team = SpeedEstimate::Team;
    let variants = [
        variant("lag 40 ms", 0.04, None, team, 1.0),
        Variant {
            key: "noise 0.02",
            ..variant(
                "velocity noise 0.02 m/√s, 2°/√s",
                0.0,
                Some((0.02, 2.0)),
                team,
                1.0,
            )
        },
        Variant {
            key: "noise 1.5",
            ..variant(
                &format!("velocity noise {sv:.4} m/√s, {sw:.2}°/√s"),
                0.0,
                Some((sv, sw)),
                team,
                1.0,
            )
        },
        Variant {
            key: "no scale",
            ..variant(
                "no speed-scale estimate",
                0.0,
                None,
                SpeedEstimate::Off,
                1.0,
            )
        },
        Variant {
            key: "scale per robot",
            ..variant(
                "speed scale per robot",
                0.0,
                None,
                SpeedEstimate::PerRobot,
                1.0,
            )
        },
        Variant {
            key: "truth scale",
            ..variant(
                "speed scale from the truth",
                0.0,
                None,
                SpeedEstimate::Off,
                speed_scale,
            )
        },
        Variant {
            key: "independent",
            burst_s: 0.0,
            ..variant("every range reading independent", 0.0, None, team, 1.0)
        },
        Variant {
            burst_s: 1.0,
            ..variant("range readings in 1 s bursts as one", 0.0, None, team, 1.0)
        },
        Variant {
            key: "burst 10",
            burst_s: 10.0,
            ..variant("range readings in 10 s bursts as one", 0.0, None, team, 1.0)
        },
        Variant {
            key: "no command lag",
            command_lag_s: 0.0,
            ..variant("commands followed at their stamps", 0.0, None, team, 1.0)
        },
        Variant {
            key: "slip low",
            slip_m: slip_low,
            ..variant(&format!("slip {slip_low:.4} m/√s"), 0.0, None, team, 1.0)
        },
        Variant {
            slip_m: slip_high,
            ..variant(&format!("slip {slip_high:.4} m/√s"), 0.0, None, team, 1.0)
        },
        Variant {
            key: "turn lagged",
            ..variant(
                &format!("turn-rate noise {turn_1s_deg:.2}°/√s (1 s, commands followed late)"),
                0.0,
                Some((o.build.sensors.velocity.sigma_v, turn_1s_deg)),
                team,
                1.0,
            )
        },
        Variant {
            key: "unbiased",
            unbiased: true,
            ..variant(
                "each robot's landmark range and bearing bias removed",
                0.0,
                None,
                team,
                1.0,
            )
        },
        Variant {
            key: "range measured",
            range_measured: true,
            ..variant("range σ of the measured range", 0.0, None, team, 1.0)
        },
        Variant {
            key: "lasting",
            sigma_inflation: all_sigmas,
            ..variant(
                &format!("the lasting σ's (range, speed, slip) × {all_sigmas:.2}"),
                0.0,
                None,
                team,
                1.0,
            )
        },
        Variant {
            key: "every sigma",
            sigma_inflation: all_sigmas,
            every_sigma: true,
            ..variant(&format!("every σ × {all_sigmas:.2}"), 0.0, None, team, 1.0)
        },
    ];
    let cell = |c: &twobot_mrclam::ConfigResult| {
        format!(
            "{:.3} / {:.2}",
            c.evaluation.team.position_m.rmse,
            c.evaluation.team.nees.map_or(f64::NAN, |n| n.mean)
        )
    };
    md.push_str(&variant_header(&results));
    let _ = writeln!(
        md,
        "| defaults | {} |",
        results.iter().map(cell).collect::<Vec<_>>().join(" | ")
    );
    let unbiased = unbiased_landmarks(&ds, calibration.as_ref());
    let mut knobs = Vec::new();
    for var in &variants {
        let mut v = o;
        v.build.reading_lag_s = var.lag_s;
        v.build.speed_scale = var.speed_scale;
        v.build.burst_s = var.burst_s;
        v.build.sensors.velocity.sigma_slip = var.slip_m;
        v.build.command_lag_s = var.command_lag_s;
        v.speed = var.speed;
        if let Some((sv, sw)) = var.velocity {
            v.build.sensors.velocity.sigma_v = sv;
            v.build.sensors.velocity.sigma_w = f64::to_radians(sw);
        }
        v.build.sigma_inflation = var.sigma_inflation;
        v.build.range_sigma_of_measured = var.range_measured;
        if var.every_sigma {
            let sensors = &mut v.build.sensors;
            sensors.bearing_rad *= var.sigma_inflation;
            sensors.bearing_offset_m *= var.sigma_inflation;
            sensors.velocity.sigma_w *= var.sigma_inflation;
        }
        let data = if var.unbiased { &unbiased } else { &ds };
        let r = twobot_mrclam::run(data, &v, |_| {})?;
        let _ = writeln!(
            md,
            "| {} | {} |",
            var.name,
            r.iter().map(cell).collect::<Vec<_>>().join(" | ")
        );
        knobs.push((var.key, r));
    }
    // The runs of the knob row with `key`.
    let knob = |key: &str| -> &[ConfigResult] {
        knobs
            .iter()
            .find(|(k, _)| *k == key)
            .map_or(&[][..], |(_, r)| &r[..])
    };
    let depth = depth_section(
        &ds,
        &o,
        calibration.as_ref(),
        pair_dt,
        &results,
        given,
        &cell,
    )?;
    md.push_str(&depth);
    let halves = crate::mrclam_inflation::halves(&ds, &o)?;
    md.push_str(&crate::mrclam_inflation::section(&halves));
    md.push_str(&crate::mrclam_model_world::section(
        root,
        o.build.sensors.velocity.sigma_slip,
        &results,
        knob("lasting"),
        &halves,
    )?);
    // The robot-to-robot smoother's RMSE in knob row `k`.
    let knob_rr = |key: &str| smoother_rmse(knob(key), Sources::RobotToRobot);
    // The landmark smoother in the knob row that treats every range reading as independent.
    let (free_lm, free_nees) = (
        smoother_rmse(knob("independent"), Sources::Landmarks),
        smoother_nees(knob("independent"), Sources::Landmarks),
    );
    let burst = o.build.burst_s;
    let lm_nees = smoother_nees(&results, Sources::Landmarks);
    let team_scale = results
        .iter()
        .find(|c| c.sources == Sources::RobotToRobot && !c.speed_scales.0.is_empty())
        .map_or(f64::NAN, |c| c.speed_scales.0[0].1);
    let rr_nees = smoother_nees(&results, Sources::RobotToRobot);
    let (lm_pos, lm_head) = smoother_nees_parts(&results, Sources::Landmarks);
    let (dr_pos, dr_head) = smoother_nees_parts(&results, Sources::Odometry);
    let long_nees = smoother_nees(knob("burst 10"), Sources::Landmarks);
    let slip_low_nees = smoother_nees(knob("slip low"), Sources::Landmarks);
    let noisy_nees = smoother_nees(knob("noise 1.5"), Sources::Landmarks);
    let noisy_pos = smoother_nees_parts(knob("noise 1.5"), Sources::Landmarks).0;
    let drift = calibration
        .as_ref()
        .map_or(&[][..], |c| &c.odometry.speed_drift[..]);
    let (drift_short_w, drift_short) = drift
        .first()
        .map_or((0.0, f64::NAN), |(w, d)| (*w, 1e3 * d));
    let (drift_long_w, drift_long) = drift.last().map_or((0.0, f64::NAN), |(w, d)| (*w, 1e3 * d));
    let (drift_peak_w, drift_peak) = drift
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map_or((0.0, f64::NAN), |(w, d)| (*w, 1e3 * d));
    let drift_ratio = drift_peak / drift_short;
    let lag0_nees = smoother_nees(knob("no command lag"), Sources::Landmarks);
    let all_nees = smoother_nees(knob("lasting"), Sources::Landmarks);
    let unbiased_nees = smoother_nees(knob("unbiased"), Sources::Landmarks);
    let sw_deg = o.build.sensors.velocity.sigma_w.to_degrees();
    let (turn_long_w, turn_long) = calibration
        .as_ref()
        .and_then(|c| c.odometry.turn_drift.last())
        .map_or((0.0, f64::NAN), |(w, d)| (*w, d.to_degrees()));
    let turn_nees = smoother_nees(knob("turn lagged"), Sources::Landmarks);
    let turn_head = smoother_nees_parts(knob("turn lagged"), Sources::Landmarks).1;
    let (all_pos, all_head) = smoother_nees_parts(knob("lasting"), Sources::Landmarks);
    let all_lm = smoother_rmse(knob("lasting"), Sources::Landmarks);
    let all_info = all_sigmas * all_sigmas;
    let all_rr_nees = smoother_nees(knob("lasting"), Sources::RobotToRobot);
    let all_rr = knob_rr("lasting");
    let every_nees = smoother_nees(knob("every sigma"), Sources::Landmarks);
    let every_head = smoother_nees_parts(knob("every sigma"), Sources::Landmarks).1;
    let every_rr = knob_rr("every sigma");
    let meas_nees = smoother_nees(knob("range measured"), Sources::Landmarks);
    let meas_lm = smoother_rmse(knob("range measured"), Sources::Landmarks);
    let lag0_head = smoother_nees_parts(knob("no command lag"), Sources::Landmarks).1;
    let gated = |r: &[ConfigResult]| smoother(r, Sources::Landmarks).map_or(0, |c| c.gated);
    let (lag0_gated, lm_gated) = (gated(knob("no command lag")), gated(&results));
    let slip_2s = calibration
        .as_ref()
        .and_then(|c| c.odometry.slip.last())
        .map_or(f64::NAN, |(_, d)| 1e3 * d);
    let per_robot = calibration
        .as_ref()
        .map_or(&[][..], |c| &c.landmarks_per_robot[..]);
    let (worst_robot, worst_bias, worst_sigma) = per_robot
        .iter()
        .max_by(|a, b| {
            a.1.bearing_bias_rad
                .abs()
                .total_cmp(&b.1.bearing_bias_rad.abs())
        })
        .map_or((0, f64::NAN, f64::NAN), |(id, st)| {
            (
                *id,
                st.bearing_bias_rad.to_degrees(),
                st.bearing_sigma_rad.to_degrees(),
            )
        });
    let range_bias = per_robot.iter().map(|(_, st)| 100.0 * st.range_bias);
    let range_lo = range_bias.clone().fold(f64::INFINITY, f64::min);
    let range_hi = range_bias.fold(f64::NEG_INFINITY, f64::max);
    let _ = writeln!(md);
    let _ = writeln!(
        md,
        "### Against an independent smoother, and published figures\n"
    );
    let _ = writeln!(
        md,
        "A GTSAM factor-graph smoother on dataset 6, whole (odometry integrated between 10 Hz nodes, Huber on the robot-to-robot readings, the measured σ's; its batch solve started from the filter's estimate) reached, evaluated against Vicon: odometry only 2.83 m team position RMSE, + robot-to-robot 0.285 m, + landmarks 0.077 m; the mutual pairs as single steps 8.8 cm mean error, NEES 1.71; its NEES along the trajectories was 5-19. Here: odometry only {dr:.3} m, + robot-to-robot {rr:.3} m, + landmarks {lm:.3} m (smoother); single steps {:.1} cm mean error, NEES {:.2}. Dead reckoning and the single steps agree with it to the printed digits; with the robot-to-robot readings our error is {} its figure, with the landmarks {}. The readings between robots fix the team's shape, not where the whole team is, which comes from the commands; two things about them decide the robot-to-robot figure. Their noise: these runs use the densities measured against the truth (the calibration table); with 0.02 m/√s and 2°/√s, forward noise twice the measured, the robot-to-robot smoother errs {:.3} m. And their speed: the robots drive slower than commanded, and the smoother estimates the scale with the poses ({team_scale:.3} for the team; the truth shows {speed_scale:.3}); without that estimate it errs {:.3} m, with a scale per robot {:.3} m (five scales are less well determined by the readings than one), with the truth's scale {:.3} m (the knob table). CoLo, a cooperative-localization testbed on MRCLAM, plots a team RMSE of 0.26-0.45 m for its centralised least squares with landmarks (dataset and window unstated). On datasets 6 and 7 together the thesis' single steps were measured at 218 pairs, 9.7 cm mean error, NEES 1.9 with σ_d = 4.3 % and σ_α = 0.79° against 25.7 with the thesis' 1 %, 0.3°; dataset 7's raw files are not beside the project, but the derived tables beside it hold its 86 clean pairs' readings and interpolated truth, and with those added to dataset 6's 132 from the raw files the same single steps give 218 pairs, 9.68 cm mean error, NEES 1.92 and 25.7 (`cargo test -p twobot-mrclam --test mrclam with_dataset_7`, which also checks dataset 6's pairs against the tables' one by one).\n",
        given.map_or(f64::NAN, |r| 100.0 * r.stats.position_mean_m),
        given.map_or(f64::NAN, |r| r.stats.nees_position),
        versus(rr, 0.285),
        versus(lm, 0.077),
        knob_rr("noise 0.02"),
        knob_rr("no scale"),
        knob_rr("scale per robot"),
        knob_rr("truth scale"),
    );
    let _ = writeln!(md, "### Reading\n");
    let _ = writeln!(
        md,
        "Each robot's dead reckoning drifts by metres in 15 minutes; the robot-to-robot readings alone hold the team to {rr:.2} m, and the landmarks, which fix the frame, to {lm:.2} m. The single steps show the thesis' method on these sensors: with its own figures (1 %, 0.3°) the predicted covariance is far too small (NEES {:.1}), with the measured ones it is about right (NEES {:.2}, ideal 2). With the speed scale estimated, the robot-to-robot smoother's covariance is no longer too small for its errors (mean NEES {rr_nees:.2}, ideal 3; the verdict in the first table). The other fused covariances lie above the first table's bounds, which assume independent errors (the section on the model worlds sets each configuration against the range one log's mean NEES takes when the model is right); their causes: the filters run on the commands as given, whose speed is biased (the robots drive slower than commanded and turn with an offset, so dead reckoning's errors grow faster than white noise allows); the readings lag their time stamps by about {:.0} ms (see the calibration table) — none of which a Gaussian white-noise model holds; and in the landmark runs thousands of readings of the same landmarks with errors correlated in time count as independent: the range errors last for seconds (the correlation table), so a robot's range readings of one subject within {burst:.0} s count as one reading's worth, which lowers the landmark smoother's mean NEES from {free_nees:.1} (every reading independent, the knob table) to {lm_nees:.1} and its error from {free_lm:.3} m to {lm:.3} m. More velocity noise brings dead reckoning near its bounds at a price in accuracy (the knob table). The robots follow their commands {cmd_lag:.2} s late (the calibration's odometry paragraph): taken at their stamps, the commands turn a robot early, its heading is off while it turns, and its bearings to the landmarks look heavy-tailed — the landmark smoother then gates {lag0_gated} readings instead of {lm_gated}, its heading NEES is {lag0_head:.2} instead of {lm_head:.2} and its mean NEES {lag0_nees:.2} instead of {lm_nees:.2} (the knob table's row of commands at their stamps). The commands cannot move a robot sideways, but the point Vicon tracks does move so (beyond a unicycle's motion by {slip_2s:.1} mm/√s over 2 s, the calibration's odometry paragraph); with that slip in the model instead of a tenth of the speed noise the landmark smoother's mean NEES is {lm_nees:.2} instead of {slip_low_nees:.2} (the knob table). The turn-rate noise is the commands' 1 s spread at their stamps ({sw_deg:.2}°/√s); followed late, as the fusion follows them, their turn error is {turn_1s_deg:.2}°/√s over 1 s but {turn_long:.2}°/√s over {turn_long_w} s (the calibration's odometry paragraph): it lasts, and with the 1 s figure the landmark smoother's mean NEES is {turn_nees:.2} instead of {lm_nees:.2} (heading {turn_head:.2} instead of {lm_head:.2}), so the default keeps the larger one. Split into its parts (the first table's last two columns), the overconfidence lies mostly in position: the landmark smoother's position NEES is {lm_pos:.2} (ideal 2), its heading NEES {lm_head:.2} (ideal 1); dead reckoning's {dr_pos:.2} and {dr_head:.2}. Longer bursts do not close it (10 s: the landmark smoother's mean NEES {long_nees:.2}, the knob table), so the range readings' correlation explains little of what is left. Nor is it the cameras' bias: per observing robot (the calibration table) the landmark readings' bearing bias reaches {worst_bias:+.2}° (robot {worst_robot}; its σ {worst_sigma:.2}°) and the range bias runs from {range_lo:+.2} % to {range_hi:+.2} %, where the model has one zero-mean σ for every robot, but with those biases removed the landmark smoother's mean NEES is {unbiased_nees:.2} instead of {lm_nees:.2} (the knob table). Part of it is the commands' speed error, which lasts for seconds: the truth's path differs from the scaled commanded distance by {drift_short:.1} mm/√s over {drift_short_w} s windows, {drift_peak:.1} mm/√s over {drift_peak_w} s and {drift_long:.1} mm/√s over {drift_long_w} s (the calibration's odometry paragraph) — it grows for as long as the error lasts and levels off near {drift_ratio:.1} times the 1 s density, where the model's white noise keeps one density; with 1.5 times the velocity noise the landmark smoother's mean NEES is {noisy_nees:.2} (position {noisy_pos:.2}; the knob table). A range σ that grows with the range must grow with the true one, which the fusion has as the range its poses predict: of the measured range it trusts the readings that read short more, and biases the ranges short by about twice the squared σ fraction (of the predicted one, long by once it); with it the landmark smoother errs {meas_lm:.3} m instead of {lm:.3} m and its mean NEES is {meas_nees:.2} instead of {lm_nees:.2} (the knob table). No one sensor's σ closes the gap, but the σ's of the errors that last together do: with the range, speed and slip σ's times {all_sigmas:.2} (the knob table's row of the lasting σ's) the landmark smoother's mean NEES is {all_nees:.2} (position {all_pos:.2}, heading {all_head:.2}) at {all_lm:.3} m team position RMSE against {lm:.3} m with the defaults: those readings and commands hold about {all_info:.1} times less information than a model of independent errors counts, the mark of errors correlated across readings and time (the fit table) rather than of one σ set too small. Inflating the bearing and turn-rate σ's as well (the next row) makes the heading covariance too wide (the landmark smoother's heading NEES {every_head:.2}, ideal 1; its mean NEES {every_nees:.2}). The inflation moves the estimates, the robot-to-robot smoother's most: with the lasting σ's inflated it errs {all_rr:.3} m instead of {rr:.3} m (mean NEES {all_rr_nees:.2}), with every σ inflated alike {every_rr:.3} m; its covariance was wide enough with the σ's as measured, so it is best run without. Modelling the correlations themselves (a speed error that lasts) needs states besides the poses, which twobot-fuse's pose graph does not have. The range readings' largest error is their geometry, not noise: they read a depth along the camera's axis, and divided by `cos β` they err by well under half as much (the section on depths above); corrected so, the single steps halve their error, while the fused covariances stay overconfident.\n",
        thesis.map_or(f64::NAN, |r| r.stats.nees_position),
        given.map_or(f64::NAN, |r| r.stats.nees_position),
        calibration.as_ref().map_or(f64::NAN, |c| 1e3 * c.lag_s),
    );
    let _ = writeln!(
        md,
        "Rerun: `cargo xtask mrclam` (or `twobot mrclam shared/data/mrclam/MRCLAM_Dataset6 --landmarks --out DIR` for the report folder with every configuration's poses and the timings; docs/performance.md says where the time goes)."
    );
    let robot = ds.robots.first().map_or(1, |r| r.id);
    let truth = ds
        .robot(robot)
        .map(|r| {
            Trajectory::new(
                robot,
                r.truth
                    .samples()
                    .iter()
                    .filter(|s| s.t >= window.0 && s.t <= window.1)
                    .copied()
                    .collect(),
            )
        })
        .transpose()?
        .context("the dataset has no robot")?;
    let (team, nees, path) = twobot_mrclam::figures(&results, window.0, robot, &truth)?;
    let files = [
        (root.join("docs/mrclam.md"), md),
        (root.join("docs/figures/mrclam_team_error.svg"), team),
        (root.join("docs/figures/mrclam_nees.svg"), nees),
        (
            root.join(format!("docs/figures/mrclam_path_robot{robot}.svg")),
            path,
        ),
    ];
    for (path, text) in &files {
        if check {
            let committed = std::fs::read_to_string(path).unwrap_or_default();
            if committed != *text {
                bail!(
                    "{} is stale: `cargo xtask mrclam` regenerates it from {}",
                    path.display(),
                    dir.display()
                );
            }
        } else {
            std::fs::write(path, text)?;
            eprintln!("mrclam: wrote {}", path.display());
        }
    }
    Ok(())
}

/// The runs and the single steps again with the range readings taken as depths and scaled by
/// what the calibration finds: the section's markdown.
fn depth_section(
    ds: &Dataset,
    o: &RunOptions,
    calibration: Option<&Calibration>,
    pair_dt: f64,
    logged: &[ConfigResult],
    logged_step: Option<&twobot_mrclam::SingleStepRow>,
    cell: &dyn Fn(&ConfigResult) -> String,
) -> Result<String> {
    let mut md = String::new();
    let (Some(rd), Some(ld)) = (
        calibration.and_then(|c| c.robots_depth),
        calibration.and_then(|c| c.landmarks_depth),
    ) else {
        return Ok(md);
    };
    let correction = RangeCorrection {
        depth: true,
        robot_scale: (rd.scale * 1e3).round() / 1e3,
        landmark_scale: (ld.scale * 1e3).round() / 1e3,
    };
    let (corrected, dropped) = ds.with_range_correction(&correction)?;
    // One σ for both kinds: the larger spread left after the correction, to 0.1 %.
    let sigma_d = (rd.sigma.max(ld.sigma) * 1e3).ceil() / 1e3;
    let flags = format!(
        "--range-depth --range-scale {},{} --sigma-d {sigma_d}",
        correction.robot_scale, correction.landmark_scale
    );
    let mut v = *o;
    v.build.sensors.range_fraction = sigma_d;
    let (sv, sw) = (
        1.5 * o.build.sensors.velocity.sigma_v,
        1.5 * o.build.sensors.velocity.sigma_w.to_degrees(),
    );
    let mut noisy = v;
    noisy.build.sensors.velocity.sigma_v = sv;
    noisy.build.sensors.velocity.sigma_w = sw.to_radians();
    let runs = [
        (
            format!("`{flags}`"),
            twobot_mrclam::run(&corrected, &v, |_| {})?,
        ),
        (
            format!("the same, velocity noise {sv:.4} m/√s, {sw:.2}°/√s"),
            twobot_mrclam::run(&corrected, &noisy, |_| {})?,
        ),
    ];
    // The single steps on the corrected readings, and (the report's row with the default σ's)
    // on the readings as logged: mean error (cm) and NEES.
    let pairs = twobot_mrclam::mutual_pairs(&corrected, pair_dt, 0.05)?;
    let noise = twobot_geom::MeasurementNoise::new(sigma_d, o.build.sensors.bearing_rad)?;
    let depth_step = twobot_mrclam::single_steps(&pairs, &noise, false)?;
    let (n_pairs, depth_mean, depth_nees) = (
        pairs.len(),
        100.0 * depth_step.position_mean_m,
        depth_step.nees_position,
    );
    let (logged_mean, logged_nees) = logged_step.map_or((f64::NAN, f64::NAN), |r| {
        (100.0 * r.stats.position_mean_m, r.stats.nees_position)
    });
    let _ = writeln!(
        md,
        "\n### The range readings as depths\n\nThe camera's range reading is close to a depth along its axis: against the truth (the calibration table above) the relative range error is a parabola in the bearing as read, `e₀ + e₂ β²` with `e₂` = {:.3} (robots) and {:.3} (landmarks) per rad², where a depth, `cos β` of the range, gives `−(1 + e₀)/2` = {:.3} and {:.3}. Divided by `cos β` and by their median scale ({} for robots, {} for landmarks), the readings err by {:.2} % and {:.2} % (σ without gross errors), against {:.2} % and {:.2} % as logged. The same runs on the corrected readings (`twobot mrclam … {flags}`; {dropped} readings past ±{:.0}° set aside), range σ {:.1} %, team position RMSE in metres and mean NEES (ideal 3):\n",
        rd.curvature,
        ld.curvature,
        -0.5 * (1.0 + rd.offset),
        -0.5 * (1.0 + ld.offset),
        correction.robot_scale,
        correction.landmark_scale,
        100.0 * rd.sigma,
        100.0 * ld.sigma,
        calibration.map_or(f64::NAN, |c| 100.0 * c.robots.range_sigma),
        calibration.map_or(f64::NAN, |c| 100.0 * c.landmarks.range_sigma),
        twobot_mrclam::MAX_DEPTH_BEARING_RAD.to_degrees(),
        100.0 * sigma_d,
    );
    md.push_str(&variant_header(&runs[0].1));
    for (name, r) in &runs {
        let _ = writeln!(
            md,
            "| {name} | {} |",
            r.iter().map(cell).collect::<Vec<_>>().join(" | ")
        );
    }
    let (lm_pos, lm_head) = smoother_nees_parts(&runs[1].1, Sources::Landmarks);
    let _ = writeln!(
        md,
        "\nThe thesis' single steps gain most: on the {n_pairs} corrected mutual pairs the relative position errs {depth_mean:.1} cm on average, NEES {depth_nees:.2} with σ_d = {:.1} % (as logged, with σ_d = {:.1} %: {logged_mean:.1} cm, NEES {logged_nees:.2}). The fused runs gain less: the landmark smoother's error falls from {:.3} m to {:.3} m, and with 1.5 times the velocity noise its NEES to {:.2} (position {lm_pos:.2}, heading {lm_head:.2}), still above its bounds; the robot-to-robot smoother, whose team frame comes from the commands, errs {:.3} m against {:.3} m as logged. The range readings' bias was the largest error of the single steps but not what keeps the fused covariances overconfident. The defaults keep the readings as logged (the σ's the thesis-method figures quote); the flags above apply the correction.",
        100.0 * sigma_d,
        100.0 * o.build.sensors.range_fraction,
        smoother_rmse(logged, Sources::Landmarks),
        smoother_rmse(&runs[0].1, Sources::Landmarks),
        smoother_nees(&runs[1].1, Sources::Landmarks),
        smoother_rmse(&runs[0].1, Sources::RobotToRobot),
        smoother_rmse(logged, Sources::RobotToRobot),
    );
    Ok(md)
}
