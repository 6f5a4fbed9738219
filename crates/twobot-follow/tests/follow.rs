//! Table 7.8 / Fig. 7.11 (sec. 7.2.2) and property tests of the closed loop.

use proptest::prelude::*;
use twobot_follow::{
    Controller, FollowError, Gains, PolarFrame, Se2, SimConfig, StraightLine, errors,
    lyapunov_matrix, simulate,
};

/// Table 7.8: P_r = (0, 0), P_0 = (−15, 0), (r_e, α_e) = (21.2 m, 45°), v = 1 m/s; gains of eq. 86.
fn table_7_8(heading_offset_deg: f64, rate: f64) -> (twobot_follow::SimResult, f64) {
    let frame = PolarFrame::new(0.0, 0.0, -15.0, 0.0);
    let line = StraightLine::new(15.0, 21.2, 45f64.to_radians()).expect("line");
    let (xe, ye) = frame.point(45f64.to_radians(), 21.2);
    let along = ye.atan2(xe + 15.0);
    let start = Se2 {
        x: -15.0,
        y: 0.0,
        theta: along + heading_offset_deg.to_radians(),
    };
    let ctl = Controller {
        gains: Gains::thesis(line.length()),
        v: 1.0,
        w_max: f64::INFINITY,
        min_denominator: 1e-3,
    };
    let cfg = SimConfig {
        rate_per_m: rate,
        ..SimConfig::default()
    };
    (
        simulate(&frame, &start, &line, &ctl, &cfg).expect("simulate"),
        line.length(),
    )
}

#[test]
fn table_7_8_on_the_path_stays_within_1e_4_of_the_length() {
    // Fig. 7.11 left: "a very small error which was 4 orders smaller than the length".
    let (run, d) = table_7_8(0.0, 1e4);
    assert!((d - 14.99).abs() < 0.01, "d = {d}");
    let s = run.summary;
    assert!(s.reached);
    assert!(s.max_cross_track_m <= 1e-4 * d, "{} m", s.max_cross_track_m);
    assert!(
        s.final_position_error_m < 1e-3,
        "{}",
        s.final_position_error_m
    );
}

#[test]
fn table_7_8_nearly_perpendicular_start_converges_within_half_the_path() {
    // Fig. 7.11 right: initial heading −90° + ε; both sides, ε = 0.6°.
    for offset in [-(90.0 - 0.6), 90.0 - 0.6] {
        let (run, d) = table_7_8(offset, 1e4);
        let s = run.summary;
        assert!(s.reached, "offset {offset}");
        assert!(
            s.settling_distance_m <= 0.5 * d,
            "offset {offset}: settled after {} m of {d}",
            s.settling_distance_m
        );
        assert!(
            s.overshoot_pct < 10.0,
            "offset {offset}: overshoot {} %",
            s.overshoot_pct
        );
        assert!(
            s.final_position_error_m < 0.02,
            "offset {offset}: {} m",
            s.final_position_error_m
        );
        assert_eq!(s.near_singular_ticks, 0, "ε = 0.6° is outside the guard");
        // Cross-track error checked independently: perpendicular distance to the line P0–Pe.
        let frame = PolarFrame::new(0.0, 0.0, -15.0, 0.0);
        let (xe, ye) = frame.point(45f64.to_radians(), 21.2);
        let (ux, uy) = ((xe + 15.0) / d, ye / d);
        let worst = run
            .series
            .iter()
            .map(|m| ((m.pose.x + 15.0) * uy - m.pose.y * ux).abs())
            .fold(0.0, f64::max);
        assert!(
            s.max_cross_track_m >= worst - 1e-9,
            "{} < {worst}",
            s.max_cross_track_m
        );
        assert!(
            s.max_cross_track_m < worst * 1.01 + 1e-6,
            "{} vs {worst}",
            s.max_cross_track_m
        );
    }
}

