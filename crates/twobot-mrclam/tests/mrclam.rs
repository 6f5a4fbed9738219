//! twobot-mrclam on the committed one-minute excerpt of dataset 6 (always), on the whole raw
//! dataset beside the project (when `../shared/data/mrclam` exists; mandatory under
//! `CI=true`) against the derived tables made independently from datasets 6-7 and an
//! independent GTSAM smoother's figures, and on broken copies of the files.

use std::path::{Path, PathBuf};

use twobot_geom::MeasurementNoise;
use twobot_mrclam::{
    BuildOptions, Dataset, Mode, MrclamError, RunOptions, Sources, build, mutual_pairs, run,
    single_steps,
};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn excerpt() -> PathBuf {
    root().join("fixtures/mrclam/excerpt")
}

/// The raw dataset beside the project, if there (a note when not; a failure under CI=true).
fn shared() -> Option<PathBuf> {
    let dir = root().join("../shared/data/mrclam");
    if dir.join("MRCLAM_Dataset6").is_dir() {
        return Some(dir);
    }
    assert!(
        std::env::var("CI").as_deref() != Ok("true"),
        "CI=true: {} is required",
        dir.display()
    );
    eprintln!(
        "note: {} not found: the real-data test is skipped",
        dir.display()
    );
    None
}

fn rmse(results: &[twobot_mrclam::ConfigResult], s: Sources, m: Mode) -> f64 {
    results
        .iter()
        .find(|c| c.sources == s && c.mode == m)
        .map(|c| c.evaluation.team.position_m.rmse)
        .expect("configuration")
}

#[test]
fn the_excerpt_runs_every_configuration() {
    let ds = Dataset::load(&excerpt()).expect("excerpt");
    assert_eq!(ds.robots.len(), 5);
    let results = run(&ds, &RunOptions::recommended(), |_| {}).expect("run");
    assert_eq!(results.len(), 5);
    let dr = rmse(&results, Sources::Odometry, Mode::Smoother);
    let rr = rmse(&results, Sources::RobotToRobot, Mode::Smoother);
    let lm = rmse(&results, Sources::Landmarks, Mode::Smoother);
    // Each source of information helps (a minute: dead reckoning drifts tens of cm).
    assert!(
        rr < dr && lm < rr,
        "dead reckoning {dr} m, + robots {rr} m, + landmarks {lm} m"
    );
    for c in &results {
        let n = c.evaluation.team.nees.expect("covariances");
        assert!(n.mean.is_finite() && n.mean > 0.0, "{}: {n:?}", c.label());
        // Every robot estimated at every node (120 in a minute at 0.5 s).
        assert!(
            c.evaluation.team.matched >= 5 * 118,
            "{}",
            c.evaluation.team.matched
        );
    }
    // A near-range part of the bearing σ: 2 cm across at range r adds 0.02/r rad in quadrature.
    let mut o = RunOptions::recommended().build;
    o.sensors.bearing_offset_m = 0.02;
    let built = twobot_mrclam::build(&ds, &o).expect("log");
    assert!(!built.log.landmarks.is_empty());
    for l in &built.log.landmarks {
        let r = l.observation.range().expect("range");
        let want = o.sensors.bearing_rad.hypot(0.02 / r);
        assert!((l.noise.sigma_bearing - want).abs() < 1e-12, "{r} m: {l:?}");
    }
    o.sensors.bearing_offset_m = -0.01;
    assert!(twobot_mrclam::build(&ds, &o).is_err());
}

#[test]
fn the_range_sigma_grows_with_the_predicted_range_or_is_fixed_at_the_measured_one() {
    let ds = Dataset::load(&excerpt()).expect("excerpt");
    let predicted = RunOptions::recommended().build;
    let measured = BuildOptions {
        range_sigma_of_measured: true,
        ..predicted
    };
    let s = predicted.sensors;
    let (a, b) = (
        build(&ds, &predicted).expect("build"),
        build(&ds, &measured).expect("build"),
    );
    assert!(!a.log.landmarks.is_empty() && a.log.landmarks.len() == b.log.landmarks.len());
    for (x, y) in a.log.landmarks.iter().zip(&b.log.landmarks) {
        let r = x.observation.range().expect("range");
        // The same burst factor √n on both: the fixed σ over its share of the measured range.
        let burst = y.noise.sigma_range / (s.range_fraction * r).max(s.range_floor_m);
        assert!(burst >= 1.0 - 1e-12, "{y:?}");
        assert!((x.noise.range_fraction - burst * s.range_fraction).abs() < 1e-12);
        assert!((x.noise.sigma_range - burst * s.range_floor_m).abs() < 1e-12);
        assert_eq!(y.noise.range_fraction, 0.0);
        assert_eq!(x.noise.sigma_bearing, y.noise.sigma_bearing);
    }
}

