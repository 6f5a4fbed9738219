//! `twobot vision` and `twobot vision-steps`: frames to measurements to steps.

use super::*;

fn vision_fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/vision")
}

#[test]
fn vision_frames_contract_and_unreadable_frames() {
    let d = tmpdir();
    let frames = vision_fixtures().join("frames");
    let good = frames.join("clean_2m_left5.jpg");
    let none = frames.join("none_distractors.jpg");
    let corrupt = d.path().join("corrupt.jpg");
    fs::write(&corrupt, b"\xFF\xD8\xFF\xE0 this is not really a jpeg").unwrap();
    let empty = d.path().join("empty.png");
    fs::write(&empty, b"").unwrap();
    let out = d.path().join("vision.csv");
    let args: Vec<String> = std::iter::once("vision".to_string())
        .chain(
            [&good, &corrupt, &none, &empty]
                .iter()
                .map(|p| p.display().to_string()),
        )
        .chain(["--out".into(), out.display().to_string()])
        .collect();
    let o = twobot(
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
        d.path(),
    );
    // Unreadable frames: each named on stderr, exit 2, nothing written (a failed run leaves
    // the output as it was).
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("corrupt.jpg") && e.contains("empty.png"), "{e}");
    assert!(!out.exists());
    let readable = [&good, &none].map(|p| p.display().to_string());
    let out_arg = out.display().to_string();
    let o = twobot(
        &["vision", &readable[0], &readable[1], "--out", &out_arg],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (h, rows) = read_csv(&out);
    assert_eq!(
        h,
        [
            "file",
            "found",
            "ball_x_px",
            "ball_y_px",
            "ball_radius_px",
            "feature_px",
            "alpha_image_deg",
            "range_m",
            "confidence",
            "sigma_alpha_image_deg",
            "sigma_range_m"
        ]
    );
    assert_eq!(rows.len(), 2);
    // The range σ: positive and small against the range on a clean 2-m frame.
    let sr = num(&rows[0][col(&h, "sigma_range_m")]);
    assert!(sr > 0.0 && sr < 0.01, "{sr}");
    // Ground truth of the clean frame (fixtures/vision/frames/truth.csv, from the renderer's
    // geometry): 2 m, 5° left.
    assert_eq!(rows[0][col(&h, "found")], "true");
    assert!((num(&rows[0][col(&h, "alpha_image_deg")]) - 5.0).abs() < 0.02);
    assert!((num(&rows[0][col(&h, "range_m")]) - 2.0).abs() < 0.02);
    // No target: found=false and empty numeric fields.
    assert_eq!(rows[1][col(&h, "found")], "false");
    assert!(rows[1][2..].iter().all(String::is_empty), "{:?}", rows[1]);
    // The thesis model reads the same frame ~14 % long (eq. 49; docs/vision.md).
    let o = twobot(
        &["vision", good.to_str().unwrap(), "--model", "thesis"],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let r: f64 = num(text.lines().nth(1).unwrap().split(',').nth(7).unwrap());
    assert!((1.10..1.17).contains(&(r / 2.0)), "{r}");
}

#[test]
fn vision_steps_reproduce_the_experiment_and_localize() {
    let d = tmpdir();
    let exp = vision_fixtures().join("experiment");
    let steps = d.path().join("steps.csv");
    let o = twobot(
        &[
            "vision-steps",
            "--frames",
            exp.to_str().unwrap(),
            "--turret",
            exp.join("turret.csv").to_str().unwrap(),
            "--out",
            steps.to_str().unwrap(),
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // Truth from the poses (truth_steps.csv: StepMeasurement::from_poses).
    let (th, truth) = read_csv(&exp.join("truth_steps.csv"));
    let (h, rows) = read_csv(&steps);
    assert_eq!(rows.len(), truth.len());
    for (r, t) in rows.iter().zip(&truth) {
        assert_eq!(r[col(&h, "mover")], t[col(&th, "mover")]);
        let (r_m, r_true) = (num(&r[col(&h, "r_m")]), num(&t[col(&th, "r_m")]));
        assert!((r_m / r_true - 1.0).abs() < 0.005);
        // The step's σ: the mean of two frames' σ's, each a fraction of a percent here.
        let s = num(&r[col(&h, "sigma_r_m")]);
        assert!(s > 0.0 && s < 0.005 * r_true, "{s}");
        for a in ["alpha_s_deg", "alpha_t_deg"] {
            assert!(
                (num(&r[col(&h, a)]) - num(&t[col(&th, a)])).abs() < 0.02,
                "{a}"
            );
        }
    }
    // Straight into localize: the last mover's pose within 1 cm and 0.1° of the truth.
    let poses = d.path().join("poses.csv");
    let o = twobot(
        &[
            "localize",
            steps.to_str().unwrap(),
            "--out",
            poses.to_str().unwrap(),
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (ph, prow) = read_csv(&poses);
    let last = prow.last().unwrap();
    let t = truth.last().unwrap();
    let dx = num(&last[col(&ph, "x_m")]) - num(&t[col(&th, "mover_x_m")]);
    let dy = num(&last[col(&ph, "y_m")]) - num(&t[col(&th, "mover_y_m")]);
    assert!(dx.hypot(dy) < 0.01, "{dx} {dy}");
    assert!((num(&last[col(&ph, "theta_deg")]) - num(&t[col(&th, "mover_theta_deg")])).abs() < 0.1);
}

#[test]
fn vision_steps_bad_input_exits_2() {
    let d = tmpdir();
    let exp = vision_fixtures().join("experiment");
    let turret = d.path().join("turret.csv");
    let out = d.path().join("steps.csv");
    let cases: [(&str, &str); 4] = [
        ("step,robot,turret_deg\n1,1,90\n1,3,-90\n", "robot"),
        ("step,robot,turret_deg\n1,1,90\n1,1,-90\n", "two rows"),
        ("step,robot,turret_deg\n1,1,abc\n1,2,-90\n", "turret_deg"),
        ("step,robot\n1,1\n1,2\n", "turret_deg"),
    ];
    for (text, needle) in cases {
        fs::write(&turret, text).unwrap();
        let o = twobot(
            &[
                "vision-steps",
                "--frames",
                exp.to_str().unwrap(),
                "--turret",
                turret.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
            ],
            d.path(),
        );
        assert_eq!(o.status.code(), Some(2), "{text}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(needle) && stderr(&o).contains("turret.csv"),
            "{}",
            stderr(&o)
        );
        assert!(!out.exists());
    }
    // A camera file with a bad field.
    let cam = d.path().join("camera.toml");
    fs::write(&cam, "[camera]\nfov_y_deg = -3\n").unwrap();
    let o = twobot(
        &[
            "vision",
            exp.join("step001_robot1.jpg").to_str().unwrap(),
            "--camera",
            cam.to_str().unwrap(),
        ],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("camera.toml") && stderr(&o).contains("fov_y"),
        "{}",
        stderr(&o)
    );
}
