//! Sec. 7.3.1: the planner's optimal trajectories for scenarios (a)-(d) followed by the polar
//! controller at v = 5 m/s through a least-squares polynomial (4th order for (a)-(c), 6th for
//! (d), as the thesis did), gains of eq. 86.

use twobot_follow::{Controller, Gains, PolarFrame, PolyPath, Se2, SimConfig, Summary, simulate};
use twobot_plan::{PlanOptions, Scenario, plan};

fn fused(name: &str, order: usize, w_max: Option<f64>) -> (Summary, f64, f64) {
    let file = format!(
        "{}/../../fixtures/plan/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let s = Scenario::from_toml(&std::fs::read_to_string(file).expect("fixture")).expect("valid");
    let p = plan(&s, &PlanOptions::default()).expect("plan");
    assert!(p.converged, "({name}) plan did not converge");
    let xy: Vec<(f64, f64)> = p.states.iter().map(|x| (x[0], x[1])).collect();
    let frame = PolarFrame::along(s.stationary[0], s.stationary[1], &xy);
    let pts: Vec<Se2> = xy.iter().map(|&(x, y)| Se2 { x, y, theta: 0.0 }).collect();
    let path = PolyPath::fit(&frame, &pts, order).expect("fit");
    let start = Se2 {
        x: s.start[0],
        y: s.start[1],
        theta: s.start[2],
    };
    let ctl = Controller {
        gains: Gains::thesis(p.path_length_m),
        v: 5.0,
        w_max: w_max.unwrap_or(f64::INFINITY),
        min_denominator: 1e-3,
    };
    let run = simulate(&frame, &start, &path, &ctl, &SimConfig::default()).expect("simulate");
    let open_loop = p.controls.iter().map(|u| u[1].abs()).fold(0.0, f64::max);
    (run.summary, open_loop, s.w_max)
}

#[test]
fn scenarios_a_to_c_settle_within_half_the_path_with_under_10_percent_overshoot() {
    for name in ["a", "b", "c"] {
        let (s, open_loop, w_max) = fused(name, 4, None);
        assert!(s.reached, "({name})");
        assert!(
            s.settling_distance_m <= 0.5 * s.path_length_m,
            "({name}) settled after {} of {} m",
            s.settling_distance_m,
            s.path_length_m
        );
        assert!(
            s.overshoot_pct < 10.0,
            "({name}) overshoot {} %",
            s.overshoot_pct
        );
        assert!(
            s.final_position_error_m < 0.02,
            "({name}) {} m",
            s.final_position_error_m
        );
        // The planner's open-loop ω is bang-bang at its bound.
        assert!(
            (open_loop - w_max).abs() < 1e-6,
            "({name}) open loop {open_loop}"
        );
        eprintln!(
            "({name}) closed-loop peak ω {:.1}°/s vs open-loop {:.1}°/s, cross-track {:.3} m",
            s.peak_w.to_degrees(),
            open_loop.to_degrees(),
            s.max_cross_track_m
        );
    }
}

#[test]
fn scenario_d_peak_rate_and_saturation() {
    let (free, _, w_max) = fused("d", 6, None);
    assert!(free.reached && free.final_position_error_m < 0.02);
    eprintln!(
        "(d) peak ω {:.1}°/s unconstrained",
        free.peak_w.to_degrees()
    );
    let (capped, _, _) = fused("d", 6, Some(w_max));
    assert!(capped.reached && capped.final_position_error_m < 0.02);
    if free.peak_w > w_max {
        assert!(capped.saturated && capped.peak_w <= w_max * (1.0 + 1e-12) && capped.min_v < 5.0);
    }
}