#[test]
fn the_inflation_widens_the_lasting_sigmas_and_its_fit_meets_its_target() {
    let ds = Dataset::load(&excerpt()).expect("excerpt");
    // The σ's of the errors that last are scaled, the bearing's and the turn rate's are not.
    let s = twobot_mrclam::Sensors::measured();
    let i = s.inflated(2.0);
    assert_eq!(i.range_fraction, 2.0 * s.range_fraction);
    assert_eq!(i.range_floor_m, 2.0 * s.range_floor_m);
    assert_eq!(i.velocity.sigma_v, 2.0 * s.velocity.sigma_v);
    assert_eq!(i.velocity.sigma_slip, 2.0 * s.velocity.sigma_slip);
    assert_eq!(i.bearing_rad, s.bearing_rad);
    assert_eq!(i.bearing_offset_m, s.bearing_offset_m);
    assert_eq!(i.velocity.sigma_w, s.velocity.sigma_w);
    // The log built with an inflation carries it: every reading's range σ doubles (its floor
    // and its share of the predicted range, bursts alike), its bearing σ stays, and so does
    // the turn-rate noise.
    let plain = RunOptions::recommended().build;
    let inflated = BuildOptions {
        sigma_inflation: 2.0,
        ..plain
    };
    let (a, b) = (
        build(&ds, &plain).expect("build"),
        build(&ds, &inflated).expect("build"),
    );
    assert!(!a.log.landmarks.is_empty() && a.log.landmarks.len() == b.log.landmarks.len());
    for (x, y) in a.log.landmarks.iter().zip(&b.log.landmarks) {
        assert!((y.noise.sigma_range - 2.0 * x.noise.sigma_range).abs() < 1e-12);
        assert!((y.noise.range_fraction - 2.0 * x.noise.range_fraction).abs() < 1e-12);
        assert_eq!(y.noise.sigma_bearing, x.noise.sigma_bearing);
    }
    let (va, vb) = (
        a.log.velocity_noise.expect("noise"),
        b.log.velocity_noise.expect("noise"),
    );
    assert_eq!(vb.sigma_w, va.sigma_w);
    assert!((vb.sigma_v - 2.0 * va.sigma_v).abs() < 1e-15);
    // The fit's factor, run again from scratch, gives the landmark smoother a position NEES
    // of 2 within the fit's tolerance; started from another inflation, the fit lands on the
    // same factor (the NEES falls by about a factor 1.5 per unit of ln K, so the tolerance
    // on the NEES places K within 0.1 %).
    let o = RunOptions::recommended();
    let fit = twobot_mrclam::fit_inflation(&ds, &o, &[]).expect("fit");
    assert!(
        fit.factor > 1.0 && fit.runs <= twobot_mrclam::MAX_FIT_RUNS,
        "{fit:?}"
    );
    let mut at = o;
    at.build.sigma_inflation = fit.factor;
    let r = run(&ds, &at, |_| {}).expect("run");
    let c = twobot_mrclam::ConfigResult::find(&r, Sources::Landmarks, Mode::Smoother)
        .expect("landmark smoother");
    let n = c.evaluation.team.nees_position.expect("nees").mean;
    assert!(
        (n / 2.0 - 1.0).abs() <= twobot_mrclam::FIT_TOLERANCE,
        "{n} at {fit:?}"
    );
    assert!((fit.position_nees - n).abs() < 1e-9, "{fit:?} vs {n}");
    let mut from_three = o;
    from_three.build.sigma_inflation = 3.0;
    let again = twobot_mrclam::fit_inflation(&ds, &from_three, &[]).expect("fit");
    assert!(
        (again.factor / fit.factor - 1.0).abs() < 0.002,
        "{again:?} vs {fit:?}"
    );
    // Inflations the fusion cannot take are refused.
    for k in [0.0, -1.0, f64::NAN, 1e3] {
        let mut o = RunOptions::recommended().build;
        o.sigma_inflation = k;
        assert!(twobot_mrclam::build(&ds, &o).is_err(), "{k}");
    }
}

