//! Per-frame detection time on 1080 × 1920 synthetic frames (figures in docs/performance.md):
//! each backend after decoding, and the `twobot vision` path (JPEG decode + detect + model).
//! The decode alone is the baseline measured in the same run. With `../shared/data/vision-dev`
//! beside the project, two of its frames through the same path.
//!
//! `cargo bench -p twobot-vision --bench vision [--features opencv]`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use twobot_vision::synth::{Difficulty, random_scene, render};
use twobot_vision::{Detector, RangeModel, RustDetector, VisionConfig, decode, measure};

fn bench(c: &mut Criterion) {
    let config = VisionConfig::default();
    let detectors: Vec<Box<dyn Detector>> = vec![
        Box::new(RustDetector::new(&config).expect("config")) as Box<dyn Detector>,
        #[cfg(feature = "opencv")]
        Box::new(twobot_vision::OpenCvDetector::new(&config).expect("config")),
    ];
    let mut g = c.benchmark_group("vision");
    g.sample_size(20);
    for (name, d, i) in [
        ("easy", Difficulty::Easy, 0),
        ("medium", Difficulty::Medium, 1),
        ("hard_distractors", Difficulty::Hard, 0),
    ] {
        let (frame, _) = render(&random_scene(d, i, 7)).expect("render");
        for det in &detectors {
            g.bench_function(format!("detect_{}_{name}", det.name()), |b| {
                b.iter(|| black_box(det.detect(&frame)))
            });
        }
        if name == "medium" {
            let mut jpeg = Vec::new();
            let enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90);
            frame.write_with_encoder(enc).expect("encode");
            g.bench_function("decode_jpeg_q90", |b| {
                b.iter(|| black_box(decode(&jpeg).expect("decode")))
            });
            let det = &detectors[0];
            g.bench_function("cli_path_rust_medium", |b| {
                b.iter(|| {
                    let f = decode(&jpeg).expect("decode");
                    black_box(measure(det.as_ref(), &config, RangeModel::Pinhole, &f))
                })
            });
        }
    }
    // The slowest kinds of the independent development set, when it is beside the project:
    // a cluttered room (many mask blobs) and an 8-px ball (the model fit), decode included.
    let dev =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/vision-dev");
    if let Ok(text) = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures/vision/dev_camera.toml"),
    ) && dev.exists()
    {
        let config = VisionConfig::from_toml(&text).expect("dev camera");
        let det = RustDetector::new(&config).expect("config");
        for file in ["dev_048.jpg", "dev_012.jpg"] {
            let Ok(jpeg) = std::fs::read(dev.join("frames").join(file)) else {
                continue;
            };
            g.bench_function(
                format!("cli_path_rust_dev_{}", file.trim_end_matches(".jpg")),
                |b| {
                    b.iter(|| {
                        let f = decode(&jpeg).expect("decode");
                        black_box(measure(&det, &config, RangeModel::Pinhole, &f))
                    })
                },
            );
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
