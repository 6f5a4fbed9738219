//! The thesis' path-following simulation (sec. 7.2.2, Table 7.8, Fig. 7.11): on the path, and
//! starting nearly perpendicular to it on either side, at 10⁴ control loops per metre.
//!
//! `cargo run --release -p twobot-follow --example table_7_8`

use twobot_follow::{Controller, Gains, PolarFrame, Se2, SimConfig, StraightLine, simulate};

fn main() -> Result<(), twobot_follow::FollowError> {
    let frame = PolarFrame::new(0.0, 0.0, -15.0, 0.0);
    let line = StraightLine::new(15.0, 21.2, 45f64.to_radians())?;
    let (xe, ye) = frame.point(45f64.to_radians(), 21.2);
    let along = ye.atan2(xe + 15.0);
    let ctl = Controller {
        gains: Gains::thesis(line.length()),
        v: 1.0,
        w_max: f64::INFINITY,
        min_denominator: 1e-3,
    };
    println!(
        "path length d = {:.4} m, k1 = {:.5}, k2 = {:.5}",
        line.length(),
        ctl.gains.k1,
        ctl.gains.k2
    );
    println!(
        "initial heading      | max cross-track | settled after | overshoot | final error | peak ω"
    );
    for off in [0.0, -(90.0 - 0.6), 90.0 - 0.6] {
        let start = Se2 {
            x: -15.0,
            y: 0.0,
            theta: along + f64::to_radians(off),
        };
        let run = simulate(&frame, &start, &line, &ctl, &SimConfig::default())?;
        let s = run.summary;
        println!(
            "path {:+7.1}°        | {:>12.3e} m | {:>9.3} m   | {:>7.2} % | {:>8.2e} m | {:>6.1} °/s",
            off,
            s.max_cross_track_m,
            s.settling_distance_m,
            s.overshoot_pct,
            s.final_position_error_m,
            s.peak_w.to_degrees()
        );
    }
    Ok(())
}