#[test]
fn on_the_whole_dataset_pairs_and_dead_reckoning_match_independent_work() {
    let Some(dir) = shared() else { return };
    let ds = Dataset::load(&dir.join("MRCLAM_Dataset6")).expect("dataset 6");
    // The derived tables' clean pairs (|dt| ≤ 0.05 s) of dataset 6, computed independently.
    let mut rdr = csv::Reader::from_path(dir.join("steps_single.csv")).expect("steps_single.csv");
    let heads = rdr.headers().expect("header").clone();
    let col = |n: &str| heads.iter().position(|h| h == n).expect(n);
    let (c_ds, c_main, c_t, c_s, c_tg, c_r, c_as, c_at, c_ix) = (
        col("dataset"),
        col("main"),
        col("t_s"),
        col("robot_s"),
        col("robot_t"),
        col("r_m"),
        col("alpha_s_deg"),
        col("alpha_t_deg"),
        col("init_x_m"),
    );
    let mut table: Vec<(f64, u32, u32, f64, f64, f64, f64)> = Vec::new();
    for rec in rdr.records() {
        let r = rec.expect("row");
        if &r[c_ds] == "6" && &r[c_main] == "1" {
            let f = |c: usize| r[c].parse::<f64>().expect("number");
            table.push((
                f(c_t),
                f(c_s) as u32,
                f(c_tg) as u32,
                f(c_r),
                f(c_as),
                f(c_at),
                f(c_ix),
            ));
        }
    }
    table.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let pairs = mutual_pairs(&ds, 0.05, 0.05).expect("pairs");
    assert_eq!(
        pairs.len(),
        table.len(),
        "the derived table has {} clean dataset-6 pairs",
        table.len()
    );
    assert_eq!(pairs.len(), 132);
    for (p, t) in pairs.iter().zip(&table) {
        assert!(
            (p.from_a.t_s - t.0).abs() < 1e-6 && p.a == t.1 && p.b == t.2,
            "{p:?} / {t:?}"
        );
        assert!((p.from_a.range_m - t.3).abs() < 1e-9);
        assert!((p.from_a.bearing_rad.to_degrees() - t.4).abs() < 1e-3);
        assert!((p.from_b.bearing_rad.to_degrees() - t.5).abs() < 1e-3);
        // The truth interpolated at A's reading: to the tables' 10 µm rounding and a few mm
        // where the two interpolations differ in the Vicon samples they use.
        assert!(
            (p.truth_a.x - t.6).abs() < 5e-3,
            "{} vs {}",
            p.truth_a.x,
            t.6
        );
    }
    // GTSAM on the same pairs: 8.8 cm mean error, NEES 1.71 (σ_d 4.3 %, σ_α 0.79°).
    let noise = MeasurementNoise::new(0.043, 0.79f64.to_radians()).expect("noise");
    let s = single_steps(&pairs, &noise, false).expect("single steps");
    assert!((s.position_mean_m - 0.088).abs() < 0.0005, "{s:?}");
    assert!((s.nees_position - 1.71).abs() < 0.005, "{s:?}");
    // The readings over cos β and the scales the calibration finds: the same pipeline on files
    // whose ranges NumPy rewrote so (reading / (s cos β), printed to 1 µm) gave 4.274 cm mean
    // error and NEES 1.875 with σ_d 1.8 %.
    let correction = twobot_mrclam::RangeCorrection {
        depth: true,
        robot_scale: 1.052,
        landmark_scale: 1.036,
    };
    let (corrected, dropped) = ds.with_range_correction(&correction).expect("correction");
    assert_eq!(dropped, 0);
    let depth_pairs = mutual_pairs(&corrected, 0.05, 0.05).expect("pairs");
    let noise = MeasurementNoise::new(0.018, 0.79f64.to_radians()).expect("noise");
    let s = single_steps(&depth_pairs, &noise, false).expect("single steps");
    assert_eq!(s.n, 132);
    assert!((s.position_mean_m - 0.04274).abs() < 0.0001, "{s:?}");
    assert!((s.nees_position - 1.875).abs() < 0.005, "{s:?}");
    // The velocity commands against Vicon over 1 s windows, as an independent NumPy script
    // (the commands integrated in 10 ms pieces, the truth interpolated) measured them: 4296
    // windows, forward error σ 0.0111 m/√s, turn error σ 2.43°/√s, least-squares speed scale
    // 0.930; the default noise densities are these.
    let calibration = twobot_mrclam::calibrate(&ds).expect("calibration");
    // Each robot's landmark readings against Vicon at the found lag (30 ms), as
    // xtask/scripts/mrclam_per_robot_bias.py computes them from the raw files: readings and the
    // medians of the relative range error (%) and of the bearing error (°).
    assert!(
        (calibration.lag_s - 0.030).abs() < 1e-9,
        "{}",
        calibration.lag_s
    );
    let expected = [
        (1, 1531, 1.141, -0.0121),
        (2, 3232, 0.916, 0.1746),
        (3, 4342, -0.718, -0.1183),
        (4, 2022, 1.880, -0.8009),
        (5, 4219, 0.006, -0.0487),
    ];
    assert_eq!(calibration.landmarks_per_robot.len(), expected.len());
    for ((id, st), (robot, n, range_pct, bearing_deg)) in
        calibration.landmarks_per_robot.iter().zip(expected)
    {
        assert_eq!((*id, st.n), (robot, n), "{st:?}");
        assert!(
            (100.0 * st.range_bias - range_pct).abs() < 0.002,
            "{robot}: {st:?}"
        );
        assert!(
            (st.bearing_bias_rad.to_degrees() - bearing_deg).abs() < 2e-4,
            "{robot}: {st:?}"
        );
    }
    // The range readings as depths, as xtask/scripts/mrclam_range_depth.py fits them from the
    // raw files at the same lag: e₀ (%), e₂ (per rad²) and the median scale of the readings
    // over cos β, robots then landmarks. A depth would give e₂ = −(1 + e₀)/2 ≈ −0.52.
    for (depth, (e0_pct, e2, scale)) in [
        (calibration.robots_depth, (4.831, -0.4618, 1.05199)),
        (calibration.landmarks_depth, (3.342, -0.4611, 1.03631)),
    ] {
        let d = depth.expect("depth fit");
        assert!((100.0 * d.offset - e0_pct).abs() < 0.002, "{d:?}");
        assert!((d.curvature - e2).abs() < 2e-4, "{d:?}");
        assert!((d.scale - scale).abs() < 2e-5, "{d:?}");
        assert!(d.sigma < 0.02, "{d:?}");
    }
    let od = calibration.odometry;
    // The robots follow their commands late: xtask/scripts/mrclam_command_lag.py finds 0.18 s
    // for the team and 0.19, 0.18, 0.17, 0.19, 0.19 s per robot; the default is the team's.
    assert!((od.command_lag_s - 0.18).abs() < 1e-9, "{od:?}");
    let lags: Vec<f64> = od.command_lags.iter().map(|(_, l)| *l).collect();
    for (got, want) in lags.iter().zip([0.19, 0.18, 0.17, 0.19, 0.19]) {
        assert!((got - want).abs() < 1e-9, "{lags:?}");
    }
    assert_eq!(twobot_mrclam::COMMAND_LAG_S, od.command_lag_s);
    // The speed error outlasts white noise for seconds, then levels off:
    // xtask/scripts/mrclam_speed_drift.py (with the calibration's speed scale, 0.930307) finds
    // 0.01079, 0.01595, 0.01991 and 0.01848 m/√s over 1, 4, 16 and 64 s windows.
    let drift = [
        (1.0, 0.01079),
        (4.0, 0.01595),
        (16.0, 0.01991),
        (64.0, 0.01848),
    ];
    assert_eq!(od.speed_drift.len(), drift.len());
    for ((w, got), (want_w, want)) in od.speed_drift.iter().zip(drift) {
        assert_eq!(*w, want_w);
        assert!(
            (got - want).abs() < 1e-5,
            "{w} s: {got} m/√s (scale {:.6})",
            od.speed_scale
        );
    }
    // The turn error with the commands followed 0.18 s late, as the fusion follows them:
    // xtask/scripts/mrclam_turn_drift.py (lag 0.18) finds 1.5482, 1.5746, 1.8352 and
    // 2.2908°/√s over 1, 4, 16 and 64 s windows — below the 2.4°/√s of the commands at their
    // stamps over 1 s, and growing for as long as the turn error lasts.
    let turn = [(1.0, 1.5482), (4.0, 1.5746), (16.0, 1.8352), (64.0, 2.2908)];
    assert_eq!(od.turn_drift.len(), turn.len());
    for ((w, got), (want_w, want)) in od.turn_drift.iter().zip(turn) {
        assert_eq!(*w, want_w);
        assert!(
            (got.to_degrees() - want).abs() < 2e-4,
            "{w} s: {}°/√s",
            got.to_degrees()
        );
    }
    // The truth's slip over 0.5, 1 and 2 s windows, as xtask/scripts/mrclam_slip.py measures it
    // from the raw files (mm/√s); the default slip density is the 2 s figure's.
    for ((w, got), (want_w, want)) in
        od.slip
            .iter()
            .zip([(0.5, 1.3429), (1.0, 1.6520), (2.0, 2.7762)])
    {
        assert_eq!(*w, want_w);
        assert!(
            (1e3 * got - want).abs() < 0.01,
            "{w} s: {} mm/√s",
            1e3 * got
        );
    }
    assert!((twobot_mrclam::VELOCITY_SIGMA_SLIP_M - 1e-3 * 2.7762).abs() < 3e-4);
    assert!(
        (od.forward_sigma_m_sqrt_s - 0.0111).abs() < 5e-4
            && (od.forward_sigma_m_sqrt_s - twobot_mrclam::VELOCITY_SIGMA_V_M).abs() < 5e-4,
        "{od:?}"
    );
    assert!(
        (od.turn_sigma_rad_sqrt_s.to_degrees() - 2.43).abs() < 0.05
            && (od.turn_sigma_rad_sqrt_s.to_degrees() - twobot_mrclam::VELOCITY_SIGMA_W_DEG).abs()
                < 0.05,
        "{od:?}"
    );
    assert!((od.speed_scale - 0.930).abs() < 0.005, "{od:?}");
    // GTSAM's smoother with the robot-to-robot readings: 0.285 m team position RMSE. With the
    // team's speed scale estimated (no truth used) ours is below it, and the scale near the
    // truth's.
    let results = twobot_mrclam::run(
        &ds,
        &RunOptions {
            landmarks: false,
            ..RunOptions::recommended()
        },
        |_| {},
    )
    .expect("run");
    let rr = rmse(&results, Sources::RobotToRobot, Mode::Smoother);
    assert!(rr < 0.285, "robot-to-robot smoother team RMSE {rr} m");
    let scales = &results
        .iter()
        .find(|c| c.sources == Sources::RobotToRobot && c.mode == Mode::Smoother)
        .expect("smoother")
        .speed_scales
        .0;
    assert!(
        scales.iter().all(|(_, s)| (s - 0.930).abs() < 0.03),
        "{scales:?}"
    );
    // The landmark residuals against that smoother's poses, as the independent NumPy script
    // xtask/scripts/mrclam_correlation.py computes them from its poses CSV: pairs and
    // correlations (range, bearing) per lag bin.
    let smoothed = &results
        .iter()
        .find(|c| c.sources == Sources::RobotToRobot && c.mode == Mode::Smoother)
        .expect("smoother")
        .estimates;
    let expected = [
        (16285, 0.977, 0.976),
        (15338, 0.939, 0.955),
        (28014, 0.893, 0.933),
        (49097, 0.806, 0.899),
        (78359, 0.680, 0.819),
        (110476, 0.564, 0.621),
    ];
    let got = twobot_mrclam::residual_correlation(&ds, smoothed, 0.5);
    assert_eq!(got.len(), expected.len());
    for (g, (pairs, range, bearing)) in got.iter().zip(expected) {
        assert_eq!(g.pairs, pairs, "{g:?}");
        assert!(
            (g.range - range).abs() < 0.002 && (g.bearing - bearing).abs() < 0.002,
            "{g:?} vs {range}, {bearing}"
        );
    }
    // The same script's lag, the bearing residuals' slope on the commanded turn rate (against
    // this smoother, whose pose errors it also holds): 43.483 ms from 15377 readings.
    let lag = twobot_mrclam::lag_from_residuals(&ds, smoothed, 0.5).expect("lag");
    assert_eq!(lag.n, 15377);
    assert!((lag.lag_s - 0.043483).abs() < 2e-6, "{lag:?}");
    // GTSAM's dead reckoning over the whole dataset: 2.83 m team position RMSE.
    let o = RunOptions {
        landmarks: false,
        ..RunOptions::recommended()
    };
    let b = build(
        &ds,
        &BuildOptions {
            robot_to_robot: false,
            landmarks: false,
            ..o.build
        },
    )
    .expect("build");
    assert!(
        (b.window.1 - b.window.0 - 900.0).abs() < 0.1,
        "{:?}",
        b.window
    );
    let (log, times) = b.log.to_steps().expect("steps");
    let sm = log
        .smooth(&twobot_fuse::SolveOptions::default())
        .expect("dead reckoning");
    let mut sq = 0.0;
    let mut n = 0;
    for (k, &t) in times.iter().enumerate().skip(1) {
        for r in &ds.robots {
            let (Some((key, p, _)), Some((truth, _))) = (sm.at(r.id, k), r.truth.at(t, 0.05))
            else {
                continue;
            };
            if key.index == k && b.nodes.binary_search_by(|x| x.total_cmp(&t)).is_ok() {
                sq += (p.x - truth.x).powi(2) + (p.y - truth.y).powi(2);
                n += 1;
            }
        }
    }
    let dr = (sq / n as f64).sqrt();
    assert!(
        (dr - 2.83).abs() < 0.01,
        "dead reckoning team RMSE {dr} m over {n} poses"
    );
}

