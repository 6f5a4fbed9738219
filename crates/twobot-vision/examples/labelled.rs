//! Detection quality on a labelled frame folder (`DIR/truth.csv`, `DIR/frames/`):
//! `cargo run --release -p twobot-vision --example labelled DIR [CAMERA.toml] [rust|opencv]`,
//! e.g. `../shared/data/vision-dev fixtures/vision/dev_camera.toml`.
use std::path::PathBuf;

use twobot_vision::labelled::{evaluate, markdown};
use twobot_vision::{RangeModel, RustDetector, VisionConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(
        args.next()
            .ok_or("usage: labelled DIR [CAMERA.toml] [rust|opencv]")?,
    );
    let config = match args.next() {
        Some(p) => VisionConfig::from_toml(&std::fs::read_to_string(p)?)?,
        None => VisionConfig::default(),
    };
    let backend = args.next().unwrap_or_else(|| "rust".into());
    let det: Box<dyn twobot_vision::Detector> = match backend.as_str() {
        "rust" => Box::new(RustDetector::new(&config)?),
        #[cfg(feature = "opencv")]
        "opencv" => Box::new(twobot_vision::OpenCvDetector::new(&config)?),
        other => return Err(format!("unknown or disabled backend {other}").into()),
    };
    let classes = evaluate(det.as_ref(), &config, RangeModel::Pinhole, &dir)?;
    print!("{}", markdown(&classes));
    for c in &classes {
        for (i, why) in &c.report.failures {
            eprintln!("{} {}: {why}", c.class, c.files[*i]);
        }
    }
    Ok(())
}
