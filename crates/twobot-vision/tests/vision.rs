//! twobot-vision integration tests: quality bars on seeded synthetic sets, the
//! committed fixtures against their ground truth, the eq. 49 model error, backend agreement
//! (feature `opencv`) and decoder robustness.
//!
//! Ground truth comes from the renderer's geometry (`synth::ideal_features`: tangent planes of
//! the ball and the body's rim, computed from the scene, not from any detector), and the
//! experiment's step truth from the poses via `twobot_geom::StepMeasurement::from_poses`.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::path::PathBuf;

use proptest::prelude::*;
use twobot_vision::quality::{QualityReport, evaluate, quantile};
use twobot_vision::synth::{Difficulty, Scene, ideal_features, render};
use twobot_vision::{
    Camera, Detector, RangeModel, RustDetector, Target, VisionConfig, VisionError,
    bearing_and_range, decode, measure,
};

const N: usize = 40;
const SEED: u64 = 2026;

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/vision")
}

fn detectors(config: &VisionConfig) -> Vec<Box<dyn Detector>> {
    vec![
        Box::new(RustDetector::new(config).unwrap()) as Box<dyn Detector>,
        #[cfg(feature = "opencv")]
        Box::new(twobot_vision::OpenCvDetector::new(config).unwrap()),
    ]
}

fn report(d: Difficulty) -> QualityReport {
    let config = VisionConfig::default();
    let det = RustDetector::new(&config).unwrap();
    let r = evaluate(&det, &config, RangeModel::Pinhole, d, N, SEED).unwrap();
    for (i, why) in &r.failures {
        eprintln!("{d:?} frame {i}: {why}");
    }
    r
}

// Quality bars (pinhole model; docs/vision.md).

#[test]
fn easy_frames_bars() {
    let r = report(Difficulty::Easy);
    assert_eq!(r.found, r.with_target, "all found");
    assert_eq!(r.wrong, 0);
    assert!(
        quantile(&r.bearing_err_deg, 0.5) <= 0.02,
        "{:?}",
        r.bearing_err_deg
    );
    assert!(
        quantile(&r.bearing_err_deg, 1.0) <= 0.10,
        "{:?}",
        r.bearing_err_deg
    );
    assert!(
        quantile(&r.range_rel_err, 0.9) <= 0.01,
        "{:?}",
        r.range_rel_err
    );
}

#[test]
fn medium_frames_bars() {
    let r = report(Difficulty::Medium);
    assert!(r.found_fraction() >= 0.95, "{}/{}", r.found, r.with_target);
    assert!(
        quantile(&r.bearing_err_deg, 0.9) <= 0.10,
        "{:?}",
        r.bearing_err_deg
    );
    assert!(
        quantile(&r.range_rel_err, 0.9) <= 0.02,
        "{:?}",
        r.range_rel_err
    );
}

#[test]
fn hard_frames_bars() {
    let r = report(Difficulty::Hard);
    assert!(r.found_fraction() >= 0.80, "{}/{}", r.found, r.with_target);
    assert!(r.wrong <= 1, "{} wrong objects", r.wrong);
    assert!(
        quantile(&r.bearing_err_deg, 0.9) <= 0.30,
        "{:?}",
        r.bearing_err_deg
    );
    assert!(
        quantile(&r.range_rel_err, 0.5) <= 0.02,
        "{:?}",
        r.range_rel_err
    );
}

#[test]
fn frames_without_target_never_detect() {
    let config = VisionConfig::default();
    for det in detectors(&config) {
        let r = evaluate(
            det.as_ref(),
            &config,
            RangeModel::Pinhole,
            Difficulty::NoTarget,
            N,
            SEED,
        )
        .unwrap();
        assert_eq!(r.wrong, 0, "{}: {:?}", det.name(), r.failures);
    }
    // And the error is the typed NotFound, never a number.
    let mut s = Scene::clean(2.0, 0.0);
    s.present = false;
    let (frame, _) = render(&s).unwrap();
    let det = RustDetector::new(&config).unwrap();
    assert!(matches!(
        det.detect(&frame),
        Err(VisionError::NotFound { .. })
    ));
}

// The committed fixtures.