/// The derived tables' mutual pairs of `dataset` with `|dt| ≤ max_dt_s`, as the pairs
/// [`mutual_pairs`] makes from raw files: A's and B's readings and both robots' true poses at
/// A's time.
fn derived_pairs(dir: &Path, dataset: &str, max_dt_s: f64) -> Vec<twobot_mrclam::MutualPair> {
    let path = dir.join("mutual_pairs.csv");
    let mut rdr = csv::Reader::from_path(&path).expect("mutual_pairs.csv");
    let heads = rdr.headers().expect("header").clone();
    let col = |n: &str| heads.iter().position(|h| h == n).expect(n);
    let c_ds = col("dataset");
    let names = [
        "t_a",
        "t_b",
        "dt",
        "robot_a",
        "robot_b",
        "r_a",
        "bearing_a",
        "r_b",
        "bearing_b",
        "xa_ta",
        "ya_ta",
        "tha_ta",
        "xb_ta",
        "yb_ta",
        "thb_ta",
    ];
    let cols: Vec<usize> = names.iter().map(|n| col(n)).collect();
    let mut out = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        let r = rec.expect("row");
        if &r[c_ds] != dataset {
            continue;
        }
        let v: Vec<f64> = cols
            .iter()
            .map(|&c| r[c].parse::<f64>().expect("number"))
            .collect();
        if v[2].abs() > max_dt_s {
            continue;
        }
        let (a, b) = (v[3] as u32, v[4] as u32);
        let reading =
            |t_s: f64, barcode: u32, range_m: f64, bearing_rad: f64| twobot_mrclam::Reading {
                t_s,
                barcode,
                range_m,
                bearing_rad,
                line: i + 2,
            };
        out.push(twobot_mrclam::MutualPair {
            a,
            b,
            from_a: reading(v[0], b, v[5], v[6]),
            from_b: reading(v[1], a, v[7], v[8]),
            truth_a: twobot_geom::Se2::new(v[9], v[10], v[11]),
            truth_b: twobot_geom::Se2::new(v[12], v[13], v[14]),
        });
    }
    out
}

