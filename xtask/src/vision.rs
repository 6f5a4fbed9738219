//! `cargo xtask vision`: regenerates the committed vision fixtures (a few frames with ground
//! truth, a small experiment folder for `twobot vision-steps`) and the eq. 49 model-error table
//! and figure of `docs/vision.md`. Deterministic: the same files every run.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use twobot_geom::{Se2, StepMeasurement};
use twobot_plot::{Series, render_lines};
use twobot_vision::synth::{Difficulty, Scene, encode_jpeg, ideal_features, random_scene, render};
use twobot_vision::{Camera, RangeModel, Target, bearing_and_range};

const JPEG_QUALITY: u8 = 85;

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d)?;
    }
    std::fs::write(path, bytes).with_context(|| format!("write {}", path.display()))
}

/// Frames with ground truth.
fn frames(root: &Path) -> Result<()> {
    let dir = root.join("fixtures/vision/frames");
    let mut truth = String::from(
        "# Ground truth of the synthetic frames (cargo xtask vision; twobot-vision's renderer).\n\
         # range_m: horizontal distance camera -> target axis; bearing_deg counter-clockwise;\n\
         # ball_u_px/ball_v_px/radius_u_px/radius_v_px/surface_v_px: exact pinhole features.\n\
         file,present,range_m,bearing_deg,camera_height_m,ball_u_px,ball_v_px,radius_u_px,radius_v_px,surface_v_px\n",
    );
    let mut scenes: Vec<(&str, Scene)> = vec![
        ("clean_2m_left5.jpg", Scene::clean(2.0, 5f64.to_radians())),
        (
            "clean_5m_right12.jpg",
            Scene::clean(5.0, (-12f64).to_radians()),
        ),
        ("easy_0.jpg", random_scene(Difficulty::Easy, 0, 11)),
        ("medium_1.jpg", random_scene(Difficulty::Medium, 1, 11)),
        (
            "hard_distractors.jpg",
            random_scene(Difficulty::Hard, 0, 11),
        ),
        ("hard_occluded.jpg", random_scene(Difficulty::Hard, 1, 11)),
        (
            "none_distractors.jpg",
            random_scene(Difficulty::NoTarget, 0, 11),
        ),
    ];
    // Plain backgrounds keep the committed files small.
    scenes[0].1.noise = 1.0;
    scenes[1].1.noise = 1.0;
    for (name, scene) in &scenes {
        let (img, t) = render(scene)?;
        write(&dir.join(name), &encode_jpeg(&img, JPEG_QUALITY)?)?;
        match t.features {
            Some(f) => writeln!(
                truth,
                "{name},true,{:.6},{:.6},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}",
                t.range_m,
                t.bearing.to_degrees(),
                scene.camera_height_m,
                f.center_u,
                f.center_v,
                f.radius_u,
                f.radius_v,
                f.surface_v
            )?,
            None => writeln!(truth, "{name},false,,,,,,,,")?,
        }
    }
    write(&dir.join("truth.csv"), truth.as_bytes())
}

/// A four-step straight-parallel experiment (robot 1 at the origin, robot 2 1.5 m to its left,
/// advancing 1.5 m per step, small heading errors), frames rendered from the true geometry.
fn experiment(root: &Path) -> Result<()> {
    let dir = root.join("fixtures/vision/experiment");
    // (mover, pose after the step: x, y, theta_deg counter-clockwise from +x).
    let moves: [(u8, f64, f64, f64); 4] = [
        (2, 0.1, 1.5, 3.0),
        (2, 1.6, 1.45, -4.0),
        (1, 1.5, 0.05, 2.0),
        (2, 3.05, 1.5, 1.0),
    ];
    let mut poses = [Se2::new(0.0, 0.0, 0.0), Se2::new(0.0, 0.0, 0.0)];
    let mut turret = String::from(
        "# Turret encoder angles per step and robot (deg, counter-clockwise from the robot's heading).\n\
         # Frames: stepNNN_robotK.jpg. Step 1 places robot 2 relative to robot 1; movers: 2,2,1,2.\n\
         step,robot,turret_deg,role\n",
    );
    let mut truth = String::from(
        "# True step measurements from the poses (twobot_geom::StepMeasurement::from_poses) and true poses.\n\
         step,mover,r_m,alpha_s_deg,alpha_t_deg,mover_x_m,mover_y_m,mover_theta_deg\n",
    );
    for (k, &(mover, x, y, h)) in moves.iter().enumerate() {
        let step = k as u32 + 1;
        let (mi, si) = if mover == 1 { (0, 1) } else { (1, 0) };
        poses[mi] = Se2::new(x, y, h.to_radians());
        let m = StepMeasurement::from_poses(&poses[si], &poses[mi])?;
        writeln!(
            truth,
            "{step},{mover},{:.6},{:.6},{:.6},{x},{y},{h}",
            m.r(),
            m.alpha_s().to_degrees(),
            m.alpha_t().to_degrees()
        )?;
        // Turret at the nearest multiple of 15°; the rest is the bearing in the image.
        for (robot, alpha) in [(si + 1, m.alpha_s()), (mi + 1, m.alpha_t())] {
            let turret_deg = (alpha.to_degrees() / 15.0).round() * 15.0;
            let role = if robot == mi + 1 {
                "mover"
            } else {
                "stationary"
            };
            writeln!(turret, "{step},{robot},{turret_deg},{role}")?;
            let mut scene = Scene::clean(m.r(), alpha - turret_deg.to_radians());
            scene.noise = 1.0;
            scene.seed = (step as u64) * 10 + robot as u64;
            scene.background = twobot_vision::synth::Background::Gradient {
                top: [0.55, 0.52, 0.50],
                bottom: [0.25, 0.22, 0.20],
            };
            let (img, _) = render(&scene)?;
            write(
                &dir.join(format!("step{step:03}_robot{robot}.jpg")),
                &encode_jpeg(&img, JPEG_QUALITY)?,
            )?;
        }
    }
    write(&dir.join("turret.csv"), turret.as_bytes())?;
    write(&dir.join("truth_steps.csv"), truth.as_bytes())
}