#[test]
fn committed_frames_match_their_truth() {
    let config = VisionConfig::default();
    let text = std::fs::read_to_string(fixtures().join("frames/truth.csv")).unwrap();
    let mut checked = 0;
    for det in detectors(&config) {
        for line in text
            .lines()
            .filter(|l| !l.starts_with('#') && !l.starts_with("file,"))
        {
            let f: Vec<&str> = line.split(',').collect();
            let frame =
                decode(&std::fs::read(fixtures().join("frames").join(f[0])).unwrap()).unwrap();
            let got = measure(det.as_ref(), &config, RangeModel::Pinhole, &frame);
            if f[1] == "false" {
                assert!(
                    matches!(got, Err(VisionError::NotFound { .. })),
                    "{} {}: {got:?}",
                    det.name(),
                    f[0]
                );
                continue;
            }
            let (range, bearing_deg): (f64, f64) = (f[2].parse().unwrap(), f[3].parse().unwrap());
            let (u, v): (f64, f64) = (f[5].parse().unwrap(), f[6].parse().unwrap());
            // The OpenCV backend (whole-contour ellipse fits) is not held to hard frames;
            // docs/performance.md reports how it fares there.
            if det.name() == "opencv" && f[0].starts_with("hard") {
                continue;
            }
            let m = got.unwrap_or_else(|e| panic!("{} {}: {e}", det.name(), f[0]));
            let d = m.detection.features;
            // Occluded frames: a partial outline pins the centre less tightly.
            let tol = if f[0].contains("occluded") {
                0.05 * f[7].parse::<f64>().unwrap()
            } else {
                1.0
            };
            assert!(
                (d.center_u - u).hypot(d.center_v - v) < tol,
                "{} {}: centre ({}, {}) vs ({u}, {v})",
                det.name(),
                f[0],
                d.center_u,
                d.center_v
            );
            assert!(
                (m.alpha_image.to_degrees() - bearing_deg).abs() < 0.1,
                "{} {}",
                det.name(),
                f[0]
            );
            assert!(
                (m.range_m / range - 1.0).abs() < 0.02,
                "{} {}: {} vs {range}",
                det.name(),
                f[0],
                m.range_m
            );
            checked += 1;
        }
    }
    assert!(checked >= 6);
}

// Eq. 48-49 against the exact inversion.

#[test]
fn thesis_range_overestimates_5_to_15_percent() {
    // With perfect features (from the scene geometry), eq. 49's constant angle per pixel
    // (γ_y/N_y = 6.36e-4 rad) is smaller than the true one near the centre (1/f_y = 7.29e-4):
    // N_L converts to too small an angle, so range comes out too long.
    let cam = Camera::thesis();
    let t = Target::default();
    for d in [1.0, 2.0, 4.0, 7.0, 11.0] {
        for b in [0.0f64, 10.0, 18.0] {
            let f = ideal_features(&cam, &t, d, b.to_radians(), 0.0);
            let (_, rt) = bearing_and_range(&cam, &t, RangeModel::Thesis, &f).unwrap();
            let (a, rp) = bearing_and_range(&cam, &t, RangeModel::Pinhole, &f).unwrap();
            let over = rt / d - 1.0;
            assert!((0.05..=0.15).contains(&over), "d {d} b {b}: {over}");
            assert!((rp / d - 1.0).abs() < 1e-9 && (a.to_degrees() - b).abs() < 1e-9);
        }
    }
    // On the far-range limit the over-estimate tends to N_y / (f_y γ_y) − 1 = 14.6 %.
    let lim = cam.height as f64 / (cam.fy * cam.fov_y) - 1.0;
    assert!((lim - 0.1462).abs() < 5e-4, "{lim}");
}

// Backends.

#[cfg(feature = "opencv")]
#[test]
fn backends_agree_on_clean_frames() {
    use twobot_vision::OpenCvDetector;
    let config = VisionConfig::default();
    let rust = RustDetector::new(&config).unwrap();
    let cv = OpenCvDetector::new(&config).unwrap();
    let mut worst: f64 = 0.0;
    for &(d, b) in &[
        (0.8, 0.0),
        (1.5, 12.0),
        (2.5, -8.0),
        (4.0, 17.0),
        (6.0, -3.0),
        (9.0, 5.0),
    ] {
        let mut s = Scene::clean(d, f64::to_radians(b));
        s.noise = 1.0;
        let (frame, truth) = render(&s).unwrap();
        let a = rust.detect(&frame).unwrap().features;
        let c = cv.detect(&frame).unwrap().features;
        let off = (a.center_u - c.center_u).hypot(a.center_v - c.center_v);
        worst = worst.max(off);
        assert!(
            off <= 0.5,
            "d {d} b {b}: rust ({}, {}) opencv ({}, {})",
            a.center_u,
            a.center_v,
            c.center_u,
            c.center_v
        );
        let t = truth.features.unwrap();
        assert!((c.center_u - t.center_u).hypot(c.center_v - t.center_v) < 1.0);
    }
    eprintln!("worst backend centre difference {worst:.3} px");
}