#[test]
fn saturation_lowers_speed_and_keeps_the_path() {
    let frame = PolarFrame::new(0.0, 0.0, -15.0, 0.0);
    let line = StraightLine::new(15.0, 21.2, 45f64.to_radians()).expect("line");
    let (xe, ye) = frame.point(45f64.to_radians(), 21.2);
    let start = Se2 {
        x: -15.0,
        y: 0.0,
        theta: ye.atan2(xe + 15.0) + 60f64.to_radians(),
    };
    let mk = |w_max: f64| Controller {
        gains: Gains::thesis(line.length()),
        v: 5.0,
        w_max,
        min_denominator: 1e-3,
    };
    let cfg = SimConfig {
        rate_per_m: 2e3,
        ..SimConfig::default()
    };
    let free = simulate(&frame, &start, &line, &mk(f64::INFINITY), &cfg).expect("run");
    let limit = 0.5 * free.summary.peak_w;
    let capped = simulate(&frame, &start, &line, &mk(limit), &cfg).expect("run");
    assert!(capped.summary.saturated && !free.summary.saturated);
    assert!(capped.summary.peak_w <= limit * (1.0 + 1e-12));
    assert!(capped.summary.min_v < 5.0);
    // Same curvature at every tick → the same geometric path.
    let d = (free.summary.max_cross_track_m - capped.summary.max_cross_track_m).abs();
    assert!(d < 1e-3, "{d}");
    assert!(capped.summary.final_position_error_m < 0.02);
}

