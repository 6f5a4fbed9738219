//! Localization accuracy after the thesis' straight 200 m, 25-step path for the three advancing
//! patterns and the four sensor settings of Table 5.1: first-order Monte Carlo (N = 10,000),
//! exact Monte Carlo on the same draws, and the analytic value.
//!
//! `cargo run --release -p twobot-mc --example straight_path`

use twobot_mc::{Advance, McConfig, MeasurementNoise, PathSpec, run};

fn main() -> Result<(), twobot_mc::McError> {
    let settings = [(0.01, 0.1), (0.05, 0.1), (0.02, 0.5), (0.05, 1.0)];
    println!(
        "sigma_d sigma_alpha_deg advance     | total: first-order exact analytic | along-y first-order | across-x first-order"
    );
    for (sd, sa_deg) in settings {
        let noise = MeasurementNoise::new(sd, f64::to_radians(sa_deg))?;
        for adv in [Advance::Parallel, Advance::Alternating, Advance::Following] {
            let path = PathSpec::thesis_straight(adv).generate()?;
            let res = run(&path, &noise, &McConfig::new(10_000, 1))?;
            let last = &res.steps[res.steps.len() - 1];
            let (Some(fo), Some(ex)) = (&last.first_order, &last.exact) else {
                unreachable!("both methods were requested")
            };
            println!(
                "{:>6.0}% {:>15} {:<11} | {:>18.3} {:>5.3} {:>8.3} | {:>19.3} | {:>20.3}",
                sd * 100.0,
                sa_deg,
                adv.to_string(),
                fo.stats.sigma_total(),
                ex.stats.sigma_total(),
                last.analytic.sigma_total(),
                fo.stats.sigma_y(),
                fo.stats.sigma_x(),
            );
        }
    }
    Ok(())
}