// Bad input.

#[test]
fn decoder_rejects_empty_truncated_and_foreign_files() {
    assert!(matches!(decode(&[]), Err(VisionError::Decode { .. })));
    assert!(matches!(
        decode(b"GIF89a......"),
        Err(VisionError::Decode { .. })
    ));
    assert!(matches!(
        decode(b"not an image at all"),
        Err(VisionError::Decode { .. })
    ));
    let jpeg = std::fs::read(fixtures().join("frames/clean_2m_left5.jpg")).unwrap();
    for cut in [2, 100, 600, jpeg.len() / 3] {
        assert!(decode(&jpeg[..cut]).is_err(), "truncated at {cut}");
    }
    // A decodable frame of the wrong size is an error naming both sizes.
    let small = image::RgbImage::new(64, 48);
    let config = VisionConfig::default();
    let e = measure(
        &RustDetector::new(&config).unwrap(),
        &config,
        RangeModel::Pinhole,
        &small,
    )
    .unwrap_err();
    assert!(e.to_string().contains("64 x 48"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// Random bytes, and random corruption of a real JPEG's body: never a panic.
    #[test]
    fn decoder_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..4096), flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..16)) {
        let _ = decode(&bytes);
        let mut png_head = vec![0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];
        png_head.extend_from_slice(&bytes);
        let _ = decode(&png_head);
        let mut jpeg = std::fs::read(fixtures().join("frames/clean_5m_right12.jpg")).unwrap();
        let n = jpeg.len();
        for (i, b) in flips {
            jpeg[i % n] ^= b;
        }
        if let Ok(img) = decode(&jpeg) {
            let config = VisionConfig::default();
            let _ = measure(&RustDetector::new(&config).unwrap(), &config, RangeModel::Pinhole, &img);
        }
    }
}

/// The development set of frames from an independent renderer beside the project (when
/// `../shared/data/vision-dev` exists; mandatory under `CI=true`), per class against the bars
/// of docs/vision.md, both backends. Its truth is the other renderer's geometry.
#[test]
fn development_set_bars() {
    use twobot_vision::labelled::{NO_TARGET, evaluate};
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/vision-dev");
    if !dir.join("truth.csv").exists() {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true: {} is required",
            dir.display()
        );
        eprintln!(
            "note: {} absent; development-set bars skipped",
            dir.display()
        );
        return;
    }
    let text = std::fs::read_to_string(fixtures().join("dev_camera.toml")).unwrap();
    let config = VisionConfig::from_toml(&text).unwrap();
    for det in detectors(&config) {
        let classes = evaluate(det.as_ref(), &config, RangeModel::Pinhole, &dir).unwrap();
        let get = |name: &str| {
            &classes
                .iter()
                .find(|c| c.class == name)
                .unwrap_or_else(|| panic!("no class {name}"))
                .report
        };
        let q = |v: &[f64], p: f64| quantile(v, p);
        let misses = |r: &QualityReport| r.with_target - r.found;
        let (easy, medium, hard, none) = (get("easy"), get("medium"), get("hard"), get(NO_TARGET));
        for c in &classes {
            for (i, why) in &c.report.failures {
                eprintln!("{} {} {}: {why}", det.name(), c.class, c.files[*i]);
            }
        }
        // easy: all found, bearing median ≤ 0.02°, range p90 ≤ 1 %.
        assert_eq!(misses(easy), 0);
        assert!(q(&easy.bearing_err_deg, 0.5) <= 0.02);
        assert!(q(&easy.range_rel_err, 0.9) <= 0.01);
        // medium: ≤ 1 miss, bearing p90 ≤ 0.1°, range p90 ≤ 1.5 %, max ≤ 3 %.
        assert!(misses(medium) <= 1);
        assert!(q(&medium.bearing_err_deg, 0.9) <= 0.1);
        assert!(q(&medium.range_rel_err, 0.9) <= 0.015);
        assert!(medium.range_rel_err.last().copied().unwrap_or(0.0) <= 0.03);
        // hard: ≤ 2 misses, no wrong detections, bearing max ≤ 0.5°, range median ≤ 1 %, p90 ≤ 3 %.
        assert!(misses(hard) <= 2);
        assert_eq!(hard.wrong, 0);
        assert!(hard.bearing_err_deg.last().copied().unwrap_or(0.0) <= 0.5);
        assert!(q(&hard.range_rel_err, 0.5) <= 0.01);
        assert!(q(&hard.range_rel_err, 0.9) <= 0.03);
        // No target: no detection.
        assert_eq!(none.wrong, 0);
        for r in [easy, medium, hard] {
            assert_eq!(r.wrong, 0);
        }
    }
}