#[test]
fn bad_input_is_rejected() {
    let frame = PolarFrame::new(0.0, 0.0, -15.0, 0.0);
    let line = StraightLine::new(15.0, 21.2, 0.7).expect("line");
    let ctl = Controller {
        gains: Gains::thesis(10.0),
        v: 1.0,
        w_max: f64::INFINITY,
        min_denominator: 1e-3,
    };
    let cfg = SimConfig::default();
    let on_stationary = Se2 {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
    };
    assert_eq!(
        simulate(&frame, &on_stationary, &line, &ctl, &cfg),
        Err(FollowError::OnStationaryRobot)
    );
    let nan = Se2 {
        x: f64::NAN,
        y: 0.0,
        theta: 0.0,
    };
    assert!(matches!(
        simulate(&frame, &nan, &line, &ctl, &cfg),
        Err(FollowError::NonFinite(_))
    ));
    assert!(matches!(
        StraightLine::new(15.0, 15.0, 0.0),
        Err(FollowError::Invalid(_))
    ));
    let slow = Controller { v: 0.0, ..ctl };
    let p0 = Se2 {
        x: -15.0,
        y: 0.0,
        theta: 1.0,
    };
    assert!(simulate(&frame, &p0, &line, &slow, &cfg).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Random straight-line tasks away from the singularity: the errors decay and the Lyapunov
    /// function V = eᵀPe of eq. 72 (P from ÃᵀP + PÃ = −I) never increases along the run.
    #[test]
    fn errors_decay_and_lyapunov_decreases(
        r0 in 6.0..30.0f64, re in 6.0..30.0f64, ae_deg in 25.0..110.0f64,
        offset_deg in -40.0..40.0f64, zeta in 0.5..0.9f64,
    ) {
        let frame = PolarFrame::new(0.0, 0.0, r0, 0.0);
        let line = StraightLine::new(r0, re, ae_deg.to_radians()).expect("valid task");
        let (xe, ye) = frame.point(ae_deg.to_radians(), re);
        let start = Se2 { x: r0, y: 0.0, theta: ye.atan2(xe - r0) + offset_deg.to_radians() };
        let gains = Gains::pole_placement(zeta, 0.5 * line.length()).expect("gains");
        let ctl = Controller { gains, v: 1.0, w_max: f64::INFINITY, min_denominator: 1e-3 };
        let cfg = SimConfig { rate_per_m: 2e3, record_every: 10, ..SimConfig::default() };
        let run = simulate(&frame, &start, &line, &ctl, &cfg).expect("simulate");
        prop_assert!(run.summary.reached);
        let p = lyapunov_matrix(&gains);
        let v = |e: &twobot_follow::Errors| {
            p[0][0] * e.e_r * e.e_r + 2.0 * p[0][1] * e.e_r * e.e_phi + p[1][1] * e.e_phi * e.e_phi
        };
        let v0 = v(&run.series[0].errors);
        prop_assert!(v0 > 0.0);
        let mut prev = v0;
        for smp in &run.series[1..] {
            let cur = v(&errors(&line, &smp.polar));
            prop_assert!(cur <= prev * (1.0 + 1e-6) + 1e-15, "V rose from {prev} to {cur} at s = {}", smp.s);
            prev = cur;
        }
        prop_assert!(prev < 0.05 * v0, "V only fell to {} of its start", prev / v0);
    }
}

#[test]
fn noisy_measurements_still_reach_the_target_and_are_seeded() {
    // σ_d = 1 %, σ_α = 0.3° (the thesis experiment's sensors) on every control tick.
    let frame = PolarFrame::new(0.0, 0.0, -15.0, 0.0);
    let line = StraightLine::new(15.0, 21.2, 45f64.to_radians()).expect("line");
    let (xe, ye) = frame.point(45f64.to_radians(), 21.2);
    let start = Se2 {
        x: -15.0,
        y: 0.0,
        theta: ye.atan2(xe + 15.0) + 0.5,
    };
    let ctl = Controller {
        gains: Gains::thesis(line.length()),
        v: 1.0,
        w_max: f64::INFINITY,
        min_denominator: 1e-3,
    };
    let noise = |seed| twobot_follow::SeededNoise {
        model: twobot_geom::MeasurementNoise::new(0.01, 0.3f64.to_radians()).expect("noise"),
        seed,
    };
    let cfg = |seed| SimConfig {
        rate_per_m: 1e3,
        noise: Some(noise(seed)),
        ..SimConfig::default()
    };
    let a = simulate(&frame, &start, &line, &ctl, &cfg(7)).expect("run");
    let b = simulate(&frame, &start, &line, &ctl, &cfg(7)).expect("run");
    let c = simulate(&frame, &start, &line, &ctl, &cfg(8)).expect("run");
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert!(a.summary.reached);
    // Range noise of 1 % of ~15 m is ~0.15 m per tick, averaged by the loop; the end point stays
    // within a few decimetres.
    assert!(
        a.summary.final_position_error_m < 0.5,
        "{}",
        a.summary.final_position_error_m
    );
}

#[test]
fn a_counter_clockwise_target_is_followed_as_the_mirror_image() {
    // Table 7.8 and its mirror about the x axis (target at (−14.99, −14.99)), both 30° off the
    // path towards the stationary robot: the runs are mirror images.
    let run = |sign: f64| {
        let (xe, ye) = PolarFrame::new(0.0, 0.0, -15.0, 0.0).point(45f64.to_radians(), 21.2);
        let ye = sign * ye;
        let frame = PolarFrame::towards(0.0, 0.0, -15.0, 0.0, xe, ye);
        let target = frame.to_polar(
            &Se2 {
                x: xe,
                y: ye,
                theta: 0.0,
            },
            0.0,
        );
        let line = StraightLine::new(15.0, target.r, target.alpha).expect("line");
        let along = ye.atan2(xe + 15.0);
        let start = Se2 {
            x: -15.0,
            y: 0.0,
            theta: along - sign * 30f64.to_radians(),
        };
        let ctl = Controller {
            gains: Gains::thesis(line.length()),
            v: 1.0,
            w_max: f64::INFINITY,
            min_denominator: 1e-3,
        };
        let cfg = SimConfig {
            rate_per_m: 2e3,
            ..SimConfig::default()
        };
        (
            frame.dir,
            simulate(&frame, &start, &line, &ctl, &cfg).expect("run"),
        )
    };
    let (d1, a) = run(1.0);
    let (d2, b) = run(-1.0);
    assert_eq!((d1, d2), (1.0, -1.0));
    assert!(a.summary.reached && b.summary.reached);
    assert!((a.summary.max_cross_track_m - b.summary.max_cross_track_m).abs() < 1e-9);
    assert!((a.summary.overshoot_pct - b.summary.overshoot_pct).abs() < 1e-6);
    assert_eq!(a.series.len(), b.series.len());
    for (p, q) in a.series.iter().zip(&b.series) {
        assert!((p.pose.x - q.pose.x).abs() < 1e-9 && (p.pose.y + q.pose.y).abs() < 1e-9);
    }
}