#[test]
fn with_dataset_7_from_the_derived_tables_the_218_pair_facts_hold() {
    let Some(dir) = shared() else { return };
    // Dataset 6 from its raw files; dataset 7, whose raw files are not here, from the derived
    // tables' readings and interpolated truth.
    let ds = Dataset::load(&dir.join("MRCLAM_Dataset6")).expect("dataset 6");
    let mut pairs = mutual_pairs(&ds, 0.05, 0.05).expect("pairs");
    let seven = derived_pairs(&dir, "7", 0.05);
    assert_eq!((pairs.len(), seven.len()), (132, 86));
    pairs.extend(seven);
    // The facts for datasets 6 and 7 together, as the derived tables'
    // single_step_summary.csv states them (variant r_a, |dt| ≤ 0.05): 218 pairs, mean
    // position error 0.0967878 m, mean NEES 1.92283 with σ_d 4.30305 %, σ_α 0.794667° and
    // 25.7206 with the thesis' 1 %, 0.3°.
    let measured = MeasurementNoise::new(0.0430305, 0.794667f64.to_radians()).expect("noise");
    let s = single_steps(&pairs, &measured, false).expect("single steps");
    assert_eq!(s.n, 218);
    assert!((s.position_mean_m - 0.0967878).abs() < 2e-5, "{s:?}");
    assert!((s.nees_position - 1.92283).abs() < 2e-3, "{s:?}");
    let thesis = MeasurementNoise::new(0.01, 0.3f64.to_radians()).expect("noise");
    let s = single_steps(&pairs, &thesis, false).expect("single steps");
    assert!((s.nees_position - 25.7206).abs() < 0.03, "{s:?}");
}

