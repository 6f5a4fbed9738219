//! Two robots leapfrog 50 m along +x, each step 10 m, alternating movers (the thesis' straight
//! path): each step's measurement comes from the true poses, is chained back into poses
//! (eq. 25) and propagated to first order (eq. 35-37). Prints each step's pose and σ beside
//! eq. 42's heading bound σ_θ = √(2n) σ_α for alternating movers.
//!
//! `cargo run -p twobot-geom --example leapfrog`

use twobot_geom::{
    MeasurementNoise, PoseEstimate, Robot, Se2, Step, StepMeasurement, localize_with_covariance,
};

fn main() -> Result<(), twobot_geom::GeomError> {
    let sigma_a = 0.3f64.to_radians();
    let noise = MeasurementNoise::new(0.01, sigma_a)?;
    // Robot 1 at the origin, robot 2 5 m to its left; both face +x.
    let mut truth = [Se2::new(0.0, 0.0, 0.0), Se2::new(0.0, 5.0, 0.0)];
    let mut steps = Vec::new();
    for k in 0..10 {
        let (mover, stationary) = if k % 2 == 0 { (1, 0) } else { (0, 1) };
        let p = truth[mover];
        truth[mover] = Se2::new(p.x + 10.0, p.y, p.theta);
        let m = StepMeasurement::from_poses(&truth[stationary], &truth[mover])?;
        let robot = if mover == 0 { Robot::One } else { Robot::Two };
        steps.push(Step::new(robot, m));
    }
    let start = [
        PoseEstimate::exact(Se2::new(0.0, 0.0, 0.0)),
        PoseEstimate::exact(Se2::new(0.0, 5.0, 0.0)),
    ];
    let estimates = localize_with_covariance(start, &steps, &noise);
    println!("step  mover  x [m]    y [m]   σ_x [m]  σ_y [m]  σ_θ [°]  eq. 42 σ_θ [°]");
    for (n, (step, e)) in steps.iter().zip(&estimates).enumerate() {
        let sd = |i: usize| e.covariance[(i, i)].sqrt();
        let bound = (2.0 * (n + 1) as f64).sqrt() * sigma_a;
        println!(
            "{:>4}  {:>5}  {:>7.3}  {:>6.3}  {:>7.4}  {:>7.4}  {:>7.4}  {:>14.4}",
            n + 1,
            if step.mover == Robot::One { 1 } else { 2 },
            e.pose.x,
            e.pose.y,
            sd(0),
            sd(1),
            sd(2).to_degrees(),
            bound.to_degrees()
        );
    }
    Ok(())
}