/// One hardship at a time across the ball sizes the detector is built for (6-60 px across):
/// none, motion blur of 4 px in three directions, and 30 % of the ball covered from the left,
/// the right or above. Textured background, sensor noise, JPEG q90. Bars: the hard class's of
/// the development set (found, bearing within 0.5°, range within 3 %). A 6-px ball under 4 px
/// of blur or covered from above is a known limit (docs/vision.md) and not asserted.
#[test]
fn hardships_across_ball_sizes() {
    use twobot_vision::synth::{Background, Occluder, encode_jpeg};
    let config = VisionConfig::default();
    let camera = Camera::thesis();
    let target = Target::default();
    let mut rows = Vec::new();
    let detectors = detectors(&config);
    for diameter_px in [6.0, 9.0, 14.0, 30.0, 60.0] {
        let range_m = target.ball_diameter_m * camera.fx / diameter_px;
        let full = diameter_px > 6.0;
        let mut variants: Vec<(String, Scene)> = vec![(
            "no hardship".into(),
            Scene::clean(range_m, 2f64.to_radians()),
        )];
        for (i, direction) in [0.0f64, 45.0, 90.0]
            .into_iter()
            .enumerate()
            .filter(|_| full)
        {
            let mut s = Scene::clean(range_m, (-3.0f64).to_radians());
            s.motion_blur_px = 4.0;
            s.motion_blur_direction = direction.to_radians();
            s.seed = i as u64;
            variants.push((format!("motion blur 4 px at {direction}°"), s));
        }
        for (name, direction) in [
            ("left", std::f64::consts::PI),
            ("right", 0.0),
            ("above", -std::f64::consts::FRAC_PI_2),
        ]
        .into_iter()
        .filter(|(name, _)| full || *name != "above")
        {
            let mut s = Scene::clean(range_m, 4f64.to_radians());
            s.occluder = Some(Occluder {
                direction,
                fraction: 0.3,
                color: [0.30, 0.18, 0.12],
            });
            variants.push((format!("30 % occluded from {name}"), s));
        }
        for (name, mut s) in variants {
            s.background = Background::Texture {
                seed: 5,
                scale_px: 40.0,
            };
            s.noise = 2.0;
            let (img, truth) = render(&s).unwrap();
            let img = decode(&encode_jpeg(&img, 90).unwrap()).unwrap();
            for det in &detectors {
                let label = format!("{} {diameter_px} px, {name}", det.name());
                match measure(det.as_ref(), &config, RangeModel::Pinhole, &img) {
                    Ok(m) => {
                        let bearing_err = (m.alpha_image - truth.bearing).to_degrees();
                        let range_err = m.range_m / truth.range_m - 1.0;
                        eprintln!(
                            "{label}: bearing {bearing_err:+.4}°, range {:+.3} %",
                            100.0 * range_err
                        );
                        if bearing_err.abs() > 0.5 || range_err.abs() > 0.03 {
                            rows.push(format!(
                                "{label}: bearing {bearing_err:+.3}°, range {:+.2} %",
                                100.0 * range_err
                            ));
                        }
                    }
                    Err(e) => rows.push(format!("{label}: {e}")),
                }
            }
        }
    }
    assert!(rows.is_empty(), "{}", rows.join("\n"));
}