fn copy_excerpt(to: &Path) {
    for e in std::fs::read_dir(excerpt()).expect("excerpt") {
        let e = e.expect("entry");
        std::fs::copy(e.path(), to.join(e.file_name())).expect("copy");
    }
}

#[test]
fn the_fit_is_chi_square_where_the_model_holds() {
    // fixtures/mrclam/model-world is the excerpt rewritten by
    // xtask/scripts/mrclam_model_world.py (seed 1) so that the sensor model holds exactly:
    // there each smoother's whitened squared residuals follow χ², so χ²/dof ≈ 1 and each kind
    // of reading's median over χ²(2)'s is near 1 (a little under: the estimate takes a share).
    let no_bursts = |o: RunOptions| RunOptions {
        build: BuildOptions {
            burst_s: 0.0,
            ..o.build
        },
        ..o
    };
    // That world's robots follow their commands at once.
    let mut immediate = no_bursts(RunOptions::recommended());
    immediate.build.command_lag_s = 0.0;
    let world = Dataset::load(&root().join("fixtures/mrclam/model-world")).expect("world");
    let results = run(&world, &immediate, |_| {}).expect("run");
    let fits: Vec<_> = results
        .iter()
        .filter_map(|c| c.fit.map(|f| (c.sources, f)))
        .collect();
    assert_eq!(fits.len(), 3);
    for (src, fit) in &fits {
        if *src == Sources::Odometry {
            continue;
        }
        assert!((0.85..1.15).contains(&fit.chi2_per_dof), "{src:?}: {fit:?}");
        // The sample median of n readings' χ²(2) spreads by about 1/(2·f(m)·√n) = 2/√n, with
        // f(m) = 1/4 the density at χ²(2)'s median 2·ln 2: 0.07 of that median for the
        // excerpt's ~390 robot-to-robot readings, so the lower bound lies three of those
        // below the middle of the ratio (0.7-0.8).
        for k in [fit.robots, fit.landmarks].into_iter().flatten() {
            assert!((0.5..1.05).contains(&k.median_ratio), "{src:?}: {fit:?}");
        }
    }
    // The real excerpt: the readings' σ's (4.3 %, 0.79°, wide enough for their tails) are far
    // wider than their core, so the median falls well below χ²'s.
    let real = Dataset::load(&excerpt()).expect("excerpt");
    let results = run(&real, &no_bursts(RunOptions::recommended()), |_| {}).expect("run");
    let rr = results
        .iter()
        .find(|c| c.sources == Sources::RobotToRobot && c.mode == Mode::Smoother)
        .and_then(|c| c.fit)
        .expect("fit");
    assert!(rr.robots.expect("readings").median_ratio < 0.3, "{rr:?}");
    assert!(rr.chi2_per_dof < 0.7, "{rr:?}");
}

