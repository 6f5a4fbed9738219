//! The thesis' single steps on a dataset's mutual robot-to-robot readings, and its sensors
//! measured against the truth.
//!
//! `cargo run -p twobot-mrclam --example pairs -- [DATASET_DIR]` (default: the committed
//! one-minute excerpt of dataset 6, `fixtures/mrclam/excerpt`).

use std::path::PathBuf;

use twobot_geom::MeasurementNoise;
use twobot_mrclam::{Dataset, calibrate, mutual_pairs, single_steps};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args_os().nth(1).map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/mrclam/excerpt"),
        PathBuf::from,
    );
    let ds = Dataset::load(&dir)?;
    let pairs = mutual_pairs(&ds, 0.05, 0.05)?;
    println!(
        "{}: {} robots, {} mutual pairs within 50 ms",
        dir.display(),
        ds.robots.len(),
        pairs.len()
    );
    for (name, sd, sa) in [
        ("thesis (1 %, 0.3°)", 0.01, 0.3),
        ("measured (4.3 %, 0.79°)", 0.043, 0.79),
    ] {
        let s = single_steps(
            &pairs,
            &MeasurementNoise::new(sd, f64::to_radians(sa))?,
            false,
        )?;
        println!(
            "{name}: mean position error {:.3} m, heading σ {:.2}°, NEES {:.2} (ideal 2)",
            s.position_mean_m,
            s.heading_std_rad.to_degrees(),
            s.nees_position
        );
    }
    if let Some(c) = calibrate(&ds) {
        println!(
            "time-stamp lag {:.0} ms; robot-to-robot range bias {:+.2} %, σ {:.2} %; bearing σ {:.2}°",
            1e3 * c.lag_s,
            100.0 * c.robots.range_bias,
            100.0 * c.robots.range_sigma,
            c.robots.bearing_sigma_rad.to_degrees()
        );
    }
    Ok(())
}
