//! Detection quality on the seeded synthetic sets: `cargo run -p twobot-vision --example quality [N] [rust|opencv]`.
use twobot_vision::quality::{evaluate, quantile};
use twobot_vision::synth::Difficulty;
use twobot_vision::{RangeModel, RustDetector, VisionConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(40);
    let config = VisionConfig::default();
    let backend = std::env::args().nth(2).unwrap_or_else(|| "rust".into());
    let det: Box<dyn twobot_vision::Detector> = match backend.as_str() {
        "rust" => Box::new(RustDetector::new(&config)?),
        #[cfg(feature = "opencv")]
        "opencv" => Box::new(twobot_vision::OpenCvDetector::new(&config)?),
        other => return Err(format!("unknown or disabled backend {other}").into()),
    };
    println!(
        "class      frames found wrong  bearing_med_deg bearing_p90 bearing_max  range_med range_p90"
    );
    for (name, d) in [
        ("easy", Difficulty::Easy),
        ("medium", Difficulty::Medium),
        ("hard", Difficulty::Hard),
        ("no-target", Difficulty::NoTarget),
    ] {
        let r = evaluate(det.as_ref(), &config, RangeModel::Pinhole, d, n, 2026)?;
        println!(
            "{name:<10} {:>6} {:>5} {:>5}  {:>15.4} {:>11.4} {:>11.4}  {:>8.4}% {:>8.4}%",
            r.frames,
            r.found,
            r.wrong,
            quantile(&r.bearing_err_deg, 0.5),
            quantile(&r.bearing_err_deg, 0.9),
            quantile(&r.bearing_err_deg, 1.0),
            100.0 * quantile(&r.range_rel_err, 0.5),
            100.0 * quantile(&r.range_rel_err, 0.9),
        );
        for (i, why) in &r.failures {
            println!("    frame {i}: {why}");
        }
    }
    Ok(())
}