#[test]
fn broken_datasets_are_named() {
    let tmp = tempfile::tempdir().expect("tmp");
    // No robot files at all.
    let err = Dataset::load(tmp.path()).expect_err("empty");
    assert!(matches!(err, MrclamError::NoRobots { .. }), "{err}");
    assert!(err.to_string().contains("Robot1_Odometry.dat"), "{err}");
    // A missing file names it.
    copy_excerpt(tmp.path());
    std::fs::remove_file(tmp.path().join("Robot3_Measurement.dat")).expect("rm");
    let err = Dataset::load(tmp.path()).expect_err("missing");
    assert!(err.to_string().contains("Robot3_Measurement.dat"), "{err}");
    // A truncated row names the file, line and field.
    copy_excerpt(tmp.path());
    let p = tmp.path().join("Robot2_Odometry.dat");
    let mut text = std::fs::read_to_string(&p).expect("read");
    text.push_str("1248444400.000 \t 0.1\n");
    std::fs::write(&p, &text).expect("write");
    let lines = text.lines().count();
    match Dataset::load(tmp.path()).expect_err("truncated") {
        MrclamError::Parse {
            path, line, field, ..
        } => {
            assert!(path.ends_with("Robot2_Odometry.dat") && line == lines && field == "w_rad_s");
        }
        other => panic!("{other}"),
    }
    // Dataset 9's doubtful truth is flagged by the folder's name.
    let nine = tmp.path().join("MRCLAM_Dataset9");
    std::fs::create_dir(&nine).expect("dir");
    copy_excerpt(&nine);
    let ds = Dataset::load(&nine).expect("dataset 9");
    assert!(
        ds.warnings.iter().any(|w| w.contains("dataset 9")),
        "{:?}",
        ds.warnings
    );
    // A non-numeric one too.
    copy_excerpt(tmp.path());
    let p = tmp.path().join("Robot4_Groundtruth.dat");
    let mut text = std::fs::read_to_string(&p).expect("read");
    text.push_str("1248445000.0 1.0 abc 0.5\n");
    std::fs::write(&p, &text).expect("write");
    let err = Dataset::load(tmp.path()).expect_err("non-numeric");
    assert!(
        err.to_string().contains("'y_m'") && err.to_string().contains("abc"),
        "{err}"
    );
}

#[test]
fn windows_the_data_cannot_serve_are_refused() {
    let ds = Dataset::load(&excerpt()).expect("excerpt");
    let o = RunOptions::recommended();
    // Past the end of the log.
    let late = BuildOptions {
        start_s: 1e4,
        ..o.build
    };
    let err = build(&ds, &late).expect_err("late");
    assert!(err.to_string().contains("window"), "{err}");
    // Shorter than one node period.
    let short = BuildOptions {
        duration_s: Some(0.1),
        ..o.build
    };
    let err = build(&ds, &short).expect_err("short");
    assert!(err.to_string().contains("node period"), "{err}");
    // No readings at all: the measurement files emptied to their headers.
    let tmp = tempfile::tempdir().expect("tmp");
    copy_excerpt(tmp.path());
    for r in 1..=5 {
        let p = tmp.path().join(format!("Robot{r}_Measurement.dat"));
        let text = std::fs::read_to_string(&p).expect("read");
        let head: String = text
            .lines()
            .filter(|l| l.starts_with('#'))
            .map(|l| format!("{l}\n"))
            .collect();
        std::fs::write(&p, head).expect("write");
    }
    let silent = Dataset::load(tmp.path()).expect("silent");
    let err = run(&silent, &o, |_| {}).expect_err("silent");
    assert!(
        err.to_string().contains("no robot-to-robot readings"),
        "{err}"
    );
    // A node grid no machine can solve.
    let fine = BuildOptions {
        node_period_s: 1e-6,
        ..o.build
    };
    let err = build(&ds, &fine).expect_err("fine");
    assert!(err.to_string().contains("at most"), "{err}");
}

/// The whitened squares' mean of `values` (each `(error, σ)`).
fn mean_square(values: &[(f64, f64)]) -> f64 {
    values.iter().map(|(e, s)| (e / s).powi(2)).sum::<f64>() / values.len() as f64
}

