//! `twobot evaluate`, `--format tum` and `twobot mrclam`: hand-derived errors and NEES, TUM
//! files as evo reads them, the report folder on the committed MRCLAM excerpt, and bad input.

use super::*;

fn write(d: &Path, name: &str, text: &str) {
    fs::write(d.join(name), text).expect("write");
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&fs::read_to_string(p).expect("json")).expect("parse")
}

#[test]
fn errors_and_nees_are_the_hand_derived_ones() {
    let d = tmpdir();
    write(
        d.path(),
        "truth.csv",
        "step,robot,x_m,y_m,theta_deg\n0,1,0,0,0\n1,1,3,4,90\n2,1,6,8,180\n",
    );
    // Step 1 is 3 cm, 4 cm off (5 cm) with σ = 5 cm on x and y and 1° on θ: NEES 1; step 2 is
    // 2° off in heading across ±180°: NEES (2/1)² = 4. Step 0 is known exactly (no NEES).
    let cov = "0.0025,0,0,0.0025,0,0.00030461741978670857";
    write(
        d.path(),
        "est.csv",
        &format!(
            "step,robot,x_m,y_m,theta_deg,cov_xx_m2,cov_xy_m2,cov_xtheta_m_rad,cov_yy_m2,cov_ytheta_m_rad,cov_thetatheta_rad2\n0,1,0,0,0,0,0,0,0,0,0\n1,1,3.03,4.04,90,{cov}\n2,1,6,8,-178,{cov}\n"
        ),
    );
    let o = twobot(
        &[
            "evaluate",
            "--truth",
            "truth.csv",
            "--estimate",
            "est.csv",
            "--out",
            "e.csv",
            "--json",
            "s.json",
            "--plot",
            "f.svg",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (h, rows) = read_csv(&d.path().join("e.csv"));
    let pe = col(&h, "position_error_m");
    let ne = col(&h, "nees");
    let dth = col(&h, "dtheta_deg");
    assert!((num(&rows[1][pe]) - 0.05).abs() < 1e-12);
    assert!((num(&rows[1][ne]) - 1.0).abs() < 1e-9);
    assert!((num(&rows[2][dth]) - 2.0).abs() < 1e-9, "{}", rows[2][dth]);
    assert!((num(&rows[2][ne]) - 4.0).abs() < 1e-9);
    assert_eq!(rows[0][ne], "", "an exact pose has no NEES");
    let s = json(&d.path().join("s.json"));
    let r = &s["robots"][0];
    // Distance 10 m; the last pose is on the spot: 0 %.
    assert!((r["distance_m"].as_f64().expect("d") - 10.0).abs() < 1e-12);
    assert!((r["nees"]["mean"].as_f64().expect("mean") - 2.5).abs() < 1e-9);
    assert_eq!(r["nees"]["n"], 2);
    let rmse = (0.05f64.powi(2) / 3.0).sqrt();
    assert!((r["position_error_m"]["rmse"].as_f64().expect("rmse") - rmse).abs() < 1e-12);
    assert!(
        fs::read_to_string(d.path().join("f.svg"))
            .expect("svg")
            .contains("NEES")
    );
}

#[test]
fn tum_files_round_trip_through_path_localize_and_evaluate() {
    let d = tmpdir();
    let path = |extra: &[&str]| {
        let mut a = vec![
            "path",
            "--shape",
            "s",
            "--advance",
            "alternating",
            "--steps",
            "12",
        ];
        a.extend_from_slice(extra);
        let o = twobot(&a, d.path());
        assert!(o.status.success(), "{}", stderr(&o));
    };
    path(&["--out", "truth.csv", "--steps-out", "steps.csv"]);
    path(&["--format", "tum", "--out", "truth"]);
    let (h, poses) = read_csv(&d.path().join("truth.csv"));
    let text = fs::read_to_string(d.path().join("truth_robot2.tum")).expect("tum");
    let lines: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    let robot2: Vec<&Vec<String>> = poses
        .iter()
        .filter(|r| r[col(&h, "robot")] == "2")
        .collect();
    assert_eq!(lines.len(), robot2.len());
    for (l, r) in lines.iter().zip(&robot2) {
        let v: Vec<f64> = l.split(' ').map(num).collect();
        assert_eq!(v.len(), 8, "{l}");
        // timestamp = step; tz = qx = qy = 0; qz, qw the half-angle sine and cosine.
        assert_eq!(v[0], num(&r[0]));
        assert_eq!((v[3], v[4], v[5]), (0.0, 0.0, 0.0));
        let th = num(&r[col(&h, "theta_deg")]).to_radians();
        assert!((v[6] - (th / 2.0).sin()).abs() < 1e-12 && (v[7] - (th / 2.0).cos()).abs() < 1e-12);
    }
    // Localize with the step times passed through: t_s = 100 + 2·step.
    let steps = fs::read_to_string(d.path().join("steps.csv")).expect("steps");
    let mut timed = String::new();
    for (k, l) in steps.lines().enumerate() {
        timed.push_str(&if k == 0 {
            format!("{l},t_s\n")
        } else {
            format!("{l},{}\n", 100 + 2 * k)
        });
    }
    write(d.path(), "timed.csv", &timed);
    let init = |r: &Vec<String>| format!("{}:{},{},{}", r[1], r[2], r[3], r[4]);
    let o = twobot(
        &[
            "localize",
            "timed.csv",
            "--sigma-d",
            "0.02",
            "--sigma-alpha-deg",
            "0.5",
            "--initial",
            &init(&poses[0]),
            "--initial",
            &init(&poses[1]),
            "--format",
            "tum",
            "--out",
            "est",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let est = fs::read_to_string(d.path().join("est_robot1.tum")).expect("tum");
    let stamps: Vec<f64> = est
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| num(l.split(' ').next().expect("t")))
        .collect();
    // Robot 1 stands at step 1 (robot 2 moves first): its step-0 pose carries step 1's time.
    assert_eq!(stamps[..3], [102.0, 104.0, 108.0]);
    let (ch, cov) = read_csv(&d.path().join("est_cov.csv"));
    assert_eq!(ch[..3], ["timestamp", "robot", "sigma_x_m"]);
    assert!(!cov.is_empty());
    // Noise-free steps: the estimate is the truth, once the times are mapped back to steps.
    let mut stepped = String::from("# timestamp tx ty tz qx qy qz qw\n");
    for l in fs::read_to_string(d.path().join("est_robot2.tum"))
        .expect("tum")
        .lines()
        .skip(1)
    {
        let (t, rest) = l.split_once(' ').expect("line");
        stepped.push_str(&format!("{} {rest}\n", (num(t) - 100.0) / 2.0));
    }
    write(d.path(), "est2.tum", &stepped);
    let o = twobot(
        &[
            "evaluate",
            "--truth",
            "truth_robot2.tum",
            "--estimate",
            "est2.tum",
            "--robot",
            "2",
            "--json",
            "s.json",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let s = json(&d.path().join("s.json"));
    assert!(
        s["team"]["position_error_m"]["max"].as_f64().expect("max") < 1e-9,
        "{s}"
    );
    assert_eq!(s["robots"][0]["robot"], 2);
}

#[test]
fn bad_evaluate_and_tum_input_is_named() {
    let d = tmpdir();
    write(
        d.path(),
        "a.tum",
        "# c\n0 0 0 0 0 0 0 1\n1 1 zero 0 0 0 0 1\n",
    );
    write(d.path(), "b.tum", "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n");
    let o = twobot(
        &["evaluate", "--truth", "b.tum", "--estimate", "a.tum"],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("a.tum:3: field 'ty'"), "{}", stderr(&o));
    write(
        d.path(),
        "s.csv",
        "step,robot,x_m,y_m,theta_deg\n0,1,0,0,0\n",
    );
    write(
        d.path(),
        "t.csv",
        "t_s,robot,x_m,y_m,theta_deg\n0,1,0,0,0\n",
    );
    let o = twobot(
        &[
            "evaluate",
            "--truth",
            "s.csv",
            "--estimate",
            "t.csv",
            "--out",
            "e.csv",
        ],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("both need steps or both times"),
        "{}",
        stderr(&o)
    );
    assert!(!d.path().join("e.csv").exists());
    write(
        d.path(),
        "u.csv",
        "step,robot,x_m,y_m,theta_deg\n0,1,0,0,0\n0,1,1,0,0\n",
    );
    let o = twobot(
        &["evaluate", "--truth", "s.csv", "--estimate", "u.csv"],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("u.csv:3: field 'step'"),
        "{}",
        stderr(&o)
    );
    let o = twobot(
        &[
            "path",
            "--shape",
            "s",
            "--advance",
            "parallel",
            "--format",
            "tum",
        ],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--out PREFIX"), "{}", stderr(&o));
}

fn excerpt() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/mrclam/excerpt")
}

#[test]
fn mrclam_writes_a_report_evaluate_can_redo() {
    let d = tmpdir();
    let ex = excerpt();
    let o = twobot(
        &[
            "mrclam",
            ex.to_str().expect("path"),
            "--out",
            "rep",
            "--landmarks",
            "--worlds",
            "2",
            "--fit-inflation",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("against 2 model worlds'"), "{err}");
    assert!(err.contains("σ inflation this log asks for"), "{err}");
    assert!(
        err.contains("odometry + robot-to-robot + landmarks") && err.contains("smoother"),
        "{err}"
    );
    let rep = d.path().join("rep");
    for f in [
        "report.md",
        "report.json",
        "team_error.svg",
        "nees.svg",
        "path_robot1.svg",
        "truth.csv",
        "poses_odometry_smoother.csv",
        "poses_robots_filter.csv",
        "poses_robots_smoother.csv",
        "poses_landmarks_filter.csv",
        "poses_landmarks_smoother.csv",
    ] {
        assert!(rep.join(f).is_file(), "{f}");
    }
    let s = json(&rep.join("report.json"));
    let configs = s["configurations"].as_array().expect("configurations");
    assert_eq!(configs.len(), 5);
    // Each configuration over the worlds: two mean NEES, their range, the log's verdict.
    let worlds = s["worlds"]["configurations"].as_array().expect("worlds");
    assert_eq!(worlds.len(), 5);
    for w in worlds {
        assert_eq!(w["nees"].as_array().map(Vec::len), Some(2), "{w}");
        assert!(w["verdict"].is_string(), "{w}");
    }
    // The inflation fit: a factor and the landmark smoother's position NEES at it, 2 within
    // the fit's tolerance (1e-3 of it).
    let fit = &s["sigma_inflation_fit"];
    let (k, n) = (
        fit["factor"].as_f64().expect("factor"),
        fit["position_nees"].as_f64().expect("position_nees"),
    );
    assert!(k > 1.0 && (n - 2.0).abs() <= 2e-3, "{fit}");
    let md = fs::read_to_string(rep.join("report.md")).expect("report.md");
    assert!(md.contains("2 model worlds"), "{md}");
    assert!(md.contains("The σ inflation this log asks for"), "{md}");
    let robots = configs
        .iter()
        .find(|c| c["sources"] == "robots" && c["mode"] == "smoother")
        .expect("robots/smoother");
    // twobot evaluate on the folder's files gives the report's figure (same matching rule:
    // the truth there was taken at the nodes themselves).
    let o = twobot(
        &[
            "evaluate",
            "--truth",
            "rep/truth.csv",
            "--estimate",
            "rep/poses_robots_smoother.csv",
            "--json",
            "e.json",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let e = json(&d.path().join("e.json"));
    let a = e["team"]["position_error_m"]["rmse"]
        .as_f64()
        .expect("rmse");
    let b = robots["team"]["position_error_m"]["rmse"]
        .as_f64()
        .expect("rmse");
    assert!((a - b).abs() < 1e-9, "evaluate {a} vs report {b}");
    // A second run into the same folder needs --force.
    let o = twobot(
        &["mrclam", ex.to_str().expect("path"), "--out", "rep"],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn bad_mrclam_input_is_named() {
    let d = tmpdir();
    let o = twobot(&["mrclam", "nowhere", "--out", "rep"], d.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nowhere"), "{}", stderr(&o));
    fs::create_dir(d.path().join("empty")).expect("dir");
    let o = twobot(&["mrclam", "empty", "--out", "rep"], d.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("Robot1_Odometry.dat"), "{}", stderr(&o));
    let ex = excerpt();
    let o = twobot(
        &[
            "mrclam",
            ex.to_str().expect("path"),
            "--out",
            "rep",
            "--start",
            "5000",
        ],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("window"), "{}", stderr(&o));
    assert!(!d.path().join("rep/report.md").exists());
    // The inflation fit sets the landmark smoother's NEES: without --landmarks it is refused.
    let o = twobot(
        &[
            "mrclam",
            ex.to_str().expect("path"),
            "--out",
            "rep",
            "--fit-inflation",
        ],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--fit-inflation needs --landmarks"),
        "{}",
        stderr(&o)
    );
    assert!(!d.path().join("rep").exists());
    // Model worlds: at least 2 (a range needs two), at most the limit, which is named.
    for n in ["1", "1001"] {
        let o = twobot(
            &[
                "mrclam",
                ex.to_str().expect("path"),
                "--out",
                "rep",
                "--worlds",
                n,
            ],
            d.path(),
        );
        assert_eq!(o.status.code(), Some(2));
        assert!(stderr(&o).contains("between 2 and 1000"), "{}", stderr(&o));
        assert!(!d.path().join("rep").exists());
    }
}
