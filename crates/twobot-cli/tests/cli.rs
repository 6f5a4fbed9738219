//! End-to-end tests of the `twobot` binary: the documented file contracts, bad input (exit 2,
//! file/line/field named, no output file left), determinism across thread counts.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn twobot(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_twobot"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run twobot")
}

fn tmpdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn read_csv(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(p)
        .expect("csv");
    let h = r
        .headers()
        .expect("headers")
        .iter()
        .map(str::to_owned)
        .collect();
    let rows = r
        .records()
        .map(|x| x.expect("record").iter().map(str::to_owned).collect())
        .collect();
    (h, rows)
}

fn col(h: &[String], name: &str) -> usize {
    h.iter().position(|x| x == name).expect(name)
}

fn num(s: &str) -> f64 {
    s.parse().expect("number")
}

#[test]
fn path_then_localize_recovers_the_true_poses() {
    let d = tmpdir();
    let o = twobot(
        &[
            "path",
            "--shape",
            "square",
            "--advance",
            "alternating",
            "--steps",
            "16",
            "--length",
            "120",
            "--out",
            "poses.csv",
            "--steps-out",
            "steps.csv",
            "--plot",
            "path.svg",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (ph, poses) = read_csv(&d.path().join("poses.csv"));
    assert_eq!(ph, ["step", "robot", "x_m", "y_m", "theta_deg"]);
    assert_eq!(poses.len(), 18);
    let init1 = &poses[0];
    let init2 = &poses[1];
    let initial = |r: &[String]| format!("{}:{},{},{}", r[1], r[2], r[3], r[4]);
    let o = twobot(
        &[
            "localize",
            "steps.csv",
            "--initial",
            &initial(init1),
            "--initial",
            &initial(init2),
            "--out",
            "loc.csv",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("default"),
        "stderr says which σ were used"
    );
    let (h, loc) = read_csv(&d.path().join("loc.csv"));
    assert_eq!(
        h.join(","),
        "step,robot,x_m,y_m,theta_deg,sigma_x_m,sigma_y_m,sigma_theta_deg,cov_xx,cov_xy,cov_xtheta,cov_yy,cov_ytheta,cov_thetatheta"
    );
    assert_eq!(loc.len(), poses.len());
    for (a, b) in loc.iter().zip(&poses) {
        assert_eq!(a[0], b[0]);
        assert_eq!(a[1], b[1]);
        for i in 2..4 {
            assert!((num(&a[i]) - num(&b[i])).abs() < 1e-9, "{a:?} vs {b:?}");
        }
        let dth = (num(&a[4]) - num(&b[4]) + 540.0).rem_euclid(360.0) - 180.0;
        assert!(dth.abs() < 1e-9);
    }
    // Step 0 has zero covariance; later σ_θ follows eq. 42 with the default σ_α = 0.3°.
    let st = col(&h, "sigma_theta_deg");
    assert_eq!(num(&loc[0][st]), 0.0);
    let last = &loc[loc.len() - 1];
    let expect = (2.0f64 * 16.0).sqrt() * 0.3;
    assert!((num(&last[st]) - expect).abs() < 1e-9);
    let svg = fs::read_to_string(d.path().join("path.svg")).expect("svg");
    assert!(svg.starts_with("<svg") && svg.contains("robot 2"));
}

#[test]
fn localize_reads_columns_by_name_and_ignores_extras() {
    let d = tmpdir();
    fs::write(
        d.path().join("s.csv"),
        "comment,alpha_t_deg,r_m,mover,alpha_s_deg\nx,180,10,2,0\ny,180,5,1,0\n",
    )
    .expect("write");
    let o = twobot(
        &[
            "localize",
            "s.csv",
            "--sigma-d",
            "0.02",
            "--sigma-alpha-deg",
            "0.5",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let rows: Vec<&str> = out.lines().collect();
    assert_eq!(rows.len(), 5, "header, two initial poses, two steps");
    // Robot 2 at (10, 0) with θ = 0 + 0 + 180° − 180° = 0; robot 1 then 5 m ahead of it.
    assert!(rows[3].starts_with("1,2,10.0,0.0,0.0,"), "{}", rows[3]);
    assert!(rows[4].starts_with("2,1,15.0,0.0,0.0,"), "{}", rows[4]);
}

struct BadCase {
    name: &'static str,
    file: &'static str,
    /// Substrings the message must contain.
    expect: &'static [&'static str],
}

#[test]
fn bad_steps_files_exit_2_naming_file_line_and_field_without_output() {
    let cases = [
        BadCase {
            name: "missing column",
            file: "mover,r_m,alpha_s_deg\n2,10,0\n",
            expect: &["bad.csv", "missing column 'alpha_t_deg'"],
        },
        BadCase {
            name: "non-numeric",
            file: "mover,r_m,alpha_s_deg,alpha_t_deg\n2,10,0,180\n1,ten,0,180\n",
            expect: &["bad.csv:3", "field 'r_m'", "not a number: 'ten'"],
        },
        BadCase {
            name: "non-finite",
            file: "mover,r_m,alpha_s_deg,alpha_t_deg\n2,10,NaN,180\n",
            expect: &["bad.csv:2", "field 'alpha_s_deg'", "non-finite"],
        },
        BadCase {
            name: "r <= 0",
            file: "mover,r_m,alpha_s_deg,alpha_t_deg\n2,0,0,180\n",
            expect: &["bad.csv:2", "field 'r_m'", "positive"],
        },
        BadCase {
            name: "mover not 1/2",
            file: "mover,r_m,alpha_s_deg,alpha_t_deg\n3,10,0,180\n",
            expect: &["bad.csv:2", "field 'mover'", "1 or 2"],
        },
        BadCase {
            name: "empty file",
            file: "",
            expect: &["bad.csv", "empty"],
        },
        BadCase {
            name: "header only",
            file: "mover,r_m,alpha_s_deg,alpha_t_deg\n",
            expect: &["bad.csv", "no data rows"],
        },
        BadCase {
            name: "ragged row",
            file: "mover,r_m,alpha_s_deg,alpha_t_deg\n2,10,0\n",
            expect: &["bad.csv", "line 2", "fields"],
        },
    ];
    for c in cases {
        let d = tmpdir();
        fs::write(d.path().join("bad.csv"), c.file).expect("write");
        let o = twobot(&["localize", "bad.csv", "--out", "out.csv"], d.path());
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{}: {msg}", c.name);
        for e in c.expect {
            assert!(msg.contains(e), "{}: '{e}' not in: {msg}", c.name);
        }
        assert!(!msg.contains("panicked"), "{}: {msg}", c.name);
        assert!(
            !d.path().join("out.csv").exists(),
            "{}: partial output",
            c.name
        );
    }
}

#[test]
fn bad_arguments_exit_2() {
    let d = tmpdir();
    fs::write(
        d.path().join("p.csv"),
        "step,robot,x_m,y_m,theta_deg\n0,1,0,0,0\n0,2,1,0,0\n1,2,5,0,0\n",
    )
    .expect("write");
    let runs: [(&[&str], &str); 7] = [
        (
            &["path", "--shape", "circle", "--advance", "parallel"],
            "circle",
        ),
        (
            &[
                "path",
                "--shape",
                "s",
                "--advance",
                "parallel",
                "--steps",
                "0",
            ],
            "steps",
        ),
        (
            &[
                "simulate",
                "p.csv",
                "--sigma-d",
                "-0.1",
                "--sigma-alpha-deg",
                "1",
            ],
            "--sigma-d",
        ),
        (
            &[
                "simulate",
                "p.csv",
                "--sigma-d",
                "0.1",
                "--sigma-alpha-deg",
                "1",
                "--samples",
                "0",
            ],
            "--samples",
        ),
        (
            &[
                "simulate",
                "nonexistent.csv",
                "--sigma-d",
                "0.1",
                "--sigma-alpha-deg",
                "1",
            ],
            "nonexistent.csv",
        ),
        (&["localize", "p.csv", "--initial", "3:0,0,0"], "--initial"),
        (
            &[
                "simulate",
                "p.csv",
                "--sigma-d",
                "0.1",
                "--sigma-alpha-deg",
                "1",
                "--method",
                "magic",
            ],
            "magic",
        ),
    ];
    for (args, expect) in runs {
        let o = twobot(args, d.path());
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {msg}");
        assert!(msg.contains(expect), "{args:?}: {msg}");
    }
}

#[test]
fn bad_poses_files_are_located() {
    let cases: [(&str, &[&str]); 4] = [
        (
            "step,robot,x_m,y_m,theta_deg\n0,1,0,0,0\n1,2,5,0,0\n",
            &["step 0 must give the initial poses of both"],
        ),
        (
            "step,robot,x_m,y_m,theta_deg\n0,1,0,0,0\n0,2,1,0,0\n2,2,5,0,0\n",
            &["step 1 is missing"],
        ),
        (
            "step,robot,x_m,y_m,theta_deg\n0,1,0,0,0\n0,2,1,0,0\n1,2,0,0,0\n",
            &["p.csv:4", "step 1", "coincide"],
        ),
        (
            "step,robot,x_m,y_m,theta_deg\n0,1,0,0,0\n0,2,1,0,0\n1,2,5,0,0\n1,1,6,0,0\n",
            &["p.csv:5", "field 'step'", "already given on line 4"],
        ),
    ];
    for (file, expect) in cases {
        let d = tmpdir();
        fs::write(d.path().join("p.csv"), file).expect("write");
        let o = twobot(
            &[
                "simulate",
                "p.csv",
                "--sigma-d",
                "0.01",
                "--sigma-alpha-deg",
                "0.1",
                "--out",
                "s.csv",
                "--json",
                "s.json",
            ],
            d.path(),
        );
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{msg}");
        for e in expect {
            assert!(msg.contains(e), "'{e}' not in {msg}");
        }
        assert!(!d.path().join("s.csv").exists() && !d.path().join("s.json").exists());
    }
}

fn simulate(dir: &Path, threads: &str, extra: &[&str]) -> (PathBuf, Output) {
    let out = dir.join(format!("stats-{threads}.csv"));
    let mut args = vec![
        "simulate",
        "poses.csv",
        "--sigma-d",
        "0.02",
        "--sigma-alpha-deg",
        "0.5",
        "--samples",
        "5000",
        "--seed",
        "11",
        "--threads",
        threads,
        "--out",
    ];
    let out_s = out.to_string_lossy().into_owned();
    args.push(&out_s);
    args.extend_from_slice(extra);
    let o = twobot(&args, dir);
    (out, o)
}

#[test]
fn simulate_contract_determinism_and_outputs() {
    let d = tmpdir();
    let o = twobot(
        &[
            "path",
            "--shape",
            "straight",
            "--advance",
            "parallel",
            "--out",
            "poses.csv",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (one, o1) = simulate(d.path(), "1", &["--json", "sum.json", "--plot", "fig.svg"]);
    assert!(o1.status.success(), "{}", stderr(&o1));
    let (two, o2) = simulate(d.path(), "2", &[]);
    assert!(o2.status.success(), "{}", stderr(&o2));
    let a = fs::read(&one).expect("stats");
    assert_eq!(
        a,
        fs::read(&two).expect("stats"),
        "same seed, different thread count"
    );
    let (h, rows) = read_csv(&one);
    assert_eq!(
        h.join(","),
        "step,robot,method,mean_err_x_m,mean_err_y_m,mean_err_theta_deg,sigma_total_m,sigma_1_m,sigma_2_m,beta_deg,sigma_x_m,sigma_y_m,sigma_theta_deg,analytic_sigma_x_m,analytic_sigma_y_m,analytic_sigma_theta_deg,analytic_sigma_total_m"
    );
    assert_eq!(rows.len(), 50, "25 steps × 2 methods");
    let last_fo = &rows[49];
    assert_eq!(&last_fo[0..3], ["25", "2", "first-order"]);
    // Table 5.2, parallel, σ_d = 2 %, σ_α = 0.5°: total σ 7.23 m after 200 m.
    let total = num(&last_fo[col(&h, "sigma_total_m")]);
    assert!((total / 7.23 - 1.0).abs() < 0.04, "{total}");
    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.path().join("sum.json")).expect("json"))
            .expect("valid json");
    assert_eq!(json["samples"], 5000);
    assert_eq!(json["steps"], 25);
    assert!(json["exact"]["sigma_total_m"].as_f64().expect("number") > 6.0);
    assert_eq!(json["difference"].as_array().expect("array").len(), 25);
    let svg = fs::read_to_string(d.path().join("fig.svg")).expect("svg");
    assert!(svg.contains("standard deviations per step") && svg.contains("1σ ellipse"));
}

#[test]
fn mixed_mover_fixture_matches_the_hand_derivation() {
    // fixtures/examples/mixed_movers_steps.csv: expected poses derived by hand (see its comments).
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/examples/mixed_movers_steps.csv");
    let d = tmpdir();
    let f = fixture.to_string_lossy().into_owned();
    let o = twobot(&["localize", &f, "--out", "loc.csv"], d.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, rows) = read_csv(&d.path().join("loc.csv"));
    let expect = [(2, 10.0, 0.0), (2, 0.0, 5.0), (1, 5.0, 5.0), (1, 0.0, 0.0)];
    for (row, (robot, x, y)) in rows[2..].iter().zip(expect) {
        assert_eq!(row[1], robot.to_string());
        assert!(
            (num(&row[2]) - x).abs() < 1e-9 && (num(&row[3]) - y).abs() < 1e-9,
            "{row:?}"
        );
        let th = num(&row[4]).rem_euclid(360.0);
        assert!(th.min(360.0 - th) < 1e-9, "{row:?}");
    }
    // σ_x by hand with the defaults σ_d = 1 %, σ_α = 0.3° (a = σ_α in rad):
    //   step 2: x₂ = 5 cos(90° + Δα_s2) → δx₂ = −5 Δα_s2, σ = 5a;
    //   step 3: δx₃ = δx₂ + Δr₃ → σ = √((5a)² + 0.05²);
    //   step 4: δx₄ = δx₂ + 5 (δθ₂ + Δα_s4) with δθ₂ = Δα_s2 − Δα_t2 → −5 Δα_t2 + 5 Δα_s4, σ = 5√2 a.
    // Step 4 is *smaller* than step 3: the x–θ correlation of robot 2's pose cancels Δα_s2,
    // which only full covariances capture.
    let a = 0.3f64.to_radians();
    let want = [
        (5.0 * a).hypot(0.0),
        (5.0 * a).hypot(0.05),
        5.0 * 2f64.sqrt() * a,
    ];
    for (row, w) in rows[3..].iter().zip(want) {
        assert!((num(&row[5]) - w).abs() < 1e-12, "{row:?}: σ_x {w}");
    }
}

#[test]
fn follow_defaults_are_table_7_8_and_outputs_follow_the_contract() {
    let d = tmpdir();
    let o = twobot(
        &[
            "follow",
            "--rate",
            "2000",
            "--out",
            "series.csv",
            "--json",
            "sum.json",
            "--plot",
            "f.svg",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (h, rows) = read_csv(&d.path().join("series.csv"));
    assert_eq!(
        h.join(","),
        "t_s,s_m,x_m,y_m,heading_deg,r_m,alpha_deg,phi_deg,e_r_m,e_phi,v_m_s,w_deg_s"
    );
    let last = &rows[rows.len() - 1];
    // Table 7.8's target: r_e = 21.2 m at α_e = 45° from the initial radius → (−14.99, 14.99).
    assert!(
        (num(&last[2]) + 14.99).abs() < 0.01 && (num(&last[3]) - 14.99).abs() < 0.01,
        "{last:?}"
    );
    let j: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.path().join("sum.json")).expect("json"))
            .expect("json");
    for k in [
        "max_cross_track_m",
        "final_position_error_m",
        "settling_distance_m",
        "overshoot_pct",
        "peak_w_deg_s",
        "path_length_m",
        "saturated",
    ] {
        assert!(j.get(k).is_some(), "{k} missing");
    }
    let len = j["path_length_m"].as_f64().expect("number");
    assert!(j["max_cross_track_m"].as_f64().expect("number") <= 1e-4 * len);
    assert!(
        fs::read_to_string(d.path().join("f.svg"))
            .expect("svg")
            .contains("errors over distance")
    );
}

#[test]
fn follow_a_curved_trajectory_through_a_polynomial() {
    // A planner-like trajectory: a circular arc from (−15, 0) to (−15, 15) bulging away from the
    // stationary robot at the origin; headings clockwise from +y.
    let d = tmpdir();
    let mut csv = String::from("t_s,x_m,y_m,heading_deg,v_m_s,w_deg_s\n");
    let (cx, cy, rad) = (-10.0f64, 7.5f64, 9.013878f64);
    let a0 = (0.0 - cy).atan2(-15.0 - cx);
    // The short way round, through x = −19 (angle π): clockwise about the centre.
    let a1 = (15.0 - cy).atan2(-15.0 - cx) - 2.0 * std::f64::consts::PI;
    for i in 0..=60 {
        let a = a0 + (a1 - a0) * f64::from(i) / 60.0;
        let (x, y) = (cx + rad * a.cos(), cy + rad * a.sin());
        let psi = a - std::f64::consts::FRAC_PI_2; // clockwise travel around (cx, cy)
        let heading = (std::f64::consts::FRAC_PI_2 - psi).to_degrees();
        csv += &format!("{},{x},{y},{heading},1,0\n", f64::from(i) * 0.2);
    }
    fs::write(d.path().join("traj.csv"), csv).expect("write");
    let o = twobot(
        &[
            "follow",
            "--path",
            "traj.csv",
            "--poly-order",
            "6",
            "--rate",
            "2000",
            "--json",
            "s.json",
            "--out",
            "s.csv",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.path().join("s.json")).expect("json"))
            .expect("json");
    assert_eq!(j["desired_path"], "polynomial");
    assert!(j["reached"].as_bool().expect("bool"));
    assert!(j["poly_residual_max_m"].as_f64().expect("number") < 0.01);
    assert!(j["final_position_error_m"].as_f64().expect("number") < 0.02);
    assert!(j["max_cross_track_m"].as_f64().expect("number") < 0.02);
}

#[test]
fn follow_bad_input_exits_2() {
    let d = tmpdir();
    fs::write(d.path().join("two.csv"), "x_m,y_m\n-15,0\n-14,3\n").expect("write");
    let runs: [(&[&str], &str); 6] = [
        (&["follow", "--start", "0,0,0"], "on the stationary robot"),
        (
            &["follow", "--start", "-15,0,0", "--target", "-15,0"],
            "equals the start",
        ),
        (
            &["follow", "--path", "two.csv", "--poly-order", "4"],
            "order 4 needs at least 5 points",
        ),
        (&["follow", "--start", "NaN,0,0"], "--start"),
        (&["follow", "--zeta", "1.5"], "--zeta"),
        (&["follow", "--target", "-15,0,5"], "--target"),
    ];
    for (args, expect) in runs {
        let o = twobot(&[args, &["--out", "o.csv"]].concat(), d.path());
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {msg}");
        assert!(msg.contains(expect), "{args:?}: {msg}");
        assert!(!d.path().join("o.csv").exists());
    }
}

#[test]
fn plan_scenario_a_contract_and_fusion_with_follow() {
    let d = tmpdir();
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/plan/a.toml");
    let f = fixture.to_string_lossy().into_owned();
    let o = twobot(
        &[
            "plan",
            &f,
            "--intervals",
            "60",
            "--out",
            "traj.csv",
            "--json",
            "plan.json",
            "--plot",
            "plan.svg",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (h, rows) = read_csv(&d.path().join("traj.csv"));
    assert_eq!(h.join(","), "t_s,x_m,y_m,heading_deg,v_m_s,w_deg_s");
    assert_eq!(rows.len(), 61);
    let j: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.path().join("plan.json")).expect("json"))
            .expect("json");
    assert_eq!(j["status"], "converged");
    // Scenario (a): independent CasADi + IPOPT reference t_f = 3.635 s (fixture header).
    let tf = j["t_f_s"].as_f64().expect("number");
    assert!((tf / 3.635 - 1.0).abs() < 0.01, "{tf}");
    for k in [
        "path_length_m",
        "iterations",
        "max_violation",
        "min_clearance_m",
        "solve_ms",
    ] {
        assert!(j.get(k).is_some(), "{k}");
    }
    assert!(j["min_clearance_m"].as_f64().expect("number") >= -1e-3);
    // The planner's trajectory followed by the polar controller at 5 m/s (sec. 7.3).
    let o = twobot(
        &[
            "follow",
            "--path",
            "traj.csv",
            "--stationary",
            "8,6",
            "--v",
            "5",
            "--poly-order",
            "6",
            "--rate",
            "2000",
            "--json",
            "f.json",
            "--out",
            "f.csv",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let fj: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.path().join("f.json")).expect("json"))
            .expect("json");
    assert!(fj["reached"].as_bool().expect("bool"));
    assert!(fj["final_position_error_m"].as_f64().expect("number") < 0.05);
}

#[test]
fn plan_bad_scenarios_exit_2() {
    let d = tmpdir();
    let base = "[robot]\nstart = [0.0, 0.0, 0.0]\nv_max = 5.0\nw_max_deg_s = 22.5\n[stationary]\nposition = [8.0, 6.0]\n[visibility]\nr_max = 10.0\neps = 0.5\n[bounds]\nx = [-2.0, 10.0]\ny = [0.0, inf]\n";
    let cases: [(&str, &str); 3] = [
        ("[target]\nposition = [8.0, 17.0]\n", "visibility range"),
        (
            "[target]\nposition = [8.0, 16.0]\n[[ellipse]]\ncenter = [8.0, 15.5]\nsemi_axes = [1.0, 1.0]\nangle_deg = 0.0\n",
            "ellipse 1",
        ),
        ("[target]\nposition = [8.0, oops]\n", "s.toml"),
    ];
    for (extra, expect) in cases {
        fs::write(d.path().join("s.toml"), format!("{base}{extra}")).expect("write");
        let o = twobot(&["plan", "s.toml", "--out", "t.csv"], d.path());
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{msg}");
        assert!(msg.contains(expect), "'{expect}' not in {msg}");
        assert!(!d.path().join("t.csv").exists());
    }
}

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
    // Unreadable frames: named on stderr, exit 1, the others still processed and written.
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("corrupt.jpg") && e.contains("empty.png"), "{e}");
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
            "confidence"
        ]
    );
    assert_eq!(rows.len(), 2);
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
        assert!((num(&r[col(&h, "r_m")]) / num(&t[col(&th, "r_m")]) - 1.0).abs() < 0.005);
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
    assert!(
        (num(&last[col(&ph, "theta_deg")]) - num(&t[col(&th, "mover_heading_deg")])).abs() < 0.1
    );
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

#[test]
fn explore_bad_config_exits_2_without_output() {
    let d = tmpdir();
    let cfg = d.path().join("tunnel.toml");
    fs::write(&cfg, "[visibility]\nr_max = 1.0\n").unwrap();
    let out = d.path().join("run");
    let o = twobot(
        &[
            "explore",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("tunnel.toml") && stderr(&o).contains("r_max"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}