/// Eq. 49's range over-estimate with perfect features: table (markdown) and figure.
fn model_error(root: &Path) -> Result<String> {
    let cam = Camera::thesis();
    let t = Target::default();
    let ranges = [0.5, 0.8, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 7.0, 9.0, 11.0];
    let cases: [(&str, f64, f64); 4] = [
        ("centre (0°), camera level", 0.0, 0.0),
        ("10° off-axis, level", 10.0, 0.0),
        ("18° off-axis, level", 18.0, 0.0),
        ("centre, camera 0.15 m above the top surface", 0.0, 0.15),
    ];
    let err = |d: f64, b: f64, h: f64| -> Result<f64> {
        let f = ideal_features(&cam, &t, d, b.to_radians(), h);
        let (_, r) = bearing_and_range(&cam, &t, RangeModel::Thesis, &f)?;
        Ok(100.0 * (r / d - 1.0))
    };
    let mut md = String::from("| range (m) |");
    for (name, _, _) in &cases {
        write!(md, " {name} |")?;
    }
    md.push_str("\n|---|");
    for _ in &cases {
        md.push_str("---|");
    }
    md.push('\n');
    let mut series: Vec<Series> = cases
        .iter()
        .map(|(n, _, _)| Series {
            name: (*n).into(),
            points: Vec::new(),
        })
        .collect();
    for &d in &ranges {
        write!(md, "| {d} |")?;
        for (i, &(_, b, h)) in cases.iter().enumerate() {
            let e = err(d, b, h)?;
            write!(md, " {e:+.2} % |")?;
            series[i].points.push((d, e));
        }
        md.push('\n');
    }
    let svg = render_lines(
        "Eq. 48-49 range over-estimate with perfect image features (thesis camera)",
        &[(
            "thesis model / true - 1".into(),
            "range (m)".into(),
            "error (%)".into(),
            series,
        )],
    )?;
    write(
        &root.join("docs/figures/vision_model_error.svg"),
        svg.as_bytes(),
    )?;
    Ok(md)
}

/// The development set's table (rust backend), or `None` when the set is absent.
fn development_set(root: &Path) -> Result<Option<String>> {
    let dir = root.join("../shared/data/vision-dev");
    if !dir.join("truth.csv").exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(root.join("fixtures/vision/dev_camera.toml"))?;
    let config = twobot_vision::VisionConfig::from_toml(&text)?;
    let det = twobot_vision::RustDetector::new(&config)?;
    let classes = twobot_vision::labelled::evaluate(&det, &config, RangeModel::Pinhole, &dir)?;
    Ok(Some(twobot_vision::labelled::markdown(&classes)))
}

/// Replaces the text between `<!-- NAME:begin (cargo xtask vision) -->` and
/// `<!-- NAME:end -->` (appended when absent).
fn splice(text: &str, name: &str, md: &str) -> String {
    let begin = format!("<!-- {name}:begin (cargo xtask vision) -->");
    let end = format!("<!-- {name}:end -->");
    match (text.find(&begin), text.find(&end)) {
        (Some(a), Some(b)) if b > a => format!("{}{begin}\n{md}{}", &text[..a], &text[b..]),
        _ => format!("{text}\n{begin}\n{md}{end}\n"),
    }
}

/// Runs `cargo xtask vision`.
pub fn run(root: &Path) -> Result<()> {
    frames(root)?;
    experiment(root)?;
    let md = model_error(root)?;
    let doc = root.join("docs/vision.md");
    let mut text = splice(
        &std::fs::read_to_string(&doc).unwrap_or_default(),
        "model-error",
        &md,
    );
    match development_set(root)? {
        Some(dev) => text = splice(&text, "dev-set", &dev),
        None => eprintln!("note: ../shared/data/vision-dev absent: its table is left as it was"),
    }
    write(&doc, text.as_bytes())?;
    eprintln!(
        "wrote fixtures/vision/, docs/figures/vision_model_error.svg and the tables in docs/vision.md"
    );
    Ok(())
}
