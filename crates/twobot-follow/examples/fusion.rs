//! Sec. 7.3.1: the planner's optimal trajectories for scenarios (a)-(d) followed by the polar
//! controller at a constant 5 m/s through a least-squares polynomial r_d(α) (4th order for
//! (a)-(c), 6th for (d), as the thesis did), gains of eq. 86; the closed loop's angular rate
//! against the planner's open-loop one, and (d) again with |ω| capped at ω_max by lowering v.
//!
//! `cargo run --release -p twobot-follow --example fusion`

use twobot_follow::{
    Controller, DesiredPath, Gains, PolarFrame, PolyPath, Se2, SimConfig, simulate,
};
use twobot_plan::{PlanOptions, Scenario, plan};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/plan");
    println!(
        "scenario | order | fit max residual | t_f plan | open-loop max |ω| | closed-loop peak |ω| | max cross-track | settled after / path | overshoot | final error | capped: peak |ω|, min v, time"
    );
    for (name, order) in [("a", 4), ("b", 4), ("c", 4), ("d", 6)] {
        let s = Scenario::from_toml(&std::fs::read_to_string(format!("{root}/{name}.toml"))?)?;
        let p = plan(&s, &PlanOptions::default())?;
        let pts: Vec<Se2> = p
            .states
            .iter()
            .map(|x| Se2 {
                x: x[0],
                y: x[1],
                theta: 0.0,
            })
            .collect();
        let xy: Vec<(f64, f64)> = p.states.iter().map(|x| (x[0], x[1])).collect();
        let frame = PolarFrame::along(s.stationary[0], s.stationary[1], &xy);
        let path = PolyPath::fit(&frame, &pts, order)?;
        let start = Se2 {
            x: s.start[0],
            y: s.start[1],
            theta: s.start[2],
        };
        let open_loop = p.controls.iter().map(|u| u[1].abs()).fold(0.0, f64::max);
        let run = |w_max: f64| {
            let ctl = Controller {
                gains: Gains::thesis(p.path_length_m),
                v: 5.0,
                w_max,
                min_denominator: 1e-3,
            };
            simulate(
                &frame,
                &start,
                &path as &dyn DesiredPath,
                &ctl,
                &SimConfig {
                    rate_per_m: 1e4,
                    ..SimConfig::default()
                },
            )
        };
        let free = run(f64::INFINITY)?.summary;
        let capped = run(s.w_max)?.summary;
        println!(
            "({name}) | {order} | {:.1e} m | {:.3} s | {:.1} °/s | {:.1} °/s | {:.2e} m | {:.2} / {:.2} m | {:.2} % | {:.1e} m | {:.1} °/s, {:.2} m/s, {:.3} s",
            path.residual_max,
            p.t_f,
            open_loop.to_degrees(),
            free.peak_w.to_degrees(),
            free.max_cross_track_m,
            free.settling_distance_m,
            free.path_length_m,
            free.overshoot_pct,
            free.final_position_error_m,
            capped.peak_w.to_degrees(),
            capped.min_v,
            capped.time_s,
        );
    }
    Ok(())
}