#[test]
fn a_model_world_holds_the_model_it_is_made_with() {
    let ds = Dataset::load(&excerpt()).expect("excerpt");
    let sensors = twobot_mrclam::Sensors::measured();
    let world = twobot_mrclam::model_world(&ds, &sensors, 7).expect("world");
    // The same seed, the same world; another seed, another.
    let again = twobot_mrclam::model_world(&ds, &sensors, 7).expect("world");
    let other = twobot_mrclam::model_world(&ds, &sensors, 8).expect("world");
    let readings = |d: &Dataset| -> Vec<(f64, u32, f64, f64)> {
        d.robots
            .iter()
            .flat_map(|r| r.readings.iter())
            .map(|m| (m.t_s, m.barcode, m.range_m, m.bearing_rad))
            .collect()
    };
    assert_eq!(readings(&world), readings(&again));
    assert_ne!(readings(&world), readings(&other));
    // The readings of known subjects other than the observer are kept, at their times, but
    // for those outside the new truths (which run from each robot's first command inside its
    // truth to its last).
    let known = |d: &Dataset| {
        d.robots
            .iter()
            .flat_map(|r| r.readings.iter().map(move |m| (r.id, m)))
            .filter(|(id, m)| match d.subject(m.barcode) {
                Some(twobot_mrclam::Subject::Landmark(l)) => d.landmarks.contains_key(&l),
                Some(twobot_mrclam::Subject::Robot(o)) => o != *id,
                None => false,
            })
            .count()
    };
    let (kept, asked) = (known(&world), known(&ds));
    assert_eq!(kept, readings(&world).len());
    assert!(
        kept <= asked && kept as f64 > 0.99 * asked as f64,
        "{kept} of {asked}"
    );
    // The readings against the world's truth, whitened by the model's σ's: χ²(1) each, mean
    // 1 ± √(2/n) (n ≈ 2,000 of each).
    let (mut range, mut bearing) = (Vec::new(), Vec::new());
    for r in &world.robots {
        for m in &r.readings {
            let (p, _) = r.truth.at(m.t_s, 0.02).expect("truth");
            let target = match world.subject(m.barcode).expect("known") {
                twobot_mrclam::Subject::Landmark(l) => world.landmarks[&l],
                twobot_mrclam::Subject::Robot(o) => {
                    let (q, _) = world
                        .robot(o)
                        .and_then(|t| t.truth.at(m.t_s, 0.02))
                        .expect("truth");
                    [q.x, q.y]
                }
            };
            let (dx, dy) = (target[0] - p.x, target[1] - p.y);
            let (sr, sb) = sensors.reading_sigmas(dx.hypot(dy));
            range.push((m.range_m - dx.hypot(dy), sr));
            let e = twobot_geom::wrap_angle(m.bearing_rad - (dy.atan2(dx) - p.theta));
            bearing.push((e, sb));
        }
    }
    for (what, v) in [("range", &range), ("bearing", &bearing)] {
        let m = mean_square(v);
        let tol = 4.0 * (2.0 / v.len() as f64).sqrt();
        assert!(
            (m - 1.0).abs() < tol,
            "{what}: {m} over {} readings",
            v.len()
        );
    }
    // The commands against the world's truth over each command's interval: speed error
    // density σ_v (with the slip's share along the path), turn-rate error density σ_w.
    let vn = sensors.velocity;
    let (mut speed, mut turn) = (Vec::new(), Vec::new());
    for r in &world.robots {
        for w in r.odometry.windows(2) {
            let dt = w[1].t_s - w[0].t_s;
            let (Some((a, _)), Some((b, _))) =
                (r.truth.at(w[0].t_s, 0.02), r.truth.at(w[1].t_s, 0.02))
            else {
                continue;
            };
            let dh = twobot_geom::wrap_angle(b.theta - a.theta);
            let mid = a.theta + 0.5 * dh;
            let along = (b.x - a.x) * mid.cos() + (b.y - a.y) * mid.sin();
            let s_v = (vn.sigma_v.powi(2) + vn.sigma_slip.powi(2)).sqrt() / dt.sqrt();
            speed.push((w[0].v_m_s - along / dt, s_v));
            turn.push((w[0].w_rad_s - dh / dt, vn.sigma_w / dt.sqrt()));
        }
    }
    for (what, v) in [("speed", &speed), ("turn rate", &turn)] {
        let m = mean_square(v);
        let tol = 4.0 * (2.0 / v.len() as f64).sqrt();
        assert!(
            (m - 1.0).abs() < tol,
            "{what}: {m} over {} commands",
            v.len()
        );
    }
}

#[test]
fn model_worlds_are_the_same_whatever_the_thread_count_and_bounded() {
    let ds = Dataset::load(&excerpt()).expect("excerpt");
    let o = RunOptions::recommended();
    let results = run(&ds, &o, |_| {}).expect("run");
    let spread = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| twobot_mrclam::worlds(&ds, &o, &results, 2, 5, |_| {}).expect("worlds"))
    };
    let (one, two) = (spread(1), spread(2));
    assert_eq!(one, two);
    assert_eq!(one.configurations.len(), results.len());
    for c in &one.configurations {
        assert_eq!(c.nees.len(), 2);
        assert!(c.nees.iter().all(|n| n.is_finite() && *n > 0.0), "{c:?}");
        assert!(c.range.0 <= c.median && c.median <= c.range.1, "{c:?}");
    }
    // Requests the limit does not allow are refused, naming it.
    for n in [0, 1, twobot_mrclam::MAX_WORLDS + 1] {
        let e = twobot_mrclam::worlds(&ds, &o, &results, n, 1, |_| {}).expect_err("refused");
        assert!(e.to_string().contains("1000"), "{e}");
    }
}
