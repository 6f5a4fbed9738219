//! Evaluates a TUM estimate against a TUM truth and prints evo-style figures.
//!
//! `cargo run -p twobot-eval --example evaluate -- TRUTH.tum ESTIMATE.tum` (default: the
//! committed pair `fixtures/eval/{truth,estimate}.tum`).

use std::path::PathBuf;

use twobot_eval::{Options, Sample, Trajectory, evaluate, tum};

fn load(path: &PathBuf) -> Result<Trajectory, Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(path)?;
    let samples = tum::read(&text)
        .map_err(|e| format!("{}: {e}", path.display()))?
        .into_iter()
        .map(|(t, p)| Sample::new(t, p))
        .collect();
    Ok(Trajectory::new(1, samples)?)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let fixtures = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/eval");
    let mut args = std::env::args_os().skip(1).map(PathBuf::from);
    let truth = args.next().unwrap_or_else(|| fixtures.join("truth.tum"));
    let estimate = args.next().unwrap_or_else(|| fixtures.join("estimate.tum"));
    let o = Options {
        max_dt_s: 0.01,
        rpe_window_m: Some(1.0),
        ..Options::default()
    };
    let e = evaluate(&[load(&truth)?], &[load(&estimate)?], &o)?;
    let r = &e.robots[0];
    let p = r.summary.position_m;
    println!(
        "{} poses, {:.2} m travelled: position error RMSE {:.4} m, mean {:.4} m, median {:.4} m, max {:.4} m",
        p.n, r.distance_m, p.rmse, p.mean, p.median, p.max
    );
    println!(
        "heading error RMSE {:.3}°, final error {:.2} % of distance",
        r.summary.heading_rad.rmse.to_degrees(),
        r.final_error_pct_of_distance.unwrap_or(f64::NAN)
    );
    if let Some(rpe) = r.rpe {
        println!(
            "RPE over {} m: translation RMSE {:.4} m, rotation RMSE {:.3}° ({} pieces)",
            rpe.window_m,
            rpe.translation_m.rmse,
            rpe.rotation_rad.rmse.to_degrees(),
            rpe.translation_m.n
        );
    }
    Ok(())
}
